//! The report of a solve as a type: what `solve` writes as `report.json`
//! and what a library caller gets from the same outcome
//! ([`SolveReport::new`]). The keys are the public interface of
//! `report.json` (docs/solve.md, "What comes out"); a field added here is a
//! key added there.

use crate::format::bundle::Bundle;
use crate::operator::{MemoryBudget, OpStats};
use crate::output::report::{self, Header};
use crate::riccati::newton::{Equation, NewtonForm, NewtonOptions, NewtonStep, ShiftSource};
use crate::riccati::radi::{RadiStep, RESIDUAL_TOL};
use crate::riccati::shifts::ShiftInfo;
use crate::system::{InitialInfo, Method, SolveOutcome, Spectra, StartOptions};
use serde::Serialize;

/// The definition of the normalized residual every report uses.
pub const RESIDUAL_DEFINITION: &str = "||Π~ R(X) Π~^T||_2 / ||λ Π~ C^T C Π~^T||_2 (control; B B^T for the filter), from low-rank factors";

/// `report.json` of one λ.
#[derive(Clone, Debug, Serialize)]
pub struct SolveReport {
    #[serde(flatten)]
    pub header: Header,
    pub sizes: Sizes,
    /// The operator and its LU engine.
    pub operator: String,
    pub options: ReportOptions,
    pub status: Status,
    /// Steps of the method that solved the equation: RADI steps, or Newton
    /// steps (their ADI steps are `adi_steps_total`).
    pub iterations: usize,
    /// RADI: the rank of the solution factor.
    pub solution_rank: Option<usize>,
    pub newton_steps: usize,
    pub adi_steps_total: usize,
    pub adi_steps_average: f64,
    pub final_rel_change: Option<f64>,
    pub final_residual: Option<f64>,
    pub method: Method,
    pub radi_steps: Vec<RadiStep>,
    pub residual_definition: &'static str,
    pub steps: Vec<NewtonStep>,
    pub initial_feedback: InitialInfo,
    pub spectra: Spectra,
    pub closed_loop_stable: Option<bool>,
    /// `stable`, `unstable`, `uncertified` or `not checked`.
    pub closed_loop_verdict: &'static str,
    pub shifts: Vec<[f64; 2]>,
    pub ritz_values: ShiftInfo,
    pub shifts_refreshed_before_steps: Vec<usize>,
    pub shift_sets: Vec<Vec<[f64; 2]>>,
    pub counts: OpStats,
    pub seconds: Seconds,
    pub peak_memory_bytes: Option<u64>,
    pub memory: Memory,
    /// The files written beside the report.
    pub files: Vec<String>,
}

/// The bundle's sizes.
#[derive(Clone, Debug, Serialize)]
pub struct Sizes {
    pub nv: usize,
    pub np: usize,
    pub nc: usize,
    pub m: usize,
    pub mc: usize,
    pub p: usize,
    pub n: usize,
    pub manifold_dim: usize,
}

