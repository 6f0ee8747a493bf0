//! The report of `assemble simulate` (the nonlinear flow in time) as a type:
//! what it writes as `simulation.json`. The keys are the public interface of
//! that file (docs/assemble.md, "assemble simulate"); a field added here is a
//! key added there.

use crate::flow::transient::{periodic, Periodic, Sample};
use serde::Serialize;
use std::collections::BTreeMap;

/// The time scheme of `assemble simulate`.
pub const SCHEME: &str = "BDF2 (BDF1 first step), Newton per step from the extrapolated state; feedback through the Robin control, its velocity part implicit in Newton (Woodbury), its concentration part at the extrapolated state";

/// `simulation.json` of `assemble simulate`.
#[derive(Clone, Debug, Serialize)]
pub struct NonlinearReport {
    #[serde(flatten)]
    pub header: flowlqr::report::Header,
    /// The gain file of the closed loop; `null`: the open loop only.
    pub feedback: Option<String>,
    pub scheme: &'static str,
    pub options: NonlinearOptions,
    pub perturbation: Perturbation,
    /// `open` and, with a feedback, `closed`.
    pub runs: BTreeMap<String, NonlinearRun>,
    pub seconds: Total,
    pub peak_memory_bytes: Option<u64>,
}

/// The options of the run.
#[derive(Clone, Debug, Serialize)]
pub struct NonlinearOptions {
    pub t_end: f64,
    pub dt: f64,
    pub perturb: f64,
    pub vtu_every: usize,
    pub max_newton: usize,
}

/// The initial perturbation of the steady state.
#[derive(Clone, Debug, Serialize)]
pub struct Perturbation {
    /// `rightmost eigenvector` or `none`.
    pub direction: &'static str,
    /// Its eigenvalue, `[re, im]`.
    pub eigenvalue: Option<[f64; 2]>,
    /// `||x_w||_M` of the steady state.
    #[serde(rename = "steady_norm_M")]
    pub steady_norm_m: f64,
}

/// One trajectory in brief (the samples are in `open.csv`, `closed.csv`).
#[derive(Clone, Debug, Serialize)]
pub struct NonlinearRun {
    /// Least-squares slope of `ln(energy) / 2` over the second half.
    pub growth_rate: f64,
    pub energy_initial: Option<f64>,
    pub energy_final: Option<f64>,
    pub steps: usize,
    /// `false`: the run stopped at `t_reached` for the reason `failure`.
    pub completed: bool,
    pub t_reached: Option<f64>,
    pub failure: Option<String>,
    pub newton_iterations: usize,
    pub seconds: f64,
    pub seconds_per_step: f64,
    /// Extremes and period of the forces over the last third of the run.
    pub last_third: Periodic,
    /// On the built-in cylinder: the DFG benchmark's coefficients.
    pub dfg: Option<DfgCoefficients>,
}

/// The DFG benchmark's coefficients, `c = 2 F / (U_mean^2 D)`,
/// `St = D / (U_mean T)` (Schäfer-Turek 1996).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct DfgCoefficients {
    pub c_d_max: f64,
    pub c_l_max: f64,
    pub c_l_min: f64,
    pub strouhal: Option<f64>,
}

/// Wall-clock seconds of the whole command.
#[derive(Clone, Debug, Serialize)]
pub struct Total {
    pub total: f64,
}

impl NonlinearRun {
    /// The summary of the samples `smp` of a run that took `seconds` and
    /// ended with `failure` (if it did); on the cylinder (`dfg`: the mean
    /// inflow velocity and the diameter) with the benchmark's coefficients.
    pub fn of(
        smp: &[Sample],
        seconds: f64,
        failure: Option<String>,
        dfg: Option<(f64, f64)>,
    ) -> NonlinearRun {
        let e: Vec<(f64, f64)> = smp.iter().map(|s| (s.t, s.energy)).collect();
        let per = periodic(smp, 1.0 / 3.0);
        let dfg = dfg.map(|(u_mean, d)| {
            let c = 2.0 / (u_mean * u_mean * d);
            DfgCoefficients {
                c_d_max: c * per.drag_max,
                c_l_max: c * per.lift_max,
                c_l_min: c * per.lift_min,
                strouhal: per.lift_period.map(|t| d / (u_mean * t)),
            }
        });
        NonlinearRun {
            growth_rate: flowlqr::simulation::growth_rate(&e),
            energy_initial: smp.first().map(|s| s.energy),
            energy_final: smp.last().map(|s| s.energy),
            steps: smp.len().saturating_sub(1),
            completed: failure.is_none(),
            t_reached: smp.last().map(|s| s.t),
            failure,
            newton_iterations: smp.iter().map(|s| s.newton).sum(),
            seconds,
            seconds_per_step: seconds / smp.len().max(1) as f64,
            last_third: per,
            dfg,
        }
    }
}

impl NonlinearReport {
    /// The report as pretty-printed JSON, with a final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report serializes") + "\n"
    }
}
