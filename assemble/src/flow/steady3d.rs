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
use crate::dofs::FreeUnknowns;
use crate::fem::tet_flow::TetFlowSpace;
use crate::steady::{
    lu_solve, mul, steady_flow, NewtonStep, SteadyFlow, SteadyOptions, SteadyProblem,
};
use crate::tet_space::{convection, convection_residual, stokes_blocks};
use flowlqr::sparse::Csc;
use flowlqr::Result;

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

/// The flow on tetrahedra as a [`SteadyProblem`] ([`steady_flow`]).
struct Flow3<'a> {
    s: &'a TetFlowSpace,
    ops: &'a FlowOperators,
}

impl SteadyProblem for Flow3<'_> {
    fn unknowns(&self) -> &dyn FreeUnknowns {
        self.s
    }
    fn residual(
        &self,
        nu: f64,
        convection: bool,
        u: &[f64],
        p: &[f64],
        jacobian: bool,
    ) -> (Vec<f64>, Vec<f64>, Option<Triplets>) {
        let (ru, rp) = self.ops.residual(self.s, nu, convection, true, u, p);
        let jac = jacobian.then(|| self.jacobian(nu, convection, u));
        (ru, rp, jac)
    }
    const JACOBIAN_WITH_RESIDUAL: bool = false;
    fn jacobian(&self, nu: f64, convection: bool, u: &[f64]) -> Triplets {
        self.ops.jacobian(self.s, nu, convection, u)
    }
    fn gradient(&self) -> &Triplets {
        &self.ops.g_triplets
    }
    fn label(&self) -> &'static str {
        " (3-D)"
    }
    fn quits_on_stagnation(&self) -> bool {
        true
    }
}

/// The steady flow at viscosity `nu`: Dirichlet values `ubc` (full vector,
/// used at the fixed unknowns), Stokes start, Newton, continuation in
/// `1/ν` halving the step where Newton fails (`steady_flow`).
pub fn solve_flow(
    s: &TetFlowSpace,
    ops: &FlowOperators,
    nu: f64,
    ubc: &[f64],
    opts: &SteadyOptions,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<SteadyFlow> {
    steady_flow(&Flow3 { s, ops }, nu, true, ubc, opts, log)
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
