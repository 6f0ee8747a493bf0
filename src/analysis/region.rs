//! Where the unstable eigenvalues of a pencil can be: a search region derived
//! from the pencil itself, not a constant.
//!
//! A finite eigenvalue `λ` of `(T, M)` on the hidden manifold has an
//! eigenvector `x` with `G~^T x = 0`, so `λ = x^H T x / x^H M x` lies in the
//! numerical range `W` of the projected pencil `(Θ^T T Θ, Θ^T M Θ)` (seed
//! paper, eq. 2.14). Write `T = H + S` with `H = (T + T^T)/2` symmetric and
//! `S = (T - T^T)/2` skew: `Re λ = x^H H x / x^H M x` and
//! `Im λ = x^H (-i S) x / x^H M x`, two Hermitian forms. For every `μ >= 0`
//!
//! ```text
//! Im λ + μ Re λ <= β(μ) = λ_max(μ H - i S, M) on the manifold,
//! ```
//!
//! so an eigenvalue with `Re λ >= 0` (and, the pencil being real, `Im λ >= 0`
//! for its upper member) lies in the triangle-like polygon
//! `{0 <= Re, 0 <= Im, Im + μ_j Re <= β(μ_j)}`. `β` is convex in `μ` with
//! slope `Re` of the maximizing vector (the Rayleigh quotient of `H` at the
//! top eigenvector), and by the convexity of the joint numerical range of two
//! Hermitian forms (Hausdorff-Toeplitz) `min_μ β(μ)` is exactly the largest
//! `Im` of `W ∩ {Re >= 0}`: the tightest bound of this kind.
//!
//! `β(μ)` is estimated by Lanczos on the `M`-self-adjoint operator
//! `M^-1 Π (μ H - i S)` (constrained mass solves only: no shifted
//! factorization), with full reorthogonalization. Lanczos approaches the
//! largest eigenvalue from below; the bound used is the top Ritz value plus
//! its residual norm (an eigenvalue lies within it). Each line is then
//! proved by the inertia of one factorization ([`crate::analysis::inertia`]);
//! where the proved bound is loose, that factorization estimates the top
//! and further proofs move the line towards it, each proof that holds
//! estimating the next (`top_from_factor`, `certify`). What this
//! guarantees and what it does not: docs/solve.md, "The search region".
//!
//! The closed loop of a Riccati solution has a much smaller region than its
//! own numerical range, which a large gain inflates ([`riccati_margin`]):
//! its unstable eigenvalues, if any, lie within a small distance `ε` of the
//! open loop's numerical range ([`SearchRegion::widened`]).

use crate::algebra::lowrank::SymLowRank;
use crate::analysis::inertia::{EigenCount, QFactor, COSTLY_PROOF_ENTRIES};
use crate::error::{Error, Result};
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::{join, split, Aside, Operator, Trans};
use faer::{c64, Mat, MatRef, Side};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The region of the upper half plane that can hold eigenvalues with
/// `Re λ >= 0`: `0 <= Re <= re_max`, `0 <= Im <= omega_max`, and below every
/// line `Im + mu Re <= beta` of `lines`.
#[derive(Clone, Debug, Serialize)]
pub struct SearchRegion {
    /// Largest `Im λ` in the region (its top vertex on the imaginary axis).
    pub omega_max: f64,
    /// Largest `Re λ` in the region (`0` with `omega_max` when it holds only
    /// the origin).
    pub re_max: f64,
    /// `[mu, beta]` pairs: `Im λ + mu Re λ <= beta` (empty for a region given
    /// by the user: then only `0 <= Re <= re_max`, `Im <= omega_max`).
    pub lines: Vec<[f64; 2]>,
    /// `numerical range` (derived from the pencil), `user` (`--omega-max`),
    /// or `empty` (no point with `Re >= 0` in the numerical range: every
    /// eigenvalue is stable).
    pub source: String,
    /// Lanczos steps spent on it.
    pub lanczos_steps: usize,
    /// Every line proved by the inertia of a factorization
    /// ([`crate::analysis::inertia`]; a closed loop's gain term by
    /// bordering); `false`: Lanczos estimates (an operator without sparse
    /// matrices, or proofs that failed).
    pub certified: bool,
    /// Factorizations spent on the proofs.
    pub factorizations: usize,
    pub seconds: f64,
}

impl SearchRegion {
    /// The region `0 <= Re <= re_max`, `0 <= Im <= omega_max` a user gives.
    pub fn user(omega_max: f64, re_max: f64) -> SearchRegion {
        SearchRegion {
            omega_max,
            re_max,
            lines: vec![],
            source: "user".into(),
            lanczos_steps: 0,
            certified: false,
            factorizations: 0,
            seconds: 0.0,
        }
    }

    /// The region of every point within `eps` of this one's numerical range
    /// (each line moves out by `eps sqrt(1 + mu^2)`), under `source`.
    pub fn widened(&self, eps: f64, source: &str) -> SearchRegion {
        let supports: Vec<Support> = self
            .lines
            .iter()
            .map(|&[mu, beta]| Support {
                mu,
                beta: beta + eps * (1.0 + mu * mu).sqrt(),
                slope: 0.0,
                theta: f64::NEG_INFINITY,
            })
            .collect();
        let mut r = if supports.is_empty() {
            SearchRegion::user(self.omega_max + eps, self.re_max + eps)
        } else {
            from_supports(&supports)
        };
        if !r.is_empty() {
            r.source = source.into();
        }
        r.lanczos_steps = self.lanczos_steps;
        r.certified = self.certified;
        r.factorizations = self.factorizations;
        r.seconds = self.seconds;
        r
    }

