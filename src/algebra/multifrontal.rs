//! A multifrontal LU on the symmetric pattern `A + A^T`, with pivoting inside
//! each front: the "symmetric strategy" of UMFPACK and MUMPS for matrices
//! whose pattern is (nearly) symmetric, as the shifted saddle points
//! `[[Az^T + q Mz, G], [G^T, 0]]` of the Taylor-Hood discretization are.
//!
//! The structure is that of the Cholesky factor of `P (A + A^T) P^T` with a
//! fill-reducing ordering `P`, AMD or METIS's nested dissection, whichever
//! gives the smaller factor ([`Choice`]; faer's supernodal symbolic
//! Cholesky, with its relaxed supernodes), so `L` and `U^T` share it and the fill is that of a
//! Cholesky factor: on the reactor's saddle point (n = 39 056) about a fifth
//! of the fill of a general LU, whose structure must allow for any row
//! interchange and follows `A^T A`. Each supernode's front is a dense matrix
//! over its columns and the rows of its pattern; its fully summed rows (the
//! supernode's own) are factored with partial pivoting among themselves, so
//! the structure never changes, and the Schur complement goes to the parent
//! front.
//!
//! A factorization goes over two cores when no other one of the pattern runs
//! ([`Symbolic::factor`]): the tree is cut by the fronts' arithmetic
//! (`FactorSplit`) into two sets of whole subtrees, factored side by side,
//! each with its own stack of contribution blocks, and the top above them
//! (the largest fronts, a nested dissection's separators), whose triangular
//! solves and Schur-complement updates then go half on each core. Each
//! front sees the same operations in the same order either way, so the
//! factors are the same to the last bit.
//!
//! A solve goes over two cores ([`Symbolic::solve_in_place`]): many
//! columns half on each; a few (one, most often) along a cut of the
//! supernodal tree (`TreeSplit`) into two sets of whole subtrees, one per
//! core, and the top above them after. A smaller system
//! ([`PARALLEL_COLUMNS_MIN_N`] to [`PARALLEL_SOLVE_MIN_N`] unknowns) splits
//! only its columns, and only while no long computation runs beside
//! ([`crate::machine::beside`]). Each supernode's blocks are read once
//! per group of up to four columns (`GROUP`), held interleaved. On one core the solve follows the same cut, so
//! the result does not depend on the cores it got.
//!
//! Pivoting restricted to a front is not always stable (a zero pressure
//! diagonal whose velocities come later, a tiny pivot): a pivot that is zero,
//! not finite or leaves a multiplier above [`MAX_MULTIPLIER`] fails the
//! factorization, and after it every factorization is checked by the
//! backward error of one solve ([`Numeric::backward_error`]); the caller
//! then factors with a general LU instead (see `factor.rs`).

use crate::algebra::scalar::Scalar;
use crate::algebra::sparse::Csc;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::{Accum, MatMut, MatRef, Par, Side};
use std::any::Any;
use std::sync::{Arc, Mutex};

/// A multiplier `|l_ij|` above this fails the factorization (the growth it
/// allows is beyond what a backward-stable solve tolerates).
pub const MAX_MULTIPLIER: f64 = 1e8;

/// The structure of the factorization of one pattern, computed once.
#[derive(Debug)]
pub struct Symbolic {
    n: usize,
    /// `fwd[i]`: the original index eliminated `i`-th; `inv` its inverse.
    fwd: Vec<usize>,
    inv: Vec<usize>,
    /// Supernode `s` holds the (permuted) columns `begin[s]..begin[s + 1]`.
    begin: Vec<usize>,
    /// Rows of supernode `s` below its diagonal block (permuted, sorted):
    /// `rows[rows_ptr[s]..rows_ptr[s + 1]]`.
    rows_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// Children of each supernode (`children[children_ptr[s]..]`).
    children_ptr: Vec<usize>,
    children: Vec<usize>,
    /// Where each entry of the pattern goes: supernode `s` receives the
    /// entries `assembly[assembly_ptr[s]..assembly_ptr[s + 1]]`, each (index
    /// into the pattern's values, position in the column-major front).
    assembly_ptr: Vec<usize>,
    assembly: Vec<(u32, u32)>,
    /// Offsets of each supernode's `L` block (`f x k`) and `U12` (`k x r`).
    l_ptr: Vec<usize>,
    u_ptr: Vec<usize>,
    max_front: usize,
    max_cols: usize,
    /// The supernodes in a postorder of their tree (the factorization's
    /// order), and the largest size the stack of contribution blocks takes.
    post: Vec<usize>,
    stack_len: usize,
    /// All supernodes in order (a solve without [`TreeSplit`]), and the
    /// split of the tree for solves on two cores.
    all: Vec<usize>,
    split: Option<TreeSplit>,
    /// The split of the tree for factorizations on two cores (by the
    /// fronts' arithmetic, not the factor's size: [`FactorSplit`]).
    factor_split: Option<FactorSplit>,
    /// Solves with these factors under way (one on each core already: the
    /// next does not split).
    solving: std::sync::atomic::AtomicUsize,
    /// Factorizations of this pattern under way (one alone goes over two
    /// cores).
    factoring: std::sync::atomic::AtomicUsize,
    /// Storage of dropped factorizations and workspaces, for the next one.
    pool: Arc<Pool>,
    /// The fill-reducing ordering chosen (`AMD`, `METIS`).
    ordering: &'static str,
}

impl Symbolic {
    /// The structure for the pattern of `a` (its values are not read), with
    /// the smaller-factor ordering of `A + A^T` ([`Choice::Auto`]); with `zero_diagonal` (`[j]`: column `j`
    /// has no diagonal entry to pivot on, a pressure of a saddle point) the
    /// ordering that puts each such unknown after a neighbour, see
    /// `paired_ordering`.
    pub fn new(a: &Csc, zero_diagonal: Option<&[bool]>) -> Result<Symbolic, String> {
        Symbolic::with_choice(a, zero_diagonal, Choice::Auto)
    }

    /// [`Symbolic::new`] with the ordering `choice`.
    pub fn with_choice(
        a: &Csc,
        zero_diagonal: Option<&[bool]>,
        choice: Choice,
    ) -> Result<Symbolic, String> {
        let n = a.nrows;
        if a.ncols != n || n == 0 || zero_diagonal.is_some_and(|z| z.len() != n) {
            return Err(format!(
                "a square, non-empty matrix is needed, not {} x {}",
                a.nrows, a.ncols
            ));
        }
        let st = Structure::of(a, zero_diagonal, choice)?;
        let ns = st.begin.len() - 1;
        let mut sn_of = vec![0usize; n];
        for s in 0..ns {
            sn_of[st.begin[s]..st.begin[s + 1]].fill(s);
        }
        let (parent, children_ptr, children) = st.tree(&sn_of)?;
        let (max_front, max_cols) = st.largest_front();
        if max_front as u64 * max_front as u64 > u32::MAX as u64 || a.nnz() > u32::MAX as usize {
            return Err("fronts too large for this implementation".into());
        }
        let (assembly_ptr, assembly) = st.assembly_map(a, &sn_of)?;
        let post = postorder(&parent, &children_ptr, &children);
        let stack_len = st.stack_len(&post, &children_ptr, &children);
        let (l_ptr, u_ptr) = st.block_offsets();
        let split = TreeSplit::new(&st.begin, &parent, &children_ptr, &children, &l_ptr, &u_ptr);
        let factor_split = FactorSplit::new(&st, &parent, &children_ptr, &children, &post);
        let stack_len = factor_split
            .as_ref()
            .map_or(stack_len, |fs| stack_len.max(fs.stack_len));
        let Structure {
            fwd,
            inv,
            begin,
            rows_ptr,
            rows,
            ordering,
        } = st;
        Ok(Symbolic {
            split,
            factor_split,
            n,
            fwd,
            inv,
            begin,
            rows_ptr,
            rows,
            children_ptr,
            children,
            assembly_ptr,
            assembly,
            l_ptr,
            u_ptr,
            max_front,
            max_cols,
            all: (0..ns).collect(),
            solving: Default::default(),
            factoring: Default::default(),
            post,
            stack_len,
            pool: Arc::new(Pool::default()),
            ordering,
        })
    }

    /// Free the storage kept from earlier factorizations (for a pattern
    /// that will not be factored again).
    pub fn release_spare(&self) {
        self.pool.clear();
    }

