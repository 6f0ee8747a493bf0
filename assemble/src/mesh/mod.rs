//! Triangle meshes with tagged boundary edges, and the edge topology that the
//! P2-P1 elements need.
//!
//! A triangle `[a, b, c]` is counter-clockwise; `a` is its newest vertex and
//! `(b, c)` its refinement edge (newest-vertex bisection, see
//! [`crate::refinement`]). Boundary edges are stored with the domain on their
//! left, so the outward normal of edge `(a, b)` is `(b - a)` turned clockwise.

//!
//! The mesh layer: the geometries ([`geometry`] the reactor, [`cylinder`]
//! the DFG channel), refinement ([`refinement`], [`levels`]) and the
//! numbering ([`numbering`]) live below this module.

pub mod cylinder;
pub mod cylinder3d;
pub mod geometry;
pub mod levels;
pub mod numbering;
pub mod refinement;
pub mod tet_domain;

use flowlqr::{Error, Result};
use std::collections::HashMap;

/// The parts of the boundary (seed paper, Sect. 2.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Boundary {
    /// Γ_in: parabolic inflow, prescribed concentration.
    Inflow,
    /// Γ_wall: no slip, no flux.
    Wall,
    /// Γ_out: do-nothing outflow, no diffusive flux.
    Outflow,
    /// Γ_r: the obstacle; no slip, fast surface reaction (c = 0).
    Obstacle,
}

impl Boundary {
    pub const ALL: [Boundary; 4] = [
        Boundary::Inflow,
        Boundary::Wall,
        Boundary::Outflow,
        Boundary::Obstacle,
    ];
    /// The Gmsh physical group name.
    pub fn name(self) -> &'static str {
        match self {
            Boundary::Inflow => "inflow",
            Boundary::Wall => "wall",
            Boundary::Outflow => "outflow",
            Boundary::Obstacle => "obstacle",
        }
    }
    pub fn from_name(s: &str) -> Option<Boundary> {
        Boundary::ALL
            .into_iter()
            .find(|b| b.name().eq_ignore_ascii_case(s))
    }
    /// Small integer id used in VTK output and physical tags (1-based).
    pub fn id(self) -> u32 {
        self as u32 + 1
    }
}

/// Tag of a boundary edge: its part of the boundary and, if the control acts
/// there, the number of its control segment (`control1` is 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Tag {
    pub kind: Boundary,
    pub control: Option<u16>,
}

impl Tag {
    pub fn plain(kind: Boundary) -> Tag {
        Tag {
            kind,
            control: None,
        }
    }
    /// The velocity is prescribed (Dirichlet) on this edge: every part but
    /// the outflow, unless a control segment makes it a Robin edge.
    pub fn velocity_dirichlet(&self) -> bool {
        self.control.is_none() && self.kind != Boundary::Outflow
    }
    /// The velocity carries the Robin (penalized Dirichlet) control
    /// condition on this edge: it lies in a control segment.
    pub fn velocity_robin(&self) -> bool {
        self.control.is_some()
    }
    /// The concentration is prescribed on this edge (Γ_in, Γ_r).
    pub fn concentration_dirichlet(&self) -> bool {
        matches!(self.kind, Boundary::Inflow | Boundary::Obstacle)
    }
}

/// A conforming triangle mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f64; 2]>,
    /// Counter-clockwise; entry 0 is the newest vertex.
    pub triangles: Vec<[usize; 3]>,
    /// Number of bisections from the coarse mesh to each triangle.
    pub generation: Vec<u32>,
    /// Boundary edges, domain on the left, with their tags.
    pub boundary: Vec<([usize; 2], Tag)>,
}

/// Edges of a mesh: every edge once, the three edges of each triangle, and the
/// tag of every boundary edge. Edge `tri_edges[t][i]` is opposite local vertex
/// `i` of triangle `t`, so the P2 unknown on it is a direct lookup.
#[derive(Clone, Debug)]
pub struct Topology {
    /// `[lo, hi]` vertex pairs.
    pub edges: Vec<[usize; 2]>,
    pub tri_edges: Vec<[usize; 3]>,
    /// Tag of each edge; `None` for interior edges.
    pub edge_tag: Vec<Option<Tag>>,
}

