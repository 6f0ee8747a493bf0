//! Low-rank ADI for the projected Lyapunov equation of one Newton step
//!
//! ```text
//!   op(Ã) X M + M X op(Ã)^T = -W W^T       (op(Ã) = (A - B K)^T for control)
//! ```
//!
//! in the residual-factor formulation with real arithmetic for complex
//! conjugate shift pairs (Benner, Kürschner, Saak 2013, "Efficient handling of
//! complex shift parameters in the low-rank ADI method"). The residual is
//! `W_i W_i^T`, so its norm `||W_i||_2^2` costs no extra solve. The right-hand
//! side factor must already be projected (`Π~ W`); every `V_i` then lies on the
//! manifold and every `W_i` stays in the range of `Π~` (seed paper, Alg. 1).
//!
//! The feedback is accumulated on the fly, `K^T += (M Z_i)(Z_i^T Bq)`, so the
//! factor `Z` need not be stored (Alg. 1, lines 4 and 7).
//!
//! An indefinite right-hand side `-W D W^T` (`D` diagonal, `±1`: the Riccati
//! residual that the residual form of Newton's step has on its right) is
//! handled by the same recursion in `LDL^T` form (Lang, Mena, Saak 2014): each
//! column keeps its sign, `X ≈ Σ Z_i D Z_i^T`, the residual is `W_i D W_i^T`
//! and its norm a small QR.

use crate::algebra::lowrank::SymLowRank;
use crate::algebra::sparse::{hcat, norm2};
use crate::error::Result;
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::{split, to_complex, Operator};
use crate::riccati::shifts;
use faer::{c64, Mat};

/// How shifts evolve during ADI.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum ShiftMode {
    /// Cycle through a fixed list (Penzl, file).
    Fixed,
    /// Recompute from the iterates of each sweep (self-generating).
    Projection,
}

/// Options of one ADI run.
#[derive(Clone, Debug)]
pub struct AdiOptions {
    /// Stop when `||W_i||^2 <= tol * ||W_0||^2`.
    pub tol: f64,
    pub max_steps: usize,
    pub mode: ShiftMode,
    /// Keep the low-rank factor `Z`.
    pub keep_z: bool,
    /// Number of shifts generated per sweep in projection mode.
    pub max_shifts: usize,
    /// Points a shift must keep off ([`crate::riccati::shifts::keep_off`]).
    pub avoid: Vec<c64>,
}

/// Outcome of one ADI run.
pub struct AdiResult {
    /// Accumulated `K^T = M Z Z^T Bq` (n x r).
    pub kt: Mat<f64>,
    /// Final residual factor.
    pub w: Mat<f64>,
    /// Relative residual `||W_i||^2 / ||W_0||^2` after each step.
    pub res: Vec<f64>,
    pub converged: bool,
    /// Why it stopped when not converged.
    pub why: String,
    pub z: Option<Mat<f64>>,
    /// Shifts in the order used.
    pub used: Vec<c64>,
}