    /// The fill-reducing ordering of this structure: `AMD` or `METIS`
    /// (nested dissection).
    pub fn ordering(&self) -> &'static str {
        self.ordering
    }

    fn n_supernodes(&self) -> usize {
        self.begin.len() - 1
    }

    fn rows_of(&self, s: usize) -> &[usize] {
        &self.rows[self.rows_ptr[s]..self.rows_ptr[s + 1]]
    }

    /// Values the factors hold (`L` and `U` blocks).
    pub fn factor_len(&self) -> usize {
        self.l_ptr[self.n_supernodes()] + self.u_ptr[self.n_supernodes()]
    }

    /// Bytes of one numeric factorization with scalars of `bytes` bytes.
    pub fn factor_bytes(&self, bytes: usize) -> usize {
        self.factor_len() * bytes + self.n * std::mem::size_of::<usize>()
    }

    /// Numeric factorization of the matrix with this pattern and the values
    /// `vals` (in the pattern's order). `Err` with the reason when a pivot
    /// fails (see the module docs).
    ///
    /// On two cores (`FactorSplit`) when the machine has them and no other
    /// factorization of this pattern runs (the lanes of a spectrum already
    /// keep both busy).
    pub fn factor<T: Scalar>(&self, vals: &[T]) -> Result<Numeric<T>, String> {
        let running = Running::enter(&self.factoring);
        self.factor_as(vals, running.alone && two_cores())
    }

    /// [`Symbolic::factor`], on two cores when `parallel` and the tree has
    /// a cut worth it.
    fn factor_as<T: Scalar>(&self, vals: &[T], parallel: bool) -> Result<Numeric<T>, String> {
        let ns = self.n_supernodes();
        let zero = T::from_f64(0.0);
        // storage from an earlier factorization of this pattern where there
        // is one (no fresh pages to fault in; every entry is written below)
        let (mut l, mut u) = self
            .pool
            .take::<(Vec<T>, Vec<T>)>()
            .unwrap_or_else(|| (vec![zero; self.l_ptr[ns]], vec![zero; self.u_ptr[ns]]));
        let parallel = parallel && self.factor_split.is_some();
        let mut ws: Vec<Workspace<T>> = (0..if parallel { 3 } else { 1 })
            .map(|_| {
                self.pool
                    .take::<Workspace<T>>()
                    .unwrap_or_else(|| Workspace {
                        front: vec![zero; self.max_front * self.max_front],
                        stack: vec![zero; self.stack_len],
                    })
            })
            .collect();
        let result = match (&self.factor_split, parallel) {
            (Some(split), true) => self.factor_on_two_cores(vals, &mut l, &mut u, &mut ws, split),
            _ => {
                let mut piv = vec![0usize; self.n];
                let out = Out::new(&mut l, &mut u, &mut piv);
                self.factor_nodes(&self.post, vals, &out, &mut ws[0], None, Par::Seq)
                    .map(|_| piv)
            }
        };
        for w in ws {
            let bytes = (w.front.len() + w.stack.len()) * std::mem::size_of::<T>();
            self.pool.put(w, bytes, Pool::WORKSPACES);
        }
        match result {
            Ok(piv) => Ok(Numeric {
                l,
                u,
                piv,
                pool: self.pool.clone(),
            }),
            Err(e) => {
                let bytes = (l.len() + u.len()) * std::mem::size_of::<T>();
                self.pool.put((l, u), bytes, Pool::FACTORS);
                Err(e)
            }
        }
    }

    /// The factorization along the cut `split`: its two sets of subtrees
    /// side by side on two cores, each with its own stack of contribution
    /// blocks, then the top, whose fronts (the largest) use both cores in
    /// their dense kernels. Every front sees the same operations in the same
    /// order as on one core, so the factors are the same.
    fn factor_on_two_cores<T: Scalar>(
        &self,
        vals: &[T],
        l: &mut [T],
        u: &mut [T],
        ws: &mut [Workspace<T>],
        split: &FactorSplit,
    ) -> Result<Vec<usize>, String> {
        let mut piv = vec![0usize; self.n];
        let out = Out::new(l, u, &mut piv);
        let [w0, w1, w2] = ws else {
            unreachable!("three work spaces")
        };
        let (first, second) = std::thread::scope(|scope| {
            let other =
                scope.spawn(|| self.factor_nodes(&split.parts[1], vals, &out, w1, None, Par::Seq));
            let first = self.factor_nodes(&split.parts[0], vals, &out, w0, None, Par::Seq);
            (
                first,
                other
                    .join()
                    .unwrap_or_else(|p| std::panic::resume_unwind(p)),
            )
        });
        let (cb0, cb1) = (first?, second?);
        let below = Below {
            part: &split.part,
            stacks: [&w0.stack, &w1.stack],
            cb_at: [&cb0, &cb1],
        };
        self.factor_nodes(&split.top, vals, &out, w2, Some(&below), Par::rayon(2))?;
        Ok(piv)
    }

    /// Factor the supernodes `order` (a postorder of whole subtrees, or of
    /// the top above such subtrees whose contribution blocks wait in
    /// `below`), their fronts on `ws`, into `out`; the children's
    /// contribution blocks form a stack on `ws.stack`. Returns where each
    /// supernode's contribution block was left on that stack.
    fn factor_nodes<T: Scalar>(
        &self,
        order: &[usize],
        vals: &[T],
        out: &Out<T>,
        ws: &mut Workspace<T>,
        below: Option<&Below<'_, T>>,
        par: Par,
    ) -> Result<Vec<usize>, String> {
        let zero = T::from_f64(0.0);
        let mut pos = vec![0usize; self.n];
        let mut cb_at = vec![0usize; self.n_supernodes()];
        let mut top = 0usize;
        let mut mem = MemBuffer::new(lu_in_place_scratch::<usize, T>(
            self.max_cols,
            self.max_cols,
            par,
            Default::default(),
        ));
        let (mut perm, mut perm_inv) = (vec![0usize; self.max_cols], vec![0usize; self.max_cols]);
        for &s in order {
            let (b, e) = (self.begin[s], self.begin[s + 1]);
            let k = e - b;
            let rows = self.rows_of(s);
            let r = rows.len();
            let f = k + r;
            let fr = &mut ws.front[..f * f];
            fr.fill(zero);
            for (t, g) in (b..e).chain(rows.iter().copied()).enumerate() {
                pos[g] = t;
            }
            for &(vi, p) in &self.assembly[self.assembly_ptr[s]..self.assembly_ptr[s + 1]] {
                fr[p as usize] += vals[vi as usize];
            }
            // the children's contribution blocks: the top of the stack, or
            // where a subtree below the cut left them
            for &c in &self.children[self.children_ptr[s]..self.children_ptr[s + 1]] {
                let crow = self.rows_of(c);
                let rc = crow.len();
                let cb = match below.and_then(|bl| bl.of(c)) {
                    Some((stack, at)) => &stack[at..at + rc * rc],
                    None => {
                        top = top.min(cb_at[c]);
                        &ws.stack[cb_at[c]..cb_at[c] + rc * rc]
                    }
                };
                for (jj, &gj) in crow.iter().enumerate() {
                    let col = &mut fr[pos[gj] * f..(pos[gj] + 1) * f];
                    for (&gi, &v) in crow.iter().zip(&cb[jj * rc..(jj + 1) * rc]) {
                        col[pos[gi]] += v;
                    }
                }
            }
            let mut fm = MatMut::from_column_major_slice_mut(fr, f, f);
            let (f11, f12, f21, f22) = fm.rb_mut().split_at_mut(k, k);
            partial_factor(
                f11,
                f12,
                f21,
                f22,
                &mut perm[..k],
                &mut perm_inv[..k],
                par,
                MemStack::new(&mut mem),
            )
            .map_err(|(j, why)| format!("pivot {} of {} ({why})", b + j, self.n))?;
            // SAFETY: each supernode's ranges of the factors are written by
            // the one thread that factors it, once
            let (ls, us, ps) = unsafe {
                (
                    out.l(self.l_ptr[s], self.l_ptr[s + 1]),
                    out.u(self.u_ptr[s], self.u_ptr[s + 1]),
                    out.piv(b, e),
                )
            };
            ps.copy_from_slice(&perm[..k]);
            ls.copy_from_slice(&fr[..f * k]);
            // U12 by rows (each row's `r` entries contiguous: the solves'
            // inner loops then run over the rows below, not over `k`)
            for t in 0..r {
                let col = &fr[(k + t) * f..(k + t) * f + k];
                for (i, &v) in col.iter().enumerate() {
                    us[i * r + t] = v;
                }
            }
            cb_at[s] = top;
            for t in 0..r {
                ws.stack[top..top + r].copy_from_slice(&fr[(k + t) * f + k..(k + t + 1) * f]);
                top += r;
            }
        }
        Ok(cb_at)
    }

    /// Solve `A x = b` (`transpose = false`) or `A^T x = b` in place (plain
    /// transpose) with the factors `num` of `A`. All columns go through each
    /// supernode before the next one, so its blocks are read from memory once
    /// per solve; the rows below each diagonal block are gathered once per
    /// column and supernode, so the inner loops run over contiguous memory.
    /// A large system's solve goes over two cores when no other solve with
    /// these factors is under way: from two full groups of columns
    /// (`GROUP`) on, half the columns on each, fewer along the tree's cut
    /// (see the module docs); a smaller one's columns go half on each core
    /// from two on when, besides, no long computation takes the second
    /// core ([`PARALLEL_COLUMNS_MIN_N`]). (A solve is a
    /// chain of short loops over small supernodes; one core's share of the
    /// machine's caches and memory does not limit it, two cores halve it.)
    pub fn solve_in_place<T: Scalar>(
        &self,
        num: &Numeric<T>,
        transpose: bool,
        mut rhs: MatMut<'_, T>,
    ) {
        let (n, nc) = (self.n, rhs.ncols());
        if nc == 0 {
            return;
        }
        let zero = T::from_f64(0.0);
        // columns of the permuted right-hand side, one after the other
        let mut w = vec![zero; n * nc];
        for c in 0..nc {
            let col = rhs.rb().col(c);
            for (wi, &f) in w[c * n..(c + 1) * n].iter_mut().zip(&self.fwd) {
                *wi = col[f];
            }
        }
        use std::sync::atomic::Ordering::Relaxed;
        let alone = self.solving.fetch_add(1, Relaxed) == 0 && two_cores();
        let parallel = n >= PARALLEL_SOLVE_MIN_N && alone;
        // a smaller system: only its columns split, half on each core
        // (unless the second core is taken by a computation beside)
        let halves = n >= PARALLEL_COLUMNS_MIN_N && nc >= 2 && alone && !crate::machine::beside();
        // every way gives the same numbers to the last bit (the columns are
        // independent, and one core follows the cut as two would)
        match &self.split {
            // fewer columns than two full groups: the two parts of the
            // tree on the two cores, all columns each (grouped)
            Some(split) if parallel && nc < 2 * GROUP => {
                self.solve_cut(num, transpose, &mut w, split, true)
            }
            // more (or a smaller system): half the columns on each core
            _ if (parallel && nc >= 2) || halves => {
                let (first, second) = w.split_at_mut(nc / 2 * n);
                std::thread::scope(|scope| {
                    scope.spawn(|| self.solve_one_core(num, transpose, second));
                    self.solve_one_core(num, transpose, first);
                });
            }
            _ => self.solve_one_core(num, transpose, &mut w),
        }
        self.solving.fetch_sub(1, Relaxed);
        for c in 0..nc {
            let wc = &w[c * n..(c + 1) * n];
            let mut col = rhs.rb_mut().col_mut(c);
            for i in 0..n {
                col[i] = wc[self.inv[i]];
            }
        }
    }

    /// The whole solve on one core (along the cut where there is one).
    fn solve_one_core<T: Scalar>(&self, num: &Numeric<T>, transpose: bool, w: &mut [T]) {
        match &self.split {
            Some(split) => self.solve_cut(num, transpose, w, split, false),
            None => {
                let mut ws = self.solve_workspace();
                let (forward, backward) = self.passes::<T>(transpose);
                forward(self, num, w, &mut ws, &self.all);
                backward(self, num, w, &mut ws, &self.all);
            }
        }
    }

    /// The solve along the cut `split`, its two parts on two cores
    /// (`two_cores`) or one after the other, with the same numbers: the
    /// forward pass over the first part, over the second with the top's rows
    /// starting at zero (they collect its updates, added afterwards), then
    /// over the top; the backward pass over the top, then over both parts
    /// (which only read the top).
    fn solve_cut<T: Scalar>(
        &self,
        num: &Numeric<T>,
        transpose: bool,
        w: &mut [T],
        split: &TreeSplit,
        two_cores: bool,
    ) {
        let (forward, backward) = self.passes::<T>(transpose);
        let (n, zero) = (self.n, T::from_f64(0.0));
        let mut ws = self.solve_workspace();
        if two_cores {
            let mut w2 = w.to_vec();
            for c in w2.chunks_exact_mut(n) {
                for &i in &split.top_cols {
                    c[i] = zero;
                }
            }
            self.parts_side_by_side(forward, num, w, &mut w2, &mut ws, split);
            for (c, c2) in w.chunks_exact_mut(n).zip(w2.chunks_exact(n)) {
                for &i in &split.top_cols {
                    c[i] += c2[i];
                }
            }
        } else {
            forward(self, num, w, &mut ws, &split.parts[0]);
            let mut first: Vec<T> = Vec::with_capacity(split.top_cols.len() * w.len() / n);
            for c in w.chunks_exact_mut(n) {
                for &i in &split.top_cols {
                    first.push(c[i]);
                    c[i] = zero;
                }
            }
            forward(self, num, w, &mut ws, &split.parts[1]);
            let mut from_first = first.into_iter();
            for c in w.chunks_exact_mut(n) {
                for &i in &split.top_cols {
                    // (the order of the two-core sum: first part's value first)
                    c[i] = from_first.next().unwrap() + c[i];
                }
            }
        }
        forward(self, num, w, &mut ws, &split.top);
        backward(self, num, w, &mut ws, &split.top);
        if two_cores {
            let mut w2 = w.to_vec();
            self.parts_side_by_side(backward, num, w, &mut w2, &mut ws, split);
        } else {
            backward(self, num, w, &mut ws, &split.parts[0]);
            backward(self, num, w, &mut ws, &split.parts[1]);
        }
    }

    /// `pass` over the first part on `w` and over the second on `w2` at
    /// once, then the second part's columns from `w2` into `w`.
    fn parts_side_by_side<T: Scalar>(
        &self,
        pass: Pass<T>,
        num: &Numeric<T>,
        w: &mut [T],
        w2: &mut [T],
        ws: &mut SolveWorkspace<T>,
        split: &TreeSplit,
    ) {
        std::thread::scope(|scope| {
            scope.spawn(|| pass(self, num, w2, &mut self.solve_workspace(), &split.parts[1]));
            pass(self, num, w, ws, &split.parts[0]);
        });
        for (c, c2) in w.chunks_exact_mut(self.n).zip(w2.chunks_exact(self.n)) {
            for &i in &split.second_cols {
                c[i] = c2[i];
            }
        }
    }

    /// The forward and the backward pass of a plain or a transposed solve.
    #[allow(clippy::type_complexity)]
    fn passes<T: Scalar>(&self, transpose: bool) -> (Pass<T>, Pass<T>) {
        if transpose {
            (Self::solve_ut, Self::solve_lt)
        } else {
            (Self::solve_l, Self::solve_u)
        }
    }

    fn solve_workspace<T: Scalar>(&self) -> SolveWorkspace<T> {
        let zero = T::from_f64(0.0);
        SolveWorkspace {
            tmp: vec![zero; self.max_cols * GROUP],
            gathered: vec![zero; self.max_front * GROUP],
        }
    }

    /// The blocks of supernode `s`: its first column, `k`, its rows below,
    /// `[L11 \ U11; L21]` and `U12`.
    fn blocks<'a, T: Scalar>(&'a self, num: &'a Numeric<T>, s: usize) -> Block<'a, T> {
        let (b, e) = (self.begin[s], self.begin[s + 1]);
        let rows = self.rows_of(s);
        Block {
            b,
            k: e - b,
            f: e - b + rows.len(),
            rows,
            ls: &num.l[self.l_ptr[s]..self.l_ptr[s + 1]],
            us: &num.u[self.u_ptr[s]..self.u_ptr[s + 1]],
            piv: &num.piv[b..e],
        }
    }

    /// `kernel` on supernode after supernode of `nodes` (in the given
    /// order), each time for all columns of `w` (`n` entries each) in
    /// groups of up to [`GROUP`], so that a supernode's blocks are read once
    /// per group of columns.
    fn by_groups<T: Scalar>(
        &self,
        num: &Numeric<T>,
        w: &mut [T],
        ws: &mut SolveWorkspace<T>,
        nodes: impl Iterator<Item = usize>,
        kernel: GroupKernels<T>,
    ) {
        let nc = w.len() / self.n;
        for s in nodes {
            let blk = self.blocks(num, s);
            let mut c0 = 0;
            while c0 < nc {
                let width = (nc - c0).min(GROUP);
                let cols = Cols { n: self.n, c0 };
                match width {
                    4 => (kernel.four)(&blk, w, cols, ws),
                    3 => (kernel.three)(&blk, w, cols, ws),
                    2 => (kernel.two)(&blk, w, cols, ws),
                    _ => (kernel.one)(&blk, w, cols, ws),
                }
                c0 += width;
            }
        }
    }

    /// Forward substitution with the pivot rows, `w <- L^-1 Π w`, for each
    /// column of `w` (`n` entries each), over the supernodes `nodes`
    /// (ascending; each one's updates go to its ancestors' rows).
    fn solve_l<T: Scalar>(
        &self,
        num: &Numeric<T>,
        w: &mut [T],
        ws: &mut SolveWorkspace<T>,
        nodes: &[usize],
    ) {
        self.by_groups(num, w, ws, nodes.iter().copied(), kernels!(group_l));
    }

    /// Back substitution, `w <- U^-1 w`, for each column, over `nodes`
    /// (taken descending; each one reads its ancestors' rows).
    fn solve_u<T: Scalar>(
        &self,
        num: &Numeric<T>,
        w: &mut [T],
        ws: &mut SolveWorkspace<T>,
        nodes: &[usize],
    ) {
        self.by_groups(num, w, ws, nodes.iter().rev().copied(), kernels!(group_u));
    }

    /// `w <- U^-T w`, for each column, over `nodes` (as [`Self::solve_l`]).
    fn solve_ut<T: Scalar>(
        &self,
        num: &Numeric<T>,
        w: &mut [T],
        ws: &mut SolveWorkspace<T>,
        nodes: &[usize],
    ) {
        self.by_groups(num, w, ws, nodes.iter().copied(), kernels!(group_ut));
    }

    /// `w <- Π^T L^-T w`, for each column, over `nodes` (as
    /// [`Self::solve_u`]).
    fn solve_lt<T: Scalar>(
        &self,
        num: &Numeric<T>,
        w: &mut [T],
        ws: &mut SolveWorkspace<T>,
        nodes: &[usize],
    ) {
        self.by_groups(num, w, ws, nodes.iter().rev().copied(), kernels!(group_lt));
    }
}

