//! `assemble simulate BUNDLE --out DIR [--k K.mtx] [--t-end T] [--dt DT]
//! [--perturb A] [--vtu-every N] [--quiet]`: the nonlinear flow of a bundle
//! written by `assemble`, from its steady state plus a perturbation, open
//! loop and with the feedback through the boundary control (see
//! `assemble::transient`). Writes `open.csv`, `closed.csv`
//! (`t,energy,drag,lift,q,u1,...,um`), `open.pvd`/`closed.pvd` with `.vtu`
//! snapshots, `simulation.json` and `simulation.svg`.

use assemble::io::simulation_report::{
    NonlinearOptions, NonlinearReport, NonlinearRun, Perturbation, Total, SCHEME,
};
use assemble::linearization::Assembled;
use assemble::linearization3d::Assembled3;
use assemble::transient::{
    reassemble, DynamicController, FlowModel, Law, Model2, Sample, State, Transient,
    TransientOptions,
};
use assemble::transient3d::{reassemble3, Model3};
use clap::Args;
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::operator::Operator;
use flowlqr::system::{with_operator, WithOperator};
use flowlqr::{atomic, Error, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct SimulateArgs {
    /// Bundle written by `assemble` (it has the mesh, the parameters and the steady state)
    bundle: PathBuf,
    /// Output directory
    #[arg(long)]
    out: PathBuf,
    /// Feedback K ((m) x n, as `solve` writes it): also the closed loop u(t) = -K (x(t) - x_w)
    #[arg(long)]
    k: Option<PathBuf>,
    /// A dynamic controller's directory (Ak.mtx, Bk.mtx, Ck.mtx, as `solve controller` writes it): the closed loop reads only the outputs y = C (x - x_w); its state follows the flow's BDF2, eliminated from each step (closed.csv gets xk_norm)
    #[arg(long, conflicts_with = "k")]
    controller: Option<PathBuf>,
    /// End time (time units of the bundle)
    #[arg(long, default_value_t = 5.0)]
    t_end: f64,
    /// Time step
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Relative size of the initial perturbation along the rightmost eigenvector of the linearization (||x0 - x_w||_M = A ||x_w||_M; 0: the steady state itself)
    #[arg(long, default_value_t = 0.01)]
    perturb: f64,
    /// Write a .vtu snapshot every N steps (0: none)
    #[arg(long, default_value_t = 0)]
    vtu_every: usize,
    /// Newton iterations per time step at most
    #[arg(long, default_value_t = 4)]
    max_newton: usize,
    /// No progress output
    #[arg(long, short)]
    quiet: bool,
}

/// The rightmost eigenvector of the bundle's linearization (on the manifold,
/// M-normalized) and its eigenvalue.
struct Rightmost;

impl WithOperator for Rightmost {
    type Output = (Mat<f64>, faer::c64);
    fn run<O: Operator>(self, op: &mut O, _s: f64) -> Result<Self::Output> {
        flowlqr::simulation::rightmost_state(op)
    }
}

pub fn run(a: &SimulateArgs) -> Result<()> {
    let t_all = Instant::now();
    check_args(a)?;
    faer::set_global_parallelism(faer::Par::Seq);
    atomic::check_writable(&a.out)?;
    let b = Bundle::load(&a.bundle)?;
    let s = b.sizes();
    let k = match &a.k {
        Some(f) => Some(read_k(f, s.inputs(), s.n())?),
        None => None,
    };
    let controller = match &a.controller {
        Some(d) => {
            let f = flowlqr::controller::files::ControllerFiles::load(d, s.inputs(), s.p)?;
            Some(DynamicController {
                ak: f.ak,
                bk: f.bk,
                ck: f.ck,
                ct: flowlqr::system::output_matrix_t(&b),
            })
        }
        None => None,
    };
    atomic::create_dir(&a.out)?;
    remove_old_snapshots(&a.out)?;
    let say = |m: String| {
        if !a.quiet {
            flowlqr::say!("{m}");
        }
    };
    say(format!(
        "{}: steady state again from mesh.msh and problem.json",
        b.dir.display()
    ));
    let problem = Problem::load(&b)?;
    let model = problem.model()?;
    let tr = Transient::new(model.as_ref());
    let xw_norm = tr.steady_norm();
    let (x0, eigenvalue) = initial_state(a, &b, &tr)?;
    if let Some(l) = eigenvalue {
        say(format!(
            "perturbation {:.1e} along the rightmost eigenvector (λ = {:.4} ± {:.4}i)",
            a.perturb,
            l[0],
            l[1].abs()
        ));
    }
    let opts = TransientOptions {
        t_end: a.t_end,
        dt: a.dt,
        max_newton: a.max_newton,
        newton_tol: 1e-10 * problem.free_scale(),
    };
    let mut runs = vec![("open", Law::Open)];
    if let Some(k) = &k {
        runs.push(("closed", Law::Static(k)));
    }
    if let Some(c) = &controller {
        runs.push(("closed", Law::Dynamic(c)));
    }
    let steps = (a.t_end / a.dt).round().max(1.0) as u64;
    let pb = progress(a.quiet, steps * runs.len() as u64);
    let mut results = Vec::new();
    for (r, (name, kr)) in runs.iter().enumerate() {
        pb.set_message(format!("{name} loop"));
        let at = |i: usize| pb.set_position(r as u64 * steps + i as u64);
        results.push(run_one(
            a,
            &problem,
            &tr,
            name,
            &x0,
            *kr,
            &opts,
            s.inputs(),
            &at,
        )?);
    }
    pb.finish_and_clear();
    if k.is_none() && controller.is_none() && a.out.join("closed.csv").exists() {
        let _ = std::fs::remove_file(a.out.join("closed.csv"));
    }
    write_report(
        a,
        &b,
        &results,
        eigenvalue,
        xw_norm,
        t_all.elapsed().as_secs_f64(),
    )?;
    for r in &results {
        let smp = &r.samples;
        let (e0, e1) = (smp[0].energy, smp.last().map_or(0.0, |s| s.energy));
        say(format!(
            "{} loop: energy of the deviation {e0:.3e} -> {e1:.3e}",
            r.name
        ));
    }
    say(format!("wrote {}", a.out.display()));
    failure_of(a, &results)
}

/// The options that no work can start without.
fn check_args(a: &SimulateArgs) -> Result<()> {
    if !(a.dt > 0.0 && a.dt.is_finite() && a.t_end > 0.0 && a.t_end.is_finite()) {
        return Err(Error::Input(format!(
            "--dt and --t-end must be positive, got {} and {}",
            a.dt, a.t_end
        )));
    }
    if !(a.perturb >= 0.0 && a.perturb.is_finite()) || a.max_newton == 0 {
        return Err(Error::Input(format!(
            "--perturb must be >= 0 and --max-newton >= 1, got {} and {}",
            a.perturb, a.max_newton
        )));
    }
    Ok(())
}

/// The initial state: the steady state, perturbed along the rightmost
/// eigenvector of the linearization so that `||x0 - x_w||_M = A ||x_w||_M`
/// (`A` = `--perturb`), with that eigenvalue.
fn initial_state(
    a: &SimulateArgs,
    b: &Bundle,
    tr: &Transient<'_>,
) -> Result<(State, Option<[f64; 2]>)> {
    if a.perturb <= 0.0 {
        return Ok((tr.steady(), None));
    }
    let (v, l) = with_operator(b, flowlqr::MemoryBudget::planned(), Rightmost)?;
    let scale = a.perturb * tr.steady_norm();
    let dx: Vec<f64> = (0..v.nrows()).map(|i| scale * v[(i, 0)]).collect();
    Ok((tr.perturbed(&dx), Some([l.re, l.im])))
}

/// The progress bar over all steps of all runs (hidden with `--quiet`).
fn progress(quiet: bool, steps: u64) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(steps), ProgressDrawTarget::stderr());
    pb.set_style(
        ProgressStyle::with_template("{msg:12} [{bar:40}] {pos}/{len} steps, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb
}

/// One run (`open`, or `closed` with the gain `k`) from `x0`: its samples
/// in `NAME.csv` and snapshots in `NAME.pvd`, also when it fails mid-way
/// (the step's Newton, a blow-up: the failure is recorded); files that
/// cannot be written stop everything.
#[allow(clippy::too_many_arguments)]
fn run_one(
    a: &SimulateArgs,
    problem: &Problem,
    tr: &Transient<'_>,
    name: &str,
    x0: &State,
    law: Law<'_>,
    opts: &TransientOptions,
    inputs: usize,
    at: &dyn Fn(usize),
) -> Result<Run> {
    let t = Instant::now();
    let mut samples: Vec<Sample> = Vec::new();
    let mut snaps: Vec<(f64, String)> = Vec::new();
    let mut i = 0usize;
    let outcome = tr.run_law(x0, law, opts, &mut |smp, st| {
        if a.vtu_every > 0 && i % a.vtu_every == 0 {
            let f = format!("{name}_{:05}.vtu", i);
            problem.write_vtu(st, &a.out.join(&f))?;
            snaps.push((smp.t, f));
        }
        samples.push(smp.clone());
        at(i);
        i += 1;
        Ok(())
    });
    let failure = match outcome {
        Ok(()) => None,
        Err(e @ Error::Numerical(_)) if !samples.is_empty() => Some(e.to_string()),
        Err(e) => return Err(e),
    };
    atomic::write_bytes(
        &a.out.join(format!("{name}.csv")),
        csv(&samples, inputs).as_bytes(),
    )?;
    if !snaps.is_empty() {
        atomic::write_bytes(&a.out.join(format!("{name}.pvd")), pvd(&snaps).as_bytes())?;
    }
    Ok(Run {
        name: name.to_string(),
        samples,
        seconds: t.elapsed().as_secs_f64(),
        failure,
    })
}

/// The command's end: an error naming the run that stopped early, where
/// and why, and where its samples are.
fn failure_of(a: &SimulateArgs, results: &[Run]) -> Result<()> {
    match results.iter().find(|r| r.failure.is_some()) {
        Some(r) => Err(Error::Numerical(format!(
            "{} loop stopped at t = {:.4} of {}: {} (what it computed is in {})",
            r.name,
            r.samples.last().map_or(0.0, |s| s.t),
            a.t_end,
            r.failure.as_deref().unwrap_or(""),
            a.out.join(format!("{}.csv", r.name)).display()
        ))),
        None => Ok(()),
    }
}

/// One run of the simulation: its samples, and why it stopped early.
struct Run {
    name: String,
    samples: Vec<Sample>,
    seconds: f64,
    failure: Option<String>,
}

/// Snapshots of an earlier run in `dir` (`open_NNNNN.vtu`, `closed_NNNNN.vtu`,
/// the `.pvd` files) would mix with this run's: remove them.
fn remove_old_snapshots(dir: &Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let snap = ["open_", "closed_"].iter().any(|p| {
            name.strip_prefix(p)
                .and_then(|r| r.strip_suffix(".vtu"))
                .is_some_and(|n| !n.is_empty() && n.bytes().all(|c| c.is_ascii_digit()))
        });
        if snap || name == "open.pvd" || name == "closed.pvd" {
            std::fs::remove_file(e.path()).map_err(|source| Error::Io {
                path: e.path(),
                what: "remove a snapshot of an earlier run".into(),
                source,
            })?;
        }
    }
    Ok(())
}

