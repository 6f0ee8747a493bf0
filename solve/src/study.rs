//! `solve study STUDY.json --out DIR`: the seed paper's numerical study
//! (Sect. 3) as one batch. For each (Re, Sc) set it runs `assemble` once and
//! `solve --lambda L1,L2,...` once (so factorizations are shared across λ),
//! the ADI-tolerance study of one set and the separate-run comparison of the
//! λ reuse (in the order of `run_all`), and renders the figures (Fig. 2 per λ, Fig. 3a/3b) and the page
//! `results.md` with tables and the paper's qualitative findings checked on
//! our numbers. Every step is a separate process, as in a user's script, so
//! each report has its own time and peak memory.

use flowlqr::plot::{bar_figure, log_figure, Figure, Series};
use flowlqr::{atomic, Error, Result};
use serde::Deserialize;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// A (Re, Sc) set.
#[derive(Clone, Debug, Deserialize)]
pub struct Set {
    pub name: String,
    pub re: f64,
    pub sc: f64,
}

/// The ADI-tolerance study (the paper's Fig. 3).
#[derive(Clone, Debug, Deserialize)]
pub struct AdiStudy {
    pub set: String,
    pub lambda: f64,
    pub adi_tols: Vec<f64>,
}

fn d_true() -> bool {
    true
}

/// The study file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    #[serde(default)]
    pub title: String,
    /// Mesh level for `assemble --level`.
    pub level: String,
    pub sets: Vec<Set>,
    pub lambdas: Vec<f64>,
    #[serde(default = "d_newton")]
    pub newton_tol: f64,
    #[serde(default = "d_adi")]
    pub adi_tol: f64,
    #[serde(default)]
    pub adi_study: Option<AdiStudy>,
    /// Also solve one set with one λ per call, to measure the reuse.
    #[serde(default)]
    pub reuse_set: Option<String>,
    /// Extra arguments for every `solve` call (e.g. ["--max-newton", "40"]).
    #[serde(default)]
    pub solve_args: Vec<String>,
    /// Run the paper's Algorithm 1 as it stands (Kleinman's form, every
    /// step's ADI to tol_ADI: `--newton-form kleinman --no-inexact`), so that
    /// ADI steps and tol_ADI mean what they mean in the paper. Default true;
    /// false: `solve`'s defaults (residual form, inexact Newton).
    #[serde(default = "d_true")]
    pub paper_algorithm: bool,
    /// Check every feedback's closed loop by its spectrum (`solve`'s
    /// default; the page's runs table says stable or not). Default true;
    /// false: `--no-spectra` for every `solve` call, the study then measures
    /// only the Riccati solves (as its first timings did).
    #[serde(default = "d_true")]
    pub spectra: bool,
    /// Markdown appended to the results page (discussion).
    #[serde(default)]
    pub notes: String,
}
fn d_newton() -> f64 {
    1e-8
}
fn d_adi() -> f64 {
    1e-7
}

impl Study {
    pub fn read(path: &Path) -> Result<Study> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read", e))?;
        let s: Study = serde_json::from_str(&text).map_err(|e| Error::Manifest {
            path: path.to_path_buf(),
            msg: format!("study file: {e}"),
        })?;
        let bad = |m: String| {
            Err(Error::Manifest {
                path: path.to_path_buf(),
                msg: m,
            })
        };
        if s.sets.is_empty() || s.lambdas.is_empty() {
            return bad("study file: `sets` and `lambdas` must not be empty".into());
        }
        for set in &s.sets {
            if !(set.re > 0.0 && set.sc > 0.0) || set.name.is_empty() || set.name.contains('/') {
                return bad(format!(
                    "study file: set `{}` needs a plain name and positive re, sc",
                    set.name
                ));
            }
        }
        if s.lambdas.iter().any(|l| !(*l > 0.0 && l.is_finite())) {
            return bad("study file: every λ must be positive".into());
        }
        if let Some(a) = &s.adi_study {
            if !s.sets.iter().any(|x| x.name == a.set) {
                return bad(format!(
                    "study file: adi_study.set `{}` is not a set",
                    a.set
                ));
            }
        }
        if let Some(r) = &s.reuse_set {
            if !s.sets.iter().any(|x| &x.name == r) {
                return bad(format!("study file: reuse_set `{r}` is not a set"));
            }
        }
        Ok(s)
    }
    /// Arguments of one `solve` call of the study.
    fn solve_call(&self, bundle: &Path, out: &Path, lambdas: &str, adi_tol: f64) -> Vec<String> {
        let mut a: Vec<String> = vec![
            bundle.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--lambda".into(),
            lambdas.into(),
            "--newton-tol".into(),
            format!("{:e}", self.newton_tol),
            "--adi-tol".into(),
            format!("{adi_tol:e}"),
            "--quiet".into(),
        ];
        if self.paper_algorithm {
            a.extend(["--newton-form", "kleinman", "--no-inexact"].map(String::from));
        }
        if !self.spectra {
            a.push("--no-spectra".into());
        }
        a.extend(self.solve_args.iter().cloned());
        a
    }
    fn set(&self, name: &str) -> &Set {
        self.sets.iter().find(|s| s.name == name).unwrap()
    }
}

fn sibling(name: &str) -> Result<PathBuf> {
    if let Ok(p) = std::env::var(format!("FLOWLQR_{}", name.to_ascii_uppercase())) {
        return Ok(PathBuf::from(p));
    }
    let me = std::env::current_exe()
        .map_err(|e| Error::Input(format!("cannot locate the solve binary: {e}")))?;
    let p = me.with_file_name(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    if p.is_file() {
        Ok(p)
    } else {
        Err(Error::Input(format!(
            "`{name}` binary not found next to solve ({}); build the workspace (cargo build --release) or set FLOWLQR_{}",
            p.display(),
            name.to_ascii_uppercase()
        )))
    }
}

/// Run a program; returns (exit code, seconds). Exit code 1 of `solve` (a
/// tolerance not reached) is a result, not a failure.
fn run(prog: &Path, args: &[String], quiet: bool) -> Result<(i32, f64)> {
    if !quiet {
        flowlqr::say!(
            "$ {} {}",
            prog.file_name().unwrap().to_string_lossy(),
            args.join(" ")
        );
    }
    let t = Instant::now();
    let mut cmd = Command::new(prog);
    for k in launcher_variables() {
        cmd.env_remove(k);
    }
    let out = cmd
        .args(args)
        .output()
        .map_err(|e| Error::io(prog, "cannot run", e))?;
    let code = out.status.code().unwrap_or(-1);
    if code != 0 && code != 1 {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(Error::Input(format!(
            "{} {} failed (exit {code}): {}",
            prog.display(),
            args.join(" "),
            err.trim().lines().last().unwrap_or("")
        )));
    }
    Ok((code, t.elapsed().as_secs_f64()))
}

/// Copy the files of directory `from` into `to` (made if missing).
fn copy_files(from: &Path, to: &Path) -> Result<()> {
    atomic::create_dir(to)?;
    for e in std::fs::read_dir(from).map_err(|e| Error::io(from, "cannot read", e))? {
        let e = e.map_err(|e| Error::io(from, "cannot read", e))?;
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name()))
                .map_err(|err| Error::io(&e.path(), "cannot copy", err))?;
        }
    }
    Ok(())
}