/// Columns of a solve taken together: each supernode's blocks are read once
/// for this many right-hand sides (held interleaved, row by row, in the
/// workspace), so the inner loops do `GROUP` multiply-adds per entry of the
/// factor loaded. Every column's arithmetic is the same in any group (the
/// results do not depend on how many columns a solve has).
const GROUP: usize = 4;

/// One supernode's part of the factors ([`Symbolic::blocks`]).
struct Block<'a, T> {
    /// First column, number of columns, front rows (`k + rows.len()`).
    b: usize,
    k: usize,
    f: usize,
    /// Rows below the diagonal block.
    rows: &'a [usize],
    /// `[L11 \ U11; L21]` (`f x k`, column-major) and `U12` (`k x r`,
    /// row-major).
    ls: &'a [T],
    us: &'a [T],
    /// The pivot rows of its columns (front positions).
    piv: &'a [usize],
}

/// Where a group's columns are in the work array: column `c0 + c` at
/// `w[(c0 + c) n..]`.
#[derive(Clone, Copy)]
struct Cols {
    n: usize,
    c0: usize,
}

impl Cols {
    #[inline(always)]
    fn at(&self, c: usize, i: usize) -> usize {
        (self.c0 + c) * self.n + i
    }
}

/// A group kernel of one pass, per group width.
type GroupKernel<T> = fn(&Block<'_, T>, &mut [T], Cols, &mut SolveWorkspace<T>);

struct GroupKernels<T> {
    one: GroupKernel<T>,
    two: GroupKernel<T>,
    three: GroupKernel<T>,
    four: GroupKernel<T>,
}

/// The kernels of `$f` for group widths 1 to 4.
macro_rules! kernels {
    ($f:ident) => {
        GroupKernels {
            one: $f::<T, 1>,
            two: $f::<T, 2>,
            three: $f::<T, 3>,
            four: $f::<T, 4>,
        }
    };
}
use kernels;

/// `out[t NC + c] <- w[col c][idx[t]]` for the group's columns.
#[inline(always)]
fn gather_il<T: Scalar, const NC: usize>(
    w: &[T],
    cols: Cols,
    idx: impl Iterator<Item = usize>,
    out: &mut [T],
) {
    for (t, i) in idx.enumerate() {
        for c in 0..NC {
            out[t * NC + c] = w[cols.at(c, i)];
        }
    }
}

/// `w[col c][idx[t]] <- from[t NC + c]`.
#[inline(always)]
fn scatter_il<T: Scalar, const NC: usize>(
    w: &mut [T],
    cols: Cols,
    idx: impl Iterator<Item = usize>,
    from: &[T],
) {
    for (t, i) in idx.enumerate() {
        for c in 0..NC {
            w[cols.at(c, i)] = from[t * NC + c];
        }
    }
}

/// `y[t][c] -= x[c] a[t]` for the interleaved rows of `y` (`a.len()` rows).
#[inline(always)]
fn axpy_neg_il<T: Scalar, const NC: usize>(y: &mut [T], x: [T; NC], a: &[T]) {
    for (yt, &at) in y.chunks_exact_mut(NC).zip(a) {
        for c in 0..NC {
            yt[c] = yt[c] - x[c] * at;
        }
    }
}

/// `sum_t a[t] b[t][c]` per column `c` of the interleaved `b` (`a.len()`
/// rows), with four partial sums (the same numbers for any `NC`).
#[inline(always)]
fn dot_il<T: Scalar, const NC: usize>(a: &[T], b: &[T]) -> [T; NC] {
    let zero = T::from_f64(0.0);
    let mut acc = [[zero; NC]; 4];
    let m4 = a.len() / 4 * 4;
    for t in (0..m4).step_by(4) {
        for p in 0..4 {
            let at = a[t + p];
            let bt = &b[(t + p) * NC..(t + p + 1) * NC];
            for c in 0..NC {
                acc[p][c] += at * bt[c];
            }
        }
    }
    let mut sum = [zero; NC];
    for c in 0..NC {
        sum[c] = (acc[0][c] + acc[1][c]) + (acc[2][c] + acc[3][c]);
    }
    for t in m4..a.len() {
        let at = a[t];
        for c in 0..NC {
            sum[c] += at * b[t * NC + c];
        }
    }
    sum
}

/// Row `t` of the interleaved `y` as an array.
#[inline(always)]
fn row<T: Scalar, const NC: usize>(y: &[T], t: usize) -> [T; NC] {
    std::array::from_fn(|c| y[t * NC + c])
}

/// [`Symbolic::solve_l`] on one supernode for `NC` columns.
fn group_l<T: Scalar, const NC: usize>(
    blk: &Block<'_, T>,
    w: &mut [T],
    cols: Cols,
    ws: &mut SolveWorkspace<T>,
) {
    let (b, k, f, r) = (blk.b, blk.k, blk.f, blk.rows.len());
    let y = &mut ws.tmp[..k * NC];
    gather_il::<T, NC>(w, cols, blk.piv.iter().map(|&p| b + p), y);
    for j in 0..k {
        let yj = row::<T, NC>(y, j);
        axpy_neg_il::<T, NC>(
            &mut y[(j + 1) * NC..],
            yj,
            &blk.ls[j * f + j + 1..j * f + k],
        );
    }
    if r > 0 {
        let g = &mut ws.gathered[..r * NC];
        gather_il::<T, NC>(w, cols, blk.rows.iter().copied(), g);
        for j in 0..k {
            axpy_neg_il::<T, NC>(g, row::<T, NC>(y, j), &blk.ls[j * f + k..(j + 1) * f]);
        }
        scatter_il::<T, NC>(w, cols, blk.rows.iter().copied(), g);
    }
    scatter_il::<T, NC>(w, cols, b..b + k, y);
}

/// [`Symbolic::solve_u`] on one supernode for `NC` columns.
fn group_u<T: Scalar, const NC: usize>(
    blk: &Block<'_, T>,
    w: &mut [T],
    cols: Cols,
    ws: &mut SolveWorkspace<T>,
) {
    let (b, k, f, r) = (blk.b, blk.k, blk.f, blk.rows.len());
    let x = &mut ws.tmp[..k * NC];
    gather_il::<T, NC>(w, cols, b..b + k, x);
    if r > 0 {
        let g = &mut ws.gathered[..r * NC];
        gather_il::<T, NC>(w, cols, blk.rows.iter().copied(), g);
        for i in 0..k {
            let d = dot_il::<T, NC>(&blk.us[i * r..(i + 1) * r], g);
            for c in 0..NC {
                x[i * NC + c] = x[i * NC + c] - d[c];
            }
        }
    }
    for j in (0..k).rev() {
        let pivot = blk.ls[j * f + j];
        let xj: [T; NC] = std::array::from_fn(|c| x[j * NC + c] / pivot);
        x[j * NC..(j + 1) * NC].copy_from_slice(&xj);
        axpy_neg_il::<T, NC>(&mut x[..j * NC], xj, &blk.ls[j * f..j * f + j]);
    }
    scatter_il::<T, NC>(w, cols, b..b + k, x);
}

/// [`Symbolic::solve_ut`] on one supernode for `NC` columns.
fn group_ut<T: Scalar, const NC: usize>(
    blk: &Block<'_, T>,
    w: &mut [T],
    cols: Cols,
    ws: &mut SolveWorkspace<T>,
) {
    let (b, k, f, r) = (blk.b, blk.k, blk.f, blk.rows.len());
    let y = &mut ws.tmp[..k * NC];
    gather_il::<T, NC>(w, cols, b..b + k, y);
    for j in 0..k {
        let d = dot_il::<T, NC>(&blk.ls[j * f..j * f + j], &y[..j * NC]);
        let pivot = blk.ls[j * f + j];
        for c in 0..NC {
            let acc = y[j * NC + c] - d[c];
            y[j * NC + c] = acc / pivot;
        }
    }
    scatter_il::<T, NC>(w, cols, b..b + k, y);
    if r > 0 {
        let g = &mut ws.gathered[..r * NC];
        gather_il::<T, NC>(w, cols, blk.rows.iter().copied(), g);
        for i in 0..k {
            axpy_neg_il::<T, NC>(g, row::<T, NC>(y, i), &blk.us[i * r..(i + 1) * r]);
        }
        scatter_il::<T, NC>(w, cols, blk.rows.iter().copied(), g);
    }
}

/// [`Symbolic::solve_lt`] on one supernode for `NC` columns.
fn group_lt<T: Scalar, const NC: usize>(
    blk: &Block<'_, T>,
    w: &mut [T],
    cols: Cols,
    ws: &mut SolveWorkspace<T>,
) {
    let (b, k, f, r) = (blk.b, blk.k, blk.f, blk.rows.len());
    let g = &mut ws.gathered[..r * NC];
    gather_il::<T, NC>(w, cols, blk.rows.iter().copied(), g);
    let v = &mut ws.tmp[..k * NC];
    gather_il::<T, NC>(w, cols, b..b + k, v);
    for j in (0..k).rev() {
        let col = &blk.ls[j * f..(j + 1) * f];
        let dg = dot_il::<T, NC>(&col[k..], g);
        let dv = dot_il::<T, NC>(&col[j + 1..k], &v[(j + 1) * NC..]);
        for c in 0..NC {
            v[j * NC + c] = v[j * NC + c] - dg[c] - dv[c];
        }
    }
    scatter_il::<T, NC>(w, cols, blk.piv.iter().map(|&p| b + p), v);
}

/// The supernodal structure of a pattern: the ordering (`fwd`, `inv`), each
/// supernode's columns (`begin`) and rows below its diagonal block
/// (`rows[rows_ptr[s]..rows_ptr[s + 1]]`, permuted, sorted).
struct Structure {
    fwd: Vec<usize>,
    inv: Vec<usize>,
    begin: Vec<usize>,
    rows_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// The ordering's name (`AMD`, `METIS`).
    ordering: &'static str,
}

/// The ordering `(fwd, inv, name)` of `choice` (`None`: METIS is not built
/// in or refused the graph), paired where `zero_diagonal` says.
fn ordering_of(
    upper: &Csc,
    zero_diagonal: Option<&[bool]>,
    choice: Choice,
) -> Option<(Vec<usize>, Vec<usize>, &'static str)> {
    let nd = choice == Choice::NestedDissection;
    let order = |g: &Csc| -> Option<(Vec<usize>, Vec<usize>)> {
        if nd {
            nested_dissection(g)
        } else {
            Some(crate::algebra::ordering::amd_sym(g))
        }
    };
    let (f, i) = match zero_diagonal {
        Some(z) => paired_ordering(upper, z, &order)?,
        None => order(upper)?,
    };
    Some((f, i, if nd { "METIS" } else { "AMD" }))
}

#[cfg(feature = "metis")]
fn nested_dissection(g: &Csc) -> Option<(Vec<usize>, Vec<usize>)> {
    crate::algebra::ordering::nd_sym(g)
}

#[cfg(not(feature = "metis"))]
fn nested_dissection(_: &Csc) -> Option<(Vec<usize>, Vec<usize>)> {
    None
}

/// Which fill-reducing ordering of `A + A^T` the multifrontal LU uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// Both where METIS is built in (the default feature `metis`), the one
    /// whose symbolic factor is smaller; AMD otherwise.
    Auto,
    /// Approximate minimum degree.
    Amd,
    /// METIS's nested dissection (AMD where the feature is off).
    NestedDissection,
}

