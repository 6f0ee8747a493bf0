//! `solve`: load a bundle and compute the LQR feedback by RADI or the
//! generalized low-rank Cholesky-factor Newton-ADI method (seed paper,
//! Algorithm 1). A thin layer over the `flowlqr` library: options,
//! progress, output files.
#![recursion_limit = "256"]

use clap::{Parser, ValueEnum};
use faer::{c64, Mat};
use flowlqr::bundle::Bundle;
use flowlqr::newton::{Equation, Event, NewtonForm, NewtonOptions, ShiftSource};
use flowlqr::plot::{log_figure, Series};
use flowlqr::radi_shifts::RadiShiftRule;
use flowlqr::solve_report::{ReportContext, SolveReport, SolveSummary};
use flowlqr::spectrum::SpectrumOptions;
use flowlqr::system::{Initial, Method, SolveOptions, SolveOutcome, StartOptions};
use flowlqr::MemoryBudget;
use flowlqr::{atomic, mtx, Error, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

mod controller_cmd;
mod distributed;
mod simulate_cmd;
mod spectrum_cmd;
use solve::study;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum Eq {
    /// The control side: the LQR feedback K (m x n) and the closed loop A - B K (equation A^T X M + M X A - M X B B^T X M + λ C^T C = 0)
    Control,
    /// The filter side: the observer gain L (n x p) and the closed loop A - L C (dual equation A Y M + M Y A^T - M Y C^T C Y M + λ B B^T = 0)
    Filter,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Form {
    /// Solve for the update X_m - X_{m-1}; right-hand side: the Riccati residual
    Residual,
    /// Solve for X_m (the paper's Algorithm 1)
    Kleinman,
}

#[derive(Clone, Copy, Debug, PartialEq, ValueEnum)]
enum MethodArg {
    /// RADI unless --k0 or an option only Newton-ADI has is given (or --no-spectra with a bundle's K0)
    Auto,
    /// Newton-ADI: a Lyapunov equation by low-rank ADI per Newton step
    Newton,
    /// RADI: the Riccati equation in one sweep of low-rank updates (from zero or the Bernoulli feedback)
    Radi,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum RadiShiftsArg {
    /// Residual Hamiltonian shifts (Benner, Bujanović, Kürschner, Saak 2018, Sec. 4.3)
    Hamiltonian,
    /// Penzl's shifts (--num-shifts, --arnoldi-plus/-minus), cycled
    Penzl,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum InitialArg {
    /// Start from zero; where that fails (an unstable open loop), from the Bernoulli feedback that mirrors the unstable eigenvalues found (for Newton-ADI, a RADI feedback where that is not enough)
    Bernoulli,
    /// Start from zero; refuse an unstable open loop
    Zero,
}

/// How the rightmost eigenvalues are searched (shared by `solve` and `solve spectrum`).
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct SpectrumArgs {
    /// Shift-invert shifts cover the imaginary axis from 0 to this frequency (time units of the bundle) [default: a bound on |Im λ| for Re λ >= 0 from the numerical range of the pencil on the hidden manifold, per spectrum]
    #[arg(long, allow_negative_numbers = true)]
    omega_max: Option<f64>,
    /// At most this many shifts along the imaginary axis (centred right of it), the first pass and those that fill its gaps (each a factorization)
    #[arg(long, default_value_t = 24)]
    spectrum_shifts: usize,
    /// At most this many shifts off the axis, where the discs along it leave a part of the search region right of it uncovered (each a complex factorization)
    #[arg(long, default_value_t = 8)]
    spectrum_off_axis: usize,
    /// Krylov dimension per shift
    #[arg(long, default_value_t = 30)]
    spectrum_krylov: usize,
    /// A shift of the walk up the axis moves to one whose factorization RADI or ADI left in the cache (no factorization of its own) within this many times the radius its disc is expected to have (0: never)
    #[arg(long, default_value_t = flowlqr::spectrum::CACHED_REACH)]
    spectrum_cached_reach: f64,
    /// How far right of the imaginary axis the shifts that walk up it go, in axis chords they are expected to certify (0: on the axis, as before 2026-12-22)
    #[arg(long, default_value_t = flowlqr::spectrum::OFFSET)]
    spectrum_offset: f64,
    /// Extra shift `re,im` (or `re`) near an eigenvalue the default shifts may miss; repeatable
    #[arg(long = "spectrum-shift", value_name = "RE,IM")]
    spectrum_shift: Vec<String>,
    /// Accept an eigenpair when its relative residual in the pencil is below this
    #[arg(long, default_value = "1e-8")]
    spectrum_tol: f64,
    /// Independent computations at once, one thread each (1 or 2): two shift-invert runs of a spectrum, Penzl's two Arnoldi processes, the open loop's search region beside the Riccati iteration [default: 2 when the machine has two cores]
    #[arg(long)]
    lanes: Option<usize>,
}

impl SpectrumArgs {
    pub(crate) fn options(&self) -> Result<SpectrumOptions> {
        if let Some(w) = self.omega_max {
            if !(w >= 0.0 && w.is_finite()) {
                return Err(Error::Input(format!("--omega-max must be >= 0, got {w}")));
            }
        }
        if self.spectrum_shifts == 0 {
            return Err(Error::Input("--spectrum-shifts must be at least 1".into()));
        }
        if self.spectrum_krylov < 2 {
            return Err(Error::Input("--spectrum-krylov must be at least 2".into()));
        }
        if !(self.spectrum_cached_reach >= 0.0 && self.spectrum_cached_reach.is_finite()) {
            return Err(Error::Input(format!(
                "--spectrum-cached-reach must be >= 0, got {}",
                self.spectrum_cached_reach
            )));
        }
        if !(self.spectrum_offset >= 0.0 && self.spectrum_offset <= 10.0) {
            return Err(Error::Input(format!(
                "--spectrum-offset must be in [0, 10], got {}",
                self.spectrum_offset
            )));
        }
        if !(self.spectrum_tol > 0.0 && self.spectrum_tol < 1.0) {
            return Err(Error::Input(format!(
                "--spectrum-tol must be in (0, 1), got {}",
                self.spectrum_tol
            )));
        }
        let mut extra = Vec::new();
        for t in &self.spectrum_shift {
            let parts: Vec<&str> = t.split(',').map(str::trim).collect();
            let num = |x: &str| x.parse::<f64>().ok().filter(|v| v.is_finite());
            let q = match parts.as_slice() {
                [re] => num(re).map(|re| c64::new(re, 0.0)),
                [re, im] => num(re).zip(num(im)).map(|(re, im)| c64::new(re, im)),
                _ => None,
            };
            extra.push(q.ok_or_else(|| {
                Error::Input(format!("--spectrum-shift: cannot read '{t}' (e.g. 0,4.4)"))
            })?);
        }
        Ok(SpectrumOptions {
            krylov: self.spectrum_krylov,
            omega_max: self.omega_max,
            max_shifts: self.spectrum_shifts,
            max_off_axis: self.spectrum_off_axis,
            offset: self.spectrum_offset,
            region: Default::default(),
            known_region: None,
            extra_shifts: extra,
            cached_reach: self.spectrum_cached_reach,
            tol: self.spectrum_tol,
            keep_vectors: false,
            lanes: self.lanes()?,
        })
    }

    /// `--lanes`, checked, or its default.
    pub(crate) fn lanes(&self) -> Result<usize> {
        match self.lanes {
            None => Ok(SpectrumOptions::default().lanes),
            Some(n @ 1..=2) => Ok(n),
            Some(n) => Err(Error::Input(format!("--lanes must be 1 or 2, got {n}"))),
        }
    }
}

/// `solve [BUNDLE --out DIR ...] | solve <COMMAND>`: the plain solve takes the
/// top-level arguments, `study` and `spectrum` are subcommands.
#[derive(Parser, Debug)]
#[command(
    name = "solve",
    version,
    allow_negative_numbers = true,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    about = "Riccati feedback K (u = -K x) of a bundle: RADI (default) or low-rank Newton-ADI on the index-2 saddle point",
    after_help = "Example: solve matrices/reactor-tiny --out out/tiny-K\n\
Outputs in DIR: K.mtx (control) or L.mtx (filter), report.json, convergence.svg and .png (newton.svg: \
the same figure under its old name); with several λ one subdirectory lambda_<L> each and summary.json.\n\
The last line of each λ says the method, its start, how it ended and the closed loop's verdict.\n\
`solve spectrum BUNDLE [--k K.mtx]` prints the rightmost eigenvalues (see docs/solve.md).\n\
`solve study STUDY.json --out DIR` runs a batch study (see docs/study.md).\n\
Exit codes: 0 converged and the closed loop stable (or uncertified, with a warning), 1 a tolerance was not \
reached or the closed loop is unstable (results still written), 2 bad input."
)]
struct Top {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    solve: Cli,
    #[command(flatten)]
    lu: distributed::LuArgs,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Run a batch study (assemble each set once, solve for every λ, ADI-tolerance study) and write reports, figures and results.md
    Study(StudyCli),
    /// Rightmost finite eigenvalues of a bundle's pencil on the hidden manifold (open loop, or closed loop with --k)
    Spectrum(spectrum_cmd::SpectrumCli),
    /// The LQG compensator from measurements: both Riccati equations, the LQG characteristic values and the reduced controller by LQG balanced truncation (Ak.mtx, Bk.mtx, Ck.mtx, K.mtx, L.mtx, controller.json), with the verdict of plant + controller
    Controller(controller_cmd::ControllerCli),
    /// The linearized system in time (Crank-Nicolson on the index-2 DAE), open loop and with --k closed loop: open.csv, closed.csv, simulation.json, simulation.svg
    Simulate(simulate_cmd::SimulateCli),
}

/// The plain solve: `solve BUNDLE --out DIR [options]`.
#[derive(clap::Args, Debug)]
struct Cli {
    /// Bundle directory (or its problem.json)
    #[arg(required = true)]
    bundle: Option<PathBuf>,
    /// Output directory (not needed with --check)
    #[arg(long, required_unless_present = "check")]
    out: Option<PathBuf>,
    /// Output weight λ of the cost 1/2 ∫ λ|y|² + |u|² dt (eq. 2.18); a comma list solves for each, reusing factorizations
    #[arg(long, default_value = "1", value_delimiter = ',')]
    lambda: Vec<f64>,
    /// Newton stops when ||K_m - K_{m-1}||_F / ||K_m||_F < T (the paper's criterion)
    #[arg(long, default_value = "1e-8")]
    newton_tol: f64,
    /// Stop when the normalized Riccati residual is below T: RADI's only criterion (default 1e-10); Newton-ADI stops at it besides --newton-tol (default: not used)
    #[arg(long)]
    residual_tol: Option<f64>,
    /// ADI stops when its residual norm, relative to the initial one, is below T
    #[arg(long, default_value = "1e-7")]
    adi_tol: f64,
    /// At most this many Newton steps per λ
    #[arg(long, default_value_t = 30)]
    max_newton: usize,
    /// At most this many ADI steps per Newton step
    #[arg(long, default_value_t = 1000)]
    max_adi: usize,
    /// Initial feedback K0 (Matrix Market, (m+mc) x n; for the filter p x n or n x p); overrides the bundle's K0
    #[arg(long)]
    k0: Option<PathBuf>,
    /// Ignore the bundle's K0
    #[arg(long, conflicts_with = "k0")]
    no_k0: bool,
    /// Which Riccati equation
    #[arg(long, value_enum, default_value_t = Eq::Control)]
    equation: Eq,
    /// Shifts: `penzl` (heuristic from Ritz values), `projection` (self-generating), or a file of `re [im]` lines
    #[arg(long, default_value = "penzl")]
    shifts: String,
    /// Number of Penzl shifts
    #[arg(long, default_value_t = 12)]
    num_shifts: usize,
    /// Arnoldi steps with M^-1 A (Penzl)
    #[arg(long, default_value_t = 50)]
    arnoldi_plus: usize,
    /// Arnoldi steps with A^-1 M (Penzl)
    #[arg(long, default_value_t = 25)]
    arnoldi_minus: usize,
    /// Memory for cached factorizations, never exceeded, e.g. 8G, 512M, or as a count of factorizations, e.g. 6x (default: 5x, room for 5 real factorizations of this system, a complex one counting its size, about 2.5, at least 512M, within half the machine's RAM; with Newton-ADI room for all its --num-shifts Penzl shifts and the final check's); the algorithms plan with it (RADI never factors an evicted shift again, Newton-ADI keeps the leading Penzl shifts that fit, the spectrum runs two lanes only when two complex factorizations fit); the working set comes on top and is reported
    #[arg(long)]
    memory_budget: Option<String>,
    /// Also write the low-rank factor Z of the last Newton step (Z.mtx, X = Z Z^T); implies --newton-form kleinman
    #[arg(long)]
    write_z: bool,
    /// Plain Newton steps: no line search on the Riccati residual
    #[arg(long)]
    no_line_search: bool,
    /// Forcing bound η_max of inexact Newton: step m stops ADI once the Lyapunov residual is below min(η_max, r) ||R(X_{m-1})|| (r: normalized Riccati residual), never tighter than --adi-tol
    #[arg(long, default_value_t = 0.1)]
    forcing: f64,
    /// Exact Newton as in the paper's Algorithm 1: every step runs ADI to --adi-tol
    #[arg(long)]
    no_inexact: bool,
    /// What each Newton step solves for: `residual` (the update, right-hand side the low-rank Riccati residual; the residual keeps falling below --adi-tol) or `kleinman` (X itself, the paper's Algorithm 1)
    #[arg(long, value_enum, default_value_t = Form::Residual)]
    newton_form: Form,
    /// Threads for factorizations and dense kernels (default 1: on two cores
    /// faer's parallel kernels were slower for every bundle measured, see
    /// scripts/bench_solve.sh)
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// How K0 is found when neither --k0 nor the bundle gives one
    #[arg(long, value_enum, default_value_t = InitialArg::Bernoulli)]
    initial: InitialArg,
    /// The algorithm: RADI (which ignores a bundle's K0 and refuses --k0: it needs the X0 behind a K0; it stops at --residual-tol, default 1e-10), Newton-ADI, or auto: RADI unless --k0 or an option only Newton has is given, or --no-spectra leaves a bundle's K0 the only start (see docs/solve.md)
    #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
    method: MethodArg,
    /// Options given on the command line that only Newton-ADI uses (filled after parsing)
    #[arg(skip)]
    newton_only: Vec<&'static str>,
    /// RADI's shifts: residual Hamiltonian shifts, one per step (a shift already factorized is reused when within --radi-shift-reuse), or Penzl's shifts cycled
    #[arg(long, value_enum, default_value_t = RadiShiftsArg::Hamiltonian)]
    radi_shifts: RadiShiftsArg,
    /// Use Penzl's or an earlier shift (already factorized) instead of a residual Hamiltonian shift within this distance |ln c - ln q| (0: a factorization per new shift, as M-M.E.S.S.; inf: only Penzl's shifts)
    #[arg(long, default_value_t = 1.2)]
    radi_shift_reuse: f64,
    /// Columns of the solution factor the residual Hamiltonian is projected onto (0: six times the residual's)
    #[arg(long, default_value_t = 0)]
    radi_history: usize,
    /// Compute no spectra (no Bernoulli start, no closed-loop check)
    #[arg(long)]
    no_spectra: bool,
    #[command(flatten)]
    spectrum: SpectrumArgs,
    /// Only load, validate and summarize the bundle (on stdout; no --out needed)
    #[arg(long)]
    check: bool,
    /// No progress output (for scripts)
    #[arg(long, short)]
    quiet: bool,
}

/// A gain file (see [`flowlqr::format::gain::read`]).
pub(crate) fn read_gain(f: &Path, name: &str, rows: usize, n: usize) -> Result<Mat<f64>> {
    flowlqr::format::gain::read(f, name, rows, n)
}

fn fmt_lambda(l: f64) -> String {
    let s = format!("{l}");
    s.replace('+', "")
}

/// The run of `solve BUNDLE --out DIR`: options checked before the bundle
/// is read, then load, Newton for each λ, outputs.
fn run(cli: &Cli) -> Result<i32> {
    let spectrum = check_options(cli)?;
    if let (Some(out), false) = (&cli.out, cli.check) {
        atomic::check_writable(out)?;
    }
    let t_all = Instant::now();
    let bundle = cli
        .bundle
        .as_ref()
        .ok_or_else(|| Error::Input("a bundle is required: solve BUNDLE --out DIR".into()))?;
    let b = Bundle::load(bundle)?;
    let load_seconds = t_all.elapsed().as_secs_f64();
    for w in b.warnings() {
        flowlqr::say!("warning: {w}");
    }
    if cli.check {
        flowlqr::out_raw!("{}", b.summary());
        return Ok(0);
    }
    if !cli.quiet {
        flowlqr::say_raw!("{}", b.summary());
    }
    let out_dir = cli
        .out
        .clone()
        .ok_or_else(|| Error::Input("--out DIR is required (except with --check)".into()))?;
    let equation = equation_of(cli.equation);
    let sopts = solve_options(cli, &b, equation, spectrum)?;
    faer::set_global_parallelism(match std::num::NonZeroUsize::new(cli.threads) {
        Some(t) if t.get() > 1 => faer::Par::rayon(t.get()),
        _ => faer::Par::Seq,
    });
    atomic::create_dir(&out_dir)?;
    clear_earlier_results(&out_dir, &cli.lambda, cli.quiet)?;
    let method = sopts.method_for(&b);
    let progress = Progress::new(cli, method);
    let outcomes = flowlqr::system::solve(&b, &sopts, &mut |e| progress.event(e))?;
    let (opts, start, budget) = (&sopts.riccati, &sopts.start_for(&b), sopts.budget_for(&b));
    progress.pb.finish_and_clear();
    let mut code = 0;
    let multi = cli.lambda.len() > 1;
    for (l, out) in cli.lambda.iter().zip(&outcomes) {
        let dir = if multi {
            out_dir.join(format!("lambda_{}", fmt_lambda(*l)))
        } else {
            out_dir.clone()
        };
        atomic::create_dir(&dir)?;
        write_outputs(
            cli,
            &opts,
            &start,
            &b,
            &dir,
            *l,
            equation,
            out,
            load_seconds,
            budget,
            t_all,
        )?;
        code = code.max(summarize(cli, *l, out, &dir));
    }
    if multi {
        write_summary(&out_dir, &cli.lambda, &outcomes, load_seconds, t_all)?;
    }
    Ok(code)
}

/// The files a run writes into its directory.
const RESULT_FILES: [&str; 8] = [
    "K.mtx",
    "L.mtx",
    "Z.mtx",
    "report.json",
    "convergence.svg",
    "convergence.png",
    "newton.svg",
    "summary.json",
];

/// Results of an earlier run in `dir` (another λ list, another equation)
/// are removed before this run writes, with a notice, so that no stale
/// `K.mtx` or `report.json` ever sits beside new results. Only the files a
/// run writes are touched (and `lambda_<L>` folders left empty by that).
fn clear_earlier_results(dir: &Path, lambdas: &[f64], quiet: bool) -> Result<()> {
    let mut removed = Vec::new();
    let remove_in = |d: &Path, removed: &mut Vec<String>| -> Result<()> {
        for f in RESULT_FILES {
            let p = d.join(f);
            if p.is_file() {
                std::fs::remove_file(&p)
                    .map_err(|e| Error::io(&p, "cannot remove an earlier result", e))?;
                removed.push(p.strip_prefix(dir).unwrap_or(&p).display().to_string());
            }
        }
        Ok(())
    };
    remove_in(dir, &mut removed)?;
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, "cannot list", e))?;
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        if p.is_dir() && name.starts_with("lambda_") {
            remove_in(&p, &mut removed)?;
            let _ = std::fs::remove_dir(&p); // only if now empty
        }
    }
    if !removed.is_empty() && !quiet {
        flowlqr::say!(
            "note: {} held results of an earlier run, removed before writing the new ones (λ = {}): {}",
            dir.display(),
            lambdas.iter().map(|l| l.to_string()).collect::<Vec<_>>().join(","),
            removed.join(", ")
        );
    }
    Ok(())
}

