//! The steady state: the stationary Navier-Stokes solution w by Newton's
//! method (from the Stokes solution, with continuation in Re where Newton
//! does not converge directly), then the stationary concentration c_w of (2.6).

use crate::assembly::{concentration_operators, flow_residual, gradient, FlowData, Triplets};
use crate::dofs::{FreeUnknowns, Space};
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

/// `sqrt(Σ ru_i^2 + Σ rp^2)` over the free velocity rows and the pressure
/// rows: the residual norm Newton's methods stop on.
pub fn free_norm<S: FreeUnknowns + ?Sized>(s: &S, ru: &[f64], rp: &[f64]) -> f64 {
    (s.vel_free_list()
        .iter()
        .map(|&i| ru[i] * ru[i])
        .sum::<f64>()
        + rp.iter().map(|v| v * v).sum::<f64>())
    .sqrt()
}

/// The Newton matrix `[[J_ff, -G_f], [-G_f^T, 0]]` on the free unknowns,
/// from the Jacobian `jac` of `R_u` and `G` (velocity x pressure), both on
/// all velocity unknowns.
pub fn newton_matrix<S: FreeUnknowns + ?Sized>(s: &S, jac: &Triplets, g: &Triplets) -> Csc {
    let (vf, nf, np) = (s.vel_free(), s.vel_free_list().len(), s.nvert());
    let mut t = Triplets::with_capacity(jac.vals.len() + 2 * g.vals.len());
    for k in 0..jac.vals.len() {
        let (i, j) = (vf[jac.rows[k]], vf[jac.cols[k]]);
        if i != usize::MAX && j != usize::MAX {
            t.push(i, j, jac.vals[k]);
        }
    }
    for k in 0..g.vals.len() {
        let i = vf[g.rows[k]];
        if i != usize::MAX {
            t.push(i, nf + g.cols[k], -g.vals[k]);
            t.push(nf + g.cols[k], i, -g.vals[k]);
        }
    }
    t.csc(nf + np, nf + np)
}

/// A steady flow problem as Newton's method sees it, in either dimension
/// (triangles: [`Flow2`]; tetrahedra: [`crate::steady3d`]): the residual
/// at a viscosity, `G`, and the free unknowns. [`steady_flow`] is written
/// once against it.
pub(crate) trait SteadyProblem {
    /// The free unknowns (the space's numbering).
    fn unknowns(&self) -> &dyn FreeUnknowns;
    /// `R_u` (all velocity unknowns), `R_p` at (u, p) with viscosity `nu`
    /// (`convection` false: Stokes), and `∂R_u/∂u` where `jacobian`.
    fn residual(
        &self,
        nu: f64,
        convection: bool,
        u: &[f64],
        p: &[f64],
        jacobian: bool,
    ) -> (Vec<f64>, Vec<f64>, Option<Triplets>);
    /// Whether the residual's assembly yields `∂R_u/∂u` at little extra
    /// cost (2-D: one pass); else [`Self::jacobian`] assembles it apart,
    /// only for the steps that need it.
    const JACOBIAN_WITH_RESIDUAL: bool;
    /// `∂R_u/∂u` at `u`.
    fn jacobian(&self, nu: f64, convection: bool, u: &[f64]) -> Triplets;
    /// `G` (velocity x pressure) on all velocity unknowns.
    fn gradient(&self) -> &Triplets;
    /// Added to the names in messages (`""`, `" (3-D)"`).
    fn label(&self) -> &'static str;
    /// Give a Newton stage up once four steps did not halve the residual:
    /// where each step is a costly LU (3-D), continuation in Re does better
    /// than more steps.
    fn quits_on_stagnation(&self) -> bool;
}

/// The flow on triangles ([`Space`], [`FlowData`]) as a [`SteadyProblem`].
struct Flow2<'a, 'b> {
    space: &'a Space,
    data: &'a FlowData<'b>,
    g: Triplets,
}

impl SteadyProblem for Flow2<'_, '_> {
    fn unknowns(&self) -> &dyn FreeUnknowns {
        self.space
    }
    fn residual(
        &self,
        nu: f64,
        convection: bool,
        u: &[f64],
        p: &[f64],
        jacobian: bool,
    ) -> (Vec<f64>, Vec<f64>, Option<Triplets>) {
        let data = FlowData {
            nu,
            convection,
            ..*self.data
        };
        let r = flow_residual(self.space, &data, u, p, jacobian);
        (r.ru, r.rp, r.jac)
    }
    const JACOBIAN_WITH_RESIDUAL: bool = true;
    fn jacobian(&self, nu: f64, convection: bool, u: &[f64]) -> Triplets {
        let p = vec![0.0; self.space.nvert()];
        let (_, _, jac) = self.residual(nu, convection, u, &p, true);
        jac.expect("flow_residual with its Jacobian")
    }
    fn gradient(&self) -> &Triplets {
        &self.g
    }
    fn label(&self) -> &'static str {
        ""
    }
    fn quits_on_stagnation(&self) -> bool {
        false
    }
}

