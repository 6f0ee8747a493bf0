//! Finite element assembly: P2-P1 Taylor-Hood for velocity and pressure, P1
//! for the concentration (seed paper, Sect. 2.2), on the full set of nodes;
//! [`crate::linearization`] restricts to the unknowns that are not fixed.
//!
//! Weak forms, with ν = 1/Re, κ = 1/(Re Sc), test functions v (P2), q (P1), ψ (P1):
//!
//! * momentum residual (2.1a, steady, Laplace form of the viscous term so
//!   that the natural condition is the do-nothing condition ν ∂_n u - p n = 0):
//!   `R_u(u, p)[v] = ν (∇u, ∇v) + ((u·∇)u, v) - (p, div v)
//!                 + (1/ε) ∫_Γc (u - g)·v ds - (f, v) - ∫_Γout h·v ds`,
//!   where Γc are the control segments (Robin penalty, see
//!   [`crate::linearization`]) and f, h are a body force and outflow traction
//!   (zero for the reactor; used by manufactured solutions);
//! * continuity: `R_p(u)[q] = -(q, div u)`, so `G = ∂(p, div v)/∂p` and
//!   `G^T u` is the discrete divergence;
//! * concentration (2.6): `a_c(c, ψ) = κ (∇c, ∇ψ) + (w·∇c, ψ)`;
//! * coupling (2.8): `(z·∇c_w, ψ)`, the matrix `Rw`.
//!
//! All volume integrals use Radon's 7-point rule, exact to degree 5 (the
//! trilinear terms are of degree 5 on straight triangles); edge integrals use
//! 4-point Gauss (degree 7).

use crate::dofs::Space;
use crate::elements::{p1_eval, p2_edge_values, p2_eval, points, Point};
use crate::mesh::{Boundary, Tag};
use crate::quadrature::{edge_rule, radon7, Rule};
use flowlqr::sparse::Csc;

/// Coordinate-format accumulator (duplicates are summed on conversion).
#[derive(Clone, Default)]
pub struct Triplets {
    pub rows: Vec<usize>,
    pub cols: Vec<usize>,
    pub vals: Vec<f64>,
}

impl Triplets {
    pub fn with_capacity(n: usize) -> Self {
        Triplets {
            rows: Vec::with_capacity(n),
            cols: Vec::with_capacity(n),
            vals: Vec::with_capacity(n),
        }
    }
    #[inline]
    pub fn push(&mut self, i: usize, j: usize, v: f64) {
        self.rows.push(i);
        self.cols.push(j);
        self.vals.push(v);
    }
    pub fn csc(&self, nr: usize, nc: usize) -> Csc {
        Csc::from_triplets(nr, nc, &self.rows, &self.cols, &self.vals)
    }
    /// The submatrix of rows and columns mapped by `rmap`, `cmap`
    /// (usize::MAX drops an index).
    pub fn restrict(&self, rmap: &[usize], cmap: &[usize], nr: usize, nc: usize) -> Csc {
        let mut t = Triplets::with_capacity(self.vals.len());
        for k in 0..self.vals.len() {
            let (i, j) = (rmap[self.rows[k]], cmap[self.cols[k]]);
            if i != usize::MAX && j != usize::MAX {
                t.push(i, j, self.vals[k]);
            }
        }
        t.csc(nr, nc)
    }
}

/// Data of the flow problem.
pub struct FlowData<'a> {
    /// Viscosity ν = 1/Re.
    pub nu: f64,
    /// Robin penalty parameter ε on the control segments.
    pub eps: f64,
    /// Include the convection term (false: Stokes).
    pub convection: bool,
    /// Robin data g on a control edge (a, b) at parameter t in [0, 1] and point x.
    pub robin: &'a dyn Fn(&Tag, usize, usize, f64, [f64; 2]) -> [f64; 2],
    /// Body force.
    pub force: Option<&'a dyn Fn([f64; 2]) -> [f64; 2]>,
    /// Traction h = ν ∂_n u - p n prescribed on the outflow (do-nothing: zero).
    pub traction: Option<&'a dyn Fn([f64; 2]) -> [f64; 2]>,
}