/// Run LR-ADI on the closed loop `cl` with projected right-hand-side factor
/// `w0` (`-W W^T`, or `-W D W^T` with `signs = Some(D)`; the final residual
/// factor `w` of the result carries the same signs). `shifts` is the
/// current shift list (replaced in projection mode). `progress(step, rel_res)`
/// is called after every step.
pub fn lradi<O: Operator>(
    cl: &mut ClosedLoop<'_, O>,
    bq: &Mat<f64>,
    w0: Mat<f64>,
    signs: Option<&[f64]>,
    shifts: &mut Vec<c64>,
    opts: &AdiOptions,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<AdiResult> {
    let n = cl.n();
    let r = bq.ncols();
    let mut kt = Mat::<f64>::zeros(n, r);
    let mut w = w0;
    if let Some(d) = signs {
        assert_eq!(d.len(), w.ncols(), "one sign per column of W");
    }
    // ||W D W^T||_2 (= ||W||_2^2 for D = I)
    let resnorm = |w: &Mat<f64>| match signs {
        None => norm2(w.as_ref()).powi(2),
        Some(d) => SymLowRank::weighted(w.as_ref(), d).norm2(),
    };
    let res0 = resnorm(&w);
    let mut res = Vec::new();
    // the kept factor's blocks, joined once at the end (appending to one
    // matrix step by step copied it whole every step: quadratic)
    let mut z: Option<Vec<Mat<f64>>> = if opts.keep_z { Some(Vec::new()) } else { None };
    let join_z = |z: Option<Vec<Mat<f64>>>| {
        z.map(|blocks| {
            let cols: usize = blocks.iter().map(|b| b.ncols()).sum();
            let mut out = Mat::zeros(n, cols);
            let mut at = 0;
            for b in &blocks {
                out.as_mut().subcols_mut(at, b.ncols()).copy_from(b);
                at += b.ncols();
            }
            out
        })
    };
    let mut used = Vec::new();
    if res0 == 0.0 {
        return Ok(AdiResult {
            kt,
            w,
            res,
            converged: true,
            why: String::new(),
            z: join_z(z),
            used,
        });
    }
    let mut sweep_vs: Mat<f64> = Mat::zeros(n, 0);
    // smallest relative residual so far
    let mut least = f64::INFINITY;
    let mut k = 0usize; // position in the shift list
    let mut step = 0usize;
    let (converged, why) = 'adi: loop {
        if step >= opts.max_steps {
            let last = res.last().copied().unwrap_or(1.0);
            break 'adi (
                false,
                format!(
                    "ADI reached the maximum of {} steps at relative residual {last:.2e}",
                    opts.max_steps
                ),
            );
        }
        if shifts.is_empty() {
            break 'adi (false, "no shifts".into());
        }
        if k >= shifts.len() {
            k = 0;
            if opts.mode == ShiftMode::Projection && sweep_vs.ncols() > 0 {
                renew_projection_shifts(cl, &sweep_vs, shifts, opts.max_shifts)?;
                sweep_vs = Mat::zeros(n, 0);
            }
        }
        let q0 = shifts[k];
        let q = crate::riccati::shifts::keep_off(q0, &opts.avoid);
        used.push(q);
        let block = if q.im == 0.0 {
            k += 1;
            step += 1;
            real_step(cl, q.re, &mut w)?
        } else {
            used.push(q.conj());
            // the list holds q followed by conj(q)
            k += if k + 1 < shifts.len() && shifts[k + 1] == q0.conj() {
                2
            } else {
                1
            };
            step += 2;
            pair_step(cl, q, &mut w)?
        };
        add_to_gain(&mut kt, &mut z, &block, bq, signs);
        if opts.mode == ShiftMode::Projection {
            sweep_vs = hcat(sweep_vs.as_ref(), block.v.as_ref());
        }
        let rel = resnorm(&w) / res0;
        res.push(rel);
        progress(step, rel);
        least = least.min(rel);
        if let Some(end) = stop(rel, least, opts.tol) {
            break 'adi end;
        }
    };
    Ok(AdiResult {
        kt,
        w,
        res,
        converged,
        why,
        z: join_z(z),
        used,
    })
}

/// `K^T += (M Z_i) D (Z_i^T Bq)` for the step's block `Z_i` (`M Z_i` known
/// from the residual update; `D` the signs, cycled over the two blocks of a
/// complex pair), and `Z_i` appended to `z` when it is kept.
fn add_to_gain(
    kt: &mut Mat<f64>,
    z: &mut Option<Vec<Mat<f64>>>,
    block: &Block,
    bq: &Mat<f64>,
    signs: Option<&[f64]>,
) {
    let mut zb = block.z.transpose() * bq;
    if let Some(d) = signs {
        for i in 0..zb.nrows() {
            let di = d[i % d.len()];
            for j in 0..zb.ncols() {
                zb[(i, j)] *= di;
            }
        }
    }
    *kt += &block.mz * &zb;
    if let Some(zz) = z.as_mut() {
        zz.push(block.z.clone());
    }
}

