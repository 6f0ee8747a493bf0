//! The ADI shifts of a Newton run: computed once from the closed loop of the
//! initial gain and reused by every step, renewed from the current closed
//! loop only when ADI has become slow after the feedback moved.

use super::{NewtonOptions, NewtonStep, Problem, ShiftSource};
use crate::algebra::sparse::hcat;
use crate::error::{Error, Result};
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::Operator;
use crate::riccati::adi::{AdiOptions, AdiResult, ShiftMode};
use crate::riccati::shifts::{self, ShiftInfo};
use faer::{c64, Mat};
use std::time::Instant;

/// The shifts in use and their history.
pub struct ShiftPlan {
    pub shifts: Vec<c64>,
    pub mode: ShiftMode,
    /// What the last Penzl run saw.
    pub info: ShiftInfo,
    /// Every shift list used, the initial one first.
    pub sets: Vec<Vec<c64>>,
    /// Newton steps before which the shifts were renewed.
    pub refreshed: Vec<usize>,
    /// Seconds spent computing shifts.
    pub seconds: f64,
    /// Fewest ADI steps of a Newton step solved to the final tolerance `adi_tol`.
    pub fastest: Option<usize>,
}

impl ShiftPlan {
    /// Shifts from the closed loop of the initial gain `kt` (Penzl, given, or
    /// projection shifts from one solve with `[Π~ √λ Cq, K0^T]`). Refuses a
    /// pencil whose Arnoldi runs show a converged Ritz value in the right half
    /// plane, unless `allow_unstable` (RADI from zero, which needs no
    /// stabilizing start): then the shifts come from the stable Ritz values
    /// and the unstable ones stay in [`ShiftPlan::info`] (a shift at their
    /// mirror image `-λ` would make the open loop's shifted matrix, which
    /// the closed loop's solves factor, singular).
    pub fn initial<O: Operator>(
        op: &O,
        problem: &Problem<'_>,
        kt: Option<&Mat<f64>>,
        opts: &NewtonOptions,
        k0_given: bool,
        allow_unstable: bool,
    ) -> Result<ShiftPlan> {
        let t = Instant::now();
        let mut info = ShiftInfo::default();
        let cl = ClosedLoop::new(op, problem.trans, kt.cloned(), problem.bq.clone());
        let (shifts, mode) = match &opts.shifts {
            ShiftSource::Penzl { kp, km, l0 } => {
                let penzl = || shifts::penzl_lanes(&cl, *kp, *km, *l0, opts.lanes);
                let (s, i) = match kt {
                    // the open loop: the same for every λ
                    None => {
                        let key = (*kp, *km, *l0, problem.trans == crate::operator::Trans::T);
                        opts.penzl_memo.get_or(key, penzl)?
                    }
                    Some(_) => penzl()?,
                };
                info = i;
                (shifts::fit_capacity(&s, op.capacity()), ShiftMode::Fixed)
            }
            ShiftSource::Given(s) => (s.clone(), ShiftMode::Fixed),
            ShiftSource::Projection => {
                let w0 = match kt {
                    Some(kt) => hcat(problem.pcq.as_ref(), kt.as_ref()),
                    None => problem.pcq.clone(),
                };
                let v = cl.solve_real(0.0, w0.as_ref())?;
                (
                    shifts::projection(&cl, v.as_ref(), 10)?,
                    ShiftMode::Projection,
                )
            }
        };
        if allow_unstable && !k0_given {
            // the shifts of the stable Ritz values only (below)
        } else if let Some(&(re, im)) = info.unstable.first() {
            let what = if k0_given {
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
        Ok(ShiftPlan {
            sets: vec![shifts.clone()],
            shifts,
            mode,
            info,
            refreshed: Vec::new(),
            seconds: t.elapsed().as_secs_f64(),
            fastest: None,
        })
    }

    /// The ADI options every step starts from (its tolerance is set per step).
    pub fn adi_options(&self, opts: &NewtonOptions) -> AdiOptions {
        AdiOptions {
            tol: opts.adi_tol,
            max_steps: opts.max_adi,
            mode: self.mode,
            keep_z: opts.keep_z,
            max_shifts: match &opts.shifts {
                ShiftSource::Penzl { l0, .. } => *l0,
                _ => 10,
            },
            avoid: opts.avoid_shifts.clone(),
        }
    }

    /// The number of ADI steps after which a step stops to renew its shifts.
    ///
    /// Penzl shifts come from the closed loop of K0; when the feedback moves
    /// they may stop fitting. A run is stopped, the shifts are computed anew
    /// from the current closed loop and the step is redone when, right after
    /// a step that changed the feedback by more than 90 %, it needs more than
    /// twice the steps the last step would have needed at this tolerance
    /// (linear convergence: steps ~ ln tol; at least 60), or, at the final
    /// tolerance, more than twice the steps of the fastest such step.
    /// (Renewing costs a Penzl run and one factorization per shift: on large
    /// problems whose ADI needs few steps it never pays, and is never
    /// triggered.) `opts.max_adi` means no renewal.
    pub fn renewal_cap(
        &self,
        opts: &NewtonOptions,
        last: Option<&NewtonStep>,
        tol: f64,
        final_tol: bool,
    ) -> usize {
        let moved = last
            .filter(|s| s.rel_change > 0.9 && s.adi_tol < 1.0)
            .map(|s| {
                let kept = (s.adi_steps - s.adi_steps_discarded) as f64;
                ((2.0 * kept * tol.ln() / s.adi_tol.ln()).ceil() as usize).max(60)
            });
        match (&opts.shifts, moved, self.fastest) {
            (ShiftSource::Penzl { .. }, Some(c), _) => c.min(opts.max_adi),
            (ShiftSource::Penzl { .. }, None, Some(f)) if final_tol => {
                (2 * f).max(60).min(opts.max_adi)
            }
            _ => opts.max_adi,
        }
    }

    /// Whether an ADI run stopped by the cap should renew the shifts.
    pub fn wants_renewal(&self, opts: &NewtonOptions, adi: &AdiResult, cap: usize) -> bool {
        matches!(opts.shifts, ShiftSource::Penzl { .. })
            && !adi.converged
            && cap < opts.max_adi
            && adi.used.len() >= cap
    }

    /// Penzl shifts from the current closed loop `cl`, before Newton step `m`.
    /// They replace the current ones (and the operator forgets the old
    /// factorizations) unless the run found none or saw an unstable Ritz value.
    pub fn renew<O: Operator>(
        &mut self,
        cl: &mut ClosedLoop<'_, O>,
        opts: &NewtonOptions,
        m: usize,
    ) -> Result<bool> {
        let ShiftSource::Penzl { kp, km, l0 } = &opts.shifts else {
            return Ok(false);
        };
        let t = Instant::now();
        let (s, info) = shifts::penzl_lanes(cl, *kp, *km, *l0, opts.lanes)?;
        self.seconds += t.elapsed().as_secs_f64();
        if s.is_empty() || !info.unstable.is_empty() {
            return Ok(false);
        }
        cl.op.forget_shifted_factorizations();
        self.shifts = shifts::fit_capacity(&s, cl.op.capacity());
        self.sets.push(self.shifts.clone());
        self.info = info;
        self.refreshed.push(m);
        Ok(true)
    }

    /// Remember the ADI steps of a converged step at the final tolerance.
    pub fn record(&mut self, adi: &AdiResult, final_tol: bool) {
        if adi.converged && final_tol {
            let k = adi.used.len();
            self.fastest = Some(self.fastest.map_or(k, |f| f.min(k)));
        }
    }
}
