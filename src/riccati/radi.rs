//! RADI: the Riccati equation in one sweep of low-rank updates (Benner,
//! Bujanović, Kürschner, Saak, "RADI: a low-rank ADI-type algorithm for large
//! scale algebraic Riccati equations", Numer. Math. 138, 2018), written
//! against [`Operator`] like Newton-ADI, so the index-2 saddle point, the
//! plain and the coupled case all run it.
//!
//! For the control equation `A^T X M + M X A - M X B B^T X M + C^T C = 0`
//! on the hidden manifold (`op(A) = A^T`, `Bq = B`; the filter equation is the
//! same with `op(A) = A`, `Bq = C^T`, `R_0 = Π~ B`), with `K^T = M X Bq` and the
//! residual kept as `R R^T`, one step with a shift `σ` (`Re σ < 0`,
//! `α = -2 Re σ`) is
//!
//! ```text
//!   V   = √α (op(A) - K^T Bq^T + σ M)^-1 R        (constrained solve, Woodbury)
//!   Ỹ   = I + (V^H Bq)(V^H Bq)^H / α
//!   R  <- R + √α M V Ỹ^-1
//!   K^T <- K^T + M V Ỹ^-1 (V^H Bq)
//! ```
//!
//! and `X <- X + V Ỹ^-1 V^H`; the new residual is exactly `R R^H` (expand
//! `R(X + Δ) = R(X) + A_K^T Δ M + M Δ A_K - M Δ Bq Bq^T Δ M` with
//! `A_K^T V = √α R - σ M V`), so its norm `||R||_2^2` costs nothing. A complex
//! shift is followed by its conjugate; after the pair `R` and `K` are real
//! again (the imaginary parts left by rounding are dropped and reported).
//!
//! Starting from a feedback `K0` needs the `X0` behind it, `K0^T = M X0 Bq`,
//! and the residual of `X0` as `R_0 R_0^T`: the Bernoulli feedback of
//! [`crate::riccati::bernoulli`] is such a `K0` with residual `C^T C` (its
//! `X0` solves the equation without `C^T C` exactly on the unstable
//! subspace), so RADI starts from it with `R_0 = Π~ C^T` unchanged.

use crate::algebra::sparse::{hcat, norm2};
use crate::error::{Error, Result};
use crate::operator::{join, split, to_complex, Operator, Trans};
use crate::riccati::radi_shifts::{RadiShiftRule, ShiftChooser};
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{c64, Mat, MatRef};
use std::collections::hash_map::{Entry, HashMap};

/// Options of a RADI run.
#[derive(Clone, Debug)]
pub struct RadiOptions {
    /// Stop at this normalized residual `||R||_2^2 / ||R_0||_2^2`.
    pub tol: f64,
    /// At most this many steps (a complex pair counts two).
    pub max_steps: usize,
    /// How the shifts are chosen.
    pub shifts: RadiShiftRule,
    /// Shifts factorized before (an earlier λ), reused when near a proposal.
    pub prior: Vec<c64>,
    /// Points a shift must keep off ([`crate::riccati::shifts::keep_off`]).
    pub avoid: Vec<c64>,
}

/// RADI's stopping tolerance on the normalized residual when none is given.
pub const RESIDUAL_TOL: f64 = 1e-10;

pub use crate::riccati::result::RadiStep;

/// Outcome of a RADI run.
pub struct RadiResult {
    /// `K^T = M X Bq` (n x r).
    pub kt: Mat<f64>,
    pub steps: Vec<RadiStep>,
    pub converged: bool,
    pub why: String,
    /// Largest imaginary part dropped after a complex pair, relative.
    pub dropped_imag: f64,
    /// Distinct shifts used (each one factorization).
    pub distinct_shifts: usize,
    /// Those shifts (upper members of pairs), in order of first use.
    pub used_shifts: Vec<c64>,
    /// The residual factor: `R(X) = r r^T` for the `X` behind `kt`.
    pub r: Mat<f64>,
}

