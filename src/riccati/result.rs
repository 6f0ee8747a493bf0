//! What a Riccati solve returns and reports, for both methods: the steps of
//! Newton-ADI ([`NewtonStep`]) and of RADI ([`RadiStep`]), the result
//! ([`RiccatiResult`]) and the progress events ([`Event`]). Below both
//! [`crate::newton`] and [`crate::radi`], so that neither depends on the
//! other for them.

use crate::riccati::shifts::ShiftInfo;
use faer::{c64, Mat};
use serde::Serialize;

/// One RADI step as reported.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RadiStep {
    pub step: usize,
    pub shift: [f64; 2],
    /// Normalized residual after the step.
    pub residual: f64,
    /// Rank of the solution factor so far.
    pub rank: usize,
    /// `||K_new - K_old||_F / ||K_new||_F` of the step (a pair: of both).
    pub rel_change: f64,
}

/// One Newton step as reported.
#[derive(Clone, Debug, Serialize)]
pub struct NewtonStep {
    pub step: usize,
    /// ADI steps of this Newton step, including discarded ones.
    pub adi_steps: usize,
    /// ADI steps thrown away: of a run stopped to renew the shifts, of an
    /// attempt that diverged and was redone (and of the inexact step redone
    /// because of it).
    pub adi_steps_discarded: usize,
    pub adi_converged: bool,
    /// `||K_m - K_{m-1}||_F / ||K_m||_F`
    pub rel_change: f64,
    /// `||R(X_m)||_2 / ||λ Π~ Cq Cq^T Π~^T||_2`
    pub residual: f64,
    /// Line-search step size (1: the plain Newton step).
    pub step_size: f64,
    /// ADI tolerance of this step (relative to `||W_0||^2`; see [`crate::newton::adi_tolerance`]).
    pub adi_tol: f64,
    /// Relative ADI residual after each ADI step.
    pub adi_residuals: Vec<f64>,
    pub seconds: f64,
}

/// The result of a Riccati solve, by Newton-ADI or by RADI (one type for
/// both methods: `steps` holds Newton's steps, `radi` RADI's).
pub struct RiccatiResult {
    /// `K` (control, m x n) or `L^T` (filter, p x n): the gain as rows.
    pub k: Mat<f64>,
    pub steps: Vec<NewtonStep>,
    pub converged: bool,
    pub why: String,
    pub shifts: Vec<c64>,
    pub shift_info: ShiftInfo,
    pub z: Option<Mat<f64>>,
    /// Seconds spent computing shifts.
    pub shift_seconds: f64,
    /// Newton steps before which the Penzl shifts were computed anew from
    /// the current closed loop (the feedback had moved, or ADI had slowed down).
    pub shifts_refreshed: Vec<usize>,
    /// Every shift list used, the initial one first (projection mode: the
    /// initial one only).
    pub shift_sets: Vec<Vec<c64>>,
    /// The steps of RADI when it solved the equation instead (`--method
    /// radi`; `steps` is then empty).
    pub radi: Vec<RadiStep>,
    /// RADI: the distinct shifts it used (upper members of pairs).
    pub radi_shifts_used: Vec<faer::c64>,
    /// The Riccati residual `R` of the gain returned (projected, of the
    /// equation as solved), low-rank as the method kept it: Newton's
    /// `R(X_m)` (eq. 2.21), RADI's `R R^T`; `None` where it is not known
    /// (a run stopped before its first step). The final check's search
    /// region uses it ([`crate::region::riccati_margin`]).
    pub residual: Option<crate::algebra::lowrank::SymLowRank>,
}

/// Progress events for a user interface.
pub enum Event<'a> {
    /// The shifts a run starts with.
    Shifts(&'a [c64]),
    /// Newton step `m` begins.
    NewtonStart(usize),
    /// ADI step `i` of the current Newton step, its relative residual.
    Adi(usize, f64),
    NewtonDone(&'a NewtonStep),
    /// A RADI step done (RADI runs have no Newton steps).
    Radi(&'a RadiStep),
    /// A decision of the run worth a line of its own (a start that failed
    /// and the one taken instead).
    Note(&'a str),
    /// The run of this output weight λ begins ([`crate::system::solve`]).
    Lambda(f64),
}

impl RiccatiResult {
    /// Steps of the method that solved the equation: RADI steps, or Newton
    /// steps (their ADI steps are in each [`NewtonStep`]).
    pub fn iterations(&self) -> usize {
        match self.radi.last() {
            Some(st) => st.step,
            None => self.steps.len(),
        }
    }

    /// RADI: the rank of the solution factor.
    pub fn solution_rank(&self) -> Option<usize> {
        self.radi.last().map(|st| st.rank)
    }

    /// The normalized residual of the last step, of either method.
    pub fn final_residual(&self) -> Option<f64> {
        self.steps
            .last()
            .map(|st| st.residual)
            .or(self.radi.last().map(|st| st.residual))
    }

    /// The relative change of the gain in the last step, of either method.
    pub fn final_rel_change(&self) -> Option<f64> {
        self.steps
            .last()
            .map(|st| st.rel_change)
            .or(self.radi.last().map(|st| st.rel_change))
    }

    /// ADI steps over all Newton steps.
    pub fn adi_steps_total(&self) -> usize {
        self.steps.iter().map(|st| st.adi_steps).sum()
    }
}

/// The name of earlier versions.
pub type NewtonResult = RiccatiResult;