impl Structure {
    /// The ordering of `A + A^T` by `choice` (with `zero_diagonal`, of the
    /// graph that pairs each such unknown with a neighbour, see
    /// [`paired_ordering`]) and faer's supernodal symbolic Cholesky of it,
    /// relaxed supernodes; with [`Choice::Auto`] the candidate whose factor
    /// holds fewer entries (a measurement of each: the symbolic analysis is
    /// cheap against the numeric factorizations that follow; the two side by
    /// side where a core is free: on the 38 318-unknown 3-D bundle AMD took
    /// 0.29 s and METIS 0.70 s, on the Re 300 data 0.013 and 0.024 s).
    fn of(a: &Csc, zero_diagonal: Option<&[bool]>, choice: Choice) -> Result<Structure, String> {
        let upper = symmetric_upper_pattern(a);
        let candidates: &[Choice] = match choice {
            Choice::Auto if cfg!(feature = "metis") => &[Choice::Amd, Choice::NestedDissection],
            Choice::Auto | Choice::Amd => &[Choice::Amd],
            Choice::NestedDissection => &[Choice::NestedDissection],
        };
        let candidate = |c: Choice| -> Option<Result<Structure, String>> {
            let (pf, pi, name) = ordering_of(&upper, zero_diagonal, c)?;
            Some(Structure::with_ordering(&upper, &pf, &pi, name))
        };
        // two candidates side by side where a core is free (the choice is
        // the same either way: the candidates in their order)
        let found: Vec<Option<Result<Structure, String>>> =
            if candidates.len() == 2 && two_cores() && !crate::machine::beside() {
                std::thread::scope(|scope| {
                    let second = scope.spawn(|| candidate(candidates[1]));
                    let first = candidate(candidates[0]);
                    vec![
                        first,
                        second
                            .join()
                            .unwrap_or_else(|e| std::panic::resume_unwind(e)),
                    ]
                })
            } else {
                candidates.iter().map(|&c| candidate(c)).collect()
            };
        let mut best: Option<Structure> = None;
        for st in found.into_iter().flatten() {
            let st = st?;
            if best.as_ref().is_none_or(|b| st.entries() < b.entries()) {
                best = Some(st);
            }
        }
        match best {
            Some(b) => Ok(b),
            None => {
                let (pf, pi, name) =
                    ordering_of(&upper, zero_diagonal, Choice::Amd).ok_or("no ordering")?;
                Structure::with_ordering(&upper, &pf, &pi, name)
            }
        }
    }

    /// Entries of the `L` and `U` blocks of the supernodes (the factor's size).
    fn entries(&self) -> usize {
        (0..self.begin.len() - 1)
            .map(|s| {
                let (k, r) = (self.cols(s), self.rows_below(s));
                k * (k + r) + k * r
            })
            .sum()
    }

    /// faer's supernodal symbolic Cholesky of `upper` in the ordering `(pf, pi)`.
    fn with_ordering(
        upper: &Csc,
        pf: &[usize],
        pi: &[usize],
        ordering: &'static str,
    ) -> Result<Structure, String> {
        let n = upper.nrows;
        let params = CholeskySymbolicParams {
            // (FORCE_SUPERNODAL still gives a simplicial structure where the
            // factorization has no flops, e.g. a diagonal matrix)
            supernodal_flop_ratio_threshold: SupernodalThreshold(-1.0),
            ..Default::default()
        };
        let sym = factorize_symbolic_cholesky(
            upper.symbolic(),
            Side::Upper,
            SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(pf, pi, n)),
            params,
        )
        .map_err(|e| format!("symbolic analysis failed: {e:?}"))?;
        let (fwd, inv) = match sym.perm() {
            Some(p) => {
                let (f, i) = p.arrays();
                (f.to_vec(), i.to_vec())
            }
            None => ((0..n).collect(), (0..n).collect()),
        };
        let SymbolicCholeskyRaw::Supernodal(sn) = sym.raw() else {
            return Err("faer gave a simplicial structure".into());
        };
        let ns = sn.n_supernodes();
        let mut begin: Vec<usize> = sn.supernode_begin().to_vec();
        begin.push(n);
        let rows_ptr: Vec<usize> = sn.col_ptr_for_row_idx()[..=ns].to_vec();
        let rows: Vec<usize> = sn.row_idx()[..rows_ptr[ns]].to_vec();
        Ok(Structure {
            fwd,
            inv,
            begin,
            rows_ptr,
            rows,
            ordering,
        })
    }

    fn cols(&self, s: usize) -> usize {
        self.begin[s + 1] - self.begin[s]
    }

    fn rows_below(&self, s: usize) -> usize {
        self.rows_ptr[s + 1] - self.rows_ptr[s]
    }

    /// The supernodal elimination tree: each supernode's parent (the one
    /// holding its first row below; `usize::MAX` for a root) and children
    /// lists. `sn_of[j]`: the supernode of column `j`.
    #[allow(clippy::type_complexity)]
    fn tree(&self, sn_of: &[usize]) -> Result<(Vec<usize>, Vec<usize>, Vec<usize>), String> {
        let ns = self.begin.len() - 1;
        let mut parent = vec![usize::MAX; ns];
        let mut nchild = vec![0usize; ns + 1];
        for s in 0..ns {
            if self.rows_below(s) > 0 {
                let p = sn_of[self.rows[self.rows_ptr[s]]];
                if p <= s {
                    return Err("supernodal tree is not topologically ordered".into());
                }
                parent[s] = p;
                nchild[p + 1] += 1;
            }
        }
        for s in 0..ns {
            nchild[s + 1] += nchild[s];
        }
        let children_ptr = nchild.clone();
        let mut next = nchild;
        let mut children = vec![0usize; children_ptr[ns]];
        for s in 0..ns {
            if parent[s] != usize::MAX {
                children[next[parent[s]]] = s;
                next[parent[s]] += 1;
            }
        }
        Ok((parent, children_ptr, children))
    }

    /// The largest front (columns and rows below) and supernode width.
    fn largest_front(&self) -> (usize, usize) {
        (0..self.begin.len() - 1).fold((0, 0), |(f, c), s| {
            (
                f.max(self.cols(s) + self.rows_below(s)),
                c.max(self.cols(s)),
            )
        })
    }

    /// Where each entry of `a` lands: per supernode `s` the pairs (index
    /// into `a`'s values, position in the front, column-major) from
    /// `assembly_ptr[s]` on.
    #[allow(clippy::type_complexity)]
    fn assembly_map(
        &self,
        a: &Csc,
        sn_of: &[usize],
    ) -> Result<(Vec<usize>, Vec<(u32, u32)>), String> {
        let ns = self.begin.len() - 1;
        let front_pos = |s: usize, g: usize| -> Option<usize> {
            let (b, e) = (self.begin[s], self.begin[s + 1]);
            if (b..e).contains(&g) {
                return Some(g - b);
            }
            self.rows[self.rows_ptr[s]..self.rows_ptr[s + 1]]
                .binary_search(&g)
                .ok()
                .map(|t| e - b + t)
        };
        let mut per: Vec<Vec<(u32, u32)>> = vec![Vec::new(); ns];
        for j in 0..a.ncols {
            let (ri, _) = a.col(j);
            for (k, &i) in (a.colptr[j]..).zip(ri) {
                let (pi, pj) = (self.inv[i], self.inv[j]);
                let s = sn_of[pi.min(pj)];
                let f = self.cols(s) + self.rows_below(s);
                let (Some(li), Some(lj)) = (front_pos(s, pi), front_pos(s, pj)) else {
                    return Err(format!("entry ({i}, {j}) outside the symbolic structure"));
                };
                per[s].push((k as u32, (lj * f + li) as u32));
            }
        }
        let mut assembly_ptr = vec![0usize; ns + 1];
        for s in 0..ns {
            assembly_ptr[s + 1] = assembly_ptr[s] + per[s].len();
        }
        Ok((assembly_ptr, per.into_iter().flatten().collect()))
    }

    /// The largest size the stack of contribution blocks takes when the
    /// supernodes are factored in the order `post`.
    fn stack_len(&self, post: &[usize], children_ptr: &[usize], children: &[usize]) -> usize {
        self.stack_len_where(post, children_ptr, children, |_, _| true)
    }

    /// [`Structure::stack_len`] where only the children `c` of `s` with
    /// `on_stack(s, c)` come from this stack.
    fn stack_len_where(
        &self,
        post: &[usize],
        children_ptr: &[usize],
        children: &[usize],
        on_stack: impl Fn(usize, usize) -> bool,
    ) -> usize {
        let (mut top, mut peak) = (0usize, 0usize);
        let cb = |s: usize| self.rows_below(s).pow(2);
        for &s in post {
            for &c in &children[children_ptr[s]..children_ptr[s + 1]] {
                if on_stack(s, c) {
                    top -= cb(c);
                }
            }
            top += cb(s);
            peak = peak.max(top);
        }
        peak
    }

    /// Offsets of each supernode's `L` block (`f x k`) and `U12` (`k x r`).
    fn block_offsets(&self) -> (Vec<usize>, Vec<usize>) {
        let ns = self.begin.len() - 1;
        let (mut l_ptr, mut u_ptr) = (vec![0usize; ns + 1], vec![0usize; ns + 1]);
        for s in 0..ns {
            let (k, r) = (self.cols(s), self.rows_below(s));
            l_ptr[s + 1] = l_ptr[s] + (k + r) * k;
            u_ptr[s + 1] = u_ptr[s] + k * r;
        }
        (l_ptr, u_ptr)
    }
}

