//! How many eigenvalues of a Hermitian pencil lie above a bound, counted
//! exactly by the inertia of one sparse factorization: the certificate of
//! the search region's supports ([`crate::region`]).
//!
//! The search region rests on `β(μ) = λ_max(μ H - i S, M)` on the hidden
//! manifold (`H`, `S` the symmetric and skew parts of `A`). Lanczos
//! estimates it from below; an upper bound `τ` is proved by Sylvester's law
//! of inertia. With `N = τ M - (μ H - i S)` (Hermitian) and `γ > 0` the
//! quasi-definite matrix
//!
//! ```text
//! Q = [[N, G~], [G~^T, -I / γ]]
//! ```
//!
//! is congruent to `blkdiag(N + γ G~ G~^T, -I / γ)`, so its `LDL^H`
//! factorization (no pivoting: a quasi-definite matrix has one for every
//! symmetric ordering, Vanderbei 1995) has `np` negative pivots more than
//! `N + γ G~ G~^T` has negative eigenvalues. On the manifold (`G~^T x = 0`)
//! the penalty vanishes, so `n` positive and `np` negative pivots prove
//! `x^H (μ H - i S) x < τ x^H M x` for every `x` on it: `β(μ) < τ`, for
//! every `γ` (a larger `γ` only brings the count closer to the manifold's).
//! A state-space pencil has no `G~` and no penalty. The count holds up to
//! rounding in the pivots; a factorization that breaks down (a zero or
//! non-finite pivot) proves nothing.

use crate::algebra::sparse::Csc;
use crate::error::{Error, Result};
use crate::operator::SparsePencil;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::{c64, Mat, MatRef, Par, Side};
use std::sync::Mutex;

/// Penalty `γ` of the constraint, relative to `scale(N) / scale(G~)^2`
/// (largest entries): the count exceeds the manifold's by eigenvalues
/// within about `1 / γ` above `τ` (on a 14 x 14 pencil, `1e4` counted one
/// above `β + 2e-6`); on the paper reactor (2026-12-24) the counts at `1e4`
/// and `1e8` were the same (42 eigenvalues above 8 at `μ = 1`).
const PENALTY: f64 = 1e8;

/// The lower triangle of `Q`'s pattern, with the coefficients each entry
/// takes from `H`, `S`, `M`, `G~` and the penalty block, and the symbolic
/// `LDL^H` (one per pencil, reused for every `μ`, `τ`).
pub struct EigenCount {
    n: usize,
    np: usize,
    pattern: Csc,
    h: Vec<f64>,
    s: Vec<f64>,
    m: Vec<f64>,
    /// `G~` entries (`1`) and the penalty diagonal (`2`), else `0`.
    kind: Vec<u8>,
    scale_a: f64,
    scale_m: f64,
    scale_g: f64,
    symbolic: SymbolicCholesky<usize>,
    /// A closed loop's gain term: the pencil's `A` is `A - V U^T`
    /// ([`EigenCount::with_low_rank`]).
    low_rank: Option<LowRank>,
    /// The storage of a dropped proof's factor, for the next proof (where
    /// `keeps_spare`: [`crate::machine::spare_fits`]).
    spare: Mutex<Option<Vec<c64>>>,
    keeps_spare: fn(usize) -> bool,
}

/// Factor entries above which a proof is costly: below, a proof costs
/// less than METIS's ordering (so AMD's is kept without trying METIS) and
/// a region gets its whole budget of proofs
/// ([`crate::analysis::region`]). On the paper reactor (2026-12-25)
/// METIS's ordering and analysis took 0.65 s beside the Riccati iteration,
/// AMD's 0.12 s, for 3.33 against 3.20 million entries; a proof there
/// takes 0.1 s.
pub(crate) const COSTLY_PROOF_ENTRIES: f64 = 4e6;

