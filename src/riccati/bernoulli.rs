//! An initial stabilizing feedback by partial stabilization: the unstable
//! eigenvalues of the projected pencil are mirrored into the left half plane
//! by the solution of a small algebraic Bernoulli equation, the stable ones
//! are left where they are (Bänsch, Benner, Saak, Weichelt, "Riccati-based
//! boundary feedback stabilization of incompressible Navier-Stokes flows",
//! SISC 2015, Sect. 4; Amodei and Buchot, 2010, for the Bernoulli step).
//!
//! Let `Â` be the operator on which the gain acts (`A` for control: `A - B K`;
//! `A^T` for the filter: `A^T - C^T L^T`) and `T = Â^T` the pencil Newton's
//! closed loop works with. A real basis `W` of the eigenvectors of `(T, M)` for
//! the unstable eigenvalues (`[Re w, Im w]` for a pair) satisfies
//! `T W = M W Λ_w + G~ P` with `G~^T W = 0`, so for every `x` on the manifold
//! `ξ = W^T M x` obeys exactly
//!
//! ```text
//! ξ' = Λ_w^T ξ + W^T Bq u
//! ```
//!
//! the unstable part of the dynamics, decoupled. With `F = Λ_w^T` (all
//! eigenvalues in the right half plane) and `B~ = W^T Bq`, the stabilizing
//! solution of the Bernoulli equation `F^T X + X F - X B~ B~^T X = 0` is
//! `X = Z^-1` with `F Z + Z F^T = B~ B~^T` (a Lyapunov equation for the
//! stable `-F`), and `F - B~ B~^T X = -Z F^T Z^-1` has the mirrored
//! eigenvalues `-conj(λ)`. The lifted gain `K0 = B~^T X W^T M` vanishes on
//! every other eigenvector (`W^T M v = 0` for the right eigenvectors of `Â`
//! of other eigenvalues), so those stay put. Real arithmetic throughout.

use crate::analysis::spectrum::{format_eigenvalue, Eigen};
use crate::error::{Error, Result};
use crate::operator::Operator;
use faer::linalg::solvers::Solve;
use faer::{c64, Mat, Side};
use serde::Serialize;

/// The initial gain and what it did to the unstable eigenvalues.
pub struct InitialFeedback {
    /// `K0` (r x n): rows of K, or of `L^T` for the filter.
    pub k0: Mat<f64>,
    /// Each unstable eigenvalue (upper member of a pair) and where the
    /// reduced closed loop puts it.
    pub moved: Vec<Moved>,
}

/// One mirrored eigenvalue.
#[derive(Clone, Debug, Serialize)]
pub struct Moved {
    pub from: [f64; 2],
    pub to: [f64; 2],
}

/// `K0` from the unstable eigenpairs of the open-loop pencil `(T, M)` (their
/// eigenvectors kept by the spectrum), with `Bq` (n x r). `op` supplies `M`.
pub fn initial_feedback<O: Operator>(
    op: &O,
    unstable: &[&Eigen],
    bq: &Mat<f64>,
) -> Result<InitialFeedback> {
    let n = op.n();
    let (w, lw) = real_basis(n, unstable)?;
    // M-orthonormalize: W' = W L^-T with W^T M W = L L^T, Λ' = L^T Λ_w L^-T
    let mw = op.mul_m(w.as_ref());
    let s = w.transpose() * &mw;
    let l = s
        .llt(Side::Lower)
        .map_err(|_| {
            Error::Numerical("Bernoulli: the unstable eigenvectors are linearly dependent".into())
        })?
        .L()
        .to_owned();
    let k = w.ncols();
    let lt_inv = l
        .transpose()
        .to_owned()
        .partial_piv_lu()
        .solve(Mat::<f64>::identity(k, k));
    let wq = &w * &lt_inv;
    let mwq = &mw * &lt_inv;
    let lam = l.transpose() * &lw * &lt_inv;
    let f = lam.transpose().to_owned();
    let bt = wq.transpose() * bq; // B~ (k x r)
    let z = lyapunov(&f, &(&bt * bt.transpose()))?;
    check_controllable(&z, unstable)?;
    let x = z.partial_piv_lu().solve(Mat::<f64>::identity(k, k));
    let k0 = bt.transpose() * &x * mwq.transpose();
    let closed = &f - &bt * bt.transpose() * &x;
    let moved = pair_up(unstable, &closed)?;
    Ok(InitialFeedback { k0, moved })
}

