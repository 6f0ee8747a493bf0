//! The reactor problem on a mesh: boundary data, steady state, and the
//! linearized coupled system (2.9)-(2.11) as bundle matrices, with the
//! outputs (flux q, drag, lift).
//!
//! **Boundary control (Robin penalty).** The control acts by varying the
//! inflow. On the control segments Γc the Dirichlet condition u = g is
//! replaced by the Robin condition `ν ∂_n u - p n + (1/ε)(u - g) = 0`
//! (penalty parameter ε, `--penalty`, default 1e-3), the formulation used for
//! Dirichlet boundary control in the Navier-Stokes feedback literature: the
//! weak form gains `(1/ε) ∫_Γc (u - g)·v ds`, the velocity unknowns on Γc stay
//! free, and `g = g_in + Σ_k u_k g_k` with the steady inflow profile `g_in`
//! and one smooth profile `g_k` per segment (a parabola vanishing at the
//! segment's ends, peak 1, along the inward normal). Hence
//!
//! * the steady state solves the penalized problem with `g = g_in`,
//! * `Az = -∂R_u/∂u` includes `-(1/ε) M_Γc`, `Mz` includes the Γc unknowns,
//! * `Bz[:, k] = (1/ε) ∫_Γc g_k·φ_i ds` is a genuine boundary input.
//!
//! As ε → 0 the condition tends to u = g (error O(ε)); ε small makes Az stiff
//! on Γc (eigenvalues ~ -1/(ε h)), which the ADI shifts must cover.
//!
//! **Output (2.16)-(2.18).** `y = ∫_Γr ∂_n c ds` (n the outward normal of the
//! fluid domain), discretized from the residual of the discrete concentration
//! equation at the Γ_r vertices: with ψ_i the hat functions of the Γ_r
//! vertices, Σ_i ψ_i = 1 on Γ_r and Green's formula give
//! `κ ∫_Γr ∂_n c ds = Σ_i [ (c_t, ψ_i) + a_c(c, ψ_i) + (z·∇c_w, ψ_i) ]`, so
//! `Cc = (1/κ) Σ_i a_c(·, ψ_i)` on the free concentration unknowns and
//! `Cz = (1/κ) Σ_i (·∇c_w, ψ_i)`. This is exact for discrete solutions and
//! converges at the rate of the solution, where differentiating the P1 field
//! loses an order and is not conservative. The mass term `(c_t, ψ_i)` is
//! left out: it vanishes in steady state and its support is one element layer.
//! q of (2.16) is the same functional at c_w.
//!
//! **Forces.** Drag and lift, the x and y components of the force of the
//! fluid on Γ_r (density 1, peak inflow velocity 1 by default), from the
//! residual: `F_d = -R_u(w, p)[φ_x]`, `F_l = -R_u(w, p)[φ_y]` with φ_x, φ_y the
//! P2 functions that are e_x, e_y at the Γ_r nodes and zero elsewhere (the
//! volume-integral formula, exact for discrete solutions and second-order
//! accurate, unlike integrating element stresses over Γ_r). `R_u` is the
//! volume part of the residual: on control segments that lie on the body the
//! traction is the Robin penalty term, which the full residual balances to
//! zero, so it must not enter (it did before: drag lost the force on them).

use crate::assembly::{
    concentration_operators, control_loads, coupling, flow_residual, gradient, velocity_mass,
    volume_residual, FlowData,
};
use crate::dofs::{chains, Space};
use crate::mesh::{Boundary, Mesh, Tag};
use crate::steady::{mul, solve_concentration, solve_flow, NewtonStep, SteadyFlow, SteadyOptions};
use faer::Mat;
use flowlqr::bundle::{Bundle, Manifest};
use flowlqr::sparse::Csc;
use flowlqr::{Error, Result};

/// Physical and discretization parameters.
#[derive(Clone, Debug)]
pub struct Params {
    pub re: f64,
    pub sc: f64,
    /// Robin penalty ε on the control segments.
    pub penalty: f64,
    /// Peak velocity of the parabolic inflow.
    pub inflow_peak: f64,
    /// Concentration on Γ_in (2.3a): the constant h_in.
    pub h_in: f64,
    pub steady: SteadyOptions,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            re: 1.0,
            sc: 1.0,
            penalty: 1e-3,
            inflow_peak: 1.0,
            h_in: 1.0,
            steady: SteadyOptions::default(),
        }
    }
}

