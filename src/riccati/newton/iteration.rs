//! The state of a Newton run between steps, and the steps themselves: solve
//! the step's Lyapunov equation by ADI (renewing the shifts when it is slow),
//! recover from a diverged ADI, update the gain and the residual, test for
//! convergence.

use super::forcing::{right_hand_side, RhsInput, StepRhs};
use super::shift_plan::ShiftPlan;
use super::update::{gain_change, lyapunov_residual, newton_update, PlainStep};
use super::{Event, NewtonOptions, NewtonResult, NewtonStep, Problem};
use crate::algebra::lowrank::SymLowRank;
use crate::error::Result;
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::Operator;
use crate::riccati::adi::{lradi, AdiOptions, AdiResult};
use faer::Mat;
use std::time::Instant;

/// The gain and residual before an accepted step, and whether that step was
/// safe (solved to `adi_tol`, undamped). When an ADI diverges, the most recent
/// unsafe step is redone safely: an exact Kleinman step from a stabilizing
/// gain stabilizes, a damped or inexact one need not.
struct Saved {
    kt: Option<Mat<f64>>,
    r_cur: Option<SymLowRank>,
    safe: bool,
}

/// Why the iteration stopped before its maximum of steps.
pub enum Stop {
    Converged,
    Failed(String),
}

/// Whether an ADI run ended by divergence (not by its step limit).
fn diverged(adi: &AdiResult) -> bool {
    !adi.converged && (adi.why.contains("diverged") || adi.why.contains("not finite"))
}

/// A Newton run between two steps.
pub struct Iteration {
    /// `K_{m-1}^T` (`None`: zero).
    kt: Option<Mat<f64>>,
    /// `R(X_{m-1})`, when known: the constant term from `X_0 = 0`; from a K0,
    /// after the first step.
    r_cur: Option<SymLowRank>,
    pub steps: Vec<NewtonStep>,
    pub plan: ShiftPlan,
    /// The plain step behind an extrapolated (`t > 1`) last step.
    fallback: Option<PlainStep>,
    /// One entry per accepted step: the state it started from.
    history: Vec<Saved>,
    force_exact: bool,
    no_search_next: bool,
    /// ADI steps of attempts that diverged and were redone: counted with the
    /// step that replaces them.
    lost_steps: usize,
    adi_failures: Vec<String>,
    z: Option<Mat<f64>>,
}

impl Iteration {
    pub fn new(problem: &Problem<'_>, kt: Option<Mat<f64>>, plan: ShiftPlan) -> Iteration {
        let r_cur = kt
            .is_none()
            .then(|| SymLowRank::new(problem.n, &[(problem.pcq.as_ref(), 1.0)]));
        Iteration {
            kt,
            r_cur,
            steps: Vec::new(),
            plan,
            fallback: None,
            history: Vec::new(),
            force_exact: false,
            no_search_next: false,
            lost_steps: 0,
            adi_failures: Vec::new(),
            z: None,
        }
    }

    /// The right-hand side and tolerance of the next step ([`right_hand_side`]).
    pub fn right_hand_side(&mut self, problem: &Problem<'_>, opts: &NewtonOptions) -> StepRhs {
        let prev_residual = self
            .steps
            .last()
            .map(|s| s.residual)
            .or(if self.kt.is_none() { Some(1.0) } else { None });
        let rhs = right_hand_side(
            opts,
            &RhsInput {
                pcq: &problem.pcq,
                cnorm: problem.cnorm,
                kt: self.kt.as_ref(),
                r_cur: self.r_cur.as_ref(),
                prev_residual,
                force_exact: self.force_exact,
            },
        );
        self.force_exact = false;
        rhs
    }