/// The problem behind the bundle, assembled again on its mesh: on
/// triangles or on tetrahedra (`problem.json`'s `dimension`).
enum Problem {
    Plane(Assembled),
    Space(Assembled3),
}

impl Problem {
    fn load(b: &Bundle) -> Result<Problem> {
        let dim = b.manifest.extra.get("dimension").and_then(|v| v.as_u64());
        Ok(if dim == Some(3) {
            Problem::Space(reassemble3(b, &mut |_| {})?)
        } else {
            Problem::Plane(reassemble(b, &mut |_| {})?)
        })
    }

    fn model(&self) -> Result<Box<dyn FlowModel + '_>> {
        Ok(match self {
            Problem::Plane(a) => Box::new(Model2::new(a)),
            Problem::Space(a) => Box::new(Model3::new(a)?),
        })
    }

    /// A size of the steady residual's free rows, for the Newton tolerance.
    fn free_scale(&self) -> f64 {
        let u = match self {
            Problem::Plane(a) => &a.flow.u,
            Problem::Space(a) => &a.flow.u,
        };
        u.iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0)
    }

    /// Velocity, pressure, concentration and the velocity deviation on the
    /// P2 nodes (quadratic triangles or tetrahedra).
    fn write_vtu(&self, st: &State, path: &Path) -> Result<()> {
        let dev = |w: &[f64]| -> Vec<f64> { st.u.iter().zip(w).map(|(x, y)| x - y).collect() };
        match self {
            Problem::Plane(a) => assemble::output::write_fields(
                &a.space,
                &st.u,
                &st.p,
                &st.c,
                Some(("deviation", &dev(&a.flow.u))),
                &[],
                path,
            ),
            Problem::Space(a) => assemble::output3d::write_fields3(
                &a.space,
                &st.u,
                &st.p,
                &st.c,
                Some(("deviation", &dev(&a.flow.u))),
                path,
            ),
        }
    }
}