/// faer's symbolic `LDL^H` of the lower triangle `lower` by AMD and, where
/// METIS is built in and AMD's factor has more than
/// [`COSTLY_PROOF_ENTRIES`] entries, by its nested dissection: the one
/// with fewer factor entries. On 3-D saddle points AMD's fill grows the
/// faster: at the
/// `cylinder3d 1/3/4/9` level (221 945 unknowns) its proof held 5.4 GB,
/// more than the complex multifrontal LU by METIS (4.7 GB), and was the
/// largest single item of the solve's peak (heaptrack, 2026-12-24); on the
/// 3-D bundle of 38 318 unknowns METIS's holds 17.3 against 19.2 million
/// entries.
fn smaller_symbolic(lower: &Csc) -> Result<SymbolicCholesky<usize>> {
    let analyse = |ordering: SymmetricOrdering<'_, usize>| {
        factorize_symbolic_cholesky(
            lower.symbolic(),
            Side::Lower,
            ordering,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| Error::Numerical(format!("search region: symbolic LDL^H failed: {e:?}")))
    };
    let amd = analyse(SymmetricOrdering::Amd)?;
    #[cfg(feature = "metis")]
    if amd.len_val() as f64 > COSTLY_PROOF_ENTRIES {
        if let Some((fwd, inv)) = crate::algebra::ordering::nd_sym(lower) {
            let perm = faer::perm::PermRef::new_checked(&fwd, &inv, lower.nrows);
            if let Ok(nd) = analyse(SymmetricOrdering::Custom(perm)) {
                if nd.len_val() < amd.len_val() {
                    return Ok(nd);
                }
            }
        }
    }
    Ok(amd)
}

impl EigenCount {
    /// The pattern and symbolic factorization of `Q` for `pencil`.
    pub fn new(pencil: &SparsePencil) -> Result<EigenCount> {
        let (a, m) = (&pencil.a, &pencil.m);
        let n = a.nrows;
        let np = pencil.g.as_ref().map_or(0, |g| g.ncols);
        // (row, col) in the lower triangle, and what the entry adds to each
        // coefficient: H = (A + A^T) / 2, S = (A - A^T) / 2
        let mut rows = Vec::new();
        let mut cols = Vec::new();
        let mut terms: Vec<[f64; 4]> = Vec::new();
        let mut push = |r: usize, c: usize, t: [f64; 4]| {
            rows.push(r.max(c));
            cols.push(r.min(c));
            terms.push(t);
        };
        for c in 0..n {
            let (ri, vi) = a.col(c);
            for (&r, &v) in ri.iter().zip(vi) {
                let (h, s) = match r.cmp(&c) {
                    std::cmp::Ordering::Equal => (v, 0.0),
                    std::cmp::Ordering::Greater => (0.5 * v, 0.5 * v),
                    std::cmp::Ordering::Less => (0.5 * v, -0.5 * v),
                };
                push(r, c, [h, s, 0.0, 0.0]);
            }
            let (ri, vi) = m.col(c);
            for (&r, &v) in ri.iter().zip(vi) {
                if r >= c {
                    push(r, c, [0.0, 0.0, v, 0.0]);
                }
            }
        }
        if let Some(g) = &pencil.g {
            for j in 0..np {
                let (ri, vi) = g.col(j);
                for (&r, &v) in ri.iter().zip(vi) {
                    push(n + j, r, [0.0, 0.0, 0.0, v]);
                }
                push(n + j, n + j, [0.0, 0.0, 0.0, f64::NAN]);
            }
        }
        // one pattern, one coefficient array per term (duplicates summed;
        // the penalty diagonal marked by NaN, which nothing else adds to)
        let dim = n + np;
        let term = |k: usize| -> Csc {
            let v: Vec<f64> = terms.iter().map(|t| t[k]).collect();
            Csc::from_triplets(dim, dim, &rows, &cols, &v)
        };
        let (ph, ps, pm, pg) = (term(0), term(1), term(2), term(3));
        let kind = pg
            .vals
            .iter()
            .map(|v| if v.is_nan() { 2 } else { u8::from(*v != 0.0) })
            .collect();
        let symbolic = smaller_symbolic(&ph)?;
        let scale_g = pg
            .vals
            .iter()
            .filter(|v| !v.is_nan())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        Ok(EigenCount {
            n,
            np,
            h: ph.vals,
            s: ps.vals,
            m: pm.vals,
            kind,
            scale_a: a.max_abs(),
            scale_m: m.max_abs(),
            scale_g,
            pattern: Csc {
                vals: pg.vals,
                ..ps
            },
            symbolic,
            low_rank: None,
            spare: Mutex::new(None),
            keeps_spare: crate::machine::spare_fits,
        })
    }