fn fmt_l(l: f64) -> String {
    format!("{l}").replace('+', "")
}

fn read_json(p: &Path) -> Result<Value> {
    let t = std::fs::read_to_string(p).map_err(|e| Error::io(p, "cannot read", e))?;
    serde_json::from_str(&t).map_err(|e| Error::Manifest {
        path: p.to_path_buf(),
        msg: e.to_string(),
    })
}

/// One solve report, reduced to what the study shows.
#[derive(Clone, Debug)]
pub struct Run {
    pub set: String,
    pub lambda: f64,
    pub adi_tol: f64,
    pub rel_change: Vec<f64>,
    pub residual: Vec<f64>,
    pub adi_steps: Vec<usize>,
    pub converged: bool,
    pub why: String,
    pub report: Value,
}

impl Run {
    fn load(path: &Path, set: &str, lambda: f64, adi_tol: f64) -> Result<Run> {
        Ok(Run::from_report(read_json(path)?, set, lambda, adi_tol))
    }

    /// The run of one `report.json` (its Newton steps and status).
    pub fn from_report(r: Value, set: &str, lambda: f64, adi_tol: f64) -> Run {
        let steps = r["steps"].as_array().cloned().unwrap_or_default();
        let f = |k: &str| {
            steps
                .iter()
                .map(|s| s[k].as_f64().unwrap_or(f64::NAN))
                .collect::<Vec<_>>()
        };
        Run {
            set: set.into(),
            lambda,
            adi_tol,
            rel_change: f("rel_change"),
            residual: f("residual"),
            adi_steps: steps
                .iter()
                .map(|s| s["adi_steps"].as_u64().unwrap_or(0) as usize)
                .collect(),
            converged: r["status"]["converged"].as_bool().unwrap_or(false),
            why: r["status"]["why"].as_str().unwrap_or("").into(),
            report: r,
        }
    }
    pub fn newton_steps(&self) -> usize {
        self.rel_change.len()
    }
    pub fn adi_total(&self) -> usize {
        self.adi_steps.iter().sum()
    }
    /// Quadratic convergence seen: some step with rel. change below 1e-2
    /// whose successor is below 10 times its square (and the change decreased).
    pub fn quadratic(&self) -> bool {
        self.rel_change
            .windows(2)
            .any(|w| w[0] < 1e-2 && w[1] <= 10.0 * w[0] * w[0])
    }
    /// Stagnation: the normalized residual stops decreasing (last three
    /// within a factor 2) while the rel. change is still above 1e-6 at some
    /// point after it levelled off, or Newton hit its limit.
    pub fn stagnates(&self) -> bool {
        if !self.converged {
            return true;
        }
        let n = self.residual.len();
        n >= 4 && {
            let r = &self.residual[n - 3..];
            let flat = r.iter().fold(0.0f64, |a, &b| a.max(b))
                <= 2.0 * r.iter().fold(f64::INFINITY, |a, &b| a.min(b));
            let slow = self
                .rel_change
                .windows(2)
                .filter(|w| w[0] < 1e-3 && w[1] > 1e-2 * w[0])
                .count()
                >= 1;
            flat && slow
        }
    }
}

/// Verdict of one of the paper's findings on our numbers.
#[derive(Clone, Debug)]
pub struct Finding {
    pub claim: String,
    pub holds: bool,
    /// False when the study has too few points to test the claim (one λ,
    /// one group): the page says "n/a" rather than a verdict.
    pub applicable: bool,
    pub evidence: String,
}

/// The paper's qualitative findings checked on the runs: each one a named
/// check below.
pub fn findings(study: &Study, runs: &[Run], adi: &[Run]) -> Vec<Finding> {
    let groups = product_groups(study);
    let mut out = vec![
        steps_grow_with_re_sc(study, runs, &groups),
        steps_grow_with_lambda(study, runs),
    ];
    out.extend(larger_re_converges_slower(study, runs, &groups));
    if let Some(a) = study.adi_study.as_ref() {
        out.extend(adi_findings(a, adi));
    }
    out
}

/// The distinct products Re·Sc of the study's sets, ascending.
fn product_groups(study: &Study) -> Vec<f64> {
    let mut groups: Vec<f64> = study.sets.iter().map(|s| s.re * s.sc).collect();
    groups.sort_by(f64::total_cmp);
    groups.dedup_by(|a, b| ((*a - *b) / *b).abs() < 1e-9);
    groups
}

/// Newton steps of the run of `set` at `l`, if there is one.
fn steps_of(runs: &[Run], set: &str, l: f64) -> Option<usize> {
    runs.iter()
        .find(|r| r.set == set && r.lambda == l)
        .map(|r| r.newton_steps())
}

/// The sets of `study` whose Re·Sc is `g`.
fn members(study: &Study, g: f64) -> impl Iterator<Item = &Set> {
    study
        .sets
        .iter()
        .filter(move |s| ((s.re * s.sc - g) / g).abs() < 1e-9)
}