/// `summary.json` of a run over several λ: one row per λ (its folder, status,
/// steps, residual, stability, its own time) and the totals.
fn write_summary(
    dir: &Path,
    lambdas: &[f64],
    outcomes: &[SolveOutcome],
    load_seconds: f64,
    t_all: Instant,
) -> Result<()> {
    let ctx = ReportContext {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        load_seconds,
        total_seconds: t_all.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let sum = SolveSummary::new(
        lambdas,
        outcomes,
        &|l| format!("lambda_{}", fmt_lambda(l)),
        &ctx,
    );
    atomic::write_bytes(&dir.join("summary.json"), sum.to_json().as_bytes())
}

/// Every option's range, before any work: returns the spectrum options.
fn check_options(cli: &Cli) -> Result<SpectrumOptions> {
    for &(name, v) in &[("--newton-tol", cli.newton_tol), ("--adi-tol", cli.adi_tol)] {
        if !(v > 0.0 && v < 1.0) {
            return Err(Error::Input(format!("{name} must be in (0, 1), got {v}")));
        }
    }
    if !(cli.forcing > 0.0 && cli.forcing < 1.0) {
        return Err(Error::Input(format!(
            "--forcing must be in (0, 1), got {}",
            cli.forcing
        )));
    }
    for (name, v) in [
        ("--num-shifts", cli.num_shifts),
        ("--arnoldi-plus", cli.arnoldi_plus),
        ("--arnoldi-minus", cli.arnoldi_minus),
        ("--threads", cli.threads),
        ("--max-newton", cli.max_newton),
        ("--max-adi", cli.max_adi),
    ] {
        if v == 0 {
            return Err(Error::Input(format!("{name} must be at least 1, got 0")));
        }
    }
    if !(cli.radi_shift_reuse >= 0.0) {
        return Err(Error::Input(format!(
            "--radi-shift-reuse must be at least 0 (inf: only Penzl's shifts), got {}",
            cli.radi_shift_reuse
        )));
    }
    for &l in &cli.lambda {
        if !(l > 0.0 && l.is_finite()) {
            return Err(Error::Input(format!("--lambda must be positive, got {l}")));
        }
    }
    cli.spectrum.options()
}

pub(crate) fn equation_of(e: Eq) -> Equation {
    match e {
        Eq::Control => Equation::Control,
        Eq::Filter => Equation::Filter,
    }
}

/// The initial gain as rows (K0, or L0^T for the filter): `--k0`, else the
/// bundle's K0 (control only), none with `--no-k0`.
/// The library's options of the run from the command line: `--method`
/// (auto: Newton-ADI when an option only it has was given), `--k0` (or the
/// bundle's K0 unless `--no-k0`), `--memory-budget` (else the plan for the
/// method), λ, the start and the spectra.
fn solve_options(
    cli: &Cli,
    b: &Bundle,
    equation: Equation,
    spectrum: SpectrumOptions,
) -> Result<SolveOptions> {
    let s = b.sizes();
    let rows = match equation {
        Equation::Control => s.inputs(),
        Equation::Filter => s.p,
    };
    let k0 = match (&cli.k0, cli.no_k0) {
        (Some(f), false) => Some(read_gain(f, "K0", rows, s.n())?),
        _ => None,
    };
    let method = match cli.method {
        MethodArg::Newton => Some(Method::Newton),
        MethodArg::Radi => Some(Method::Radi),
        MethodArg::Auto if !cli.newton_only.is_empty() => Some(Method::Newton),
        MethodArg::Auto => None,
    };
    let budget = match &cli.memory_budget {
        Some(given) => Some(memory_budget(Some(given))?),
        None => None,
    };
    let opts = SolveOptions {
        riccati: newton_options(cli, equation)?,
        method,
        initial: match cli.initial {
            InitialArg::Bernoulli => Initial::Bernoulli,
            InitialArg::Zero => Initial::Zero,
        },
        spectrum,
        no_spectra: cli.no_spectra,
        lambdas: cli.lambda.clone(),
        budget,
        k0,
        bundle_k0: !cli.no_k0,
    };
    let radi = opts.method_for(b) == Method::Radi;
    if radi && b.k0.is_some() && !cli.no_k0 && !cli.quiet && equation == Equation::Control {
        flowlqr::say!(
            "note: RADI starts from zero (or, where that fails, a Bernoulli feedback), not from the bundle's K0 (it needs the X0 behind a K0); --method newton uses the K0"
        );
    }
    Ok(opts)
}

/// Newton's options from the command line (λ: the first of the list).
fn newton_options(cli: &Cli, equation: Equation) -> Result<NewtonOptions> {
    let shifts = match cli.shifts.as_str() {
        "penzl" => ShiftSource::Penzl {
            kp: cli.arnoldi_plus,
            km: cli.arnoldi_minus,
            l0: cli.num_shifts,
        },
        "projection" => ShiftSource::Projection,
        f => ShiftSource::Given(flowlqr::shifts::read_file(Path::new(f))?),
    };
    Ok(NewtonOptions {
        avoid_shifts: Vec::new(),
        equation,
        lambda: cli.lambda[0],
        newton_tol: cli.newton_tol,
        residual_tol: cli.residual_tol,
        adi_tol: cli.adi_tol,
        max_newton: cli.max_newton,
        max_adi: cli.max_adi,
        shifts,
        keep_z: cli.write_z,
        line_search: !cli.no_line_search,
        inexact: (!cli.no_inexact).then_some(cli.forcing),
        form: match cli.newton_form {
            Form::Residual => NewtonForm::Residual,
            Form::Kleinman => NewtonForm::Kleinman,
        },
        radi_shifts: match cli.radi_shifts {
            RadiShiftsArg::Hamiltonian => RadiShiftRule::Hamiltonian {
                history: cli.radi_history,
                reuse: cli.radi_shift_reuse,
            },
            RadiShiftsArg::Penzl => RadiShiftRule::Cycle,
        },
        lanes: cli.spectrum.lanes()?,
        penzl_memo: Default::default(),
    })
}

/// `--memory-budget` ([`MemoryBudget::parse`]), or the default plan
/// ([`MemoryBudget::planned`]).
pub(crate) fn memory_budget(arg: Option<&str>) -> Result<MemoryBudget> {
    match arg {
        Some(s) => {
            MemoryBudget::parse(s).map_err(|e| Error::Input(format!("--memory-budget: {e}")))
        }
        None => Ok(MemoryBudget::planned()),
    }
}

/// The progress bar and the one line per Newton step (RADI: per ten
/// steps) on stderr.
struct Progress {
    pb: ProgressBar,
    quiet: bool,
    lambda: std::cell::Cell<f64>,
}

impl Progress {
    fn new(cli: &Cli, method: Method) -> Progress {
        let (len, template) = match method {
            Method::Newton => (
                cli.max_newton,
                "{spinner} Newton-ADI step {pos}/{len} {elapsed_precise} {msg}",
            ),
            Method::Radi => (
                cli.max_adi,
                "{spinner} RADI step {pos} (at most {len}) {elapsed_precise} {msg}",
            ),
        };
        let pb = if cli.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr())
        };
        pb.set_style(ProgressStyle::with_template(template).unwrap());
        Progress {
            pb,
            quiet: cli.quiet,
            lambda: std::cell::Cell::new(cli.lambda[0]),
        }
    }

    fn say(&self, line: String) {
        if !self.quiet {
            self.pb.suspend(|| flowlqr::say!("{line}"));
        }
    }

    fn event(&self, e: Event<'_>) {
        let (pb, l) = (&self.pb, self.lambda.get());
        match e {
            Event::Shifts(q) => {
                let nc = q.iter().filter(|z| z.im != 0.0).count();
                self.say(format!("shifts: {} ({} complex)", q.len(), nc));
            }
            Event::NewtonStart(m) => {
                pb.set_position(m as u64 - 1);
                pb.set_message(format!("λ = {l}"));
            }
            Event::Adi(i, r) => pb.set_message(format!("λ = {l}  ADI step {i}  residual {r:.2e}")),
            Event::NewtonDone(st) => {
                pb.set_position(st.step as u64);
                self.say(format!(
                    "λ = {l}  Newton {:>2}: ADI steps {:>4}  rel. change {:.3e}  residual {:.3e}  {:.2} s",
                    st.step, st.adi_steps, st.rel_change, st.residual, st.seconds
                ));
            }
            Event::Radi(st) => {
                pb.set_position(st.step as u64);
                pb.set_message(format!(
                    "λ = {l}  rank {}  residual {:.2e}",
                    st.rank, st.residual
                ));
            }
            Event::Note(n) => self.say(format!("λ = {l}: {n}")),
            Event::Lambda(l) => self.lambda.set(l),
        }
    }
}