/// One pass of a triangular solve over some supernodes.
type Pass<T> = fn(&Symbolic, &Numeric<T>, &mut [T], &mut SolveWorkspace<T>, &[usize]);

/// Work arrays of one solve on one core.
struct SolveWorkspace<T> {
    /// A diagonal block's part of one column.
    tmp: Vec<T>,
    /// The rows below a diagonal block, gathered.
    gathered: Vec<T>,
}

/// The supernodal tree cut for two cores: two sets of whole subtrees
/// (`parts`, about the same size of factor each, none an ancestor of the
/// other) and the `top`, the supernodes above them. Each list ascending.
#[derive(Debug)]
struct TreeSplit {
    parts: [Vec<usize>; 2],
    top: Vec<usize>,
    /// The columns of the top's supernodes, and of the second part's.
    top_cols: Vec<usize>,
    second_cols: Vec<usize>,
}

impl TreeSplit {
    /// Largest share of the factor the top may hold.
    const TOP_SHARE_MAX: f64 = 0.25;

    /// The cut by the size of the factor below and at each supernode (a
    /// solve reads each entry once), see [`cut`].
    fn new(
        begin: &[usize],
        parent: &[usize],
        children_ptr: &[usize],
        children: &[usize],
        l_ptr: &[usize],
        u_ptr: &[usize],
    ) -> Option<TreeSplit> {
        let own: Vec<f64> = (0..parent.len())
            .map(|s| (l_ptr[s + 1] - l_ptr[s] + u_ptr[s + 1] - u_ptr[s] + 1) as f64)
            .collect();
        let part = cut(
            parent,
            children_ptr,
            children,
            &own,
            1.0,
            Self::TOP_SHARE_MAX,
        )?;
        let mut split = TreeSplit {
            parts: [Vec::new(), Vec::new()],
            top: Vec::new(),
            top_cols: Vec::new(),
            second_cols: Vec::new(),
        };
        for (s, &p) in part.iter().enumerate() {
            let cols = begin[s]..begin[s + 1];
            match p {
                0 => split.parts[0].push(s),
                1 => {
                    split.parts[1].push(s);
                    split.second_cols.extend(cols);
                }
                _ => {
                    split.top.push(s);
                    split.top_cols.extend(cols);
                }
            }
        }
        Some(split)
    }
}

/// The supernodal tree cut for a factorization on two cores: two sets of
/// whole subtrees of about the same arithmetic (`parts`, each in a
/// postorder, factored side by side, each with its own stack of
/// contribution blocks) and the `top` above them (in postorder), factored
/// after them with both cores in its fronts' dense kernels (the top holds
/// the largest fronts: the separators of a nested dissection).
#[derive(Debug)]
struct FactorSplit {
    parts: [Vec<usize>; 2],
    top: Vec<usize>,
    /// Per supernode: 0 or 1 (the part below the cut), [`TOP`].
    part: Vec<u8>,
    /// The largest stack any of the three passes needs.
    stack_len: usize,
}

/// The part of a supernode above a cut of the tree.
const TOP: u8 = 3;

impl FactorSplit {
    /// The cost of the top's arithmetic against that of a part, its fronts'
    /// kernels running on two cores.
    const TOP_COST: f64 = 0.6;
    /// Largest share of the arithmetic the top may hold.
    const TOP_SHARE_MAX: f64 = 0.6;
    /// Below this many floating-point operations a factorization stays on
    /// one core (a thread costs more than it gains).
    const MIN_FLOPS: f64 = 2e8;

    fn new(
        st: &Structure,
        parent: &[usize],
        children_ptr: &[usize],
        children: &[usize],
        post: &[usize],
    ) -> Option<FactorSplit> {
        // per front: the arithmetic of its elimination, and `8 f^2` for
        // assembling it (zeroing, extend-add, the copies out)
        let own: Vec<f64> = (0..parent.len())
            .map(|s| {
                let (k, r) = (st.cols(s) as f64, st.rows_below(s) as f64);
                let f = k + r;
                2.0 * k * f * f - 2.0 * k * k * f + 2.0 * k * k * k / 3.0 + 8.0 * f * f
            })
            .collect();
        if own.iter().sum::<f64>() < Self::MIN_FLOPS {
            return None;
        }
        let part = cut(
            parent,
            children_ptr,
            children,
            &own,
            Self::TOP_COST,
            Self::TOP_SHARE_MAX,
        )?;
        let of = |p: u8| -> Vec<usize> { post.iter().copied().filter(|&s| part[s] == p).collect() };
        let (parts, top) = ([of(0), of(1)], of(TOP));

        let on_stack = |s: usize, c: usize| part[c] == part[s];
        let stack_len = [&parts[0], &parts[1], &top]
            .iter()
            .map(|order| st.stack_len_where(order, children_ptr, children, on_stack))
            .max()
            .unwrap_or(0);
        Some(FactorSplit {
            parts,
            top,
            part,
            stack_len,
        })
    }
}

/// A cut of the supernodal tree into two sets of whole subtrees (0, 1) and
/// the supernodes above them ([`TOP`]), by the weight `own` of each
/// supernode. Descend from the roots: the heaviest subtree of the frontier
/// is replaced by its children (its root joins the top), and after each
/// step the frontier's subtrees are dealt to two parts, heaviest first to
/// the lighter part; the cut with the least `top_cost * top + max(part)` is
/// kept, while the top holds at most `top_share_max` of the whole. `None`
/// when no cut does better than three quarters of the whole.
fn cut(
    parent: &[usize],
    children_ptr: &[usize],
    children: &[usize],
    own: &[f64],
    top_cost: f64,
    top_share_max: f64,
) -> Option<Vec<u8>> {
    /// Expansions of the top tried.
    const STEPS_MAX: usize = 200;
    let ns = parent.len();
    // the weight below and at each supernode (children come first)
    let mut weight = own.to_vec();
    for s in 0..ns {
        if parent[s] != usize::MAX {
            weight[parent[s]] += weight[s];
        }
    }
    let total: f64 = (0..ns)
        .filter(|&s| parent[s] == usize::MAX)
        .map(|s| weight[s])
        .sum();
    let mut frontier: Vec<usize> = (0..ns).filter(|&s| parent[s] == usize::MAX).collect();
    let (mut top, mut top_weight) = (Vec::new(), 0.0f64);
    let mut best: Option<(f64, usize, Vec<usize>)> = None; // (cost, top length, roots of part 0)
    for _ in 0..STEPS_MAX {
        if top_weight > top_share_max * total || frontier.is_empty() {
            break;
        }
        frontier.sort_by(|&a, &b| weight[b].total_cmp(&weight[a]));
        let (mut loads, mut first) = ([0.0f64; 2], Vec::new());
        for &s in &frontier {
            let p = usize::from(loads[1] < loads[0]);
            loads[p] += weight[s];
            if p == 0 {
                first.push(s);
            }
        }
        let cost = top_cost * top_weight + loads[0].max(loads[1]);
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, top.len(), first));
        }
        let s = frontier.remove(0);
        top.push(s);
        top_weight += own[s];
        frontier.extend_from_slice(&children[children_ptr[s]..children_ptr[s + 1]]);
    }
    let (cost, top_len, first) = best?;
    if cost > 0.75 * total {
        return None;
    }
    top.truncate(top_len);
    // every supernode below the top: in part 0 when under one of `first`,
    // else in part 1 (descendants come before ancestors, so go down from
    // the parents)
    let mut part = vec![2u8; ns];
    for &s in &top {
        part[s] = TOP;
    }
    for &s in &first {
        part[s] = 0;
    }
    for s in (0..ns).rev() {
        if part[s] == 2 {
            part[s] = match parent[s] {
                usize::MAX => 1,
                p if part[p] == TOP => 1,
                p => part[p],
            };
        }
    }
    Some(part)
}

/// A postorder of the forest given by `parent` (`usize::MAX`: a root) and
/// its children lists.
fn postorder(parent: &[usize], children_ptr: &[usize], children: &[usize]) -> Vec<usize> {
    let mut post = Vec::with_capacity(parent.len());
    let mut path: Vec<(usize, usize)> = Vec::new();
    for root in (0..parent.len()).filter(|&s| parent[s] == usize::MAX) {
        path.push((root, children_ptr[root]));
        while let Some(&mut (s, ref mut next)) = path.last_mut() {
            if *next < children_ptr[s + 1] {
                let c = children[*next];
                *next += 1;
                path.push((c, children_ptr[c]));
            } else {
                post.push(s);
                path.pop();
            }
        }
    }
    post
}

/// Dense work space of a factorization: the front and the stack of
/// contribution blocks.
struct Workspace<T> {
    front: Vec<T>,
    stack: Vec<T>,
}

/// Storage kept from dropped factorizations (and work spaces) of one
/// pattern, for the next factorization: on this kind of machine memory
/// touched for the first time costs more than a small factorization's
/// arithmetic (page faults), and every factorization of a pattern has
/// exactly the same sizes. Memory held here is outside the budget of
/// cached factorizations: at most one evicted factorization of each scalar
/// type ([`Pool::FACTORS`]) and the work spaces of one factorization on two
/// cores, three ([`Pool::WORKSPACES`]; one on one core), and never more
/// than [`Pool::BYTES_MAX`] in all, unless the process holds little against
/// the machine ([`crate::machine::spare_fits`]).
#[derive(Default)]
struct Pool {
    /// The items kept and their sizes in bytes.
    spare: Mutex<Vec<(Box<dyn Any + Send>, usize)>>,
}