/// More Newton steps for larger Re·Sc (group means, per λ).
fn steps_grow_with_re_sc(study: &Study, runs: &[Run], groups: &[f64]) -> Finding {
    let mut ok = true;
    let mut ev = String::new();
    for &l in &study.lambdas {
        let means: Vec<f64> = groups
            .iter()
            .map(|&g| {
                let v: Vec<f64> = members(study, g)
                    .filter_map(|s| steps_of(runs, &s.name, l))
                    .map(|n| n as f64)
                    .collect();
                v.iter().sum::<f64>() / v.len().max(1) as f64
            })
            .collect();
        ok &= means.windows(2).all(|w| w[1] >= w[0]);
        let _ = write!(ev, "λ = {}: ", fmt_l(l));
        for (g, m) in groups.iter().zip(&means) {
            let _ = write!(ev, "Re·Sc = {g}: {m:.1}; ");
        }
    }
    Finding {
        claim: "More Newton steps for larger Re·Sc (mean over the sets of a product)".into(),
        holds: ok,
        applicable: groups.len() >= 2,
        evidence: ev.trim_end_matches("; ").into(),
    }
}

/// More Newton steps for larger λ, set by set.
fn steps_grow_with_lambda(study: &Study, runs: &[Run]) -> Finding {
    let mut ok = true;
    let mut ev = String::new();
    for s in &study.sets {
        let v: Vec<usize> = study
            .lambdas
            .iter()
            .filter_map(|&l| steps_of(runs, &s.name, l))
            .collect();
        ok &= v.windows(2).all(|w| w[1] >= w[0]);
        let _ = write!(ev, "{}: {:?}; ", s.name, v);
    }
    Finding {
        claim: format!("More Newton steps for larger λ (λ = {:?})", study.lambdas),
        holds: ok,
        applicable: study.lambdas.len() >= 2,
        evidence: ev.trim_end_matches("; ").into(),
    }
}

/// Within a group of equal Re·Sc, the larger Re converges slightly slower:
/// Newton steps compared, then the step at which the relative change first
/// falls below 1e-6. `None` when no group has two sets.
fn larger_re_converges_slower(study: &Study, runs: &[Run], groups: &[f64]) -> Option<Finding> {
    let (mut pairs, mut slower, mut faster) = (0, 0, 0);
    let mut ev = String::new();
    let key = |r: &Run| {
        (
            r.newton_steps(),
            r.rel_change
                .iter()
                .position(|&c| c < 1e-6)
                .unwrap_or(usize::MAX),
        )
    };
    for &g in groups {
        let mut group: Vec<&Set> = members(study, g).collect();
        if group.len() < 2 {
            continue;
        }
        group.sort_by(|a, b| a.re.total_cmp(&b.re));
        let (lo, hi) = (group[0], group[group.len() - 1]);
        for &l in &study.lambdas {
            let find = |set: &Set| runs.iter().find(|r| r.set == set.name && r.lambda == l);
            let (Some(a), Some(b)) = (find(lo), find(hi)) else {
                continue;
            };
            pairs += 1;
            match key(b).cmp(&key(a)) {
                std::cmp::Ordering::Greater => slower += 1,
                std::cmp::Ordering::Less => faster += 1,
                _ => {}
            }
            let _ = write!(
                ev,
                "Re·Sc = {g}, λ = {}: Set {} (Re {}) {} steps vs Set {} (Re {}) {}; ",
                fmt_l(l),
                lo.name,
                lo.re,
                a.newton_steps(),
                hi.name,
                hi.re,
                b.newton_steps()
            );
        }
    }
    (pairs > 0).then(|| Finding {
        claim: "Within a group, the set with the larger Re converges slightly slower".into(),
        holds: 2 * slower >= pairs && faster == 0,
        applicable: true,
        evidence: format!(
            "slower in {slower}, faster in {faster}, equal in {} of {pairs} comparisons: {}",
            pairs - slower - faster,
            ev.trim_end_matches("; ")
        ),
    })
}

/// The ADI-tolerance study (Fig. 3): stagnation at the loosest tol_ADI,
/// quadratic convergence at the tightest, more ADI steps per Newton step for
/// a tighter one. Empty when the loosest or the tightest run is missing.
fn adi_findings(a: &AdiStudy, adi: &[Run]) -> Vec<Finding> {
    let tols = &a.adi_tols;
    let first = adi.iter().find(|r| r.adi_tol == tols[0]);
    let last = adi.iter().find(|r| Some(&r.adi_tol) == tols.last());
    let (Some(f), Some(l)) = (first, last) else {
        return vec![];
    };
    let per_step = |r: &Run| r.adi_total() as f64 / r.newton_steps().max(1) as f64;
    vec![
        Finding {
            claim: format!("Set {} stagnates at tol_ADI = {:e}", a.set, tols[0]),
            holds: f.stagnates(),
            applicable: true,
            evidence: format!(
                "{} Newton steps, final rel. change {:.2e}, residuals of the last steps {:?}",
                f.newton_steps(),
                f.rel_change.last().copied().unwrap_or(f64::NAN),
                f.residual
                    .iter()
                    .rev()
                    .take(3)
                    .rev()
                    .map(|r| format!("{r:.2e}"))
                    .collect::<Vec<_>>()
            ),
        },
        Finding {
            claim: format!(
                "Set {} converges quadratically at tol_ADI = {:e}",
                a.set, l.adi_tol
            ),
            holds: l.quadratic(),
            applicable: l.newton_steps() >= 3,
            evidence: format!(
                "rel. changes {:?}",
                l.rel_change
                    .iter()
                    .map(|r| format!("{r:.1e}"))
                    .collect::<Vec<_>>()
            ),
        },
        Finding {
            claim: "A tighter tol_ADI costs more ADI steps per Newton step".into(),
            applicable: adi.len() >= 2,
            holds: adi.windows(2).all(|w| per_step(&w[1]) >= per_step(&w[0])),
            evidence: adi
                .iter()
                .map(|r| format!("{:e}: {:.1} per step", r.adi_tol, per_step(r)))
                .collect::<Vec<_>>()
                .join(", "),
        },
    ]
}

/// Write `NAME.svg` and `NAME.png`.
fn write_figure(dir: &Path, name: &str, f: &Figure) -> Result<()> {
    atomic::write_bytes(&dir.join(format!("{name}.svg")), f.svg().as_bytes())?;
    atomic::write_bytes(&dir.join(format!("{name}.png")), &f.png())
}

fn sec(r: &Value, k: &str) -> f64 {
    r["seconds"][k].as_f64().unwrap_or(0.0)
}