/// What the method did, in words: `converged in 103 steps (rank 721),
/// normalized residual 7.54e-11` or `not converged: why`.
fn iteration_words(out: &SolveOutcome) -> String {
    let r = &out.result;
    if !r.converged {
        return format!("not converged: {}", r.why);
    }
    if let Some(st) = r.radi.last() {
        return format!(
            "converged in {} steps (rank {}), normalized residual {:.2e}",
            st.step, st.rank, st.residual
        );
    }
    match r.steps.last() {
        Some(st) => format!(
            "converged in {} Newton steps ({} ADI steps), rel. change {:.2e}, normalized residual {:.2e}",
            r.steps.len(),
            r.steps.iter().map(|s| s.adi_steps).sum::<usize>(),
            st.rel_change,
            st.residual
        ),
        None => "converged".into(),
    }
}

/// The closed loop's verdict in words, with what it rests on.
fn verdict_words(out: &SolveOutcome) -> String {
    match &out.spectra.final_ {
        None => "closed loop not checked (--no-spectra)".into(),
        Some(sp) => match sp.verdict {
            Some(true) => format!(
                "closed loop stable (no eigenvalue with Re >= 0, rightmost {}; {})",
                sp.rightmost()
                    .map(|e| flowlqr::spectrum::format_eigenvalue(e.value()))
                    .unwrap_or_else(|| "none found".into()),
                if sp.region.is_empty() {
                    "the search region is empty (its Re bound is below 0), no disc needed"
                        .to_string()
                } else if sp.region.re_max.is_finite() {
                    format!(
                        "search region Im <= {:.3}, Re <= {:.3} covered",
                        sp.region.omega_max, sp.region.re_max
                    )
                } else {
                    format!("search region i[0, {:.3}] covered", sp.region.omega_max)
                }
            ),
            Some(false) => format!(
                "closed loop UNSTABLE: eigenvalues {} in the right half plane",
                sp.describe_unstable()
            ),
            None => format!(
                "closed loop uncertified: no unstable eigenvalue found, but {} not covered",
                sp.describe_gaps()
            ),
        },
    }
}

