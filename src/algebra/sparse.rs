//! Sparse algebra helpers: a compressed-sparse-column matrix with sorted,
//! duplicate-free columns, the products the solver needs, and zero-copy views
//! for faer's sparse factorizations.

use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Compressed sparse column matrix. Invariants: `colptr.len() == ncols + 1`,
/// row indices strictly increasing inside each column, all `< nrows`.
#[derive(Clone, Debug, PartialEq)]
pub struct Csc {
    pub nrows: usize,
    pub ncols: usize,
    pub colptr: Vec<usize>,
    pub rowidx: Vec<usize>,
    pub vals: Vec<f64>,
}

impl Csc {
    /// The empty `nrows x ncols` matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Csc {
            nrows,
            ncols,
            colptr: vec![0; ncols + 1],
            rowidx: Vec::new(),
            vals: Vec::new(),
        }
    }

    /// Identity of order `n`.
    pub fn identity(n: usize) -> Self {
        Csc {
            nrows: n,
            ncols: n,
            colptr: (0..=n).collect(),
            rowidx: (0..n).collect(),
            vals: vec![1.0; n],
        }
    }

    /// Build from triplets (0-based); duplicate entries are **summed**.
    /// The caller guarantees the indices are in range.
    pub fn from_triplets(
        nrows: usize,
        ncols: usize,
        rows: &[usize],
        cols: &[usize],
        vals: &[f64],
    ) -> Self {
        debug_assert!(rows.len() == cols.len() && cols.len() == vals.len());
        let nnz = vals.len();
        // counting sort by column
        let mut count = vec![0usize; ncols + 1];
        for &c in cols {
            count[c + 1] += 1;
        }
        for j in 0..ncols {
            count[j + 1] += count[j];
        }
        let mut next = count.clone();
        let mut r = vec![0usize; nnz];
        let mut v = vec![0f64; nnz];
        for k in 0..nnz {
            let c = cols[k];
            let p = next[c];
            r[p] = rows[k];
            v[p] = vals[k];
            next[c] += 1;
        }
        // sort each column by row and sum duplicates, compacting in place
        let mut colptr = vec![0usize; ncols + 1];
        let mut out = 0usize;
        let mut perm: Vec<usize> = Vec::new();
        for j in 0..ncols {
            let (s, e) = (count[j], count[j + 1]);
            let start_out = out;
            let sorted = r[s..e].windows(2).all(|w| w[0] < w[1]);
            if sorted {
                for p in s..e {
                    r[out] = r[p];
                    v[out] = v[p];
                    out += 1;
                }
            } else {
                perm.clear();
                perm.extend(s..e);
                perm.sort_by_key(|&p| r[p]);
                let rr: Vec<usize> = perm.iter().map(|&p| r[p]).collect();
                let vv: Vec<f64> = perm.iter().map(|&p| v[p]).collect();
                for (i, (&ri, &vi)) in rr.iter().zip(vv.iter()).enumerate() {
                    if i > 0 && out > start_out && r[out - 1] == ri {
                        v[out - 1] += vi;
                    } else {
                        r[out] = ri;
                        v[out] = vi;
                        out += 1;
                    }
                }
            }
            colptr[j + 1] = out;
        }
        r.truncate(out);
        v.truncate(out);
        Csc {
            nrows,
            ncols,
            colptr,
            rowidx: r,
            vals: v,
        }
    }

    /// Dense matrix to sparse, dropping exact zeros.
    pub fn from_dense(a: MatRef<'_, f64>) -> Self {
        let (mut rr, mut cc, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                let x = a[(i, j)];
                if x != 0.0 {
                    rr.push(i);
                    cc.push(j);
                    vv.push(x);
                }
            }
        }
        Csc::from_triplets(a.nrows(), a.ncols(), &rr, &cc, &vv)
    }

    pub fn nnz(&self) -> usize {
        self.vals.len()
    }

    /// Column `j` as (row indices, values).
    #[inline]
    pub fn col(&self, j: usize) -> (&[usize], &[f64]) {
        let (s, e) = (self.colptr[j], self.colptr[j + 1]);
        (&self.rowidx[s..e], &self.vals[s..e])
    }

    pub fn transpose(&self) -> Csc {
        let mut count = vec![0usize; self.nrows + 1];
        for &i in &self.rowidx {
            count[i + 1] += 1;
        }
        for i in 0..self.nrows {
            count[i + 1] += count[i];
        }
        let mut next = count.clone();
        let mut r = vec![0usize; self.nnz()];
        let mut v = vec![0f64; self.nnz()];
        for j in 0..self.ncols {
            let (ri, vi) = self.col(j);
            for (&i, &x) in ri.iter().zip(vi) {
                let p = next[i];
                r[p] = j;
                v[p] = x;
                next[i] += 1;
            }
        }
        Csc {
            nrows: self.ncols,
            ncols: self.nrows,
            colptr: count,
            rowidx: r,
            vals: v,
        }
    }

    /// Entry (i, j), zero when not stored.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (ri, vi) = self.col(j);
        match ri.binary_search(&i) {
            Ok(p) => vi[p],
            Err(_) => 0.0,
        }
    }

    pub fn diag(&self) -> Vec<f64> {
        (0..self.nrows.min(self.ncols))
            .map(|j| self.get(j, j))
            .collect()
    }

    /// `sqrt(||A||_1 ||A||_inf) >= ||A||_2`.
    pub fn norm2_bound(&self) -> f64 {
        let mut rows = vec![0.0f64; self.nrows];
        let mut col_max = 0.0f64;
        for j in 0..self.ncols {
            let (ri, v) = self.col(j);
            let mut c = 0.0;
            for (&i, &x) in ri.iter().zip(v) {
                c += x.abs();
                rows[i] += x.abs();
            }
            col_max = col_max.max(c);
        }
        (col_max * rows.iter().fold(0.0f64, |a, &b| a.max(b))).sqrt()
    }

    pub fn max_abs(&self) -> f64 {
        self.vals.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    /// Largest |a_ij - a_ji| over the matrix (square matrices only).
    pub fn asymmetry(&self) -> f64 {
        let t = self.transpose();
        let d = self.add_scaled(1.0, &t, -1.0);
        d.max_abs()
    }

    /// `alpha * self`.
    pub fn scaled(&self, alpha: f64) -> Csc {
        let mut c = self.clone();
        c.vals.iter_mut().for_each(|v| *v *= alpha);
        c
    }

    /// `alpha * self + beta * other` (same shape).
    pub fn add_scaled(&self, alpha: f64, other: &Csc, beta: f64) -> Csc {
        assert_eq!((self.nrows, self.ncols), (other.nrows, other.ncols));
        let mut colptr = Vec::with_capacity(self.ncols + 1);
        colptr.push(0);
        let mut r = Vec::with_capacity(self.nnz() + other.nnz());
        let mut v = Vec::with_capacity(self.nnz() + other.nnz());
        for j in 0..self.ncols {
            let (ra, va) = self.col(j);
            let (rb, vb) = other.col(j);
            let (mut a, mut b) = (0, 0);
            while a < ra.len() || b < rb.len() {
                if b == rb.len() || (a < ra.len() && ra[a] < rb[b]) {
                    r.push(ra[a]);
                    v.push(alpha * va[a]);
                    a += 1;
                } else if a == ra.len() || rb[b] < ra[a] {
                    r.push(rb[b]);
                    v.push(beta * vb[b]);
                    b += 1;
                } else {
                    r.push(ra[a]);
                    v.push(alpha * va[a] + beta * vb[b]);
                    a += 1;
                    b += 1;
                }
            }
            colptr.push(r.len());
        }
        Csc {
            nrows: self.nrows,
            ncols: self.ncols,
            colptr,
            rowidx: r,
            vals: v,
        }
    }

    /// Place blocks into a larger matrix: `blocks` are (row offset, col offset, matrix).
    pub fn from_blocks(nrows: usize, ncols: usize, blocks: &[(usize, usize, &Csc)]) -> Csc {
        let (rr, cc, vv) = block_triplets(blocks);
        Csc::from_triplets(nrows, ncols, &rr, &cc, &vv)
    }

    /// `y += alpha * op(self) * x` for dense column blocks; `op` is the
    /// transpose when `trans` is set. By faer's sparse-dense products (2-3
    /// times as fast as a plain loop over the columns, see
    /// `examples/spmv_check.rs`).
    pub fn mul_acc(&self, trans: bool, alpha: f64, x: MatRef<'_, f64>, y: MatMut<'_, f64>) {
        use faer::sparse::linalg::matmul::{dense_sparse_matmul, sparse_dense_matmul};
        let a = self.faer_view(&self.vals);
        if trans {
            assert_eq!((x.nrows(), y.nrows()), (self.nrows, self.ncols));
            // y^T += alpha x^T A
            dense_sparse_matmul(
                y.transpose_mut(),
                Accum::Add,
                x.transpose(),
                a,
                alpha,
                Par::Seq,
            );
        } else {
            assert_eq!((x.nrows(), y.nrows()), (self.ncols, self.nrows));
            sparse_dense_matmul(y, Accum::Add, a, x, alpha, Par::Seq);
        }
    }

    /// `op(self) * x` as a new dense matrix.
    pub fn mul(&self, trans: bool, x: MatRef<'_, f64>) -> Mat<f64> {
        let rows = if trans { self.ncols } else { self.nrows };
        let mut y = Mat::zeros(rows, x.ncols());
        self.mul_acc(trans, 1.0, x, y.as_mut());
        y
    }

    /// Dense copy (for small matrices and tests).
    pub fn to_dense(&self) -> Mat<f64> {
        let mut a = Mat::zeros(self.nrows, self.ncols);
        for j in 0..self.ncols {
            let (ri, vi) = self.col(j);
            for (&i, &x) in ri.iter().zip(vi) {
                a[(i, j)] = x;
            }
        }
        a
    }

    /// Zero-copy faer view of the pattern.
    pub fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        // SAFETY: the invariants of `Csc` are exactly faer's (sorted, in-range, no duplicates).
        unsafe {
            SymbolicSparseColMatRef::new_unchecked(
                self.nrows,
                self.ncols,
                &self.colptr,
                None,
                &self.rowidx,
            )
        }
    }

    /// Zero-copy faer view with the given values (same length as the pattern).
    pub fn faer_view<'a, T>(&'a self, vals: &'a [T]) -> SparseColMatRef<'a, usize, T> {
        assert_eq!(vals.len(), self.nnz());
        SparseColMatRef::new(self.symbolic(), vals)
    }

    /// Columns whose entries are all zero (or that store nothing).
    pub fn zero_columns(&self) -> Vec<usize> {
        (0..self.ncols)
            .filter(|&j| self.col(j).1.iter().all(|&x| x == 0.0))
            .collect()
    }
}

