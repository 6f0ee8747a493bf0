//! The steady state on tetrahedra: the stationary Navier-Stokes solution w
//! by Newton's method from the Stokes solution (continuation in Re where
//! Newton does not converge directly), then the stationary concentration
//! c_w (the 3-D counterpart of [`crate::steady`]).
//!
//! The residual, with the Robin penalty on the control patches Γc:
//! `R_u = ν K u + N(u) - G p + (1/ε) M_Γc (u - g)`, `R_p = -G^T u`, with `K`
//! the vector Laplacian's stiffness, `N(u) = ∫ (u·∇)u·v`, `G[(i,d),k] = ∫ ψ_k
//! ∂_d φ_i` (as in 2-D: `M z' = A z + G p`, `0 = G^T z` after linearizing).

use crate::assembly::Triplets;
use crate::fem::tet_flow::TetFlowSpace;
use crate::steady::{lu_solve, mul, NewtonStep, SteadyFlow, SteadyOptions};
use crate::tet_space::{convection, convection_residual, stokes_blocks};
use flowlqr::sparse::Csc;
use flowlqr::{Error, Result};

/// The parts of the flow operator that do not change in Newton's method,
/// on all unknowns.
pub struct FlowOperators {
    /// `∫ ∇u : ∇v` (ν = 1), 3 nnodes square.
    pub k: Csc,
    /// The velocity mass.
    pub m: Triplets,
    /// `G`, 3 nnodes x nvert.
    pub g: Csc,
    pub g_triplets: Triplets,
    /// `(1/ε) M_Γc`.
    pub robin: Csc,
    pub robin_triplets: Triplets,
    pub k_triplets: Triplets,
    /// `(1/ε) M_Γc g` of the steady Robin data.
    pub robin_load: Vec<f64>,
}

impl FlowOperators {
    /// Assemble on `s` with penalty `eps` and the steady Robin data's load
    /// `robin_load` (already divided by ε).
    pub fn new(s: &TetFlowSpace, eps: f64, robin_load: Vec<f64>) -> FlowOperators {
        let (n, np) = (3 * s.nnodes(), s.nvert());
        let (k, m, d) = stokes_blocks(&s.space, 1.0);
        // G = D^T
        let g = Triplets {
            rows: d.cols.clone(),
            cols: d.rows.clone(),
            vals: d.vals.clone(),
        };
        let mut robin = s.face_mass(|t| t.velocity_robin());
        for v in &mut robin.vals {
            *v /= eps;
        }
        FlowOperators {
            k: k.csc(n, n),
            m,
            g: g.csc(n, np),
            robin: robin.csc(n, n),
            g_triplets: g,
            robin_triplets: robin,
            k_triplets: k,
            robin_load,
        }
    }

    /// `R_u`, `R_p` at (u, p) with viscosity `nu` (`convection` false:
    /// Stokes; `boundary` false: the volume terms alone, for forces).
    pub fn residual(
        &self,
        s: &TetFlowSpace,
        nu: f64,
        convection_on: bool,
        boundary: bool,
        u: &[f64],
        p: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let mut ru = mul(&self.k, u);
        for v in &mut ru {
            *v *= nu;
        }
        if convection_on {
            let c = convection_residual(&s.space, u);
            for (r, c) in ru.iter_mut().zip(c) {
                *r += c;
            }
        }
        let gp = mul(&self.g, p);
        for (r, v) in ru.iter_mut().zip(gp) {
            *r -= v;
        }
        if boundary {
            let mu = mul(&self.robin, u);
            for ((r, a), b) in ru.iter_mut().zip(mu).zip(&self.robin_load) {
                *r += a - b;
            }
        }
        let gt = self.g.transpose();
        let rp = mul(&gt, u).into_iter().map(|v| -v).collect();
        (ru, rp)
    }