impl Pool {
    const FACTORS: usize = 1;
    const WORKSPACES: usize = 3;
    /// Bytes the pool of one pattern holds at most. A 3-D factorization's
    /// arithmetic grows faster than its storage, so the pages a large one
    /// faults in cost less beside it, while keeping them costs memory
    /// outside the budget: at the `cylinder3d 1/3/4/9` level (221 945
    /// unknowns; factors of 2.3 GB real and 4.7 GB complex, work spaces of
    /// 2.2 GB) the spares would have taken the solve beyond the machine's
    /// memory; with this bound it peaked at 19.7 GiB (`--memory-budget 3x`,
    /// 2026-12-24). Where the process holds little against the machine
    /// ([`crate::machine::spare_fits`]), larger spares are kept all the
    /// same: on the 38 318-unknown 3-D bundle (spares of 0.26 and 0.52 GB)
    /// half the system time, 2.5 instead of 5.9 million page faults, 0.3 GB
    /// more peak (2026-12-24, docs/benchmarks.md).
    const BYTES_MAX: usize = 256 << 20;
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<(Box<dyn Any + Send>, usize)>> {
        self.spare.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn take<X: Any + Send>(&self) -> Option<X> {
        let mut spare = self.lock();
        let i = spare.iter().position(|(x, _)| x.is::<X>())?;
        spare.swap_remove(i).0.downcast::<X>().ok().map(|b| *b)
    }

    /// Keep `x` (of `bytes` bytes, still allocated) unless `keep` of its
    /// kind are kept already or the pool would hold more than
    /// [`Pool::BYTES_MAX`] while the process holds much
    /// ([`crate::machine::spare_fits`]).
    fn put<X: Any + Send>(&self, x: X, bytes: usize, keep: usize) {
        let mut spare = self.lock();
        let held: usize = spare.iter().map(|(_, b)| b).sum();
        let kind = spare.iter().filter(|(s, _)| s.is::<X>()).count();
        if kind < keep && (held + bytes <= Self::BYTES_MAX || crate::machine::spare_fits(bytes)) {
            spare.push((Box::new(x), bytes));
        }
    }

    /// Free everything kept.
    fn clear(&self) {
        self.lock().clear();
    }
}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Pool")
    }
}

/// Solves split over two threads from this many unknowns: several columns
/// half on each, one column along the cut of the tree.
pub const PARALLEL_SOLVE_MIN_N: usize = 10_000;

/// Solves with several columns split them, half on each of two threads,
/// from this many unknowns (below [`PARALLEL_SOLVE_MIN_N`] the cut of the
/// tree costs more than it saves). On the shared Re 300 data (n = 3 595,
/// RADI's solves of 7 complex columns, `--no-spectra --method radi`,
/// 2026-12-24) the solves took 0.23-0.25 s against 0.37-0.41 s on one core.
pub const PARALLEL_COLUMNS_MIN_N: usize = 2_000;

/// Whether the machine has a second core.
fn two_cores() -> bool {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |c| c.get())) >= 2
}

/// The factors of one matrix (see [`Symbolic`]).
pub struct Numeric<T: Scalar> {
    /// Per supernode the `f x k` block `[L11 \ U11; L21]` (column-major).
    l: Vec<T>,
    /// Per supernode `U12` (`k x r`, row-major).
    u: Vec<T>,
    /// Per column: the front row that became its pivot row.
    piv: Vec<usize>,
    pool: Arc<Pool>,
}

impl<T: Scalar> Drop for Numeric<T> {
    fn drop(&mut self) {
        let bytes = (self.l.len() + self.u.len()) * std::mem::size_of::<T>();
        self.pool.put(
            (std::mem::take(&mut self.l), std::mem::take(&mut self.u)),
            bytes,
            Pool::FACTORS,
        );
    }
}

impl<T: Scalar> Numeric<T> {
    /// `||A x - b||_inf / (||A||_inf ||x||_inf + ||b||_inf)` of one solve
    /// with a fixed pseudo-random `b`: about the unit roundoff when the
    /// factorization is backward stable.
    pub fn backward_error(&self, sym: &Symbolic, a: &Csc, vals: &[T]) -> f64 {
        let n = sym.n;
        let mut s: u64 = 0x9E3779B97F4A7C15;
        let b: Vec<T> = (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                T::from_f64((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
            })
            .collect();
        let mut x = faer::Mat::<T>::from_fn(n, 1, |i, _| b[i]);
        sym.solve_in_place(self, false, x.as_mut());
        let mut r = b.clone();
        let mut row_sum = vec![0.0f64; n];
        for j in 0..n {
            let xj = x[(j, 0)];
            for k in a.colptr[j]..a.colptr[j + 1] {
                let i = a.rowidx[k];
                r[i] = r[i] - vals[k] * xj;
                row_sum[i] += vals[k].abs_val();
            }
        }
        let inf = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0f64, |m, x| m.max(x));
        let rn = inf(&mut r.iter().map(|v| v.abs_val()));
        let xn = inf(&mut (0..n).map(|i| x[(i, 0)].abs_val()));
        let bn = inf(&mut b.iter().map(|v| v.abs_val()));
        let an = inf(&mut row_sum.into_iter());
        let e = rn / (an * xn + bn);
        if e.is_finite() {
            e
        } else {
            f64::INFINITY
        }
    }
}

/// An AMD ordering of the symmetric pattern (upper triangle `upper`) in
/// which every zero-diagonal unknown comes right after a neighbour with a
/// diagonal: each is paired (greedily) with such a neighbour, the pairs are
/// ordered by AMD as single nodes of the compressed graph and expanded
/// neighbour first. Eliminating the neighbour puts a nonzero on the
/// zero-diagonal unknown's diagonal before its turn. Plain minimum degree
/// would eliminate the pressures of a marker-and-cell grid first (fewer
/// neighbours than the velocities), each on a zero pivot. `(fwd, inv)`
/// with `fwd[i]` eliminated `i`-th.
fn paired_ordering(
    upper: &Csc,
    zero_diagonal: &[bool],
    order: &dyn Fn(&Csc) -> Option<(Vec<usize>, Vec<usize>)>,
) -> Option<(Vec<usize>, Vec<usize>)> {
    let n = upper.nrows;
    // the full symmetric pattern, for the neighbours of each unknown
    let full = {
        let (mut rr, mut cc) = (Vec::new(), Vec::new());
        for j in 0..n {
            for &i in upper.col(j).0 {
                rr.push(i);
                cc.push(j);
                rr.push(j);
                cc.push(i);
            }
        }
        let ones = vec![1.0; rr.len()];
        Csc::from_triplets(n, n, &rr, &cc, &ones)
    };
    let mut mate = vec![usize::MAX; n];
    for p in (0..n).filter(|&p| zero_diagonal[p]) {
        if let Some(&u) = full
            .col(p)
            .0
            .iter()
            .find(|&&u| u != p && !zero_diagonal[u] && mate[u] == usize::MAX)
        {
            mate[u] = p;
            mate[p] = u;
        }
    }
    let mut node = vec![0usize; n];
    let mut members: Vec<(usize, Option<usize>)> = Vec::with_capacity(n);
    for i in 0..n {
        if mate[i] == usize::MAX {
            node[i] = members.len();
            members.push((i, None));
        } else if !zero_diagonal[i] {
            node[i] = members.len();
            node[mate[i]] = members.len();
            members.push((i, Some(mate[i])));
        }
    }
    let (mut rr, mut cc) = (Vec::new(), Vec::new());
    for j in 0..n {
        for &i in full.col(j).0 {
            rr.push(node[i]);
            cc.push(node[j]);
        }
    }
    let nn = members.len();
    let ones = vec![1.0; rr.len()];
    let compressed = Csc::from_triplets(nn, nn, &rr, &cc, &ones);
    let (cfwd, _) = order(&compressed)?;
    let mut fwd = Vec::with_capacity(n);
    for c in cfwd {
        let (first, second) = members[c];
        fwd.push(first);
        fwd.extend(second);
    }
    let mut inv = vec![0usize; n];
    for (i, &f) in fwd.iter().enumerate() {
        inv[f] = i;
    }
    Some((fwd, inv))
}

/// The pattern of `A + A^T`, upper triangle (values 1).
fn symmetric_upper_pattern(a: &Csc) -> Csc {
    let n = a.nrows;
    let (mut rr, mut cc) = (
        Vec::with_capacity(a.nnz() + n),
        Vec::with_capacity(a.nnz() + n),
    );
    for j in 0..n {
        rr.push(j);
        cc.push(j);
        for &i in a.col(j).0 {
            rr.push(i.min(j));
            cc.push(i.max(j));
        }
    }
    let ones = vec![1.0; rr.len()];
    Csc::from_triplets(n, n, &rr, &cc, &ones)
}

/// Factor a front's fully summed block `F11` with partial pivoting among
/// its rows, then `U12 = L11^-1 P F12`, `L21 = F21 U11^-1` and the Schur
/// complement `F22 -= L21 U12`. With `par` parallel the LU of `F11` uses
/// faer's parallel kernels, and the two triangular solves and the update,
/// whose columns (rows of `L21`) are independent, go half on each core from
/// [`PARALLEL_FRONT_ROWS`] rows below the block: each half sees the same
/// operations as on one core. `Err((j, why))` for a failed pivot `j`.
#[allow(clippy::too_many_arguments)]
fn partial_factor<T: Scalar>(
    mut f11: MatMut<'_, T>,
    mut f12: MatMut<'_, T>,
    mut f21: MatMut<'_, T>,
    f22: MatMut<'_, T>,
    perm: &mut [usize],
    perm_inv: &mut [usize],
    par: Par,
    stack: &mut MemStack,
) -> Result<(), (usize, &'static str)> {
    let k = f11.nrows();
    if k == 0 {
        return Ok(());
    }
    // the pivoting may only use the front's own rows: compare each pivot
    // with its column below, and refuse what cannot be stable
    lu_in_place(f11.rb_mut(), perm, perm_inv, par, stack, Default::default());
    for j in 0..k {
        let p = f11[(j, j)];
        if !(p.abs_val() > 0.0) || !p.is_finite_val() {
            return Err((j, "zero pivot"));
        }
    }
    let r = f12.ncols();
    if r == 0 {
        return Ok(());
    }
    let mut tmp = vec![T::from_f64(0.0); k];
    for t in 0..r {
        let mut col = f12.rb_mut().col_mut(t);
        for i in 0..k {
            tmp[i] = col[perm[i]];
        }
        for i in 0..k {
            col[i] = tmp[i];
        }
    }
    let halves = !matches!(par, Par::Seq) && r >= PARALLEL_FRONT_ROWS;
    let f11 = f11.rb();
    // U12 = L11^-1 (perm F12); L21 = F21 U11^-1, i.e. U11^T L21^T = F21^T
    let solves = |f12: MatMut<'_, T>, f21: MatMut<'_, T>| {
        faer::linalg::triangular_solve::solve_unit_lower_triangular_in_place(f11, f12, Par::Seq);
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            f11.transpose(),
            f21.transpose_mut(),
            Par::Seq,
        );
    };
    if halves {
        let h = r / 2;
        let (f12a, f12b) = f12.rb_mut().split_at_col_mut(h);
        let (f21a, f21b) = f21.rb_mut().split_at_row_mut(h);
        std::thread::scope(|scope| {
            scope.spawn(|| solves(f12b, f21b));
            solves(f12a, f21a);
        });
    } else {
        solves(f12.rb_mut(), f21.rb_mut());
    }
    // (squares: a square root per entry of L took 4 % of a 3-D solve)
    let big2 = f21
        .rb()
        .col_iter()
        .flat_map(|c| c.iter().map(|v| v.abs2_val()))
        .fold(0.0f64, f64::max);
    if !(big2 <= MAX_MULTIPLIER * MAX_MULTIPLIER) {
        return Err((0, "multiplier too large for a pivot inside the front"));
    }
    let (f21, f12) = (f21.rb(), f12.rb());
    let update = |f22: MatMut<'_, T>, f12: MatRef<'_, T>| {
        faer::linalg::matmul::matmul(f22, Accum::Add, f21, f12, T::from_f64(-1.0), Par::Seq);
    };
    if halves {
        let h = r / 2;
        let (f22a, f22b) = f22.split_at_col_mut(h);
        let (f12a, f12b) = f12.split_at_col(h);
        std::thread::scope(|scope| {
            scope.spawn(|| update(f22b, f12b));
            update(f22a, f12a);
        });
    } else {
        update(f22, f12);
    }
    Ok(())
}