    /// The counts of the pencil `(A - V U^T, M)` (`V`, `U`: `n x r`), a
    /// closed loop's: its matrix `N' = N + W C W^T` is `N` of `A` plus a
    /// Hermitian term of rank `2 r`, with `W = [V, U]` and
    /// `C = [[0, a I], [conj(a) I, 0]]`, `a = (μ - i) / 2`, and
    /// `Q' = Q + Ŵ C Ŵ^T` (`Ŵ = [W; 0]`). The inertia of the bordered matrix
    /// `[[Q, Ŵ], [Ŵ^T, -C^-1]]` by its two Schur complements (Haynsworth)
    /// gives `In(Q') = In(Q) + In(-C^-1 - Ŵ^T Q^-1 Ŵ) - In(-C^-1)`, with
    /// `In(-C^-1) = (r, r)`: the `LDL^H` of the sparse `Q` (which only has
    /// to be nonsingular), `2 r` solves with it and the eigenvalues of a
    /// `2 r x 2 r` Hermitian matrix count `Q'` exactly, and `Q'` solves by
    /// Woodbury.
    pub fn with_low_rank(mut self, v: MatRef<'_, f64>, u: MatRef<'_, f64>) -> Result<EigenCount> {
        if v.nrows() != self.n || u.nrows() != self.n || v.ncols() != u.ncols() {
            return Err(Error::Input(format!(
                "search region: a gain term of {} x {} and {} x {} for a pencil of {}",
                v.nrows(),
                v.ncols(),
                u.nrows(),
                u.ncols(),
                self.n
            )));
        }
        let r = v.ncols();
        // `V U^T = (t V) (U / t)^T`: `t` balances the two blocks of `W`
        // (a gain's `U = K^T` can be 1e5 times `V = B`), so that the small
        // bordered matrix has no scale of its own in its eigenvalues
        let (nv, nu) = (v.norm_l2(), u.norm_l2());
        let t = if nv > 0.0 && nu > 0.0 {
            (nu / nv).sqrt()
        } else {
            1.0
        };
        let w = Mat::from_fn(self.n, 2 * r, |i, j| {
            c64::new(
                if j < r {
                    t * v[(i, j)]
                } else {
                    u[(i, j - r)] / t
                },
                0.0,
            )
        });
        // the penalty scales with the entries of the closed loop's `N'`,
        // the gain's included (a bound of the largest entry of `V U^T`), as
        // it does with `A`'s for an open loop
        let top = |x: MatRef<'_, f64>| {
            x.col_iter()
                .flat_map(|c| c.iter().map(|v| v.abs()))
                .fold(0.0, f64::max)
        };
        self.scale_a += r as f64 * top(v) * top(u);
        self.low_rank = (r > 0).then_some(LowRank { w });
        Ok(self)
    }

    /// Entries of the `LDL^H` factor (what one proof costs grows with it).
    pub fn factor_entries(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Whether `β(μ) < τ` is proved: the `LDL^H` of `Q(μ, τ)` has `n`
    /// positive and `np` negative pivots. `false` also when it breaks down.
    pub fn none_above(&self, mu: f64, tau: f64) -> bool {
        self.factor(mu, tau).is_some_and(|f| f.proved)
    }

    /// Bytes one proof's factorization allocates: its `LDL^H` factor and
    /// the scratch of the numeric factorization.
    pub fn proof_bytes(&self) -> usize {
        let scratch = self
            .symbolic
            .factorize_numeric_ldlt_scratch::<c64>(Par::Seq, Default::default());
        self.symbolic.len_val() * std::mem::size_of::<c64>() + scratch.size_bytes()
    }

    /// The `LDL^H` factorization of `Q(μ, τ)` and whether its inertia
    /// proves `β(μ) < τ`; `None` when it breaks down (a zero or non-finite
    /// pivot).
    pub fn factor(&self, mu: f64, tau: f64) -> Option<QFactor<'_>> {
        self.factor_then(mu, tau, || ())
    }

    /// [`EigenCount::factor`], calling `allocated` once the factorization's
    /// memory ([`EigenCount::proof_bytes`]) is allocated, before the
    /// numeric work (memory set aside for it can be given back then).
    pub fn factor_then(&self, mu: f64, tau: f64, allocated: impl FnOnce()) -> Option<QFactor<'_>> {
        let scale_n = tau.abs() * self.scale_m + mu.max(1.0) * self.scale_a;
        let gamma = if self.scale_g > 0.0 {
            PENALTY * scale_n / (self.scale_g * self.scale_g)
        } else {
            1.0
        };
        let vals: Vec<c64> = (0..self.h.len())
            .map(|k| match self.kind[k] {
                2 => c64::new(-1.0 / gamma, 0.0),
                1 => c64::new(self.pattern.vals[k], 0.0),
                _ => c64::new(tau * self.m[k] - mu * self.h[k], self.s[k]),
            })
            .collect();
        let a = self.pattern.faer_view(&vals);
        let sym = &self.symbolic;
        let zero = c64::new(0.0, 0.0);
        // a dropped proof's storage where there is one, no page to fault
        // in (zeroed as a fresh one is: faer's numeric factorization writes
        // every entry, as the test of spare storage finds also without the
        // fill, but nothing here depends on that)
        let mut l = match self.lock_spare().take() {
            Some(mut l) if l.len() == sym.len_val() => {
                l.fill(zero);
                l
            }
            _ => vec![zero; sym.len_val()],
        };
        let mut mem =
            MemBuffer::new(sym.factorize_numeric_ldlt_scratch::<c64>(Par::Seq, Default::default()));
        let stack = MemStack::new(&mut mem);
        allocated();
        sym.factorize_numeric_ldlt(
            &mut l,
            a,
            Side::Lower,
            LdltRegularization::default(),
            Par::Seq,
            stack,
            Default::default(),
        )
        .ok()?;
        let mut signs = (0, 0);
        for d in pivots(sym, &l) {
            if !d.is_finite() || d == 0.0 {
                return None;
            }
            if d > 0.0 {
                signs.0 += 1;
            } else {
                signs.1 += 1;
            }
        }
        let mut f = QFactor {
            count: self,
            proved: false,
            l,
            correction: None,
        };
        let Some(lr) = &self.low_rank else {
            f.proved = signs == (self.n, self.np);
            return Some(f);
        };
        let (sc, counts) = lr.bordered(mu, &f)?;
        let r = lr.r();
        f.proved = (signs.0 + counts.0, signs.1 + counts.1) == (self.n + r, self.np + r);
        f.correction = Some(sc);
        Some(f)
    }
}