/// The closing line of one λ on stderr (method, start, iteration, verdict),
/// and its exit code: 1 when the method did not converge or an unstable
/// eigenvalue of the closed loop was found; 0 with a warning when the
/// closed loop could not be certified.
fn summarize(cli: &Cli, l: f64, out: &SolveOutcome, dir: &Path) -> i32 {
    let r = &out.result;
    let code = if !r.converged || out.spectra.closed_loop_stable == Some(false) {
        1
    } else {
        0
    };
    let uncertified = out.spectra.closed_loop_stable.is_none() && out.spectra.final_.is_some();
    if !cli.quiet || uncertified {
        flowlqr::say!(
            "λ = {l}: {} from {}: {}; {}; wrote {}",
            out.method.name(),
            out.initial.describe(),
            iteration_words(out),
            verdict_words(out),
            dir.display()
        );
    }
    if uncertified {
        // never blind: a verdict that could not be reached is said
        flowlqr::say!(
            "λ = {l}: warning: the closed loop could not be certified stable (more --spectrum-shifts or --spectrum-off-axis, or --spectrum-shift RE,IM where it is not covered)"
        );
    }
    code
}

#[allow(clippy::too_many_arguments)]
fn write_outputs(
    cli: &Cli,
    opts: &NewtonOptions,
    start: &StartOptions,
    b: &Bundle,
    dir: &Path,
    lambda: f64,
    equation: Equation,
    out: &SolveOutcome,
    load_seconds: f64,
    budget: MemoryBudget,
    t_all: Instant,
) -> Result<()> {
    let t = Instant::now();
    let r = &out.result;
    let (kname, kmat) = match equation {
        Equation::Control => ("K.mtx", r.k.clone()),
        Equation::Filter => ("L.mtx", r.k.transpose().to_owned()),
    };
    let comment = format!(
        "{} of {} (λ = {lambda}) by flowlqr solve {}; columns/rows ordered [z; c]; status {}",
        if equation == Equation::Control {
            "LQR feedback K, u = -K x,"
        } else {
            "observer gain L"
        },
        b.dir.display(),
        env!("CARGO_PKG_VERSION"),
        if r.converged {
            "converged"
        } else {
            "not converged"
        }
    );
    mtx::write_dense(&dir.join(kname), kmat.as_ref(), &comment)?;
    let mut files = vec![
        kname.to_string(),
        "report.json".into(),
        "convergence.svg".into(),
        "convergence.png".into(),
        "newton.svg".into(),
    ];
    if let Some(z) = &r.z {
        mtx::write_dense(
            &dir.join("Z.mtx"),
            z.as_ref(),
            "low-rank factor Z of the last Newton step, X = Z Z^T",
        )?;
        files.push("Z.mtx".into());
    }
    let fig = convergence_figure(cli, b, lambda, equation, r);
    let svg = fig.svg();
    atomic::write_bytes(&dir.join("convergence.svg"), svg.as_bytes())?;
    atomic::write_bytes(&dir.join("convergence.png"), &fig.png())?;
    // the same figure under its old name, for scripts that open it
    atomic::write_bytes(&dir.join("newton.svg"), svg.as_bytes())?;
    let write_seconds = t.elapsed().as_secs_f64();
    let ctx = ReportContext {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        shifts: cli.shifts.clone(),
        k0: if cli.no_k0 {
            "none".to_string()
        } else if let Some(f) = &cli.k0 {
            f.display().to_string()
        } else if b.k0.is_some() && equation == Equation::Control {
            "bundle K0".into()
        } else {
            "none (K0 = 0)".into()
        },
        threads: cli.threads,
        load_seconds,
        write_seconds,
        total_seconds: t_all.elapsed().as_secs_f64(),
        files,
    };
    let rep = SolveReport::new(b, out, opts, start, lambda, budget, &ctx);
    atomic::write_bytes(&dir.join("report.json"), rep.to_json().as_bytes())?;
    Ok(())
}

