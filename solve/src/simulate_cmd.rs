//! `solve simulate BUNDLE --out DIR [--k K.mtx] [--t-end T] [--dt DT]
//! [--x0 rightmost|random|FILE] [--every N] [--quiet]`: the perturbation of
//! the linearized system in time, open loop and, with `--k`, closed loop
//! `u = -K x`, from the same initial state (see
//! [`flowlqr::simulation`]). Writes `open.csv`, `closed.csv`
//! (`t,energy,u_norm,y1,...,yp`), `simulation.json` and `simulation.svg`
//! (and the same figure as `simulation.png`).

use crate::{memory_budget, read_gain};
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::operator::Operator;
use flowlqr::plot::{stack, time_figure, Series};
use flowlqr::simulation::{self, SimOptions, Trajectory};
use flowlqr::simulation_report::{InitialState, SimulationReport};
use flowlqr::system::{input_matrix, output_matrix_t, with_operator, WithOperator};
use flowlqr::{atomic, mtx, Error, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
#[command(
    allow_negative_numbers = true,
    after_help = "Crank-Nicolson on the index-2 DAE M x' = (A - B K) x + G~ p, 0 = G~^T x with the pressure \
as the Lagrange multiplier of the new time level: second order, A-stable, one factorization per run \
(see docs/solve.md, \"Simulation\"). growth_rate in simulation.json is the least-squares slope of \
ln(energy)/2 over the second half of the run."
)]
pub(crate) struct SimulateCli {
    /// Bundle directory (or its problem.json)
    bundle: PathBuf,
    /// Output directory
    #[arg(long)]
    out: PathBuf,
    /// Feedback K ((m+mc) x n, as `solve` writes it): also simulate the closed loop u = -K x
    #[arg(long)]
    k: Option<PathBuf>,
    /// A dynamic controller's directory (Ak.mtx, Bk.mtx, Ck.mtx, as `solve controller` writes it): the closed loop reads only y = C x; closed.csv gets its state norm |xk| as a last column
    #[arg(long, conflicts_with = "k")]
    controller: Option<PathBuf>,
    /// End time (time units of the bundle)
    #[arg(long, default_value_t = 20.0)]
    t_end: f64,
    /// Time step
    #[arg(long, default_value_t = 0.02)]
    dt: f64,
    /// Initial state: `rightmost` (real part of the open loop's rightmost eigenvector), `random` (projected onto the manifold), or an n x 1 Matrix Market file (projected)
    #[arg(long, default_value = "rightmost")]
    x0: String,
    /// Write every N-th step to the CSV files
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Memory for cached factorizations, e.g. 8G, 512M, or a count of factorizations, e.g. 6x (default: 5x, within half the machine's RAM)
    #[arg(long)]
    memory_budget: Option<String>,
    /// No progress output
    #[arg(long, short)]
    quiet: bool,
}

/// Where the initial state comes from.
#[derive(Clone, Debug)]
enum Start {
    Rightmost,
    Random,
    File(PathBuf),
}

pub(crate) fn run(cli: &SimulateCli) -> Result<i32> {
    let t_all = Instant::now();
    let opts = SimOptions {
        t_end: cli.t_end,
        dt: cli.dt,
        every: cli.every,
    };
    simulation::check(&opts)?;
    let start = match cli.x0.as_str() {
        "rightmost" => Start::Rightmost,
        "random" => Start::Random,
        f => Start::File(PathBuf::from(f)),
    };
    let budget = memory_budget(cli.memory_budget.as_deref())?;
    faer::set_global_parallelism(faer::Par::Seq);
    atomic::check_writable(&cli.out)?;
    let b = Bundle::load(&cli.bundle)?;
    let s = b.sizes();
    let k = match &cli.k {
        Some(f) => Some(read_gain(f, "K", s.inputs(), s.n())?),
        None => None,
    };
    let controller = match &cli.controller {
        Some(d) => Some(flowlqr::controller::files::ControllerFiles::load(
            d,
            s.inputs(),
            s.p,
        )?),
        None => None,
    };
    let x_file = match &start {
        Start::File(f) => Some(read_state(f, s.n())?),
        _ => None,
    };
    atomic::create_dir(&cli.out)?;
    let work = Simulate {
        b: input_matrix(&b),
        ct: output_matrix_t(&b),
        k,
        controller,
        start,
        x_file,
        opts: opts.clone(),
        quiet: cli.quiet,
    };
    let out = with_operator(&b, budget, work)?;
    write_outputs(cli, &b, &opts, &out, t_all.elapsed().as_secs_f64())?;
    if !cli.quiet {
        flowlqr::say!(
            "open loop: growth rate {:.4e}{}; wrote {}",
            out.open.growth_rate,
            out.closed
                .as_ref()
                .map(|c| format!(", closed loop: {:.4e}", c.growth_rate))
                .unwrap_or_default(),
            cli.out.display()
        );
    }
    Ok(0)
}

/// An n x 1 (or 1 x n) state from a Matrix Market file.
fn read_state(f: &Path, n: usize) -> Result<Mat<f64>> {
    let x = mtx::read(f)?.into_dense();
    let x = if x.ncols() == 1 {
        x
    } else {
        x.transpose().to_owned()
    };
    if x.nrows() != n || x.ncols() != 1 {
        return Err(Error::Input(format!(
            "{}: the initial state must be {n} x 1 (the bundle's n), got {} x {}",
            f.display(),
            x.nrows(),
            x.ncols()
        )));
    }
    if x.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
        return Err(Error::Input(format!(
            "{}: the initial state is not finite",
            f.display()
        )));
    }
    Ok(x)
}