/// Frobenius norm of a dense matrix.
pub fn fro(a: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * a[(i, j)];
        }
    }
    s.sqrt()
}

/// Largest singular value of a tall dense matrix `w`, as the square root of
/// the largest eigenvalue of the small Gram matrix `w^T w`.
pub fn norm2(w: MatRef<'_, f64>) -> f64 {
    if w.ncols() == 0 || w.nrows() == 0 {
        return 0.0;
    }
    let g = w.transpose() * w;
    let ev = g
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .unwrap_or_default();
    ev.into_iter().fold(0.0f64, f64::max).max(0.0).sqrt()
}

/// Horizontal concatenation `[a, b]` of dense blocks with equal row counts.
pub fn hcat(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    assert_eq!(a.nrows(), b.nrows());
    let mut c = Mat::zeros(a.nrows(), a.ncols() + b.ncols());
    c.as_mut().subcols_mut(0, a.ncols()).copy_from(a);
    c.as_mut().subcols_mut(a.ncols(), b.ncols()).copy_from(b);
    c
}

/// Horizontal concatenation of several blocks of equal height.
pub fn hcat_all<'a>(blocks: impl Iterator<Item = MatRef<'a, f64>> + Clone) -> Mat<f64> {
    let n = blocks.clone().next().map_or(0, |b| b.nrows());
    let k: usize = blocks.clone().map(|b| b.ncols()).sum();
    let mut c = Mat::zeros(n, k);
    let mut at = 0;
    for b in blocks {
        assert_eq!(b.nrows(), n);
        c.as_mut().subcols_mut(at, b.ncols()).copy_from(b);
        at += b.ncols();
    }
    c
}