/// The gain term `V U^T` of a closed loop's pencil, as `W = [t V, U / t]`
/// (`n x 2 r`, [`EigenCount::with_low_rank`]).
struct LowRank {
    w: Mat<c64>,
}

/// An eigenvalue of the bordered `S = -C^-1 - Ŵ^T Q^-1 Ŵ` within this
/// many units of rounding of `||C^-1||_F + ||Ŵ||_F ||Q^-1 Ŵ||_F` (what
/// rounding in the solves and products can move it by) of zero has no
/// sign that can be trusted: the count proves nothing then. (Relative to
/// `S`'s largest eigenvalue, 1e-10, it refused proofs 0.2 % above the top
/// of a closed loop with a large gain, where `S` has eigenvalues from
/// -1.3e4 to 6e-7.)
const BORDER_SIGN_ULPS: f64 = 1e4;

/// The Woodbury term of `Q'^-1` ([`LowRank::bordered`]).
struct Correction {
    /// `Q^-1 Ŵ` (its first `n` rows).
    y: Mat<c64>,
    /// The LU of `S = -C^-1 - Ŵ^T Q^-1 Ŵ`.
    s: faer::linalg::solvers::PartialPivLu<c64>,
}

impl LowRank {
    /// `r`, the rank of `V U^T`.
    fn r(&self) -> usize {
        self.w.ncols() / 2
    }

