//! `solve controller BUNDLE --out DIR [--order R | --tol T] [--lambda L]
//! [--noise W]`: the LQG compensator from the control and the filter Riccati
//! equations, reduced by LQG balanced truncation, with the verdict of plant +
//! controller; writes Ak.mtx, Bk.mtx, Ck.mtx, K.mtx, L.mtx,
//! controller.json and characteristic_values.svg (see docs/solve.md,
//! "Controllers from measurements").

use crate::{memory_budget, InitialArg, SpectrumArgs};
use flowlqr::bundle::Bundle;
use flowlqr::controller::{design, ControllerOptions, ControllerOutcome, Order};
use flowlqr::newton::{NewtonOptions, ShiftSource};
use flowlqr::plot::{log_figure, Series};
use flowlqr::system::{Initial, SolveOutcome};
use flowlqr::{atomic, mtx, Error, Result};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
#[command(
    allow_negative_numbers = true,
    after_help = "Both Riccati equations by Newton-ADI on one operator, keeping their low-rank factors; \
the LQG characteristic values (singular values of Zc^T M Zf); the controller of order R by LQG balanced \
truncation, xk' = Ak xk + Bk y, u = Ck xk; the rightmost eigenvalues of plant + controller and the verdict \
(see docs/solve.md, \"Controllers from measurements\"). Exit 0: both equations solved and the closed loop \
stable (or uncertified, with a warning); 1: not converged or unstable; 2: bad input."
)]
pub(crate) struct ControllerCli {
    /// Bundle directory (or its problem.json)
    bundle: PathBuf,
    /// Output directory
    #[arg(long)]
    out: PathBuf,
    /// Order of the reduced controller (at most the number of characteristic values the factors resolve)
    #[arg(long, conflicts_with = "tol")]
    order: Option<usize>,
    /// Truncation: the smallest order whose discarded characteristic values sum to at most T times the first (default 1e-3)
    #[arg(long)]
    tol: Option<f64>,
    /// Output weight λ of the control equation (λ C^T C, as `solve --lambda`)
    #[arg(long, default_value_t = 1.0)]
    lambda: f64,
    /// Process noise W through B in the filter equation (W B B^T); the measurement noise has unit weight
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// Newton stops when ||K_m - K_{m-1}||_F / ||K_m||_F < T (both equations)
    #[arg(long, default_value_t = 1e-8)]
    newton_tol: f64,
    /// Newton also stops when the normalized Riccati residual is below T (both equations)
    #[arg(long, default_value_t = 1e-11)]
    residual_tol: f64,
    /// ADI stops when its residual, relative to the initial one, is below T (every Newton step: the factors are those of the last step)
    #[arg(long, default_value_t = 1e-11)]
    adi_tol: f64,
    /// At most this many Newton steps per equation
    #[arg(long, default_value_t = 30)]
    max_newton: usize,
    /// At most this many ADI steps per Newton step
    #[arg(long, default_value_t = 1000)]
    max_adi: usize,
    /// Number of Penzl shifts
    #[arg(long, default_value_t = 12)]
    num_shifts: usize,
    /// How K0 (and L0) are found: from zero, or where the open loop is unstable from the Bernoulli feedback
    #[arg(long, value_enum, default_value_t = InitialArg::Bernoulli)]
    initial: InitialArg,
    #[command(flatten)]
    spectrum: SpectrumArgs,
    /// Memory for cached factorizations, e.g. 8G, 512M, or 6x
    #[arg(long)]
    memory_budget: Option<String>,
    /// No progress output (for scripts)
    #[arg(long, short)]
    quiet: bool,
}

/// The files `solve controller` writes.
const FILES: [&str; 8] = [
    "Ak.mtx",
    "Bk.mtx",
    "Ck.mtx",
    "K.mtx",
    "L.mtx",
    "controller.json",
    "characteristic_values.svg",
    "characteristic_values.png",
];