/// Minimum and maximum interior angle (degrees) and related statistics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quality {
    pub min_angle: f64,
    pub max_angle: f64,
    pub min_area: f64,
    pub max_area: f64,
}

/// Key of an undirected edge.
pub(crate) fn key(a: usize, b: usize) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    ((lo as u64) << 32) | hi as u64
}

/// A fast deterministic hasher for edge keys (never iterated, only looked up).
#[derive(Default, Clone, Copy)]
pub(crate) struct EdgeHasher(u64);
impl std::hash::Hasher for EdgeHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100000001b3);
        }
    }
    fn write_u64(&mut self, v: u64) {
        let x = v.wrapping_mul(0x9E3779B97F4A7C15);
        self.0 = x ^ (x >> 29);
    }
}
pub(crate) type EdgeMap<V> = HashMap<u64, V, std::hash::BuildHasherDefault<EdgeHasher>>;

pub(crate) fn signed_area(p: [f64; 2], q: [f64; 2], r: [f64; 2]) -> f64 {
    0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))
}

impl Mesh {
    /// Build a mesh and check it (indices in range, positive orientation,
    /// conformity, every boundary edge tagged, no tag on an interior edge).
    pub fn new(
        vertices: Vec<[f64; 2]>,
        triangles: Vec<[usize; 3]>,
        generation: Vec<u32>,
        boundary: Vec<([usize; 2], Tag)>,
    ) -> Result<Mesh> {
        let m = Mesh {
            vertices,
            triangles,
            generation,
            boundary,
        };
        m.check()?;
        Ok(m)
    }

    pub fn area_of(&self, t: usize) -> f64 {
        let [a, b, c] = self.triangles[t];
        signed_area(self.vertices[a], self.vertices[b], self.vertices[c])
    }

