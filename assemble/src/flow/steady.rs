//! The steady state: the stationary Navier-Stokes solution w by Newton's
//! method (from the Stokes solution, with continuation in Re where Newton
//! does not converge directly), then the stationary concentration c_w of (2.6).

use crate::assembly::{concentration_operators, flow_residual, gradient, FlowData, Triplets};
use crate::dofs::Space;
use flowlqr::sparse::Csc;
use flowlqr::{Error, Result};

/// Solve `a x = b` by sparse LU (the engine by size: the multifrontal LU
/// for large matrices, faer's below; see `flowlqr::factor::ShiftedPattern::new`).
pub fn lu_solve(name: &str, a: &Csc, b: &[f64]) -> Result<Vec<f64>> {
    let pat = flowlqr::factor::ShiftedPattern::new(name, a.nrows, &[(0, 0, a)], &[])?;
    solve_with(&pat, b)
}

/// Factor `pat` (its base values) and solve with `b`, refusing a non-finite
/// solution (a singular matrix) with the pattern's name.
pub(crate) fn solve_with(pat: &flowlqr::factor::ShiftedPattern, b: &[f64]) -> Result<Vec<f64>> {
    let name = &pat.name;
    let lu = pat.factor(0.0f64)?;
    let mut x = faer::Mat::<f64>::from_fn(b.len(), 1, |i, _| b[i]);
    lu.solve_in_place(false, x.as_mut());
    let out: Vec<f64> = (0..b.len()).map(|i| x[(i, 0)]).collect();
    if out.iter().any(|v| !v.is_finite()) {
        return Err(Error::Numerical(format!(
            "{name}: the solve produced non-finite values (singular matrix?)"
        )));
    }
    Ok(out)
}

/// Options of the steady solver.
#[derive(Clone, Debug)]
pub struct SteadyOptions {
    /// Stop when the residual norm is below `tol` times the Stokes start's.
    pub tol: f64,
    pub max_newton: usize,
}

impl Default for SteadyOptions {
    fn default() -> Self {
        SteadyOptions {
            tol: 1e-11,
            max_newton: 25,
        }
    }
}

/// One Newton iteration of the record.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NewtonStep {
    /// The Reynolds number of this stage (continuation).
    pub re: f64,
    /// The Stokes start (convection off).
    pub stokes: bool,
    pub iteration: usize,
    pub residual: f64,
}

/// The steady flow.
pub struct SteadyFlow {
    /// Full velocity vector (fixed values included).
    pub u: Vec<f64>,
    pub p: Vec<f64>,
    pub history: Vec<NewtonStep>,
    /// Final residual norm (free velocity and pressure rows), absolute and
    /// relative to the Stokes start.
    pub residual: f64,
    pub relative_residual: f64,
}

pub(crate) fn free_norm(space: &Space, ru: &[f64], rp: &[f64]) -> f64 {
    let s: f64 = space
        .vel_free_list
        .iter()
        .map(|&i| ru[i] * ru[i])
        .sum::<f64>()
        + rp.iter().map(|v| v * v).sum::<f64>();
    s.sqrt()
}

/// The saddle-point matrix `[[J_ff, -G_f], [-G_f^T, 0]]` on the free unknowns.
pub(crate) fn newton_matrix(space: &Space, jac: &Triplets, g: &Triplets) -> Csc {
    let nf = space.vel_free_list.len();
    let np = space.nvert();
    let mut t = Triplets::with_capacity(jac.vals.len() + 2 * g.vals.len());
    for k in 0..jac.vals.len() {
        let (i, j) = (space.vel_free[jac.rows[k]], space.vel_free[jac.cols[k]]);
        if i != usize::MAX && j != usize::MAX {
            t.push(i, j, jac.vals[k]);
        }
    }
    for k in 0..g.vals.len() {
        let i = space.vel_free[g.rows[k]];
        if i != usize::MAX {
            t.push(i, nf + g.cols[k], -g.vals[k]);
            t.push(nf + g.cols[k], i, -g.vals[k]);
        }
    }
    t.csc(nf + np, nf + np)
}

