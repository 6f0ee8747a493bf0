//! How RADI picks its shifts: Penzl's shifts cycled, or residual Hamiltonian
//! shifts (Benner, Bujanović, Kürschner, Saak, Numer. Math. 2018, Sec. 4.3),
//! one per step, reusing a shift already factorized when it is close enough.
//!
//! RADI's step at `σ` solves with the closed loop `F = op(A) - K^T Bq^T`; the
//! rest of the equation after it is the Riccati equation for the increment,
//!
//! ```text
//!   F Δ M + M Δ F^T - M Δ Bq Bq^T Δ M + R R^T = 0,
//! ```
//!
//! whose Hamiltonian pencil is `([[F^T, Bq Bq^T], [R R^T, -F]], diag(M, M))`.
//! Projected onto the span `U` (orthonormal) of the newest columns of the
//! solution factor (`history` of them; at the start, of `R_0`) it is a small
//! dense pencil. Its stable eigenvalues are those of the projected next closed
//! loop; of their eigenvectors `[x; y]` (`y = -Δ x`), the one with the largest
//! `||y||^2 / |x^H M̃ y|` marks the direction where the increment is largest,
//! and its eigenvalue is the next shift.
//!
//! Every distinct shift costs a factorization, which on a large saddle point
//! costs tens of the block solves a step needs. So a proposed shift within
//! `reuse` (relative) of a shift already used is replaced by it: the
//! factorization is cached, and a shift near the ideal one does nearly as
//! well. `reuse = 0` takes every proposal as it is (what M-M.E.S.S. does).
//! The memory budget bounds how many factorizations are kept: a new shift
//! takes the place of the least recently used one, and a shift evicted is
//! factored again only when no cached shift is within [`REFACTOR_REACH`]
//! times `reuse` of the proposal (else the nearest cached one serves), so
//! the budget causes few refactorizations and never a shift far from the
//! proposal (a shift a factor of 400 off the proposal, as the nearest cached
//! one may be, can take tens of steps for what the proposal does in one).

use crate::error::Result;
use crate::operator::{Operator, Trans};
use faer::{c64, Mat};
use std::collections::VecDeque;

/// A shift once evicted is factored again when the nearest cached shift is
/// farther than this many times `reuse` from the proposal.
pub const REFACTOR_REACH: f64 = 2.0;

/// Which shifts RADI uses.
#[derive(Clone, Debug, PartialEq)]
pub enum RadiShiftRule {
    /// The given shifts (Penzl's), cycled; a complex one with its conjugate.
    Cycle,
    /// Residual Hamiltonian shifts, projected onto the newest `history`
    /// columns of the solution factor (`history = 0`: six times the columns
    /// of the residual factor), with reuse of a cached shift within `reuse`.
    Hamiltonian { history: usize, reuse: f64 },
}

impl Default for RadiShiftRule {
    fn default() -> Self {
        RadiShiftRule::Hamiltonian {
            history: 0,
            reuse: 1.2,
        }
    }
}

/// A block of new solution-factor columns with its products by `op(A)` and
/// `M` (computed once, when the block is recorded).
struct Block {
    v: Mat<f64>,
    av: Mat<f64>,
    mv: Mat<f64>,
}

/// The shift of each RADI step.
pub struct ShiftChooser {
    rule: RadiShiftRule,
    cycle: Vec<c64>,
    next_in_cycle: usize,
    /// Newest columns of the solution factor, oldest block first.
    blocks: VecDeque<Block>,
    /// Shifts used so far (upper member of a pair), each a factorization.
    used: Vec<c64>,
    /// Shifts factorized before this run (an earlier λ): candidates for reuse.
    prior: Vec<c64>,
    /// Per step taken: whether its shift was a reused one in place of the
    /// proposal, and `||R||_F^2` of the residual factor it started from.
    steps: Vec<(bool, f64)>,
    /// The shift of the last step, and how many steps in a row took it
    /// again without a proposal ([`STEADY_SKIPS`]).
    last: Option<c64>,
    skipped: usize,
}

