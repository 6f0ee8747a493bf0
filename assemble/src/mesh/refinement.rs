//! Newest-vertex bisection (Bänsch 1991, "Local mesh refinement in 2 and 3
//! dimensions"; in the edge-marking form of Chen's iFEM).
//!
//! A triangle `[a, b, c]` is bisected through the midpoint `m` of its
//! refinement edge `(b, c)` into `[m, a, b]` and `[m, c, a]`: the new vertex is
//! the children's newest vertex, their refinement edges are the parent's other
//! two edges. One refinement round
//!
//! 1. marks the refinement edge of every marked triangle,
//! 2. closes the marking: a triangle with any marked edge gets its refinement
//!    edge marked (this terminates, every triangle has one refinement edge),
//! 3. bisects every triangle with a marked refinement edge, then those of its
//!    children whose refinement edge is marked (at most three triangles come
//!    out of one).
//!
//! Every marked edge is split in all triangles that contain it, so the mesh
//! stays conforming; every marked triangle is bisected at least once. All
//! triangles ever produced are nodes of the bisection trees of the coarse
//! triangles, hence shape regular (see [`Mesh::bisection_angle_bound`]).

use crate::mesh::{key, EdgeMap, Mesh, Tag};

/// What to refine, and how often (number of bisections of each element).
#[derive(Clone, Debug, PartialEq)]
pub enum Rule {
    /// Every triangle reaches generation `k`.
    Everywhere(u32),
    /// Triangles whose centroid lies in the box reach generation `k`.
    Region {
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
        k: u32,
    },
    /// Triangles with a vertex on a boundary edge of this kind reach generation `k`.
    Touching(crate::mesh::Boundary, u32),
    /// Triangles whose centroid lies within `width` of a boundary edge of
    /// this kind reach generation `k`.
    Band {
        kind: crate::mesh::Boundary,
        width: f64,
        k: u32,
    },
}

/// Distances to a set of segments, bucketed on a uniform grid of cell size
/// `width` so that a query looks at the 3 x 3 cells around the point only.
struct SegmentGrid {
    width: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
    segs: Vec<([f64; 2], [f64; 2])>,
}

impl SegmentGrid {
    fn new(segs: Vec<([f64; 2], [f64; 2])>, width: f64) -> Self {
        let mut cells: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        let cell = |x: f64| (x / width).floor() as i64;
        for (s, (a, b)) in segs.iter().enumerate() {
            let (x0, x1) = (cell(a[0].min(b[0])), cell(a[0].max(b[0])));
            let (y0, y1) = (cell(a[1].min(b[1])), cell(a[1].max(b[1])));
            for i in x0..=x1 {
                for j in y0..=y1 {
                    cells.entry((i, j)).or_default().push(s);
                }
            }
        }
        SegmentGrid { width, cells, segs }
    }
    fn within(&self, p: [f64; 2]) -> bool {
        let (ci, cj) = (
            (p[0] / self.width).floor() as i64,
            (p[1] / self.width).floor() as i64,
        );
        for i in ci - 1..=ci + 1 {
            for j in cj - 1..=cj + 1 {
                for &s in self.cells.get(&(i, j)).map(|v| v.as_slice()).unwrap_or(&[]) {
                    let (a, b) = self.segs[s];
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy))
                        .clamp(0.0, 1.0);
                    let (qx, qy) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
                    if qx * qx + qy * qy <= self.width * self.width {
                        return true;
                    }
                }
            }
        }
        false
    }
}

impl Rule {
    fn target(&self, m: &Mesh, touch: &mut Option<Vec<bool>>, t: usize) -> u32 {
        if let Rule::Band { kind, width, k } = *self {
            let on = touch.get_or_insert_with(|| {
                let segs = m
                    .boundary
                    .iter()
                    .filter(|(_, tag)| tag.kind == kind)
                    .map(|([a, b], _)| (m.vertices[*a], m.vertices[*b]))
                    .collect();
                let g = SegmentGrid::new(segs, width);
                (0..m.triangles.len())
                    .map(|t| g.within(m.centroid(t)))
                    .collect()
            });
            return if on[t] { k } else { 0 };
        }
        match *self {
            Rule::Everywhere(k) => k,
            Rule::Region { x0, y0, x1, y1, k } => {
                let c = m.centroid(t);
                if c[0] > x0 && c[0] < x1 && c[1] > y0 && c[1] < y1 {
                    k
                } else {
                    0
                }
            }
            Rule::Band { .. } => unreachable!(),
            Rule::Touching(b, k) => {
                let on = touch.get_or_insert_with(|| m.touching(|tag| tag.kind == b));
                if on[t] {
                    k
                } else {
                    0
                }
            }
        }
    }
}

/// Refine until every triangle has reached the generation the rules ask for.
/// Returns the number of refinement rounds.
pub fn refine_by_rules(mesh: &mut Mesh, rules: &[Rule]) -> usize {
    refine_by_rules_with(mesh, rules, &mut |_| {})
}