    /// A bounded polygon (derived from the pencil, not a user's strip):
    /// what discs off the axis can cover ([`crate::cover`]).
    pub fn is_polygon(&self) -> bool {
        !self.is_empty() && self.re_max.is_finite() && !self.lines.is_empty()
    }

    /// The region holds no point with `Re >= 0` at all.
    pub fn is_empty(&self) -> bool {
        self.source == "empty"
    }

    /// The region's boundary as a convex polygon (counter-clockwise), from
    /// the origin along the real axis.
    pub fn polygon(&self) -> Vec<[f64; 2]> {
        if self.is_empty() {
            return vec![];
        }
        // clip the box [0, re_max] x [0, omega_max] by each line
        let mut poly = vec![
            [0.0, 0.0],
            [self.re_max, 0.0],
            [self.re_max, self.omega_max],
            [0.0, self.omega_max],
        ];
        for &[mu, beta] in &self.lines {
            poly = clip(&poly, mu, beta);
        }
        poly
    }
}

/// Sutherland-Hodgman: the part of the convex polygon `poly` with
/// `y + mu x <= beta`.
fn clip(poly: &[[f64; 2]], mu: f64, beta: f64) -> Vec<[f64; 2]> {
    let f = |p: &[f64; 2]| p[1] + mu * p[0] - beta;
    let mut out = Vec::new();
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let (fa, fb) = (f(&a), f(&b));
        if fa <= 0.0 {
            out.push(a);
        }
        if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
            let t = fa / (fa - fb);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// How the region is estimated.
#[derive(Clone, Debug)]
pub struct RegionOptions {
    /// Lanczos steps per evaluation of `β(μ)` (at most).
    pub lanczos: usize,
    /// Evaluations of `β` in the search for its minimum (at most).
    pub evaluations: usize,
}

impl Default for RegionOptions {
    fn default() -> Self {
        RegionOptions {
            lanczos: 40,
            evaluations: 10,
        }
    }
}

/// One evaluation: the bound `β(μ)` and the slope `Re` of its maximizer.
#[derive(Clone, Copy, Debug)]
struct Support {
    mu: f64,
    beta: f64,
    slope: f64,
    /// The top Ritz value: `β(μ)` is at least this.
    theta: f64,
}

/// The search region of the closed loop `cl` (see the module docs).
pub fn search_region<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    opts: &RegionOptions,
) -> Result<SearchRegion> {
    let never = AtomicBool::new(false);
    search_region_until(cl, opts, &never, &never)
}

/// [`search_region`], given up (an error) at the next Lanczos step or proof
/// after `stop` is set: a region computed beside other work that ended
/// without needing it. Once `hurry` is set (the work beside it is done and
/// waits for the region) the refinements that tighten the proved lines stop
/// and the region is what they proved so far.
pub fn search_region_until<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    opts: &RegionOptions,
    stop: &AtomicBool,
    hurry: &AtomicBool,
) -> Result<SearchRegion> {
    let t = Instant::now();
    let mut steps = 0;
    let mut supports: Vec<Support> = Vec::new();
    let mut warm: Option<Mat<c64>> = None;
    // where proofs will bound the lines, Lanczos only places them
    let count = certifier(cl);
    let lz = match &count {
        Some(_) => opts.lanczos.min(PLACING_LANCZOS),
        None => opts.lanczos,
    };
    let mut eval = |mu: f64, supports: &mut Vec<Support>| -> Result<Support> {
        let (s, x, k) = top_of(cl, mu, lz, warm.as_ref(), stop)?;
        steps += k;
        warm = Some(x);
        supports.push(s);
        Ok(s)
    };
    // β(μ) is convex with slope Re(x_μ): walk μ by decades to a bracket of
    // the sign change of the slope, then bisect in log μ
    let mut mu = 1.0;
    let mut s = eval(mu, &mut supports)?;
    let (mut lo, mut hi) = (None::<f64>, None::<f64>);
    let mut n = 1;
    while n < opts.evaluations && s.beta >= 0.0 {
        if s.slope < 0.0 {
            lo = Some(mu);
        } else {
            hi = Some(mu);
        }
        mu = match (lo, hi) {
            (Some(a), Some(b)) => (a * b).sqrt(),
            (Some(a), None) if a < 1e8 => a * 10.0,
            (None, Some(b)) if b > 1e-8 => b / 10.0,
            _ => break,
        };
        if let (Some(a), Some(b)) = (lo, hi) {
            if b / a < 1.3 {
                break;
            }
        }
        s = eval(mu, &mut supports)?;
        n += 1;
        // β is convex: a walk that has gone to twice the least bound found
        // moves away from the minimum (an unconverged slope estimate sent
        // it there), and every further step would only raise β
        let best = supports
            .iter()
            .map(|x| x.beta)
            .fold(f64::INFINITY, f64::min);
        if s.beta > 2.0 * best && lo.zip(hi).is_none() {
            break;
        }
    }
    let (supports, certified, factorizations) = match count {
        Some(count) => {
            let mul_m = |x: MatRef<'_, c64>| mul_m_c(cl, x);
            let set_aside = |bytes: usize| cl.op.set_aside(bytes);
            let budget = proof_budget(&count);
            let (proved, spent) =
                certify(&count, &supports, budget, stop, hurry, &mul_m, &set_aside)?;
            let ok = !proved.is_empty();
            (if ok { proved } else { supports }, ok, spent)
        }
        None => (supports, false, 0),
    };
    let region = from_supports(&supports);
    Ok(SearchRegion {
        lanczos_steps: steps,
        certified,
        factorizations,
        seconds: t.elapsed().as_secs_f64(),
        ..region
    })
}