    /// `∂R_u/∂u` at u: `ν K + N'(u) + (1/ε) M_Γc` (triplets on all unknowns).
    pub fn jacobian(&self, s: &TetFlowSpace, nu: f64, convection_on: bool, u: &[f64]) -> Triplets {
        let mut j = Triplets::with_capacity(self.k_triplets.vals.len() * 4);
        for k in 0..self.k_triplets.vals.len() {
            j.push(
                self.k_triplets.rows[k],
                self.k_triplets.cols[k],
                nu * self.k_triplets.vals[k],
            );
        }
        let r = &self.robin_triplets;
        for k in 0..r.vals.len() {
            j.push(r.rows[k], r.cols[k], r.vals[k]);
        }
        if convection_on {
            let (_, jc) = convection(&s.space, u);
            for k in 0..jc.vals.len() {
                j.push(jc.rows[k], jc.cols[k], jc.vals[k]);
            }
        }
        j
    }
}

fn free_norm(s: &TetFlowSpace, ru: &[f64], rp: &[f64]) -> f64 {
    (s.vel_free_list.iter().map(|&i| ru[i] * ru[i]).sum::<f64>()
        + rp.iter().map(|v| v * v).sum::<f64>())
    .sqrt()
}

/// `[[J_ff, -G_f], [-G_f^T, 0]]` on the free unknowns.
fn newton_matrix(s: &TetFlowSpace, jac: &Triplets, g: &Triplets) -> Csc {
    let nf = s.vel_free_list.len();
    let np = s.nvert();
    let mut t = Triplets::with_capacity(jac.vals.len() + 2 * g.vals.len());
    for k in 0..jac.vals.len() {
        let (i, j) = (s.vel_free[jac.rows[k]], s.vel_free[jac.cols[k]]);
        if i != usize::MAX && j != usize::MAX {
            t.push(i, j, jac.vals[k]);
        }
    }
    for k in 0..g.vals.len() {
        let i = s.vel_free[g.rows[k]];
        if i != usize::MAX {
            t.push(i, nf + g.cols[k], -g.vals[k]);
            t.push(nf + g.cols[k], i, -g.vals[k]);
        }
    }
    t.csc(nf + np, nf + np)
}

