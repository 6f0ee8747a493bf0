//! Unknowns of the P2-P1 / P1 discretization on a mesh, and the boundary
//! classification of the perturbation problem.
//!
//! P2 nodes are the vertices (0 .. V) followed by the edges (V .. V + E); the
//! full velocity vector interleaves the components, `2 * node + component`.
//! Pressure and concentration live on the vertices.
//!
//! Boundary conditions (seed paper, Sect. 2.1, and the Robin control of
//! [`crate::linearization`]):
//!
//! | edge | velocity | concentration |
//! | --- | --- | --- |
//! | inflow, in a control segment | Robin penalty (free) | Dirichlet h_in |
//! | inflow, not controlled | Dirichlet, parabolic | Dirichlet h_in |
//! | wall | Dirichlet 0 (Robin if controlled) | natural |
//! | obstacle Γ_r | Dirichlet 0 (Robin if controlled) | Dirichlet 0 |
//! | outflow | do-nothing | natural |
//!
//! A node on a Dirichlet edge is fixed even if it also lies on a Robin edge.

use crate::mesh::{Mesh, Tag, Topology};

/// The free velocity unknowns and the pressure count of a flow space, in
/// either dimension ([`Space`], [`crate::tet_flow::TetFlowSpace`], and the
/// models of the time stepper, [`crate::transient::FlowModel`]): what the
/// Newton systems on the free unknowns are built from
/// ([`crate::steady::newton_matrix`], [`crate::steady::free_norm`]).
pub trait FreeUnknowns {
    /// Index of each full velocity unknown among the free ones
    /// (`usize::MAX` where fixed).
    fn vel_free(&self) -> &[usize];
    /// Full index of each free velocity unknown.
    fn vel_free_list(&self) -> &[usize];
    /// Pressure unknowns (P1: one per vertex).
    fn nvert(&self) -> usize;
}

impl FreeUnknowns for Space {
    fn vel_free(&self) -> &[usize] {
        &self.vel_free
    }
    fn vel_free_list(&self) -> &[usize] {
        &self.vel_free_list
    }
    fn nvert(&self) -> usize {
        Space::nvert(self)
    }
}

/// The discrete spaces on a mesh.
pub struct Space {
    pub mesh: Mesh,
    pub topo: Topology,
    /// Coordinates of the P2 nodes (vertices, then edge midpoints).
    pub nodes: Vec<[f64; 2]>,
    /// Velocity node fixed by a Dirichlet condition.
    pub vel_fixed: Vec<bool>,
    /// Concentration vertex fixed (inflow or obstacle).
    pub conc_fixed: Vec<bool>,
    /// Index of each full velocity unknown among the free ones (usize::MAX if fixed).
    pub vel_free: Vec<usize>,
    /// Full index of each free velocity unknown.
    pub vel_free_list: Vec<usize>,
    pub conc_free: Vec<usize>,
    pub conc_free_list: Vec<usize>,
    /// Boundary edges: (vertex a, vertex b, edge node, tag), domain on the left.
    pub boundary_edges: Vec<(usize, usize, usize, Tag)>,
}