/// The convergence figure of a run: relative change and residual per Newton
/// step, or the residual per RADI step, with the stopping tolerance.
fn convergence_figure(
    cli: &Cli,
    b: &Bundle,
    lambda: f64,
    equation: Equation,
    r: &flowlqr::newton::RiccatiResult,
) -> flowlqr::plot::Figure {
    let g = if equation == Equation::Control {
        "K"
    } else {
        "L"
    };
    let steps = r.steps.len().max(1) as f64;
    let mut series = vec![
        Series {
            label: format!("rel. change ||{g}_m - {g}_(m-1)||_F / ||{g}_m||_F"),
            points: r
                .steps
                .iter()
                .map(|st| (st.step as f64, st.rel_change))
                .collect(),
        },
        Series {
            label: "normalized residual".into(),
            points: r
                .steps
                .iter()
                .map(|st| (st.step as f64, st.residual))
                .collect(),
        },
    ];
    if !r.radi.is_empty() {
        series = vec![Series {
            label: "normalized residual (RADI)".into(),
            points: r
                .radi
                .iter()
                .map(|st| (st.step as f64, st.residual))
                .collect(),
        }];
    }
    // the stopping tolerance as a line across the steps
    let (tol_name, tol, last) = if r.radi.is_empty() {
        ("--newton-tol", cli.newton_tol, steps)
    } else {
        (
            "--residual-tol",
            cli.residual_tol.unwrap_or(RADI_RESIDUAL_TOL),
            r.radi.last().map_or(1.0, |st| st.step as f64),
        )
    };
    series.push(Series {
        label: format!("tolerance {tol_name} {tol:e}"),
        points: vec![(1.0, tol), (last, tol)],
    });
    let bundle_name = b
        .dir
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| b.dir.display().to_string());
    log_figure(
        &format!(
            "{}, {} equation, {bundle_name}, λ = {lambda}{}",
            if r.radi.is_empty() {
                "Newton-ADI"
            } else {
                "RADI"
            },
            if equation == Equation::Control {
                "control"
            } else {
                "filter"
            },
            if r.converged { "" } else { " (NOT CONVERGED)" }
        ),
        if r.radi.is_empty() {
            "Newton step m"
        } else {
            "RADI step"
        },
        if r.radi.is_empty() {
            "relative change, normalized residual"
        } else {
            "normalized residual"
        },
        &series,
    )
}