/// One stage of Newton's method at viscosity `nu` from (u, p), with
/// backtracking on the residual norm (it keeps Newton on the branch it
/// starts on); whether it reached `target` (absolute residual norm), and
/// the last residual.
#[allow(clippy::too_many_arguments)]
fn newton<P: SteadyProblem>(
    prob: &P,
    nu: f64,
    convection: bool,
    u: &mut [f64],
    p: &mut [f64],
    target: f64,
    opts: &SteadyOptions,
    history: &mut Vec<NewtonStep>,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<(bool, f64)> {
    let s = prob.unknowns();
    let nf = s.vel_free_list().len();
    let mut last = f64::INFINITY;
    // the residuals of the last four steps
    let mut window = [f64::INFINITY; 4];
    for it in 0..=opts.max_newton {
        let (ru, rp, jac) = prob.residual(nu, convection, u, p, P::JACOBIAN_WITH_RESIDUAL);
        let norm = free_norm(s, &ru, &rp);
        let step = NewtonStep {
            re: 1.0 / nu,
            stokes: !convection,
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
        if it == opts.max_newton || (it >= 3 && norm > 10.0 * last) {
            return Ok((false, norm));
        }
        if prob.quits_on_stagnation() && it >= 4 && norm > 0.5 * window[it % 4] {
            return Ok((false, norm));
        }
        window[it % 4] = norm;
        last = norm;
        let jac = jac.unwrap_or_else(|| prob.jacobian(nu, convection, u));
        let a = newton_matrix(s, &jac, prob.gradient());
        let mut rhs: Vec<f64> = s.vel_free_list().iter().map(|&i| -ru[i]).collect();
        rhs.extend(rp.iter().map(|v| -v));
        let name = format!("steady Navier-Stokes Newton matrix{}", prob.label());
        let dx = lu_solve(&name, &a, &rhs)?;
        let (u0, p0) = (u.to_vec(), p.to_vec());
        let mut t = 1.0;
        loop {
            for (k, &i) in s.vel_free_list().iter().enumerate() {
                u[i] = u0[i] + t * dx[k];
            }
            for k in 0..s.nvert() {
                p[k] = p0[k] + t * dx[nf + k];
            }
            if t < 1.0 / 32.0 {
                break;
            }
            let (ru, rp, _) = prob.residual(nu, convection, u, p, false);
            if free_norm(s, &ru, &rp) < (1.0 - 1e-4 * t) * norm {
                break;
            }
            t *= 0.5;
        }
    }
    Ok((false, last))
}

/// The steady flow of `prob` at viscosity `nu`: Dirichlet values `ubc`
/// (full vector, used at the fixed unknowns), the Stokes start, Newton,
/// and continuation in `Re = 1/ν` (halving the step where Newton fails)
/// when `convection`. `log` sees every iteration (the residual norm of the
/// free rows).
pub(crate) fn steady_flow<P: SteadyProblem>(
    prob: &P,
    nu: f64,
    convection: bool,
    ubc: &[f64],
    opts: &SteadyOptions,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<SteadyFlow> {
    let s = prob.unknowns();
    let vf = s.vel_free();
    let mut u: Vec<f64> = (0..ubc.len())
        .map(|i| if vf[i] == usize::MAX { ubc[i] } else { 0.0 })
        .collect();
    let mut p = vec![0.0; s.nvert()];
    let mut history = Vec::new();
    let r0 = {
        let (ru, rp, _) = prob.residual(nu, false, &u, &p, false);
        free_norm(s, &ru, &rp)
    };
    let target = (opts.tol * r0).max(1e-14);
    let (ok, res) = newton(
        prob,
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
            "steady Stokes problem{} did not converge (residual {res:.3e})",
            prob.label()
        )));
    }
    let done = |u: Vec<f64>, p: Vec<f64>, history: Vec<NewtonStep>, res: f64| SteadyFlow {
        u,
        p,
        history,
        residual: res,
        relative_residual: res / r0.max(1e-300),
    };
    if !convection {
        return Ok(done(u, p, history, res));
    }
    let re_target = 1.0 / nu;
    let (mut re_done, mut re_try, mut failures) = (0.0, re_target, 0);
    loop {
        let (us, ps) = (u.clone(), p.clone());
        let (ok, res) = newton(
            prob,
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
            return Ok(done(u, p, history, res));
        }
        if ok {
            re_done = re_try;
            re_try = re_target.min(2.0 * re_try);
        } else {
            (u, p) = (us, ps);
            failures += 1;
            if failures > 12 {
                return Err(Error::Numerical(format!(
                    "steady Navier-Stokes{}: Newton does not converge at {:.1} % of the target Reynolds number (1/ν = {re_try:.4}) even with continuation (last residual {res:.3e})",
                    prob.label(),
                    100.0 * re_try / re_target
                )));
            }
            re_try = 0.5 * (re_done + re_try);
        }
    }
}

/// The steady flow on triangles: Dirichlet values `ubc` at the fixed nodes
/// (full vector; other entries ignored), Stokes start, Newton, continuation
/// in Re (`steady_flow`). `log` sees every iteration (residual norm of
/// the free rows).
pub fn solve_flow(
    space: &Space,
    data: &FlowData,
    ubc: &[f64],
    opts: &SteadyOptions,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<SteadyFlow> {
    let prob = Flow2 {
        space,
        data,
        g: gradient(space),
    };
    steady_flow(&prob, data.nu, data.convection, ubc, opts, log)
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
