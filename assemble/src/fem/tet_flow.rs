//! The 3-D reactor/channel problem's spaces and operators on a tagged
//! tetrahedral domain (the 3-D counterpart of [`crate::dofs`] and
//! [`crate::assembly`]): the P2 velocity with its Dirichlet nodes, the P1
//! pressure and concentration, the boundary faces with their six P2 nodes
//! and inward normals, and the operators that are not the Stokes blocks
//! ([`crate::tet_space`]): the Robin face mass, the control loads, the
//! concentration operators, the coupling `Rw` and point probes.
//!
//! Unknown `3 i + d` is component `d` of P2 node `i`; P1 unknowns are the
//! vertices. Every integral is exact: the 14-point degree-5 rule in the
//! tetrahedra (P2 wind times P1 gradient times P1 is degree 3), Radon's
//! degree-5 rule on the (flat) faces (P2 times P2 is degree 4).

use crate::assembly::Triplets;
use crate::fem::tet_space::TetSpace;
use crate::mesh::Tag;
use crate::quadrature::radon7;
use crate::tet_domain::{normal, TetDomain};
use crate::tetrahedra::{p2_values, tet14};
use faer::Mat;
use flowlqr::{Error, Result};
use std::collections::HashMap;

/// A boundary face with its P2 nodes: vertices 0, 1, 2, then the node of
/// the edge opposite vertex k at 3 + k (the order of
/// [`crate::elements::p2_values`]).
#[derive(Clone, Debug)]
pub struct Face {
    pub nodes: [usize; 6],
    pub tag: Tag,
    /// Unit normal into the domain.
    pub normal_in: [f64; 3],
    pub area: f64,
    pub points: [[f64; 3]; 3],
}

impl Face {
    /// The point of barycentric coordinates `l`.
    pub fn point(&self, l: [f64; 3]) -> [f64; 3] {
        let p = &self.points;
        [0, 1, 2].map(|d| l[0] * p[0][d] + l[1] * p[1][d] + l[2] * p[2][d])
    }
}

/// The spaces of the 3-D problem on a domain.
#[derive(Clone, Debug)]
pub struct TetFlowSpace {
    pub space: TetSpace,
    pub faces: Vec<Face>,
    /// Free index of each velocity unknown (`usize::MAX` where fixed).
    pub vel_free: Vec<usize>,
    pub vel_free_list: Vec<usize>,
    /// Free index of each vertex for the concentration.
    pub conc_free: Vec<usize>,
    pub conc_free_list: Vec<usize>,
}

impl TetFlowSpace {
    /// Number the unknowns: velocity fixed on the nodes of Dirichlet faces
    /// (every part but the outflow and the control patches), concentration
    /// fixed on the vertices of the inflow and the obstacle.
    pub fn new(domain: TetDomain) -> Result<TetFlowSpace> {
        let space = TetSpace::new(domain.mesh);
        let faces = boundary_faces(&space, &domain.faces)?;
        let nn = space.nnodes();
        let mut vel_fixed = vec![false; nn];
        let mut conc_fixed = vec![false; space.nvert()];
        for f in &faces {
            if f.tag.velocity_dirichlet() {
                for n in f.nodes {
                    vel_fixed[n] = true;
                }
            }
            if f.tag.concentration_dirichlet() {
                for n in &f.nodes[..3] {
                    conc_fixed[*n] = true;
                }
            }
        }
        let (vel_free, vel_free_list) = number(3 * nn, |i| !vel_fixed[i / 3]);
        let (conc_free, conc_free_list) = number(space.nvert(), |v| !conc_fixed[v]);
        Ok(TetFlowSpace {
            space,
            faces,
            vel_free,
            vel_free_list,
            conc_free,
            conc_free_list,
        })
    }

    pub fn nnodes(&self) -> usize {
        self.space.nnodes()
    }
    pub fn nvert(&self) -> usize {
        self.space.nvert()
    }

    /// The domain back: the mesh and the tagged faces.
    pub fn domain(&self) -> TetDomain {
        TetDomain {
            mesh: self.space.mesh.clone(),
            faces: self
                .faces
                .iter()
                .map(|f| ([f.nodes[0], f.nodes[1], f.nodes[2]], f.tag))
                .collect(),
        }
    }

    /// The number of control patches.
    pub fn controls(&self) -> usize {
        self.faces
            .iter()
            .filter_map(|f| f.tag.control)
            .max()
            .unwrap_or(0) as usize
    }