/// One stage of Newton's method at viscosity `nu` from (u, p), with
/// backtracking on the residual norm; whether it reached `target`.
#[allow(clippy::too_many_arguments)]
fn newton(
    s: &TetFlowSpace,
    ops: &FlowOperators,
    nu: f64,
    conv: bool,
    u: &mut [f64],
    p: &mut [f64],
    target: f64,
    opts: &SteadyOptions,
    history: &mut Vec<NewtonStep>,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<(bool, f64)> {
    let nf = s.vel_free_list.len();
    let mut last = f64::INFINITY;
    // the residuals of the last four steps
    let mut window = [f64::INFINITY; 4];
    for it in 0..=opts.max_newton {
        let (ru, rp) = ops.residual(s, nu, conv, true, u, p);
        let norm = free_norm(s, &ru, &rp);
        let step = NewtonStep {
            re: 1.0 / nu,
            stokes: !conv,
            iteration: it,
            residual: norm,
        };
        log(&step);
        history.push(step);
        if !norm.is_finite() {
            return Ok((false, norm));
        }
        if norm <= target {
            return Ok((true, norm));
        }
        // diverging, or stagnating (four steps without halving the residual):
        // continuation in Re does better than more steps (each is an LU)
        if it == opts.max_newton || (it >= 3 && norm > 10.0 * last) {
            return Ok((false, norm));
        }
        if it >= 4 && norm > 0.5 * window[it % 4] {
            return Ok((false, norm));
        }
        window[it % 4] = norm;
        last = norm;
        let a = newton_matrix(s, &ops.jacobian(s, nu, conv, u), &ops.g_triplets);
        let mut rhs: Vec<f64> = s.vel_free_list.iter().map(|&i| -ru[i]).collect();
        rhs.extend(rp.iter().map(|v| -v));
        let dx = lu_solve("steady Navier-Stokes Newton matrix (3-D)", &a, &rhs)?;
        let (u0, p0) = (u.to_vec(), p.to_vec());
        let mut t = 1.0;
        loop {
            for (k, &i) in s.vel_free_list.iter().enumerate() {
                u[i] = u0[i] + t * dx[k];
            }
            for k in 0..s.nvert() {
                p[k] = p0[k] + t * dx[nf + k];
            }
            if t < 1.0 / 32.0 {
                break;
            }
            let (ru, rp) = ops.residual(s, nu, conv, true, u, p);
            if free_norm(s, &ru, &rp) < (1.0 - 1e-4 * t) * norm {
                break;
            }
            t *= 0.5;
        }
    }
    Ok((false, last))
}

/// The steady flow at viscosity `nu`: Dirichlet values `ubc` (full vector,
/// used at the fixed unknowns), Stokes start, Newton, continuation in
/// `1/ν` halving the step where Newton fails.
pub fn solve_flow(
    s: &TetFlowSpace,
    ops: &FlowOperators,
    nu: f64,
    ubc: &[f64],
    opts: &SteadyOptions,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<SteadyFlow> {
    let mut u: Vec<f64> = (0..ubc.len())
        .map(|i| {
            if s.vel_free[i] == usize::MAX {
                ubc[i]
            } else {
                0.0
            }
        })
        .collect();
    let mut p = vec![0.0; s.nvert()];
    let mut history = Vec::new();
    let r0 = {
        let (ru, rp) = ops.residual(s, nu, false, true, &u, &p);
        free_norm(s, &ru, &rp)
    };
    let target = (opts.tol * r0).max(1e-14);
    let (ok, res) = newton(
        s,
        ops,
        nu,
        false,
        &mut u,
        &mut p,
        target,
        opts,
        &mut history,
        log,
    )?;
    if !ok {
        return Err(Error::Numerical(format!(
            "steady Stokes problem (3-D) did not converge (residual {res:.3e})"
        )));
    }
    let re_target = 1.0 / nu;
    let (mut re_done, mut re_try, mut failures) = (0.0, re_target, 0);
    loop {
        let (us, ps) = (u.clone(), p.clone());
        let (ok, res) = newton(
            s,
            ops,
            1.0 / re_try,
            true,
            &mut u,
            &mut p,
            target,
            opts,
            &mut history,
            log,
        )?;
        if ok && re_try >= re_target {
            return Ok(SteadyFlow {
                u,
                p,
                history,
                residual: res,
                relative_residual: res / r0.max(1e-300),
            });
        }
        if ok {
            re_done = re_try;
            re_try = re_target.min(2.0 * re_try);
        } else {
            (u, p) = (us, ps);
            failures += 1;
            if failures > 12 {
                return Err(Error::Numerical(format!(
                    "steady Navier-Stokes (3-D): Newton does not converge at {:.1} % of the target Reynolds number even with continuation (last residual {res:.3e})",
                    100.0 * re_try / re_target
                )));
            }
            re_try = 0.5 * (re_done + re_try);
        }
    }
}

/// The stationary concentration: `a_c(c, ψ) = 0` with Dirichlet values
/// `cbc` at the fixed vertices; c on all vertices and the free residual.
pub fn solve_concentration(
    s: &TetFlowSpace,
    kappa: f64,
    w: &[f64],
    cbc: &[f64],
) -> Result<(Vec<f64>, Vec<f64>, f64)> {
    let (_, op) = s.concentration_operators(kappa, w);
    let (nv, nf) = (s.nvert(), s.conc_free_list.len());
    let a_full = op.csc(nv, nv);
    let mut c: Vec<f64> = (0..nv)
        .map(|v| {
            if s.conc_free[v] == usize::MAX {
                cbc[v]
            } else {
                0.0
            }
        })
        .collect();
    let ac = mul(&a_full, &c);
    let rhs: Vec<f64> = s.conc_free_list.iter().map(|&v| -ac[v]).collect();
    let a_ff = op.restrict(&s.conc_free, &s.conc_free, nf, nf);
    let cf = lu_solve("steady concentration matrix (3-D)", &a_ff, &rhs)?;
    for (k, &v) in s.conc_free_list.iter().enumerate() {
        c[v] = cf[k];
    }
    let r = mul(&a_full, &c);
    let res = s
        .conc_free_list
        .iter()
        .map(|&v| r[v] * r[v])
        .sum::<f64>()
        .sqrt();
    Ok((c, r, res))
}
