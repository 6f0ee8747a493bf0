//! Time integration of the linearized system of a bundle, open or closed
//! loop: the index-2 DAE
//!
//! ```text
//!   M x' = (A - B K) x + G~ p,    0 = G~^T x          (seed paper, eq. 2.12/2.16)
//! ```
//!
//! by the trapezoidal rule (Crank-Nicolson) with the pressure as the Lagrange
//! multiplier of the new time level:
//!
//! ```text
//!   (M - h/2 A_K) x_{k+1} + G~ λ = (M + h/2 A_K) x_k,    G~^T x_{k+1} = 0.
//! ```
//!
//! The pressure of the old level lies in the range of `G~` and is absorbed
//! into `λ`, so this is exactly the trapezoidal rule for the ODE on the hidden
//! manifold: A-stable, second order, no drift off `G~^T x = 0`. With
//! `q = -2/h`, `M - h/2 A_K = -(h/2) (A_K + q M)`, so every step is one
//! constrained solve with the real shift `q` through the operator (one
//! factorization for the whole run, cached) and the feedback by Woodbury
//! ([`ClosedLoop`] with `U = B`, `V = K^T`).

use crate::error::{Error, Result};
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::{Operator, Trans};
use faer::Mat;
use serde::Serialize;
use std::time::Instant;

/// Time grid of a run.
#[derive(Clone, Debug, Serialize)]
pub struct SimOptions {
    pub t_end: f64,
    pub dt: f64,
    /// Keep every `every`-th step in the trajectory (the growth rate uses all).
    pub every: usize,
}

/// One run: samples of time, energy `x^T M x`, `|u|` with `u = -K x`, and
/// the outputs `y = C x`.
#[derive(Clone, Debug, Serialize)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub energy: Vec<f64>,
    pub u_norm: Vec<f64>,
    /// `y[i]`: the outputs at `t[i]`.
    #[serde(skip)]
    pub y: Vec<Vec<f64>>,
    /// Least-squares slope of `ln(energy) / 2` over the second half of the
    /// run (every step): the decay or growth rate of the perturbation.
    pub growth_rate: f64,
    pub steps: usize,
    pub seconds: f64,
    /// `|xk|` of a dynamic controller's state at `t[i]` (empty without one).
    #[serde(skip)]
    pub controller_norm: Vec<f64>,
}

/// Check the options before any work.
pub fn check(opts: &SimOptions) -> Result<()> {
    if !(opts.dt > 0.0 && opts.dt.is_finite()) {
        return Err(Error::Input(format!(
            "--dt must be positive, got {}",
            opts.dt
        )));
    }
    if !(opts.t_end > 0.0 && opts.t_end.is_finite()) {
        return Err(Error::Input(format!(
            "--t-end must be positive, got {}",
            opts.t_end
        )));
    }
    if opts.every == 0 {
        return Err(Error::Input("--every must be at least 1, got 0".into()));
    }
    if opts.t_end / opts.dt > 1e8 {
        return Err(Error::Input(format!(
            "--t-end {} / --dt {} is more than 1e8 steps",
            opts.t_end, opts.dt
        )));
    }
    Ok(())
}

/// `x` projected M-orthogonally onto the hidden manifold and M-normalized
/// (`x^T M x = 1`), with the relative size of the part removed.
pub fn on_manifold<O: Operator>(op: &O, x: &Mat<f64>) -> Result<(Mat<f64>, f64)> {
    let mx = op.mul_m(x.as_ref());
    let y = op.solve_m(mx.as_ref())?;
    let energy = |v: &Mat<f64>, mv: &Mat<f64>| (v.transpose() * mv)[(0, 0)];
    let my = op.mul_m(y.as_ref());
    let (ex, ey) = (energy(x, &mx), energy(&y, &my));
    if !(ey > 0.0) || !ey.is_finite() {
        return Err(Error::Input(
            "the initial state has no component on the hidden manifold (G~^T x = 0)".into(),
        ));
    }
    let d = &y - x;
    let md = op.mul_m(d.as_ref());
    let removed = (energy(&d, &md).max(0.0) / ex.max(1e-300)).sqrt();
    Ok((y * faer::Scale(1.0 / ey.sqrt()), removed))
}