/// `solve study STUDY.json --out DIR`: the paper's study as one batch.
#[derive(clap::Args, Debug)]
struct StudyCli {
    /// Study file (JSON; see studies/paper.json)
    study: PathBuf,
    /// Output directory (bundles, reports)
    #[arg(long)]
    out: PathBuf,
    /// Write the results page here instead of OUT/results.md (figures go to figures/ beside it)
    #[arg(long)]
    page: Option<PathBuf>,
    /// Run nothing: re-read the reports under OUT and rewrite the figures and the page
    #[arg(long)]
    render_only: bool,
    /// No progress output
    #[arg(long, short)]
    quiet: bool,
    /// Programs run at a time (default 1: each run has the machine to
    /// itself, and its times are its own); the λ-reuse comparison always
    /// runs alone
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=256))]
    jobs: u32,
}

/// The options only Newton-ADI uses (their clap ids): given on the command
/// line, they make `--method auto` choose Newton.
const NEWTON_ONLY: [&str; 9] = [
    "k0",
    "newton_form",
    "newton_tol",
    "adi_tol",
    "max_newton",
    "no_inexact",
    "forcing",
    "no_line_search",
    "write_z",
];

/// A command-line error (or --help, --version): printed, and its exit code
/// returned, so that main can still release the MPI ranks.
fn clap_exit(e: clap::Error) -> ExitCode {
    let _ = e.print();
    ExitCode::from(e.exit_code() as u8)
}