/// The inertia counts of the pencil, when the operator's matrices are
/// sparse ones; a closed loop's gain term is counted by bordering
/// ([`EigenCount::with_low_rank`]). The proofs only add to the estimates:
/// where their analysis fails, the region stays estimated (`certified:
/// false`), not an error.
fn certifier<O: Operator>(cl: &ClosedLoop<'_, O>) -> Option<EigenCount> {
    let count = EigenCount::new(&cl.op.sparse_pencil()?).ok()?;
    let Some(kt) = cl.kt() else {
        return Some(count);
    };
    // `op(A) - K^T Bq^T` on the pencil's `A`: for the control equation
    // `A^T - K^T B^T`, whose transpose `A - Bq K` has the same bounds (a
    // real matrix: its numerical range is the conjugate one); for the
    // filter `A - L C`, `L = K^T`
    let (v, u) = match cl.trans {
        Trans::T => (cl.bq(), kt),
        Trans::N => (kt, cl.bq()),
    };
    count.with_low_rank(v.as_ref(), u.as_ref()).ok()
}

/// Lanczos steps per line where proofs bound the lines ([`certifier`]):
/// the estimate then only says where the first proof goes, and the proofs'
/// own factorizations find the top ([`certify`]). On the paper reactor
/// (2026-12-25) the default 40 steps took 1.2 s per line beside the Riccati
/// iteration and ended 10 times above the proved top (`β(1)`: Ritz value
/// -47, estimate 158, proved 17.4).
const PLACING_LANCZOS: usize = 12;

/// At most this many factorizations prove the supports of one region
/// ([`proof_budget`]).
const PROOFS: usize = 24;
/// Lines whose proved bound lies within this fraction of itself above
/// the lower end are not refined. 0.5 until 2026-12-25, when the lower end
/// was the Lanczos Ritz value of 40 steps; with 12 steps and the lower end
/// from the proofs' factorizations, 0.5 left the shared Re 300 data's
/// region at `omega_max` 39.4 (8 runs in its final check), 0.1 takes it to
/// 29.8 (7 runs, as with 40 steps).
const LOOSE: f64 = 0.1;

/// The least budget: a first proof and a proof at the top estimated from
/// its factorization for each of two lines ([`top_from_factor`]). With 2,
/// the budget before 2026-12-24, the `cylinder3d small` level's region
/// stayed at the first proofs, (4757, 2936), and its final check took 17
/// runs and 421 of its 1005 s.
const MIN_PROOFS: usize = 4;

/// How many factorizations the proofs of one region may take: all
/// [`PROOFS`] up to [`COSTLY_PROOF_ENTRIES`] factor entries; above, the
/// budget falls with the cost of one proof (about `entries^1.5`), to
/// [`MIN_PROOFS`]. On the 3-D bundle of 38 318 unknowns (19.2 million
/// entries, 3.5 s per proof) 10 proofs beside RADI slowed its
/// factorizations from about 50 to 87 s (2026-12-24); the paper reactor
/// and the 3-D bundle of 11 427 unknowns have 3.2 million.
fn proof_budget(count: &EigenCount) -> usize {
    let ratio = COSTLY_PROOF_ENTRIES / count.factor_entries().max(1) as f64;
    ((PROOFS as f64 * ratio.powf(1.5)) as usize).clamp(MIN_PROOFS, PROOFS)
}

/// Proved supports: for each Lanczos estimate (the least `β` first), a
/// bound `τ` with no eigenvalue of `(μ H - i S, M)` above it on the
/// manifold, from the estimate (or farther up, when the estimate is below
/// the top). Then, while nobody waits (`hurry`), each loose line is
/// refined, one proof per line and round, the least line first
/// ([`REFINEMENTS`] proofs per line at most, all within the budget): a proof just above the top that the latest proved
/// factorization estimates ([`top_from_factor`]), or, where there is no
/// estimate inside the bracket, halfway between what failed and what held;
/// a proof that holds estimates the next top from its own factorization,
/// which is the better the nearer its bound lies to the top. Returns them
/// and the factorizations spent; an estimate that no bound up to 16 times
/// its distance from the Ritz value beyond it proves is left out.
fn certify<'a>(
    count: &EigenCount,
    supports: &[Support],
    budget: usize,
    stop: &AtomicBool,
    hurry: &AtomicBool,
    mul_m: &dyn Fn(MatRef<'_, c64>) -> Mat<c64>,
    set_aside: &dyn Fn(usize) -> Aside<'a>,
) -> Result<(Vec<Support>, usize)> {
    let proof_bytes = count.proof_bytes();
    let mut order: Vec<&Support> = supports.iter().collect();
    order.sort_by(|a, b| a.beta.total_cmp(&b.beta));
    let spent = std::cell::Cell::new(0);
    let factor = |mu: f64, tau: f64| -> Result<Option<QFactor<'_>>> {
        if stop.load(Ordering::Relaxed) {
            return Err(Error::Numerical("search region: given up".into()));
        }
        spent.set(spent.get() + 1);
        // (the cached shifts beside it make room before it allocates)
        let aside = set_aside(proof_bytes);
        Ok(count.factor_then(mu, tau, || drop(aside)))
    };
    let waited = || hurry.load(Ordering::Relaxed);
    // first every estimate proved (or raised until it is), each loose one
    // with an estimate of its top from the proof's own factorization
    let mut proved: Vec<Line> = Vec::new();
    let lines = order.len();
    for (i, s) in order.into_iter().enumerate() {
        let step = (s.beta - s.theta).max(1e-3 * (1.0 + s.beta.abs()));
        for k in 0..3 {
            if spent.get() >= budget {
                break;
            }
            let tau = s.beta + step * (4f64.powi(k) - 1.0);
            if let Some(f) = factor(s.mu, tau)?.filter(|f| f.proved) {
                let mut line = Line {
                    s: Support { beta: tau, ..*s },
                    lo: s.theta.min(tau),
                    top: None,
                };
                // only where a proof is left for it after every line's first
                if spent.get() + (lines - i - 1) < budget && line.loose() && !waited() {
                    line.estimate(&f, mul_m, hurry);
                }
                proved.push(line);
                break;
            }
        }
    }
    proved.sort_by(|a, b| a.s.beta.total_cmp(&b.s.beta));
    // then the refinements while nobody waits, one per loose line in each
    // round, the least line first (so that a small budget tightens every
    // line once before any twice)
    for _ in 0..REFINEMENTS {
        for line in proved.iter_mut() {
            if spent.get() >= budget || waited() || !line.loose() {
                continue;
            }
            let (mu, tau) = (line.s.mu, line.next());
            match factor(mu, tau)?.filter(|f| f.proved) {
                Some(f) => {
                    line.s.beta = tau;
                    if spent.get() < budget && line.loose() && !waited() {
                        line.estimate(&f, mul_m, hurry);
                    }
                }
                None => line.lo = tau,
            }
        }
    }
    let proved: Vec<Support> = proved.into_iter().map(|l| l.s).collect();
    Ok((proved, spent.get()))
}

