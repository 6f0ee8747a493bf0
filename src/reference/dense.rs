//! Dense reference solver for small problems, independent of Newton-ADI: the
//! projected system is formed explicitly with an orthonormal basis `Θ` of
//! `ker G~^T` (from an SVD), reduced to a standard CARE, and solved through
//! the matrix sign function of its Hamiltonian (Roberts 1971, with Frobenius
//! norm scaling), then `K = Bq^T Θ X~ Θ^T M`.

use crate::error::{Error, Result};
use faer::linalg::solvers::{DenseSolveCore, Solve, SolveLstsq};
use faer::Mat;

/// Orthonormal basis of `ker(gt)` for `gt` (np x n) of full row rank.
pub fn null_basis(gt: &Mat<f64>) -> Result<Mat<f64>> {
    let (np, n) = (gt.nrows(), gt.ncols());
    if np == 0 {
        return Ok(Mat::identity(n, n));
    }
    let svd = gt
        .svd()
        .map_err(|e| Error::Numerical(format!("SVD failed: {e:?}")))?;
    let s = svd.S();
    let smax = (0..np).map(|i| s[i]).fold(0.0, f64::max);
    let smin = (0..np).map(|i| s[i]).fold(f64::INFINITY, f64::min);
    if !(smin > 1e-12 * smax) {
        return Err(Error::Numerical(format!(
            "G is rank deficient (sigma_min / sigma_max = {:.1e})",
            smin / smax
        )));
    }
    let v = svd.V();
    Ok(v.subcols(np, n - np).to_owned())
}

/// The finite eigenvalues of the pencil `(a, m)` on the hidden manifold
/// `gt x = 0` (seed paper, eq. 2.14): those of `(Θ^T a Θ, Θ^T m Θ)` with
/// `Θ` = [`null_basis`], in no particular order.
pub fn manifold_eigenvalues(m: &Mat<f64>, a: &Mat<f64>, gt: &Mat<f64>) -> Result<Vec<faer::c64>> {
    let th = null_basis(gt)?;
    let f = (th.transpose() * m * &th)
        .partial_piv_lu()
        .solve(th.transpose() * a * &th);
    f.eigenvalues()
        .map_err(|e| Error::Numerical(format!("dense eigenvalues failed: {e:?}")))
}

/// `β(μ) = λ_max(μ H - i S, M)` on `ker gt` (`H`, `S` the symmetric and
/// skew parts of `a`), the support of the numerical range that bounds the
/// search region: with `Θ` = [`null_basis`] and `W = Θ (Θ^T M Θ)^-1/2`, the
/// top eigenvalue of `W^T (μ H - i S) W`.
pub fn numerical_range_support(m: &Mat<f64>, a: &Mat<f64>, gt: &Mat<f64>, mu: f64) -> Result<f64> {
    use faer::{c64, Side};
    let th = null_basis(gt)?;
    let mt = th.transpose() * m * &th;
    let e = mt
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::Numerical(format!("eigenvalues of the projected M failed: {e:?}")))?;
    let k = mt.nrows();
    let w = &th * Mat::from_fn(k, k, |i, j| e.U()[(i, j)] / e.S()[j].sqrt());
    let n = a.nrows();
    let p = Mat::from_fn(n, n, |i, j| {
        c64::new(
            mu * 0.5 * (a[(i, j)] + a[(j, i)]),
            -0.5 * (a[(i, j)] - a[(j, i)]),
        )
    });
    let wc = Mat::from_fn(n, k, |i, j| c64::new(w[(i, j)], 0.0));
    let t = wc.adjoint() * p * &wc;
    let t = Mat::from_fn(k, k, |i, j| (t[(i, j)] + t[(j, i)].conj()) * 0.5);
    let ev = t
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|e| Error::Numerical(format!("eigenvalues of the support failed: {e:?}")))?;
    Ok(ev.into_iter().fold(f64::NEG_INFINITY, f64::max))
}