/// Run the study and write everything under `out`.
/// `page`: where to write the results page (default `out/results.md`); its
/// figures go to `figures/` beside it.
/// With `render_only`, nothing is run: the reports already under `out` are
/// read again and the figures and the page are rewritten (e.g. after editing
/// the study's notes); process times come from the earlier `study.json` and
/// the bundles' `problem.json`.
/// One program run of the study.
struct Job {
    prog: PathBuf,
    args: Vec<String>,
}

/// How the study's `solve` runs are launched: with the engine options of
/// the study's own command line (`--lu mumps ...`), and, where the study runs
/// on several MPI ranks, each under `mpirun -n RANKS` (the study's own ranks
/// are released first: a run's ranks are its own).
#[derive(Clone, Debug, Default)]
pub struct Launch {
    /// `(mpirun, ranks)` for every `solve` run.
    pub mpi: Option<(PathBuf, usize)>,
    /// Appended to every `solve` call (e.g. `--lu mumps`).
    pub solve_args: Vec<String>,
}

impl Launch {
    fn solve_job(&self, solve: &Path, mut args: Vec<String>) -> Job {
        args.extend(self.solve_args.iter().cloned());
        match &self.mpi {
            Some((mpirun, ranks)) => {
                let mut a = vec![
                    "-n".to_string(),
                    ranks.to_string(),
                    solve.display().to_string(),
                ];
                a.extend(args);
                Job {
                    prog: mpirun.clone(),
                    args: a,
                }
            }
            None => Job {
                prog: solve.to_path_buf(),
                args,
            },
        }
    }
}

/// The variables an MPI launcher gave this process, which a program it
/// starts must not inherit (it would take itself for one of this job's
/// ranks); the user's own Open MPI settings for running as root stay.
fn launcher_variables() -> Vec<String> {
    std::env::vars()
        .map(|(k, _)| k)
        .filter(|k| {
            [
                "OMPI_",
                "PMIX_",
                "PMI_",
                "OPAL_",
                "HYDRA_",
                "MPI_LOCALNRANKS",
                "MPI_LOCALRANKID",
            ]
            .iter()
            .any(|p| k.starts_with(p))
                && !k.starts_with("OMPI_ALLOW_RUN_AS_ROOT")
        })
        .collect()
}

/// Run `jobs`, at most `parallel` at a time (each a separate process);
/// their (exit code, seconds) in order. The first failure is returned once
/// the jobs under way have ended (none is started after it).
fn run_jobs(jobs: &[Job], parallel: usize, quiet: bool) -> Result<Vec<(i32, f64)>> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::SeqCst};
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Vec<std::sync::Mutex<Option<Result<(i32, f64)>>>> =
        jobs.iter().map(|_| Default::default()).collect();
    std::thread::scope(|scope| {
        for _ in 0..parallel.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, SeqCst);
                if i >= jobs.len() || failed.load(SeqCst) {
                    break;
                }
                let r = run(&jobs[i].prog, &jobs[i].args, quiet);
                failed.fetch_or(r.is_err(), SeqCst);
                *results[i].lock().unwrap() = Some(r);
            });
        }
    });
    let mut out = Vec::with_capacity(jobs.len());
    for r in results {
        match r.into_inner().unwrap() {
            Some(r) => out.push(r?),
            None => return Err(Error::Input("a study run was not started".into())),
        }
    }
    Ok(out)
}

/// How `run_study` runs its programs: how many at a time, or none at all
/// (`--render-only`: every job "succeeds" in 0 s).
struct Runner {
    parallel: usize,
    render_only: bool,
    quiet: bool,
    launch: Launch,
}

impl Runner {
    fn run(&self, jobs: &[Job], parallel: usize) -> Result<Vec<(i32, f64)>> {
        if self.render_only {
            Ok(vec![(0, 0.0); jobs.len()])
        } else {
            run_jobs(jobs, parallel, self.quiet)
        }
    }
    /// Jobs whose times are results of their own (the λ reuse): one at a
    /// time, with nothing else running.
    fn alone(&self, jobs: &[Job]) -> Result<Vec<(i32, f64)>> {
        self.run(jobs, 1)
    }
    fn side_by_side(&self, jobs: &[Job]) -> Result<Vec<(i32, f64)>> {
        self.run(jobs, self.parallel)
    }
}

/// The study's runs and what the page needs of them.
struct Outcome {
    asm_info: Vec<(String, Value, f64)>,
    runs: Vec<Run>,
    adi: Vec<Run>,
    reuse: Option<(String, f64, f64)>,
    code: i32,
}

/// Run the study `path` into `out` and write its page (`page`, default
/// `out/results.md`) and `study.json`. `jobs`: how many programs run at a
/// time; the λ-reuse comparison (the reuse set's one call and its separate
/// runs) always runs alone, so that its times compare. `launch`: how each
/// `solve` run starts (engine options, `mpirun`).
pub fn run_study(
    path: &Path,
    out: &Path,
    page: Option<&Path>,
    quiet: bool,
    render_only: bool,
    jobs: usize,
    launch: Launch,
) -> Result<i32> {
    let study = Study::read(path)?;
    atomic::check_writable(out)?;
    if let Some(dir) = page.and_then(Path::parent) {
        atomic::check_writable(if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        })?;
    }
    let previous = if render_only {
        Some(read_json(&out.join("study.json"))?)
    } else {
        None
    };
    let runner = Runner {
        parallel: jobs.max(1),
        render_only,
        quiet,
        launch,
    };
    atomic::create_dir(out)?;
    let t_all = Instant::now();
    let outcome = run_all(&study, out, &runner, previous.as_ref())?;
    let seconds = previous
        .as_ref()
        .and_then(|p| p["seconds"].as_f64())
        .unwrap_or_else(|| t_all.elapsed().as_secs_f64());
    let page_path = page
        .map(Path::to_path_buf)
        .unwrap_or_else(|| out.join("results.md"));
    let jobs = previous
        .as_ref()
        .map_or(Some(runner.parallel as u64), |p| p["jobs"].as_u64())
        .unwrap_or(1) as usize;
    write_results(&study, path, out, &page_path, &outcome, seconds, jobs)?;
    if !quiet {
        flowlqr::say!(
            "wrote {} ({:.0} s)",
            page_path.display(),
            t_all.elapsed().as_secs_f64()
        );
    }
    Ok(outcome.code)
}

/// Where the study's files go under its output directory.
struct Layout<'a> {
    out: &'a Path,
}

