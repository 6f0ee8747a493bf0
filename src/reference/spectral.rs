//! Small coupled index-2 bundles whose finite spectrum is chosen, for tests
//! of the spectrum's verdict against what is known to be there.
//!
//! The flow block has `Mz = I` and a random `G` of full column rank; with
//! `Θ` an orthonormal basis of `ker G^T`, `Az = Θ A_r Θ^T + W` where
//! `A_r = S D S^-1` carries the chosen flow eigenvalues `D` (a random,
//! well-conditioned `S` makes it non-normal) and `W` (random, with
//! `Θ^T W Θ = 0`) fills the rest, which the finite spectrum never sees (seed
//! paper, eq. 2.14: the finite eigenvalues are those of `Θ^T Az Θ`). The
//! concentration block `Mc = I`, `Ac = S_c D_c S_c^-1` is driven by the flow
//! through a random `Rw`, so `A = [[Az, 0], [-Rw, Ac]]` is block triangular
//! and its finite spectrum is `D ∪ D_c` exactly. `Bz`, `Cz` and `Cc` are
//! random (generic: every mode controllable and observable).

use crate::algebra::krylov::start_vector;
use crate::algebra::sparse::Csc;
use crate::format::bundle::{Bundle, Manifest};
use faer::linalg::solvers::Solve;
use faer::Mat;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The chosen finite eigenvalues of a [`Spectral`] bundle: `(re, im)` with
/// `im > 0` for a conjugate pair (both members), `im == 0` for a real one.
#[derive(Clone, Debug)]
pub struct Spectral {
    /// Eigenvalues of the flow block on the manifold.
    pub flow: Vec<(f64, f64)>,
    /// Eigenvalues of the concentration block.
    pub transport: Vec<(f64, f64)>,
    /// Pressure unknowns (columns of G).
    pub np: usize,
    /// Inputs (columns of Bz) and outputs (rows of C).
    pub m: usize,
    pub p: usize,
    /// Seed of the random matrices.
    pub seed: u64,
}

impl Spectral {
    /// The Re 300 picture of issue 24 in miniature: one unstable pair
    /// `0.26 ± 2.65i`, a cluster of slow stable modes near 0 in the
    /// transport (as in the reactor), and stable flow modes up to `20i`.
    pub fn slow_cluster_with_unstable_pair() -> Self {
        let mut flow = vec![(0.26, 2.65)];
        for k in 0..14 {
            let k = k as f64;
            flow.push((-0.6 - 0.15 * k, 4.0 + 1.2 * k));
        }
        // a cluster of damped pairs just above the unstable one: a shift
        // near 3.3i certifies only a small disc
        for k in 0..12 {
            let k = k as f64;
            flow.push((-0.3 - 0.03 * k, 3.3 + 0.1 * k));
        }
        flow.push((-0.4, 0.0));
        flow.push((-2.5, 0.0));
        let mut transport = Vec::new();
        for k in 0..10 {
            let k = k as f64;
            transport.push((-0.05 - 0.03 * k, 0.02 * k + 0.02));
        }
        for k in 0..4 {
            transport.push((-0.06 - 0.08 * k as f64, 0.0));
        }
        Spectral {
            flow,
            transport,
            np: 8,
            m: 2,
            p: 2,
            seed: 24,
        }
    }

    /// How many state unknowns the list `eigs` takes (2 per pair).
    fn count(eigs: &[(f64, f64)]) -> usize {
        eigs.iter()
            .map(|&(_, im)| if im != 0.0 { 2 } else { 1 })
            .sum()
    }

    /// Build the bundle in memory (dense matrices stored sparse).
    pub fn bundle(&self) -> Bundle {
        let nr = Self::count(&self.flow);
        let nc = Self::count(&self.transport);
        let (np, m, p) = (self.np, self.m, self.p);
        let nv = nr + np;
        let mut seed = self.seed;
        let mut random = |r: usize, c: usize| {
            seed = seed.wrapping_add(0x9E37_79B9);
            // entries uniform in [-1, 1)
            let v = start_vector(r * c, seed);
            Mat::from_fn(r, c, |i, j| 2.0 * v[(i + r * j, 0)])
        };
        let g = random(nv, np);
        let th = crate::reference::dense::null_basis(&g.transpose().to_owned())
            .expect("a random G has full column rank");
        let ar = similar(&block_diagonal(&self.flow), &random(nr, nr));
        let wr = random(nv, nv) * 0.3;
        let proj = &th * th.transpose();
        let w = &wr - &proj * &wr * &proj;
        let az = &th * &ar * th.transpose() + w;
        let ac = similar(&block_diagonal(&self.transport), &random(nc, nc));
        let rw = random(nc, nv) * 0.2;
        let bz = random(nv, m);
        let cz = random(p, nv);
        let cc = random(p, nc);
        let eye = |n: usize| Csc::from_dense(Mat::<f64>::identity(n, n).as_ref());
        let mut manifest = Manifest::new();
        manifest.nv = Some(nv);
        manifest.np = Some(np);
        manifest.nc = Some(nc);
        manifest.m = Some(m);
        manifest.mc = Some(0);
        manifest.p = Some(p);
        manifest.description = format!(
            "prescribed spectrum: flow {:?}, transport {:?}",
            self.flow, self.transport
        );
        Bundle {
            dir: PathBuf::from("<spectral>"),
            manifest,
            mz: eye(nv),
            az: Csc::from_dense(az.as_ref()),
            g: Some(Csc::from_dense(g.as_ref())),
            mc: Some(eye(nc)),
            ac: Some(Csc::from_dense(ac.as_ref())),
            rw: Some(Csc::from_dense(rw.as_ref())),
            bz,
            bc: None,
            cz: Some(cz),
            cc: Some(cc),
            k0: None,
            files: BTreeMap::new(),
        }
    }
}

/// The real block-diagonal matrix with eigenvalues `eigs` (a 2x2 rotation
/// block `[[a, b], [-b, a]]` per pair).
fn block_diagonal(eigs: &[(f64, f64)]) -> Mat<f64> {
    let n = Spectral::count(eigs);
    let mut d = Mat::zeros(n, n);
    let mut i = 0;
    for &(re, im) in eigs {
        d[(i, i)] = re;
        if im != 0.0 {
            d[(i + 1, i + 1)] = re;
            d[(i, i + 1)] = im;
            d[(i + 1, i)] = -im;
            i += 2;
        } else {
            i += 1;
        }
    }
    d
}

/// `S D S^-1` with `S = I + 0.3 R / sqrt(n)`: well conditioned, not normal.
fn similar(d: &Mat<f64>, r: &Mat<f64>) -> Mat<f64> {
    let n = d.nrows();
    let s = Mat::<f64>::identity(n, n) + r * (0.3 / (n as f64).sqrt());
    let sd = &s * d;
    // (S D) S^-1 = (S^-T (S D)^T)^T
    let st = s.transpose().to_owned();
    st.partial_piv_lu()
        .solve(sd.transpose())
        .transpose()
        .to_owned()
}