pub(crate) fn run(cli: &ControllerCli) -> Result<i32> {
    let opts = options(cli)?;
    atomic::check_writable(&cli.out)?;
    faer::set_global_parallelism(faer::Par::Seq);
    let t_all = Instant::now();
    let b = Bundle::load(&cli.bundle)?;
    if !cli.quiet {
        flowlqr::say_raw!("{}", b.summary());
        flowlqr::say!(
            "controller: the control equation (λ = {}), then the filter equation (W = {})",
            cli.lambda,
            cli.noise
        );
    }
    let quiet = cli.quiet;
    let out = design(&b, &opts, &mut |e| {
        if !quiet {
            if let flowlqr::newton::Event::Note(n) = e {
                flowlqr::say!("  {n}");
            }
        }
    })?;
    write_outputs(cli, &b, &out, t_all.elapsed().as_secs_f64())?;
    let r = &out.reduced;
    let verdict = out.closed_loop.verdict;
    let converged = out.control.result.converged && out.filter.result.converged;
    flowlqr::say!(
        "controller of order {} (characteristic values {:.3e} .. {:.3e}, {} resolved; tail {:.1e}{}): plant + controller {}; wrote {}",
        r.order,
        r.sigma.first().copied().unwrap_or(0.0),
        r.sigma.last().copied().unwrap_or(0.0),
        r.sigma.len(),
        r.tail,
        r.error_bound.map_or(String::new(), |e| format!(", error bound {e:.2e}")),
        flowlqr::spectrum::verdict_word(verdict),
        cli.out.display()
    );
    if verdict.is_none() {
        flowlqr::say!(
            "warning: plant + controller uncertified: no unstable eigenvalue found, but {} not covered",
            out.closed_loop.describe_gaps()
        );
    }
    if !converged {
        flowlqr::say!(
            "warning: a Riccati equation did not converge (control: {}; filter: {})",
            out.control.result.why,
            out.filter.result.why
        );
    }
    Ok(if converged && verdict != Some(false) {
        0
    } else {
        1
    })
}

fn options(cli: &ControllerCli) -> Result<ControllerOptions> {
    let spectrum = cli.spectrum.options()?;
    let positive = |v: f64, name: &str| {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(Error::Input(format!(
                "--{name} must be a positive number, got {v}"
            )))
        }
    };
    positive(cli.lambda, "lambda")?;
    positive(cli.noise, "noise")?;
    positive(cli.newton_tol, "newton-tol")?;
    positive(cli.adi_tol, "adi-tol")?;
    positive(cli.residual_tol, "residual-tol")?;
    let order = match (cli.order, cli.tol) {
        (Some(0), _) => return Err(Error::Input("--order must be at least 1".into())),
        (Some(r), _) => Order::Fixed(r),
        (None, Some(t)) if (0.0..1.0).contains(&t) => Order::Tolerance(t),
        (None, Some(t)) => return Err(Error::Input(format!("--tol must be in [0, 1), got {t}"))),
        (None, None) => Order::Tolerance(flowlqr::controller::design::DEFAULT_TOL),
    };
    let base = NewtonOptions::default();
    let shifts = match base.shifts.clone() {
        ShiftSource::Penzl { l0, .. } if cli.num_shifts == l0 => base.shifts.clone(),
        ShiftSource::Penzl { kp, km, .. } => ShiftSource::Penzl {
            l0: cli.num_shifts,
            kp,
            km,
        },
        s => s,
    };
    Ok(ControllerOptions {
        riccati: NewtonOptions {
            newton_tol: cli.newton_tol,
            residual_tol: Some(cli.residual_tol),
            adi_tol: cli.adi_tol,
            max_newton: cli.max_newton,
            max_adi: cli.max_adi,
            shifts,
            inexact: None,
            ..base
        },
        lambda: cli.lambda,
        noise: cli.noise,
        order,
        initial: match cli.initial {
            InitialArg::Bernoulli => Initial::Bernoulli,
            InitialArg::Zero => Initial::Zero,
        },
        spectrum,
        budget: match &cli.memory_budget {
            Some(s) => Some(memory_budget(Some(s))?),
            None => None,
        },
    })
}

/// A Riccati run's summary for controller.json.
fn summary(o: &SolveOutcome) -> Value {
    let r = &o.result;
    json!({
        "method": "Newton-ADI (Kleinman form, exact: the factor of the last step)",
        "converged": r.converged,
        "why": r.why,
        "newton_steps": r.steps.len(),
        "adi_steps_total": r.steps.iter().map(|s| s.adi_steps).sum::<usize>(),
        "final_rel_change": r.steps.last().map(|s| s.rel_change),
        "final_residual": r.steps.last().map(|s| s.residual),
        "solution_rank": r.z.as_ref().map(|z| z.ncols()),
        "closed_loop_stable": o.spectra.closed_loop_stable,
        "initial": o.initial,
        "seconds": o.seconds,
    })
}

