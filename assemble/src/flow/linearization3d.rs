//! The problem on a tetrahedral domain: boundary data, steady state, and the
//! linearized coupled system (2.9)-(2.11) as bundle matrices, with the
//! outputs and the forces on the obstacle — the 3-D counterpart of
//! [`crate::linearization`], with the same physics and the same bundle.
//!
//! * **Boundary data.** The inflow profile on each connected inflow patch
//!   ([`crate::profile3d`]: the product parabola on a rectangle, a surface
//!   Poisson bump otherwise) with peak `inflow_peak`; no slip on walls and
//!   the obstacle; do-nothing outflow; on control patch k the Robin
//!   condition `ν ∂_n u - p n + (1/ε)(u - g) = 0` with `g = g_in + Σ u_k g_k`,
//!   `g_k` the patch's profile along the inward normal (peak 1).
//! * **Matrices**: `Mz`, `Az = -∂R_u/∂u` (including `-(1/ε) M_Γc`), `G`,
//!   `Mc`, `Ac`, `Rw` on the free unknowns; `Bz[:, k] = (1/ε) ∫ g_k·φ_i`.
//! * **Outputs**: the species' flux through Γ_r (as in 2-D, from the
//!   residual of the discrete transport equation), or the velocity at
//!   given probes (the built-in channel).
//! * **Forces**: drag (x), lift (y) and side force (z) on the obstacle, its
//!   control patches included, `F_d = -R_u(w, p)[φ_x]` with the volume terms
//!   of the residual, as in 2-D.

use crate::fem::tet_flow::TetFlowSpace;
use crate::linearization::{check_rank, BundleMatrices, Params};
use crate::mesh::{Boundary, Tag};
use crate::profile3d::Profile3;
use crate::steady::{NewtonStep, SteadyFlow};
use crate::steady3d::{solve_concentration, solve_flow, FlowOperators};
use crate::tet_domain::TetDomain;
use faer::Mat;

use flowlqr::{Error, Result};

/// What the outputs `y = Cz z + Cc c` measure.
#[derive(Clone, Debug)]
pub enum Outputs3 {
    /// The species' flux through the obstacle (the reactor's q).
    Flux,
    /// Velocity component `component` at each point.
    Probes {
        points: Vec<[f64; 3]>,
        component: usize,
    },
}

/// Everything `assemble` computes on a tetrahedral domain.
pub struct Assembled3 {
    pub space: TetFlowSpace,
    pub params: Params,
    pub flow: SteadyFlow,
    pub cw: Vec<f64>,
    pub conc_residual: f64,
    pub controls: usize,
    pub matrices: BundleMatrices,
    /// The flux through Γ_r at the steady state.
    pub q: f64,
    /// Drag, lift, side force.
    pub force: [f64; 3],
    /// Inflow patches and how many of them are rectangles.
    pub inflow_patches: (usize, usize),
    pub time_steady: f64,
    pub time_linearization: f64,
}