/// A reused shift that works is taken again without a proposal: when the
/// last two steps took cached shifts in place of their proposals and the
/// last one cut `||R||_F^2` by at least the factor `STEADY_FALL`, the next
/// step takes the last one's shift again, at most `STEADY_SKIPS` steps in a row
/// (then a proposal is computed, as after any step that cut less). The
/// proposal (a dense eigenproblem of twice the history's columns, 84 x 84
/// on the Re 300 data) was 14 % of a RADI run there, and nearly every one
/// went to the same cached shift.
const STEADY_SKIPS: usize = 2;
const STEADY_FALL: f64 = 0.7;

/// Reused shifts that stall are given up: when each of the last
/// `STALL_STEPS` steps took a reused shift in place of its proposal and the
/// residual (`||R||_F^2`) fell by less than the factor `STALL_FALL` over
/// them, the next step takes its own proposal (one new factorization). A
/// cached shift near the proposal is cheap while it works; on advective 3-D
/// spectra one kept being chosen for hundreds of steps at a few per cent
/// each (docs/benchmarks.md, "3-D saddle points").
const STALL_STEPS: usize = 3;
const STALL_FALL: f64 = 0.5;

impl ShiftChooser {
    /// `cycle`: Penzl's shifts (upper members of pairs, `Re < 0`): the rule
    /// `Cycle` uses them, `Hamiltonian` falls back to them when the projected
    /// pencil offers no stable eigenvalue.
    /// `prior`: shifts factorized before (for an earlier λ), reused like
    /// Penzl's.
    pub fn new(rule: RadiShiftRule, cycle: Vec<c64>, prior: Vec<c64>) -> Self {
        ShiftChooser {
            rule,
            cycle,
            next_in_cycle: 0,
            blocks: VecDeque::new(),
            used: Vec::new(),
            prior,
            steps: Vec::new(),
            last: None,
            skipped: 0,
        }
    }

    /// The last two steps reused cached shifts in place of their
    /// proposals, the last one cut the residual well, and fewer than
    /// [`STEADY_SKIPS`] steps in a row skipped the proposal: the last
    /// step's shift. (Requiring the same shift in both steps, tried
    /// 2026-12-24, gave 102, 112, 65 and 151 steps on Re 300, its filter
    /// equation, the reactor and the 11 427-unknown 3-D bundle against 101,
    /// 114, 71 and 149, with 1-2 more factorizations on three of them.)
    fn steady(&self, now: f64) -> Option<c64> {
        let n = self.steps.len();
        (n >= 2
            && self.steps[n - 2..].iter().all(|s| s.0)
            && now <= STEADY_FALL * self.steps[n - 1].1
            && self.skipped < STEADY_SKIPS)
            .then_some(self.last)
            .flatten()
    }

    /// The last steps reused shifts without progress (see [`STALL_STEPS`]).
    fn stalled(&self, now: f64) -> bool {
        let n = self.steps.len();
        n >= STALL_STEPS
            && self.steps[n - STALL_STEPS..].iter().all(|s| s.0)
            && now > STALL_FALL * self.steps[n - STALL_STEPS].1
    }

    /// The distinct shifts used, in order of first use.
    pub fn used(&self) -> &[c64] {
        &self.used
    }

    /// How many distinct shifts were used.
    pub fn distinct(&self) -> usize {
        self.used.len()
    }

