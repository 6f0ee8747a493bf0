//! Tetrahedra: the first layer of the 3-D assembly (issue "Three
//! dimensions"). Quadrature in barycentric coordinates, the affine map of a
//! tetrahedron, and the P2 (10-node) Lagrange element of Taylor-Hood P2-P1
//! (the P1 basis of pressure and concentration is the barycentric
//! coordinates themselves, with [`TetGeometry::grad`]), with the same conventions as
//! the 2-D [`crate::elements`] and [`crate::quadrature`]: weights summing to 1
//! (multiply by the volume), barycentric points `[l0, l1, l2, l3]`.
//!
//! P2 node order: the four vertices, then the midpoints of the edges
//! [`EDGES`] `(0,1), (1,2), (0,2), (0,3), (1,3), (2,3)` (Gmsh's 10-node
//! tetrahedron and VTK's quadratic tetrahedron use the same order).

/// A rule on the tetrahedron: barycentric points and weights (summing to 1).
#[derive(Clone, Debug)]
pub struct TetRule {
    pub points: Vec<[f64; 4]>,
    pub weights: Vec<f64>,
}

/// The edges of a tetrahedron as vertex pairs, in the order of the P2
/// midpoint nodes 4..10.
pub const EDGES: [(usize, usize); 6] = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)];

/// A 14-point rule exact for polynomials of degree 5 with positive weights
/// (Walkington, "Quadrature on simplices of arbitrary dimension", 2000; also
/// Keast 1986): the degree of the trilinear convection terms of P2
/// velocities against P2 test functions, so every matrix of the assembly is
/// integrated exactly on straight tetrahedra.
pub fn tet14() -> TetRule {
    let mut points = Vec::new();
    let mut weights = Vec::new();
    // the six points (a, a, b, b), b = 1/2 - a, on the lines through edge midpoints
    let a = 0.045_503_704_125_649_6;
    let b = 0.5 - a;
    for (i, j) in EDGES {
        let mut p = [b; 4];
        p[i] = a;
        p[j] = a;
        points.push(p);
        weights.push(6.0 * 0.007_091_003_462_846_911);
    }
    // two orbits of four points (c, d, d, d)
    for (d, w) in [
        (0.092_735_250_310_891_2, 0.012_248_840_519_393_66),
        (0.310_885_919_263_300_6, 0.018_781_320_953_002_64),
    ] {
        let c = 1.0 - 3.0 * d;
        for k in 0..4 {
            let mut p = [d; 4];
            p[k] = c;
            points.push(p);
            weights.push(6.0 * w);
        }
    }
    TetRule { points, weights }
}

/// The affine map of a tetrahedron with vertices `p`: volume, and the
/// gradients of the four barycentric coordinates.
#[derive(Clone, Copy, Debug)]
pub struct TetGeometry {
    pub p: [[f64; 3]; 4],
    pub volume: f64,
    /// `grad l_k`, constant on the tetrahedron.
    pub grad: [[f64; 3]; 4],
}

impl TetGeometry {
    /// The geometry of the tetrahedron `p` (either orientation; the volume
    /// is positive), `None` when it is degenerate.
    pub fn new(p: [[f64; 3]; 4]) -> Option<TetGeometry> {
        let e = |k: usize| [p[k][0] - p[0][0], p[k][1] - p[0][1], p[k][2] - p[0][2]];
        let (e1, e2, e3) = (e(1), e(2), e(3));
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let det = dot(e1, cross(e2, e3));
        let scale = [e1, e2, e3]
            .iter()
            .map(|v| dot(*v, *v).sqrt())
            .fold(0.0, f64::max);
        if !(det.abs() > 1e-14 * scale.powi(3)) {
            return None;
        }
        // rows of the inverse Jacobian: grad l1, l2, l3
        let g1 = cross(e2, e3).map(|x| x / det);
        let g2 = cross(e3, e1).map(|x| x / det);
        let g3 = cross(e1, e2).map(|x| x / det);
        let g0 = [0, 1, 2].map(|d| -(g1[d] + g2[d] + g3[d]));
        Some(TetGeometry {
            p,
            volume: det.abs() / 6.0,
            grad: [g0, g1, g2, g3],
        })
    }

    /// The point of barycentric coordinates `l`.
    pub fn point(&self, l: [f64; 4]) -> [f64; 3] {
        let mut x = [0.0; 3];
        for (k, lk) in l.iter().enumerate() {
            for d in 0..3 {
                x[d] += lk * self.p[k][d];
            }
        }
        x
    }
}

/// The ten P2 basis functions at `l` (vertices `l_k (2 l_k - 1)`, edge
/// midpoints `4 l_i l_j`).
pub fn p2_values(l: [f64; 4]) -> [f64; 10] {
    let mut v = [0.0; 10];
    for k in 0..4 {
        v[k] = l[k] * (2.0 * l[k] - 1.0);
    }
    for (e, (i, j)) in EDGES.iter().enumerate() {
        v[4 + e] = 4.0 * l[*i] * l[*j];
    }
    v
}

