//! Fill-reducing column orderings for the sparse LU of the shifted saddle
//! points.
//!
//! faer's supernodal LU (like SuperLU) takes its static structure from the
//! Cholesky factor of `A^T A` (column elimination tree), and its default
//! ordering is COLAMD, an approximate minimum degree ordering of `A^T A`
//! computed without forming it. For the Taylor-Hood saddle points here an
//! AMD ordering of the explicitly formed pattern of `A^T A` is better:
//! measured with `cargo run --release --example lu_ordering -- BUNDLE [MODE]`
//! on the reactor's `[[Az^T + q Mz, G], [G^T, 0]]` (real shift), numeric
//! factorization 0.42 s against 0.62 s and half the factor memory (151 against
//! 295 MiB) at n = 39 056, 2.6 s against 3.5 s and 1.18 against 1.71 GiB at
//! n = 140 282. An AMD ordering of the symmetric pattern `A + A^T` is much
//! worse with this LU (5x the time, 3x the memory), since the structure
//! follows `A^T A`; it is the right ordering for an LU whose structure
//! follows the symmetric pattern, the multifrontal one
//! ([`crate::algebra::multifrontal`]), which `solve` uses first (32 MiB and
//! 0.05 s at n = 39 056); these orderings serve its fallback, the general LU.

use crate::algebra::sparse::Csc;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::amd;

/// Column pattern of `A^T A` (values 1): columns `j` and `k` are coupled
/// when some row of `A` holds both.
pub fn ata_pattern(a: &Csc) -> Csc {
    let at = a.transpose(); // column r of at = row r of a
    let n = a.ncols;
    let mut colptr = vec![0usize; n + 1];
    let mut rowidx: Vec<usize> = Vec::new();
    // columns of A^T A, one at a time, with a marker array
    let mut mark = vec![usize::MAX; n];
    for j in 0..n {
        let start = rowidx.len();
        let (rows, _) = a.col(j);
        for &r in rows {
            let (cols, _) = at.col(r);
            for &k in cols {
                if mark[k] != j {
                    mark[k] = j;
                    rowidx.push(k);
                }
            }
        }
        rowidx[start..].sort_unstable();
        colptr[j + 1] = rowidx.len();
    }
    let vals = vec![1.0; rowidx.len()];
    Csc {
        nrows: n,
        ncols: n,
        colptr,
        rowidx,
        vals,
    }
}

/// AMD ordering of the pattern of `A^T A`: `(fwd, inv)` with column `fwd[i]`
/// of `A` eliminated `i`-th.
pub fn amd_ata(a: &Csc) -> (Vec<usize>, Vec<usize>) {
    amd_sym(&ata_pattern(a))
}