    /// The next shift (`Re < 0`, `Im >= 0`) for the closed loop of `kt` and
    /// the residual factor `r`.
    pub fn next<O: Operator>(
        &mut self,
        op: &O,
        trans: Trans,
        bq: &Mat<f64>,
        kt: &Mat<f64>,
        r: &Mat<f64>,
    ) -> Result<c64> {
        let now = r.squared_norm_l2();
        if let (RadiShiftRule::Hamiltonian { .. }, Some(c)) = (&self.rule, self.steady(now)) {
            if op.is_cached(c) {
                self.skipped += 1;
                self.steps.push((true, now));
                return Ok(c);
            }
        }
        self.skipped = 0;
        let proposal = match self.rule {
            RadiShiftRule::Cycle => None,
            RadiShiftRule::Hamiltonian { .. } => {
                let space = if self.blocks.is_empty() {
                    Block {
                        v: r.clone(),
                        av: op.mul_a(trans, r.as_ref()),
                        mv: op.mul_m(r.as_ref()),
                    }
                } else {
                    let cat = |f: fn(&Block) -> &Mat<f64>| {
                        crate::algebra::sparse::hcat_all(self.blocks.iter().map(|b| f(b).as_ref()))
                    };
                    Block {
                        v: cat(|b| &b.v),
                        av: cat(|b| &b.av),
                        mv: cat(|b| &b.mv),
                    }
                };
                hamiltonian_shift(&space, bq, kt, r)
            }
        };
        let q = match proposal {
            Some(q) if self.stalled(now) => {
                self.steps.push((false, now));
                q
            }
            Some(q) => {
                let c = self.reuse(q, op);
                self.steps.push((c != q, now));
                c
            }
            None => {
                self.steps.push((false, now));
                let q = self.cycle[self.next_in_cycle % self.cycle.len()];
                self.next_in_cycle += 1;
                q
            }
        };
        if !self.used.contains(&q) {
            self.used.push(q);
        }
        self.last = Some(q);
        Ok(q)
    }

    /// Record the real basis `v` of a step's new solution-factor columns
    /// and `mv = M v` (the step has it).
    pub fn record<O: Operator>(
        &mut self,
        op: &O,
        trans: Trans,
        v: Mat<f64>,
        mv: Mat<f64>,
        residual_columns: usize,
    ) {
        let RadiShiftRule::Hamiltonian { history, .. } = self.rule else {
            return;
        };
        let keep = if history == 0 {
            6 * residual_columns
        } else {
            history
        };
        let av = op.mul_a(trans, v.as_ref());
        self.blocks.push_back(Block { v, av, mv });
        while self.blocks.len() > 1 && self.blocks.iter().map(|b| b.v.ncols()).sum::<usize>() > keep
        {
            self.blocks.pop_front();
        }
    }