/// The options as the run used them.
#[derive(Clone, Debug, Serialize)]
pub struct ReportOptions {
    pub equation: Equation,
    pub lambda: f64,
    pub newton_tol: f64,
    /// The residual tolerance the run stopped at: RADI's (1e-10 unless
    /// given), Newton's only when given.
    pub residual_tol: Option<f64>,
    pub adi_tol: f64,
    pub max_newton: usize,
    pub max_adi: usize,
    /// `penzl`, `projection`, or the file of given shifts.
    pub shifts: String,
    /// Penzl's `l0`, `k+`, `k-` (`--num-shifts`, `--arnoldi-plus`,
    /// `--arnoldi-minus`); 0 when the shifts are not Penzl's (`projection`,
    /// a file), which use none of them.
    pub num_shifts: usize,
    pub arnoldi_plus: usize,
    pub arnoldi_minus: usize,
    pub memory_budget_bytes: usize,
    pub memory_budget: String,
    pub line_search: bool,
    pub threads: usize,
    pub lanes: usize,
    /// `residual` or `kleinman`.
    pub newton_form: String,
    pub inexact_forcing: Option<f64>,
    /// `bernoulli` or `zero`.
    pub initial: String,
    /// Where K0 came from: a file, `bundle K0`, `none`, `none (K0 = 0)`.
    pub k0: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Status {
    pub converged: bool,
    /// The criterion that stopped a converged run, or why it did not converge.
    pub why: String,
}

/// Seconds by phase.
#[derive(Clone, Debug, Serialize)]
pub struct Seconds {
    pub load: f64,
    pub setup_factorizations: f64,
    pub shifts: f64,
    pub spectra: f64,
    pub initial_feedback: f64,
    pub newton: f64,
    pub factorizations: f64,
    pub solves: f64,
    pub write: f64,
    /// This λ's own time, writing included.
    pub lambda: f64,
    /// The process so far (also under its old name `total_so_far`).
    pub total_so_far: f64,
    pub total: f64,
}

/// The budget bounds the cached factorizations at every moment; the rest of
/// the process is the working set.
#[derive(Clone, Debug, Serialize)]
pub struct Memory {
    pub memory_budget: usize,
    pub peak_factor_bytes: usize,
    pub working_set_bytes: Option<usize>,
    /// What the process's live allocations may reach before cached
    /// factorizations leave ([`crate::machine::MEMORY_CEILING`] of the
    /// machine's memory); `counts.evictions_for_memory` says how often it
    /// bound.
    pub memory_ceiling: Option<usize>,
}

/// What the report needs besides the outcome: where the options came from
/// and the times only the caller knows.
#[derive(Clone, Debug, Default)]
pub struct ReportContext {
    pub command: String,
    /// `--shifts` as given (`penzl`, `projection`, a file); derived from
    /// the options when empty.
    pub shifts: String,
    /// Where K0 came from (see [`ReportOptions::k0`]).
    pub k0: String,
    pub threads: usize,
    pub load_seconds: f64,
    pub write_seconds: f64,
    /// Seconds since the process (or the caller's run) began.
    pub total_seconds: f64,
    pub files: Vec<String>,
}

impl SolveReport {
    /// The report of `out`, one λ of a solve of `b` with `opts` and `start`
    /// (`opts.lambda` is replaced by `lambda`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        b: &Bundle,
        out: &SolveOutcome,
        opts: &NewtonOptions,
        start: &StartOptions,
        lambda: f64,
        budget: MemoryBudget,
        ctx: &ReportContext,
    ) -> SolveReport {
        let r = &out.result;
        let s = b.sizes();
        let adi_total = r.adi_steps_total();
        let peak = report::peak_rss_bytes();
        SolveReport {
            header: Header::new(
                "flowlqr solve",
                env!("CARGO_PKG_VERSION"),
                &ctx.command,
                &b.dir,
            ),
            sizes: Sizes {
                nv: s.nv,
                np: s.np,
                nc: s.nc,
                m: s.m,
                mc: s.mc,
                p: s.p,
                n: s.n(),
                manifold_dim: s.n() - s.np,
            },
            operator: out.operator.clone(),
            options: ReportOptions::new(out, opts, start, lambda, budget, ctx),
            status: Status {
                converged: r.converged,
                why: r.why.clone(),
            },
            iterations: r.iterations(),
            solution_rank: r.solution_rank(),
            newton_steps: r.steps.len(),
            adi_steps_total: adi_total,
            adi_steps_average: if r.steps.is_empty() {
                0.0
            } else {
                adi_total as f64 / r.steps.len() as f64
            },
            final_rel_change: r.final_rel_change(),
            final_residual: r.final_residual(),
            method: out.method,
            radi_steps: r.radi.clone(),
            residual_definition: RESIDUAL_DEFINITION,
            steps: r.steps.clone(),
            initial_feedback: out.initial.clone(),
            spectra: out.spectra.clone(),
            closed_loop_stable: out.spectra.closed_loop_stable,
            closed_loop_verdict: out.spectra.verdict_word(),
            shifts: r.shifts.iter().map(|q| [q.re, q.im]).collect(),
            ritz_values: r.shift_info.clone(),
            shifts_refreshed_before_steps: r.shifts_refreshed.clone(),
            shift_sets: r
                .shift_sets
                .iter()
                .map(|set| set.iter().map(|q| [q.re, q.im]).collect())
                .collect(),
            counts: out.stats.clone(),
            seconds: Seconds::new(out, ctx),
            peak_memory_bytes: peak,
            memory: Memory::new(&out.stats, peak),
            files: ctx.files.clone(),
        }
    }

    /// The report as `report.json` holds it (pretty JSON, a final newline).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report serializes") + "\n"
    }
}

impl ReportOptions {
    /// The options of one λ as the run used them (`ctx` adds what only the
    /// caller knows: `--shifts` as given, where K0 came from, threads).
    fn new(
        out: &SolveOutcome,
        opts: &NewtonOptions,
        start: &StartOptions,
        lambda: f64,
        budget: MemoryBudget,
        ctx: &ReportContext,
    ) -> ReportOptions {
        ReportOptions {
            equation: opts.equation,
            lambda,
            newton_tol: opts.newton_tol,
            residual_tol: match out.method {
                Method::Radi => Some(opts.residual_tol.unwrap_or(RESIDUAL_TOL)),
                Method::Newton => opts.residual_tol,
            },
            adi_tol: opts.adi_tol,
            max_newton: opts.max_newton,
            max_adi: opts.max_adi,
            shifts: if ctx.shifts.is_empty() {
                match opts.shifts {
                    ShiftSource::Penzl { .. } => "penzl".into(),
                    ShiftSource::Projection => "projection".into(),
                    ShiftSource::Given(_) => "given".into(),
                }
            } else {
                ctx.shifts.clone()
            },
            num_shifts: match opts.shifts {
                ShiftSource::Penzl { l0, .. } => l0,
                _ => 0,
            },
            arnoldi_plus: match opts.shifts {
                ShiftSource::Penzl { kp, .. } => kp,
                _ => 0,
            },
            arnoldi_minus: match opts.shifts {
                ShiftSource::Penzl { km, .. } => km,
                _ => 0,
            },
            memory_budget_bytes: out.stats.factor_budget_bytes,
            memory_budget: budget.describe(),
            line_search: opts.line_search,
            threads: ctx.threads.max(1),
            lanes: opts.lanes,
            newton_form: match opts.form {
                NewtonForm::Residual => "residual".into(),
                NewtonForm::Kleinman => "kleinman".into(),
            },
            inexact_forcing: opts.inexact,
            initial: format!("{:?}", start.initial).to_lowercase(),
            k0: ctx.k0.clone(),
        }
    }
}