/// Residual of the flow equations and, if asked, the Jacobian of `R_u` in u.
pub struct FlowResidual {
    /// `R_u`, full velocity vector (2 per node).
    pub ru: Vec<f64>,
    /// `R_p`, one per vertex.
    pub rp: Vec<f64>,
    /// ∂R_u/∂u on all velocity unknowns.
    pub jac: Option<Triplets>,
}

/// Local nodal values of the two velocity components on one triangle.
fn local_u(n6: &[usize; 6], u: &[f64]) -> [[f64; 6]; 2] {
    let mut l = [[0.0; 6]; 2];
    for i in 0..6 {
        l[0][i] = u[2 * n6[i]];
        l[1][i] = u[2 * n6[i] + 1];
    }
    l
}

/// `R_u`, `R_p` and the Jacobian at (u, p).
pub fn flow_residual(
    space: &Space,
    data: &FlowData,
    u: &[f64],
    p: &[f64],
    jacobian: bool,
) -> FlowResidual {
    residual_parts(space, data, u, p, jacobian, true)
}

/// The volume terms of [`flow_residual`] alone (no Robin or outflow traction
/// terms): tested with a function supported on a boundary part, minus it is
/// the force of the fluid on that part, whatever condition holds there
/// (Green's formula; on a Robin segment the traction is the penalty term
/// that the full residual balances).
pub fn volume_residual(space: &Space, data: &FlowData, u: &[f64], p: &[f64]) -> FlowResidual {
    residual_parts(space, data, u, p, false, false)
}

fn residual_parts(
    space: &Space,
    data: &FlowData,
    u: &[f64],
    p: &[f64],
    jacobian: bool,
    boundary: bool,
) -> FlowResidual {
    let rule = radon7();
    let nt = space.mesh.triangles.len();
    let mut r = FlowResidual {
        ru: vec![0.0; 2 * space.nnodes()],
        rp: vec![0.0; space.nvert()],
        jac: jacobian.then(|| Triplets::with_capacity(nt * 144 + 64)),
    };
    for t in 0..nt {
        element_terms(space, data, &rule, t, u, p, &mut r);
    }
    if boundary {
        let edge = edge_rule(4);
        for &(a, b, e, tag) in &space.boundary_edges {
            edge_terms(space, data, &edge, [a, b, e], tag, u, &mut r);
        }
    }
    r
}

/// Triangle `t`'s part of the residual (viscous, pressure, force and, with
/// `data.convection`, convective terms of the momentum equation; the
/// divergence) and, when asked for, of the Jacobian.
fn element_terms(
    space: &Space,
    data: &FlowData,
    rule: &Rule,
    t: usize,
    u: &[f64],
    p: &[f64],
    r: &mut FlowResidual,
) {
    let n6 = space.p2_nodes(t);
    let tri = space.mesh.triangles[t];
    let geo = space.geometry(t);
    let ul = local_u(&n6, u);
    let pl = [p[tri[0]], p[tri[1]], p[tri[2]]];
    let nu = data.nu;
    let mut ke = [[[[0.0; 6]; 6]; 2]; 2]; // ke[d][c][i][j]
    for pt in points(&geo, rule) {
        let (ux, gx) = p2_eval(&pt, &ul[0]);
        let (uy, gy) = p2_eval(&pt, &ul[1]);
        let (pv, _) = p1_eval(&pt, &pl);
        let uu = [ux, uy];
        let gu = [gx, gy]; // gu[d] = ∇u_d
        let f = data.force.map(|f| f(pt.x)).unwrap_or([0.0; 2]);
        let div = gx[0] + gy[1];
        for i in 0..6 {
            let (phi, dphi) = (pt.n[i], pt.dn[i]);
            for d in 0..2 {
                let mut ri =
                    nu * (gu[d][0] * dphi[0] + gu[d][1] * dphi[1]) - pv * dphi[d] - f[d] * phi;
                if data.convection {
                    ri += (uu[0] * gu[d][0] + uu[1] * gu[d][1]) * phi;
                }
                r.ru[2 * n6[i] + d] += pt.w * ri;
            }
        }
        for k in 0..3 {
            r.rp[tri[k]] -= pt.w * pt.l[k] * div;
        }
        if r.jac.is_some() {
            add_element_jacobian(&pt, uu, gu, nu, data.convection, &mut ke);
        }
    }
    if let Some(jt) = r.jac.as_mut() {
        for d in 0..2 {
            for c in 0..2 {
                if !data.convection && c != d {
                    continue;
                }
                for i in 0..6 {
                    for j in 0..6 {
                        jt.push(2 * n6[i] + d, 2 * n6[j] + c, ke[d][c][i][j]);
                    }
                }
            }
        }
    }
}