    /// Total area.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| self.area_of(t)).sum()
    }

    /// Total length of the boundary edges whose tag satisfies `pred`.
    pub fn boundary_length(&self, pred: impl Fn(&Tag) -> bool) -> f64 {
        self.boundary
            .iter()
            .filter(|(_, t)| pred(t))
            .map(|([a, b], _)| dist(self.vertices[*a], self.vertices[*b]))
            .sum()
    }

    /// Number of control segments (largest control index).
    pub fn controls(&self) -> usize {
        self.boundary
            .iter()
            .filter_map(|(_, t)| t.control)
            .max()
            .unwrap_or(0) as usize
    }

    /// Edges and their tags.
    pub fn topology(&self) -> Topology {
        let mut index: EdgeMap<usize> = EdgeMap::default();
        index.reserve(self.triangles.len() * 2 + self.boundary.len());
        let mut edges = Vec::with_capacity(self.triangles.len() * 3 / 2 + self.boundary.len());
        let mut tri_edges = Vec::with_capacity(self.triangles.len());
        for t in &self.triangles {
            let mut te = [0; 3];
            for i in 0..3 {
                let (a, b) = (t[(i + 1) % 3], t[(i + 2) % 3]);
                te[i] = *index.entry(key(a, b)).or_insert_with(|| {
                    edges.push([a.min(b), a.max(b)]);
                    edges.len() - 1
                });
            }
            tri_edges.push(te);
        }
        let mut edge_tag = vec![None; edges.len()];
        for ([a, b], tag) in &self.boundary {
            if let Some(&e) = index.get(&key(*a, *b)) {
                edge_tag[e] = Some(*tag);
            }
        }
        Topology {
            edges,
            tri_edges,
            edge_tag,
        }
    }

    /// Check the invariants of [`Mesh::new`]; the message names what is wrong.
    pub fn check(&self) -> Result<()> {
        let nv = self.vertices.len();
        let bad = |m: String| Err(Error::Input(format!("invalid mesh: {m}")));
        if self.generation.len() != self.triangles.len() {
            return bad("one generation per triangle expected".into());
        }
        if self
            .vertices
            .iter()
            .any(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            return bad("a vertex coordinate is not finite".into());
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if tri.iter().any(|&v| v >= nv) {
                return bad(format!("triangle {t} refers to a vertex out of range"));
            }
            if self.area_of(t) <= 0.0 {
                return bad(format!(
                    "triangle {t} is not counter-clockwise or is degenerate"
                ));
            }
        }
        // each directed edge at most once; undirected: once (boundary) or twice in opposite directions
        let mut count: EdgeMap<(u8, usize, usize)> = EdgeMap::default();
        for tri in &self.triangles {
            for i in 0..3 {
                let (a, b) = (tri[i], tri[(i + 1) % 3]);
                let e = count.entry(key(a, b)).or_insert((0, a, b));
                e.0 += 1;
                if e.0 == 2 && (e.1, e.2) != (b, a) {
                    return bad(format!(
                        "edge ({a}, {b}) is used twice in the same direction (overlapping or inverted triangles)"
                    ));
                }
                if e.0 > 2 {
                    return bad(format!(
                        "edge ({a}, {b}) is shared by more than two triangles"
                    ));
                }
            }
        }
        let mut tagged: EdgeMap<()> = EdgeMap::default();
        for ([a, b], _) in &self.boundary {
            match count.get(&key(*a, *b)) {
                Some(&(1, p, q)) if (p, q) == (*a, *b) => {}
                Some(&(1, _, _)) => {
                    return bad(format!(
                        "boundary edge ({a}, {b}) is not oriented with the domain on its left"
                    ))
                }
                _ => {
                    return bad(format!(
                        "tagged edge ({a}, {b}) is not a boundary edge of the triangles"
                    ))
                }
            }
            if tagged.insert(key(*a, *b), ()).is_some() {
                return bad(format!("boundary edge ({a}, {b}) is tagged twice"));
            }
        }
        let untagged = count
            .iter()
            .filter(|(k, c)| c.0 == 1 && !tagged.contains_key(k))
            .count();
        if untagged > 0 {
            return bad(format!(
                "{untagged} boundary edges have no tag (inflow, wall, outflow, obstacle)"
            ));
        }
        Ok(())
    }

    /// Angles and areas.
    pub fn quality(&self) -> Quality {
        let mut q = Quality {
            min_angle: 180.0,
            max_angle: 0.0,
            min_area: f64::INFINITY,
            max_area: 0.0,
        };
        for t in 0..self.triangles.len() {
            let (lo, hi) = angles(self, t);
            q.min_angle = q.min_angle.min(lo);
            q.max_angle = q.max_angle.max(hi);
            let a = self.area_of(t);
            q.min_area = q.min_area.min(a);
            q.max_area = q.max_area.max(a);
        }
        q
    }

    /// The smallest angle newest-vertex bisection can ever produce from this
    /// mesh: every triangle of a refined mesh is a node of the bisection tree of
    /// a coarse triangle, whose nodes fall into at most four similarity classes
    /// (Mitchell; Sewell). Eight generations of each coarse triangle's tree
    /// visit all of them.
    pub fn bisection_angle_bound(&self) -> f64 {
        let mut lo = 180.0f64;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangles[t];
            let mut stack = vec![([self.vertices[a], self.vertices[b], self.vertices[c]], 0u32)];
            while let Some((p, g)) = stack.pop() {
                lo = lo.min(angles_of(p).0);
                if g < 8 {
                    let m = [0.5 * (p[1][0] + p[2][0]), 0.5 * (p[1][1] + p[2][1])];
                    stack.push(([m, p[0], p[1]], g + 1));
                    stack.push(([m, p[2], p[0]], g + 1));
                }
            }
        }
        lo
    }

    /// Triangles that have a vertex on a boundary edge whose tag satisfies `pred`.
    pub fn touching(&self, pred: impl Fn(&Tag) -> bool) -> Vec<bool> {
        let mut on = vec![false; self.vertices.len()];
        for ([a, b], t) in &self.boundary {
            if pred(t) {
                on[*a] = true;
                on[*b] = true;
            }
        }
        self.triangles
            .iter()
            .map(|t| t.iter().any(|&v| on[v]))
            .collect()
    }

    pub fn centroid(&self, t: usize) -> [f64; 2] {
        let [a, b, c] = self.triangles[t];
        let (p, q, r) = (self.vertices[a], self.vertices[b], self.vertices[c]);
        [(p[0] + q[0] + r[0]) / 3.0, (p[1] + q[1] + r[1]) / 3.0]
    }

    /// Relabel every triangle so that its refinement edge is its longest edge
    /// (ties broken by vertex number), the standard initial labelling for a mesh
    /// from elsewhere; orientation is kept.
    pub fn label_longest_edge(&mut self) {
        for t in self.triangles.iter_mut() {
            let len = |i: usize| {
                let (a, b) = (t[(i + 1) % 3], t[(i + 2) % 3]);
                (dist(self.vertices[a], self.vertices[b]), a.min(b), a.max(b))
            };
            let best = (0..3)
                .max_by(|&i, &j| len(i).partial_cmp(&len(j)).unwrap())
                .unwrap();
            t.rotate_left(best);
        }
    }
}