/// Fronts with at least this many rows below their block split their
/// triangular solves and update over two cores (on the top of a
/// factorization's `FactorSplit`).
pub const PARALLEL_FRONT_ROWS: usize = 160;

/// One factorization counted in its pattern's [`Symbolic::factoring`] while
/// it lives: one alone gets both cores ([`FactorSplit`]); side by side (the
/// lanes of a spectrum factor the same pattern) each keeps one.
struct Running<'a> {
    count: &'a std::sync::atomic::AtomicUsize,
    alone: bool,
}

impl Running<'_> {
    fn enter(count: &std::sync::atomic::AtomicUsize) -> Running<'_> {
        let before = count.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        Running {
            count,
            alone: before == 0,
        }
    }
}

impl Drop for Running<'_> {
    fn drop(&mut self) {
        self.count.fetch_sub(1, std::sync::atomic::Ordering::SeqCst);
    }
}

/// Where a factorization writes its factors: the `L` and `U12` blocks and
/// the pivot rows of every supernode, disjoint ranges of three arrays, each
/// written by the one thread that factors that supernode.
struct Out<T> {
    l: *mut T,
    u: *mut T,
    piv: *mut usize,
}

// SAFETY: the threads of one factorization write disjoint ranges (see
// `Out`), and the arrays outlive the scope of those threads.
unsafe impl<T: Send> Sync for Out<T> {}

impl<T> Out<T> {
    fn new(l: &mut [T], u: &mut [T], piv: &mut [usize]) -> Out<T> {
        Out {
            l: l.as_mut_ptr(),
            u: u.as_mut_ptr(),
            piv: piv.as_mut_ptr(),
        }
    }

    /// # Safety
    /// No other live slice of `l` may overlap `a..b`, which must lie inside it.
    #[allow(clippy::mut_from_ref)]
    unsafe fn l(&self, a: usize, b: usize) -> &mut [T] {
        std::slice::from_raw_parts_mut(self.l.add(a), b - a)
    }

    /// # Safety
    /// As [`Out::l`], for `u`.
    #[allow(clippy::mut_from_ref)]
    unsafe fn u(&self, a: usize, b: usize) -> &mut [T] {
        std::slice::from_raw_parts_mut(self.u.add(a), b - a)
    }

    /// # Safety
    /// As [`Out::l`], for the pivot rows.
    #[allow(clippy::mut_from_ref)]
    unsafe fn piv(&self, a: usize, b: usize) -> &mut [usize] {
        std::slice::from_raw_parts_mut(self.piv.add(a), b - a)
    }
}