impl Layout<'_> {
    fn bundle(&self, set: &str) -> PathBuf {
        self.out.join("bundles").join(set)
    }
    /// A set's call with every λ.
    fn set_dir(&self, set: &str) -> PathBuf {
        self.out.join("runs").join(set)
    }
    /// The report of one λ of a set's call.
    fn set_report(&self, study: &Study, set: &str, l: f64) -> PathBuf {
        let d = self.set_dir(set);
        if study.lambdas.len() > 1 {
            d.join(format!("lambda_{}", fmt_l(l))).join("report.json")
        } else {
            d.join("report.json")
        }
    }
    /// A set's separate call for one λ (the λ-reuse comparison).
    fn separate_dir(&self, set: &str, l: f64) -> PathBuf {
        self.out
            .join("separate")
            .join(set)
            .join(format!("lambda_{}", fmt_l(l)))
    }
    fn adi_dir(&self, tol: f64) -> PathBuf {
        self.out.join("adi").join(format!("tol_{tol:e}"))
    }
}

/// Every program of the study, in four phases: the bundles (side by side),
/// the runs whose times are not compared (side by side), the λ-reuse
/// comparison (alone), and the ADI runs that repeat a separate run (copied).
fn run_all(
    study: &Study,
    out: &Path,
    runner: &Runner,
    previous: Option<&Value>,
) -> Result<Outcome> {
    let at = Layout { out };
    let solve =
        std::env::current_exe().map_err(|e| Error::Input(format!("cannot locate solve: {e}")))?;
    let job = |bundle: &str, dir: &Path, lambdas: &str, tol: f64| {
        runner.launch.solve_job(
            &solve,
            study.solve_call(&at.bundle(bundle), dir, lambdas, tol),
        )
    };
    let lam_list = study
        .lambdas
        .iter()
        .map(|l| fmt_l(*l))
        .collect::<Vec<_>>()
        .join(",");
    let asm_info = assemble_sets(study, &at, runner)?;
    // the reuse set's one call runs with its separate calls, alone; the ADI
    // study's run that is one of those is copied from it
    let reuse_set = study.reuse_set.as_ref().filter(|_| study.lambdas.len() > 1);
    let copied = |a: &AdiStudy, tol: f64| {
        reuse_set.map(String::as_str) == Some(a.set.as_str())
            && tol == study.adi_tol
            && study.lambdas.contains(&a.lambda)
    };
    let set_job = |name: &str| job(name, &at.set_dir(name), &lam_list, study.adi_tol);
    let mut free: Vec<Job> = study
        .sets
        .iter()
        .filter(|s| Some(&s.name) != reuse_set)
        .map(|s| set_job(&s.name))
        .collect();
    if let Some(a) = &study.adi_study {
        for &tol in a.adi_tols.iter().filter(|&&t| !copied(a, t)) {
            free.push(job(&a.set, &at.adi_dir(tol), &fmt_l(a.lambda), tol));
        }
    }
    let mut code = max_code(&runner.side_by_side(&free)?);
    let mut reuse = None;
    if let Some(name) = reuse_set {
        let mut alone = vec![set_job(name)];
        for &l in &study.lambdas {
            alone.push(job(
                name,
                &at.separate_dir(name, l),
                &fmt_l(l),
                study.adi_tol,
            ));
        }
        let done = runner.alone(&alone)?;
        code = code.max(max_code(&done));
        reuse = Some(match previous {
            Some(p) => (
                name.clone(),
                p["reuse"]["one_call_seconds"].as_f64().unwrap_or(0.0),
                p["reuse"]["separate_seconds"].as_f64().unwrap_or(0.0),
            ),
            None => (name.clone(), done[0].1, done[1..].iter().map(|d| d.1).sum()),
        });
    }
    let mut runs = Vec::new();
    for set in &study.sets {
        for &l in &study.lambdas {
            let report = at.set_report(study, &set.name, l);
            runs.push(Run::load(&report, &set.name, l, study.adi_tol)?);
        }
    }
    let mut adi = Vec::new();
    if let Some(a) = &study.adi_study {
        for &tol in &a.adi_tols {
            let d = at.adi_dir(tol);
            if copied(a, tol) && !runner.render_only {
                copy_files(&at.separate_dir(&a.set, a.lambda), &d)?;
            }
            adi.push(Run::load(&d.join("report.json"), &a.set, a.lambda, tol)?);
        }
    }
    Ok(Outcome {
        asm_info,
        runs,
        adi,
        reuse,
        code,
    })
}

/// The worst exit code of some runs (1: a tolerance not reached).
fn max_code(done: &[(i32, f64)]) -> i32 {
    done.iter().map(|d| d.0).max().unwrap_or(0)
}

/// `assemble` once per set, side by side; per set its manifest and seconds
/// (`--render-only`: the manifest's own timings).
fn assemble_sets(
    study: &Study,
    at: &Layout<'_>,
    runner: &Runner,
) -> Result<Vec<(String, Value, f64)>> {
    let asm = if runner.render_only {
        PathBuf::from("assemble")
    } else {
        sibling("assemble")?
    };
    let jobs: Vec<Job> = study
        .sets
        .iter()
        .map(|set| Job {
            prog: asm.clone(),
            args: vec![
                "--level".into(),
                study.level.clone(),
                "--re".into(),
                set.re.to_string(),
                "--sc".into(),
                set.sc.to_string(),
                "--out".into(),
                at.bundle(&set.name).display().to_string(),
                "--quiet".into(),
            ],
        })
        .collect();
    let assembled = runner.side_by_side(&jobs)?;
    let mut info = Vec::new();
    for (set, &(_, ta)) in study.sets.iter().zip(&assembled) {
        let man = read_json(&at.bundle(&set.name).join("problem.json"))?;
        let ta = if runner.render_only {
            man["timing_s"]
                .as_object()
                .map(|m| m.values().filter_map(|v| v.as_f64()).sum())
                .unwrap_or(0.0)
        } else {
            ta
        };
        info.push((set.name.clone(), man, ta));
    }
    Ok(info)
}