pub(crate) fn dist(p: [f64; 2], q: [f64; 2]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
}

fn angles(m: &Mesh, t: usize) -> (f64, f64) {
    let [a, b, c] = m.triangles[t];
    angles_of([m.vertices[a], m.vertices[b], m.vertices[c]])
}

/// Smallest and largest angle of a triangle, in degrees.
pub(crate) fn angles_of(p: [[f64; 2]; 3]) -> (f64, f64) {
    let mut lo = 180.0f64;
    let mut hi = 0.0f64;
    for i in 0..3 {
        let (o, u, v) = (p[i], p[(i + 1) % 3], p[(i + 2) % 3]);
        let (ux, uy, vx, vy) = (u[0] - o[0], u[1] - o[1], v[0] - o[0], v[1] - o[1]);
        let ang = (ux * vy - uy * vx)
            .abs()
            .atan2(ux * vx + uy * vy)
            .to_degrees();
        lo = lo.min(ang);
        hi = hi.max(ang);
    }
    (lo, hi)
}

/// Unknown counts of the P2-P1 / P1 discretization on a mesh.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Counts {
    pub vertices: usize,
    pub triangles: usize,
    pub edges: usize,
    /// All P2 velocity unknowns, 2 (vertices + edges).
    pub p2_velocity: usize,
    /// P2 velocity unknowns not fixed by Dirichlet conditions (all boundary
    /// parts but the outflow and the control segments): `nv` of the bundle.
    pub nv: usize,
    /// P1 pressure unknowns (all kept with the do-nothing outflow): `np`.
    pub np: usize,
    /// P1 concentration unknowns not fixed on Γ_in and Γ_r: `nc`.
    pub nc: usize,
}

impl Mesh {
    /// Unknown counts (see [`Counts`]).
    pub fn counts(&self) -> Counts {
        let topo = self.topology();
        let nvert = self.vertices.len();
        let mut vel_fixed = vec![false; nvert];
        let mut conc_fixed = vec![false; nvert];
        for ([a, b], t) in &self.boundary {
            if t.velocity_dirichlet() {
                vel_fixed[*a] = true;
                vel_fixed[*b] = true;
            }
            if t.concentration_dirichlet() {
                conc_fixed[*a] = true;
                conc_fixed[*b] = true;
            }
        }
        let fixed_edges = topo
            .edge_tag
            .iter()
            .filter(|t| t.is_some_and(|t| t.velocity_dirichlet()))
            .count();
        let fixed_v = vel_fixed.iter().filter(|&&f| f).count();
        Counts {
            vertices: nvert,
            triangles: self.triangles.len(),
            edges: topo.edges.len(),
            p2_velocity: 2 * (nvert + topo.edges.len()),
            nv: 2 * (nvert + topo.edges.len() - fixed_v - fixed_edges),
            np: nvert,
            nc: nvert - conc_fixed.iter().filter(|&&f| f).count(),
        }
    }
}
