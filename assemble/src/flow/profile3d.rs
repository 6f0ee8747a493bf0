//! Velocity profiles on 3-D boundary patches: the inflow and the control
//! profiles `g_k` of the Robin control, each along the inward normal with
//! peak `peak`, one per connected patch (faces sharing an edge).
//!
//! * **A planar rectangular patch** (the DFG channel's inflow, a box's
//!   face) gets the product parabola `16 s t (1 - s)(1 - t)` in its own
//!   coordinates `s, t ∈ [0, 1]` along its sides (found as the direction of
//!   its longest boundary edge and the normal to it in the plane).
//! * **Any other patch** (a strip on a curved surface, a disc, an L-shape)
//!   gets the solution of `-Δ_Γ φ = 1` on the patch with `φ = 0` on its
//!   edge, in P2 on the patch's faces, scaled to peak 1: smooth, positive
//!   inside, zero where the patch meets the rest of the boundary (as the
//!   parabola is), and a parabola across a long strip.
//!
//! The profile is zero on the patch's boundary, so nodes shared with a wall
//! get the wall's zero.

use crate::fem::tet_flow::TetFlowSpace;
use crate::mesh::Tag;
use crate::quadrature::radon7;
use flowlqr::{Error, Result};
use std::collections::HashMap;

/// The shape of one patch's profile.
#[derive(Clone, Debug)]
enum Shape {
    /// Origin, unit side directions, side lengths.
    Rectangle {
        origin: [f64; 3],
        e: [[f64; 3]; 2],
        len: [f64; 2],
    },
    /// Nodal P2 values of the surface Poisson solution (peak 1).
    Surface(HashMap<usize, f64>),
}

/// A profile over the patches of the faces whose tag satisfies a predicate.
#[derive(Clone, Debug)]
pub struct Profile3 {
    peak: f64,
    shapes: Vec<Shape>,
    /// The patch of each face (`None` off the patches).
    patch_of: Vec<Option<usize>>,
    /// How many patches are rectangles.
    pub rectangles: usize,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    a.map(|v| v / n)
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl Profile3 {
    /// The profile on the patches of the faces with `on(tag)`; `name` for
    /// the messages.
    pub fn new(
        space: &TetFlowSpace,
        on: impl Fn(&Tag) -> bool,
        peak: f64,
        name: &str,
    ) -> Result<Profile3> {
        let members: Vec<usize> = (0..space.faces.len())
            .filter(|&k| on(&space.faces[k].tag))
            .collect();
        let patches = connected(space, &members);
        let mut patch_of = vec![None; space.faces.len()];
        let mut shapes = Vec::new();
        let mut rectangles = 0;
        for (p, faces) in patches.iter().enumerate() {
            for &f in faces {
                patch_of[f] = Some(p);
            }
            let shape = match rectangle(space, faces) {
                Some(r) => {
                    rectangles += 1;
                    r
                }
                None => surface_poisson(space, faces, name)?,
            };
            shapes.push(shape);
        }
        Ok(Profile3 {
            peak,
            shapes,
            patch_of,
            rectangles,
        })
    }

    /// Number of patches.
    pub fn patches(&self) -> usize {
        self.shapes.len()
    }

    fn scalar(&self, space: &TetFlowSpace, face: usize, l: [f64; 3], x: [f64; 3]) -> f64 {
        let Some(p) = self.patch_of[face] else {
            return 0.0;
        };
        self.peak
            * match &self.shapes[p] {
                Shape::Rectangle { origin, e, len } => {
                    let d = sub(x, *origin);
                    let s = (dot(d, e[0]) / len[0]).clamp(0.0, 1.0);
                    let t = (dot(d, e[1]) / len[1]).clamp(0.0, 1.0);
                    16.0 * s * t * (1.0 - s) * (1.0 - t)
                }
                Shape::Surface(v) => {
                    let phi = crate::elements::p2_values(l);
                    let n = &space.faces[face].nodes;
                    (0..6).map(|i| phi[i] * v[&n[i]]).sum()
                }
            }
    }

    /// The profile at barycentric `l` (point `x`) of face `face`: along the
    /// face's inward normal; zero off the patches.
    pub fn at(&self, space: &TetFlowSpace, face: usize, l: [f64; 3], x: [f64; 3]) -> [f64; 3] {
        let v = self.scalar(space, face, l, x);
        space.faces[face].normal_in.map(|n| n * v)
    }

    /// The profile at every P2 node of the patches (full velocity vector,
    /// zero elsewhere); at a node of several faces along their mean normal.
    pub fn nodal(&self, space: &TetFlowSpace) -> Vec<f64> {
        let mut value: HashMap<usize, (f64, [f64; 3])> = HashMap::new();
        // barycentric coordinates of the six P2 nodes
        let ls = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.5, 0.5],
            [0.5, 0.0, 0.5],
            [0.5, 0.5, 0.0],
        ];
        for (k, f) in space.faces.iter().enumerate() {
            if self.patch_of[k].is_none() {
                continue;
            }
            for (i, &n) in f.nodes.iter().enumerate() {
                let s = self.scalar(space, k, ls[i], space.space.nodes[n]);
                let e = value.entry(n).or_insert((s, [0.0; 3]));
                for d in 0..3 {
                    e.1[d] += f.area * f.normal_in[d];
                }
            }
        }
        let mut u = vec![0.0; 3 * space.nnodes()];
        for (n, (s, nrm)) in value {
            let nu = unit(nrm);
            for d in 0..3 {
                u[3 * n + d] = s * nu[d];
            }
        }
        u
    }
}