    /// `S = -C^-1 - Ŵ^T Q^-1 Ŵ` at slope `mu` from the factor `f` of `Q`,
    /// and the numbers of its positive and negative eigenvalues; `None`
    /// where one is too close to zero to have a sign
    /// ([`BORDER_SIGN_ULPS`]).
    fn bordered(&self, mu: f64, f: &QFactor<'_>) -> Option<(Correction, (usize, usize))> {
        use faer::linalg::solvers::PartialPivLu;
        let r = self.r();
        let y = f.solve_q(self.w.as_ref());
        let wy = self.w.adjoint() * &y;
        // C^-1 = [[0, I / conj(a)], [I / a, 0]], a = (mu - i) / 2
        let a = c64::new(0.5 * mu, -0.5);
        let (ia, iac) = (c64::new(1.0, 0.0) / a, c64::new(1.0, 0.0) / a.conj());
        let s = Mat::from_fn(2 * r, 2 * r, |i, j| {
            let cinv = match (i < r, j < r) {
                (true, false) if j - r == i => iac,
                (false, true) if i - r == j => ia,
                _ => c64::new(0.0, 0.0),
            };
            -cinv - wy[(i, j)]
        });
        // Hermitian up to rounding
        let herm = Mat::from_fn(2 * r, 2 * r, |i, j| (s[(i, j)] + s[(j, i)].conj()) * 0.5);
        let e = herm.self_adjoint_eigenvalues(Side::Lower).ok()?;
        // ||C^-1||_F = sqrt(2 r) / |a|
        let cinv = ((2 * r) as f64).sqrt() / a.norm();
        let noise = BORDER_SIGN_ULPS * f64::EPSILON * (cinv + self.w.norm_l2() * y.norm_l2());
        if !noise.is_finite() || e.iter().any(|v| !v.is_finite() || v.abs() <= noise) {
            return None;
        }
        let pos = e.iter().filter(|v| **v > 0.0).count();
        let s = PartialPivLu::new(herm.as_ref());
        Some((Correction { y, s }, (pos, 2 * r - pos)))
    }
}

/// One `LDL^H` factorization of `Q(μ, τ)` ([`EigenCount::factor`]).
pub struct QFactor<'a> {
    count: &'a EigenCount,
    l: Vec<c64>,
    /// Its inertia proves `β(μ) < τ`.
    pub proved: bool,
    /// With a gain term: what turns solves with `Q` into solves with `Q'`.
    correction: Option<Correction>,
}

impl EigenCount {
    fn lock_spare(&self) -> std::sync::MutexGuard<'_, Option<Vec<c64>>> {
        self.spare.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Drop for QFactor<'_> {
    /// The factor's storage stays for the next proof where the process has
    /// room ([`crate::machine::spare_fits`]).
    fn drop(&mut self) {
        let bytes = self.l.len() * std::mem::size_of::<c64>();
        if (self.count.keeps_spare)(bytes) {
            *self.count.lock_spare() = Some(std::mem::take(&mut self.l));
        }
    }
}