/// The feedback `--k` (`m x n` as `solve` writes it, or `n x m`).
fn read_k(f: &Path, rows: usize, n: usize) -> Result<Mat<f64>> {
    flowlqr::format::gain::read(f, "K", rows, n)
}

fn csv(samples: &[Sample], m: usize) -> String {
    let mut s = String::from("t,energy,drag,lift,q");
    for i in 1..=m {
        s += &format!(",u{i}");
    }
    let with_xk = samples.first().is_some_and(|p| p.xk_norm.is_some());
    if with_xk {
        s += ",xk_norm";
    }
    s.push('\n');
    for p in samples {
        s += &format!(
            "{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}",
            p.t, p.energy, p.drag, p.lift, p.q
        );
        for u in &p.u {
            s += &format!(",{u:.10e}");
        }
        if with_xk {
            s += &format!(",{:.10e}", p.xk_norm.unwrap_or(f64::NAN));
        }
        s.push('\n');
    }
    s
}

fn pvd(snaps: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n",
    );
    for (t, f) in snaps {
        s += &format!("    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{f}\"/>\n");
    }
    s += "  </Collection>\n</VTKFile>\n";
    s
}

fn write_report(
    a: &SimulateArgs,
    b: &Bundle,
    results: &[Run],
    eigenvalue: Option<[f64; 2]>,
    xw_norm: f64,
    total: f64,
) -> Result<()> {
    let par = &b.manifest.parameters;
    let cylinder = par.get("geometry").and_then(|v| v.as_str()) == Some("cylinder");
    let u_mean = par
        .get("inflow_peak")
        .and_then(|v| v.as_f64())
        .unwrap_or(1.0)
        * 2.0
        / 3.0;
    let dfg = cylinder.then_some((u_mean, 2.0 * assemble::cylinder::R));
    let runs = results
        .iter()
        .map(|r| {
            let run = NonlinearRun::of(&r.samples, r.seconds, r.failure.clone(), dfg);
            (r.name.clone(), run)
        })
        .collect();
    let rep = NonlinearReport {
        header: flowlqr::report::Header::new(
            "flowlqr assemble simulate",
            env!("CARGO_PKG_VERSION"),
            &std::env::args().collect::<Vec<_>>().join(" "),
            &b.dir,
        ),
        feedback: a
            .k
            .as_ref()
            .or(a.controller.as_ref())
            .map(|f| f.display().to_string()),
        scheme: SCHEME,
        options: NonlinearOptions {
            t_end: a.t_end,
            dt: a.dt,
            perturb: a.perturb,
            vtu_every: a.vtu_every,
            max_newton: a.max_newton,
        },
        perturbation: Perturbation {
            direction: if a.perturb > 0.0 {
                "rightmost eigenvector"
            } else {
                "none"
            },
            eigenvalue,
            steady_norm_m: xw_norm,
        },
        runs,
        seconds: Total { total },
        peak_memory_bytes: flowlqr::report::peak_rss_bytes(),
    };
    atomic::write_bytes(&a.out.join("simulation.json"), rep.to_json().as_bytes())?;
    let fig = figure(b, results);
    atomic::write_bytes(&a.out.join("simulation.svg"), fig.svg().as_bytes())?;
    atomic::write_bytes(&a.out.join("simulation.png"), &fig.png())
}

