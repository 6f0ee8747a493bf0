//! `solve spectrum BUNDLE [--k FILE] [--equation control|filter] [--count N] [--out DIR]`:
//! the rightmost eigenvalues of the open loop or of the closed loop with a
//! given gain, as a table on stdout, `spectrum.json` and `spectrum.svg`.

use crate::{equation_of, memory_budget, read_gain, Eq, SpectrumArgs};
use faer::c64;
use flowlqr::bundle::Bundle;
use flowlqr::newton::Equation;
use flowlqr::plot::{scatter_figure, Series};
use flowlqr::spectrum::Spectrum;
use flowlqr::spectrum_report::SpectrumReport;
use flowlqr::system::bundle_spectrum;
use flowlqr::{atomic, Error, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(
    allow_negative_numbers = true,
    after_help = "Shift-invert Arnoldi through constrained saddle-point solves at shifts up the imaginary axis \
from 0 to --omega-max (see docs/solve.md, \"Spectra\"). Every eigenvalue inside the discs listed under \
'certified' was found; one outside them (far up the imaginary axis) may be missed: add --spectrum-shift RE,IM near it."
)]
pub(crate) struct SpectrumCli {
    /// Bundle directory (or its problem.json)
    bundle: PathBuf,
    /// Feedback: K ((m+mc) x n) for control, L (n x p, or p x n) for the filter; without it the open loop
    #[arg(long)]
    k: Option<PathBuf>,
    /// A dynamic controller's directory (Ak.mtx, Bk.mtx, Ck.mtx, as `solve controller` writes it): the spectrum of plant + controller
    #[arg(long, conflicts_with_all = ["k", "equation"])]
    controller: Option<PathBuf>,
    /// Which closed loop: A - B K (control) or A - L C (filter)
    #[arg(long, value_enum, default_value_t = Eq::Control)]
    equation: Eq,
    /// How many eigenvalues to list (rightmost first; a complex pair counts once)
    #[arg(long, default_value_t = 10)]
    count: usize,
    /// Also write spectrum.json and spectrum.svg here
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    spectrum: SpectrumArgs,
    /// Memory for cached factorizations, e.g. 8G, 512M, or a count of factorizations, e.g. 6x (default: 5x, within half the machine's RAM)
    #[arg(long)]
    memory_budget: Option<String>,
    /// Print only the table
    #[arg(long, short)]
    quiet: bool,
}

pub(crate) fn run(cli: &SpectrumCli) -> Result<i32> {
    let opts = cli.spectrum.options()?;
    if cli.count == 0 {
        return Err(Error::Input("--count must be at least 1".into()));
    }
    let budget = memory_budget(cli.memory_budget.as_deref())?;
    // sequential as `solve` runs by default (faer's default pool would spin a
    // second thread for no gain on memory-bound solves)
    faer::set_global_parallelism(faer::Par::Seq);
    if let Some(out) = &cli.out {
        atomic::check_writable(out)?;
    }
    let b = Bundle::load(&cli.bundle)?;
    let s = b.sizes();
    let equation = equation_of(cli.equation);
    let rows = match equation {
        Equation::Control => s.inputs(),
        Equation::Filter => s.p,
    };
    let k = match &cli.k {
        Some(f) => Some(read_gain(
            f,
            if equation == Equation::Control {
                "K"
            } else {
                "L"
            },
            rows,
            s.n(),
        )?),
        None => None,
    };
    if !cli.quiet {
        flowlqr::say!(
            "{}: n = {}, manifold dimension {}",
            b.dir.display(),
            s.n(),
            s.n() - s.np
        );
    }
    let (full, stats) = match &cli.controller {
        Some(dir) => {
            let files = flowlqr::controller::files::ControllerFiles::load(dir, s.inputs(), s.p)?;
            flowlqr::controller::design::bundle_controller_spectrum(&b, &files, &opts, budget)?
        }
        None => bundle_spectrum(&b, k.as_ref(), equation, &opts, budget)?,
    };
    let verdict = full.verdict;
    let unstable = full.describe_unstable();
    let mut sp = full.clone();
    sp.truncate(cli.count);
    let what = match (&cli.k, equation) {
        _ if cli.controller.is_some() => format!(
            "plant + controller {}",
            cli.controller.as_ref().unwrap().display()
        ),
        (None, _) => "open loop".to_string(),
        (Some(f), Equation::Control) => format!("A - B K, K = {}", f.display()),
        (Some(f), Equation::Filter) => format!("A - L C, L = {}", f.display()),
    };
    flowlqr::out_raw!("{}", table(&sp, &what, &unstable));
    if verdict.is_none() {
        flowlqr::say!(
            "warning: {what} uncertified: no unstable eigenvalue found, but the discs leave {} not covered (more --spectrum-shifts or --spectrum-off-axis, or --spectrum-shift RE,IM there)",
            sp.describe_gaps()
        );
    }
    if let Some(dir) = &cli.out {
        atomic::create_dir(dir)?;
        let command = std::env::args().collect::<Vec<_>>().join(" ");
        let rep = SpectrumReport::new(
            &b,
            equation,
            cli.k.as_deref(),
            full,
            cli.count,
            &opts,
            stats,
            &command,
        );
        atomic::write_bytes(&dir.join("spectrum.json"), rep.to_json().as_bytes())?;
        let fig = figure(&sp, &format!("Rightmost eigenvalues: {what}"));
        atomic::write_bytes(&dir.join("spectrum.svg"), fig.svg().as_bytes())?;
        atomic::write_bytes(&dir.join("spectrum.png"), &fig.png())?;
        if !cli.quiet {
            flowlqr::say!("wrote {}", dir.display());
        }
    }
    Ok(0)
}