    /// The shift to use for the proposal `q`: the candidate nearest to it
    /// (Penzl's shifts, those of earlier runs and those used so far) when
    /// within `reuse` (distance `|ln c - ln q|`, so relative in modulus and
    /// angle alike), else `q` itself. With the memory budget full
    /// ([`Operator::room`]), a new shift still gets its factorization (the
    /// least recently used one gives way), but a shift factored before and
    /// evicted since is factored again only when the nearest cached shift is
    /// farther than [`REFACTOR_REACH`] `reuse` from `q`; else that cached
    /// shift serves. So the budget bounds the memory and costs few
    /// refactorizations, and no proposal is served by a shift far from it.
    fn reuse<O: Operator>(&self, q: c64, op: &O) -> c64 {
        let RadiShiftRule::Hamiltonian { reuse, .. } = self.rule else {
            return q;
        };
        let d = |c: c64| (c.ln() - q.ln()).norm();
        let nearest = |keep: &dyn Fn(c64) -> bool| {
            self.cycle
                .iter()
                .chain(self.prior.iter())
                .chain(self.used.iter())
                .copied()
                .filter(|&c| keep(c))
                .map(|c| (c, d(c)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        let cached = nearest(&|c| op.is_cached(c));
        if let Some((c, dist)) = cached {
            if dist <= reuse {
                return c;
            }
        }
        let pick = nearest(&|_| true)
            .filter(|&(_, dist)| dist <= reuse)
            .map_or(q, |(c, _)| c);
        let evicted = self.used.contains(&pick) && !op.is_cached(pick);
        if evicted && op.room().of(pick.im != 0.0) == 0 {
            if let Some((c, dist)) = cached {
                if dist <= REFACTOR_REACH * reuse {
                    return c;
                }
            }
        }
        pick
    }
}

/// The residual Hamiltonian shift (module docs) on the span of `space.v`,
/// or `None` when the projected pencil has no stable eigenvalue.
///
/// The orthonormal basis is `U = X W` with `W = V Λ^{-1/2}` from the Gram
/// matrix `X^T X = V Λ V^T` (directions below `1e-12` of the largest
/// dropped), so every projection is a small product with `X^T` and `W`:
/// `F̃ = W^T X^T (op(A) X - K^T Bq^T X) W`, `M̃ = W^T X^T M X W`.
fn hamiltonian_shift(space: &Block, bq: &Mat<f64>, kt: &Mat<f64>, r: &Mat<f64>) -> Option<c64> {
    let x = &space.v;
    let w = gram_basis(x)?;
    let l = w.ncols();
    let xt = x.transpose();
    let xtk = xt * kt;
    let btx = bq.transpose() * x;
    let ft = w.transpose() * ((xt * &space.av - &xtk * &btx) * &w);
    let mt = w.transpose() * ((xt * &space.mv) * &w);
    let bt = w.transpose() * (xt * bq);
    let rt = w.transpose() * (xt * r);
    let bb = &bt * bt.transpose();
    let rr = &rt * rt.transpose();
    // diag(M̃, M̃)^-1 [[F̃^T, B̃ B̃^T], [R̃ R̃^T, -F̃]]
    let h = Mat::from_fn(2 * l, 2 * l, |i, j| match (i < l, j < l) {
        (true, true) => ft[(j, i)],
        (true, false) => bb[(i, j - l)],
        (false, true) => rr[(i - l, j)],
        (false, false) => -ft[(i - l, j - l)],
    });
    let mlu = mt.partial_piv_lu();
    let top = faer::linalg::solvers::Solve::solve(&mlu, h.as_ref().subrows(0, l));
    let bottom = faer::linalg::solvers::Solve::solve(&mlu, h.as_ref().subrows(l, l));
    let g = Mat::from_fn(2 * l, 2 * l, |i, j| {
        if i < l {
            top[(i, j)]
        } else {
            bottom[(i - l, j)]
        }
    });
    let eig = g.eigen().ok()?;
    let (s, vecs) = (eig.S(), eig.U());
    let mtc = crate::operator::to_complex(mt.as_ref());
    let mut best: Option<(c64, f64)> = None;
    for i in 0..2 * l {
        let lam = s[i];
        if !(lam.re < 0.0) || !lam.re.is_finite() || !lam.im.is_finite() {
            continue;
        }
        let x = vecs.col(i).subrows(0, l);
        let y = vecs.col(i).subrows(l, l);
        let my = &mtc * y;
        let xmy: c64 = x.adjoint() * &my;
        let xmy = xmy.norm();
        let yy = y.squared_norm_l2();
        let tau = if xmy > 0.0 { yy / xmy } else { f64::INFINITY };
        if best.is_none_or(|(_, t)| tau > t) {
            best = Some((lam, tau));
        }
    }
    best.map(|(lam, _)| {
        if lam.im.abs() <= 1e-8 * lam.norm() {
            c64::new(lam.re, 0.0)
        } else {
            c64::new(lam.re, lam.im.abs())
        }
    })
}

/// `W` with `X W` orthonormal (Gram matrix eigen-decomposition, directions
/// below `1e-12` of the largest dropped); `None` for an empty `X`.
fn gram_basis(x: &Mat<f64>) -> Option<Mat<f64>> {
    let g = x.transpose() * x;
    let e = g.as_ref().self_adjoint_eigen(faer::Side::Lower).ok()?;
    let (s, v) = (e.S(), e.U());
    let k = g.nrows();
    let top = (0..k).map(|i| s[i]).fold(0.0, f64::max);
    if !(top > 0.0) || !top.is_finite() {
        return None;
    }
    let keep: Vec<usize> = (0..k).filter(|&i| s[i] > 1e-12 * top).collect();
    Some(Mat::from_fn(k, keep.len(), |i, j| {
        v[(i, keep[j])] / s[keep[j]].sqrt()
    }))
}