    /// `∫_F φ_i φ_j` on the faces whose tag satisfies `on`, per component
    /// (the Robin term's mass, before the factor 1/ε).
    pub fn face_mass(&self, on: impl Fn(&Tag) -> bool) -> Triplets {
        let rule = radon7();
        let mut t = Triplets::with_capacity(108 * self.faces.len());
        for f in self.faces.iter().filter(|f| on(&f.tag)) {
            let mut me = [[0.0; 6]; 6];
            for (l, w) in rule.points.iter().zip(&rule.weights) {
                let phi = crate::elements::p2_values(*l);
                for i in 0..6 {
                    for j in 0..6 {
                        me[i][j] += w * f.area * phi[i] * phi[j];
                    }
                }
            }
            for i in 0..6 {
                for j in 0..6 {
                    for d in 0..3 {
                        t.push(3 * f.nodes[i] + d, 3 * f.nodes[j] + d, me[i][j]);
                    }
                }
            }
        }
        t
    }

    /// `∫_F g(face, l, x) · φ_i` over the faces whose tag satisfies `on` (a
    /// full velocity vector; `l` the barycentric coordinates of `x` on the
    /// face): with `g = g_k / ε` on patch k, the k-th control column; with
    /// the steady Robin data, its load.
    pub fn face_load(
        &self,
        on: impl Fn(&Tag) -> bool,
        g: &dyn Fn(usize, [f64; 3], [f64; 3]) -> [f64; 3],
    ) -> Vec<f64> {
        let rule = radon7();
        let mut b = vec![0.0; 3 * self.nnodes()];
        for (k, f) in self.faces.iter().enumerate() {
            if !on(&f.tag) {
                continue;
            }
            for (l, w) in rule.points.iter().zip(&rule.weights) {
                let gv = g(k, *l, f.point(*l));
                let phi = crate::elements::p2_values(*l);
                for i in 0..6 {
                    for d in 0..3 {
                        b[3 * f.nodes[i] + d] += w * f.area * gv[d] * phi[i];
                    }
                }
            }
        }
        b
    }

    /// P1 operators on all vertices: the mass and `a_c(c, ψ) = κ ∫ ∇c·∇ψ +
    /// ∫ (w·∇c) ψ` with the P2 wind `w` (full velocity vector).
    pub fn concentration_operators(&self, kappa: f64, w: &[f64]) -> (Triplets, Triplets) {
        let rule = tet14();
        let s = &self.space;
        let nt = s.mesh.tets.len();
        let (mut mass, mut op) = (
            Triplets::with_capacity(16 * nt),
            Triplets::with_capacity(16 * nt),
        );
        for t in 0..nt {
            let geo = s.geometry(t);
            let (n10, v4) = (s.p2[t], s.mesh.tets[t]);
            let mut me = [[0.0; 4]; 4];
            let mut ae = [[0.0; 4]; 4];
            for (l, wq) in rule.points.iter().zip(&rule.weights) {
                let wv = wq * geo.volume;
                let phi = p2_values(*l);
                let mut wind = [0.0; 3];
                for j in 0..10 {
                    for d in 0..3 {
                        wind[d] += w[3 * n10[j] + d] * phi[j];
                    }
                }
                for i in 0..4 {
                    for j in 0..4 {
                        let gi = geo.grad[i];
                        let gj = geo.grad[j];
                        let diff = kappa * (gi[0] * gj[0] + gi[1] * gj[1] + gi[2] * gj[2]);
                        let conv = (wind[0] * gj[0] + wind[1] * gj[1] + wind[2] * gj[2]) * l[i];
                        me[i][j] += wv * l[i] * l[j];
                        ae[i][j] += wv * (diff + conv);
                    }
                }
            }
            for i in 0..4 {
                for j in 0..4 {
                    mass.push(v4[i], v4[j], me[i][j]);
                    op.push(v4[i], v4[j], ae[i][j]);
                }
            }
        }
        (mass, op)
    }

    /// The coupling `Rw[i, (j, c)] = ∫ φ_j ∂_c c_w ψ_i` (rows: vertices,
    /// columns: the full velocity) of the linearized transport (2.11).
    pub fn coupling(&self, cw: &[f64]) -> Triplets {
        let rule = tet14();
        let s = &self.space;
        let nt = s.mesh.tets.len();
        let mut t = Triplets::with_capacity(120 * nt);
        for e in 0..nt {
            let geo = s.geometry(e);
            let (n10, v4) = (s.p2[e], s.mesh.tets[e]);
            let mut gc = [0.0; 3];
            for k in 0..4 {
                for d in 0..3 {
                    gc[d] += cw[v4[k]] * geo.grad[k][d];
                }
            }
            let mut re = [[0.0; 10]; 4];
            for (l, wq) in rule.points.iter().zip(&rule.weights) {
                let phi = p2_values(*l);
                for i in 0..4 {
                    for j in 0..10 {
                        re[i][j] += wq * geo.volume * phi[j] * l[i];
                    }
                }
            }
            for i in 0..4 {
                for j in 0..10 {
                    for c in 0..3 {
                        t.push(v4[i], 3 * n10[j] + c, re[i][j] * gc[c]);
                    }
                }
            }
        }
        t
    }

