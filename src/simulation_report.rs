//! The report of `solve simulate` (the linearized system in time) as a type:
//! what it writes as `simulation.json` and what a library caller gets from
//! the same trajectories ([`SimulationReport::new`]). The keys are the
//! public interface of `simulation.json` (docs/solve.md, "solve simulate").

use crate::analysis::simulation::{SimOptions, Trajectory};
use crate::format::bundle::Bundle;
use crate::output::report::Header;
use serde::Serialize;

/// The time scheme `solve simulate` integrates with.
pub const SCHEME: &str =
    "Crank-Nicolson (trapezoidal rule), pressure as Lagrange multiplier at the new time level";

/// `simulation.json` of `solve simulate`.
#[derive(Clone, Debug, Serialize)]
pub struct SimulationReport {
    #[serde(flatten)]
    pub header: Header,
    /// The gain file of the closed loop; `null`: the open loop only.
    pub feedback: Option<String>,
    pub scheme: &'static str,
    pub options: SimulationOptions,
    pub x0: InitialState,
    pub open: RunSummary,
    /// `null` without a feedback.
    pub closed: Option<RunSummary>,
    pub seconds: Total,
    pub peak_memory_bytes: Option<u64>,
}

/// The options of the run as the report records them.
#[derive(Clone, Debug, Serialize)]
pub struct SimulationOptions {
    pub t_end: f64,
    /// The step taken: `t_end` over a whole number of steps.
    pub dt: f64,
    /// `--dt` as given.
    pub dt_requested: f64,
    pub every: usize,
    /// `--x0` as given (`rightmost`, `ones` or a file).
    pub x0: String,
}

/// Where the initial state came from.
#[derive(Clone, Debug, Serialize)]
pub struct InitialState {
    /// `rightmost eigenvector`, `ones`, `file`, ...
    pub source: String,
    /// The eigenvalue whose eigenvector is the start, `[re, im]`.
    pub eigenvalue: Option<[f64; 2]>,
    /// Relative size of the part of a given x0 off the manifold (removed).
    pub removed_off_manifold: f64,
    pub seconds: f64,
}

/// One trajectory in brief (the samples are in `open.csv`, `closed.csv`).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// Least-squares slope of `ln(energy) / 2` over the second half.
    pub growth_rate: f64,
    pub steps: usize,
    pub seconds: f64,
    pub energy_initial: Option<f64>,
    pub energy_final: Option<f64>,
}

impl RunSummary {
    pub fn of(tr: &Trajectory) -> RunSummary {
        RunSummary {
            growth_rate: tr.growth_rate,
            steps: tr.steps,
            seconds: tr.seconds,
            energy_initial: tr.energy.first().copied(),
            energy_final: tr.energy.last().copied(),
        }
    }
}

/// Wall-clock seconds of the whole command.
#[derive(Clone, Debug, Serialize)]
pub struct Total {
    pub total: f64,
}

impl SimulationReport {
    /// The report of the open-loop trajectory `open` (and `closed`, with
    /// the gain file `feedback`) of `b`, run with `opts` from `x0`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        b: &Bundle,
        feedback: Option<&std::path::Path>,
        opts: &SimOptions,
        x0_option: &str,
        x0: InitialState,
        open: &Trajectory,
        closed: Option<&Trajectory>,
        total_seconds: f64,
        command: &str,
    ) -> SimulationReport {
        SimulationReport {
            header: Header::new(
                "flowlqr solve simulate",
                env!("CARGO_PKG_VERSION"),
                command,
                &b.dir,
            ),
            feedback: feedback.map(|f| f.display().to_string()),
            scheme: SCHEME,
            options: SimulationOptions {
                t_end: opts.t_end,
                dt: opts.t_end / open.steps.max(1) as f64,
                dt_requested: opts.dt,
                every: opts.every,
                x0: x0_option.into(),
            },
            x0,
            open: RunSummary::of(open),
            closed: closed.map(RunSummary::of),
            seconds: Total {
                total: total_seconds,
            },
            peak_memory_bytes: crate::machine::peak_rss_bytes(),
        }
    }

    /// The report as pretty-printed JSON, with a final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report serializes") + "\n"
    }
}