impl Space {
    pub fn new(mesh: Mesh) -> Space {
        let topo = mesh.topology();
        let nv = mesh.vertices.len();
        let mut nodes = mesh.vertices.clone();
        for [a, b] in &topo.edges {
            let (p, q) = (mesh.vertices[*a], mesh.vertices[*b]);
            nodes.push([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
        }
        let mut vel_fixed = vec![false; nodes.len()];
        let mut conc_fixed = vec![false; nv];
        for (e, tag) in topo.edge_tag.iter().enumerate() {
            let Some(tag) = tag else { continue };
            let [a, b] = topo.edges[e];
            if tag.velocity_dirichlet() {
                vel_fixed[a] = true;
                vel_fixed[b] = true;
                vel_fixed[nv + e] = true;
            }
            if tag.concentration_dirichlet() {
                conc_fixed[a] = true;
                conc_fixed[b] = true;
            }
        }
        let mut vel_free = vec![usize::MAX; 2 * nodes.len()];
        let mut vel_free_list = Vec::new();
        for n in 0..nodes.len() {
            if !vel_fixed[n] {
                for c in 0..2 {
                    vel_free[2 * n + c] = vel_free_list.len();
                    vel_free_list.push(2 * n + c);
                }
            }
        }
        let mut conc_free = vec![usize::MAX; nv];
        let mut conc_free_list = Vec::new();
        for v in 0..nv {
            if !conc_fixed[v] {
                conc_free[v] = conc_free_list.len();
                conc_free_list.push(v);
            }
        }
        let mut edge_of = std::collections::HashMap::new();
        for (e, [a, b]) in topo.edges.iter().enumerate() {
            if topo.edge_tag[e].is_some() {
                edge_of.insert((*a, *b), e);
            }
        }
        let boundary_edges = mesh
            .boundary
            .iter()
            .map(|([a, b], tag)| (*a, *b, nv + edge_of[&((*a).min(*b), (*a).max(*b))], *tag))
            .collect();
        Space {
            mesh,
            topo,
            boundary_edges,
            nodes,
            vel_fixed,
            conc_fixed,
            vel_free,
            vel_free_list,
            conc_free,
            conc_free_list,
        }
    }

    pub fn nvert(&self) -> usize {
        self.mesh.vertices.len()
    }
    pub fn nnodes(&self) -> usize {
        self.nodes.len()
    }
    /// The six P2 nodes of triangle `t` in local order.
    pub fn p2_nodes(&self, t: usize) -> [usize; 6] {
        let tri = self.mesh.triangles[t];
        let te = self.topo.tri_edges[t];
        let nv = self.nvert();
        [tri[0], tri[1], tri[2], nv + te[0], nv + te[1], nv + te[2]]
    }
    pub fn geometry(&self, t: usize) -> crate::elements::Geometry {
        let [a, b, c] = self.mesh.triangles[t];
        let v = &self.mesh.vertices;
        crate::elements::Geometry::new([v[a], v[b], v[c]])
    }
}

/// Arc-length parametrization of the chains formed by the boundary edges that
/// satisfy `pred`: for each vertex on them, (chain id, arc length from the
/// chain's start), and each chain's length. Chains follow the boundary's
/// orientation; a closed chain starts at its lowest vertex.
pub fn chains(mesh: &Mesh, pred: impl Fn(&Tag) -> bool) -> (Vec<Option<(usize, f64)>>, Vec<f64>) {
    let nv = mesh.vertices.len();
    let mut next = vec![usize::MAX; nv];
    let mut has_prev = vec![false; nv];
    let mut on = vec![false; nv];
    for ([a, b], t) in &mesh.boundary {
        if pred(t) {
            next[*a] = *b;
            has_prev[*b] = true;
            on[*a] = true;
            on[*b] = true;
        }
    }
    let mut param = vec![None; nv];
    let mut lengths = Vec::new();
    let dist = |a: usize, b: usize| crate::mesh::dist(mesh.vertices[a], mesh.vertices[b]);
    // open chains first (start without predecessor), then closed loops
    let starts: Vec<usize> = (0..nv)
        .filter(|&v| on[v] && !has_prev[v])
        .chain((0..nv).filter(|&v| on[v]))
        .collect();
    for s in starts {
        if param[s].is_some() {
            continue;
        }
        let id = lengths.len();
        let mut len = 0.0;
        let mut v = s;
        param[v] = Some((id, 0.0));
        while next[v] != usize::MAX {
            let w = next[v];
            len += dist(v, w);
            if param[w].is_some() {
                break; // closed loop back at its start
            }
            param[w] = Some((id, len));
            v = w;
        }
        lengths.push(len);
    }
    (param, lengths)
}