/// The real part (or, if larger, the imaginary part) of the right
/// eigenvector of the open loop's rightmost eigenvalue, on the manifold and
/// M-normalized, with that eigenvalue: the initial state that shows the
/// growth (or slowest decay) of the linearization. The rightmost eigenvalue
/// found by [`crate::spectrum::rightmost`]; when its discs along the
/// imaginary axis hold none (a strongly damped system), shifts further left
/// on the real axis.
pub fn rightmost_state<O: Operator>(op: &O) -> Result<(Mat<f64>, faer::c64)> {
    let n = op.n();
    let sopts = crate::spectrum::SpectrumOptions {
        keep_vectors: true,
        ..Default::default()
    };
    let mut sp = {
        let cl = ClosedLoop::new(op, Trans::N, None, Mat::zeros(n, 1));
        crate::spectrum::rightmost(&cl, &sopts)?
    };
    // a strongly damped system: the discs along the axis are empty, so look
    // left of the disc at 0, on the real axis, one radius further each time
    let r0 = sp.shifts.first().map_or(1.0, |r| r.radius.max(1e-3));
    for k in 1..=4 {
        if !sp.eigenvalues.is_empty() {
            break;
        }
        let opts = crate::spectrum::SpectrumOptions {
            max_shifts: 1,
            omega_max: Some(0.0),
            extra_shifts: vec![faer::c64::new(-(k as f64) * r0, 0.0)],
            ..sopts.clone()
        };
        let cl = ClosedLoop::new(op, Trans::N, None, Mat::zeros(n, 1));
        sp = crate::spectrum::rightmost(&cl, &opts)?;
    }
    let e = sp.rightmost().ok_or_else(|| {
        Error::Numerical(
            "no eigenvalue of the open loop found for the rightmost initial state".into(),
        )
    })?;
    let v = e
        .vector
        .as_ref()
        .ok_or_else(|| Error::Numerical("the rightmost eigenvector was not kept".into()))?;
    let re = Mat::from_fn(n, 1, |i, _| v[(i, 0)].re);
    let im = Mat::from_fn(n, 1, |i, _| v[(i, 0)].im);
    let x = if re.norm_l2() >= im.norm_l2() { re } else { im };
    let (x, _) = on_manifold(op, &x)?;
    Ok((x, e.value()))
}

/// Integrate from `x0` (on the manifold) with the feedback `k` (rows: inputs;
/// `None`: open loop); `b` is the input matrix (n x inputs), `ct` the output
/// matrix transposed (n x p). `progress` gets the fraction done.
pub fn simulate<O: Operator>(
    op: &O,
    b: &Mat<f64>,
    k: Option<&Mat<f64>>,
    ct: &Mat<f64>,
    x0: &Mat<f64>,
    opts: &SimOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<Trajectory> {
    check(opts)?;
    // A - B K as op(A) - U V^T with U = B, V = K^T
    let cl = ClosedLoop::new(
        op,
        Trans::N,
        k.map(|_| b.clone()),
        match k {
            Some(k) => k.transpose().to_owned(),
            None => Mat::zeros(b.nrows(), b.ncols()),
        },
    );
    trapezoidal(&cl, x0.clone(), opts, progress, &|x, mx| Observed {
        energy: (x.transpose() * mx)[(0, 0)],
        u_norm: k.map_or(0.0, |k| (k * x).norm_l2()),
        y: ct.transpose() * x,
        xk_norm: None,
    })
}

/// What a run records of a state.
struct Observed {
    energy: f64,
    u_norm: f64,
    y: Mat<f64>,
    xk_norm: Option<f64>,
}

/// The trapezoidal rule on `cl` from `x0` (module docs): every step one
/// constrained solve at `q = -2/h`; `observe(x, M x)` says what to record.
fn trapezoidal<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    x0: Mat<f64>,
    opts: &SimOptions,
    progress: &mut dyn FnMut(f64),
    observe: &dyn Fn(&Mat<f64>, &Mat<f64>) -> Observed,
) -> Result<Trajectory> {
    let t0 = Instant::now();
    let steps = (opts.t_end / opts.dt).round().max(1.0) as usize;
    let h = opts.t_end / steps as f64;
    let q = -2.0 / h;
    let mut x = x0;
    let mut traj = Trajectory {
        t: Vec::new(),
        energy: Vec::new(),
        u_norm: Vec::new(),
        y: Vec::new(),
        growth_rate: f64::NAN,
        steps,
        seconds: 0.0,
        controller_norm: Vec::new(),
    };
    let mut all: Vec<(f64, f64)> = Vec::with_capacity(steps + 1);
    let mut mx = cl.op.mul_m(x.as_ref());
    for i in 0..=steps {
        let t = i as f64 * h;
        let o = observe(&x, &mx);
        if !o.energy.is_finite() {
            return Err(Error::Numerical(format!(
                "the simulation blew up at t = {t:.4} (energy not finite)"
            )));
        }
        all.push((t, o.energy));
        if i % opts.every == 0 || i == steps {
            traj.t.push(t);
            traj.energy.push(o.energy);
            traj.u_norm.push(o.u_norm);
            traj.y.push((0..o.y.nrows()).map(|r| o.y[(r, 0)]).collect());
            if let Some(v) = o.xk_norm {
                traj.controller_norm.push(v);
            }
        }
        if i == steps {
            break;
        }
        // rhs' = -(2/h) (M + h/2 A_K) x
        let rhs = (&mx + cl.mul_a(x.as_ref()) * faer::Scale(0.5 * h)) * faer::Scale(-2.0 / h);
        x = cl.solve_real(q, rhs.as_ref())?;
        mx = cl.op.mul_m(x.as_ref());
        progress((i + 1) as f64 / steps as f64);
    }
    traj.growth_rate = growth_rate(&all);
    traj.seconds = t0.elapsed().as_secs_f64();
    Ok(traj)
}

