//! The generalized low-rank Cholesky-factor Newton method in feedback form
//! (seed paper, Algorithm 1) for the projected Riccati equations
//!
//! ```text
//! control (2.18): A^T X M + M X A - M X B B^T X M + λ C^T C = 0,  K = B^T X M
//! filter (dual):  A Y M + M Y A^T - M Y C^T C Y M + λ B B^T = 0,  L = M Y C^T
//! ```
//!
//! on the hidden manifold `G~^T x = 0`. Both are the same iteration with
//! `Bq` (B, resp. C^T) in the quadratic term and `Cq` (C^T, resp. B) in the
//! constant term. Newton step m solves by ADI
//!
//! ```text
//! op(A - Bq K_{m-1}) X M + M X op(A - Bq K_{m-1})^T = -W W^T,  W = Π~ [√λ Cq, K_{m-1}^T]
//! ```
//!
//! and accumulates `K_m = Bq^T X_m M` during ADI. The Riccati residual of
//! `X_m` is `W_end W_end^T - ΔK^T ΔK` with `ΔK = K_m - K_{m-1}` (a low-rank,
//! indefinite identity), so its norm costs one small QR.

mod forcing;
mod iteration;
mod problem;
mod shift_plan;
mod update;

pub use forcing::{adi_tolerance, residual_form_tolerance, right_hand_side, RhsInput, StepRhs};
pub use iteration::{stopping_test, Iteration, Stop};
pub use problem::Problem;
pub use shift_plan::ShiftPlan;
pub use update::{newton_update, PlainStep, Update};

use crate::error::Result;
use crate::operator::Operator;
use crate::riccati::shifts::ShiftInfo;
use faer::{c64, Mat};
use serde::Serialize;
use std::time::Instant;

/// Which Riccati equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Equation {
    /// LQR feedback `K` (m x n), eq. 2.18.
    Control,
    /// Observer gain `L` (n x p) of the dual equation.
    Filter,
}

impl Equation {
    /// Which shifted operator Newton's closed loop uses: `A^T + q M` for
    /// control (eq. 2.20), `A + q M` for the filter.
    pub fn trans(self) -> crate::operator::Trans {
        match self {
            Equation::Control => crate::operator::Trans::T,
            Equation::Filter => crate::operator::Trans::N,
        }
    }
}

/// Where shifts come from.
#[derive(Clone, Debug)]
pub enum ShiftSource {
    /// Penzl's heuristic with `kp`, `km` Arnoldi steps and `l0` shifts.
    Penzl { kp: usize, km: usize, l0: usize },
    /// Self-generating projection shifts.
    Projection,
    /// Given by the user.
    Given(Vec<c64>),
}

/// What each Newton step's Lyapunov equation solves for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NewtonForm {
    /// Kleinman's form, the paper's Algorithm 1: `X_m` itself, with the
    /// right-hand side `W = Π~ [√λ Cq, K_{m-1}^T]`. The Riccati residual
    /// cannot drop below the ADI tolerance.
    Kleinman,
    /// The residual (defect-correction) form: the update `Δ = X_m - X_{m-1}`
    /// from `op(Ã) Δ M + M Δ op(Ã)^T = -R(X_{m-1})`, whose right-hand side is
    /// the low-rank, indefinite Riccati residual `W_end W_end^T - ΔK^T ΔK` of
    /// the previous step (eq. 2.21), solved by ADI in `LDL^T` form to a
    /// tolerance relative to `||R(X_{m-1})||`. The same step as Kleinman's up
    /// to the ADI error, which now shrinks with the residual: the residual
    /// keeps falling quadratically below `adi_tol`, with cheap last steps.
    /// The first step from a `K0` is a Kleinman step (`R(X_0)` is unknown).
    Residual,
}

/// Options of the Newton iteration.
#[derive(Clone, Debug)]
pub struct NewtonOptions {
    /// Points a shift `q` must keep off: `-λ` for the unstable eigenvalues
    /// `λ` of the open loop (both members of a pair). The closed-loop solves
    /// factor `op(A) + q M` of the open loop (Woodbury), which is singular
    /// there, and the mirrored eigenvalues `-conj(λ)` of a Bernoulli `K0`
    /// are exactly such points among its closed loop's Ritz values.
    pub avoid_shifts: Vec<c64>,
    pub equation: Equation,
    pub lambda: f64,
    /// Stop on `||K_m - K_{m-1}||_F / ||K_m||_F < newton_tol`.
    pub newton_tol: f64,
    /// Also stop on a normalized Riccati residual below this (when set).
    pub residual_tol: Option<f64>,
    pub adi_tol: f64,
    pub max_newton: usize,
    pub max_adi: usize,
    pub shifts: ShiftSource,
    /// Keep the low-rank factor of the last step.
    pub keep_z: bool,
    /// Damp Newton steps by the exact line search on the residual norm.
    pub line_search: bool,
    /// Inexact Newton: step `m` stops its ADI once the Lyapunov residual is
    /// below `η_m ||R(X_{m-1})||` (never tighter than `adi_tol`), see
    /// [`adi_tolerance`]; `None`: every step to `adi_tol` (Algorithm 1).
    pub inexact: Option<f64>,
    pub form: NewtonForm,
    /// How `--method radi` chooses its shifts.
    pub radi_shifts: crate::riccati::radi_shifts::RadiShiftRule,
    /// Independent computations at once (1 or 2 threads): Penzl's two
    /// Arnoldi processes.
    pub lanes: usize,
    /// Penzl's shifts of the open loop, kept for the next run on the same
    /// operator (see [`PenzlMemo`]); off by default.
    pub penzl_memo: PenzlMemo,
}

