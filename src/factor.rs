//! Sparse LU factorizations of shifted matrices `base + q * mass`, real or
//! complex, with the symbolic analysis done once per pattern, and a cache of
//! numeric factorizations kept within a memory budget.

use crate::error::{Error, Result};
use crate::sparse::Csc;
use faer::c64;
use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::{Conj, MatMut};
use std::collections::HashMap;

/// Scalars of the factorizations: `f64` for real shifts, `c64` for complex ones.
pub trait Scalar:
    faer::traits::ComplexField
    + Copy
    + Send
    + Sync
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Neg<Output = Self>
    + std::ops::AddAssign
    + 'static
{
    fn from_f64(x: f64) -> Self;
    /// Size in bytes of one value.
    const BYTES: usize;
    fn is_finite_val(self) -> bool;
}
impl Scalar for f64 {
    fn from_f64(x: f64) -> Self {
        x
    }
    const BYTES: usize = 8;
    fn is_finite_val(self) -> bool {
        self.is_finite()
    }
}
impl Scalar for c64 {
    fn from_f64(x: f64) -> Self {
        c64::new(x, 0.0)
    }
    const BYTES: usize = 16;
    fn is_finite_val(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }
}

/// Whether every entry of `y` is finite.
pub fn all_finite<T: Scalar>(y: &faer::Mat<T>) -> bool {
    y.col_iter().all(|c| c.iter().all(|v| v.is_finite_val()))
}

/// The pattern of `base + q * mass` (union of both patterns), its two value
/// arrays on that pattern, and the symbolic LU, computed once.
pub struct ShiftedPattern {
    /// Name used in error messages ("Navier-Stokes saddle point", ...).
    pub name: String,
    pat: Csc,
    base: Vec<f64>,
    mass: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    /// Largest factor size measured so far, real and complex (bytes).
    measured: std::cell::Cell<[usize; 2]>,
}

impl ShiftedPattern {
    /// `base` and `mass` are given as blocks (row offset, col offset, matrix) of an `n x n` matrix.
    pub fn new(
        name: &str,
        n: usize,
        base: &[(usize, usize, &Csc)],
        mass: &[(usize, usize, &Csc)],
    ) -> Result<Self> {
        let (mut rr, mut cc, mut vb, mut vm) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (blocks, is_mass) in [(base, false), (mass, true)] {
            for &(r0, c0, b) in blocks {
                for j in 0..b.ncols {
                    let (ri, vi) = b.col(j);
                    for (&i, &x) in ri.iter().zip(vi) {
                        rr.push(r0 + i);
                        cc.push(c0 + j);
                        vb.push(if is_mass { 0.0 } else { x });
                        vm.push(if is_mass { x } else { 0.0 });
                    }
                }
            }
        }
        let pb = Csc::from_triplets(n, n, &rr, &cc, &vb);
        let pm = Csc::from_triplets(n, n, &rr, &cc, &vm);
        debug_assert_eq!(pb.rowidx, pm.rowidx);
        let symbolic = SymbolicLu::try_new(pb.symbolic())
            .map_err(|e| Error::Numerical(format!("{name}: symbolic LU failed: {e:?}")))?;
        Ok(ShiftedPattern {
            name: name.into(),
            base: pb.vals.clone(),
            mass: pm.vals,
            pat: pb,
            symbolic,
            measured: Default::default(),
        })
    }

    pub fn n(&self) -> usize {
        self.pat.nrows
    }

    pub fn nnz(&self) -> usize {
        self.pat.nnz()
    }

    /// Numeric LU of `base + q * mass`.
    pub fn factor<T: Scalar>(&self, q: T) -> Result<SparseLu<T>> {
        let vals: Vec<T> = self
            .base
            .iter()
            .zip(&self.mass)
            .map(|(&b, &m)| T::from_f64(b) + q * T::from_f64(m))
            .collect();
        let before = crate::report::rss_bytes().unwrap_or(0);
        let lu = Lu::try_new_with_symbolic(self.symbolic.clone(), self.pat.faer_view(&vals))
            .map_err(|e| {
                Error::Numerical(format!(
                    "{}: LU factorization failed (singular matrix?): {e:?}",
                    self.name
                ))
            })?;
        let after = crate::report::rss_bytes().unwrap_or(0);
        // RSS growth measures the factor's size while the allocator has nothing
        // to reuse (the first factorization of a pattern); later ones, which the
        // allocator may place in freed memory, take the largest size seen, since
        // every shift of a pattern has about the same fill.
        let k = usize::from(T::BYTES == 16);
        let mut seen = self.measured.get();
        seen[k] = seen[k]
            .max(after.saturating_sub(before) as usize)
            .max(self.nnz() * (T::BYTES + 8) * 2);
        self.measured.set(seen);
        let bytes = seen[k];
        Ok(SparseLu {
            lu,
            n: self.n(),
            bytes,
        })
    }
}

/// A numeric sparse LU factorization.
pub struct SparseLu<T: Scalar> {
    lu: Lu<usize, T>,
    n: usize,
    /// Estimated memory held by the factorization.
    pub bytes: usize,
}

impl<T: Scalar> SparseLu<T> {
    /// Solve `F x = b` (`transpose = false`) or `F^T x = b` in place
    /// (plain transpose, no conjugation).
    pub fn solve_in_place(&self, transpose: bool, rhs: MatMut<'_, T>) {
        debug_assert_eq!(rhs.nrows(), self.n);
        if transpose {
            self.lu.solve_transpose_in_place_with_conj(Conj::No, rhs);
        } else {
            self.lu.solve_in_place_with_conj(Conj::No, rhs);
        }
    }
}

/// A cache of factorizations keyed by shift, evicting the least recently used
/// entries once the sum of their sizes exceeds the budget.
pub struct FactorCache<F> {
    budget: usize,
    entries: HashMap<(u64, u64), (F, usize, u64)>,
    clock: u64,
    /// Bytes currently held.
    pub held: usize,
    /// Largest number of bytes held at once.
    pub peak: usize,
    /// Factorizations evicted for the budget.
    pub evictions: usize,
}

impl<F> FactorCache<F> {
    pub fn new(budget: usize) -> Self {
        FactorCache {
            budget,
            entries: HashMap::new(),
            clock: 0,
            held: 0,
            peak: 0,
            evictions: 0,
        }
    }

    /// Key of a shift; `q` and its conjugate share one factorization.
    pub fn key(q: c64) -> (u64, u64) {
        (q.re.to_bits(), q.im.abs().to_bits())
    }

    pub fn get(&mut self, key: (u64, u64)) -> Option<&F> {
        self.clock += 1;
        let c = self.clock;
        self.entries.get_mut(&key).map(|e| {
            e.2 = c;
            &e.0
        })
    }

    pub fn contains(&self, key: (u64, u64)) -> bool {
        self.entries.contains_key(&key)
    }

    /// Insert, evicting old entries while over budget (the new entry always stays).
    pub fn insert(&mut self, key: (u64, u64), f: F, bytes: usize) {
        while self.held + bytes > self.budget && !self.entries.is_empty() {
            let oldest = *self
                .entries
                .iter()
                .min_by_key(|(_, e)| e.2)
                .map(|(k, _)| k)
                .unwrap();
            if let Some((_, b, _)) = self.entries.remove(&oldest) {
                self.held -= b;
                self.evictions += 1;
            }
        }
        self.clock += 1;
        self.held += bytes;
        self.peak = self.peak.max(self.held);
        self.entries.insert(key, (f, bytes, self.clock));
    }

    pub fn clear(&mut self) {
        self.entries.clear();
        self.held = 0;
    }
}