fn write_outputs(
    cli: &ControllerCli,
    b: &Bundle,
    out: &ControllerOutcome,
    total: f64,
) -> Result<()> {
    let dir = &cli.out;
    atomic::create_dir(dir)?;
    let r = &out.reduced;
    let comment = |what: &str| {
        format!(
            "{what} of the reduced LQG controller, order {} (solve controller)",
            r.order
        )
    };
    mtx::write_dense(&dir.join("Ak.mtx"), r.ak.as_ref(), &comment("Ak"))?;
    mtx::write_dense(&dir.join("Bk.mtx"), r.bk.as_ref(), &comment("Bk"))?;
    mtx::write_dense(&dir.join("Ck.mtx"), r.ck.as_ref(), &comment("Ck"))?;
    mtx::write_dense(
        &dir.join("K.mtx"),
        out.control.result.k.as_ref(),
        "full-order LQR gain K (m x n), u = -K x",
    )?;
    let l = out.filter.result.k.transpose().to_owned();
    mtx::write_dense(
        &dir.join("L.mtx"),
        l.as_ref(),
        "full-order filter gain L (n x p)",
    )?;
    let sp = &out.closed_loop;
    let mut rightmost = sp.clone();
    rightmost.truncate(10);
    let s = out.seconds;
    let report = json!({
        "tool": "flowlqr solve controller",
        "version": env!("CARGO_PKG_VERSION"),
        "date": flowlqr::report::now_rfc3339(),
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "bundle": b.dir.display().to_string(),
        "operator": out.operator,
        "order": r.order,
        "characteristic_values": r.sigma,
        "truncated_tail": r.tail,
        "error_bound": r.error_bound,
        "error_bound_note": "Meyer's bound 2 sum_{i>r} s_i / sqrt(1 + s_i^2) of the normalized values s = sigma / sqrt(W) on the normalized coprime factors of the plant (H-infinity norm); given where lambda = W, null otherwise",
        "closed_loop_stable": sp.verdict,
        "closed_loop_verdict": flowlqr::spectrum::verdict_word(sp.verdict),
        "closed_loop": {
            "rightmost": rightmost.eigenvalues.iter().map(|e| [e.re, e.im]).collect::<Vec<_>>(),
            "gaps": sp.gaps,
            "uncovered": sp.uncovered,
            "search_region": sp.region,
        },
        "options": {
            "lambda": cli.lambda,
            "noise": cli.noise,
            "order": cli.order,
            "tol": cli.tol.or(cli.order.is_none().then_some(flowlqr::controller::design::DEFAULT_TOL)),
            "newton_tol": cli.newton_tol,
            "residual_tol": cli.residual_tol,
            "adi_tol": cli.adi_tol,
            "num_shifts": cli.num_shifts,
        },
        "control": summary(&out.control),
        "filter": summary(&out.filter),
        "seconds": {
            "setup_factorizations": s[0],
            "control": s[1],
            "filter": s[2],
            "reduction": s[3],
            "closed_loop": s[4],
            "total": total,
        },
        "files": FILES,
    });
    let text = serde_json::to_string_pretty(&report)
        .map_err(|e| Error::Numerical(format!("controller.json: {e}")))?;
    atomic::write_bytes(&dir.join("controller.json"), text.as_bytes())?;
    let kept = Series {
        label: format!("kept (order {})", r.order),
        points: r
            .sigma
            .iter()
            .take(r.order)
            .enumerate()
            .map(|(i, &v)| ((i + 1) as f64, v))
            .collect(),
    };
    let dropped = Series {
        label: "truncated".into(),
        points: r
            .sigma
            .iter()
            .enumerate()
            .skip(r.order)
            .map(|(i, &v)| ((i + 1) as f64, v))
            .collect(),
    };
    let fig = log_figure(
        &format!("LQG characteristic values, {}", b.dir.display()),
        "index i",
        "σ_i",
        &[kept, dropped],
    );
    atomic::write_bytes(&dir.join("characteristic_values.svg"), fig.svg().as_bytes())?;
    atomic::write_bytes(&dir.join("characteristic_values.png"), &fig.png())?;
    Ok(())
}