/// Run RADI from `kt0` (zero when `None`; see the module docs for what it
/// must be) with the projected residual factor `r0`; `shifts` are Penzl's,
/// cycled or the fallback of residual Hamiltonian shifts (`opts.shifts`, see
/// [`crate::riccati::radi_shifts`]); a complex shift is used with its
/// conjugate.
#[allow(clippy::too_many_arguments)]
pub fn radi<O: Operator>(
    op: &O,
    trans: Trans,
    bq: &Mat<f64>,
    r0: Mat<f64>,
    kt0: Option<Mat<f64>>,
    shifts: &[c64],
    opts: &RadiOptions,
    progress: &mut dyn FnMut(&RadiStep),
) -> Result<RadiResult> {
    let n = op.n();
    let m = bq.ncols();
    let mut kt = kt0.unwrap_or_else(|| Mat::zeros(n, m));
    let mut r = r0;
    let res0 = norm2(r.as_ref()).powi(2);
    let mut steps = Vec::new();
    let mut dropped_imag: f64 = 0.0;
    if res0 == 0.0 {
        return Ok(RadiResult {
            kt,
            steps,
            converged: true,
            why: String::new(),
            dropped_imag,
            distinct_shifts: 0,
            used_shifts: Vec::new(),
            r,
        });
    }
    let mut chooser = ShiftChooser::new(
        opts.shifts.clone(),
        shift_pairs(op, shifts, opts)?,
        opts.prior.clone(),
    );
    let mut solves = ClosedLoopSolves::new(bq);
    let (mut rank, mut step) = (0usize, 0usize);
    let mut least = f64::INFINITY;
    let (converged, why) = loop {
        if step >= opts.max_steps {
            let last = steps.last().map_or(1.0, |s: &RadiStep| s.residual);
            break (
                false,
                format!(
                    "RADI reached the maximum of {} steps at normalized residual {last:.2e}",
                    opts.max_steps
                ),
            );
        }
        let q =
            crate::riccati::shifts::keep_off(chooser.next(op, trans, bq, &kt, &r)?, &opts.avoid);
        let p = r.ncols();
        let kt_old = kt.clone();
        if q.im == 0.0 {
            let (v, mv) = real_step(op, &mut solves, trans, bq, q.re, &mut r, &mut kt)?;
            chooser.record(op, trans, v, mv, p);
            rank += r.ncols();
            step += 1;
        } else {
            let (v, mv, dropped) = real_pair_step(op, &mut solves, trans, bq, q, &mut r, &mut kt)?;
            chooser.record(op, trans, v, mv, p);
            dropped_imag = dropped_imag.max(dropped);
            rank += 2 * r.ncols();
            step += 2;
        }
        let res = norm2(r.as_ref()).powi(2) / res0;
        let st = RadiStep {
            step,
            shift: [q.re, q.im],
            residual: res,
            rank,
            rel_change: (&kt - &kt_old).norm_l2() / kt.norm_l2().max(1e-300),
        };
        progress(&st);
        steps.push(st);
        if !res.is_finite() {
            return Err(Error::Numerical("RADI residual is not finite".into()));
        }
        least = least.min(res);
        if let Some(end) = stop(res, least, opts.tol) {
            break end;
        }
    };
    Ok(RadiResult {
        kt,
        steps,
        converged,
        why,
        dropped_imag,
        distinct_shifts: chooser.distinct(),
        used_shifts: chooser.used().to_vec(),
        r,
    })
}

/// The shifts RADI chooses from: those with `Re q < 0`, the upper member of
/// each pair; cycled, only as many as fit in the memory budget together (see
/// `fit_capacity`; as candidates for reuse, only those that fit are
/// factored).
fn shift_pairs<O: Operator>(op: &O, shifts: &[c64], opts: &RadiOptions) -> Result<Vec<c64>> {
    let stable: Vec<c64> = shifts.iter().copied().filter(|q| q.re < 0.0).collect();
    let pairs: Vec<c64> = match opts.shifts {
        RadiShiftRule::Cycle => crate::riccati::shifts::fit_capacity(&stable, op.capacity()),
        RadiShiftRule::Hamiltonian { .. } => stable,
    }
    .into_iter()
    .filter(|q| q.im >= 0.0)
    .collect();
    if pairs.is_empty() {
        return Err(Error::Input(
            "RADI needs shifts with negative real part".into(),
        ));
    }
    Ok(pairs)
}

