//! Vertex numbering that keeps matrix bandwidth (and the fill of banded and
//! envelope factorizations) low: reverse Cuthill-McKee on the vertex graph.
//!
//! Newest-vertex bisection appends midpoints in the order they are created, so a
//! refined mesh's numbering jumps between levels and its matrices have a
//! bandwidth of the order of the number of vertices. [`renumber`] fixes that;
//! triangles are then sorted by their lowest vertex so that edges (numbered in
//! order of first appearance by [`crate::mesh::Mesh::topology`]) follow too.

use crate::mesh::Mesh;

/// Adjacency (CSR) of the vertex graph.
fn graph(mesh: &Mesh) -> (Vec<usize>, Vec<usize>) {
    let n = mesh.vertices.len();
    let mut pairs: Vec<(usize, usize)> = Vec::with_capacity(mesh.triangles.len() * 6);
    for t in &mesh.triangles {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            pairs.push((a, b));
            pairs.push((b, a));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut ptr = vec![0usize; n + 1];
    for &(a, _) in &pairs {
        ptr[a + 1] += 1;
    }
    for i in 0..n {
        ptr[i + 1] += ptr[i];
    }
    (ptr, pairs.into_iter().map(|(_, b)| b).collect())
}

/// Bandwidth max |i - j| over the edges of the vertex graph (the bandwidth of
/// the P1 stiffness matrix).
pub fn bandwidth(mesh: &Mesh) -> usize {
    mesh.triangles
        .iter()
        .flat_map(|t| (0..3).map(move |i| t[i].abs_diff(t[(i + 1) % 3])))
        .max()
        .unwrap_or(0)
}

/// Reverse Cuthill-McKee permutation: `perm[new] = old`.
pub fn rcm(mesh: &Mesh) -> Vec<usize> {
    let n = mesh.vertices.len();
    let (ptr, adj) = graph(mesh);
    let deg = |v: usize| ptr[v + 1] - ptr[v];
    let mut visited = vec![false; n];
    let mut order = Vec::with_capacity(n);
    // components in order of their lowest-degree vertex
    let mut starts: Vec<usize> = (0..n).collect();
    starts.sort_by_key(|&v| (deg(v), v));
    let bfs = |s: usize, visited: &mut Vec<bool>, out: &mut Vec<usize>| {
        let begin = out.len();
        visited[s] = true;
        out.push(s);
        let mut head = begin;
        let mut nb: Vec<usize> = Vec::new();
        while head < out.len() {
            let v = out[head];
            head += 1;
            nb.clear();
            nb.extend(
                adj[ptr[v]..ptr[v + 1]]
                    .iter()
                    .copied()
                    .filter(|&w| !visited[w]),
            );
            nb.sort_by_key(|&w| (deg(w), w));
            for &w in &nb {
                visited[w] = true;
                out.push(w);
            }
        }
    };
    for &s0 in &starts {
        if visited[s0] {
            continue;
        }
        // pseudo-peripheral start: the last vertex of a BFS from s0
        let mut tmp = Vec::new();
        let mut seen = visited.clone();
        bfs(s0, &mut seen, &mut tmp);
        let far = *tmp.last().unwrap();
        bfs(far, &mut visited, &mut order);
    }
    order.reverse();
    order
}

/// Renumber the vertices by `perm` (`perm[new] = old`), then sort the
/// triangles by their lowest vertex and the boundary edges by their first.
pub fn apply(mesh: &mut Mesh, perm: &[usize]) {
    let mut inv = vec![0usize; perm.len()];
    for (new, &old) in perm.iter().enumerate() {
        inv[old] = new;
    }
    mesh.vertices = perm.iter().map(|&o| mesh.vertices[o]).collect();
    let mut tris: Vec<([usize; 3], u32)> = mesh
        .triangles
        .iter()
        .zip(&mesh.generation)
        .map(|(t, &g)| ([inv[t[0]], inv[t[1]], inv[t[2]]], g))
        .collect();
    tris.sort_by_key(|(t, _)| {
        let mut s = *t;
        s.sort_unstable();
        s
    });
    mesh.triangles = tris.iter().map(|(t, _)| *t).collect();
    mesh.generation = tris.iter().map(|(_, g)| *g).collect();
    for (e, _) in mesh.boundary.iter_mut() {
        *e = [inv[e[0]], inv[e[1]]];
    }
    mesh.boundary
        .sort_by_key(|(e, t)| (e[0].min(e[1]), e[0].max(e[1]), *t));
}

/// Reverse Cuthill-McKee renumbering in place.
pub fn renumber(mesh: &mut Mesh) {
    let p = rcm(mesh);
    apply(mesh, &p);
}