impl Params {
    pub fn validate(&self) -> Result<()> {
        for (n, v) in [
            ("--re", self.re),
            ("--sc", self.sc),
            ("--penalty", self.penalty),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Input(format!(
                    "{n} must be positive and finite, got {v}"
                )));
            }
        }
        if !self.inflow_peak.is_finite() || !self.h_in.is_finite() {
            return Err(Error::Input(
                "--inflow-peak and --h-in must be finite".into(),
            ));
        }
        Ok(())
    }
    pub fn nu(&self) -> f64 {
        1.0 / self.re
    }
    pub fn kappa(&self) -> f64 {
        1.0 / (self.re * self.sc)
    }
}

/// A parabolic profile along chains of boundary edges (inward normal).
pub struct Profile {
    param: Vec<Option<(usize, f64)>>,
    lengths: Vec<f64>,
    peak: f64,
}

impl Profile {
    pub fn new(mesh: &Mesh, pred: impl Fn(&Tag) -> bool, peak: f64) -> Profile {
        let (param, lengths) = chains(mesh, pred);
        Profile {
            param,
            lengths,
            peak,
        }
    }
    /// Value on edge (a, b) at parameter t (zero off the chains).
    pub fn at(&self, mesh: &Mesh, a: usize, b: usize, t: f64) -> [f64; 2] {
        let (Some((ca, sa)), Some((cb, mut sb))) = (self.param[a], self.param[b]) else {
            return [0.0; 2];
        };
        if ca != cb {
            return [0.0; 2];
        }
        let len = self.lengths[ca];
        if sb < sa {
            sb = len; // closed chain wrapping to its start
        }
        let s = sa + t * (sb - sa);
        let (pa, pb) = (mesh.vertices[a], mesh.vertices[b]);
        let el = crate::mesh::dist(pa, pb);
        let tau = [(pb[0] - pa[0]) / el, (pb[1] - pa[1]) / el];
        let v = self.peak * 4.0 * s * (len - s) / (len * len);
        [-tau[1] * v, tau[0] * v]
    }
}

/// The matrices of a bundle as `assemble` builds them, on triangles or on
/// tetrahedra (seed paper, (2.12)-(2.13)): `Mz z' = Az z + G p + Bz u`,
/// `0 = G^T z`, `Mc c' = Ac c + R_w z`, `y = Cz z + Cc c`.
pub struct BundleMatrices {
    pub mz: Csc,
    pub az: Csc,
    pub g: Csc,
    pub mc: Csc,
    pub ac: Csc,
    pub rw: Csc,
    pub bz: Mat<f64>,
    pub cz: Mat<f64>,
    pub cc: Mat<f64>,
}

impl BundleMatrices {
    /// The bundle of these matrices (no `Bc`, no `K0`) at `dir`.
    pub fn bundle(&self, dir: &std::path::Path, manifest: Manifest) -> Bundle {
        Bundle {
            dir: dir.to_path_buf(),
            manifest,
            mz: self.mz.clone(),
            az: self.az.clone(),
            g: Some(self.g.clone()),
            mc: Some(self.mc.clone()),
            ac: Some(self.ac.clone()),
            rw: Some(self.rw.clone()),
            bz: self.bz.clone(),
            bc: None,
            cz: Some(self.cz.clone()),
            cc: Some(self.cc.clone()),
            k0: None,
            files: Default::default(),
        }
    }
}

/// Everything `assemble` computes on a mesh.
pub struct Assembled {
    pub space: Space,
    pub params: Params,
    pub flow: SteadyFlow,
    /// Stationary concentration on all vertices.
    pub cw: Vec<f64>,
    pub conc_residual: f64,
    pub controls: usize,
    pub matrices: BundleMatrices,
    pub q: f64,
    pub drag: f64,
    pub lift: f64,
    /// Seconds: steady state, linearization.
    pub time_steady: f64,
    pub time_linearization: f64,
}

/// Boundary data of the reactor problem on a space.
pub struct ReactorData {
    pub inflow: Profile,
    pub controls: Vec<Profile>,
}