/// Their gradients at `l` on the tetrahedron with barycentric gradients `g`.
pub fn p2_grads(l: [f64; 4], g: &[[f64; 3]; 4]) -> [[f64; 3]; 10] {
    let mut out = [[0.0; 3]; 10];
    for k in 0..4 {
        for d in 0..3 {
            out[k][d] = (4.0 * l[k] - 1.0) * g[k][d];
        }
    }
    for (e, (i, j)) in EDGES.iter().enumerate() {
        for d in 0..3 {
            out[4 + e][d] = 4.0 * (l[*i] * g[*j][d] + l[*j] * g[*i][d]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fact(n: u32) -> f64 {
        (1..=n).map(f64::from).product()
    }

    /// `∫ l0^a l1^b l2^c l3^d` over the reference tetrahedron divided by
    /// its volume: `3! a! b! c! d! / (a + b + c + d + 3)!`.
    fn exact(e: [u32; 4]) -> f64 {
        6.0 * e.iter().map(|&k| fact(k)).product::<f64>() / fact(e.iter().sum::<u32>() + 3)
    }

    #[test]
    fn the_14_point_rule_is_exact_to_degree_5_and_not_6() {
        let r = tet14();
        assert!(r.weights.iter().all(|&w| w > 0.0));
        let integrate = |e: [u32; 4]| -> f64 {
            r.points
                .iter()
                .zip(&r.weights)
                .map(|(p, w)| w * (0..4).map(|k| p[k].powi(e[k] as i32)).product::<f64>())
                .sum()
        };
        for total in 0..=5u32 {
            for a in 0..=total {
                for b in 0..=total - a {
                    for c in 0..=total - a - b {
                        let e = [a, b, c, total - a - b - c];
                        let (q, x) = (integrate(e), exact(e));
                        assert!((q - x).abs() <= 1e-14 * x.max(1e-3), "{e:?}: {q} vs {x}");
                    }
                }
            }
        }
        // degree 6 is beyond it (so the test above can fail)
        let e = [6, 0, 0, 0];
        assert!((integrate(e) - exact(e)).abs() > 1e-6 * exact(e));
    }

    #[test]
    fn p2_is_nodal_sums_to_one_and_its_gradients_are_the_derivatives() {
        let nodes: Vec<[f64; 4]> = (0..4)
            .map(|k| {
                let mut l = [0.0; 4];
                l[k] = 1.0;
                l
            })
            .chain(EDGES.iter().map(|&(i, j)| {
                let mut l = [0.0; 4];
                l[i] = 0.5;
                l[j] = 0.5;
                l
            }))
            .collect();
        for (n, l) in nodes.iter().enumerate() {
            let v = p2_values(*l);
            for (m, vm) in v.iter().enumerate() {
                let want = if m == n { 1.0 } else { 0.0 };
                assert!((vm - want).abs() < 1e-15, "node {n}, function {m}: {vm}");
            }
        }
        let geo = TetGeometry::new([
            [0.1, 0.0, 0.2],
            [1.3, 0.2, 0.1],
            [0.2, 0.9, 0.0],
            [0.3, 0.4, 1.1],
        ])
        .unwrap();
        let l = [0.1, 0.2, 0.3, 0.4];
        assert!((p2_values(l).iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // central differences in x along each axis (barycentrics of x + h e_d)
        let x = geo.point(l);
        let bary = |y: [f64; 3]| -> [f64; 4] {
            let mut b = [0.0; 4];
            for k in 0..4 {
                b[k] = (0..3)
                    .map(|d| geo.grad[k][d] * (y[d] - geo.p[(k + 1) % 4][d]))
                    .sum::<f64>();
            }
            b
        };
        // l_k(y) = grad l_k . (y - p_j) for any vertex j != k
        let lx = bary(x);
        for k in 0..4 {
            assert!((lx[k] - l[k]).abs() < 1e-12, "{lx:?}");
        }
        let g = p2_grads(l, &geo.grad);
        let h = 1e-6;
        for d in 0..3 {
            let (mut xp, mut xm) = (x, x);
            xp[d] += h;
            xm[d] -= h;
            let (vp, vm) = (p2_values(bary(xp)), p2_values(bary(xm)));
            for m in 0..10 {
                let fd = (vp[m] - vm[m]) / (2.0 * h);
                assert!(
                    (fd - g[m][d]).abs() < 1e-7,
                    "function {m}, d {d}: {fd} vs {}",
                    g[m][d]
                );
            }
        }
    }

    #[test]
    fn volume_and_barycentric_gradients_of_an_affine_tetrahedron() {
        // the reference tetrahedron scaled by 2 and shifted: volume 8/6
        let geo = TetGeometry::new([
            [1.0, 1.0, 1.0],
            [3.0, 1.0, 1.0],
            [1.0, 3.0, 1.0],
            [1.0, 1.0, 3.0],
        ])
        .unwrap();
        assert!((geo.volume - 8.0 / 6.0).abs() < 1e-15);
        assert_eq!(geo.grad[1], [0.5, 0.0, 0.0]);
        assert_eq!(geo.grad[0], [-0.5, -0.5, -0.5]);
        // the mass of P2 integrates exactly: Σ_ij ∫ φ_i φ_j = volume
        let r = tet14();
        let total: f64 = r
            .points
            .iter()
            .zip(&r.weights)
            .map(|(l, w)| {
                let v = p2_values(*l);
                w * v.iter().sum::<f64>().powi(2)
            })
            .sum::<f64>()
            * geo.volume;
        assert!((total - geo.volume).abs() < 1e-14);
        // a flat tetrahedron is refused
        assert!(
            TetGeometry::new([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
                .is_none()
        );
    }
}