/// Integrate plant + dynamic controller (`xk' = ak xk + bk y`, `u = ck xk`,
/// `y = C x`; see [`crate::controller::controlled`]) from `x0` (plant, on
/// the manifold) and `xk = 0`, by the same trapezoidal rule on the coupled
/// system: each step one solve with the plant's factorization at `q = -2/h`
/// and the controller block eliminated, so the coupling is implicit and the
/// scheme stays A-stable for the whole loop. The energy is the plant's `x^T
/// M x`; `u_norm` is `|ck xk|` and `controller_norm` `|xk|`.
#[allow(clippy::too_many_arguments)]
pub fn simulate_with_controller<O: Operator>(
    op: &O,
    b: &Mat<f64>,
    ct: &Mat<f64>,
    ak: &Mat<f64>,
    bk: &Mat<f64>,
    ck: &Mat<f64>,
    x0: &Mat<f64>,
    opts: &SimOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<Trajectory> {
    use crate::controller::controlled::ControlledPlant;
    check(opts)?;
    let cp = ControlledPlant::new(
        op,
        b.clone(),
        ct.clone(),
        ak.clone(),
        bk.clone(),
        ck.clone(),
    )?;
    let (n, r) = (op.n(), ak.nrows());
    let cl = ClosedLoop::new(&cp, Trans::N, None, Mat::zeros(n + r, 1));
    let mut x = Mat::zeros(n + r, 1);
    x.as_mut().subrows_mut(0, n).copy_from(x0);
    trapezoidal(&cl, x, opts, progress, &|x, mx| {
        let (xp, xk) = (x.as_ref().subrows(0, n), x.as_ref().subrows(n, r));
        Observed {
            energy: (xp.transpose() * mx.as_ref().subrows(0, n))[(0, 0)],
            u_norm: (ck * xk).norm_l2(),
            y: ct.transpose() * xp,
            xk_norm: Some(xk.norm_l2()),
        }
    })
}

/// Least-squares slope of `ln(e) / 2` against `t` over the second half.
pub fn growth_rate(samples: &[(f64, f64)]) -> f64 {
    let t_end = samples.last().map_or(0.0, |s| s.0);
    let pts: Vec<(f64, f64)> = samples
        .iter()
        .filter(|(t, e)| *t >= 0.5 * t_end && *e > 0.0)
        .map(|&(t, e)| (t, 0.5 * e.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return f64::NAN;
    }
    let (st, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mt, my) = (st / n, sy / n);
    let (num, den) = pts.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - mt) * (p.1 - my), a.1 + (p.0 - mt).powi(2))
    });
    num / den
}

#[cfg(test)]
mod tests {
    use super::growth_rate;

    #[test]
    fn growth_rate_of_an_exponential() {
        let s: Vec<(f64, f64)> = (0..=100)
            .map(|i| {
                let t = i as f64 * 0.1;
                (t, (2.0 * -0.3 * t).exp() * 5.0)
            })
            .collect();
        assert!((growth_rate(&s) + 0.3).abs() < 1e-12);
    }
}