impl ReactorData {
    pub fn new(space: &Space, params: &Params) -> ReactorData {
        let m = &space.mesh;
        let inflow = Profile::new(m, |t| t.kind == Boundary::Inflow, params.inflow_peak);
        let controls = (1..=m.controls() as u16)
            .map(|k| Profile::new(m, move |t| t.control == Some(k), 1.0))
            .collect();
        ReactorData { inflow, controls }
    }
    /// Steady Robin data g on a control edge: the inflow profile on Γ_in, 0 elsewhere.
    pub fn robin(&self, mesh: &Mesh, tag: &Tag, a: usize, b: usize, t: f64) -> [f64; 2] {
        if tag.kind == Boundary::Inflow {
            self.inflow.at(mesh, a, b, t)
        } else {
            [0.0; 2]
        }
    }
    /// Dirichlet values of the velocity (full vector).
    pub fn velocity_bc(&self, space: &Space) -> Vec<f64> {
        let mut u = vec![0.0; 2 * space.nnodes()];
        for (a, b, e, tag) in space.boundary_edges.iter().copied() {
            if tag.kind == Boundary::Inflow && tag.control.is_none() {
                for (n, t) in [(a, 0.0), (b, 1.0), (e, 0.5)] {
                    // the profile vanishes at the ends of each inflow segment,
                    // so nodes shared with a wall get its zero
                    let g = self.inflow.at(&space.mesh, a, b, t);
                    u[2 * n] = g[0];
                    u[2 * n + 1] = g[1];
                }
            }
        }
        u
    }
}

/// Γ_r vertices and P2 nodes.
fn obstacle_nodes(space: &Space) -> (Vec<usize>, Vec<usize>) {
    let mut verts = vec![false; space.nvert()];
    let mut nodes = vec![false; space.nnodes()];
    for (a, b, e, tag) in space.boundary_edges.iter().copied() {
        if tag.kind == Boundary::Obstacle {
            verts[a] = true;
            verts[b] = true;
            nodes[a] = true;
            nodes[b] = true;
            nodes[e] = true;
        }
    }
    let f = |v: Vec<bool>| {
        v.iter()
            .enumerate()
            .filter(|(_, &x)| x)
            .map(|(i, _)| i)
            .collect()
    };
    (f(verts), f(nodes))
}

fn dense_cols(rows: &[usize], cols: &[Vec<f64>], n: usize) -> Mat<f64> {
    Mat::from_fn(n, cols.len(), |i, k| cols[k][rows[i]])
}

/// Drag and lift from the momentum residual's volume terms at the steady
/// state, tested with the body's nodes: the no-slip parts and the control
/// segments on it alike (on those the traction is the Robin penalty term,
/// which the full residual would cancel).
pub fn forces(space: &Space, data: &FlowData, flow: &SteadyFlow) -> (f64, f64) {
    let r = volume_residual(space, data, &flow.u, &flow.p);
    let (_, nodes) = obstacle_nodes(space);
    let (mut fx, mut fy) = (0.0, 0.0);
    for n in nodes {
        fx -= r.ru[2 * n];
        fy -= r.ru[2 * n + 1];
    }
    (fx, fy)
}

/// The flux functional `(1/κ) Σ_{i∈Γr} a_c(c, ψ_i)` on a full vertex vector.
pub fn flux(space: &Space, kappa: f64, w: &[f64], c: &[f64]) -> f64 {
    let (_, op) = concentration_operators(space, kappa, w);
    let nv = space.nvert();
    let ac = mul(&op.csc(nv, nv), c);
    obstacle_nodes(space).0.iter().map(|&i| ac[i]).sum::<f64>() / kappa
}

/// Check that G has full column rank: factor the saddle point matrix
/// [[Mz, G], [G^T, 0]] and test a solve's residual.
pub fn check_rank(mz: &Csc, g: &Csc) -> Result<()> {
    let (n, np) = (mz.nrows, g.ncols);
    let gt = g.transpose();
    let k = Csc::from_blocks(n + np, n + np, &[(0, 0, mz), (0, n, g), (n, 0, &gt)]);
    let b: Vec<f64> = (0..n + np)
        .map(|i| ((i * 7919) % 1000) as f64 / 1000.0 - 0.5)
        .collect();
    let x = crate::steady::lu_solve("saddle point [[Mz, G], [G^T, 0]]", &k, &b).map_err(|_| {
        Error::Numerical("G does not have full column rank (saddle point singular)".into())
    })?;
    let r = mul(&k, &x);
    let err = r
        .iter()
        .zip(&b)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    let xn = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(err <= 1e-8 * bn) || !(xn < 1e12 * bn) {
        return Err(Error::Numerical(format!(
            "G does not have full column rank: saddle point residual {err:.2e}, solution norm {xn:.2e}"
        )));
    }
    Ok(())
}