impl QFactor<'_> {
    /// `n`, the pencil's dimension (without the constraint's rows).
    pub fn dim(&self) -> usize {
        self.count.n
    }

    /// `x` of `Q [x; y] = [b; 0]` (`b`: `n x k`). Where the inertia proved
    /// the bound, `x = (N + γ G~ G~^T)^-1 b` with `N + γ G~ G~^T` Hermitian
    /// positive definite (`N = τ M - (μ H - i S)`): on the manifold the
    /// solve with `N` restricted to it, up to `1 / γ`. With a gain term,
    /// the same with `Q'` and `N'` (Woodbury on the factor of `Q`).
    pub fn solve(&self, b: MatRef<'_, c64>) -> Mat<c64> {
        let mut x = self.solve_q(b);
        if let (Some(c), Some(lr)) = (&self.correction, &self.count.low_rank) {
            // Q'^-1 = Q^-1 + (Q^-1 Ŵ) S^-1 Ŵ^T Q^-1
            let t = lr.w.adjoint() * &x;
            x += &c.y * faer::linalg::solvers::Solve::solve(&c.s, &t);
        }
        x
    }

    /// `x` of `Q [x; y] = [b; 0]` for the sparse `Q`, without a gain term.
    fn solve_q(&self, b: MatRef<'_, c64>) -> Mat<c64> {
        let (n, np, k) = (self.count.n, self.count.np, b.ncols());
        let sym = &self.count.symbolic;
        let mut rhs = Mat::<c64>::zeros(n + np, k);
        rhs.as_mut().subrows_mut(0, n).copy_from(b);
        let mut mem = MemBuffer::new(sym.solve_in_place_scratch::<c64>(k, Par::Seq));
        LdltRef::new(sym, &self.l).solve_in_place_with_conj(
            faer::Conj::No,
            rhs.as_mut(),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        rhs.subrows(0, n).to_owned()
    }
}