const RADI_RESIDUAL_TOL: f64 = flowlqr::radi::RESIDUAL_TOL;

/// Counts the bytes each thread holds, so that factorizations are sized
/// exactly (the memory budget's plan).
#[global_allocator]
static ALLOC: flowlqr::allocated::CountingAllocator = flowlqr::allocated::CountingAllocator;

fn main() -> ExitCode {
    ALLOC.activate();
    match distributed::start() {
        distributed::Start::Run => {}
        distributed::Start::WorkerDone => return ExitCode::SUCCESS,
        distributed::Start::Fail(code) => return ExitCode::from(code),
    }
    let code = run_main();
    distributed::finish();
    code
}

/// Parse, choose the engine, run the command.
fn run_main() -> ExitCode {
    use clap::{CommandFactory, FromArgMatches};
    let matches = match Top::command().try_get_matches() {
        Ok(m) => m,
        Err(e) => return clap_exit(e),
    };
    let mut top = match Top::from_arg_matches(&matches) {
        Ok(t) => t,
        Err(e) => return clap_exit(e),
    };
    if let Err(e) = flowlqr::machine::memory_ceiling_from_env() {
        flowlqr::say!("error: {e}");
        return ExitCode::from(2);
    }
    if let Err(e) = distributed::select(&top.lu) {
        flowlqr::say!("error: {e}");
        return ExitCode::from(e.exit_code() as u8);
    }
    top.solve.newton_only = NEWTON_ONLY
        .iter()
        .copied()
        .filter(|id| {
            matches.try_contains_id(id).unwrap_or(false)
                && matches.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
        })
        .collect();
    if top.solve.method == MethodArg::Radi {
        if let Some(o) = top.solve.newton_only.first() {
            let e = Error::Input(format!(
                "--{} is an option of Newton-ADI, not of --method radi",
                o.replace('_', "-")
            ));
            flowlqr::say!("error: {e}");
            return ExitCode::from(e.exit_code() as u8);
        }
    }
    let res = match &top.command {
        Some(Command::Study(s)) => study::run_study(
            &s.study,
            &s.out,
            s.page.as_deref(),
            s.quiet,
            s.render_only,
            s.jobs as usize,
            distributed::study_launch(&top.lu),
        ),
        Some(Command::Spectrum(s)) => spectrum_cmd::run(s),
        Some(Command::Simulate(s)) => simulate_cmd::run(s),
        Some(Command::Controller(c)) => controller_cmd::run(c),
        None => run(&top.solve),
    };
    match res {
        Ok(code) => ExitCode::from(code as u8),
        Err(e) => {
            flowlqr::say!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