/// The contribution blocks the two parts below a [`FactorSplit`]'s cut
/// left on their stacks, for the top's fronts.
struct Below<'a, T> {
    part: &'a [u8],
    stacks: [&'a [T]; 2],
    cb_at: [&'a [usize]; 2],
}

impl<T> Below<'_, T> {
    /// The stack holding the contribution block of `c` and where on it,
    /// when `c` lies below the cut.
    fn of(&self, c: usize) -> Option<(&[T], usize)> {
        match self.part[c] {
            p @ (0 | 1) => Some((self.stacks[p as usize], self.cb_at[p as usize][c])),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::{c64, Mat};

    /// The pool keeps at most its count of each kind and at most
    /// [`Pool::BYTES_MAX`] in all; `clear` frees it.
    #[test]
    fn the_pool_holds_its_counts_within_its_bytes() {
        let pool = Pool::default();
        let half = Pool::BYTES_MAX / 2;
        pool.put(1u8, half, 2);
        pool.put(2u8, half, 2);
        pool.put(3u8, 1, 2); // a third of the kind: not kept
        pool.put(4u16, 1, 2); // over the bytes: not kept
        assert_eq!(pool.take::<u16>(), None);
        let mut got = [pool.take::<u8>(), pool.take::<u8>(), pool.take::<u8>()];
        got.sort();
        assert_eq!(got, [None, Some(1), Some(2)]);
        pool.put(5u16, Pool::BYTES_MAX + 1, 2); // larger than the pool
        assert_eq!(pool.take::<u16>(), None);
        pool.put(6u16, 8, 2);
        pool.clear();
        assert_eq!(pool.take::<u16>(), None);
    }

    /// A nonsymmetric matrix on the pattern of a 2-D grid Laplacian with
    /// a zero-diagonal block coupled to it (a small saddle point), against
    /// the dense LU: plain and transposed, one and several columns, real and
    /// complex.
    #[test]
    fn agrees_with_the_dense_lu() {
        let (a, nu) = saddle_like(13, 11);
        let n = a.nrows;
        let zero: Vec<bool> = (0..n).map(|j| j >= nu).collect();
        let sym = Symbolic::new(&a, Some(&zero)).unwrap();
        assert!(Symbolic::new(&a, None).is_ok());
        let num = sym.factor(&a.vals).unwrap();
        assert!(num.backward_error(&sym, &a, &a.vals) < 1e-15);
        let dense = a.to_dense();
        let dlu = dense.partial_piv_lu();
        use faer::linalg::solvers::Solve;
        for nc in [1usize, 2, 5] {
            let b = Mat::<f64>::from_fn(n, nc, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            for transpose in [false, true] {
                let mut x = b.clone();
                sym.solve_in_place(&num, transpose, x.as_mut());
                let want = if transpose {
                    dense.transpose().to_owned().partial_piv_lu().solve(&b)
                } else {
                    dlu.solve(&b)
                };
                let d = (&x - &want).norm_l2() / want.norm_l2();
                assert!(d < 1e-12, "{nc} columns, transpose {transpose}: {d:.1e}");
            }
        }
        // complex values: a q M-like term on the diagonal of the first block
        let q = c64::new(-0.3, 1.7);
        let vc: Vec<c64> = (0..a.ncols)
            .flat_map(|j| {
                a.col(j)
                    .0
                    .iter()
                    .zip(a.col(j).1)
                    .map(move |(&i, &v)| (i, j, v))
            })
            .map(|(i, j, v)| {
                if i == j && i < nu {
                    c64::new(v, 0.0) + q
                } else {
                    c64::new(v, 0.0)
                }
            })
            .collect();
        let numc = sym.factor(&vc).unwrap();
        let b = Mat::<c64>::from_fn(n, 3, |i, j| {
            c64::new((i % 5) as f64, j as f64 - (i % 3) as f64)
        });
        for transpose in [false, true] {
            let mut x = b.clone();
            sym.solve_in_place(&numc, transpose, x.as_mut());
            let mut r = b.clone();
            for j in 0..n {
                let (ri, _) = a.col(j);
                for (k, &i) in (a.colptr[j]..).zip(ri) {
                    let (row, col) = if transpose { (j, i) } else { (i, j) };
                    for c in 0..3 {
                        let sub = vc[k] * x[(col, c)];
                        r[(row, c)] -= sub;
                    }
                }
            }
            assert!(
                r.norm_l2() < 1e-12 * b.norm_l2(),
                "complex, transpose {transpose}: {:.1e}",
                r.norm_l2()
            );
        }
    }

    /// Columns solved together in groups (4 + 3 of 7, real and complex,
    /// plain and transposed) get each the numbers it gets alone, to the last
    /// bit, and those agree with the dense LU.
    #[test]
    fn grouped_columns_equal_single_ones() {
        let (a, nu) = saddle_like(17, 13);
        let n = a.nrows;
        let zero: Vec<bool> = (0..n).map(|j| j >= nu).collect();
        let sym = Symbolic::new(&a, Some(&zero)).unwrap();
        let num = sym.factor(&a.vals).unwrap();
        let dense = a.to_dense();
        use faer::linalg::solvers::Solve;
        let nc = 7;
        let b = Mat::<f64>::from_fn(n, nc, |i, j| ((i * 5 + j * 11) % 13) as f64 - 6.0);
        for transpose in [false, true] {
            let mut x = b.clone();
            sym.solve_in_place(&num, transpose, x.as_mut());
            for c in 0..nc {
                let mut one = b.as_ref().subcols(c, 1).to_owned();
                sym.solve_in_place(&num, transpose, one.as_mut());
                assert!(
                    (0..n).all(|i| one[(i, 0)] == x[(i, c)]),
                    "column {c}, transpose {transpose}: grouped differs from alone"
                );
            }
            let want = if transpose {
                dense.transpose().to_owned().partial_piv_lu().solve(&b)
            } else {
                dense.partial_piv_lu().solve(&b)
            };
            let d = (&x - &want).norm_l2() / want.norm_l2();
            assert!(d < 1e-12, "transpose {transpose}: {d:.1e}");
        }
        let vc: Vec<c64> = a
            .vals
            .iter()
            .enumerate()
            .map(|(k, &v)| c64::new(v, 0.1 * (k % 3) as f64))
            .collect();
        let numc = sym.factor(&vc).unwrap();
        let bc = Mat::<c64>::from_fn(n, 5, |i, j| {
            c64::new((i % 7) as f64 - 3.0, (j + i % 2) as f64)
        });
        for transpose in [false, true] {
            let mut x = bc.clone();
            sym.solve_in_place(&numc, transpose, x.as_mut());
            for c in 0..5 {
                let mut one = bc.as_ref().subcols(c, 1).to_owned();
                sym.solve_in_place(&numc, transpose, one.as_mut());
                assert!(
                    (0..n).all(|i| one[(i, 0)] == x[(i, c)]),
                    "complex column {c}, transpose {transpose}: grouped differs from alone"
                );
            }
            // the residual in the complex matrix
            let mut r = bc.clone();
            for j in 0..n {
                let (ri, _) = a.col(j);
                for (k, &i) in (a.colptr[j]..).zip(ri) {
                    let (row, col) = if transpose { (j, i) } else { (i, j) };
                    for c in 0..5 {
                        let sub = vc[k] * x[(col, c)];
                        r[(row, c)] -= sub;
                    }
                }
            }
            assert!(
                r.norm_l2() < 1e-12 * bc.norm_l2(),
                "complex residual {:.1e}",
                r.norm_l2()
            );
        }
    }

    /// A nonsymmetric matrix on the pattern of an `nx x ny` grid Laplacian
    /// (the first `nu` unknowns) with a zero-diagonal block coupled to it,
    /// and `nu`.
    /// Both orderings factor the saddle point to the dense LU's accuracy;
    /// the automatic choice is the one with the smaller factor; on a 2-D grid
    /// of 61 x 61 nested dissection stores fewer entries than AMD (the
    /// asymptotic `n log n` against AMD's larger fill on grids).
    #[cfg(feature = "metis")]
    #[test]
    fn the_automatic_ordering_is_the_one_with_the_smaller_factor() {
        let (a, nu) = saddle_like(61, 61);
        let zero: Vec<bool> = (0..a.nrows).map(|j| j >= nu).collect();
        let b = Mat::<f64>::from_fn(a.nrows, 1, |i, _| ((i * 7) % 11) as f64 - 5.0);
        let mut len = Vec::new();
        for choice in [Choice::Amd, Choice::NestedDissection, Choice::Auto] {
            let sym = Symbolic::with_choice(&a, Some(&zero), choice).unwrap();
            let num = sym.factor(&a.vals).unwrap();
            assert!(num.backward_error(&sym, &a, &a.vals) < 1e-14, "{choice:?}");
            let mut x = b.clone();
            sym.solve_in_place(&num, false, x.as_mut());
            let r = a.mul(false, x.as_ref()) - &b;
            assert!(r.norm_l2() < 1e-12 * b.norm_l2(), "{choice:?}");
            len.push((sym.factor_len(), sym.ordering()));
        }
        eprintln!(
            "factor entries: AMD {}, METIS {}, auto {} ({})",
            len[0].0, len[1].0, len[2].0, len[2].1
        );
        assert_eq!((len[0].1, len[1].1), ("AMD", "METIS"));
        assert_eq!(len[2].0, len[0].0.min(len[1].0));
        assert!(len[1].0 < len[0].0, "{len:?}");
    }

    fn saddle_like(nx: usize, ny: usize) -> (Csc, usize) {
        let nu = nx * ny;
        let np = (nx / 2) * (ny / 2);
        let n = nu + np;
        let (mut rr, mut cc, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        let id = |i: usize, j: usize| i + nx * j;
        let mut push = |r: usize, c: usize, v: f64| {
            rr.push(r);
            cc.push(c);
            vv.push(v);
        };
        for j in 0..ny {
            for i in 0..nx {
                push(id(i, j), id(i, j), 4.5 + (i % 3) as f64);
                if i + 1 < nx {
                    push(id(i, j), id(i + 1, j), -1.0 + 0.3 * (j % 2) as f64);
                    push(id(i + 1, j), id(i, j), -1.4);
                }
                if j + 1 < ny {
                    push(id(i, j), id(i, j + 1), -0.8);
                    push(id(i, j + 1), id(i, j), -1.1 - 0.1 * (i % 4) as f64);
                }
            }
        }
        for pj in 0..ny / 2 {
            for pi in 0..nx / 2 {
                let p = nu + pi + (nx / 2) * pj;
                for (di, dj, v) in [(0, 0, 1.0), (1, 0, -0.5), (0, 1, 0.7), (1, 1, -1.2)] {
                    let u = id(2 * pi + di, 2 * pj + dj);
                    push(u, p, v);
                    push(p, u, v);
                }
            }
        }
        (Csc::from_triplets(n, n, &rr, &cc, &vv), nu)
    }

    /// A nonsymmetric 3-D grid operator (convection-diffusion-like, 7-point)
    /// of `g^3` unknowns: nested dissection gives it large separators.
    fn grid3d(g: usize) -> Csc {
        let n = g * g * g;
        let id = |i: usize, j: usize, k: usize| i + g * (j + g * k);
        let (mut rr, mut cc, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..g {
            for j in 0..g {
                for i in 0..g {
                    let a = id(i, j, k);
                    rr.push(a);
                    cc.push(a);
                    vv.push(6.5 + (i % 3) as f64 * 0.1);
                    // the next neighbour along x, y, z (where there is one),
                    // with the coefficients of the edge in both directions
                    let next = [
                        (i + 1 < g, id(i + 1, j, k), -1.3, -0.7),
                        (j + 1 < g, id(i, j + 1, k), -0.9, -1.1),
                        (k + 1 < g, id(i, j, k + 1), -1.2, -0.8),
                    ];
                    for (_, b, up, down) in next.into_iter().filter(|t| t.0) {
                        rr.extend([a, b]);
                        cc.extend([b, a]);
                        vv.extend([up + 0.01 * (j % 5) as f64, down]);
                    }
                }
            }
        }
        Csc::from_triplets(n, n, &rr, &cc, &vv)
    }

    /// The factorization on two cores (two parts of the tree side by
    /// side, the top with split kernels) gives the factors of the one on
    /// one core, real and complex, and solves with them.
    #[test]
    fn two_core_factorization_equals_one_core() {
        let a = grid3d(26);
        let sym = Symbolic::with_choice(&a, None, Choice::Auto).unwrap();
        let split = sym.factor_split.as_ref().expect("a cut for a 3-D grid");
        assert!(!split.top.is_empty() && !split.parts[0].is_empty() && !split.parts[1].is_empty());
        let one = sym.factor_as(&a.vals, false).unwrap();
        let two = sym.factor_as(&a.vals, true).unwrap();
        assert_eq!(one.piv, two.piv);
        let diff = |x: &[f64], y: &[f64]| {
            x.iter()
                .zip(y)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
                / x.iter().map(|a| a.abs()).fold(0.0, f64::max)
        };
        assert!(diff(&one.l, &two.l) == 0.0 && diff(&one.u, &two.u) == 0.0);
        let be = two.backward_error(&sym, &a, &a.vals);
        assert!(be < 1e-14, "{be:.1e}");
        let vc: Vec<c64> = a
            .vals
            .iter()
            .enumerate()
            .map(|(i, &v)| c64::new(v, 0.1 * (i % 3) as f64))
            .collect();
        let one = sym.factor_as(&vc, false).unwrap();
        let two = sym.factor_as(&vc, true).unwrap();
        assert_eq!(one.piv, two.piv);
        let d = one
            .l
            .iter()
            .zip(&two.l)
            .chain(one.u.iter().zip(&two.u))
            .map(|(a, b)| (*a - *b).abs_val())
            .fold(0.0, f64::max);
        assert!(d == 0.0, "{d:.1e}");
        let be = two.backward_error(&sym, &a, &vc);
        assert!(be < 1e-14, "{be:.1e}");
    }

    /// The permuted columns of `b`, one after the other (a solve's work).
    fn work<T: Scalar>(sym: &Symbolic, b: &Mat<T>) -> Vec<T> {
        (0..b.ncols())
            .flat_map(|c| sym.fwd.iter().map(move |&f| b[(f, c)]))
            .collect()
    }

    /// The solve over all supernodes in order, on one core, without the cut.
    fn plain<T: Scalar>(sym: &Symbolic, num: &Numeric<T>, transpose: bool, w: &mut [T]) {
        let mut ws = sym.solve_workspace();
        let (forward, backward) = sym.passes::<T>(transpose);
        forward(sym, num, w, &mut ws, &sym.all);
        backward(sym, num, w, &mut ws, &sym.all);
    }

    /// The largest entry of `x - y` relative to the largest of `y`.
    fn max_rel<T: Scalar>(x: &[T], y: &[T]) -> f64 {
        let d = x
            .iter()
            .zip(y)
            .map(|(a, b)| (*a - *b).abs_val())
            .fold(0.0, f64::max);
        d / y.iter().map(|v| v.abs_val()).fold(0.0, f64::max)
    }

    /// The solve with the tree cut over two cores gives the solve on one
    /// core (to rounding: only the order of the top's updates differs), the
    /// cut is one (every supernode in one place, no part's parent in the
    /// other part), and it is balanced.
    #[test]
    fn split_solves_agree_with_one_core() {
        let (a, nu) = saddle_like(41, 37);
        let n = a.nrows;
        let zero: Vec<bool> = (0..n).map(|j| j >= nu).collect();
        let sym = Symbolic::new(&a, Some(&zero)).unwrap();
        let split = sym.split.as_ref().expect("a grid's tree has two halves");
        let ns = sym.n_supernodes();
        let mut place = vec![usize::MAX; ns];
        for (p, nodes) in [&split.parts[0], &split.parts[1], &split.top]
            .into_iter()
            .enumerate()
        {
            for &s in nodes {
                assert_eq!(place[s], usize::MAX, "supernode {s} twice");
                place[s] = p;
            }
        }
        assert!(place.iter().all(|&p| p < 3));
        let size = |nodes: &[usize]| -> usize {
            nodes
                .iter()
                .map(|&s| sym.l_ptr[s + 1] - sym.l_ptr[s] + sym.u_ptr[s + 1] - sym.u_ptr[s])
                .sum()
        };
        let (p0, p1, top) = (
            size(&split.parts[0]),
            size(&split.parts[1]),
            size(&split.top),
        );
        assert!(
            p0.max(p1) + top < (p0 + p1 + top) * 3 / 4,
            "{p0} {p1} {top}"
        );
        for s in 0..ns {
            if let Some(&row) = sym.rows_of(s).first() {
                let parent = (0..ns)
                    .find(|&t| (sym.begin[t]..sym.begin[t + 1]).contains(&row))
                    .unwrap();
                let (p, pp) = (place[s], place[parent]);
                assert!(
                    pp == p || pp == 2,
                    "{s} in {p}, its parent {parent} in {pp}"
                );
                assert!(p != 2 || pp == 2, "top {s} under {parent} in {pp}");
            }
        }
        let num = sym.factor(&a.vals).unwrap();
        for nc in [1usize, 3] {
            let b = Mat::<f64>::from_fn(n, nc, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            for transpose in [false, true] {
                let (mut w, mut want) = (work(&sym, &b), work(&sym, &b));
                sym.solve_cut(&num, transpose, &mut w, split, true);
                plain(&sym, &num, transpose, &mut want);
                let d = max_rel(&w, &want);
                assert!(d <= 1e-13, "{nc} columns, transpose {transpose}: {d:.1e}");
                // one core along the cut: the same to the last bit
                let mut one = work(&sym, &b);
                sym.solve_one_core(&num, transpose, &mut one);
                assert!(
                    one == w,
                    "{nc} columns, transpose {transpose}: one core differs"
                );
                // the public solve (the cut where there are two cores) solves
                let mut x = b.clone();
                sym.solve_in_place(&num, transpose, x.as_mut());
                let r = &a.mul(transpose, x.as_ref()) - &b;
                assert!(r.norm_l2() < 1e-12 * b.norm_l2());
            }
        }
        let vc: Vec<c64> = a.vals.iter().map(|&v| c64::new(v, 0.1 * v)).collect();
        let numc = sym.factor(&vc).unwrap();
        let b = Mat::<c64>::from_fn(n, 1, |i, _| c64::new((i % 5) as f64, (i % 3) as f64));
        for transpose in [false, true] {
            let (mut w, mut want) = (work(&sym, &b), work(&sym, &b));
            sym.solve_cut(&numc, transpose, &mut w, split, true);
            plain(&sym, &numc, transpose, &mut want);
            let d = max_rel(&w, &want);
            assert!(d <= 1e-13, "complex, transpose {transpose}: {d:.1e}");
        }
    }

    /// A system below [`PARALLEL_SOLVE_MIN_N`] with several columns: half of
    /// them on each core gives what one column at a time gives, to the
    /// last bit, real and complex, plain and transposed.
    #[test]
    fn column_halves_agree_with_single_columns() {
        let (a, nu) = saddle_like(50, 44);
        let n = a.nrows;
        assert!((PARALLEL_COLUMNS_MIN_N..PARALLEL_SOLVE_MIN_N).contains(&n));
        let zero: Vec<bool> = (0..n).map(|j| j >= nu).collect();
        let sym = Symbolic::new(&a, Some(&zero)).unwrap();
        let num = sym.factor(&a.vals).unwrap();
        let vc: Vec<c64> = a.vals.iter().map(|&v| c64::new(v, 0.1 * v)).collect();
        let numc = sym.factor(&vc).unwrap();
        for nc in [2usize, 7] {
            for transpose in [false, true] {
                let b = Mat::<f64>::from_fn(n, nc, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
                let x = halves_and_singles(&sym, &num, transpose, &b, "real");
                let r = &a.mul(transpose, x.as_ref()) - &b;
                assert!(r.norm_l2() < 1e-12 * b.norm_l2());
                let bc = Mat::<c64>::from_fn(n, nc, |i, j| {
                    c64::new((i % 5) as f64 + j as f64, (i % 3) as f64)
                });
                halves_and_singles(&sym, &numc, transpose, &bc, "complex");
            }
        }
    }

    /// The solve of all columns of `b` at once, checked column by column
    /// against one solve per column (the same to the last bit).
    fn halves_and_singles<T: Scalar + PartialEq>(
        sym: &Symbolic,
        num: &Numeric<T>,
        transpose: bool,
        b: &Mat<T>,
        what: &str,
    ) -> Mat<T> {
        let mut x = b.clone();
        sym.solve_in_place(num, transpose, x.as_mut());
        for j in 0..b.ncols() {
            let mut xj = b.as_ref().subcols(j, 1).to_owned();
            sym.solve_in_place(num, transpose, xj.as_mut());
            assert!(
                xj.col(0) == x.col(j),
                "{what}, column {j} of {}, transpose {transpose}",
                b.ncols()
            );
        }
        x
    }
}
