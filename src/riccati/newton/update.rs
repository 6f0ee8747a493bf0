//! The Newton update from one ADI run: `ΔK`, the new low-rank Riccati
//! residual (eq. 2.21), and the exact line search on its Frobenius norm.

use super::forcing::StepRhs;
use crate::algebra::lowrank::{line_search, SymLowRank};
use crate::algebra::sparse::fro;
use crate::riccati::adi::AdiResult;
use faer::Mat;

/// The plain Newton step, kept when the line search extrapolates (`t > 1`)
/// in case the extrapolated step leaves the next closed loop unstable.
pub struct PlainStep {
    pub kt: Mat<f64>,
    pub residual: SymLowRank,
    pub rel_change: f64,
}

/// The outcome of one Newton step's update.
pub struct Update {
    /// `K_m^T`.
    pub kt: Mat<f64>,
    /// `R(X_m)`.
    pub residual: SymLowRank,
    /// `||K_m - K_{m-1}||_F / ||K_m||_F`.
    pub rel_change: f64,
    /// Line-search step size.
    pub t: f64,
    /// The plain step, when `t > 1`.
    pub plain: Option<PlainStep>,
}

/// `ΔK^T = M Δ Bq`: the ADI's `K^T` is `X_m`'s in Kleinman's form, `Δ`'s in
/// the residual form (and from `X_0 = 0`).
pub fn gain_change(kt: Option<&Mat<f64>>, rhs: &StepRhs, adi_kt: Mat<f64>) -> Mat<f64> {
    match (kt, rhs.is_residual_step()) {
        (_, true) | (None, _) => adi_kt,
        (Some(k), false) => &adi_kt - k,
    }
}

/// The Lyapunov residual `L` of the step's ADI (`W_end D W_end^T`, plus the
/// eigen-pieces of the right-hand side that were left out).
pub fn lyapunov_residual(n: usize, rhs: &StepRhs, adi: &AdiResult) -> SymLowRank {
    match (&rhs.signs, &rhs.dropped) {
        (Some(d), Some(e)) => SymLowRank::combine(
            n,
            &[(&SymLowRank::weighted(adi.w.as_ref(), d), 1.0), (e, 1.0)],
        ),
        (Some(d), None) => SymLowRank::weighted(adi.w.as_ref(), d),
        _ => SymLowRank::new(n, &[(adi.w.as_ref(), 1.0)]),
    }
}

/// The update `K_m = K_{m-1} + t ΔK` with `R(X_m) = (1 - t) R + t L - t^2 ΔK^T ΔK`
/// (Benner, Heinkenschloss, Saak, Weichelt 2016). `search`: whether the line
/// search runs (it needs the current residual `r_cur`).
pub fn newton_update(
    n: usize,
    kt: Option<&Mat<f64>>,
    r_cur: Option<&SymLowRank>,
    lres: &SymLowRank,
    dfull: Mat<f64>,
    search: bool,
) -> Update {
    let dd = SymLowRank::new(n, &[(dfull.as_ref(), 1.0)]);
    let t = match (r_cur, search) {
        (Some(r), true) => line_search(r, lres, &dd),
        _ => 1.0,
    };
    let plain = (t > 1.0).then(|| {
        let k1 = match kt {
            Some(k) => k + &dfull,
            None => dfull.clone(),
        };
        let rel1 = fro(dfull.as_ref()) / fro(k1.as_ref()).max(f64::MIN_POSITIVE);
        PlainStep {
            kt: k1,
            residual: SymLowRank::combine(n, &[(lres, 1.0), (&dd, -1.0)]),
            rel_change: rel1,
        }
    });
    let residual = match (r_cur, t != 1.0) {
        (Some(r), true) => SymLowRank::combine(n, &[(r, 1.0 - t), (lres, t), (&dd, -t * t)]),
        _ => SymLowRank::combine(n, &[(lres, 1.0), (&dd, -1.0)]),
    };
    let dk = if t != 1.0 { &dfull * t } else { dfull };
    let knew = match kt {
        Some(k) => k + &dk,
        None => dk.clone(),
    };
    let kn = fro(knew.as_ref());
    let rel_change = if kn > 0.0 {
        fro(dk.as_ref()) / kn
    } else {
        f64::INFINITY
    };
    Update {
        kt: knew,
        residual,
        rel_change,
        t,
        plain,
    }
}
