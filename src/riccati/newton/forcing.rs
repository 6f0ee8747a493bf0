//! Forcing: how accurately each Newton step solves its Lyapunov equation, and
//! the right-hand side it solves it for (Kleinman's `W = Π~ [√λ Cq, K^T]`
//! or, in the residual form, the previous step's Riccati residual).

use super::{NewtonForm, NewtonOptions};
use crate::algebra::lowrank::SymLowRank;
use crate::algebra::sparse::{hcat, norm2};
use faer::Mat;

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

/// The right-hand side of one Newton step's Lyapunov equation and the ADI
/// tolerance it is solved to.
pub struct StepRhs {
    /// The factor `W` of `-W W^T` (Kleinman) or of `-W D W^T` (residual form).
    pub w0: Mat<f64>,
    /// `D`: one sign per column of `w0` in the residual form; `None` in
    /// Kleinman's form.
    pub signs: Option<Vec<f64>>,
    /// ADI tolerance, relative to the norm of the right-hand side.
    pub tol: f64,
    /// The eigen-pieces of `R(X_{m-1})` left out of `w0` (residual form), to
    /// be added back to the new residual.
    pub dropped: Option<SymLowRank>,
}

impl StepRhs {
    /// Whether the step solves for the update `Δ = X_m - X_{m-1}`.
    pub fn is_residual_step(&self) -> bool {
        self.signs.is_some()
    }

    /// Whether this is a Kleinman step solved to the final tolerance `adi_tol`
    /// (the steps whose ADI counts set the shift-renewal cap).
    pub fn at_final_tol(&self, opts: &NewtonOptions) -> bool {
        self.tol <= opts.adi_tol && !self.is_residual_step()
    }
}

/// What the right-hand side of step `m` depends on.
pub struct RhsInput<'a> {
    /// `Π~ √λ Cq`.
    pub pcq: &'a Mat<f64>,
    /// `||λ Π~ Cq Cq^T Π~^T||_2`.
    pub cnorm: f64,
    /// The current gain `K_{m-1}^T` (`None`: zero).
    pub kt: Option<&'a Mat<f64>>,
    /// The current residual `R(X_{m-1})`, when known.
    pub r_cur: Option<&'a SymLowRank>,
    /// The normalized residual of step `m - 1` (1 at `X_0 = 0`, unknown from a K0).
    pub prev_residual: Option<f64>,
    /// Solve to `adi_tol` regardless of the forcing (a redone step).
    pub force_exact: bool,
}

/// The right-hand side and ADI tolerance of the next Newton step.
///
/// In the residual form (when `R(X_{m-1})` is known) the eigen-pieces of
/// `R(X_{m-1})` far below the ADI tolerance stay out of the right-hand side
/// (its rank would grow by every step) and are returned in `dropped`; no step
/// solves its Lyapunov equation below `adi_tol` (or a tenth of
/// `residual_tol`) times `||λ Π~ Cq Cq^T Π~^T||`, the accuracy Kleinman's form
/// has at best. Otherwise Kleinman's `W = [Π~ √λ Cq, K_{m-1}^T]` with the
/// inexact tolerance of [`adi_tolerance`].
pub fn right_hand_side(opts: &NewtonOptions, input: &RhsInput<'_>) -> StepRhs {
    let residual_form = opts.form == NewtonForm::Residual && !opts.keep_z;
    match (input.r_cur, input.prev_residual) {
        (Some(r), Some(res)) if residual_form => {
            let target = opts
                .residual_tol
                .map_or(opts.adi_tol, |t| opts.adi_tol.min(0.1 * t))
                .max(1e-14);
            let floor = target * input.cnorm / r.norm2().max(f64::MIN_POSITIVE);
            let tol = if input.force_exact {
                opts.adi_tol
            } else {
                residual_form_tolerance(floor, opts.inexact, res)
            };
            let (kept, rest) = r.split(0.1 * tol);
            let (f, d) = kept.signed_factor();
            StepRhs {
                w0: f,
                signs: Some(d),
                tol,
                dropped: Some(rest),
            }
        }
        _ => {
            let w0 = match input.kt {
                Some(k) => hcat(input.pcq.as_ref(), k.as_ref()),
                None => input.pcq.clone(),
            };
            let res0 = norm2(w0.as_ref()).powi(2);
            let tol = if input.force_exact {
                opts.adi_tol
            } else {
                adi_tolerance(
                    opts.adi_tol,
                    opts.inexact,
                    input.prev_residual,
                    input.cnorm,
                    res0,
                )
            };
            StepRhs {
                w0,
                signs: None,
                tol,
                dropped: None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_newton_solves_every_step_to_adi_tol() {
        assert_eq!(adi_tolerance(1e-7, None, Some(1e-3), 1.0, 1.0), 1e-7);
        // far from the solution, and from a K0 (residual unknown): adi_tol
        assert_eq!(adi_tolerance(1e-7, Some(0.1), Some(2.0), 1.0, 1.0), 1e-7);
        assert_eq!(adi_tolerance(1e-7, Some(0.1), None, 1.0, 1.0), 1e-7);
    }

    #[test]
    fn inexact_kleinman_tolerance_is_quadratic_and_clamped() {
        // η = min(0.1, r) r cnorm / res0
        let t = adi_tolerance(1e-12, Some(0.1), Some(1e-3), 2.0, 4.0);
        assert!((t - 1e-3 * 1e-3 * 2.0 / 4.0).abs() < 1e-20, "{t}");
        // never looser than η_max^2, never tighter than adi_tol
        assert_eq!(
            adi_tolerance(1e-12, Some(0.1), Some(0.5), 1e6, 1.0),
            0.1 * 0.1
        );
        assert_eq!(adi_tolerance(1e-7, Some(0.1), Some(1e-6), 1.0, 1.0), 1e-7);
    }

    #[test]
    fn residual_form_tolerance_follows_the_residual() {
        assert_eq!(residual_form_tolerance(1e-9, Some(0.1), 0.5), 0.1);
        assert_eq!(residual_form_tolerance(1e-9, Some(0.1), 1e-4), 1e-4);
        assert_eq!(residual_form_tolerance(1e-3, Some(0.1), 1e-4), 1e-3);
        // the floor never makes it looser than η_max
        assert_eq!(residual_form_tolerance(0.5, Some(0.1), 1e-4), 0.1);
    }

    #[test]
    fn kleinman_rhs_stacks_the_gain() {
        let pcq = Mat::from_fn(5, 1, |i, _| i as f64);
        let kt = Mat::from_fn(5, 2, |i, j| (i + j) as f64);
        let opts = NewtonOptions {
            form: NewtonForm::Kleinman,
            ..NewtonOptions::default()
        };
        let rhs = right_hand_side(
            &opts,
            &RhsInput {
                pcq: &pcq,
                cnorm: 1.0,
                kt: Some(&kt),
                r_cur: None,
                prev_residual: None,
                force_exact: false,
            },
        );
        assert_eq!(rhs.w0.ncols(), 3);
        assert_eq!(rhs.w0[(4, 2)], 5.0);
        assert!(!rhs.is_residual_step());
        assert_eq!(rhs.tol, opts.adi_tol);
    }
}