struct Simulate {
    b: Mat<f64>,
    ct: Mat<f64>,
    k: Option<Mat<f64>>,
    controller: Option<flowlqr::controller::files::ControllerFiles>,
    start: Start,
    x_file: Option<Mat<f64>>,
    opts: SimOptions,
    quiet: bool,
}

struct Outcome {
    open: Trajectory,
    closed: Option<Trajectory>,
    x0: &'static str,
    /// The eigenvalue behind `rightmost`.
    eigenvalue: Option<[f64; 2]>,
    /// Relative size of the part of the given x0 off the manifold.
    projected_off: f64,
    x0_seconds: f64,
}

impl WithOperator for Simulate {
    type Output = Outcome;
    fn run<O: Operator>(self, op: &mut O, _setup: f64) -> Result<Outcome> {
        let t = Instant::now();
        let (x0, eigenvalue, projected_off, what) = initial_state(op, &self)?;
        let x0_seconds = t.elapsed().as_secs_f64();
        let steps = (self.opts.t_end / self.opts.dt).round().max(1.0) as u64;
        let runs = if self.k.is_some() || self.controller.is_some() {
            2
        } else {
            1
        };
        let pb = if self.quiet {
            ProgressBar::hidden()
        } else {
            let pb =
                ProgressBar::with_draw_target(Some(runs * steps), ProgressDrawTarget::stderr());
            pb.set_style(
                ProgressStyle::with_template("{msg:12} [{bar:40}] {pos}/{len} steps, {eta} left")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            pb
        };
        pb.set_message("open loop");
        let open = simulation::simulate(op, &self.b, None, &self.ct, &x0, &self.opts, &mut |f| {
            pb.set_position((f * steps as f64) as u64)
        })?;
        let closed = match &self.k {
            Some(k) => {
                pb.set_message("closed loop");
                Some(simulation::simulate(
                    op,
                    &self.b,
                    Some(k),
                    &self.ct,
                    &x0,
                    &self.opts,
                    &mut |f| pb.set_position(steps + (f * steps as f64) as u64),
                )?)
            }
            None => match &self.controller {
                Some(c) => {
                    pb.set_message("controller");
                    Some(simulation::simulate_with_controller(
                        op,
                        &self.b,
                        &self.ct,
                        &c.ak,
                        &c.bk,
                        &c.ck,
                        &x0,
                        &self.opts,
                        &mut |f| pb.set_position(steps + (f * steps as f64) as u64),
                    )?)
                }
                None => None,
            },
        };
        pb.finish_and_clear();
        Ok(Outcome {
            open,
            closed,
            x0: what,
            eigenvalue,
            projected_off,
            x0_seconds,
        })
    }
}

/// The initial state on the manifold, `x^T M x = 1`.
#[allow(clippy::type_complexity)]
fn initial_state<O: Operator>(
    op: &mut O,
    w: &Simulate,
) -> Result<(Mat<f64>, Option<[f64; 2]>, f64, &'static str)> {
    let n = op.n();
    match &w.start {
        Start::Rightmost => {
            let (x, l) = simulation::rightmost_state(op)?;
            Ok((x, Some([l.re, l.im]), 0.0, "rightmost"))
        }
        Start::Random => {
            let r = flowlqr::shifts::start_vector(n, 0x5EED_1234);
            let (x, _) = simulation::on_manifold(op, &r)?;
            Ok((x, None, 0.0, "random"))
        }
        Start::File(_) => {
            let (x, off) = simulation::on_manifold(op, w.x_file.as_ref().expect("read"))?;
            Ok((x, None, off, "file"))
        }
    }
}

/// `t,energy,u_norm,y1,...,yp` (and `xk_norm` with a dynamic controller),
/// one row per kept step.
fn csv(tr: &Trajectory, p: usize) -> String {
    let mut s = String::from("t,energy,u_norm");
    for i in 1..=p {
        s += &format!(",y{i}");
    }
    let with_xk = !tr.controller_norm.is_empty();
    if with_xk {
        s += ",xk_norm";
    }
    s.push('\n');
    for i in 0..tr.t.len() {
        s += &format!(
            "{:.10e},{:.10e},{:.10e}",
            tr.t[i], tr.energy[i], tr.u_norm[i]
        );
        for y in &tr.y[i] {
            s += &format!(",{y:.10e}");
        }
        if with_xk {
            s += &format!(",{:.10e}", tr.controller_norm[i]);
        }
        s.push('\n');
    }
    s
}

fn write_outputs(
    cli: &SimulateCli,
    b: &Bundle,
    opts: &SimOptions,
    out: &Outcome,
    total: f64,
) -> Result<()> {
    let p = b.sizes().p;
    let dir = &cli.out;
    // a closed.csv of an earlier run with --k would not match this one
    if out.closed.is_none() && dir.join("closed.csv").exists() {
        std::fs::remove_file(dir.join("closed.csv")).map_err(|source| Error::Io {
            path: dir.join("closed.csv"),
            what: "remove the closed loop of an earlier run".into(),
            source,
        })?;
    }
    atomic::write_bytes(&dir.join("open.csv"), csv(&out.open, p).as_bytes())?;
    if let Some(c) = &out.closed {
        atomic::write_bytes(&dir.join("closed.csv"), csv(c, p).as_bytes())?;
    }
    let x0 = InitialState {
        source: out.x0.into(),
        eigenvalue: out.eigenvalue,
        removed_off_manifold: out.projected_off,
        seconds: out.x0_seconds,
    };
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let rep = SimulationReport::new(
        b,
        cli.k.as_deref().or(cli.controller.as_deref()),
        opts,
        &cli.x0,
        x0,
        &out.open,
        out.closed.as_ref(),
        total,
        &command,
    );
    atomic::write_bytes(&dir.join("simulation.json"), rep.to_json().as_bytes())?;
    let fig = figure(b, out);
    atomic::write_bytes(&dir.join("simulation.svg"), fig.svg().as_bytes())?;
    atomic::write_bytes(&dir.join("simulation.png"), &fig.png())?;
    Ok(())
}

/// Energy (log) over time, open and closed loop, and the first outputs
/// (linear), open and closed loop in panels of their own: the open loop's
/// growth would flatten the closed loop to a line on one scale.
fn figure(b: &Bundle, out: &Outcome) -> flowlqr::plot::Figure {
    let series = |tr: &Trajectory, name: &str, f: &dyn Fn(usize) -> f64| Series {
        label: name.to_string(),
        points: (0..tr.t.len()).map(|i| (tr.t[i], f(i))).collect(),
    };
    let mut energy = vec![series(&out.open, "open loop", &|i| out.open.energy[i])];
    if let Some(c) = &out.closed {
        energy.push(series(c, "closed loop", &|i| c.energy[i]));
    }
    let title = format!("Perturbation energy x^T M x: {}", b.dir.display());
    let mut figs = vec![time_figure(&title, "t", "energy", &energy, true)];
    let p = b.sizes().p.min(3);
    if p > 0 {
        let outputs = |tr: &Trajectory, name: &str| -> Vec<Series> {
            (0..p)
                .map(|j| series(tr, &format!("y{} {name}", j + 1), &|i| tr.y[i][j]))
                .collect()
        };
        figs.push(time_figure(
            "Outputs y = C x, open loop",
            "t",
            "y",
            &outputs(&out.open, "open"),
            false,
        ));
        if let Some(c) = &out.closed {
            figs.push(time_figure(
                "Outputs y = C x, closed loop",
                "t",
                "y",
                &outputs(c, "closed"),
                false,
            ));
        }
    }
    stack(figs)
}