/// Stabilizing solution `P` of `F^T P + P F - P Bs Bs^T P + Q = 0` by the sign function.
pub fn care_sign(f: &Mat<f64>, bs: &Mat<f64>, q: &Mat<f64>) -> Result<Mat<f64>> {
    let r = f.nrows();
    let g = bs * bs.transpose();
    let mut z = Mat::<f64>::zeros(2 * r, 2 * r);
    z.as_mut().submatrix_mut(0, 0, r, r).copy_from(f);
    z.as_mut().submatrix_mut(0, r, r, r).copy_from(-&g);
    z.as_mut().submatrix_mut(r, 0, r, r).copy_from(-q);
    z.as_mut()
        .submatrix_mut(r, r, r, r)
        .copy_from(-f.transpose());
    // quadratic convergence, then rounding: stop two steps after the change
    // fell below 1e-10 (or at once when it is at rounding level)
    let mut converged = false;
    let mut extra = None;
    for _ in 0..100 {
        let zi = z.partial_piv_lu().inverse();
        let c = if extra.is_some() {
            1.0
        } else {
            (zi.norm_l2() / z.norm_l2()).sqrt()
        };
        let znew = (&z * (0.5 * c)) + (&zi * (0.5 / c));
        let diff = (&znew - &z).norm_l2() / znew.norm_l2();
        z = znew;
        if diff < 1e-15 {
            converged = true;
            break;
        }
        match extra {
            None if diff < 1e-10 => extra = Some(2),
            Some(0) => {
                converged = diff < 1e-8;
                break;
            }
            Some(k) => extra = Some(k - 1),
            None => {}
        }
    }
    if !converged || !z.norm_l2().is_finite() {
        return Err(Error::Numerical(
            "sign function iteration did not converge (Hamiltonian has imaginary eigenvalues?)"
                .into(),
        ));
    }
    // [W12; W22 + I] P = -[W11 + I; W21]
    let mut lhs = Mat::<f64>::zeros(2 * r, r);
    let mut rhs = Mat::<f64>::zeros(2 * r, r);
    lhs.as_mut()
        .subrows_mut(0, r)
        .copy_from(z.as_ref().submatrix(0, r, r, r));
    lhs.as_mut()
        .subrows_mut(r, r)
        .copy_from(z.as_ref().submatrix(r, r, r, r) + Mat::<f64>::identity(r, r));
    rhs.as_mut()
        .subrows_mut(0, r)
        .copy_from(-(z.as_ref().submatrix(0, 0, r, r) + Mat::<f64>::identity(r, r)));
    rhs.as_mut()
        .subrows_mut(r, r)
        .copy_from(-z.as_ref().submatrix(r, 0, r, r));
    let p = lhs.qr().solve_lstsq(&rhs);
    Ok((&p + p.transpose()) * 0.5)
}

/// `B = blkdiag(Bz, Bc)` of a bundle, entry by entry: the reference's own
/// input matrix, built apart from the solver's [`crate::system::input_matrix`]
/// so that a mistake there is not repeated on both sides of a comparison.
pub fn dense_b(b: &crate::format::bundle::Bundle) -> Mat<f64> {
    let s = b.sizes();
    Mat::from_fn(s.nv + s.nc, s.m + s.mc, |i, j| match (i < s.nv, j < s.m) {
        (true, true) => b.bz[(i, j)],
        (false, false) => b.bc.as_ref().map_or(0.0, |bc| bc[(i - s.nv, j - s.m)]),
        _ => 0.0,
    })
}

/// `C^T` of a bundle (`C = [Cz, Cc]`), entry by entry (see [`dense_b`]).
pub fn dense_ct(b: &crate::format::bundle::Bundle) -> Mat<f64> {
    let s = b.sizes();
    Mat::from_fn(s.nv + s.nc, s.p, |i, k| {
        if i < s.nv {
            b.cz.as_ref().map_or(0.0, |cz| cz[(k, i)])
        } else {
            b.cc.as_ref().map_or(0.0, |cc| cc[(k, i - s.nv)])
        }
    })
}

/// Dense `M`, `A` and `G~^T` of a bundle (eq. 2.12), for references on small cases.
pub fn dense_system(b: &crate::format::bundle::Bundle) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    let s = b.sizes();
    let n = s.n();
    let mut m = Mat::zeros(n, n);
    let mut a = Mat::zeros(n, n);
    m.as_mut()
        .submatrix_mut(0, 0, s.nv, s.nv)
        .copy_from(b.mz.to_dense());
    a.as_mut()
        .submatrix_mut(0, 0, s.nv, s.nv)
        .copy_from(b.az.to_dense());
    if let (Some(mc), Some(ac)) = (&b.mc, &b.ac) {
        m.as_mut()
            .submatrix_mut(s.nv, s.nv, s.nc, s.nc)
            .copy_from(mc.to_dense());
        a.as_mut()
            .submatrix_mut(s.nv, s.nv, s.nc, s.nc)
            .copy_from(ac.to_dense());
    }
    if let Some(rw) = &b.rw {
        a.as_mut()
            .submatrix_mut(s.nv, 0, s.nc, s.nv)
            .copy_from(-rw.to_dense());
    }
    let mut gt = Mat::zeros(s.np, n);
    if let Some(g) = &b.g {
        gt.as_mut()
            .submatrix_mut(0, 0, s.np, s.nv)
            .copy_from(g.to_dense().transpose());
    }
    (m, a, gt)
}