/// AMD ordering of the symmetric pattern `A + A^T` (for comparison: worse
/// with faer's supernodal LU, see the module docs).
pub fn amd_sym(ata: &Csc) -> (Vec<usize>, Vec<usize>) {
    let n = ata.nrows;
    let (mut fwd, mut inv) = (vec![0usize; n], vec![0usize; n]);
    let mut mem = MemBuffer::new(amd::order_maybe_unsorted_scratch::<usize>(n, ata.nnz()));
    amd::order_maybe_unsorted(
        &mut fwd,
        &mut inv,
        ata.symbolic(),
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .expect("AMD ordering of a valid pattern");
    (fwd, inv)
}

/// Nested dissection of a symmetric pattern (either triangle or both; the
/// diagonal is ignored) by METIS's `METIS_NodeND` (multilevel node
/// bisection, minimum degree on the small parts), `(fwd, inv)` with `fwd[i]`
/// eliminated `i`-th. `None` where METIS refuses the graph (then AMD serves).
#[cfg(feature = "metis")]
pub fn nd_sym(pattern: &Csc) -> Option<(Vec<usize>, Vec<usize>)> {
    use metis_sys::idx_t;
    let n = pattern.nrows;
    if n == 0 || n > idx_t::MAX as usize {
        return None;
    }
    // the adjacency lists of the full symmetric graph, no self loops
    let mut adj: Vec<Vec<idx_t>> = vec![Vec::new(); n];
    for j in 0..n {
        for &i in pattern.col(j).0 {
            if i != j {
                adj[i].push(j as idx_t);
                adj[j].push(i as idx_t);
            }
        }
    }
    let mut xadj: Vec<idx_t> = Vec::with_capacity(n + 1);
    let mut adjncy: Vec<idx_t> = Vec::new();
    xadj.push(0);
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
        adjncy.extend_from_slice(a);
        if adjncy.len() > idx_t::MAX as usize {
            return None;
        }
        xadj.push(adjncy.len() as idx_t);
    }
    drop(adj);
    let mut nv = n as idx_t;
    let mut options = vec![0 as idx_t; metis_sys::METIS_NOPTIONS as usize];
    let (mut perm, mut iperm) = (vec![0 as idx_t; n], vec![0 as idx_t; n]);
    // METIS's random numbers live in a global state of its C library: one
    // call at a time, each from the same seed, so that an ordering (and the
    // choice between AMD and METIS) is the same in every run and thread
    static METIS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = METIS.lock().unwrap_or_else(|e| e.into_inner());
    // SAFETY: every pointer is to a live buffer of the length METIS reads
    // (nvtxs + 1 offsets, xadj[n] neighbours, NOPTIONS options, n entries of
    // perm and iperm); vwgt is null (unit weights), which METIS accepts.
    let status = unsafe {
        metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
        options[metis_sys::moptions_et_METIS_OPTION_SEED as usize] = 20_261_220;
        metis_sys::METIS_NodeND(
            &mut nv,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            std::ptr::null_mut(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return None;
    }
    // METIS: row i of the permuted matrix is row perm[i] of the original
    // (our fwd), and iperm is its inverse (our inv)
    let fwd: Vec<usize> = perm.iter().map(|&p| p as usize).collect();
    let inv: Vec<usize> = iperm.iter().map(|&p| p as usize).collect();
    if fwd.iter().any(|&f| f >= n) || (0..n).any(|k| inv.get(fwd[k]) != Some(&k)) {
        return None;
    }
    Some((fwd, inv))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ata_pattern_matches_the_product() {
        // a small unsymmetric pattern, compared with the dense product
        let (rr, cc): (Vec<usize>, Vec<usize>) = [
            (0, 0),
            (1, 0),
            (1, 1),
            (2, 2),
            (0, 3),
            (3, 3),
            (2, 4),
            (4, 4),
            (4, 1),
        ]
        .into_iter()
        .unzip();
        let vals = vec![1.0; rr.len()];
        let a = Csc::from_triplets(5, 5, &rr, &cc, &vals);
        let p = ata_pattern(&a);
        for j in 0..5 {
            for k in 0..5 {
                let dense = (0..5).any(|r| {
                    rr.iter().zip(&cc).any(|(&i, &c)| i == r && c == j)
                        && rr.iter().zip(&cc).any(|(&i, &c)| i == r && c == k)
                });
                let (rows, _) = p.col(j);
                assert_eq!(rows.contains(&k), dense, "({k}, {j})");
            }
        }
        let (fwd, inv) = amd_ata(&a);
        for i in 0..5 {
            assert_eq!(inv[fwd[i]], i);
        }
    }

    #[cfg(feature = "metis")]
    #[test]
    fn nested_dissection_is_a_permutation() {
        // the 5-point Laplacian's pattern on a 31 x 31 grid
        let m = 31;
        let id = |i: usize, j: usize| i * m + j;
        let (mut rr, mut cc) = (Vec::new(), Vec::new());
        for i in 0..m {
            for j in 0..m {
                rr.push(id(i, j));
                cc.push(id(i, j));
                if i + 1 < m {
                    rr.push(id(i, j));
                    cc.push(id(i + 1, j));
                }
                if j + 1 < m {
                    rr.push(id(i, j));
                    cc.push(id(i, j + 1));
                }
            }
        }
        let ones = vec![1.0; rr.len()];
        let a = Csc::from_triplets(m * m, m * m, &rr, &cc, &ones);
        let (fwd, inv) = nd_sym(&a).unwrap();
        let mut seen = vec![false; m * m];
        for (k, &v) in fwd.iter().enumerate() {
            assert!(!seen[v]);
            seen[v] = true;
            assert_eq!(inv[v], k);
        }
    }
}