/// The figures, the page and `study.json`.
fn write_results(
    study: &Study,
    path: &Path,
    out: &Path,
    page_path: &Path,
    outcome: &Outcome,
    seconds: f64,
    jobs: usize,
) -> Result<()> {
    let Outcome {
        asm_info,
        runs,
        adi,
        reuse,
        ..
    } = outcome;
    let page_dir = page_path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let fig = page_dir.join("figures");
    atomic::create_dir(&fig)?;
    let figs2 = fig2_figures(study, runs, &fig)?;
    if let Some(a) = &study.adi_study {
        fig3_figures(a, adi, &fig)?;
    }
    let found = findings(study, runs, adi);
    let page = render(
        study,
        path,
        asm_info,
        runs,
        adi,
        &figs2,
        reuse.clone(),
        &found,
        seconds,
        jobs,
    );
    atomic::write_bytes(page_path, page.as_bytes())?;
    let summary = summary_json(path, &found, runs, adi, reuse, seconds, jobs);
    atomic::write_bytes(
        &out.join("study.json"),
        (serde_json::to_string_pretty(&summary).unwrap() + "\n").as_bytes(),
    )
}

/// Fig. 2 per λ (relative change of K per Newton step, one curve per set)
/// in `fig`; the λ and file name of each.
fn fig2_figures(study: &Study, runs: &[Run], fig: &Path) -> Result<Vec<(f64, String)>> {
    let mut figs2 = Vec::new();
    for &l in &study.lambdas {
        let series: Vec<Series> = study
            .sets
            .iter()
            .filter_map(|s| runs.iter().find(|r| r.set == s.name && r.lambda == l))
            .map(|r| {
                let s = study.set(&r.set);
                Series {
                    label: format!("Set {} (Re {}, Sc {})", r.set, s.re, s.sc),
                    points: r
                        .rel_change
                        .iter()
                        .enumerate()
                        .map(|(i, &v)| ((i + 1) as f64, v))
                        .collect(),
                }
            })
            .collect();
        let name = format!("fig2_lambda_{}", fmt_l(l));
        let f = log_figure(
            &format!(
                "Newton-ADI, λ = {} (tol_Newton {:e}, tol_ADI {:e})",
                fmt_l(l),
                study.newton_tol,
                study.adi_tol
            ),
            "Newton step m",
            "||K_m - K_(m-1)||_F / ||K_m||_F",
            &series,
        );
        write_figure(fig, &name, &f)?;
        figs2.push((l, format!("{name}.svg")));
    }
    Ok(figs2)
}

/// Fig. 3a (relative change and residual per tol_ADI) and Fig. 3b (ADI
/// steps per Newton step) of the ADI study in `fig`.
fn fig3_figures(a: &AdiStudy, adi: &[Run], fig: &Path) -> Result<()> {
    // relative change of K and, as a second curve per tolerance, the
    // normalized Riccati residual, which levels off at about tol_ADI
    let mut series: Vec<Series> = Vec::new();
    for r in adi {
        for (what, v) in [("change", &r.rel_change), ("residual", &r.residual)] {
            series.push(Series {
                label: format!("{what}, tol_ADI {:e}", r.adi_tol),
                points: v
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| ((i + 1) as f64, v))
                    .collect(),
            });
        }
    }
    let f = log_figure(
        &format!(
            "Set {}, λ = {}: rel. change of K and residual per tol_ADI",
            a.set,
            fmt_l(a.lambda)
        ),
        "Newton step m",
        "rel. change of K; normalized residual",
        &series,
    );
    write_figure(fig, "fig3a_adi_tol", &f)?;
    let maxn = adi.iter().map(|r| r.newton_steps()).max().unwrap_or(0);
    let cats: Vec<String> = (1..=maxn).map(|m| m.to_string()).collect();
    let bars: Vec<(String, Vec<f64>)> = adi
        .iter()
        .map(|r| {
            (
                format!("tol_ADI = {:e}", r.adi_tol),
                r.adi_steps.iter().map(|&x| x as f64).collect(),
            )
        })
        .collect();
    let f = bar_figure(
        &format!(
            "Set {}, λ = {}: ADI steps per Newton step (lines: means)",
            a.set,
            fmt_l(a.lambda)
        ),
        "Newton step m",
        "ADI steps",
        &cats,
        &bars,
        true,
    );
    write_figure(fig, "fig3b_adi_steps", &f)?;
    Ok(())
}

/// `study.json`: the findings, every run in brief, the reuse comparison.
fn summary_json(
    path: &Path,
    found: &[Finding],
    runs: &[Run],
    adi: &[Run],
    reuse: &Option<(String, f64, f64)>,
    seconds: f64,
    jobs: usize,
) -> Value {
    serde_json::json!({
        "study": path.display().to_string(),
        "findings": found.iter().map(|f| serde_json::json!({"claim": f.claim, "holds": f.applicable.then_some(f.holds), "applicable": f.applicable, "evidence": f.evidence})).collect::<Vec<_>>(),
        "runs": runs.iter().chain(adi).map(|r| serde_json::json!({
            "set": r.set, "lambda": r.lambda, "adi_tol": r.adi_tol, "newton_steps": r.newton_steps(),
            "adi_steps": r.adi_steps, "rel_change": r.rel_change, "residual": r.residual, "converged": r.converged,
        })).collect::<Vec<_>>(),
        "reuse": reuse.as_ref().map(|(s, m, sep)| serde_json::json!({"set": s, "one_call_seconds": m, "separate_seconds": sep})),
        "seconds": seconds,
        "jobs": jobs,
    })
}

#[allow(clippy::too_many_arguments)]
fn render(
    study: &Study,
    path: &Path,
    asm: &[(String, Value, f64)],
    runs: &[Run],
    adi: &[Run],
    figs2: &[(f64, String)],
    reuse: Option<(String, f64, f64)>,
    found: &[Finding],
    seconds: f64,
    jobs: usize,
) -> String {
    let mut s = String::new();
    page_head(&mut s, study, path, seconds, jobs);
    sizes_section(&mut s, study, asm);
    fig2_section(&mut s, figs2);
    runs_section(&mut s, runs, adi);
    if let Some(a) = &study.adi_study {
        fig3_section(&mut s, a, adi);
    }
    if let Some(reuse) = reuse {
        reuse_section(&mut s, study, reuse);
    }
    findings_section(&mut s, found);
    if !study.notes.is_empty() {
        let _ = writeln!(s, "## Discussion\n\n{}\n", study.notes.trim());
    }
    s
}

