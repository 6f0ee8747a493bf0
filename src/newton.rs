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

use crate::adi::{lradi, AdiOptions, ShiftMode};
use crate::closed_loop::ClosedLoop;
use crate::error::{Error, Result};
use crate::lowrank::{line_search, SymLowRank};
use crate::operator::{Operator, Trans};
use crate::shifts::{self, ShiftInfo};
use crate::sparse::{fro, hcat, norm2};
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
        }
    }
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
    /// ADI tolerance of this step (relative to `||W_0||^2`; see [`adi_tolerance`]).
    pub adi_tol: f64,
    /// Relative ADI residual after each ADI step.
    pub adi_residuals: Vec<f64>,
    pub seconds: f64,
}

/// Result of the Newton iteration.
pub struct NewtonResult {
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
}

/// ADI tolerance (relative to `||W_0||^2`) of one Kleinman step.
///
/// Inexact Newton (Benner, Heinkenschloss, Saak, Weichelt 2016, with the
/// quadratic forcing term of Feitzinger, Hylla, Sachs 2009): the Lyapunov
/// residual `||W_i W_i^T||_2 = ||W_i||_2^2` of step `m` need only be below
/// `η_m ||R(X_{m-1})||_2` with `η_m = min(η_max, r_{m-1})`, where `r` is the
/// normalized Riccati residual `||R||_2 / ||λ Π~ Cq Cq^T Π~^T||_2`; far from
/// the solution this is loose, near it `η_m ~ r` keeps Newton quadratic. The
/// result is clamped to `[adi_tol, η_max^2]`: a Kleinman step solved too
/// loosely may not stabilize. Far from the solution (`r_{m-1} >= 1`) and
/// when `R(X_{m-1})` is unknown (the first step from a `K0`: `X_0` is not
/// available) the step is solved to `adi_tol`.
///
/// `res0 = ||W_0||_2^2`, `cnorm = ||λ Π~ Cq Cq^T Π~^T||_2`.
pub fn adi_tolerance(
    adi_tol: f64,
    eta_max: Option<f64>,
    residual: Option<f64>,
    cnorm: f64,
    res0: f64,
) -> f64 {
    let Some(eta_max) = eta_max else {
        return adi_tol;
    };
    let rel = match residual {
        Some(r) if r < 1.0 && res0 > 0.0 => eta_max.min(r) * r * cnorm / res0,
        _ => return adi_tol,
    };
    let loosest = eta_max * eta_max;
    rel.clamp(adi_tol.min(loosest), loosest)
}

/// ADI tolerance (relative to `||R(X_{m-1})||`) of a residual-form step:
/// `min(η_max, r_{m-1})` (quadratic forcing), never tighter than `floor`,
/// never looser than `η_max`; `η_max = 0.1` for exact Newton.
pub fn residual_form_tolerance(floor: f64, eta_max: Option<f64>, residual: f64) -> f64 {
    let eta = eta_max.unwrap_or(0.1);
    eta.min(residual).max(floor).min(eta)
}