/// A complex pair `q`, `conj(q)` on the real `r` and `kt` ([`complex_pair`]
/// in complex arithmetic, whose results are real up to rounding): the
/// solves `[Re V, Im V]` and their products with `M` for the shift chooser,
/// and the relative size of the imaginary parts dropped.
#[allow(clippy::too_many_arguments)]
fn real_pair_step<O: Operator>(
    op: &O,
    solves: &mut ClosedLoopSolves,
    trans: Trans,
    bq: &Mat<f64>,
    q: c64,
    r: &mut Mat<f64>,
    kt: &mut Mat<f64>,
) -> Result<(Mat<f64>, Mat<f64>, f64)> {
    let (mut rc, mut ktc) = (to_complex(r.as_ref()), to_complex(kt.as_ref()));
    let (v1, mv1) = complex_pair(op, solves, trans, bq, q, &mut rc, &mut ktc)?;
    let (v1r, v1i) = split(v1.as_ref());
    let (mv1r, mv1i) = split(mv1.as_ref());
    let (rr, ri) = split(rc.as_ref());
    let (kr, ki) = split(ktc.as_ref());
    let scale = |re: &Mat<f64>, im: &Mat<f64>| im.norm_l2() / re.norm_l2().max(1e-300);
    let dropped = scale(&rr, &ri).max(scale(&kr, &ki));
    *r = rr;
    *kt = kr;
    Ok((
        hcat(v1r.as_ref(), v1i.as_ref()),
        hcat(mv1r.as_ref(), mv1i.as_ref()),
        dropped,
    ))
}

/// Whether RADI stops at normalized residual `res` (`least`: the smallest
/// so far, this one included), and why: below `tol`, or diverged (100 times
/// its minimum and above 10, as an unstable closed loop makes it).
fn stop(res: f64, least: f64, tol: f64) -> Option<(bool, String)> {
    if res <= tol {
        return Some((
            true,
            format!("normalized residual {res:.2e} below residual_tol {tol:e}"),
        ));
    }
    if res > 10.0 && res > 100.0 * least {
        return Some((
            false,
            format!("RADI diverged (normalized residual grew from {least:.1e} to {res:.1e}): is the closed loop unstable?"),
        ));
    }
    None
}

/// The closed-loop solves of a run, `(op(A) - K^T Bq^T + q M)^-1 X` with
/// `K` changing at every step, by Sherman-Morrison-Woodbury from the other
/// side: with `W = (op(A) + q M)^-T Bq` (the transposed constrained solve,
/// the same factorization; it depends on the shift only and is kept per
/// shift) and `S = I - W^T K^T`,
///
/// ```text
///   (F - K^T Bq^T)^-1 X = F^-1 (X + K^T S^-1 W^T X),
/// ```
///
/// one solve with the `p` columns of `X` per step instead of one with `[X,
/// K^T]` (`p + m` columns).
struct ClosedLoopSolves<'a> {
    bq: &'a Mat<f64>,
    real: HashMap<u64, Mat<f64>>,
    complex: HashMap<(u64, u64), Mat<c64>>,
}

impl<'a> ClosedLoopSolves<'a> {
    fn new(bq: &'a Mat<f64>) -> Self {
        ClosedLoopSolves {
            bq,
            real: HashMap::new(),
            complex: HashMap::new(),
        }
    }

    /// Real shift.
    fn solve_real<O: Operator>(
        &mut self,
        op: &O,
        trans: Trans,
        kt: &Mat<f64>,
        q: f64,
        x: MatRef<'_, f64>,
    ) -> Result<Mat<f64>> {
        let w = match self.real.entry(q.to_bits()) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => e.insert(op.solve_real(q, trans.flip(), self.bq.as_ref())?),
        };
        let rhs = woodbury_rhs(w, kt, x).ok_or_else(|| singular(c64::new(q, 0.0)))?;
        op.solve_real(q, trans, rhs.as_ref())
    }

    /// Complex shift, complex `X` and `K^T`.
    fn solve_complex<O: Operator>(
        &mut self,
        op: &O,
        trans: Trans,
        kt: &Mat<c64>,
        q: c64,
        x: MatRef<'_, c64>,
    ) -> Result<Mat<c64>> {
        let bq = self.bq;
        let w = match self.complex.entry((q.re.to_bits(), q.im.to_bits())) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => {
                e.insert(op.solve_complex(q, trans.flip(), to_complex(bq.as_ref()).as_ref())?)
            }
        };
        let rhs = woodbury_rhs(w, kt, x).ok_or_else(|| singular(q))?;
        op.solve_complex(q, trans, rhs.as_ref())
    }
}

