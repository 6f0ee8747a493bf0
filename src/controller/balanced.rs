//! LQG balanced truncation on the low-rank factors of the two Riccati
//! solutions (Jonckheere and Silverman 1983; the square-root method on the
//! factors as in Benner, Saak and others for descriptor systems).
//!
//! With the control solution `X = Zc Zc^T` of
//! `A^T X M + M X A - M X B B^T X M + λ C^T C = 0` (the observability side)
//! and the filter solution `Y = Zf Zf^T` of
//! `A Y M + M Y A^T - M Y C^T C Y M + W B B^T = 0` (the controllability side),
//! both on the hidden manifold (their columns satisfy `G~^T z = 0`), the
//! LQG characteristic values are the square roots of the eigenvalues of
//! `Y M X M`, i.e. the singular values of `Zc^T M Zf = U Σ V^T`. The
//! projections
//!
//! ```text
//!   T = Zf V_r Σ_r^-1/2,   W = Zc U_r Σ_r^-1/2,   W^T M T = I_r
//! ```
//!
//! give the reduced plant `Ar = W^T A T`, `Br = W^T B`, `Cr = C T`, whose
//! control and filter Riccati solutions are exactly `Σ_r` (the (1,1) blocks of
//! the balanced equations: `Σ` is diagonal, so truncation keeps them), so its
//! LQG controller is
//!
//! ```text
//!   Kr = Br^T Σ_r,   Lr = Σ_r Cr^T,
//!   xk' = (Ar - Br Kr - Lr Cr) xk + Lr y,   u = -Kr xk.
//! ```
//!
//! The a-priori bound (Meyer 1990) is for the normalized problem, `λ = W`
//! (scaled to 1 by `B -> √W B`, `X -> X / W`, so the normalized values are
//! `σ / √W`): the normalized coprime factors of the plant and of the reduced
//! plant differ by at most `2 Σ_{i > r} σ~_i / sqrt(1 + σ~_i^2)` in the H∞
//! norm.

use crate::error::{Error, Result};
use faer::Mat;

/// Values below this fraction of the largest are not resolved by the
/// factors (rounding of the products that form them).
pub const RESOLVED: f64 = 1e-10;

/// How the order is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Order {
    /// This order (at most the number of resolved values).
    Fixed(usize),
    /// The smallest order whose truncated tail `Σ_{i > r} σ_i` is at most
    /// this fraction of `σ_1`.
    Tolerance(f64),
}

/// The reduced LQG controller `xk' = ak xk + bk y`, `u = ck xk`.
#[derive(Clone, Debug)]
pub struct Reduced {
    /// The reduced plant `Ar = W^T A T`, `Br = W^T B`, `Cr = C T` (its
    /// control and filter Riccati solutions are `diag(σ_1..σ_r)`).
    pub ar: Mat<f64>,
    pub br: Mat<f64>,
    pub cr: Mat<f64>,
    pub ak: Mat<f64>,
    pub bk: Mat<f64>,
    pub ck: Mat<f64>,
    /// All resolved characteristic values, descending.
    pub sigma: Vec<f64>,
    pub order: usize,
    /// The a-priori bound ([`error_bound`]) where `λ = W`, else `None`.
    pub error_bound: Option<f64>,
    /// The truncated tail `Σ_{i > r} σ_i / σ_1`.
    pub tail: f64,
}

/// The characteristic values and the singular vectors of `Zc^T M Zf`
/// (`mzf = M Zf`), resolved ones only: `(σ, U, V)`.
pub fn characteristic_values(
    zc: &Mat<f64>,
    mzf: &Mat<f64>,
) -> Result<(Vec<f64>, Mat<f64>, Mat<f64>)> {
    let s = zc.transpose() * mzf;
    if s.nrows() == 0 || s.ncols() == 0 {
        return Ok((
            Vec::new(),
            Mat::zeros(zc.nrows(), 0),
            Mat::zeros(mzf.nrows(), 0),
        ));
    }
    let svd = s
        .thin_svd()
        .map_err(|e| Error::Numerical(format!("LQG characteristic values: SVD failed: {e:?}")))?;
    let d = svd.S();
    let k = s.nrows().min(s.ncols());
    let first = if k > 0 { d[0] } else { 0.0 };
    let sigma: Vec<f64> = (0..k)
        .map(|i| d[i])
        .take_while(|&v| first > 0.0 && v > RESOLVED * first)
        .collect();
    let r = sigma.len();
    Ok((
        sigma,
        svd.U().subcols(0, r).to_owned(),
        svd.V().subcols(0, r).to_owned(),
    ))
}