/// The diagonal `D` of an `LDL^H` factor (real parts).
fn pivots(sym: &SymbolicCholesky<usize>, l: &[c64]) -> Vec<f64> {
    match sym.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            let cp = s.col_ptr();
            (0..sym.nrows()).map(|j| l[cp[j]].re).collect()
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let (begin, end) = (s.supernode_begin(), s.supernode_end());
            let (rp, vp) = (s.col_ptr_for_row_idx(), s.col_ptr_for_val());
            let mut d = Vec::with_capacity(sym.nrows());
            for k in 0..s.n_supernodes() {
                let ncols = end[k] - begin[k];
                let nrows = ncols + (rp[k + 1] - rp[k]);
                let vals = &l[vp[k]..vp[k + 1]];
                d.extend((0..ncols).map(|j| vals[j * nrows + j].re));
            }
            d
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use faer::Mat;

    /// The dense reference of `β(μ)` for a pencil.
    pub(crate) fn dense_beta(p: &SparsePencil, mu: f64) -> f64 {
        let n = p.a.nrows;
        let gt =
            p.g.as_ref()
                .map_or_else(|| Mat::zeros(0, n), |g| g.to_dense().transpose().to_owned());
        crate::reference::dense::numerical_range_support(&p.m.to_dense(), &p.a.to_dense(), &gt, mu)
            .unwrap()
    }

    fn rand(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    /// A sparse-ish random pencil: `A` nonsymmetric with a stable diagonal,
    /// `M` symmetric positive definite, `G~` of full column rank.
    pub(crate) fn pencil(n: usize, np: usize, seed: u64) -> SparsePencil {
        let mut s = seed;
        let a = Mat::from_fn(n, n, |i, j| {
            let v = rand(&mut s);
            if i == j {
                -1.0 + 2.0 * v
            } else if (i + 2 * j) % 3 == 0 {
                4.0 * v
            } else {
                0.0
            }
        });
        let b = Mat::from_fn(
            n,
            n,
            |i, j| if (i + j) % 4 == 0 { rand(&mut s) } else { 0.0 },
        );
        let m = &b * b.transpose() + Mat::<f64>::identity(n, n);
        let g = Mat::from_fn(n, np, |i, j| {
            if (i + j) % 2 == 0 {
                rand(&mut s) + 0.1
            } else {
                0.0
            }
        });
        SparsePencil {
            a: Csc::from_dense(a.as_ref()),
            m: Csc::from_dense(m.as_ref()),
            g: (np > 0).then(|| Csc::from_dense(g.as_ref())),
        }
    }

    /// A proof on the storage a dropped one left gives what a proof on
    /// fresh storage gives, to the last bit: the inertia and the solves.
    #[test]
    fn a_proof_on_spare_storage_is_a_fresh_one() {
        for (n, np, seed) in [(14, 4, 1), (16, 0, 3)] {
            let p = pencil(n, np, seed);
            let fresh = EigenCount::new(&p).unwrap();
            let mut reused = EigenCount::new(&p).unwrap();
            reused.keeps_spare = |_| true;
            let b = Mat::from_fn(n, 2, |i, j| c64::new(i as f64 - 3.0, j as f64));
            for (mu, tau) in [(0.3, 50.0), (1.0, -50.0), (6.0, 80.0), (0.0, 0.1)] {
                let (f, r) = (fresh.factor(mu, tau), reused.factor(mu, tau));
                assert_eq!(f.is_some(), r.is_some(), "n {n} mu {mu} tau {tau}");
                let (Some(f), Some(r)) = (f, r) else { continue };
                assert_eq!(f.proved, r.proved, "n {n} mu {mu} tau {tau}");
                assert!(f.l == r.l, "n {n} mu {mu} tau {tau}: factors differ");
                assert!(f.solve(b.as_ref()) == r.solve(b.as_ref()));
                drop(r);
                assert!(reused.lock_spare().is_some(), "no spare kept");
                assert!(fresh.lock_spare().is_none(), "a spare kept without room");
            }
        }
    }

    /// `count` proves a bound just above the dense top `beta` and, an
    /// eigenvalue lying above them, none just below it or farther down.
    fn assert_top_proved(count: &EigenCount, mu: f64, beta: f64, n: usize) {
        let d = 1e-5 * (1.0 + beta.abs());
        assert!(
            count.none_above(mu, beta + d),
            "n {n} mu {mu}: beta {beta} + {d} not proved"
        );
        assert!(
            !count.none_above(mu, beta - 1e-3 * (1.0 + beta.abs())),
            "n {n} mu {mu}: proved below the top {beta}"
        );
        assert!(!count.none_above(mu, beta - 1.0), "n {n} mu {mu}");
    }

    #[test]
    fn counts_prove_the_dense_top_eigenvalue_and_no_less() {
        for (n, np, seed) in [(14, 4, 1), (20, 6, 7), (16, 0, 3)] {
            let p = pencil(n, np, seed);
            let count = EigenCount::new(&p).unwrap();
            for mu in [0.0, 0.3, 1.0, 6.0] {
                assert_top_proved(&count, mu, dense_beta(&p, mu), n);
            }
        }
    }

    /// A closed loop's gain term `V U^T`, counted by the bordered inertia
    /// ([`EigenCount::with_low_rank`]): proofs hold just above the dense
    /// top of the pencil `(A - V U^T, M)` and fail just below it, and the
    /// Woodbury solve is the closed loop's `Q'^-1`. The gains move the tops
    /// far more than the margins, so a wrong sign of the term, `V` and `U`
    /// swapped or a wrong `C` fails.
    #[test]
    fn a_gain_term_is_counted_by_the_bordered_inertia() {
        let mut moved = 0.0f64;
        for (n, np, seed, r) in [(14, 4, 1, 2), (20, 6, 7, 3), (16, 0, 3, 1)] {
            let p = pencil(n, np, seed);
            let mut s = seed + 100;
            let v = Mat::from_fn(n, r, |_, _| 3.0 * rand(&mut s));
            let u = Mat::from_fn(n, r, |_, _| 3.0 * rand(&mut s));
            let ad = p.a.to_dense() - &v * u.transpose();
            let closed = SparsePencil {
                a: Csc::from_dense(ad.as_ref()),
                m: p.m.clone(),
                g: p.g.clone(),
            };
            let count = EigenCount::new(&p)
                .unwrap()
                .with_low_rank(v.as_ref(), u.as_ref())
                .unwrap();
            let exact = EigenCount::new(&closed).unwrap();
            let b = Mat::from_fn(n, 2, |i, j| c64::new(i as f64 - 3.0, 1.0 + j as f64));
            for mu in [0.0, 0.3, 1.0, 6.0] {
                let beta = dense_beta(&closed, mu);
                moved = moved.max((beta - dense_beta(&p, mu)).abs() / (1.0 + beta.abs()));
                assert_top_proved(&count, mu, beta, n);
                // the Woodbury solve against the factor of the closed
                // loop's own sparse matrix (their penalties differ, `γ` from
                // each matrix's largest entry, so they agree to about 1 / γ)
                let tau = beta + 2.0 * (1.0 + beta.abs());
                let (f, g) = (
                    count.factor(mu, tau).unwrap(),
                    exact.factor(mu, tau).unwrap(),
                );
                assert!(f.proved && g.proved, "n {n} mu {mu}");
                let (x, y) = (f.solve(b.as_ref()), g.solve(b.as_ref()));
                let err = (&x - &y).norm_l2() / y.norm_l2();
                assert!(err < 1e-6, "n {n} mu {mu}: Woodbury solve off by {err}");
            }
        }
        assert!(moved > 0.1, "the gains hardly move the tops ({moved})");
    }

    /// The estimate of `β(μ)` from a proof's factorization
    /// ([`crate::analysis::region::top_from_factor`]): from a bound far
    /// above the dense top it lands at the top (the next proof holds there,
    /// and the one just below it fails), which a wrong inner product, a
    /// solve without `M` or `τ + 1 / ν` for `τ - 1 / ν` would miss.
    #[test]
    fn the_factor_of_a_proof_estimates_the_top() {
        use std::sync::atomic::AtomicBool;
        let never = AtomicBool::new(false);
        for (n, np, seed) in [(14, 4, 1), (20, 6, 7), (16, 0, 3)] {
            let p = pencil(n, np, seed);
            let count = EigenCount::new(&p).unwrap();
            let md = p.m.to_dense();
            let mul_m = |x: MatRef<'_, c64>| -> Mat<c64> {
                Mat::from_fn(n, x.ncols(), |i, j| {
                    (0..n).map(|k| x[(k, j)] * md[(i, k)]).sum::<c64>()
                })
            };
            for mu in [0.3, 1.0, 6.0] {
                let beta = dense_beta(&p, mu);
                let tau = beta + 2.0 * (1.0 + beta.abs());
                let f = count.factor(mu, tau).unwrap();
                assert!(f.proved, "n {n} mu {mu}");
                let est = crate::analysis::region::top_from_factor(&f, tau, &mul_m, mu, &never)
                    .unwrap()
                    .top;
                let d = 1e-6 * (1.0 + beta.abs());
                assert!(
                    est >= beta - d && est <= beta + 0.01 * (tau - beta),
                    "n {n} mu {mu}: estimate {est} against the dense top {beta} (bound {tau})"
                );
                assert!(count.none_above(mu, est.max(beta) + d), "n {n} mu {mu}");
            }
        }
    }
}
