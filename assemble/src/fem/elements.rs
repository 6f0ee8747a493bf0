//! P1 and P2 Lagrange elements on straight triangles, in barycentric
//! coordinates.
//!
//! Local numbering of P2: vertices 0, 1, 2, then the edge nodes 3 + k for the
//! edge opposite vertex k (so node 3 + k is `Topology::tri_edges[t][k]`):
//!
//! * φ_i = λ_i (2 λ_i - 1) for i < 3,
//! * φ_{3+k} = 4 λ_a λ_b with (a, b) = (k + 1, k + 2) mod 3.

use crate::quadrature::Rule;

/// Geometry of one triangle: area and the (constant) gradients of the
/// barycentric coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Geometry {
    pub area: f64,
    pub grad_lambda: [[f64; 2]; 3],
    pub vertices: [[f64; 2]; 3],
}

impl Geometry {
    pub fn new(p: [[f64; 2]; 3]) -> Geometry {
        let det =
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        let g = |i: usize| {
            let (b, c) = (p[(i + 1) % 3], p[(i + 2) % 3]);
            [(b[1] - c[1]) / det, (c[0] - b[0]) / det]
        };
        Geometry {
            area: 0.5 * det,
            grad_lambda: [g(0), g(1), g(2)],
            vertices: p,
        }
    }
    /// Cartesian point of barycentric coordinates `l`.
    pub fn point(&self, l: [f64; 3]) -> [f64; 2] {
        let p = &self.vertices;
        [
            l[0] * p[0][0] + l[1] * p[1][0] + l[2] * p[2][0],
            l[0] * p[0][1] + l[1] * p[1][1] + l[2] * p[2][1],
        ]
    }
}

/// P2 values at barycentric coordinates.
pub fn p2_values(l: [f64; 3]) -> [f64; 6] {
    [
        l[0] * (2.0 * l[0] - 1.0),
        l[1] * (2.0 * l[1] - 1.0),
        l[2] * (2.0 * l[2] - 1.0),
        4.0 * l[1] * l[2],
        4.0 * l[2] * l[0],
        4.0 * l[0] * l[1],
    ]
}

/// P2 gradients at barycentric coordinates on a triangle.
pub fn p2_grads(l: [f64; 3], g: &[[f64; 2]; 3]) -> [[f64; 2]; 6] {
    let mut d = [[0.0; 2]; 6];
    for i in 0..3 {
        let c = 4.0 * l[i] - 1.0;
        d[i] = [c * g[i][0], c * g[i][1]];
    }
    for k in 0..3 {
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        d[3 + k] = [
            4.0 * (l[a] * g[b][0] + l[b] * g[a][0]),
            4.0 * (l[a] * g[b][1] + l[b] * g[a][1]),
        ];
    }
    d
}

/// Everything the assembly needs at one quadrature point of one triangle.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    /// Quadrature weight times area.
    pub w: f64,
    pub x: [f64; 2],
    /// P2 values and gradients.
    pub n: [f64; 6],
    pub dn: [[f64; 2]; 6],
    /// P1 values (= barycentric coordinates) and gradients.
    pub l: [f64; 3],
    pub dl: [[f64; 2]; 3],
}

/// The quadrature points of a rule on a triangle.
pub fn points<'r>(geo: &Geometry, rule: &'r Rule) -> impl Iterator<Item = Point> + 'r {
    let geo = *geo;
    rule.points
        .iter()
        .zip(&rule.weights)
        .map(move |(&l, &w)| Point {
            w: w * geo.area,
            x: geo.point(l),
            n: p2_values(l),
            dn: p2_grads(l, &geo.grad_lambda),
            l,
            dl: geo.grad_lambda,
        })
}

/// Value and gradient of a P2 field with local nodal values `u` at a point.
pub fn p2_eval(pt: &Point, u: &[f64; 6]) -> (f64, [f64; 2]) {
    let mut v = 0.0;
    let mut g = [0.0; 2];
    for i in 0..6 {
        v += u[i] * pt.n[i];
        g[0] += u[i] * pt.dn[i][0];
        g[1] += u[i] * pt.dn[i][1];
    }
    (v, g)
}

/// Value and gradient of a P1 field with local nodal values `c`.
pub fn p1_eval(pt: &Point, c: &[f64; 3]) -> (f64, [f64; 2]) {
    let mut v = 0.0;
    let mut g = [0.0; 2];
    for i in 0..3 {
        v += c[i] * pt.l[i];
        g[0] += c[i] * pt.dl[i][0];
        g[1] += c[i] * pt.dl[i][1];
    }
    (v, g)
}

/// P2 values along an edge from local vertex `a` to `b` at parameter `t`:
/// only the nodes a, b and the edge node are non-zero (1D quadratic Lagrange).
pub fn p2_edge_values(t: f64) -> [f64; 3] {
    [
        (1.0 - t) * (1.0 - 2.0 * t),
        t * (2.0 * t - 1.0),
        4.0 * t * (1.0 - t),
    ]
}