/// At the end of a sweep with projection shifts: the new shifts from the
/// sweep's solves (kept when the projection gives none).
fn renew_projection_shifts<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    sweep_vs: &Mat<f64>,
    shifts: &mut Vec<c64>,
    max_shifts: usize,
) -> Result<()> {
    let new = shifts::projection(cl, sweep_vs.as_ref(), max_shifts)?;
    if !new.is_empty() {
        *shifts = new;
    }
    Ok(())
}

/// One step's columns of the factor `Z` (`z`, and `M z` from the residual
/// update) and its solves `v` (for the projection shifts).
struct Block {
    z: Mat<f64>,
    mz: Mat<f64>,
    v: Mat<f64>,
}

/// A real shift `q` (Alg. 1, lines 3 and 6): `V = (A + q M)^-1 W` on the
/// manifold, `W <- W - 2 q M V`, `Z_i = sqrt(-2 q) V`.
fn real_step<O: Operator>(cl: &ClosedLoop<'_, O>, q: f64, w: &mut Mat<f64>) -> Result<Block> {
    let v = cl.solve_real(q, w.as_ref())?;
    let mv = cl.op.mul_m(v.as_ref());
    *w += (-2.0 * q) * &mv;
    let c = (-2.0 * q).sqrt();
    Ok(Block {
        z: c * &v,
        mz: c * &mv,
        v,
    })
}

/// A complex pair `q`, `conj(q)` in one complex solve with real updates
/// (Benner, Kürschner, Saak 2013): `V = (A + q M)^-1 W`, `γ = 2 sqrt(-Re q)`,
/// `δ = Re q / Im q`, `W <- W + γ^2 M (Re V + δ Im V)`, and the two real
/// blocks `γ (Re V + δ Im V)`, `γ sqrt(δ^2 + 1) Im V` of `Z`.
fn pair_step<O: Operator>(cl: &ClosedLoop<'_, O>, q: c64, w: &mut Mat<f64>) -> Result<Block> {
    let v = cl.solve_complex(q, to_complex(w.as_ref()).as_ref())?;
    let (vr, vi) = split(v.as_ref());
    let gamma = 2.0 * (-q.re).sqrt();
    let delta = q.re / q.im;
    let vrd = &vr + delta * &vi;
    let mv = cl.op.mul_m(hcat(vrd.as_ref(), vi.as_ref()).as_ref());
    let r = vrd.ncols();
    let (mvrd, mvi) = (mv.as_ref().subcols(0, r), mv.as_ref().subcols(r, r));
    *w += (gamma * gamma) * mvrd;
    let c2 = gamma * (delta * delta + 1.0).sqrt();
    let (z1, z2) = (gamma * &vrd, c2 * &vi);
    let (mz1, mz2) = (gamma * mvrd, c2 * mvi);
    Ok(Block {
        z: hcat(z1.as_ref(), z2.as_ref()),
        mz: hcat(mz1.as_ref(), mz2.as_ref()),
        v: hcat(vr.as_ref(), vi.as_ref()),
    })
}

/// Whether ADI stops after a step at relative residual `rel` (`least`: the
/// smallest so far, this one included), and why: converged below `tol`, or
/// not finite, or diverged (above 1e12, or an unstable closed loop's
/// geometric growth after a first decrease: 100 times its minimum and
/// above 10).
fn stop(rel: f64, least: f64, tol: f64) -> Option<(bool, String)> {
    if !rel.is_finite() {
        return Some((false, "ADI residual is not finite".into()));
    }
    if rel <= tol {
        return Some((true, String::new()));
    }
    if rel > 1e12 {
        return Some((
            false,
            format!("ADI diverged (relative residual {rel:.1e}): is the closed loop unstable?"),
        ));
    }
    if rel > 10.0 && rel > 100.0 * least {
        return Some((
            false,
            format!(
                "ADI diverged (relative residual grew from {least:.1e} to {rel:.1e}): is the closed loop unstable?"
            ),
        ));
    }
    None
}