/// The right-hand side `X + K^T S^-1 W^T X`, `S = I - W^T K^T`, whose
/// solve with `op(A) + q M` is the closed loop's (see
/// [`ClosedLoopSolves`]); `None` when `S` is singular.
fn woodbury_rhs<T: crate::algebra::scalar::Scalar>(
    w: &Mat<T>,
    kt: &Mat<T>,
    x: MatRef<'_, T>,
) -> Option<Mat<T>> {
    let m = kt.ncols();
    let cap = Mat::<T>::identity(m, m) - w.transpose() * kt;
    let c = cap.partial_piv_lu().solve(w.transpose() * x);
    crate::algebra::scalar::all_finite(&c).then(|| x.to_owned() + kt * &c)
}

fn singular(q: c64) -> Error {
    Error::Numerical(format!(
        "RADI: the closed-loop matrix is singular at shift {}{:+}i",
        q.re, q.im
    ))
}

/// One step with a real shift (module docs).
fn real_step<O: Operator>(
    op: &O,
    solves: &mut ClosedLoopSolves<'_>,
    trans: Trans,
    bq: &Mat<f64>,
    q: f64,
    r: &mut Mat<f64>,
    kt: &mut Mat<f64>,
) -> Result<(Mat<f64>, Mat<f64>)> {
    let alpha = -2.0 * q;
    let v = alpha.sqrt() * solves.solve_real(op, trans, kt, q, r.as_ref())?;
    let vb = v.transpose() * bq;
    let p = v.ncols();
    let y = Mat::<f64>::identity(p, p) + (1.0 / alpha) * (&vb * vb.transpose());
    let yinv = y.partial_piv_lu().inverse();
    let mv = op.mul_m(v.as_ref());
    let mvy = &mv * &yinv;
    *r += alpha.sqrt() * &mvy;
    *kt += &mvy * &vb;
    Ok((v, mv))
}

/// The two steps of a pair `σ`, `conj(σ)` with one complex solve. With
/// `V_1` from the solve at `σ` (from real `R`, `K`), the second step's
/// `V_2 = (op(A_1) + conj(σ) M)^-1 √α R_1` is `conj(V_1) (I - E) + V_1 E` with
/// `E = (H - G - 2i Im(σ) Ỹ_1)^-1 (α I + H)`, `G = (V_1^H Bq)(V_1^H Bq)^H`,
/// `H = (V_1^H Bq)(V_1^H Bq)^T`: insert it into the closed loop of `K_1` and
/// use `(op(A_0) + conj(σ) M) conj(V_1) = √α R_0` (`R_0` real) and
/// `(op(A_0) + conj(σ) M) V_1 = √α R_0 - 2i Im(σ) M V_1`; both sides then
/// agree term by term. `M V_2` follows from `M V_1` the same way.
fn complex_pair<O: Operator>(
    op: &O,
    solves: &mut ClosedLoopSolves<'_>,
    trans: Trans,
    bq: &Mat<f64>,
    q: c64,
    r: &mut Mat<c64>,
    kt: &mut Mat<c64>,
) -> Result<(Mat<c64>, Mat<c64>)> {
    let alpha = -2.0 * q.re;
    let sa = faer::Scale(c64::new(alpha.sqrt(), 0.0));
    let bqc = to_complex(bq.as_ref());
    let p = r.ncols();
    let eye = Mat::<c64>::identity(p, p);
    // the step at σ
    let v1 = solves.solve_complex(op, trans, kt, q, r.as_ref())? * sa;
    let vb1 = v1.adjoint() * &bqc;
    let g = &vb1 * vb1.adjoint();
    let y1 = &eye + &g * faer::Scale(c64::new(1.0 / alpha, 0.0));
    let (vr, vi) = split(v1.as_ref());
    let mv1 = join(
        op.mul_m(vr.as_ref()).as_ref(),
        op.mul_m(vi.as_ref()).as_ref(),
    );
    update(r, kt, &mv1, &vb1, &y1, sa);
    // the step at conj(σ), without a solve
    let h = &vb1 * vb1.transpose();
    let lhs = &h - &g - &y1 * faer::Scale(c64::new(0.0, 2.0 * q.im));
    let e = lhs
        .partial_piv_lu()
        .solve(&eye * faer::Scale(c64::new(alpha, 0.0)) + &h);
    let f = &eye - &e;
    let conj = |x: &Mat<c64>| Mat::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)].conj());
    let v2 = conj(&v1) * &f + &v1 * &e;
    let mv2 = conj(&mv1) * &f + &mv1 * &e;
    let vb2 = v2.adjoint() * &bqc;
    let y2 = &eye + (&vb2 * vb2.adjoint()) * faer::Scale(c64::new(1.0 / alpha, 0.0));
    update(r, kt, &mv2, &vb2, &y2, sa);
    Ok((v1, mv1))
}

