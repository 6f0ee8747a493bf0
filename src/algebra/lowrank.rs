//! Symmetric low-rank matrices `U diag(s) U^T` with signed weights: the
//! Riccati residuals of Newton-ADI (eq. 2.21 and the line search of Benner,
//! Heinkenschloss, Saak and Weichelt, "An inexact low-rank Newton-ADI method
//! for large-scale algebraic Riccati equations", 2016), kept compressed so
//! that norms and inner products cost only small dense work.

use faer::{Mat, MatRef, Side};

/// `U diag(s) U^T` with orthonormal `U` after compression.
#[derive(Clone, Debug)]
pub struct SymLowRank {
    pub u: Mat<f64>,
    pub s: Vec<f64>,
}

impl SymLowRank {
    /// `Σ_k w_k F_k F_k^T`, compressed (eigenvalues below `1e-13` times the
    /// largest are dropped).
    pub fn new(n: usize, terms: &[(MatRef<'_, f64>, f64)]) -> SymLowRank {
        let cols: usize = terms.iter().map(|(f, _)| f.ncols()).sum();
        let mut u = Mat::<f64>::zeros(n, cols);
        let mut s = Vec::with_capacity(cols);
        let mut c = 0;
        for (f, w) in terms {
            u.as_mut().submatrix_mut(0, c, n, f.ncols()).copy_from(f);
            s.extend(std::iter::repeat_n(*w, f.ncols()));
            c += f.ncols();
        }
        compress(u, s)
    }

    /// `F diag(d) F^T` with one signed weight per column of `F`, compressed.
    pub fn weighted(f: MatRef<'_, f64>, d: &[f64]) -> SymLowRank {
        assert_eq!(f.ncols(), d.len(), "one weight per column");
        compress(f.to_owned(), d.to_vec())
    }

    /// The factors `(F, d)` with `F diag(d) F^T = self`, `d = ±1`.
    pub fn signed_factor(&self) -> (Mat<f64>, Vec<f64>) {
        let f = Mat::from_fn(self.u.nrows(), self.s.len(), |i, j| {
            self.u[(i, j)] * self.s[j].abs().sqrt()
        });
        (f, self.s.iter().map(|x| x.signum()).collect())
    }

    /// Split into the eigen-pieces with `|s_i| > rel * max |s|` and the rest:
    /// `self = kept + dropped`, `||dropped||_2 <= rel ||self||_2`.
    pub fn split(&self, rel: f64) -> (SymLowRank, SymLowRank) {
        let big = self.norm2();
        let pick = |keep: bool| {
            let idx: Vec<usize> = (0..self.s.len())
                .filter(|&i| (self.s[i].abs() > rel * big) == keep)
                .collect();
            SymLowRank {
                u: Mat::from_fn(self.u.nrows(), idx.len(), |i, j| self.u[(i, idx[j])]),
                s: idx.iter().map(|&i| self.s[i]).collect(),
            }
        };
        (pick(true), pick(false))
    }

    /// `Σ_k w_k A_k` for low-rank terms.
    pub fn combine(n: usize, terms: &[(&SymLowRank, f64)]) -> SymLowRank {
        let cols: usize = terms.iter().map(|(a, _)| a.u.ncols()).sum();
        let mut u = Mat::<f64>::zeros(n, cols);
        let mut s = Vec::with_capacity(cols);
        let mut c = 0;
        for (a, w) in terms {
            u.as_mut()
                .submatrix_mut(0, c, n, a.u.ncols())
                .copy_from(&a.u);
            s.extend(a.s.iter().map(|x| x * w));
            c += a.u.ncols();
        }
        compress(u, s)
    }

    /// Frobenius inner product `trace(A B)`.
    pub fn inner(&self, other: &SymLowRank) -> f64 {
        if self.s.is_empty() || other.s.is_empty() {
            return 0.0;
        }
        let g = self.u.transpose() * &other.u;
        let mut t = 0.0;
        for i in 0..self.s.len() {
            for j in 0..other.s.len() {
                t += self.s[i] * other.s[j] * g[(i, j)] * g[(i, j)];
            }
        }
        t
    }

    /// Spectral norm.
    pub fn norm2(&self) -> f64 {
        self.s.iter().fold(0.0, |m, x| m.max(x.abs()))
    }
}

fn compress(u: Mat<f64>, s: Vec<f64>) -> SymLowRank {
    let n = u.nrows();
    if u.ncols() == 0 {
        return SymLowRank {
            u: Mat::zeros(n, 0),
            s,
        };
    }
    let qr = u.qr();
    let q = qr.compute_thin_Q();
    let r = qr.thin_R().to_owned();
    let k = r.nrows();
    let mut rs = r.clone();
    for j in 0..rs.ncols() {
        for i in 0..k {
            rs[(i, j)] *= s[j];
        }
    }
    let core = &rs * r.transpose();
    let core = (&core + core.transpose()) * 0.5;
    let Ok(evd) = core.self_adjoint_eigen(Side::Lower) else {
        return SymLowRank { u, s };
    };
    let lam: Vec<f64> = (0..k).map(|i| evd.S()[i]).collect();
    let big = lam.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let keep: Vec<usize> = (0..k).filter(|&i| lam[i].abs() > 1e-13 * big).collect();
    let v = evd.U();
    let mut vk = Mat::<f64>::zeros(k, keep.len());
    for (c, &i) in keep.iter().enumerate() {
        vk.col_mut(c).copy_from(v.col(i));
    }
    SymLowRank {
        u: &q * &vk,
        s: keep.iter().map(|&i| lam[i]).collect(),
    }
}

/// The step size `t` in [0.1, 2] that minimizes the Frobenius norm of the new
/// residual `(1 - t) R + t L - t^2 D D^T` (exact for Kleinman steps:
/// `R(X + tΔ) = (1 - t) R(X) + t L - t^2 (M Δ B)(M Δ B)^T`, L the Lyapunov
/// residual of the inexact Newton step; Benner, Heinkenschloss, Saak and
/// Weichelt 2016). The squared norm is a quartic in `t` whose coefficients
/// are the six inner products of `R`, `L`, `D D^T`; its minimum on the
/// interval is at an end or at a root of the cubic derivative, each root
/// bracketed on a fine partition and bisected to rounding. Returns 1 unless
/// another step lowers the norm by more than 1 %. Newton calls it only far
/// from the solution (normalized residual above 1e-3), so quadratic
/// convergence and the relative-change criterion near the solution are
/// those of plain Newton.
pub fn line_search(r: &SymLowRank, l: &SymLowRank, dd: &SymLowRank) -> f64 {
    let (aa, bb, cc) = (r.inner(r), l.inner(l), dd.inner(dd));
    let (ab, ac, bc) = (r.inner(l), r.inner(dd), l.inner(dd));
    // ||(1-t) R + t L - t^2 DD^T||_F^2 = c0 + c1 t + c2 t^2 + c3 t^3 + c4 t^4
    let c = [
        aa,
        2.0 * (ab - aa),
        aa + bb - 2.0 * ab - 2.0 * ac,
        2.0 * (ac - bc),
        cc,
    ];
    let f = |t: f64| c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * c[4])));
    let df = |t: f64| c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * 4.0 * c[4]));
    let (lo, hi) = (0.1, 2.0);
    let mut candidates = vec![lo, hi];
    let parts = 256;
    for k in 0..parts {
        let (mut a, mut b) = (
            lo + (hi - lo) * k as f64 / parts as f64,
            lo + (hi - lo) * (k + 1) as f64 / parts as f64,
        );
        let (fa, fb) = (df(a), df(b));
        if fa == 0.0 {
            candidates.push(a);
            continue;
        }
        if fa.signum() == fb.signum() {
            continue;
        }
        for _ in 0..80 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if df(m).signum() == fa.signum() {
                a = m;
            } else {
                b = m;
            }
        }
        candidates.push(0.5 * (a + b));
    }
    let f1 = f(1.0);
    let tb = candidates
        .into_iter()
        .min_by(|x, y| f(*x).total_cmp(&f(*y)))
        .unwrap_or(1.0);
    if f(tb) < 0.9801 * f1 {
        tb
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense(a: &SymLowRank) -> Mat<f64> {
        let mut us = a.u.clone();
        for j in 0..us.ncols() {
            for i in 0..us.nrows() {
                us[(i, j)] *= a.s[j];
            }
        }
        &us * a.u.transpose()
    }

    /// The step is the minimizer of the dense residual norm over [0.1, 2],
    /// found by a fine scan of the dense matrices.
    #[test]
    fn line_search_minimizes_the_dense_residual_norm() {
        let n = 7;
        let f = Mat::<f64>::from_fn(n, 2, |i, j| ((i * 5 + j * 3) % 7) as f64 - 3.0);
        let g = Mat::<f64>::from_fn(n, 2, |i, j| ((i + 3 * j) % 5) as f64 * 0.4 - 0.9);
        let d = Mat::<f64>::from_fn(n, 1, |i, _| (i % 3) as f64 * 0.8 - 0.5);
        for (sr, sl, sd) in [(1.0, -0.2, 1.5), (1.0, 0.9, 0.05), (2.0, -1.5, 0.7)] {
            let r = SymLowRank::new(n, &[(f.as_ref(), sr)]);
            let l = SymLowRank::new(n, &[(g.as_ref(), sl)]);
            let dd = SymLowRank::new(n, &[(d.as_ref(), sd)]);
            let (dr, dl, ddd) = (dense(&r), dense(&l), dense(&dd));
            let norm = |t: f64| (&dr * (1.0 - t) + &dl * t - &ddd * (t * t)).norm_l2();
            let t = line_search(&r, &l, &dd);
            let scan = (100..=2000)
                .map(|k| k as f64 / 1000.0)
                .min_by(|a, b| norm(*a).total_cmp(&norm(*b)))
                .unwrap();
            if norm(scan) < 0.99 * norm(1.0) {
                assert!(
                    norm(t) <= norm(scan) * (1.0 + 1e-12),
                    "t = {t}, scan {scan}"
                );
                assert!((t - scan).abs() <= 1e-3 + 1e-9, "t = {t}, scan {scan}");
            } else {
                assert!(t == 1.0 || norm(t) < 0.99 * norm(1.0), "t = {t}");
            }
        }
    }

    #[test]
    fn combination_inner_product_and_norm_match_dense() {
        let n = 9;
        let f = Mat::<f64>::from_fn(n, 3, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let g = Mat::<f64>::from_fn(n, 2, |i, j| ((i + 2 * j) % 4) as f64 * 0.5 - 0.7);
        let a = SymLowRank::new(n, &[(f.as_ref(), 1.0), (g.as_ref(), -2.0)]);
        let da = &f * f.transpose() - (&g * g.transpose()) * 2.0;
        assert!((dense(&a) - &da).norm_l2() < 1e-12 * da.norm_l2());
        let b = SymLowRank::new(n, &[(g.as_ref(), 3.0)]);
        let c = SymLowRank::combine(n, &[(&a, 0.5), (&b, -1.0)]);
        let dc = &da * 0.5 - (&g * g.transpose()) * 3.0;
        assert!((dense(&c) - &dc).norm_l2() < 1e-12 * dc.norm_l2());
        let db = dense(&b);
        let tr: f64 = (0..n).map(|i| (&da * &db)[(i, i)]).sum();
        assert!((a.inner(&b) - tr).abs() < 1e-10 * tr.abs());
        let ev = da.self_adjoint_eigenvalues(Side::Lower).unwrap();
        let nrm = ev.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!((a.norm2() - nrm).abs() < 1e-12 * nrm);
    }

    #[test]
    fn line_search_finds_the_minimizing_step() {
        // R = P (a projector), L = 0, D D^T = 3 P: the plain step gives -3 P,
        // larger than R; ||(1 - t) - 3 t^2|| vanishes at t = 0.4343
        let n = 4;
        let f = Mat::<f64>::from_fn(n, 2, |i, j| if i == j { 1.0 } else { 0.0 });
        let r = SymLowRank::new(n, &[(f.as_ref(), 1.0)]);
        let d = SymLowRank::new(n, &[(f.as_ref(), 3.0)]);
        let l = SymLowRank::new(n, &[]);
        let t = line_search(&r, &l, &d);
        let exact = (-1.0 + 13f64.sqrt()) / 6.0;
        assert!((t - exact).abs() < 2e-3, "{t} vs {exact}");
        // an exact Newton step along R (L = 0, D = 0): the plain step
        let z = SymLowRank::new(n, &[]);
        assert_eq!(line_search(&r, &z, &z), 1.0);
        // an indefinite residual lets the search go beyond 1:
        // |t - 1 - 0.1 t^2| vanishes at t = (1 - sqrt(0.6)) / 0.2
        let neg = SymLowRank::new(n, &[(f.as_ref(), -1.0)]);
        let d = SymLowRank::new(n, &[(f.as_ref(), 0.1)]);
        let t = line_search(&neg, &l, &d);
        let exact = (1.0 - 0.6f64.sqrt()) / 0.2;
        assert!((t - exact).abs() < 2e-3, "{t} vs {exact}");
    }
}