    /// ADI for step `m` on the closed loop of `K_{m-1}`, stopped at the
    /// renewal cap ([`ShiftPlan::renewal_cap`]) and then redone with new
    /// shifts. Returns the run and the ADI steps thrown away.
    pub fn run_adi<O: Operator>(
        &mut self,
        op: &O,
        problem: &Problem<'_>,
        rhs: &StepRhs,
        opts: &NewtonOptions,
        m: usize,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<(AdiResult, usize)> {
        let step_opts = AdiOptions {
            tol: rhs.tol,
            ..self.plan.adi_options(opts)
        };
        let final_tol = rhs.at_final_tol(opts);
        let cap = self
            .plan
            .renewal_cap(opts, self.steps.last(), rhs.tol, final_tol);
        let capped = AdiOptions {
            max_steps: cap,
            ..step_opts.clone()
        };
        let mut cl = ClosedLoop::new(op, problem.trans, self.kt.clone(), problem.bq.clone());
        let mut adi = lradi(
            &mut cl,
            problem.bq,
            rhs.w0.clone(),
            rhs.signs.as_deref(),
            &mut self.plan.shifts,
            &capped,
            &mut |i, r| events(Event::Adi(i, r)),
        )?;
        let mut wasted = 0;
        if self.plan.wants_renewal(opts, &adi, cap) {
            if self.plan.renew(&mut cl, opts, m)? {
                events(Event::Shifts(&self.plan.shifts));
            }
            wasted = adi.used.len();
            adi = lradi(
                &mut cl,
                problem.bq,
                rhs.w0.clone(),
                rhs.signs.as_deref(),
                &mut self.plan.shifts,
                &step_opts,
                &mut |i, r| events(Event::Adi(i, r)),
            )?;
        }
        drop(cl);
        self.plan.record(&adi, final_tol);
        Ok((adi, wasted))
    }

    /// After an ADI run of step `m` that diverged (the closed loop of
    /// `K_{m-1}` is unstable): when the last step was an extrapolated
    /// line-search step, go back to its plain Newton step; otherwise redo the
    /// most recent step that was inexact or damped, to `adi_tol` and without
    /// line search, discarding the steps after it. Returns whether to go on;
    /// `false` when every step was exact and undamped (then the divergence is
    /// not the line search's or the forcing's doing).
    pub fn redo_after_divergence(
        &mut self,
        adi: &AdiResult,
        wasted: usize,
        m: usize,
        problem: &Problem<'_>,
    ) -> bool {
        if !diverged(adi) {
            return false;
        }
        if let Some(plain) = self.fallback.take() {
            self.adi_failures.push(format!(
                "Newton step {m}: ADI diverged after a line-search step t > 1; redone from the plain Newton step"
            ));
            if let Some(last) = self.steps.last_mut() {
                last.step_size = 1.0;
                last.rel_change = plain.rel_change;
                last.residual = plain.residual.norm2() / problem.cnorm;
            }
            self.kt = Some(plain.kt);
            self.r_cur = Some(plain.residual);
            self.no_search_next = true;
            self.lost_steps += adi.used.len() + wasted;
            return true;
        }
        // the most recent unsafe step: every step after it is discarded, it
        // is redone to adi_tol without line search
        if let Some(j) = self.history.iter().rposition(|h| !h.safe) {
            let redone = j + 1;
            self.adi_failures.push(format!(
                "Newton step {m}: ADI diverged; step {redone} (inexact or damped) redone with tol_ADI and without line search"
            ));
            for popped in self.steps.drain(j..) {
                self.lost_steps += popped.adi_steps;
            }
            let saved = self.history.drain(j..).next().expect("history entry j");
            self.kt = saved.kt;
            self.r_cur = saved.r_cur;
            self.fallback = None;
            self.force_exact = true;
            self.no_search_next = true;
            self.lost_steps += adi.used.len() + wasted;
            return true;
        }
        false
    }

    /// Update the gain and the residual from step `m`'s ADI run (with the
    /// line search far from the solution: near it Newton converges
    /// quadratically and the ADI's inexactness would dominate the search),
    /// record the step, and say whether the iteration stops.
    #[allow(clippy::too_many_arguments)]
    pub fn accept(
        &mut self,
        problem: &Problem<'_>,
        opts: &NewtonOptions,
        rhs: StepRhs,
        adi: AdiResult,
        wasted: usize,
        m: usize,
        started: Instant,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Option<Stop> {
        let n = problem.n;
        let lres = lyapunov_residual(n, &rhs, &adi);
        let dfull = gain_change(self.kt.as_ref(), &rhs, adi.kt);
        let far = self.steps.last().is_none_or(|s| s.residual > 1e-3);
        let search = opts.line_search && far && !self.no_search_next;
        self.no_search_next = false;
        let up = newton_update(
            n,
            self.kt.as_ref(),
            self.r_cur.as_ref(),
            &lres,
            dfull,
            search,
        );
        self.fallback = up.plain;
        let residual = up.residual.norm2() / problem.cnorm;
        self.history.push(Saved {
            kt: self.kt.clone(),
            r_cur: self.r_cur.take(),
            safe: rhs.tol <= opts.adi_tol && up.t == 1.0,
        });
        self.r_cur = Some(up.residual);
        let step = NewtonStep {
            step: m,
            adi_steps: adi.used.len() + wasted + self.lost_steps,
            adi_steps_discarded: wasted + self.lost_steps,
            adi_converged: adi.converged,
            rel_change: up.rel_change,
            residual,
            step_size: up.t,
            adi_tol: rhs.tol,
            adi_residuals: adi.res.clone(),
            seconds: started.elapsed().as_secs_f64(),
        };
        self.lost_steps = 0;
        events(Event::NewtonDone(&step));
        self.steps.push(step);
        self.kt = Some(up.kt);
        self.z = adi.z;
        if !adi.converged {
            let failure = format!("Newton step {m}: {}", adi.why);
            self.adi_failures.push(failure.clone());
            if adi.why.contains("diverged") || adi.why.contains("not finite") {
                return Some(Stop::Failed(failure));
            }
            // a whole ADI run that did not even halve its residual: the
            // closed loop is (nearly) unstable, more steps would only repeat it
            if adi.res.last().is_some_and(|&r| r > 0.5) {
                return Some(Stop::Failed(format!(
                    "{failure}; ADI made no progress: the closed loop of step {m} is probably unstable (see solve spectrum)"
                )));
            }
        }
        stopping_test(opts, self.steps.last()?)
    }

    /// The result after the last step; `stop` is `None` when the maximum of
    /// Newton steps was reached.
    pub fn finish(
        self,
        stop: Option<Stop>,
        opts: &NewtonOptions,
        problem: &Problem<'_>,
    ) -> NewtonResult {
        let (converged, why) = match stop {
            Some(Stop::Converged) => (
                true,
                self.steps
                    .last()
                    .map_or_else(String::new, |st| converged_reason(opts, st)),
            ),
            Some(Stop::Failed(why)) => (false, why),
            None => (false, self.max_steps_reason(opts)),
        };
        let plan = self.plan;
        NewtonResult {
            k: self
                .kt
                .map(|k| k.transpose().to_owned())
                .unwrap_or_else(|| Mat::zeros(problem.bq.ncols(), problem.n)),
            steps: self.steps,
            converged,
            why,
            shifts: plan.shifts,
            shift_info: plan.info,
            z: self.z,
            shift_seconds: plan.seconds,
            shifts_refreshed: plan.refreshed,
            shift_sets: plan.sets,
            radi: Vec::new(),
            radi_shifts_used: Vec::new(),
            residual: self.r_cur,
        }
    }

    fn max_steps_reason(&self, opts: &NewtonOptions) -> String {
        let last = self
            .steps
            .last()
            .map(|s| (s.rel_change, s.residual))
            .unwrap_or((f64::NAN, f64::NAN));
        let mut why = format!(
            "maximum of {} Newton steps reached: relative change {:.2e} > {:.1e} (normalized residual {:.2e})",
            opts.max_newton, last.0, opts.newton_tol, last.1
        );
        if let Some(f) = self.adi_failures.last() {
            why += &format!(
                "; ADI did not converge in {} steps, last: {f}",
                self.adi_failures.len()
            );
        }
        why
    }
}

/// Why a converged run stopped, in the options' names: `relative change
/// 5.60e-9 below newton_tol 1e-8` or `normalized residual ... below
/// residual_tol ...`.
pub fn converged_reason(opts: &NewtonOptions, step: &NewtonStep) -> String {
    if step.rel_change < opts.newton_tol {
        format!(
            "relative change {:.2e} below newton_tol {:e}",
            step.rel_change, opts.newton_tol
        )
    } else {
        format!(
            "normalized residual {:.2e} below residual_tol {:e}",
            step.residual,
            opts.residual_tol.unwrap_or(f64::NAN)
        )
    }
}

/// Stop on a non-finite step, or on convergence: the relative change of K
/// below `newton_tol` or the normalized residual below `residual_tol`. A
/// damped step is never the last one.
pub fn stopping_test(opts: &NewtonOptions, step: &NewtonStep) -> Option<Stop> {
    let (rel_change, residual) = (step.rel_change, step.residual);
    if !rel_change.is_finite() || !residual.is_finite() {
        return Some(Stop::Failed(format!(
            "Newton step {}: non-finite feedback (relative change {rel_change}, residual {residual})",
            step.step
        )));
    }
    let small = rel_change < opts.newton_tol || opts.residual_tol.is_some_and(|t| residual < t);
    (step.step_size == 1.0 && small).then_some(Stop::Converged)
}