    /// The tetrahedron containing `x` and its barycentric coordinates.
    pub fn locate(&self, x: [f64; 3]) -> Option<(usize, [f64; 4])> {
        let s = &self.space;
        (0..s.mesh.tets.len()).find_map(|t| {
            let g = s.geometry(t);
            let p0 = s.mesh.vertices[s.mesh.tets[t][0]];
            let mut l = [0.0; 4];
            for k in 1..4 {
                l[k] = (0..3).map(|d| g.grad[k][d] * (x[d] - p0[d])).sum();
            }
            l[0] = 1.0 - l[1] - l[2] - l[3];
            l.iter().all(|&v| v >= -1e-12).then_some((t, l))
        })
    }

    /// Output rows of point probes on the free velocity unknowns: component
    /// `component` of the velocity at each point. A point outside the mesh
    /// is an error naming it.
    pub fn probe_rows(&self, probes: &[[f64; 3]], component: usize) -> Result<Mat<f64>> {
        let mut c = Mat::<f64>::zeros(probes.len(), self.vel_free_list.len());
        for (k, x) in probes.iter().enumerate() {
            let (t, l) = self.locate(*x).ok_or_else(|| {
                Error::Input(format!(
                    "wake probe ({}, {}, {}) lies outside the mesh",
                    x[0], x[1], x[2]
                ))
            })?;
            let phi = p2_values(l);
            for (i, node) in self.space.p2[t].into_iter().enumerate() {
                let j = self.vel_free[3 * node + component];
                if j != usize::MAX {
                    c[(k, j)] += phi[i];
                }
            }
        }
        Ok(c)
    }

    /// The vertices and the P2 nodes of the faces whose tag satisfies `on`.
    pub fn face_vertices_and_nodes(&self, on: impl Fn(&Tag) -> bool) -> (Vec<usize>, Vec<usize>) {
        let mut verts = vec![false; self.nvert()];
        let mut nodes = vec![false; self.nnodes()];
        for f in self.faces.iter().filter(|f| on(&f.tag)) {
            for (i, &n) in f.nodes.iter().enumerate() {
                nodes[n] = true;
                if i < 3 {
                    verts[n] = true;
                }
            }
        }
        let list = |v: Vec<bool>| v.iter().enumerate().filter(|x| *x.1).map(|x| x.0).collect();
        (list(verts), list(nodes))
    }
}

/// Free numbering of `n` unknowns where `free(i)`.
fn number(n: usize, free: impl Fn(usize) -> bool) -> (Vec<usize>, Vec<usize>) {
    let mut map = vec![usize::MAX; n];
    let mut list = Vec::new();
    for (i, m) in map.iter_mut().enumerate() {
        if free(i) {
            *m = list.len();
            list.push(i);
        }
    }
    (map, list)
}

/// The faces with their P2 nodes and inward normals.
fn boundary_faces(space: &TetSpace, tagged: &[([usize; 3], Tag)]) -> Result<Vec<Face>> {
    // the vertex opposite each face, for the inward normal
    let mut opposite: HashMap<[usize; 3], usize> = HashMap::new();
    for t in &space.mesh.tets {
        for skip in 0..4 {
            let mut f = [0; 3];
            let mut k = 0;
            for (i, &v) in t.iter().enumerate() {
                if i != skip {
                    f[k] = v;
                    k += 1;
                }
            }
            f.sort_unstable();
            opposite.insert(f, t[skip]);
        }
    }
    let x = |v: usize| space.mesh.vertices[v];
    let mut faces = Vec::with_capacity(tagged.len());
    for (f, tag) in tagged {
        let mut key = *f;
        key.sort_unstable();
        let opp = *opposite.get(&key).ok_or_else(|| {
            Error::Input(format!(
                "boundary face ({}, {}, {}) is not a face of the tetrahedra",
                f[0], f[1], f[2]
            ))
        })?;
        let points = f.map(x);
        let mut n = normal(points);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let to_opp: f64 = (0..3).map(|d| (x(opp)[d] - points[0][d]) * n[d]).sum();
        let sign = if to_opp > 0.0 { 1.0 } else { -1.0 };
        for v in &mut n {
            *v *= sign / len;
        }
        let e = |a: usize, b: usize| space.edge_node(f[a], f[b]).expect("a face edge");
        faces.push(Face {
            nodes: [f[0], f[1], f[2], e(1, 2), e(2, 0), e(0, 1)],
            tag: *tag,
            normal_in: n,
            area: 0.5 * len,
            points,
        });
    }
    Ok(faces)
}

impl crate::dofs::FreeUnknowns for TetFlowSpace {
    fn vel_free(&self) -> &[usize] {
        &self.vel_free
    }
    fn vel_free_list(&self) -> &[usize] {
        &self.vel_free_list
    }
    fn nvert(&self) -> usize {
        TetFlowSpace::nvert(self)
    }
}