/// Steady state and linearization on a mesh.
pub fn assemble(
    mesh: Mesh,
    params: &Params,
    log: &mut dyn FnMut(&NewtonStep),
) -> Result<Assembled> {
    params.validate()?;
    let space = Space::new(mesh);
    check_boundary(&space)?;
    let rd = ReactorData::new(&space, params);
    let m = &space.mesh;
    let robin = |t: &Tag, a: usize, b: usize, s: f64, _x: [f64; 2]| rd.robin(m, t, a, b, s);
    let data = FlowData {
        nu: params.nu(),
        eps: params.penalty,
        convection: true,
        robin: &robin,
        force: None,
        traction: None,
    };
    // the steady state: flow, then concentration
    let t0 = std::time::Instant::now();
    let ubc = rd.velocity_bc(&space);
    let flow = solve_flow(&space, &data, &ubc, &params.steady, log)?;
    let kappa = params.kappa();
    let zero = vec![0.0; space.nvert()];
    let cbc = concentration_bc(&space, params.h_in);
    let (cw, conc_residual) = solve_concentration(&space, kappa, &flow.u, &cbc, &zero)?;
    let time_steady = t0.elapsed().as_secs_f64();
    // the linearization around it
    let t1 = std::time::Instant::now();
    let (nvf, ncf, np) = (
        space.vel_free_list.len(),
        space.conc_free_list.len(),
        space.nvert(),
    );
    let jac = flow_residual(&space, &data, &flow.u, &flow.p, true)
        .jac
        .unwrap();
    let az = jac
        .restrict(&space.vel_free, &space.vel_free, nvf, nvf)
        .scaled(-1.0);
    let mz = velocity_mass(&space).restrict(&space.vel_free, &space.vel_free, nvf, nvf);
    let ident: Vec<usize> = (0..np).collect();
    let g = gradient(&space).restrict(&space.vel_free, &ident, nvf, np);
    let (mass1, op1) = concentration_operators(&space, kappa, &flow.u);
    let mc = mass1.restrict(&space.conc_free, &space.conc_free, ncf, ncf);
    let ac = op1
        .restrict(&space.conc_free, &space.conc_free, ncf, ncf)
        .scaled(-1.0);
    let rw_full = coupling(&space, &cw);
    let rw = rw_full.restrict(&space.conc_free, &space.vel_free, ncf, nvf);
    let controls = rd.controls.len();
    let gk = |t: &Tag, a: usize, b: usize, s: f64, _x: [f64; 2]| {
        let k = t.control.unwrap() as usize - 1;
        rd.controls[k].at(m, a, b, s)
    };
    let loads = control_loads(&space, params.penalty, controls, &gk);
    let bz = dense_cols(&space.vel_free_list, &loads, nvf);
    let (cz, cc, q) = flux_output(&space, &op1, &rw_full, &cw, kappa);
    let (drag, lift) = forces(&space, &data, &flow);
    check_rank(&mz, &g)?;
    let time_linearization = t1.elapsed().as_secs_f64();
    Ok(Assembled {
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
        q,
        drag,
        lift,
        time_steady,
        time_linearization,
        space,
    })
}

/// The boundary the reactor's model needs: an obstacle Γ_r (the output is
/// the flux through it) and an outflow or a control segment (otherwise the
/// pressure is fixed only up to a constant).
fn check_boundary(space: &Space) -> Result<()> {
    let has = |f: &dyn Fn(&Tag) -> bool| space.mesh.boundary.iter().any(|(_, t)| f(t));
    if !has(&|t| t.kind == Boundary::Obstacle) {
        return Err(Error::Input("the mesh has no obstacle boundary Γ_r (physical group `obstacle`): the output is the flux through it".into()));
    }
    if !has(&|t| t.kind == Boundary::Outflow || t.control.is_some()) {
        return Err(Error::Input("the mesh has no outflow boundary (physical group `outflow`) and no control segment: with velocity prescribed on the whole boundary the pressure is fixed only up to a constant and G is rank deficient".into()));
    }
    Ok(())
}