/// The real basis `W` and `Λ_w` with `T W = M W Λ_w` (modulo `G~`).
fn real_basis(n: usize, unstable: &[&Eigen]) -> Result<(Mat<f64>, Mat<f64>)> {
    let k: usize = unstable
        .iter()
        .map(|e| if e.im != 0.0 { 2 } else { 1 })
        .sum();
    let mut w = Mat::<f64>::zeros(n, k);
    let mut lw = Mat::<f64>::zeros(k, k);
    let mut c = 0;
    for e in unstable {
        let v = e.vector.as_ref().ok_or_else(|| {
            Error::Numerical("Bernoulli: the spectrum kept no eigenvectors".into())
        })?;
        if e.im != 0.0 {
            // T (wr + i wi) = (a + ib) M (wr + i wi):
            // T wr = M (a wr - b wi), T wi = M (b wr + a wi)
            for i in 0..n {
                w[(i, c)] = v[(i, 0)].re;
                w[(i, c + 1)] = v[(i, 0)].im;
            }
            lw[(c, c)] = e.re;
            lw[(c + 1, c)] = -e.im;
            lw[(c, c + 1)] = e.im;
            lw[(c + 1, c + 1)] = e.re;
            c += 2;
        } else {
            for i in 0..n {
                w[(i, c)] = v[(i, 0)].re;
            }
            lw[(c, c)] = e.re;
            c += 1;
        }
    }
    Ok((w, lw))
}

/// `F Z + Z F^T = Q` by the Kronecker form (k is small).
fn lyapunov(f: &Mat<f64>, q: &Mat<f64>) -> Result<Mat<f64>> {
    let k = f.nrows();
    let kk = k * k;
    // vec(F Z + Z F^T) = (I ⊗ F + F ⊗ I) vec(Z), column-major vec
    let mut big = Mat::<f64>::zeros(kk, kk);
    for j in 0..k {
        for i in 0..k {
            let row = i + j * k;
            for l in 0..k {
                big[(row, l + j * k)] += f[(i, l)]; // (F Z)_{ij} = Σ_l F_il Z_lj
                big[(row, i + l * k)] += f[(j, l)]; // (Z F^T)_{ij} = Σ_l Z_il F_jl
            }
        }
    }
    let rhs = Mat::from_fn(kk, 1, |r, _| q[(r % k, r / k)]);
    let sol = big.partial_piv_lu().solve(rhs);
    let z = Mat::from_fn(k, k, |i, j| {
        0.5 * (sol[(i + j * k, 0)] + sol[(j + i * k, 0)])
    });
    if z.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
        return Err(Error::Numerical(
            "Bernoulli: the reduced Lyapunov equation is singular".into(),
        ));
    }
    Ok(z)
}

/// `Z` must be positive definite: otherwise an unstable eigenvalue cannot be
/// moved by the inputs.
fn check_controllable(z: &Mat<f64>, unstable: &[&Eigen]) -> Result<()> {
    let ev = z
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|e| Error::Numerical(format!("Bernoulli: eigenvalues of Z failed: {e:?}")))?;
    let max = ev.iter().cloned().fold(0.0f64, f64::max);
    let min = ev.iter().cloned().fold(f64::INFINITY, f64::min);
    if !(max > 0.0 && min > 1e-13 * max) {
        let list: Vec<String> = unstable
            .iter()
            .map(|e| format_eigenvalue(e.value()))
            .collect();
        return Err(Error::Input(format!(
            "the unstable eigenvalues {} cannot be stabilized by the inputs (not controllable: the Gramian of the unstable part is singular, condition {:.1e}); give a stabilizing K0",
            list.join(", "),
            max / min.max(f64::MIN_POSITIVE)
        )));
    }
    Ok(())
}

/// Match each unstable eigenvalue with the nearest eigenvalue of the reduced
/// closed loop to its mirror image `-conj(λ)`.
fn pair_up(unstable: &[&Eigen], closed: &Mat<f64>) -> Result<Vec<Moved>> {
    let eig = closed.eigen().map_err(|e| {
        Error::Numerical(format!(
            "Bernoulli: reduced closed-loop eigenvalues failed: {e:?}"
        ))
    })?;
    let s = eig.S();
    let vals: Vec<c64> = (0..s.dim()).map(|i| s[i]).collect();
    Ok(unstable
        .iter()
        .map(|e| {
            let mirror = c64::new(-e.re, e.im);
            let to = vals
                .iter()
                .copied()
                .min_by(|a, b| (a - mirror).norm().total_cmp(&(b - mirror).norm()))
                .unwrap_or(mirror);
            Moved {
                from: [e.re, e.im],
                to: [to.re, to.im.abs()],
            }
        })
        .collect())
}