/// One quadrature point's part of the element Jacobian `ke[d][c][i][j]`:
/// `ν ∇φ_j·∇φ_i + (u·∇φ_j) φ_i` on the diagonal blocks and, with
/// convection, `φ_j ∂_c u_d φ_i` in every block.
fn add_element_jacobian(
    pt: &crate::elements::Point,
    uu: [f64; 2],
    gu: [[f64; 2]; 2],
    nu: f64,
    convection: bool,
    ke: &mut [[[[f64; 6]; 6]; 2]; 2],
) {
    for i in 0..6 {
        for j in 0..6 {
            let lap = nu * (pt.dn[i][0] * pt.dn[j][0] + pt.dn[i][1] * pt.dn[j][1]);
            let adv = if convection {
                (uu[0] * pt.dn[j][0] + uu[1] * pt.dn[j][1]) * pt.n[i]
            } else {
                0.0
            };
            for d in 0..2 {
                ke[d][d][i][j] += pt.w * (lap + adv);
                if convection {
                    for c in 0..2 {
                        ke[d][c][i][j] += pt.w * pt.n[j] * gu[d][c] * pt.n[i];
                    }
                }
            }
        }
    }
}

/// A boundary edge's part (nodes `n3`: its ends and midpoint): the Robin
/// penalty `(u - g) / ε` where the velocity is prescribed weakly (and its
/// Jacobian), the traction on the outflow.
fn edge_terms(
    space: &Space,
    data: &FlowData,
    (et, ew): &(Vec<f64>, Vec<f64>),
    n3: [usize; 3],
    tag: Tag,
    u: &[f64],
    r: &mut FlowResidual,
) {
    let [a, b, _] = n3;
    let robin = tag.velocity_robin();
    let traction = tag.kind == Boundary::Outflow && data.traction.is_some();
    if !robin && !traction {
        return;
    }
    let (pa, pb) = (space.nodes[a], space.nodes[b]);
    let len = crate::mesh::dist(pa, pb);
    let mut me = [[0.0; 3]; 3];
    for (&s, &w) in et.iter().zip(ew) {
        let x = [pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])];
        let phi = p2_edge_values(s);
        let wl = w * len;
        if robin {
            let g = (data.robin)(&tag, a, b, s, x);
            let mut uq = [0.0; 2];
            for i in 0..3 {
                uq[0] += phi[i] * u[2 * n3[i]];
                uq[1] += phi[i] * u[2 * n3[i] + 1];
            }
            for i in 0..3 {
                for d in 0..2 {
                    r.ru[2 * n3[i] + d] += wl / data.eps * (uq[d] - g[d]) * phi[i];
                }
                for j in 0..3 {
                    me[i][j] += wl / data.eps * phi[i] * phi[j];
                }
            }
        }
        if traction {
            let h = (data.traction.unwrap())(x);
            for i in 0..3 {
                for d in 0..2 {
                    r.ru[2 * n3[i] + d] -= wl * h[d] * phi[i];
                }
            }
        }
    }
    if let (Some(jt), true) = (r.jac.as_mut(), robin) {
        for i in 0..3 {
            for j in 0..3 {
                for d in 0..2 {
                    jt.push(2 * n3[i] + d, 2 * n3[j] + d, me[i][j]);
                }
            }
        }
    }
}