/// The concentration's Dirichlet values on the vertices: `h_in` on Γ_in,
/// 0 on Γ_r (a vertex on both takes 0), 0 (unused) elsewhere.
fn concentration_bc(space: &Space, h_in: f64) -> Vec<f64> {
    let mut cbc = vec![0.0; space.nvert()];
    for ([a, b], tag) in &space.mesh.boundary {
        if tag.kind == Boundary::Inflow {
            cbc[*a] = h_in;
            cbc[*b] = h_in;
        }
    }
    for ([a, b], tag) in &space.mesh.boundary {
        if tag.kind == Boundary::Obstacle {
            cbc[*a] = 0.0;
            cbc[*b] = 0.0;
        }
    }
    cbc
}

/// The output, the species' flux through Γ_r (the sums of the Γ_r rows of
/// the concentration operator `op1` and of the coupling `rw_full`, over
/// κ): its rows `Cz`, `Cc` on the free unknowns, and its value `q` at the
/// steady concentration `cw`.
fn flux_output(
    space: &Space,
    op1: &crate::assembly::Triplets,
    rw_full: &crate::assembly::Triplets,
    cw: &[f64],
    kappa: f64,
) -> (Mat<f64>, Mat<f64>, f64) {
    let (nvf, ncf, np) = (
        space.vel_free_list.len(),
        space.conc_free_list.len(),
        space.nvert(),
    );
    let (gr, _) = obstacle_nodes(space);
    let mut on_gr = vec![false; np];
    for &i in &gr {
        on_gr[i] = true;
    }
    let mut cc = Mat::<f64>::zeros(1, ncf);
    for k in 0..op1.vals.len() {
        if on_gr[op1.rows[k]] {
            let j = space.conc_free[op1.cols[k]];
            if j != usize::MAX {
                cc[(0, j)] += op1.vals[k] / kappa;
            }
        }
    }
    let mut cz = Mat::<f64>::zeros(1, nvf);
    for k in 0..rw_full.vals.len() {
        if on_gr[rw_full.rows[k]] {
            let j = space.vel_free[rw_full.cols[k]];
            if j != usize::MAX {
                cz[(0, j)] += rw_full.vals[k] / kappa;
            }
        }
    }
    let ac_c = mul(&op1.csc(np, np), cw);
    let q = gr.iter().map(|&i| ac_c[i]).sum::<f64>() / kappa;
    (cz, cc, q)
}

/// An output matrix of point probes (one row per point, on the free
/// velocity unknowns): the vertical velocity there, `Σ_i φ_i(x) u_y,i` over
/// the P2 basis of the triangle that contains the point (the cylinder's
/// wake probes, [`crate::cylinder::PROBES`]). A point outside the mesh is
/// an error naming it.
pub fn probe_rows(space: &Space, probes: &[[f64; 2]]) -> Result<Mat<f64>> {
    let nvf = space.vel_free_list.len();
    let mut c = Mat::<f64>::zeros(probes.len(), nvf);
    for (k, x) in probes.iter().enumerate() {
        let found = (0..space.mesh.triangles.len()).find_map(|t| {
            let g = space.geometry(t);
            let l: [f64; 3] = std::array::from_fn(|i| {
                let p = g.vertices[(i + 1) % 3];
                g.grad_lambda[i][0] * (x[0] - p[0]) + g.grad_lambda[i][1] * (x[1] - p[1])
            });
            l.iter().all(|&li| li >= -1e-12).then_some((t, l))
        });
        let (t, l) = found.ok_or_else(|| {
            Error::Input(format!(
                "wake probe ({}, {}) lies outside the mesh",
                x[0], x[1]
            ))
        })?;
        let phi = crate::elements::p2_values(l);
        for (i, node) in space.p2_nodes(t).into_iter().enumerate() {
            let j = space.vel_free[2 * node + 1];
            if j != usize::MAX {
                c[(k, j)] += phi[i];
            }
        }
    }
    Ok(c)
}