impl Seconds {
    fn new(out: &SolveOutcome, ctx: &ReportContext) -> Seconds {
        let r = &out.result;
        Seconds {
            load: ctx.load_seconds,
            setup_factorizations: out.setup_seconds,
            shifts: r.shift_seconds,
            spectra: out.spectra.seconds,
            initial_feedback: out.initial.seconds,
            newton: r.steps.iter().map(|st| st.seconds).sum(),
            factorizations: out.stats.factor_seconds,
            solves: out.stats.solve_seconds,
            write: ctx.write_seconds,
            lambda: out.seconds + ctx.write_seconds,
            total_so_far: ctx.total_seconds,
            total: ctx.total_seconds,
        }
    }
}

impl Memory {
    fn new(stats: &OpStats, peak: Option<u64>) -> Memory {
        Memory {
            memory_budget: stats.factor_budget_bytes,
            peak_factor_bytes: stats.peak_factor_bytes,
            working_set_bytes: peak.map(|p| (p as usize).saturating_sub(stats.peak_factor_bytes)),
            memory_ceiling: crate::machine::memory_ceiling_bytes(),
        }
    }
}

/// `summary.json` of a solve over several λ: one row per λ and the totals.
#[derive(Clone, Debug, Serialize)]
pub struct SolveSummary {
    pub tool: String,
    pub version: String,
    pub date: String,
    pub command: String,
    pub lambdas: Vec<SummaryRow>,
    pub all_converged: bool,
    pub seconds: SummarySeconds,
    pub peak_memory_bytes: Option<u64>,
}

/// One λ of a [`SolveSummary`].
#[derive(Clone, Debug, Serialize)]
pub struct SummaryRow {
    pub lambda: f64,
    /// Its folder, `lambda_<L>`.
    pub dir: String,
    pub converged: bool,
    pub method: Method,
    pub iterations: usize,
    pub solution_rank: Option<usize>,
    pub newton_steps: usize,
    pub adi_steps_total: usize,
    pub final_residual: Option<f64>,
    pub final_rel_change: Option<f64>,
    pub closed_loop_stable: Option<bool>,
    pub closed_loop_verdict: &'static str,
    /// This λ's own time.
    pub seconds: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct SummarySeconds {
    pub load: f64,
    pub setup_factorizations: f64,
    pub lambdas: f64,
    pub total: f64,
}

impl SolveSummary {
    /// The summary of the outcomes of `lambdas` (in the same order); `dir_of`
    /// names each λ's folder; `ctx` gives the command, the load time and the
    /// total.
    pub fn new(
        lambdas: &[f64],
        outcomes: &[SolveOutcome],
        dir_of: &dyn Fn(f64) -> String,
        ctx: &ReportContext,
    ) -> SolveSummary {
        let lambdas: Vec<SummaryRow> = lambdas
            .iter()
            .zip(outcomes)
            .map(|(&lambda, o)| {
                let r = &o.result;
                SummaryRow {
                    lambda,
                    dir: dir_of(lambda),
                    converged: r.converged,
                    method: o.method,
                    iterations: r.iterations(),
                    solution_rank: r.solution_rank(),
                    newton_steps: r.steps.len(),
                    adi_steps_total: r.adi_steps_total(),
                    final_residual: r.final_residual(),
                    final_rel_change: r.final_rel_change(),
                    closed_loop_stable: o.spectra.closed_loop_stable,
                    closed_loop_verdict: o.spectra.verdict_word(),
                    seconds: o.seconds,
                }
            })
            .collect();
        SolveSummary {
            tool: "flowlqr solve".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            date: report::now_rfc3339(),
            command: ctx.command.clone(),
            lambdas,
            all_converged: outcomes.iter().all(|o| o.result.converged),
            seconds: SummarySeconds {
                load: ctx.load_seconds,
                setup_factorizations: outcomes.iter().map(|o| o.setup_seconds).sum(),
                lambdas: outcomes.iter().map(|o| o.seconds).sum(),
                total: ctx.total_seconds,
            },
            peak_memory_bytes: report::peak_rss_bytes(),
        }
    }

    /// The summary as `summary.json` holds it.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary serializes") + "\n"
    }
}