fn figure(b: &Bundle, results: &[Run]) -> flowlqr::plot::Figure {
    use flowlqr::plot::{stack, time_figure, Series};
    let ser = |name: &str, smp: &[Sample], f: &dyn Fn(&Sample) -> f64| Series {
        label: name.to_string(),
        points: smp.iter().map(|s| (s.t, f(s))).collect(),
    };
    let energy: Vec<Series> = results
        .iter()
        .map(|r| ser(&format!("{} loop", r.name), &r.samples, &|x| x.energy))
        .collect();
    let lift: Vec<Series> = results
        .iter()
        .map(|r| ser(&format!("{} loop", r.name), &r.samples, &|x| x.lift))
        .collect();
    let mut control = Vec::new();
    for Run {
        name: n,
        samples: s,
        ..
    } in results
    {
        for j in 0..s.first().map_or(0, |x| x.u.len()) {
            control.push(ser(&format!("u{} {n}", j + 1), s, &|x| x.u[j]));
        }
    }
    let mut figs = vec![
        time_figure(
            &format!(
                "Energy of the deviation from the steady state: {}",
                b.dir.display()
            ),
            "t",
            "energy",
            &energy,
            true,
        ),
        time_figure("Lift", "t", "lift", &lift, false),
    ];
    if !control.is_empty() {
        figs.push(time_figure("Control", "t", "u", &control, false));
    }
    stack(figs)
}