/// [`refine_by_rules`] with `after` called on the mesh after every round (to
/// move new boundary vertices onto a curved boundary).
pub fn refine_by_rules_with(
    mesh: &mut Mesh,
    rules: &[Rule],
    after: &mut dyn FnMut(&mut Mesh),
) -> usize {
    let mut rounds = 0;
    loop {
        let mut touch: Vec<Option<Vec<bool>>> = vec![None; rules.len()];
        let marked: Vec<bool> = (0..mesh.triangles.len())
            .map(|t| {
                let target = rules
                    .iter()
                    .zip(touch.iter_mut())
                    .map(|(r, tc)| r.target(mesh, tc, t))
                    .max()
                    .unwrap_or(0);
                mesh.generation[t] < target
            })
            .collect();
        if !marked.iter().any(|&m| m) {
            return rounds;
        }
        refine(mesh, &marked);
        after(mesh);
        rounds += 1;
    }
}

/// `n` rounds with every triangle marked: each triangle is bisected at least
/// `n` times (exactly `n` when the labelling is compatible, as on our coarse
/// meshes).
pub fn refine_uniform(mesh: &mut Mesh, n: u32) {
    for _ in 0..n {
        let all = vec![true; mesh.triangles.len()];
        refine(mesh, &all);
    }
}

/// Bisect every marked triangle at least once (one round, see the module
/// documentation). `marked.len()` must equal the number of triangles.
pub fn refine(mesh: &mut Mesh, marked: &[bool]) {
    assert_eq!(marked.len(), mesh.triangles.len());
    let nt = mesh.triangles.len();
    // edges: id per undirected edge, and the (up to two) triangles on it
    let mut index: EdgeMap<usize> = EdgeMap::default();
    index.reserve(2 * nt);
    let mut edge_tris: Vec<[usize; 2]> = Vec::with_capacity(2 * nt);
    let mut tri_edge = vec![[0usize; 3]; nt]; // tri_edge[t][i]: edge opposite local vertex i
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = (tri[(i + 1) % 3], tri[(i + 2) % 3]);
            let e = *index.entry(key(a, b)).or_insert_with(|| {
                edge_tris.push([usize::MAX; 2]);
                edge_tris.len() - 1
            });
            let slot = &mut edge_tris[e];
            if slot[0] == usize::MAX {
                slot[0] = t;
            } else {
                slot[1] = t;
            }
            tri_edge[t][i] = e;
        }
    }
    // 1. + 2. mark refinement edges and close
    let mut edge_mark = vec![false; edge_tris.len()];
    let mut work: Vec<usize> = Vec::new();
    for t in 0..nt {
        if marked[t] {
            let e = tri_edge[t][0];
            if !edge_mark[e] {
                edge_mark[e] = true;
                work.push(e);
            }
        }
    }
    while let Some(e) = work.pop() {
        for &t in &edge_tris[e] {
            if t == usize::MAX {
                continue;
            }
            let r = tri_edge[t][0];
            if !edge_mark[r] {
                edge_mark[r] = true;
                work.push(r);
            }
        }
    }
    // midpoints, numbered in the order of first appearance (deterministic)
    let mut mid = vec![usize::MAX; edge_tris.len()];
    for t in 0..nt {
        for i in 0..3 {
            let e = tri_edge[t][i];
            if edge_mark[e] && mid[e] == usize::MAX {
                let tri = mesh.triangles[t];
                let (p, q) = (
                    mesh.vertices[tri[(i + 1) % 3]],
                    mesh.vertices[tri[(i + 2) % 3]],
                );
                mid[e] = mesh.vertices.len();
                mesh.vertices
                    .push([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
            }
        }
    }
    let midpoint = |a: usize, b: usize| -> Option<usize> {
        index
            .get(&key(a, b))
            .and_then(|&e| edge_mark[e].then_some(mid[e]))
    };
    // 3. bisect
    let mut triangles = Vec::with_capacity(nt + 2 * work.capacity().max(nt / 2));
    let mut generation = Vec::with_capacity(triangles.capacity());
    for t in 0..nt {
        bisect(
            mesh.triangles[t],
            mesh.generation[t],
            &midpoint,
            &mut triangles,
            &mut generation,
        );
    }
    // boundary edges: split marked ones, keeping the orientation
    let mut boundary: Vec<([usize; 2], Tag)> = Vec::with_capacity(mesh.boundary.len());
    for &([a, b], tag) in &mesh.boundary {
        match midpoint(a, b) {
            Some(m) => {
                boundary.push(([a, m], tag));
                boundary.push(([m, b], tag));
            }
            None => boundary.push(([a, b], tag)),
        }
    }
    mesh.triangles = triangles;
    mesh.generation = generation;
    mesh.boundary = boundary;
}

fn bisect(
    tri: [usize; 3],
    gen: u32,
    midpoint: &dyn Fn(usize, usize) -> Option<usize>,
    out: &mut Vec<[usize; 3]>,
    out_gen: &mut Vec<u32>,
) {
    let [a, b, c] = tri;
    match midpoint(b, c) {
        None => {
            out.push(tri);
            out_gen.push(gen);
        }
        Some(m) => {
            // the children's refinement edges (a, b) and (c, a) are edges of the
            // parent, so the lookup sees their marks; edges through m are new
            bisect([m, a, b], gen + 1, midpoint, out, out_gen);
            bisect([m, c, a], gen + 1, midpoint, out, out_gen);
        }
    }
}