/// Newton's method for the flow at viscosity `data.nu` from (u, p); returns
/// whether it converged to `target` (absolute residual norm).
fn newton(
    space: &Space,
    data: &FlowData,
    g: &Triplets,
    u: &mut [f64],
    p: &mut [f64],
    target: f64,
    opts: &SteadyOptions,
    history: &mut Vec<NewtonStep>,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<(bool, f64)> {
    let nf = space.vel_free_list.len();
    let mut last = f64::INFINITY;
    for it in 0..=opts.max_newton {
        let r = flow_residual(space, data, u, p, true);
        let norm = free_norm(space, &r.ru, &r.rp);
        let step = NewtonStep {
            re: 1.0 / data.nu,
            iteration: it,
            residual: norm,
            stokes: !data.convection,
        };
        log(&step);
        history.push(step);
        if !norm.is_finite() {
            return Ok((false, norm));
        }
        if norm <= target {
            return Ok((true, norm));
        }
        if it == opts.max_newton || (it >= 3 && norm > 10.0 * last) {
            return Ok((false, norm));
        }
        last = norm;
        let a = newton_matrix(space, r.jac.as_ref().unwrap(), g);
        let mut rhs = vec![0.0; nf + space.nvert()];
        for (k, &i) in space.vel_free_list.iter().enumerate() {
            rhs[k] = -r.ru[i];
        }
        for (k, v) in r.rp.iter().enumerate() {
            rhs[nf + k] = -v;
        }
        let dx = lu_solve("steady Navier-Stokes Newton matrix", &a, &rhs)?;
        // backtracking on the residual norm keeps Newton on the branch it starts on
        let (u0, p0) = (u.to_vec(), p.to_vec());
        let mut step = 1.0;
        loop {
            for (k, &i) in space.vel_free_list.iter().enumerate() {
                u[i] = u0[i] + step * dx[k];
            }
            for k in 0..space.nvert() {
                p[k] = p0[k] + step * dx[nf + k];
            }
            if step < 1.0 / 32.0 {
                break;
            }
            let r = flow_residual(space, data, u, p, false);
            if free_norm(space, &r.ru, &r.rp) < (1.0 - 1e-4 * step) * norm {
                break;
            }
            step *= 0.5;
        }
    }
    Ok((false, last))
}

/// The steady flow: Dirichlet values `ubc` at the fixed nodes (full vector;
/// other entries ignored), Stokes start, Newton, continuation in Re. `log`
/// sees every iteration (residual norm of the free rows).
pub fn solve_flow(
    space: &Space,
    data: &FlowData,
    ubc: &[f64],
    opts: &SteadyOptions,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<SteadyFlow> {
    let g = gradient(space);
    let mut u: Vec<f64> = (0..2 * space.nnodes())
        .map(|i| {
            if space.vel_free[i] == usize::MAX {
                ubc[i]
            } else {
                0.0
            }
        })
        .collect();
    let mut p = vec![0.0; space.nvert()];
    let mut history = Vec::new();
    // Stokes
    let stokes = FlowData {
        convection: false,
        ..*data
    };
    let r0 = {
        let r = flow_residual(space, &stokes, &u, &p, false);
        free_norm(space, &r.ru, &r.rp)
    };
    let target = (opts.tol * r0).max(1e-14);
    let (ok, res) = newton(
        space,
        &stokes,
        &g,
        &mut u,
        &mut p,
        target,
        opts,
        &mut history,
        log,
    )?;
    if !ok {
        return Err(Error::Numerical(format!(
            "steady Stokes problem did not converge (residual {res:.3e})"
        )));
    }
    if !data.convection {
        return Ok(SteadyFlow {
            u,
            p,
            history,
            residual: res,
            relative_residual: res / r0.max(1e-300),
        });
    }
    // Navier-Stokes with continuation in Re = 1/ν
    let re_target = 1.0 / data.nu;
    let mut re_done = 0.0;
    let mut re_try = re_target;
    let mut failures = 0;
    loop {
        let (us, ps) = (u.clone(), p.clone());
        let d = FlowData {
            nu: 1.0 / re_try,
            ..*data
        };
        let (ok, res) = newton(
            space,
            &d,
            &g,
            &mut u,
            &mut p,
            target,
            opts,
            &mut history,
            log,
        )?;
        if ok {
            if re_try >= re_target {
                return Ok(SteadyFlow {
                    u,
                    p,
                    history,
                    residual: res,
                    relative_residual: res / r0.max(1e-300),
                });
            }
            re_done = re_try;
            re_try = re_target.min(2.0 * re_try.max(re_done));
        } else {
            u = us;
            p = ps;
            failures += 1;
            if failures > 12 {
                return Err(Error::Numerical(format!(
                    "steady Navier-Stokes: Newton does not converge at {:.1} % of the target Reynolds number (1/ν = {re_try:.4}) even with continuation (last residual {res:.3e})",
                    100.0 * re_try / re_target
                )));
            }
            re_try = 0.5 * (re_done + re_try);
        }
    }
}

/// The stationary concentration of (2.6): `a_c(c, ψ) = (load, ψ)` with
/// Dirichlet values `cbc` (full vector; used at fixed vertices). Returns c on
/// all vertices and the residual norm of the free rows.
pub fn solve_concentration(
    space: &Space,
    kappa: f64,
    w: &[f64],
    cbc: &[f64],
    load: &[f64],
) -> Result<(Vec<f64>, f64)> {
    let (_, op) = concentration_operators(space, kappa, w);
    let nf = space.conc_free_list.len();
    let nvert = space.nvert();
    let a_full = op.csc(nvert, nvert);
    let a_ff = op.restrict(&space.conc_free, &space.conc_free, nf, nf);
    let mut c: Vec<f64> = (0..nvert)
        .map(|v| if space.conc_fixed[v] { cbc[v] } else { 0.0 })
        .collect();
    // rhs = load_f - A_fd c_d
    let ac = mul(&a_full, &c);
    let rhs: Vec<f64> = space
        .conc_free_list
        .iter()
        .map(|&v| load[v] - ac[v])
        .collect();
    let cf = lu_solve("steady concentration matrix", &a_ff, &rhs)?;
    for (k, &v) in space.conc_free_list.iter().enumerate() {
        c[v] = cf[k];
    }
    let r = mul(&a_full, &c);
    let res = space
        .conc_free_list
        .iter()
        .map(|&v| (r[v] - load[v]).powi(2))
        .sum::<f64>()
        .sqrt();
    Ok((c, res))
}

/// y = A x for a Csc matrix and slices.
pub fn mul(a: &Csc, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.nrows];
    for j in 0..a.ncols {
        let (ri, vi) = a.col(j);
        for (&i, &v) in ri.iter().zip(vi) {
            y[i] += v * x[j];
        }
    }
    y
}