/// The table printed on stdout.
fn table(sp: &Spectrum, what: &str, unstable: &str) -> String {
    let mut t = format!("# rightmost eigenvalues of the {what}\n");
    t += &format!(
        "{:>3}  {:>14}  {:>15}  {:>9}  {:>14}\n",
        "#", "Re", "Im", "residual", "shift"
    );
    for (i, e) in sp.eigenvalues.iter().enumerate() {
        let im = if e.im != 0.0 {
            format!("±{:.6e}", e.im)
        } else {
            "0".into()
        };
        t += &format!(
            "{:>3}  {:>14.6e}  {:>15}  {:>9.1e}  {:>14}\n",
            i + 1,
            e.re,
            im,
            e.residual.max(1e-16),
            format!("{:.3}{:+.3}i", e.shift[0], e.shift[1])
        );
    }
    t += "# certified discs (every eigenvalue inside was found):";
    for r in &sp.shifts {
        t += &format!(
            " |λ - ({}{:+.3}i)| < {:.3};",
            r.shift[0], r.shift[1], r.radius
        );
    }
    t += "\n";
    t += &format!(
        "# search region: i[0, {:.3}], Re up to {:.3} ({}); the axis covered to depth Re < {:.3}\n",
        sp.region.omega_max, sp.region.re_max, sp.region.source, sp.depth
    );
    if !sp.gaps.is_empty() || !sp.uncovered.is_empty() {
        t += &format!(
            "# not covered (an eigenvalue there may be missed): {}\n",
            sp.describe_gaps()
        );
    }
    match sp.verdict {
        Some(true) => t += "# verdict: stable (no eigenvalue in the right half plane; the search region is covered)\n",
        Some(false) => t += &format!("# verdict: UNSTABLE: {unstable}\n"),
        None => t += "# verdict: UNCERTIFIED (no unstable eigenvalue found, but the search region is not covered)\n",
    }
    t
}

/// The eigenvalues and their conjugates in the complex plane.
fn figure(sp: &Spectrum, title: &str) -> flowlqr::plot::Figure {
    let pts = |f: &dyn Fn(c64) -> bool| -> Vec<(f64, f64)> {
        sp.eigenvalues
            .iter()
            .flat_map(|e| {
                let v = vec![(e.re, e.im), (e.re, -e.im)];
                v.into_iter().filter(|p| p.1 >= 0.0 || e.im != 0.0)
            })
            .filter(|&(re, im)| f(c64::new(re, im)))
            .collect()
    };
    let stable = Series {
        label: "stable".into(),
        points: pts(&|l| l.re <= 0.0),
    };
    let unstable = Series {
        label: "unstable".into(),
        points: pts(&|l| l.re > 0.0),
    };
    scatter_figure(title, &[stable, unstable])
}