/// Vertical concatenation `[a; b]`.
pub fn vcat(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    assert_eq!(a.ncols(), b.ncols());
    let mut c = Mat::zeros(a.nrows() + b.nrows(), a.ncols());
    c.as_mut().subrows_mut(0, a.nrows()).copy_from(a);
    c.as_mut().subrows_mut(a.nrows(), b.nrows()).copy_from(b);
    c
}

/// The entries of `blocks` (row offset, col offset, matrix) as triplets
/// (rows, columns, values) of the larger matrix they are placed in.
pub fn block_triplets(blocks: &[(usize, usize, &Csc)]) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let total: usize = blocks.iter().map(|b| b.2.nnz()).sum();
    let (mut rr, mut cc, mut vv) = (
        Vec::with_capacity(total),
        Vec::with_capacity(total),
        Vec::with_capacity(total),
    );
    for &(r0, c0, b) in blocks {
        for j in 0..b.ncols {
            let (ri, vi) = b.col(j);
            for (&i, &x) in ri.iter().zip(vi) {
                rr.push(r0 + i);
                cc.push(c0 + j);
                vv.push(x);
            }
        }
    }
    (rr, cc, vv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triplets_sum_duplicates_and_sort() {
        let a = Csc::from_triplets(3, 2, &[2, 0, 2, 1], &[0, 0, 0, 1], &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(a.colptr, vec![0, 2, 3]);
        assert_eq!(a.rowidx, vec![0, 2, 1]);
        assert_eq!(a.vals, vec![2.0, 4.0, 4.0]);
        let t = a.transpose();
        assert_eq!(t.get(0, 2), 4.0);
        assert_eq!(t.get(1, 1), 4.0);
        let d = a.to_dense();
        let x = Mat::from_fn(2, 1, |i, _| (i + 1) as f64);
        let y = a.mul(false, x.as_ref());
        let yd = &d * &x;
        for i in 0..3 {
            assert_eq!(y[(i, 0)], yd[(i, 0)]);
        }
    }
}