/// Penzl's shifts (and what his heuristic saw) of the open loop `(A, M)`,
/// shared by runs on the same operator that start from K0 = 0: their
/// initial closed loop is the same whatever λ, so a λ list computes them
/// once. Enabled by whoever knows the runs share the operator (`solve`'s λ
/// list); the key is the rest of what the shifts depend on.
#[derive(Clone, Debug, Default)]
pub struct PenzlMemo(Option<std::sync::Arc<std::sync::Mutex<Vec<PenzlMemoEntry>>>>);

/// (kp, km, l0, transposed), the shifts and the heuristic's record.
type PenzlMemoEntry = ((usize, usize, usize, bool), Vec<c64>, ShiftInfo);

impl PenzlMemo {
    /// A memo that keeps what it is given (for runs on one operator).
    pub fn enabled() -> PenzlMemo {
        PenzlMemo(Some(Default::default()))
    }

    /// The open loop's shifts for `key`, computed by `penzl` unless known.
    pub fn get_or<E>(
        &self,
        key: (usize, usize, usize, bool),
        penzl: impl FnOnce() -> std::result::Result<(Vec<c64>, ShiftInfo), E>,
    ) -> std::result::Result<(Vec<c64>, ShiftInfo), E> {
        let Some(memo) = &self.0 else { return penzl() };
        let lock = || memo.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, s, i)) = lock().iter().find(|e| e.0 == key) {
            return Ok((s.clone(), i.clone()));
        }
        let (s, i) = penzl()?;
        lock().push((key, s.clone(), i.clone()));
        Ok((s, i))
    }
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            equation: Equation::Control,
            lambda: 1.0,
            newton_tol: 1e-8,
            residual_tol: None,
            adi_tol: 1e-7,
            max_newton: 30,
            max_adi: 500,
            shifts: ShiftSource::Penzl {
                kp: 50,
                km: 25,
                l0: 12,
            },
            keep_z: false,
            line_search: true,
            inexact: Some(0.1),
            form: NewtonForm::Residual,
            radi_shifts: Default::default(),
            lanes: crate::machine::default_lanes(),
            penzl_memo: PenzlMemo::default(),
            avoid_shifts: Vec::new(),
        }
    }
}

// the result types are shared with RADI (crate::riccati::result); these
// paths stay
pub use crate::riccati::result::{Event, NewtonResult, NewtonStep, RiccatiResult};

/// Run Newton-ADI on `op`. `bq` (n x r) is B for control, C^T for filter; `cq`
/// (n x s) is C^T for control, B for filter; `k0` (r x n) is an initial gain
/// (rows of K, or L^T), stabilizing when the open loop is not.
///
/// The steps of the method: check the problem and project the constant term
/// ([`Problem`]), shifts from the closed loop of the initial gain
/// ([`ShiftPlan::initial`]), then per Newton step the right-hand side and its
/// forcing tolerance ([`right_hand_side`]), ADI with shift renewal
/// ([`Iteration::run_adi`]), recovery from a diverged ADI
/// ([`Iteration::redo_after_divergence`]), the update with the line search
/// ([`newton_update`]) and the stopping test ([`stopping_test`]).
pub fn solve<O: Operator>(
    op: &O,
    bq: &Mat<f64>,
    cq: &Mat<f64>,
    k0: Option<&Mat<f64>>,
    opts: &NewtonOptions,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<NewtonResult> {
    let problem = Problem::new(op, bq, cq, opts)?;
    let kt = problem.initial_gain(op, k0)?;
    let plan = ShiftPlan::initial(op, &problem, kt.as_ref(), opts, k0.is_some(), false)?;
    events(Event::Shifts(&plan.shifts));
    let mut it = Iteration::new(&problem, kt, plan);
    let mut stop = None;
    // attempts, including steps redone after a diverged ADI
    for _attempt in 1..=opts.max_newton {
        let m = it.steps.len() + 1;
        let started = Instant::now();
        events(Event::NewtonStart(m));
        let rhs = it.right_hand_side(&problem, opts);
        let (adi, wasted) = it.run_adi(op, &problem, &rhs, opts, m, events)?;
        if it.redo_after_divergence(&adi, wasted, m, &problem) {
            continue;
        }
        stop = it.accept(&problem, opts, rhs, adi, wasted, m, started, events);
        if stop.is_some() {
            break;
        }
    }
    Ok(it.finish(stop, opts, &problem))
}
