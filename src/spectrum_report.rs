//! The report of `solve spectrum` as a type: what it writes as
//! `spectrum.json` and what a library caller gets from the same spectrum
//! ([`SpectrumReport::new`]). The keys are the public interface of
//! `spectrum.json` (docs/solve.md, "solve spectrum"); a field added here is
//! a key added there.

use crate::analysis::region::SearchRegion;
use crate::analysis::spectrum::{Spectrum, SpectrumOptions};
use crate::format::bundle::Bundle;
use crate::operator::OpStats;
use crate::output::report::Header;
use crate::riccati::newton::Equation;
use serde::Serialize;

/// `spectrum.json`.
#[derive(Clone, Debug, Serialize)]
pub struct SpectrumReport {
    #[serde(flatten)]
    pub header: Header,
    /// Which closed loop: `control` (`A - B K`) or `filter` (`A - L C`).
    pub equation: Equation,
    /// The gain file of the closed loop; `null`: the open loop.
    pub feedback: Option<String>,
    /// `true` (certified stable), `false` (an unstable eigenvalue found) or
    /// `null` (neither: the discs left part of the search region uncovered).
    pub closed_loop_stable: Option<bool>,
    /// `stable`, `unstable` or `uncertified`.
    pub verdict: &'static str,
    /// The unstable eigenvalues found, in words (empty when none).
    pub unstable: String,
    /// The parts of `i [0, omega_max]` outside every certified disc.
    pub gaps: Vec<[f64; 2]>,
    /// Points of the search region right of the axis that no disc covers.
    pub uncovered: Vec<[f64; 2]>,
    pub search_region: SearchRegion,
    /// The eigenvalues (the rightmost `count` of them) and every shift run.
    pub spectrum: Spectrum,
    pub options: SpectrumReportOptions,
    pub counts: OpStats,
    pub peak_memory_bytes: Option<u64>,
}

/// The options of the search, as the report records them.
#[derive(Clone, Debug, Serialize)]
pub struct SpectrumReportOptions {
    /// `--omega-max` when given; `null`: the region derived from the pencil.
    pub omega_max: Option<f64>,
    pub max_shifts: usize,
    /// `--spectrum-off-axis`.
    pub max_off_axis: usize,
    /// `--spectrum-offset`: how far right of the axis the walk's shifts go,
    /// in the chords they are expected to certify.
    pub offset: f64,
    pub krylov: usize,
    pub tol: f64,
    /// `--spectrum-shift` points, `[re, im]`.
    pub extra_shifts: Vec<[f64; 2]>,
}

impl SpectrumReport {
    /// The report of `sp`, the spectrum of `b`'s open loop (`feedback`
    /// `None`) or closed loop, keeping its `count` rightmost eigenvalues
    /// (the verdict and the unstable ones are taken before that cut).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        b: &Bundle,
        equation: Equation,
        feedback: Option<&std::path::Path>,
        mut sp: Spectrum,
        count: usize,
        opts: &SpectrumOptions,
        counts: OpStats,
        command: &str,
    ) -> SpectrumReport {
        let closed_loop_stable = sp.verdict;
        let verdict = sp.verdict_word();
        let unstable = sp.describe_unstable();
        sp.truncate(count);
        SpectrumReport {
            header: Header::new(
                "flowlqr solve spectrum",
                env!("CARGO_PKG_VERSION"),
                command,
                &b.dir,
            ),
            equation,
            feedback: feedback.map(|f| f.display().to_string()),
            closed_loop_stable,
            verdict,
            unstable,
            gaps: sp.gaps.clone(),
            uncovered: sp.uncovered.clone(),
            search_region: sp.region.clone(),
            spectrum: sp,
            options: SpectrumReportOptions {
                omega_max: opts.omega_max,
                max_shifts: opts.max_shifts,
                max_off_axis: opts.max_off_axis,
                offset: opts.offset,
                krylov: opts.krylov,
                tol: opts.tol,
                extra_shifts: opts.extra_shifts.iter().map(|q| [q.re, q.im]).collect(),
            },
            counts,
            peak_memory_bytes: crate::machine::peak_rss_bytes(),
        }
    }

    /// The report as pretty-printed JSON, with a final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report serializes") + "\n"
    }
}
