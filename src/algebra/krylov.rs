//! Arnoldi with full reorthogonalization on any linear map, and the
//! deterministic start vectors of every Krylov run: the common ground of
//! the ADI shifts ([`crate::shifts`]), the spectra ([`crate::spectrum`])
//! and the search region ([`crate::region`]), below all of them.

use crate::error::{Error, Result};
use faer::{c64, Mat, MatRef};

/// Result of an Arnoldi run.
pub struct Arnoldi {
    /// Ritz values.
    pub ritz: Vec<c64>,
    /// Residual estimate of each Ritz pair, relative to |θ|.
    pub rel_residual: Vec<f64>,
}

/// `k` steps of Arnoldi with `apply`, starting from `v0`, with full
/// reorthogonalization. Stops early on an invariant subspace.
pub fn arnoldi<F>(mut apply: F, v0: MatRef<'_, f64>, k: usize) -> Result<Arnoldi>
where
    F: FnMut(MatRef<'_, f64>) -> Result<Mat<f64>>,
{
    let n = v0.nrows();
    let k = k.min(n);
    let mut v = Mat::<f64>::zeros(n, k + 1);
    let nrm = v0.col(0).norm_l2();
    if !(nrm > 0.0) {
        return Err(Error::Numerical("Arnoldi: zero start vector".into()));
    }
    for i in 0..n {
        v[(i, 0)] = v0[(i, 0)] / nrm;
    }
    let mut h = Mat::<f64>::zeros(k + 1, k);
    let mut steps = k;
    for j in 0..k {
        let mut w = apply(v.as_ref().subcols(j, 1))?;
        for _pass in 0..2 {
            let coef = v.as_ref().subcols(0, j + 1).transpose() * &w;
            w -= v.as_ref().subcols(0, j + 1) * &coef;
            for i in 0..=j {
                h[(i, j)] += coef[(i, 0)];
            }
        }
        let beta = w.col(0).norm_l2();
        h[(j + 1, j)] = beta;
        let hnorm = h.as_ref().subrows(0, j + 2).subcols(0, j + 1).norm_l2();
        if !(beta > 1e-12 * hnorm) {
            steps = j + 1;
            break;
        }
        for i in 0..n {
            v[(i, j + 1)] = w[(i, 0)] / beta;
        }
    }
    let hk = h.as_ref().subrows(0, steps).subcols(0, steps).to_owned();
    let beta = h[(steps.min(k), steps - 1)];
    let eig = hk.eigen().map_err(|e| {
        Error::Numerical(format!(
            "Arnoldi: eigenvalues of the Hessenberg matrix failed: {e:?}"
        ))
    })?;
    let s = eig.S();
    let u = eig.U();
    let mut ritz = Vec::with_capacity(steps);
    let mut rel = Vec::with_capacity(steps);
    for i in 0..steps {
        let theta = s[i];
        let col = u.col(i);
        let unorm: f64 = col.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        let last = col[steps - 1].norm() / unorm.max(f64::MIN_POSITIVE);
        ritz.push(theta);
        rel.push(beta.abs() * last / theta.norm().max(f64::MIN_POSITIVE));
    }
    Ok(Arnoldi {
        ritz,
        rel_residual: rel,
    })
}

/// A deterministic pseudo-random start block.
pub fn start_vector(n: usize, seed: u64) -> Mat<f64> {
    let mut s = seed | 1;
    Mat::from_fn(n, 1, |_, _| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    })
}