/// The faces of `members` in patches connected through shared edges.
fn connected(space: &TetFlowSpace, members: &[usize]) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..members.len()).collect();
    fn find(p: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while p[r] != r {
            r = p[r];
        }
        let mut i = i;
        while p[i] != r {
            let n = p[i];
            p[i] = r;
            i = n;
        }
        r
    }
    let mut by_edge: HashMap<(usize, usize), usize> = HashMap::new();
    for (m, &k) in members.iter().enumerate() {
        let v = &space.faces[k].nodes;
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            if let Some(&o) = by_edge.get(&(a.min(b), a.max(b))) {
                let (ra, rb) = (find(&mut parent, m), find(&mut parent, o));
                parent[ra] = rb;
            } else {
                by_edge.insert((a.min(b), a.max(b)), m);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut index: HashMap<usize, usize> = HashMap::new();
    for (m, &k) in members.iter().enumerate() {
        let r = find(&mut parent, m);
        let g = *index.entry(r).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(k);
    }
    groups
}

/// The edges of a patch used by one of its faces (its rim).
fn rim(space: &TetFlowSpace, faces: &[usize]) -> Vec<(usize, usize)> {
    let mut count: HashMap<(usize, usize), usize> = HashMap::new();
    for &k in faces {
        let v = &space.faces[k].nodes;
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut r: Vec<_> = count
        .into_iter()
        .filter(|x| x.1 == 1)
        .map(|x| x.0)
        .collect();
    r.sort_unstable();
    r
}

/// The rectangle a planar patch fills, if it is one (module docs).
fn rectangle(space: &TetFlowSpace, faces: &[usize]) -> Option<Shape> {
    let x = |v: usize| space.space.mesh.vertices[v];
    let mut nrm = [0.0; 3];
    let mut area = 0.0;
    for &k in faces {
        let f = &space.faces[k];
        area += f.area;
        for d in 0..3 {
            nrm[d] += f.area * f.normal_in[d];
        }
    }
    let nrm = unit(nrm);
    let verts: Vec<usize> = faces
        .iter()
        .flat_map(|&k| space.faces[k].nodes[..3].to_vec())
        .collect();
    let o = x(verts[0]);
    let diam = verts
        .iter()
        .map(|&v| dot(sub(x(v), o), sub(x(v), o)).sqrt())
        .fold(0.0, f64::max);
    if verts
        .iter()
        .any(|&v| dot(sub(x(v), o), nrm).abs() > 1e-9 * diam)
    {
        return None;
    }
    let (a, b) = *rim(space, faces).iter().max_by(|p, q| {
        let l = |e: &&(usize, usize)| dot(sub(x(e.1), x(e.0)), sub(x(e.1), x(e.0)));
        l(p).total_cmp(&l(q))
    })?;
    let e1 = unit(sub(x(b), x(a)));
    let e2 = cross(nrm, e1);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &v in &verts {
        let d = sub(x(v), o);
        for (k, e) in [e1, e2].iter().enumerate() {
            lo[k] = lo[k].min(dot(d, *e));
            hi[k] = hi[k].max(dot(d, *e));
        }
    }
    let len = [hi[0] - lo[0], hi[1] - lo[1]];
    if (len[0] * len[1] - area).abs() > 1e-9 * area {
        return None;
    }
    let origin = [0, 1, 2].map(|d| o[d] + lo[0] * e1[d] + lo[1] * e2[d]);
    Some(Shape::Rectangle {
        origin,
        e: [e1, e2],
        len,
    })
}

/// `-Δ_Γ φ = 1` on the patch, `φ = 0` on its rim, P2, scaled to peak 1.
fn surface_poisson(space: &TetFlowSpace, faces: &[usize], name: &str) -> Result<Shape> {
    let mut fixed: HashMap<usize, ()> = HashMap::new();
    for (a, b) in rim(space, faces) {
        fixed.insert(a, ());
        fixed.insert(b, ());
        fixed.insert(space.space.edge_node(a, b).expect("a face edge"), ());
    }
    let mut index: HashMap<usize, usize> = HashMap::new();
    for &k in faces {
        for n in space.faces[k].nodes {
            if !fixed.contains_key(&n) {
                let next = index.len();
                index.entry(n).or_insert(next);
            }
        }
    }
    if index.is_empty() {
        return Err(Error::Input(format!(
            "{name} patch of {} faces has no P2 node inside it (all on its rim): refine the mesh there",
            faces.len()
        )));
    }
    let rule = radon7();
    let mut t = crate::assembly::Triplets::with_capacity(36 * faces.len());
    let mut rhs = vec![0.0; index.len()];
    for &k in faces {
        let f = &space.faces[k];
        // the face in its own plane
        let e1 = unit(sub(f.points[1], f.points[0]));
        let e2 = cross(unit(crate::tet_domain::normal(f.points)), e1);
        let q = f
            .points
            .map(|p| [dot(sub(p, f.points[0]), e1), dot(sub(p, f.points[0]), e2)]);
        let geo = crate::elements::Geometry::new(q);
        for (l, w) in rule.points.iter().zip(&rule.weights) {
            let (phi, g) = (
                crate::elements::p2_values(*l),
                crate::elements::p2_grads(*l, &geo.grad_lambda),
            );
            for i in 0..6 {
                let Some(&r) = index.get(&f.nodes[i]) else {
                    continue;
                };
                rhs[r] += w * geo.area * phi[i];
                for j in 0..6 {
                    if let Some(&c) = index.get(&f.nodes[j]) {
                        t.push(r, c, w * geo.area * (g[i][0] * g[j][0] + g[i][1] * g[j][1]));
                    }
                }
            }
        }
    }
    let n = index.len();
    let x = crate::steady::lu_solve(
        &format!("{name} profile (surface Poisson)"),
        &t.csc(n, n),
        &rhs,
    )?;
    let peak = x.iter().copied().fold(0.0, f64::max);
    let mut v: HashMap<usize, f64> = index
        .into_iter()
        .map(|(node, r)| (node, x[r] / peak))
        .collect();
    for n in fixed.into_keys() {
        v.insert(n, 0.0);
    }
    Ok(Shape::Surface(v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Boundary, Tag};
    use crate::tet_domain::TetDomain;

    /// A box whose x = 0 face is the inflow (a rectangle) and whose z = 0
    /// face is a control patch cut to an L (not a rectangle).
    fn box_domain() -> TetDomain {
        let mesh = crate::tet_space::TetMesh::cuboid([3, 4, 2], [1.0, 0.8, 0.6]);
        let mut faces = Vec::new();
        let mut count: HashMap<[usize; 3], usize> = HashMap::new();
        for t in &mesh.tets {
            for skip in 0..4 {
                let mut f: Vec<usize> = (0..4).filter(|&k| k != skip).map(|k| t[k]).collect();
                f.sort_unstable();
                *count.entry([f[0], f[1], f[2]]).or_default() += 1;
            }
        }
        for (f, c) in count {
            if c != 1 {
                continue;
            }
            let p = f.map(|v| mesh.vertices[v]);
            let m = [0, 1, 2].map(|d| (p[0][d] + p[1][d] + p[2][d]) / 3.0);
            let tag = if m[0] < 1e-12 {
                Tag::plain(Boundary::Inflow)
            } else if m[2] < 1e-12 && !(m[0] > 0.67 && m[1] > 0.4) {
                Tag {
                    kind: Boundary::Wall,
                    control: Some(1),
                }
            } else {
                Tag::plain(Boundary::Wall)
            };
            faces.push((f, tag));
        }
        faces.sort_unstable_by_key(|f| f.0);
        TetDomain { mesh, faces }
    }

    #[test]
    fn a_rectangle_gets_the_product_parabola_and_other_patches_a_positive_bump() {
        let s = TetFlowSpace::new(box_domain()).unwrap();
        let inflow = Profile3::new(&s, |t| t.kind == Boundary::Inflow, 2.0, "inflow").unwrap();
        assert_eq!((inflow.patches(), inflow.rectangles), (1, 1));
        let u = inflow.nodal(&s);
        let mut worst: f64 = 0.0;
        for (n, x) in s.space.nodes.iter().enumerate() {
            if x[0] == 0.0 {
                let (sy, sz) = (x[1] / 0.8, x[2] / 0.6);
                let want = 2.0 * 16.0 * sy * sz * (1.0 - sy) * (1.0 - sz);
                // along +x, the inward normal of the face x = 0
                worst = worst.max((u[3 * n] - want).abs());
                assert_eq!((u[3 * n + 1], u[3 * n + 2]), (0.0, 0.0));
            }
        }
        assert!(worst < 1e-14, "{worst}");
        // the L-shaped control patch: surface Poisson, peak 1, zero on its rim, along +z
        let ctl = Profile3::new(&s, |t| t.control == Some(1), 1.0, "control1").unwrap();
        assert_eq!((ctl.patches(), ctl.rectangles), (1, 0));
        let g = ctl.nodal(&s);
        let zs: Vec<f64> = (0..s.nnodes()).map(|n| g[3 * n + 2]).collect();
        let peak = zs.iter().copied().fold(0.0, f64::max);
        assert!((peak - 1.0).abs() < 1e-12);
        assert!(zs.iter().all(|&v| v >= -1e-12));
        for (n, x) in s.space.nodes.iter().enumerate() {
            if x[2] == 0.0 && (x[0] == 0.0 || x[1] == 0.0) {
                assert!(zs[n].abs() < 1e-14, "rim node {n}");
            }
        }
    }
}