/// Progress events for a user interface.
pub enum Event<'a> {
    Shifts(&'a [c64]),
    NewtonStart(usize),
    Adi(usize, f64),
    NewtonDone(&'a NewtonStep),
}

/// Run Newton-ADI on `op`. `bq` (n x r) is B for control, C^T for filter; `cq`
/// (n x s) is C^T for control, B for filter; `k0` (r x n) is an initial gain
/// (rows of K, or L^T), stabilizing when the open loop is not.
pub fn solve<O: Operator>(
    op: &mut O,
    bq: &Mat<f64>,
    cq: &Mat<f64>,
    k0: Option<&Mat<f64>>,
    opts: &NewtonOptions,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<NewtonResult> {
    let n = op.n();
    let trans = match opts.equation {
        Equation::Control => Trans::T,
        Equation::Filter => Trans::N,
    };
    if cq.ncols() == 0 || fro(cq.as_ref()) == 0.0 {
        return Err(Error::Input(match opts.equation {
            Equation::Control => "the bundle has no output matrix (Cz or Cc): the control Riccati equation has no constant term".into(),
            Equation::Filter => "the bundle has no input matrix: the filter Riccati equation has no constant term".into(),
        }));
    }
    if bq.ncols() == 0 || fro(bq.as_ref()) == 0.0 {
        return Err(Error::Input(match opts.equation {
            Equation::Control => {
                "the bundle has no (nonzero) input matrix B: nothing to feed back".into()
            }
            Equation::Filter => {
                "the bundle has no (nonzero) output matrix C: the filter needs one".into()
            }
        }));
    }
    if !(opts.lambda > 0.0 && opts.lambda.is_finite()) {
        return Err(Error::Input(format!(
            "--lambda must be positive, got {}",
            opts.lambda
        )));
    }
    // projected constant term Π~ √λ Cq, and the projected initial gain
    let pcq = op.project(cq.as_ref())? * opts.lambda.sqrt();
    let cnorm = norm2(pcq.as_ref()).powi(2);
    if !(cnorm > 1e-20 * opts.lambda * norm2(cq.as_ref()).powi(2)) {
        return Err(Error::Input(
            "the output matrix vanishes on the manifold G^T z = 0: nothing to control".into(),
        ));
    }
    let mut kt: Option<Mat<f64>> = match k0 {
        Some(k0) => {
            if k0.nrows() != bq.ncols() || k0.ncols() != n {
                return Err(Error::Input(format!(
                    "K0 is {} x {} but must be {} x {}",
                    k0.nrows(),
                    k0.ncols(),
                    bq.ncols(),
                    n
                )));
            }
            Some(op.project(k0.transpose())?)
        }
        None => None,
    };

    // shifts from the initial closed loop, reused by every Newton step
    let t_shift = Instant::now();
    let mut shift_info = ShiftInfo::default();
    let (mut shifts, mode) = {
        let mut cl = ClosedLoop::new(op, trans, kt.clone(), bq.clone());
        match &opts.shifts {
            ShiftSource::Penzl { kp, km, l0 } => {
                let (s, info) = shifts::penzl(&mut cl, *kp, *km, *l0)?;
                shift_info = info;
                (s, ShiftMode::Fixed)
            }
            ShiftSource::Given(s) => (s.clone(), ShiftMode::Fixed),
            ShiftSource::Projection => {
                let mut w0 = pcq.clone();
                if let Some(kt) = &kt {
                    w0 = hcat(w0.as_ref(), kt.as_ref());
                }
                let v = cl.solve_real(0.0, w0.as_ref())?;
                let s = shifts::projection(&cl, v.as_ref(), 10)?;
                (s, ShiftMode::Projection)
            }
        }
    };
    if !shift_info.unstable.is_empty() {
        let (re, im) = shift_info.unstable[0];
        let what = if k0.is_some() {
            "the closed loop with the initial feedback K0 is unstable"
        } else {
            "the open loop is unstable and no initial feedback K0 was given (bundle K0 or --k0)"
        };
        return Err(Error::Input(format!(
            "{what}: converged Ritz value {re:.6e}{im:+.6e}i in the right half plane"
        )));
    }
    if shifts.is_empty() {
        return Err(Error::Input("no stable shift candidates: the (closed-loop) pencil looks unstable; give a stabilizing K0 or shifts in a file".into()));
    }
    let mut shift_seconds = t_shift.elapsed().as_secs_f64();
    let mut shift_sets = vec![shifts.clone()];
    events(Event::Shifts(&shifts));
    // fewest ADI steps of a Newton step solved to the final tolerance adi_tol
    let mut fastest: Option<usize> = None;
    let mut fallback: Option<(Mat<f64>, SymLowRank, f64)> = None;
    let mut no_search_next = false;
    // the current Riccati residual R(X_m) as a low-rank matrix: for K0 = 0
    // (X0 = 0) it is the constant term; with a K0 it is known after step 1
    let mut r_cur: Option<SymLowRank> = if kt.is_none() {
        Some(SymLowRank::new(n, &[(pcq.as_ref(), 1.0)]))
    } else {
        None
    };
    let mut refreshed: Vec<usize> = Vec::new();

    let max_shifts = match &opts.shifts {
        ShiftSource::Penzl { l0, .. } => *l0,
        _ => 10,
    };
    let adi_opts = AdiOptions {
        tol: opts.adi_tol,
        max_steps: opts.max_adi,
        mode,
        keep_z: opts.keep_z,
        max_shifts,
    };
    let mut steps = Vec::new();
    let mut z = None;
    let mut converged = false;
    let mut why = String::new();
    let mut adi_failures: Vec<String> = Vec::new();
    // the state before the last accepted step and its ADI tolerance: when the
    // next ADI diverges after an inexact step, that step is redone exactly
    let mut before_last: Option<(Option<Mat<f64>>, Option<SymLowRank>, f64)> = None;
    let mut force_exact = false;
    // ADI steps of attempts that diverged and were redone: counted with the
    // step that replaces them
    let mut lost_steps = 0usize;
    // the residual form needs R(X_{m-1}); the factor Z is that of X_m only in Kleinman's
    let residual_form = opts.form == NewtonForm::Residual && !opts.keep_z;
    for _attempt in 1..=opts.max_newton {
        let m = steps.len() + 1;
        let t0 = Instant::now();
        events(Event::NewtonStart(m));
        let prev_residual = steps
            .last()
            .map(|s: &NewtonStep| s.residual)
            .or(if kt.is_none() { Some(1.0) } else { None });
        // in the residual form, the eigen-pieces of R(X_{m-1}) far below the
        // ADI tolerance stay out of the right-hand side (its rank would grow
        // by every step) and are added back to the new residual
        let mut dropped: Option<SymLowRank> = None;
        let (w0, signs, tol_m) = match (&r_cur, prev_residual) {
            (Some(r), Some(res)) if residual_form => {
                // no step solves its Lyapunov equation below adi_tol (or a tenth
                // of residual_tol) times ||λ Π~ Cq Cq^T Π~^T||: the accuracy
                // Kleinman's form has at best
                let target = opts
                    .residual_tol
                    .map_or(opts.adi_tol, |t| opts.adi_tol.min(0.1 * t))
                    .max(1e-14);
                let floor = target * cnorm / r.norm2().max(f64::MIN_POSITIVE);
                let tol = if force_exact {
                    opts.adi_tol
                } else {
                    residual_form_tolerance(floor, opts.inexact, res)
                };
                let (kept, rest) = r.split(0.1 * tol);
                let (f, d) = kept.signed_factor();
                dropped = Some(rest);
                (f, Some(d), tol)
            }
            _ => {
                let w0 = match &kt {
                    Some(k) => hcat(pcq.as_ref(), k.as_ref()),
                    None => pcq.clone(),
                };
                let res0 = norm2(w0.as_ref()).powi(2);
                let tol = if force_exact {
                    opts.adi_tol
                } else {
                    adi_tolerance(opts.adi_tol, opts.inexact, prev_residual, cnorm, res0)
                };
                (w0, None, tol)
            }
        };
        let is_residual_step = signs.is_some();
        force_exact = false;
        let step_opts = AdiOptions {
            tol: tol_m,
            ..adi_opts.clone()
        };
        let final_tol = tol_m <= opts.adi_tol && !is_residual_step;
        let mut cl = ClosedLoop::new(op, trans, kt.clone(), bq.clone());
        // Penzl shifts come from the closed loop of K0; when the feedback
        // moves they may stop fitting. An ADI run is stopped, the shifts are
        // computed anew from the current closed loop and the step is redone
        // when, right after a step that changed the feedback by more than
        // 90 %, it needs more than twice the steps the last step would have
        // needed at this tolerance (at least 60), or, at the final tolerance,
        // more than twice the steps of the fastest such step. (Renewing costs a
        // Penzl run and one factorization per shift: on large problems whose
        // ADI needs few steps it never pays, and is never triggered.)
        // after a large change: twice the steps the last step would need at
        // this tolerance (linear convergence: steps ~ ln tol), at least 60
        let moved = steps
            .last()
            .filter(|s| s.rel_change > 0.9 && s.adi_tol < 1.0)
            .map(|s| {
                let kept = (s.adi_steps - s.adi_steps_discarded) as f64;
                ((2.0 * kept * tol_m.ln() / s.adi_tol.ln()).ceil() as usize).max(60)
            });
        let cap = match (&opts.shifts, moved, fastest) {
            (ShiftSource::Penzl { .. }, Some(c), _) => c.min(opts.max_adi),
            (ShiftSource::Penzl { .. }, None, Some(f)) if final_tol => {
                (2 * f).max(60).min(opts.max_adi)
            }
            _ => opts.max_adi,
        };
        let capped = AdiOptions {
            max_steps: cap,
            ..step_opts.clone()
        };
        let mut adi = lradi(
            &mut cl,
            bq,
            w0.clone(),
            signs.as_deref(),
            &mut shifts,
            &capped,
            &mut |i, r| events(Event::Adi(i, r)),
        )?;
        let mut wasted = 0;
        // (cap < max_adi only for Penzl shifts)
        if let (ShiftSource::Penzl { kp, km, l0 }, false, true) = (
            &opts.shifts,
            adi.converged,
            cap < opts.max_adi && adi.used.len() >= cap,
        ) {
            let t_s = Instant::now();
            let (s, info) = shifts::penzl(&mut cl, *kp, *km, *l0)?;
            shift_seconds += t_s.elapsed().as_secs_f64();
            if !s.is_empty() && info.unstable.is_empty() {
                cl.op.forget_shifted_factorizations();
                shifts = s;
                shift_sets.push(shifts.clone());
                shift_info = info;
                refreshed.push(m);
                events(Event::Shifts(&shifts));
            }
            wasted = adi.used.len();
            adi = lradi(
                &mut cl,
                bq,
                w0,
                signs.as_deref(),
                &mut shifts,
                &step_opts,
                &mut |i, r| events(Event::Adi(i, r)),
            )?;
        }
        drop(cl);
        if adi.converged && final_tol {
            fastest = Some(fastest.map_or(adi.used.len(), |f: usize| f.min(adi.used.len())));
        }
        if !adi.converged && (adi.why.contains("diverged") || adi.why.contains("not finite")) {
            if let Some((k1, r1, rel1)) = fallback.take() {
                // the extrapolated step (t > 1) left the closed loop unstable:
                // go back to the plain Newton step and redo this one
                adi_failures.push(format!(
                    "Newton step {m}: ADI diverged after a line-search step t > 1; redone from the plain Newton step"
                ));
                if let Some(last) = steps.last_mut() {
                    last.step_size = 1.0;
                    last.rel_change = rel1;
                    last.residual = r1.norm2() / cnorm;
                }
                kt = Some(k1);
                r_cur = Some(r1);
                no_search_next = true;
                lost_steps += adi.used.len() + wasted;
                continue;
            }
            if let Some((k_prev, r_prev, tol_prev)) = before_last.take() {
                if tol_prev > opts.adi_tol {
                    // an inexact Kleinman step need not stabilize: redo it to tol_ADI
                    adi_failures.push(format!(
                        "Newton step {m}: ADI diverged after the inexact step {}; that step redone with tol_ADI",
                        m - 1
                    ));
                    if let Some(popped) = steps.pop() {
                        lost_steps += popped.adi_steps;
                    }
                    kt = k_prev;
                    r_cur = r_prev;
                    force_exact = true;
                    no_search_next = true;
                    lost_steps += adi.used.len() + wasted;
                    continue;
                }
            }
        }
        // ΔK^T = M Δ Bq: the ADI's K^T is X_m's in Kleinman's form, Δ's in the residual form
        let dfull = match (&kt, is_residual_step) {
            (_, true) | (None, _) => adi.kt,
            (Some(k), false) => &adi.kt - k,
        };
        // line search on the Frobenius norm of the new residual (needs the
        // current residual: known from K0 = 0, or after the first step)
        let lres = match (&signs, &dropped) {
            (Some(d), Some(e)) => SymLowRank::combine(
                n,
                &[(&SymLowRank::weighted(adi.w.as_ref(), d), 1.0), (e, 1.0)],
            ),
            (Some(d), None) => SymLowRank::weighted(adi.w.as_ref(), d),
            _ => SymLowRank::new(n, &[(adi.w.as_ref(), 1.0)]),
        };
        let dd = SymLowRank::new(n, &[(dfull.as_ref(), 1.0)]);
        // only far from the solution: near it Newton converges quadratically
        // and the ADI's inexactness would dominate the search
        let far = steps.last().is_none_or(|s: &NewtonStep| s.residual > 1e-3);
        let t = match (&r_cur, opts.line_search && far && !no_search_next) {
            (Some(r), true) => line_search(r, &lres, &dd),
            _ => 1.0,
        };
        no_search_next = false;
        // for t > 1 keep the plain step, in case the extrapolation destabilizes
        fallback = (t > 1.0).then(|| {
            let k1 = match &kt {
                Some(k) => k + &dfull,
                None => dfull.clone(),
            };
            let rel1 = fro(dfull.as_ref()) / fro(k1.as_ref()).max(f64::MIN_POSITIVE);
            (
                k1,
                SymLowRank::combine(n, &[(&lres, 1.0), (&dd, -1.0)]),
                rel1,
            )
        });
        let r_new = match (&r_cur, t != 1.0) {
            (Some(r), true) => SymLowRank::combine(n, &[(r, 1.0 - t), (&lres, t), (&dd, -t * t)]),
            _ => SymLowRank::combine(n, &[(&lres, 1.0), (&dd, -1.0)]),
        };
        let dk = if t != 1.0 { &dfull * t } else { dfull };
        let knew = match &kt {
            Some(k) => k + &dk,
            None => dk.clone(),
        };
        let kn = fro(knew.as_ref());
        let rel_change = if kn > 0.0 {
            fro(dk.as_ref()) / kn
        } else {
            f64::INFINITY
        };
        let residual = r_new.norm2() / cnorm;
        before_last = Some((kt.clone(), r_cur.take(), tol_m));
        r_cur = Some(r_new);
        let step = NewtonStep {
            step: m,
            adi_steps: adi.used.len() + wasted + lost_steps,
            adi_steps_discarded: wasted + lost_steps,
            adi_converged: adi.converged,
            rel_change,
            residual,
            step_size: t,
            adi_tol: tol_m,
            adi_residuals: adi.res.clone(),
            seconds: t0.elapsed().as_secs_f64(),
        };
        lost_steps = 0;
        events(Event::NewtonDone(&step));
        steps.push(step);
        kt = Some(knew);
        z = adi.z;
        if !adi.converged {
            adi_failures.push(format!("Newton step {m}: {}", adi.why));
            if adi.why.contains("diverged") || adi.why.contains("not finite") {
                why = adi_failures.last().unwrap().clone();
                break;
            }
        }
        if !rel_change.is_finite() || !residual.is_finite() {
            why = format!("Newton step {m}: non-finite feedback (relative change {rel_change}, residual {residual})");
            break;
        }
        // a damped step is never the last one
        if t == 1.0
            && (rel_change < opts.newton_tol || opts.residual_tol.is_some_and(|t| residual < t))
        {
            converged = true;
            why.clear();
            break;
        }
    }
    if !converged && why.is_empty() {
        let last = steps
            .last()
            .map(|s| (s.rel_change, s.residual))
            .unwrap_or((f64::NAN, f64::NAN));
        why = format!(
            "maximum of {} Newton steps reached: relative change {:.2e} > {:.1e} (normalized residual {:.2e})",
            opts.max_newton, last.0, opts.newton_tol, last.1
        );
        if let Some(f) = adi_failures.last() {
            why += &format!(
                "; ADI did not converge in {} steps, last: {f}",
                adi_failures.len()
            );
        }
    }
    Ok(NewtonResult {
        k: kt
            .map(|k| k.transpose().to_owned())
            .unwrap_or_else(|| Mat::zeros(bq.ncols(), n)),
        steps,
        converged,
        why,
        shifts,
        shift_info,
        z,
        shift_seconds,
        shifts_refreshed: refreshed,
        shift_sets,
    })
}