/// Proofs that refine one line after its first ([`certify`]), while the
/// work beside the region does not wait for it (`hurry`). Until 2026-12-25
/// these were one proof at the top estimated from the first proof's
/// factorization and four bisections towards the Lanczos Ritz value; on
/// the paper reactor with 12 Lanczos steps per line the estimate from a
/// bound 45 times the top fell below it, and the bisections from the Ritz
/// value (-1523 for `β(10)`, whose top is below 3.9) failed four times.
const REFINEMENTS: usize = 5;

/// A line under refinement: its proved support, a lower end below which
/// its top is not expected (a failed proof, the Lanczos Ritz value, or
/// what a proof's factorization saw), and the top that factorization
/// estimated.
struct Line {
    s: Support,
    lo: f64,
    top: Option<f64>,
}

impl Line {
    /// More than [`LOOSE`] of the bound lies above the lower end.
    fn loose(&self) -> bool {
        self.s.beta - self.lo > LOOSE * self.s.beta.abs()
    }

    /// The estimated top from the factorization `f` that proved the
    /// current bound ([`top_from_factor`]); what it saw below the top
    /// raises the lower end (a guide, never a bound: only proofs bound).
    fn estimate(
        &mut self,
        f: &QFactor<'_>,
        mul_m: &dyn Fn(MatRef<'_, c64>) -> Mat<c64>,
        hurry: &AtomicBool,
    ) {
        self.top = None;
        if let Some(t) = top_from_factor(f, self.s.beta, mul_m, self.s.mu, hurry) {
            self.lo = self.lo.max(t.below.min(self.s.beta));
            self.top = Some(t.top);
        }
    }

    /// Where the next proof goes: a little above the estimated top where it
    /// lies inside the bracket (5 % of the way to the bound), else halfway
    /// (in proportion where both ends are positive). The estimate is used
    /// up: the next one comes from the factorization of that proof, if it
    /// holds ([`Line::estimate`]).
    fn next(&mut self) -> f64 {
        let (lo, hi) = (self.lo, self.s.beta);
        match self.top.take() {
            Some(t) if t >= lo && t < hi => t + 0.05 * (hi - t),
            _ if lo > 0.0 => (lo * hi).sqrt(),
            _ => 0.5 * (lo + hi),
        }
    }
}

/// Lanczos steps of [`top_from_factor`]. 40 where a proof's factor has
/// more than [`COSTLY_PROOF_ENTRIES`] entries (commit ed2269d) changed little
/// and cost the region's thread more (2026-12-25): at the `cylinder3d
/// 1/3/4/9` level (221 945 unknowns) the closed loop's line of `β(1)` ended
/// at 1347 instead of 1412 for the open loop's with 12 (four proofs from
/// the first bound 9948), and on the 38 318-unknown 3-D bundle the thread
/// took 10.2 instead of 7.4 s.
const TOP_STEPS: usize = 12;

/// An estimate stops early once its two ends ([`TopEstimate`]) lie within
/// this fraction of the estimate.
const TOP_SETTLED: f64 = 0.01;

/// An estimate of `β(μ)` from the factorization `f` that proved `β(μ) <
/// τ`: the largest eigenvalue `ν` of `(N + γ G~ G~^T)^-1 M` (`N = τ M -
/// (μ H - i S)`, positive definite, so `ν = 1 / (τ - β)` on the manifold up
/// to `1 / γ`) by Lanczos in the `M` inner product ([`TOP_STEPS`], fewer
/// once the estimate has settled: [`TOP_SETTLED`]), which converges fast
/// where Lanczos on `μ H - i S` itself does not (the diffusion's spread
/// `1 / h^2` below the top); returns `τ - 1 / (ν + r)` with `r` the top
/// Ritz value's residual, above the top when that Ritz value belongs to it.
/// A proof decides: the estimate is only where the next one goes.
pub(crate) fn top_from_factor(
    f: &QFactor<'_>,
    tau: f64,
    mul_m: &dyn Fn(MatRef<'_, c64>) -> Mat<c64>,
    mu: f64,
    hurry: &AtomicBool,
) -> Option<TopEstimate> {
    let n = f.dim();
    let r = crate::algebra::krylov::start_vector(n, 0x5EED ^ (mu.to_bits() >> 20));
    let x0 = Mat::from_fn(n, 1, |i, _| c64::new(r[(i, 0)], 0.0));
    let mut x = f.solve(mul_m(x0.as_ref()).as_ref());
    let mut mx = mul_m(x.as_ref());
    let (mut v, mut mv): (Vec<Mat<c64>>, Vec<Mat<c64>>) = (Vec::new(), Vec::new());
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    let mut estimate = None;
    for j in 0..TOP_STEPS {
        if hurry.load(Ordering::Relaxed) {
            return None;
        }
        let nn = (x.adjoint() * &mx)[(0, 0)].re;
        if !(nn > 0.0) || !nn.is_finite() {
            break;
        }
        let inv = c64::new(1.0 / nn.sqrt(), 0.0);
        let (xj, mxj) = (&x * faer::Scale(inv), &mx * faer::Scale(inv));
        if j > 0 {
            beta.push(nn.sqrt());
        }
        let mut w = f.solve(mxj.as_ref());
        v.push(xj);
        mv.push(mxj);
        // full reorthogonalization in the M inner product, twice
        let mut a = 0.0;
        for _ in 0..2 {
            for (i, (vi, mvi)) in v.iter().zip(&mv).enumerate() {
                let c = (mvi.adjoint() * &w)[(0, 0)];
                w -= vi * faer::Scale(c);
                if i == j {
                    a += c.re;
                }
            }
        }
        alpha.push(a);
        mx = mul_m(w.as_ref());
        x = w;
        let Ok((nu, y, _)) = tridiagonal_top(&alpha, &beta) else {
            break;
        };
        let last = (x.adjoint() * &mx)[(0, 0)].re.max(0.0).sqrt();
        let res = last * y[(j, 0)].abs();
        if nu > 0.0 && nu.is_finite() {
            let t = TopEstimate {
                top: tau - 1.0 / (nu + res),
                below: tau - 1.0 / nu,
            };
            let settled = t.top - t.below <= TOP_SETTLED * t.top.abs();
            estimate = Some(t);
            if settled {
                break;
            }
        }
    }
    estimate
}

/// What [`top_from_factor`] finds: the estimated top `τ - 1 / (ν + r)`
/// and `τ - 1 / ν`, where the top Ritz value `ν` itself puts it (below the
/// top while `ν` has not converged).
pub(crate) struct TopEstimate {
    pub top: f64,
    pub below: f64,
}

/// The region bounded by the lines of `supports`.
fn from_supports(supports: &[Support]) -> SearchRegion {
    let mut r = SearchRegion {
        omega_max: 0.0,
        re_max: 0.0,
        lines: supports.iter().map(|s| [s.mu, s.beta]).collect(),
        source: "numerical range".into(),
        lanczos_steps: 0,
        certified: false,
        factorizations: 0,
        seconds: 0.0,
    };
    if supports.iter().any(|s| s.beta < 0.0) {
        r.source = "empty".into();
        return r;
    }
    // the box is the lines' own: Im <= min β, Re <= min β / μ
    r.omega_max = supports
        .iter()
        .map(|s| s.beta)
        .fold(f64::INFINITY, f64::min);
    r.re_max = supports
        .iter()
        .filter(|s| s.mu > 0.0)
        .map(|s| s.beta / s.mu)
        .fold(f64::INFINITY, f64::min);
    if !r.re_max.is_finite() {
        r.re_max = r.omega_max;
    }
    r
}

/// `y = M^-1 Π (μ H - i S) x` on the manifold, for complex `x` (`n x 1`),
/// with `H`, `S` the symmetric and skew parts of the closed loop's `T`.
fn apply<O: Operator>(cl: &ClosedLoop<'_, O>, mu: f64, x: MatRef<'_, c64>) -> Result<Mat<c64>> {
    let (xr, xi) = split(x);
    let both = crate::algebra::sparse::hcat(xr.as_ref(), xi.as_ref());
    let tx = cl.mul_a(both.as_ref());
    let ttx = cl.mul_a_t(both.as_ref());
    let h = (&tx + &ttx) * 0.5;
    let s = (&tx - &ttx) * 0.5;
    // (μ H - i S)(xr + i xi) = (μ H xr + S xi) + i (μ H xi - S xr)
    let wr = mu * h.col(0).to_owned() + s.col(1).to_owned();
    let wi = mu * h.col(1).to_owned() - s.col(0).to_owned();
    let w = Mat::from_fn(x.nrows(), 2, |i, j| if j == 0 { wr[i] } else { wi[i] });
    let y = cl.op.solve_m(w.as_ref())?;
    Ok(join(y.as_ref().subcols(0, 1), y.as_ref().subcols(1, 1)))
}

/// `M x` for complex `x`.
fn mul_m_c<O: Operator>(cl: &ClosedLoop<'_, O>, x: MatRef<'_, c64>) -> Mat<c64> {
    let (xr, xi) = split(x);
    join(
        cl.op.mul_m(xr.as_ref()).as_ref(),
        cl.op.mul_m(xi.as_ref()).as_ref(),
    )
}

/// Lanczos for the largest eigenvalue of `(μ H - i S, M)` on the manifold:
/// the support `β(μ)` (top Ritz value + residual + 2 % of the Ritz spread),
/// the slope `Re` of the top Ritz vector, the vector (a warm start for the
/// next `μ`), and the steps taken.
fn top_of<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    mu: f64,
    kmax: usize,
    warm: Option<&Mat<c64>>,
    stop: &AtomicBool,
) -> Result<(Support, Mat<c64>, usize)> {
    let n = cl.n();
    let kmax = kmax.clamp(2, n.max(2) - 1);
    // start on the manifold: the warm vector plus a random part (so that a
    // direction the warm vector misses is never excluded)
    let r = crate::algebra::krylov::start_vector(n, 0xC0FFEE ^ (mu.to_bits() >> 20));
    let r = cl.op.solve_m(r.as_ref())?;
    let mut v0 = Mat::from_fn(n, 1, |i, _| c64::new(r[(i, 0)], 0.0));
    if let Some(w) = warm {
        let (nw, nr) = (w.col(0).norm_l2(), v0.col(0).norm_l2());
        let a = 0.1 * nw / nr.max(1e-300);
        v0 = Mat::from_fn(n, 1, |i, _| w[(i, 0)] + v0[(i, 0)] * a);
    }
    // the Lanczos vectors and their M-images as the columns of two blocks
    // (the reorthogonalization is then two products per pass)
    let mut v = Mat::<c64>::zeros(n, kmax + 1);
    let mut mv = Mat::<c64>::zeros(n, kmax + 1);
    let normalize = |x: Mat<c64>, mx: Mat<c64>| -> Option<(Mat<c64>, Mat<c64>, f64)> {
        let nn = inner(&x, &mx).re.max(0.0).sqrt();
        (nn > 0.0 && nn.is_finite()).then(|| (x * (1.0 / nn), mx * (1.0 / nn), nn))
    };
    let m0 = mul_m_c(cl, v0.as_ref());
    let Some((x0, mx0, _)) = normalize(v0, m0) else {
        return Err(Error::Numerical(
            "search region: the start vector vanished on the manifold".into(),
        ));
    };
    v.col_mut(0).copy_from(x0.col(0));
    mv.col_mut(0).copy_from(mx0.col(0));
    let mut alpha: Vec<f64> = Vec::new();
    let mut beta: Vec<f64> = Vec::new();
    for j in 0..kmax {
        if stop.load(Ordering::Relaxed) {
            return Err(Error::Numerical("search region: given up".into()));
        }
        let mut w = apply(cl, mu, v.as_ref().subcols(j, 1))?;
        // full reorthogonalization in the M inner product, twice
        // (classical Gram-Schmidt, each pass two products with the blocks)
        let mut a = 0.0;
        for _ in 0..2 {
            let c = mv.as_ref().subcols(0, j + 1).adjoint() * &w;
            w -= v.as_ref().subcols(0, j + 1) * &c;
            a += c[(j, 0)].re;
        }
        alpha.push(a);
        let mw = mul_m_c(cl, w.as_ref());
        let b = inner(&w, &mw).re.max(0.0).sqrt();
        let (theta, y, spread) = tridiagonal_top(&alpha, &beta)?;
        let res = b * y[(j, 0)].abs();
        let conv = res <= 1e-3 * theta.abs().max(spread) || b <= 1e-13 * spread.max(1e-300);
        if conv || j + 1 == kmax {
            let margin = res;
            let yc = Mat::from_fn(j + 1, 1, |i, _| c64::new(y[(i, 0)], 0.0));
            let x = v.as_ref().subcols(0, j + 1) * &yc;
            let slope = rayleigh_h(cl, x.as_ref())?;
            let s = Support {
                mu,
                beta: theta + margin,
                slope,
                theta,
            };
            return Ok((s, x, j + 1));
        }
        beta.push(b);
        let scale = c64::new(1.0 / b, 0.0);
        v.col_mut(j + 1).copy_from((w * faer::Scale(scale)).col(0));
        mv.col_mut(j + 1)
            .copy_from((mw * faer::Scale(scale)).col(0));
    }
    unreachable!("the Lanczos loop returns at its last step")
}

/// `a^H b`.
fn inner(a: &Mat<c64>, b: &Mat<c64>) -> c64 {
    (a.adjoint() * b)[(0, 0)]
}

/// `x^H H x / x^H M x` for `H = (T + T^T) / 2`.
fn rayleigh_h<O: Operator>(cl: &ClosedLoop<'_, O>, x: MatRef<'_, c64>) -> Result<f64> {
    let (xr, xi) = split(x);
    let both = crate::algebra::sparse::hcat(xr.as_ref(), xi.as_ref());
    let tx = cl.mul_a(both.as_ref());
    let mx = cl.op.mul_m(both.as_ref());
    // x^H T x has real part xr^T T xr + xi^T T xi (= x^H H x)
    let dot = |a: MatRef<'_, f64>, b: MatRef<'_, f64>| -> f64 {
        (0..a.nrows()).map(|i| a[(i, 0)] * b[(i, 0)]).sum()
    };
    let num = dot(both.col(0).as_mat(), tx.col(0).as_mat())
        + dot(both.col(1).as_mat(), tx.col(1).as_mat());
    let den = dot(both.col(0).as_mat(), mx.col(0).as_mat())
        + dot(both.col(1).as_mat(), mx.col(1).as_mat());
    if !(den > 0.0) {
        return Err(Error::Numerical(
            "search region: M is not positive on the manifold".into(),
        ));
    }
    Ok(num / den)
}

/// The largest eigenvalue of the Lanczos tridiagonal matrix, its
/// eigenvector and the spread (largest minus smallest) of its eigenvalues.
fn tridiagonal_top(alpha: &[f64], beta: &[f64]) -> Result<(f64, Mat<f64>, f64)> {
    let k = alpha.len();
    let t = Mat::from_fn(k, k, |i, j| {
        if i == j {
            alpha[i]
        } else if i + 1 == j {
            beta[i]
        } else if j + 1 == i {
            beta[j]
        } else {
            0.0
        }
    });
    let e = t.self_adjoint_eigen(Side::Lower).map_err(|e| {
        Error::Numerical(format!(
            "search region: tridiagonal eigenvalues failed: {e:?}"
        ))
    })?;
    let (s, u) = (e.S(), e.U());
    // ascending
    let top = s[k - 1];
    let spread = top - s[0];
    Ok((top, u.col(k - 1).as_mat().to_owned(), spread))
}

/// How far an eigenvalue with `Re μ >= 0` of the closed loop of a Riccati
/// solution can lie from the open loop's numerical range.
///
/// With `X = Z Z^T >= 0`, the gain `K = V^T X M` and the residual
/// `R = A^T X M + M X A - K^T K + λ C^T C` (control; the filter is the same
/// with `A^T`, `V = C^T`), the closed loop obeys
/// `(A - V K)^T X M + M X (A - V K) = R - λ C^T C - K^T K`. For an
/// eigenvector `(A - V K) x = μ M x` on the manifold, `x^H M x = 1`:
///
/// ```text
/// 2 Re μ ||Z^T M x||^2 = x^H R x - λ ||C x||^2 - ||K x||^2,
/// ```
///
/// so `Re μ >= 0` forces `||K x||^2 <= x^H R x <= ||F^T x||^2` (`F F^T` the
/// positive part of `R`), and then `μ = x^H A x - (V^H x)^H (K x)` lies
/// within `ε = max ||V^H x|| ||F^T x||` (over `M`-unit `x` on the manifold)
/// of the open loop's numerical range. With `P`, `Q` the forms
/// `||V^H x||^2`, `||F^T x||^2` and `sqrt(ab) <= (t a + b / t) / 2`,
///
/// ```text
/// ε <= min_t λ_max(t P + Q / t) / 2,
/// ```
///
/// a small dense eigenproblem on the columns of `[V, F]` after one
/// constrained mass solve with them (`joint_top`). It is at most
/// `||M^-1/2 Π~ V||_2 sqrt(ρ)` (`ρ = λ_max(R, M)` on the manifold,
/// [`residual_mass_top`]; the margin before 2026-12-24), and about half of
/// it where the two forms peak in different directions: on the paper
/// reactor 7.45 against 14.9, on the Re 300 data 0.0074 against 0.0147.
/// (`||Π~ R Π~^T||_2 / λ_min(M)` in place of `ρ`, before 2026-12-22, grew
/// with the mesh's `1 / h^2`.)
pub fn riccati_margin<O: Operator>(
    op: &O,
    v: MatRef<'_, f64>,
    residual: &SymLowRank,
) -> Result<f64> {
    let f = residual_positive_factor(residual);
    if f.ncols() == 0 || v.ncols() == 0 {
        return Ok(0.0);
    }
    let w = crate::algebra::sparse::hcat(v, f.as_ref());
    let gram = w.transpose() * op.solve_m(w.as_ref())?;
    joint_top(&gram, v.ncols())
}

/// `min_t λ_max(t P + Q / t) / 2` for the Gram matrix `gram` of `[V, F]`
/// in the metric of the constrained mass solve (its first `m` columns
/// `V`): the nonzero eigenvalues of `t P + Q / t` are those of
/// `D^1/2 gram D^1/2`, `D = diag(t I_m, I / t)`. The function is convex in
/// `ln t` (a maximum of `a e^s + b e^-s`, `a, b >= 0`), so a golden-section
/// search finds its minimum; any `t` gives a bound.
fn joint_top(gram: &Mat<f64>, m: usize) -> Result<f64> {
    let k = gram.nrows();
    let top = |s: f64| -> Result<f64> {
        let d = |i: usize| {
            if i < m {
                (0.5 * s).exp()
            } else {
                (-0.5 * s).exp()
            }
        };
        small_top(&Mat::from_fn(k, k, |i, j| gram[(i, j)] * d(i) * d(j)))
    };
    // around the t of the product of the two norms' diagonal estimates
    let peak = |r: std::ops::Range<usize>| r.map(|i| gram[(i, i)]).fold(1e-300, f64::max);
    let s0 = 0.5 * (peak(m..k) / peak(0..m)).ln();
    let (mut lo, mut hi) = (s0 - 12.0, s0 + 12.0);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (top(x1)?, top(x2)?);
    for _ in 0..80 {
        if f1 <= f2 {
            (hi, x2, f2) = (x2, x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = top(x1)?;
        } else {
            (lo, x1, f1) = (x1, x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = top(x2)?;
        }
    }
    Ok(0.5 * f1.min(f2).max(0.0))
}

/// `F` with `F F^T` the positive part of the low-rank residual
/// `U diag(s) U^T` (its columns with `s > 0`, scaled by `sqrt(s)`).
fn residual_positive_factor(residual: &SymLowRank) -> Mat<f64> {
    let keep: Vec<usize> = (0..residual.s.len())
        .filter(|&j| residual.s[j] > 0.0)
        .collect();
    Mat::from_fn(residual.u.nrows(), keep.len(), |i, j| {
        residual.u[(i, keep[j])] * residual.s[keep[j]].sqrt()
    })
}

/// `ρ = max x^H R x / x^H M x` over the manifold (`G~^T x = 0`), `0` when
/// `R <= 0` there: with `R = U diag(s) U^T` and `F = U_+ diag(s_+)^1/2` its
/// positive part (`x^H R x <= ||F^T x||^2`, equal where the negative part
/// vanishes on `x`), `ρ <= λ_max(F^T Θ (Θ^T M Θ)^-1 Θ^T F)`, one
/// constrained mass solve with the few columns of `F`.
pub fn residual_mass_top<O: Operator>(op: &O, residual: &SymLowRank) -> Result<f64> {
    let f = residual_positive_factor(residual);
    if f.ncols() == 0 {
        return Ok(0.0);
    }
    let mf = op.solve_m(f.as_ref())?;
    Ok(small_top(&(f.transpose() * &mf))?.max(0.0))
}

/// The largest eigenvalue of a small symmetric matrix (symmetrized first).
fn small_top(g: &Mat<f64>) -> Result<f64> {
    let m = g.nrows();
    if m == 0 {
        return Ok(0.0);
    }
    let sym = Mat::from_fn(m, m, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
    let e = sym
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|e| Error::Numerical(format!("Riccati margin: eigenvalues failed: {e:?}")))?;
    Ok(e.into_iter().fold(f64::NEG_INFINITY, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::inertia::tests::{dense_beta, pencil};

    /// The counts [`certifier`] makes for closed loops bound the dense
    /// numerical range of the closed loop itself, for both equations: the
    /// control side's `A^T - K^T B^T` (its transpose `A - B K` on the
    /// pencil's `A`) and the filter's `A - L C`. A proof holds just above
    /// the dense top and fails just below it; with `V` and `U` the wrong
    /// way round the top lies about 5 % lower on the Navier-Stokes case,
    /// and proofs below the dense top hold.
    #[test]
    fn closed_loop_counts_bound_the_dense_closed_loop() {
        use crate::reference::synthetic::Synthetic;
        // Navier-Stokes alone, and coupled (the transport block and its
        // coupling `R_w`; there the filter's gain hardly moves the top, the
        // control's by four orders of magnitude)
        for concentration in [false, true] {
            closed_loop_counts_on(Synthetic {
                nx: 12,
                ny: 8,
                sigma: 6.0,
                concentration,
                velocity_output: !concentration,
                ..Default::default()
            });
        }
    }

    fn closed_loop_counts_on(s: crate::reference::synthetic::Synthetic) {
        use crate::reference::dense;
        let b = s.bundle();
        let op = crate::operator::saddle::SaddlePointOperator::from_bundle(
            &b,
            crate::operator::MemoryBudget::Bytes(1 << 28),
        )
        .unwrap();
        let (m, a, gt) = dense::dense_system(&b);
        let v = crate::system::input_matrix(&b);
        let ct = dense::dense_ct(&b);
        let x = dense::reference_solution(&m, &a, &gt, &v, &ct, 1.0).unwrap();
        // control: K (m x n), closed loop A - B K; filter: L (n x p),
        // closed loop A - L C (an arbitrary gain of that shape)
        let k = (v.transpose() * &x * &m) * 3.0;
        let l = (&m * &x * &ct) * 3.0;
        let cases = [
            (Trans::T, k.transpose().to_owned(), v.clone(), &a - &v * &k),
            (Trans::N, l.clone(), ct.clone(), &a - &l * ct.transpose()),
        ];
        for (trans, kt, bq, ac) in cases {
            let cl = ClosedLoop::new(&op, trans, Some(kt), bq);
            let count = certifier(&cl).expect("a closed loop's counts");
            for mu in [0.1, 1.0, 10.0] {
                let exact = dense::numerical_range_support(&m, &ac, &gt, mu).unwrap();
                let d = 1e-5 * (1.0 + exact.abs());
                assert!(
                    count.none_above(mu, exact + d),
                    "{trans:?} mu {mu}: {exact} + {d}"
                );
                assert!(
                    !count.none_above(mu, exact - d),
                    "{trans:?} mu {mu}: below {exact}"
                );
            }
        }
    }

    /// Two loose lines (first bounds 30 scales above the dense top, Ritz
    /// values 30 below) and a budget of four proofs: after each line's
    /// first proof, each gets one refinement, which lands near its top. A
    /// budget spent on the least line alone leaves the other at its first
    /// bound; every bound stays above the dense top.
    #[test]
    fn a_small_budget_tightens_every_line() {
        let (n, np) = (20, 6);
        let p = pencil(n, np, 7);
        let count = EigenCount::new(&p).unwrap();
        let md = p.m.to_dense();
        let mul_m = |x: MatRef<'_, c64>| -> Mat<c64> {
            Mat::from_fn(n, x.ncols(), |i, j| {
                (0..n).map(|k| x[(k, j)] * md[(i, k)]).sum::<c64>()
            })
        };
        let never = AtomicBool::new(false);
        let supports: Vec<Support> = [1.0, 10.0]
            .iter()
            .map(|&mu| {
                let top = dense_beta(&p, mu);
                let scale = 1.0 + top.abs();
                Support {
                    mu,
                    beta: top + 30.0 * scale,
                    slope: 0.0,
                    theta: top - 30.0 * scale,
                }
            })
            .collect();
        let set_aside = |_: usize| Aside::nothing();
        let (proved, spent) =
            certify(&count, &supports, 4, &never, &never, &mul_m, &set_aside).unwrap();
        assert_eq!(spent, 4);
        assert_eq!(proved.len(), 2, "{proved:?}");
        for s in &proved {
            let top = dense_beta(&p, s.mu);
            let scale = 1.0 + top.abs();
            assert!(
                s.beta >= top - 1e-8 * scale,
                "mu {}: {} below the top {top}",
                s.mu,
                s.beta
            );
            assert!(
                s.beta <= top + 2.0 * scale,
                "mu {}: {} not refined towards the top {top} (first bound {})",
                s.mu,
                s.beta,
                top + 30.0 * scale
            );
        }
    }
}