/// The order `order` picks among the values `sigma` (descending).
pub fn choose_order(sigma: &[f64], order: Order) -> usize {
    match order {
        Order::Fixed(r) => r.min(sigma.len()),
        Order::Tolerance(t) => {
            let first = sigma.first().copied().unwrap_or(0.0);
            // tail[r] = sum of sigma[r..]
            let mut tail = 0.0;
            let mut r = sigma.len();
            while r > 0 && tail + sigma[r - 1] <= t * first {
                tail += sigma[r - 1];
                r -= 1;
            }
            r
        }
    }
}

/// Meyer's bound `2 Σ_{i > r} σ~_i / sqrt(1 + σ~_i^2)` of the normalized
/// values `σ~ = σ / √w` (`λ = W = w`).
pub fn error_bound(sigma: &[f64], order: usize, w: f64) -> f64 {
    0.0 + sigma
        .iter()
        .skip(order)
        .map(|s| {
            let t = s / w.sqrt();
            2.0 * t / (1.0 + t * t).sqrt()
        })
        .sum::<f64>()
}

/// The plant's products the reduction needs, on `n`-vectors.
pub trait Plant {
    /// `A x`.
    fn mul_a(&self, x: &Mat<f64>) -> Mat<f64>;
    /// `M x`.
    fn mul_m(&self, x: &Mat<f64>) -> Mat<f64>;
    /// `B` (n x m).
    fn b(&self) -> &Mat<f64>;
    /// `C^T` (n x p).
    fn ct(&self) -> &Mat<f64>;
}

/// The reduced LQG controller of the plant from the factors (module docs);
/// `lambda`, `w`: the weights of the two equations (for the bound).
pub fn reduce(
    plant: &dyn Plant,
    zc: &Mat<f64>,
    zf: &Mat<f64>,
    order: Order,
    lambda: f64,
    w: f64,
) -> Result<Reduced> {
    let mzf = plant.mul_m(zf);
    let (sigma, u, v) = characteristic_values(zc, &mzf)?;
    let r = choose_order(&sigma, order);
    if r == 0 {
        return Err(Error::Numerical(
            "LQG balanced truncation: no characteristic value resolved (are both Riccati solutions zero?)"
                .into(),
        ));
    }
    let scale = |z: &Mat<f64>, basis: &Mat<f64>| -> Mat<f64> {
        let zb = z * basis.subcols(0, r);
        Mat::from_fn(zb.nrows(), r, |i, j| zb[(i, j)] / sigma[j].sqrt())
    };
    let t = scale(zf, &v);
    let wl = scale(zc, &u);
    let ar = wl.transpose() * plant.mul_a(&t);
    let br = wl.transpose() * plant.b();
    let cr = plant.ct().transpose() * &t;
    let sig = Mat::from_fn(r, r, |i, j| if i == j { sigma[i] } else { 0.0 });
    let kr = br.transpose() * &sig;
    let lr = &sig * cr.transpose();
    let ak = &ar - &br * &kr - &lr * &cr;
    let first = sigma[0];
    // (0.0 + : an empty float sum is -0.0)
    let tail = (0.0 + sigma[r..].iter().sum::<f64>()) / first;
    Ok(Reduced {
        ar,
        br,
        cr,
        ak,
        bk: lr,
        ck: -kr,
        error_bound: ((lambda - w).abs() <= 1e-14 * lambda.abs().max(w.abs()))
            .then(|| error_bound(&sigma, r, w)),
        sigma,
        order: r,
        tail,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_by_tail_and_bound() {
        let s = [1.0, 0.5, 0.1, 0.01, 0.001];
        assert_eq!(choose_order(&s, Order::Tolerance(0.02)), 3); // tail 0.011
        assert_eq!(choose_order(&s, Order::Tolerance(0.0)), 5);
        assert_eq!(choose_order(&s, Order::Tolerance(10.0)), 0);
        assert_eq!(choose_order(&s, Order::Fixed(9)), 5);
        let b = error_bound(&s, 3, 1.0);
        let want = 2.0 * (0.01 / (1.0f64 + 1e-4).sqrt() + 0.001 / (1.0f64 + 1e-6).sqrt());
        assert!((b - want).abs() < 1e-15);
        // normalized values: w = 4 halves them
        let b4 = error_bound(&s, 3, 4.0);
        let want4 = 2.0 * (0.005 / (1.0f64 + 0.25e-4).sqrt() + 0.0005 / (1.0f64 + 0.25e-6).sqrt());
        assert!((b4 - want4).abs() < 1e-15);
    }
}