/// The title and how the page was made.
fn page_head(s: &mut String, study: &Study, path: &Path, seconds: f64, jobs: usize) {
    let title = if study.title.is_empty() {
        "Numerical study"
    } else {
        &study.title
    };
    let _ = writeln!(s, "# {title}\n");
    let _ = writeln!(
        s,
        "Made by `solve study {}` on {} ({:.0} s in all, {}). Every number below comes from the reports under this directory.\n",
        path.display(),
        flowlqr::report::now_rfc3339(),
        seconds,
        if jobs > 1 {
            format!("{jobs} programs at a time, so a run's own seconds include sharing the machine; the λ-reuse comparison ran alone")
        } else {
            "one program at a time".into()
        }
    );
}

/// "Sets and sizes": per set its parameters, sizes, functionals and assembly cost.
fn sizes_section(s: &mut String, study: &Study, asm: &[(String, Value, f64)]) {
    let _ = writeln!(s, "## Sets and sizes\n\nMesh level `{}`; tol_Newton = {:e}, tol_ADI = {:e}, heuristic Penzl shifts.\n", study.level, study.newton_tol, study.adi_tol);
    let _ = writeln!(s, "| set | Re | Sc | Re·Sc | nv | np | nc | q | drag | lift | assemble s | peak MiB |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for (name, man, ta) in asm {
        let set = study.set(name);
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} | {} | {} | {:.4e} | {:.4e} | {:.4e} | {ta:.1} | {:.0} |",
            set.re,
            set.sc,
            set.re * set.sc,
            man["nv"],
            man["np"],
            man["nc"],
            man["q"].as_f64().unwrap_or(f64::NAN),
            man["drag"].as_f64().unwrap_or(f64::NAN),
            man["lift"].as_f64().unwrap_or(f64::NAN),
            man["peak_rss_bytes"].as_f64().unwrap_or(0.0) / 1048576.0
        );
    }
}

/// "Fig. 2": the figure per λ.
fn fig2_section(s: &mut String, figs2: &[(f64, String)]) {
    let _ = writeln!(
        s,
        "\n## Fig. 2: relative change of K over the Newton steps\n"
    );
    for (l, f) in figs2 {
        let _ = writeln!(s, "![Fig. 2, λ = {}](figures/{f})\n", fmt_l(*l));
    }
}

/// "Runs": every solve with its status, steps, verdict, times and memory.
fn runs_section(s: &mut String, runs: &[Run], adi: &[Run]) {
    let _ = writeln!(s, "## Runs\n\n| run | set | λ | tol_ADI | status | Newton | ADI total | ADI avg | final rel. change | final residual | closed loop | shifts s | factor s | solves s | spectra s | total s | peak MiB |\n| --- | --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |");
    let kinds = runs
        .iter()
        .map(|r| (r, "λ list"))
        .chain(adi.iter().map(|r| (r, "tol_ADI study")));
    for (r, kind) in kinds {
        let rep = &r.report;
        // this λ's own time (older reports: the process's so far)
        let own = rep["seconds"]["lambda"]
            .as_f64()
            .unwrap_or_else(|| sec(rep, "total_so_far"));
        let _ = writeln!(
            s,
            "| {kind} | {} | {} | {:e} | {} | {} | {} | {:.1} | {:.2e} | {:.2e} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0} |",
            r.set,
            fmt_l(r.lambda),
            r.adi_tol,
            if r.converged { "converged".to_string() } else { format!("not converged: {}", r.why) },
            r.newton_steps(),
            r.adi_total(),
            r.adi_total() as f64 / r.newton_steps().max(1) as f64,
            r.rel_change.last().copied().unwrap_or(f64::NAN),
            r.residual.last().copied().unwrap_or(f64::NAN),
            match rep["closed_loop_verdict"].as_str() {
                Some("unstable") => "**unstable**",
                Some(word) => word,
                None => "not checked",
            },
            sec(rep, "shifts"),
            sec(rep, "factorizations"),
            sec(rep, "solves"),
            sec(rep, "spectra"),
            own,
            rep["peak_memory_bytes"].as_f64().unwrap_or(0.0) / 1048576.0
        );
    }
    let _ = writeln!(s, "\nWith several λ in one call the reports share the process: their times are per λ, the peak memory is the process's.\n");
}

/// "Fig. 3": the ADI study's figures and table.
fn fig3_section(s: &mut String, a: &AdiStudy, adi: &[Run]) {
    let _ = writeln!(
        s,
        "## Fig. 3: Set {}, λ = {}, tol_ADI in {:?}\n",
        a.set,
        fmt_l(a.lambda),
        a.adi_tols
    );
    let _ = writeln!(
        s,
        "![Fig. 3a](figures/fig3a_adi_tol.svg)\n\n![Fig. 3b](figures/fig3b_adi_steps.svg)\n"
    );
    let _ = writeln!(s, "| tol_ADI | Newton steps | ADI steps per Newton step | average |\n| ---: | ---: | --- | ---: |");
    for r in adi {
        let _ = writeln!(
            s,
            "| {:e} | {} | {:?} | {:.1} |",
            r.adi_tol,
            r.newton_steps(),
            r.adi_steps,
            r.adi_total() as f64 / r.newton_steps().max(1) as f64
        );
    }
    s.push('\n');
}

/// "Reuse across λ": one call for all λ against one call per λ.
fn reuse_section(s: &mut String, study: &Study, (name, one, sep): (String, f64, f64)) {
    let _ = writeln!(
        s,
        "## Reuse across λ\n\nSet {name}: `solve --lambda {}` in one call took {one:.1} s, one call per λ {sep:.1} s in all (ratio {:.2}): the factorizations and the shifts are computed once.\n",
        study.lambdas.iter().map(|l| fmt_l(*l)).collect::<Vec<_>>().join(","),
        sep / one.max(1e-9)
    );
}