/// Reference gain `K = Bq^T X M` (r x n) of the projected control-form ARE
/// `A^T X M + M X A - M X Bq Bq^T X M + λ Cq Cq^T = 0` on `ker G~^T`.
/// For the filter equation pass `A^T` for `a` (and `Bq = C^T`, `Cq = B`).
pub fn reference_gain(
    m: &Mat<f64>,
    a: &Mat<f64>,
    gt: &Mat<f64>,
    bq: &Mat<f64>,
    cq: &Mat<f64>,
    lambda: f64,
) -> Result<Mat<f64>> {
    let x = reference_solution(m, a, gt, bq, cq, lambda)?;
    Ok(bq.transpose() * &x * m)
}

/// The stabilizing solution `X = Θ X~ Θ^T` (n x n) of the same projected
/// ARE (see [`reference_gain`]).
pub fn reference_solution(
    m: &Mat<f64>,
    a: &Mat<f64>,
    gt: &Mat<f64>,
    bq: &Mat<f64>,
    cq: &Mat<f64>,
    lambda: f64,
) -> Result<Mat<f64>> {
    let th = null_basis(gt)?;
    let mp = th.transpose() * m * &th;
    let ap = th.transpose() * a * &th;
    let bp = th.transpose() * bq;
    let cp = th.transpose() * cq;
    let lu = mp.partial_piv_lu();
    let f = lu.solve(&ap);
    let bs = lu.solve(&bp);
    let q = (&cp * cp.transpose()) * lambda;
    let p = care_sign(&f, &bs, &q)?;
    // X~ = Mp^-1 P Mp^-1
    let mpi = lu.inverse();
    let xt = &mpi * &p * &mpi;
    Ok(&th * &xt * th.transpose())
}

/// `exp(a)` by scaling and squaring with a Taylor polynomial of degree 20
/// (`||a / 2^s||_F <= 1/2`: truncation below `1e-16` relative), for the
/// reference solutions of linear simulations on small cases.
pub fn expm(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let nrm = a.norm_l2();
    let s = if nrm > 0.5 {
        (nrm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let a = a * faer::Scale(0.5f64.powi(s));
    let mut term = Mat::<f64>::identity(n, n);
    let mut e = term.clone();
    for k in 1..=20 {
        term = (&term * &a) * faer::Scale(1.0 / k as f64);
        e += &term;
    }
    for _ in 0..s {
        e = &e * &e;
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm_of_a_rotation_and_a_diagonal() {
        // exp(t [[0, -1], [1, 0]]) = [[cos t, -sin t], [sin t, cos t]]
        let t = 7.3;
        let a = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => -t,
            (1, 0) => t,
            _ => 0.0,
        });
        let e = expm(&a);
        let r = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 0) | (1, 1) => t.cos(),
            (0, 1) => -t.sin(),
            _ => t.sin(),
        });
        assert!((&e - &r).norm_l2() < 1e-13, "{:?}", e);
        let d = Mat::from_fn(3, 3, |i, j| if i == j { -(i as f64) * 3.0 } else { 0.0 });
        let e = expm(&d);
        for i in 0..3 {
            let x = (-(i as f64) * 3.0).exp();
            assert!(
                (e[(i, i)] - x).abs() < 1e-14 * x.max(1e-300) + 1e-300,
                "{}",
                e[(i, i)]
            );
        }
    }

    #[test]
    fn scalar_care_matches_closed_form() {
        // f p + p f - p^2 b^2 + q = 0  =>  p = (f + sqrt(f^2 + b^2 q)) / b^2
        let (f, b, q) = (0.7, 1.3, 2.0);
        let p = care_sign(
            &Mat::from_fn(1, 1, |_, _| f),
            &Mat::from_fn(1, 1, |_, _| b),
            &Mat::from_fn(1, 1, |_, _| q),
        )
        .unwrap();
        let exact = (f + (f * f + b * b * q).sqrt()) / (b * b);
        assert!(
            (p[(0, 0)] - exact).abs() < 1e-13 * exact,
            "{} vs {exact}",
            p[(0, 0)]
        );
    }
}