/// `G` on all velocity unknowns: `G[(i,d), k] = ∫ ψ_k ∂_d φ_i`.
pub fn gradient(space: &Space) -> Triplets {
    let rule = radon7();
    let mut t = Triplets::with_capacity(space.mesh.triangles.len() * 36);
    for e in 0..space.mesh.triangles.len() {
        let n6 = space.p2_nodes(e);
        let tri = space.mesh.triangles[e];
        let mut ge = [[[0.0; 3]; 6]; 2];
        for pt in points(&space.geometry(e), &rule) {
            for i in 0..6 {
                for k in 0..3 {
                    for d in 0..2 {
                        ge[d][i][k] += pt.w * pt.l[k] * pt.dn[i][d];
                    }
                }
            }
        }
        for d in 0..2 {
            for i in 0..6 {
                for k in 0..3 {
                    t.push(2 * n6[i] + d, tri[k], ge[d][i][k]);
                }
            }
        }
    }
    t
}

/// Velocity mass matrix on all velocity unknowns (P2 scalar mass per component).
pub fn velocity_mass(space: &Space) -> Triplets {
    let rule = radon7();
    let mut t = Triplets::with_capacity(space.mesh.triangles.len() * 72);
    for e in 0..space.mesh.triangles.len() {
        let n6 = space.p2_nodes(e);
        let mut me = [[0.0; 6]; 6];
        for pt in points(&space.geometry(e), &rule) {
            for i in 0..6 {
                for j in 0..6 {
                    me[i][j] += pt.w * pt.n[i] * pt.n[j];
                }
            }
        }
        for i in 0..6 {
            for j in 0..6 {
                for d in 0..2 {
                    t.push(2 * n6[i] + d, 2 * n6[j] + d, me[i][j]);
                }
            }
        }
    }
    t
}

/// P1 operators on all vertices: mass, and `a_c` with diffusion κ and the
/// convecting P2 field w (full velocity vector).
pub fn concentration_operators(space: &Space, kappa: f64, w: &[f64]) -> (Triplets, Triplets) {
    let rule = radon7();
    let nt = space.mesh.triangles.len();
    let mut mass = Triplets::with_capacity(nt * 9);
    let mut op = Triplets::with_capacity(nt * 9);
    for e in 0..nt {
        let n6 = space.p2_nodes(e);
        let tri = space.mesh.triangles[e];
        let wl = local_u(&n6, w);
        let mut me = [[0.0; 3]; 3];
        let mut ae = [[0.0; 3]; 3];
        for pt in points(&space.geometry(e), &rule) {
            let (wx, _) = p2_eval(&pt, &wl[0]);
            let (wy, _) = p2_eval(&pt, &wl[1]);
            for i in 0..3 {
                for j in 0..3 {
                    me[i][j] += pt.w * pt.l[i] * pt.l[j];
                    let diff = kappa * (pt.dl[i][0] * pt.dl[j][0] + pt.dl[i][1] * pt.dl[j][1]);
                    let conv = (wx * pt.dl[j][0] + wy * pt.dl[j][1]) * pt.l[i];
                    ae[i][j] += pt.w * (diff + conv);
                }
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                mass.push(tri[i], tri[j], me[i][j]);
                op.push(tri[i], tri[j], ae[i][j]);
            }
        }
    }
    (mass, op)
}

/// Coupling `Rw[i, (j,c)] = ∫ φ_j ∂_c c_w ψ_i` (rows: vertices, columns: full velocity).
pub fn coupling(space: &Space, cw: &[f64]) -> Triplets {
    let rule = radon7();
    let nt = space.mesh.triangles.len();
    let mut t = Triplets::with_capacity(nt * 36);
    for e in 0..nt {
        let n6 = space.p2_nodes(e);
        let tri = space.mesh.triangles[e];
        let cl = [cw[tri[0]], cw[tri[1]], cw[tri[2]]];
        let mut re = [[[0.0; 6]; 3]; 2];
        for pt in points(&space.geometry(e), &rule) {
            let (_, gc) = p1_eval(&pt, &cl);
            for i in 0..3 {
                for j in 0..6 {
                    for c in 0..2 {
                        re[c][i][j] += pt.w * pt.n[j] * gc[c] * pt.l[i];
                    }
                }
            }
        }
        for c in 0..2 {
            for i in 0..3 {
                for j in 0..6 {
                    t.push(tri[i], 2 * n6[j] + c, re[c][i][j]);
                }
            }
        }
    }
    t
}