/// `R <- R + √α M V Ỹ^-1`, `K^T <- K^T + M V Ỹ^-1 (V^H Bq)`.
fn update(
    r: &mut Mat<c64>,
    kt: &mut Mat<c64>,
    mv: &Mat<c64>,
    vb: &Mat<c64>,
    y: &Mat<c64>,
    sa: faer::Scale<c64>,
) {
    let mvy = mv * y.partial_piv_lu().inverse();
    *r += &mvy * sa;
    *kt += &mvy * vb;
}

/// The Riccati equation of `opts` by RADI (`prior`: shifts factorized for an
/// earlier λ, candidates for reuse), as [`crate::newton::solve`] takes
/// it (the same checks, projected constant term and initial gain; `k0` must
/// come with an `X0`, see the module docs), stopping at the normalized
/// residual `opts.residual_tol` (default 1e-10; the same definition as
/// Newton's) or after `opts.max_adi` steps. Shifts: Penzl's of the closed loop
/// of `k0` (`ShiftSource::Penzl`), or the given list, cycled.
#[allow(clippy::too_many_arguments)]
pub fn solve<O: Operator>(
    op: &O,
    bq: &Mat<f64>,
    cq: &Mat<f64>,
    k0: Option<&Mat<f64>>,
    prior: &[c64],
    opts: &crate::newton::NewtonOptions,
    events: &mut dyn FnMut(crate::newton::Event<'_>),
) -> Result<crate::newton::NewtonResult> {
    use crate::newton::{Event, Problem, ShiftPlan, ShiftSource};
    let problem = Problem::new(op, bq, cq, opts)?;
    let kt0 = problem.initial_gain(op, k0)?;
    let sopts = match &opts.shifts {
        ShiftSource::Projection => crate::newton::NewtonOptions {
            shifts: ShiftSource::Penzl {
                kp: 50,
                km: 25,
                l0: 20,
            },
            ..opts.clone()
        },
        _ => opts.clone(),
    };
    let plan = ShiftPlan::initial(op, &problem, kt0.as_ref(), &sopts, k0.is_some(), true)?;
    if k0.is_none() && !plan.info.unstable.is_empty() {
        // both Arnoldi processes, and both members of a pair, may show the
        // same value: each once
        let mut once: Vec<String> = Vec::new();
        for &(re, im) in &plan.info.unstable {
            let v = crate::spectrum::format_eigenvalue(c64::new(re, im.abs()));
            if !once.contains(&v) {
                once.push(v);
            }
        }
        events(Event::Note(&format!(
            "the open loop's Ritz values show it unstable ({}); RADI runs from zero (it needs no stabilizing start), its shifts kept off their mirror images",
            once.join(", ")
        )));
    }
    events(Event::Shifts(&plan.shifts));
    // a shift at the mirror image -λ of an open-loop eigenvalue λ makes
    // `op(A) + q M`, which the closed loop's solves factor, singular
    let mut avoid = opts.avoid_shifts.clone();
    if k0.is_none() {
        avoid.extend(
            plan.info
                .unstable
                .iter()
                .map(|&(re, im)| c64::new(-re, -im)),
        );
    }
    let ropts = RadiOptions {
        tol: opts.residual_tol.unwrap_or(RESIDUAL_TOL),
        max_steps: opts.max_adi,
        shifts: opts.radi_shifts.clone(),
        prior: prior.to_vec(),
        avoid,
    };
    let r = radi(
        op,
        problem.trans,
        bq,
        problem.pcq.clone(),
        kt0,
        &plan.shifts,
        &ropts,
        &mut |st| events(Event::Radi(st)),
    )?;
    Ok(crate::newton::NewtonResult {
        k: r.kt.transpose().to_owned(),
        steps: Vec::new(),
        converged: r.converged,
        why: r.why,
        shifts: plan.shifts,
        shift_info: plan.info,
        z: None,
        shift_seconds: plan.seconds,
        shifts_refreshed: Vec::new(),
        shift_sets: plan.sets,
        radi: r.steps,
        radi_shifts_used: r.used_shifts,
        residual: Some(crate::algebra::lowrank::SymLowRank::weighted(
            r.r.as_ref(),
            &vec![1.0; r.r.ncols()],
        )),
    })
}
