//! The nonlinear time-dependent problem on tetrahedra: the 3-D flow as a
//! [`FlowModel`] for the time stepper of [`crate::transient`] (the same
//! scheme: BDF2, Newton per step, the feedback's velocity part implicit),
//! and the reassembly of a 3-D bundle written by `assemble`.

use crate::assembly::Triplets;
use crate::dofs::FreeUnknowns;
use crate::linearization3d::{assemble3, control_loads, flow_operators, Assembled3, Outputs3};
use crate::mesh::Boundary;
use crate::steady::mul;
use crate::steady3d::FlowOperators;
use crate::transient::{FlowModel, State};
use flowlqr::sparse::Csc;
use flowlqr::Result;

/// The 3-D problem of a bundle assembled on tetrahedra.
pub struct Model3<'a> {
    pub a: &'a Assembled3,
    ops: FlowOperators,
    /// `(1/ε) ∫ g_k · φ_i` of each control patch (full vectors).
    controls: Vec<Vec<f64>>,
}

impl<'a> Model3<'a> {
    pub fn new(a: &'a Assembled3) -> Result<Model3<'a>> {
        let (ops, _) = flow_operators(&a.space, &a.params)?;
        let controls = control_loads(&a.space, a.params.penalty, a.controls)?;
        Ok(Model3 { a, ops, controls })
    }
}

impl FlowModel for Model3<'_> {
    fn unknowns(&self) -> &dyn FreeUnknowns {
        &self.a.space
    }
    fn dim(&self) -> usize {
        3
    }
    fn steady(&self) -> State {
        State {
            u: self.a.flow.u.clone(),
            p: self.a.flow.p.clone(),
            c: self.a.cw.clone(),
        }
    }
    fn conc_free(&self) -> &[usize] {
        &self.a.space.conc_free
    }
    fn conc_free_list(&self) -> &[usize] {
        &self.a.space.conc_free_list
    }
    fn mz(&self) -> &Csc {
        &self.a.matrices.mz
    }
    fn mc(&self) -> &Csc {
        &self.a.matrices.mc
    }
    fn inputs(&self) -> usize {
        self.a.matrices.bz.ncols()
    }
    fn velocity_mass(&self) -> Triplets {
        self.ops.m.clone()
    }
    fn gradient(&self) -> Triplets {
        self.ops.g_triplets.clone()
    }
    /// `R_u` of [`FlowOperators::residual`] with `- Σ ctrl_k (1/ε) ∫ g_k·φ`
    /// (the Robin data `g = g_in + Σ ctrl_k g_k`).
    fn residual(
        &self,
        u: &[f64],
        p: &[f64],
        ctrl: &[f64],
        jacobian: bool,
    ) -> (Vec<f64>, Vec<f64>, Option<Triplets>) {
        let (s, nu) = (&self.a.space, self.a.params.nu());
        let (mut ru, rp) = self.ops.residual(s, nu, true, true, u, p);
        for (col, &v) in self.controls.iter().zip(ctrl) {
            for (r, c) in ru.iter_mut().zip(col) {
                *r -= v * c;
            }
        }
        let jac = jacobian.then(|| self.ops.jacobian(s, nu, true, u));
        (ru, rp, jac)
    }
    fn volume_residual(&self, u: &[f64], p: &[f64]) -> Vec<f64> {
        let (s, nu) = (&self.a.space, self.a.params.nu());
        self.ops.residual(s, nu, true, false, u, p).0
    }
    fn concentration_operators(&self, u: &[f64]) -> (Triplets, Triplets) {
        self.a
            .space
            .concentration_operators(self.a.params.kappa(), u)
    }
    fn body(&self) -> Vec<usize> {
        self.a
            .space
            .face_vertices_and_nodes(|t| t.kind == Boundary::Obstacle)
            .1
    }
    fn flux(&self, u: &[f64], c: &[f64]) -> f64 {
        let (_, op) = self.concentration_operators(u);
        let nv = self.a.space.nvert();
        let r = mul(&op.csc(nv, nv), c);
        crate::linearization3d::flux_value(&self.a.space, &r, self.a.params.kappa())
    }
}

/// The assembled 3-D problem behind a bundle written by `assemble`: its
/// mesh (`mesh.msh`) and parameters (`problem.json`), the steady state
/// computed again, and a check that the matrices are the bundle's.
pub fn reassemble3(
    b: &flowlqr::bundle::Bundle,
    log: &mut dyn FnMut(&crate::steady::NewtonStep),
) -> Result<Assembled3> {
    let mesh_file = crate::transient::bundle_mesh_file(b)?;
    let domain =
        crate::tet_domain::TetDomain::from_file(&mesh_file, crate::gmsh3d::read(&mesh_file)?)?;
    let params = crate::transient::bundle_params(b, "cylinder3d")?;
    let channel = b
        .manifest
        .parameters
        .get("geometry")
        .and_then(|v| v.as_str())
        == Some("cylinder3d");
    let outputs = if channel {
        Outputs3::Probes {
            points: crate::cylinder3d::PROBES.to_vec(),
            component: 1,
        }
    } else {
        Outputs3::Flux
    };
    let a = assemble3(domain, &params, &outputs, log)?;
    crate::transient::check_same_bundle(b, &a.matrices.mz, a.matrices.bz.ncols())?;
    Ok(a)
}