/// `∫ f ψ_i` (volume source) plus `∫_Γ h ψ_i` on boundary edges whose tag
/// satisfies `on` (Neumann data κ ∂_n c = h), for P1.
pub fn p1_load(
    space: &Space,
    f: Option<&dyn Fn([f64; 2]) -> f64>,
    h: Option<(&dyn Fn(&Tag) -> bool, &dyn Fn([f64; 2]) -> f64)>,
) -> Vec<f64> {
    let mut b = vec![0.0; space.nvert()];
    if let Some(f) = f {
        let rule = radon7();
        for e in 0..space.mesh.triangles.len() {
            let tri = space.mesh.triangles[e];
            for pt in points(&space.geometry(e), &rule) {
                let fx = f(pt.x);
                for i in 0..3 {
                    b[tri[i]] += pt.w * fx * pt.l[i];
                }
            }
        }
    }
    if let Some((on, h)) = h {
        let (et, ew) = edge_rule(4);
        for ([a, c], tag) in &space.mesh.boundary {
            if !on(tag) {
                continue;
            }
            let (pa, pc) = (space.nodes[*a], space.nodes[*c]);
            let len = crate::mesh::dist(pa, pc);
            for (&s, &w) in et.iter().zip(&ew) {
                let x = [pa[0] + s * (pc[0] - pa[0]), pa[1] + s * (pc[1] - pa[1])];
                let hv = h(x);
                b[*a] += w * len * hv * (1.0 - s);
                b[*c] += w * len * hv * s;
            }
        }
    }
    b
}

/// Control input columns: `∫_Γc,k (1/ε) g_k · φ_i ds` for control segment k
/// with profile `g(tag, a, b, t, x)`, on all velocity unknowns.
pub fn control_loads(
    space: &Space,
    eps: f64,
    controls: usize,
    g: &dyn Fn(&Tag, usize, usize, f64, [f64; 2]) -> [f64; 2],
) -> Vec<Vec<f64>> {
    let mut cols = vec![vec![0.0; 2 * space.nnodes()]; controls];
    let (et, ew) = edge_rule(4);
    for (a, b, e, tag) in space.boundary_edges.iter().copied() {
        let Some(k) = tag.control else { continue };
        let k = k as usize - 1;
        if k >= controls {
            continue;
        }
        let (pa, pb) = (space.nodes[a], space.nodes[b]);
        let len = crate::mesh::dist(pa, pb);
        let n3 = [a, b, e];
        for (&s, &w) in et.iter().zip(&ew) {
            let x = [pa[0] + s * (pb[0] - pa[0]), pa[1] + s * (pb[1] - pa[1])];
            let gv = g(&tag, a, b, s, x);
            let phi = p2_edge_values(s);
            for i in 0..3 {
                for d in 0..2 {
                    cols[k][2 * n3[i] + d] += w * len / eps * gv[d] * phi[i];
                }
            }
        }
    }
    cols
}

/// Integrate `f(point, P2 local values...)` over the mesh with a rule: the
/// building block of error norms.
pub fn integrate(
    space: &Space,
    rule: &Rule,
    mut f: impl FnMut(usize, &[usize; 6], &Point) -> f64,
) -> f64 {
    let mut s = 0.0;
    for e in 0..space.mesh.triangles.len() {
        let n6 = space.p2_nodes(e);
        for pt in points(&space.geometry(e), rule) {
            s += pt.w * f(e, &n6, &pt);
        }
    }
    s
}