/// "The paper's findings on our numbers".
fn findings_section(s: &mut String, found: &[Finding]) {
    let _ = writeln!(s, "## The paper's findings on our numbers\n\n| finding | ours | evidence |\n| --- | --- | --- |");
    for f in found {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            f.claim,
            if !f.applicable {
                "n/a"
            } else if f.holds {
                "yes"
            } else {
                "**no**"
            },
            f.evidence
        );
    }
    s.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sh(script: &str) -> Job {
        Job {
            prog: PathBuf::from("/bin/sh"),
            args: vec!["-c".into(), script.into()],
        }
    }

    /// Jobs side by side: the results in the jobs' order whatever finishes
    /// first, exit code 1 a result; any other code fails the batch, naming
    /// the program, and no job starts after it.
    #[test]
    fn jobs_run_side_by_side_in_order() {
        let jobs = [
            sh("sleep 0.4; exit 0"),
            sh("sleep 0.4; exit 1"),
            sh("exit 0"),
        ];
        let t = Instant::now();
        let done = run_jobs(&jobs, 2, true).unwrap();
        assert_eq!(done.iter().map(|d| d.0).collect::<Vec<_>>(), [0, 1, 0]);
        // one after the other would take at least 0.8 s
        let took = t.elapsed().as_secs_f64();
        assert!(done[0].1 >= 0.4 && took < 0.75, "{took} s");
        let dir = std::env::temp_dir().join(format!("flowlqr-jobs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mark = dir.join("late");
        let late = format!("mkdir -p {} && touch {}", dir.display(), mark.display());
        let jobs = [sh("exit 3"), sh("sleep 0.2"), sh(&late)];
        let err = run_jobs(&jobs, 2, true).unwrap_err().to_string();
        assert!(err.contains("/bin/sh") && err.contains("exit 3"), "{err}");
        assert!(!mark.exists(), "a job started after the failure");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// `"spectra": false` turns every solve call's closed-loop check off.
    #[test]
    fn spectra_key_reaches_the_solve_calls() {
        let read = |extra: &str| -> Study {
            serde_json::from_str(&format!(
                r#"{{"level": "tiny", "sets": [{{"name": "I", "re": 1, "sc": 1}}], "lambdas": [1]{extra}}}"#
            ))
            .unwrap()
        };
        let call = |s: &Study| s.solve_call(Path::new("b"), Path::new("o"), "1", 1e-7);
        assert!(!call(&read("")).contains(&"--no-spectra".to_string()));
        assert!(call(&read(r#", "spectra": false"#)).contains(&"--no-spectra".to_string()));
    }
}

#[cfg(test)]
mod finding_tests {
    use super::*;
    use serde_json::json;

    fn study(sets: &[(&str, f64, f64)], lambdas: &[f64]) -> Study {
        let sets: Vec<Value> = sets
            .iter()
            .map(|(n, re, sc)| json!({"name": n, "re": re, "sc": sc}))
            .collect();
        serde_json::from_value(json!({"level": "tiny", "sets": sets, "lambdas": lambdas})).unwrap()
    }

    /// A run with the given relative changes per Newton step (one ADI step
    /// each), converged.
    fn run(set: &str, lambda: f64, rel: &[f64]) -> Run {
        let steps: Vec<Value> = rel
            .iter()
            .map(|c| json!({"rel_change": c, "residual": c, "adi_steps": 1}))
            .collect();
        let report = json!({"steps": steps, "status": {"converged": true, "why": "test"}});
        Run::from_report(report, set, lambda, 1e-7)
    }

    fn verdict<'a>(f: &'a [Finding], start: &str) -> &'a Finding {
        f.iter().find(|x| x.claim.starts_with(start)).unwrap()
    }

    #[test]
    fn newton_steps_per_lambda_and_per_product_are_judged_from_the_runs() {
        let s = study(&[("I", 1.0, 1.0), ("II", 10.0, 10.0)], &[1.0, 10.0]);
        let growing = [
            run("I", 1.0, &[1.0, 0.1]),
            run("I", 10.0, &[1.0, 0.1, 0.01]),
            run("II", 1.0, &[1.0, 0.1, 0.01]),
            run("II", 10.0, &[1.0, 0.1, 0.01, 1e-3]),
        ];
        let f = findings(&s, &growing, &[]);
        assert!(verdict(&f, "More Newton steps for larger λ").holds);
        assert!(verdict(&f, "More Newton steps for larger Re·Sc").holds);
        // one set takes fewer steps at the larger λ: that claim fails, the
        // other still holds
        let mut shrinking = growing.clone();
        shrinking[3] = run("II", 10.0, &[1.0, 0.5]);
        let f = findings(&s, &shrinking, &[]);
        let l = verdict(&f, "More Newton steps for larger λ");
        assert!(!l.holds && l.applicable, "{}", l.evidence);
        assert!(l.evidence.contains("II: [3, 2]"), "{}", l.evidence);
        // no group of two sets with one product: no such finding at all
        assert!(f.iter().all(|x| !x.claim.starts_with("Within a group")));
    }

    #[test]
    fn within_a_group_the_larger_re_is_compared_with_the_smaller() {
        let s = study(&[("III", 10.0, 10.0), ("V", 100.0, 1.0)], &[1.0]);
        let slower = [
            run("III", 1.0, &[1.0, 0.1]),
            run("V", 1.0, &[1.0, 0.1, 0.01]),
        ];
        let f = findings(&s, &slower, &[]);
        let g = verdict(&f, "Within a group");
        assert!(g.holds, "{}", g.evidence);
        assert!(
            g.evidence.starts_with("slower in 1, faster in 0"),
            "{}",
            g.evidence
        );
        let faster = [
            run("III", 1.0, &[1.0, 0.1, 0.01]),
            run("V", 1.0, &[1.0, 0.1]),
        ];
        assert!(!verdict(&findings(&s, &faster, &[]), "Within a group").holds);
        // one λ and one product: those two claims cannot be tested
        assert!(!verdict(&f, "More Newton steps for larger λ").applicable);
        assert!(!verdict(&f, "More Newton steps for larger Re·Sc").applicable);
    }

    #[test]
    fn quadratic_convergence_and_stagnation_are_read_from_the_changes() {
        assert!(run("I", 1.0, &[1.0, 1e-1, 1e-3, 1e-7]).quadratic());
        assert!(!run("I", 1.0, &[1.0, 0.5, 0.25, 0.125]).quadratic());
        // residuals flat over the last three steps while the change, once
        // small, jumps back up: stagnation
        let mut r = run("I", 1.0, &[1.0, 1e-4, 1e-5, 1e-5]);
        r.residual = vec![1e-1, 1e-6, 1e-6, 1e-6];
        assert!(r.stagnates());
        let fine = run("I", 1.0, &[1.0, 1e-2, 1e-4, 1e-8]);
        assert!(!fine.stagnates());
    }
}