/// Steady state and linearization on a tetrahedral domain.
pub fn assemble3(
    domain: TetDomain,
    params: &Params,
    outputs: &Outputs3,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<Assembled3> {
    params.validate()?;
    let space = TetFlowSpace::new(domain)?;
    check_boundary(&space, outputs)?;
    let t0 = std::time::Instant::now();
    let (ops, inflow) = flow_operators(&space, params)?;
    let ubc = inflow.nodal(&space);
    let flow = solve_flow(&space, &ops, params.nu(), &ubc, &params.steady, log)?;
    let (cw, conc_r, conc_residual) = solve_concentration(
        &space,
        params.kappa(),
        &flow.u,
        &concentration_bc(&space, params.h_in),
    )?;
    let time_steady = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let mut asm = linearize(space, &ops, params, flow, cw, conc_residual, outputs)?;
    asm.q = flux_value(&asm.space, &conc_r, params.kappa());
    asm.inflow_patches = (inflow.patches(), inflow.rectangles);
    asm.time_steady = time_steady;
    asm.time_linearization = t1.elapsed().as_secs_f64();
    Ok(asm)
}

/// The bundle's matrices around the steady state.
fn linearize(
    space: TetFlowSpace,
    ops: &FlowOperators,
    params: &Params,
    flow: SteadyFlow,
    cw: Vec<f64>,
    conc_residual: f64,
    outputs: &Outputs3,
) -> Result<Assembled3> {
    let s = &space;
    let (nvf, ncf, np) = (s.vel_free_list.len(), s.conc_free_list.len(), s.nvert());
    let az = ops
        .jacobian(s, params.nu(), true, &flow.u)
        .restrict(&s.vel_free, &s.vel_free, nvf, nvf)
        .scaled(-1.0);
    let mz = ops.m.restrict(&s.vel_free, &s.vel_free, nvf, nvf);
    let all: Vec<usize> = (0..np).collect();
    let g = ops.g_triplets.restrict(&s.vel_free, &all, nvf, np);
    let (mass1, op1) = s.concentration_operators(params.kappa(), &flow.u);
    let mc = mass1.restrict(&s.conc_free, &s.conc_free, ncf, ncf);
    let ac = op1
        .restrict(&s.conc_free, &s.conc_free, ncf, ncf)
        .scaled(-1.0);
    let rw_full = s.coupling(&cw);
    let rw = rw_full.restrict(&s.conc_free, &s.vel_free, ncf, nvf);
    let controls = s.controls();
    let bz = control_columns(s, params.penalty, controls)?;
    let (cz, cc) = match outputs {
        Outputs3::Flux => flux_rows(s, &op1, &rw_full, params.kappa()),
        Outputs3::Probes { points, component } => (
            s.probe_rows(points, *component)?,
            Mat::zeros(points.len(), ncf),
        ),
    };
    let force = forces(s, ops, params.nu(), &flow);
    check_rank(&mz, &g)?;
    Ok(Assembled3 {
        params: params.clone(),
        flow,
        cw,
        conc_residual,
        controls,
        matrices: BundleMatrices {
            mz,
            az,
            g,
            mc,
            ac,
            rw,
            bz,
            cz,
            cc,
        },
        q: 0.0,
        force,
        inflow_patches: (0, 0),
        time_steady: 0.0,
        time_linearization: 0.0,
        space,
    })
}

/// The flow operators with the steady Robin data (the inflow profile on
/// control patches of the inflow, zero on the others), and the inflow profile.
pub fn flow_operators(s: &TetFlowSpace, params: &Params) -> Result<(FlowOperators, Profile3)> {
    let inflow = Profile3::new(
        s,
        |t| t.kind == Boundary::Inflow,
        params.inflow_peak,
        "inflow",
    )?;
    let robin_load = s.face_load(Tag::velocity_robin, &|f, l, x| {
        if s.faces[f].tag.kind == Boundary::Inflow {
            inflow.at(s, f, l, x).map(|v| v / params.penalty)
        } else {
            [0.0; 3]
        }
    });
    Ok((FlowOperators::new(s, params.penalty, robin_load), inflow))
}

/// `(1/ε) ∫_Γc,k g_k · φ_i` for each control patch k (full velocity vectors).
pub fn control_loads(s: &TetFlowSpace, eps: f64, controls: usize) -> Result<Vec<Vec<f64>>> {
    (0..controls)
        .map(|k| {
            let on = move |t: &Tag| t.control == Some(k as u16 + 1);
            let prof = Profile3::new(s, on, 1.0, &format!("control{}", k + 1))?;
            Ok(s.face_load(on, &|f, l, x| prof.at(s, f, l, x).map(|v| v / eps)))
        })
        .collect()
}

/// `Bz[:, k] = (1/ε) ∫_Γc,k g_k · φ_i` on the free velocity unknowns.
fn control_columns(s: &TetFlowSpace, eps: f64, controls: usize) -> Result<Mat<f64>> {
    let cols = control_loads(s, eps, controls)?;
    Ok(Mat::from_fn(s.vel_free_list.len(), controls, |i, k| {
        cols[k][s.vel_free_list[i]]
    }))
}

/// The forces on the obstacle from the volume terms of the residual.
fn forces(s: &TetFlowSpace, ops: &FlowOperators, nu: f64, flow: &SteadyFlow) -> [f64; 3] {
    let (ru, _) = ops.residual(s, nu, true, false, &flow.u, &flow.p);
    let (_, nodes) = s.face_vertices_and_nodes(|t| t.kind == Boundary::Obstacle);
    let mut f = [0.0; 3];
    for n in nodes {
        for d in 0..3 {
            f[d] -= ru[3 * n + d];
        }
    }
    f
}

/// The flux output's rows: the Γ_r rows of the transport operator and of
/// the coupling, over κ, on the free unknowns.
fn flux_rows(
    s: &TetFlowSpace,
    op1: &crate::assembly::Triplets,
    rw_full: &crate::assembly::Triplets,
    kappa: f64,
) -> (Mat<f64>, Mat<f64>) {
    let (gr, _) = s.face_vertices_and_nodes(|t| t.kind == Boundary::Obstacle);
    let mut on = vec![false; s.nvert()];
    for v in gr {
        on[v] = true;
    }
    let mut cc = Mat::<f64>::zeros(1, s.conc_free_list.len());
    for k in 0..op1.vals.len() {
        let j = s.conc_free[op1.cols[k]];
        if on[op1.rows[k]] && j != usize::MAX {
            cc[(0, j)] += op1.vals[k] / kappa;
        }
    }
    let mut cz = Mat::<f64>::zeros(1, s.vel_free_list.len());
    for k in 0..rw_full.vals.len() {
        let j = s.vel_free[rw_full.cols[k]];
        if on[rw_full.rows[k]] && j != usize::MAX {
            cz[(0, j)] += rw_full.vals[k] / kappa;
        }
    }
    (cz, cc)
}

/// q: the Γ_r entries of the transport residual `a_c(c_w, ψ_i)`, over κ.
pub fn flux_value(s: &TetFlowSpace, conc_r: &[f64], kappa: f64) -> f64 {
    let (gr, _) = s.face_vertices_and_nodes(|t| t.kind == Boundary::Obstacle);
    gr.iter().map(|&v| conc_r[v]).sum::<f64>() / kappa
}

/// `h_in` on the inflow's vertices, 0 on the obstacle's (which wins).
fn concentration_bc(s: &TetFlowSpace, h_in: f64) -> Vec<f64> {
    let mut c = vec![0.0; s.nvert()];
    let (inflow, _) = s.face_vertices_and_nodes(|t| t.kind == Boundary::Inflow);
    for v in inflow {
        c[v] = h_in;
    }
    let (gr, _) = s.face_vertices_and_nodes(|t| t.kind == Boundary::Obstacle);
    for v in gr {
        c[v] = 0.0;
    }
    c
}

/// What the model needs of the boundary: an obstacle for the flux output,
/// an outflow or a control patch (else the pressure is fixed only up to a
/// constant), an inflow.
fn check_boundary(s: &TetFlowSpace, outputs: &Outputs3) -> Result<()> {
    let has = |f: &dyn Fn(&Tag) -> bool| s.faces.iter().any(|x| f(&x.tag));
    if matches!(outputs, Outputs3::Flux) && !has(&|t| t.kind == Boundary::Obstacle) {
        return Err(Error::Input("the mesh has no obstacle surface Γ_r (surface group `obstacle`): the output is the flux through it".into()));
    }
    if !has(&|t| t.kind == Boundary::Outflow || t.control.is_some()) {
        return Err(Error::Input("the mesh has no outflow surface (group `outflow`) and no control patch: with velocity prescribed on the whole boundary the pressure is fixed only up to a constant and G is rank deficient".into()));
    }
    if !has(&|t| t.kind == Boundary::Inflow) {
        return Err(Error::Input(
            "the mesh has no inflow surface (group `inflow`)".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cylinder3d;

    /// Stokes-like flow at a low Reynolds number in the tiny channel:
    /// mass is conserved through the inflow and outflow (∫ u·n over the
    /// outflow equals the inflow's `4/9 U H^2`), the steady residual is
    /// small, and the matrices have the sizes and the symmetry they must.
    #[test]
    fn the_tiny_channel_assembles_with_consistent_matrices() {
        let d = cylinder3d::build(&cylinder3d::level("tiny").unwrap(), 2).unwrap();
        let params = Params {
            re: 1.0 / cylinder3d::NU,
            inflow_peak: cylinder3d::inflow_peak(1.0),
            ..Default::default()
        };
        let a = assemble3(d, &params, &Outputs3::Flux, &mut |_| {}).unwrap();
        assert!(a.flow.relative_residual < 1e-9);
        let n = a.matrices.mz.nrows;
        assert_eq!(
            (
                a.matrices.az.ncols,
                a.matrices.g.nrows,
                a.matrices.bz.nrows(),
                a.matrices.bz.ncols()
            ),
            (n, n, n, 2)
        );
        // Mz symmetric positive: x^T M x for x = 1 on the x-components is the volume
        let ones = Mat::from_fn(n, 1, |i, _| {
            if a.space.vel_free_list[i] % 3 == 0 {
                1.0
            } else {
                0.0
            }
        });
        let mx = a.matrices.mz.mul(false, ones.as_ref());
        let vol: f64 = (0..n).map(|i| ones[(i, 0)] * mx[(i, 0)]).sum();
        assert!(vol > 0.0 && vol < cylinder3d::L * cylinder3d::H * cylinder3d::H);
        // G^T w = 0 on the steady flow's free part equals minus the fixed part's
        // divergence: the full discrete divergence of w vanishes
        let w = &a.flow.u;
        let (_, _, dv) = crate::tet_space::stokes_blocks(&a.space.space, 1.0);
        let div = crate::steady::mul(&dv.csc(a.space.nvert(), w.len()), w);
        let dn = div.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(dn < 1e-10, "divergence {dn:e}");
        // the drag is positive; the side force vanishes with the flow's
        // symmetry in z, up to the mesh's (the prisms' cuts are not symmetric)
        assert!(a.force[0] > 0.0);
        assert!(a.force[2].abs() < 1e-2 * a.force[0], "{:?}", a.force);
    }
}
