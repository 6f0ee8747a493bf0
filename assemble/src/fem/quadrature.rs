//! Quadrature on triangles, in barycentric coordinates with weights summing
//! to 1 (multiply by the area).
//!
//! * [`radon7`]: Radon's 7-point rule, exact for polynomials of degree 5 — the
//!   degree of the trilinear convection terms of P2 velocities against P2 test
//!   functions, so every matrix and residual of the assembly is integrated
//!   exactly on straight triangles.
//! * [`collapsed`]: conical product (Duffy-collapsed Gauss-Legendre) rules of
//!   any degree, used for error norms of manufactured solutions.

/// A rule: barycentric points and weights (summing to 1).
#[derive(Clone, Debug)]
pub struct Rule {
    pub points: Vec<[f64; 3]>,
    pub weights: Vec<f64>,
}

/// Radon's degree-5 rule with 7 points.
pub fn radon7() -> Rule {
    let s = 15f64.sqrt();
    let (a1, b1) = ((6.0 - s) / 21.0, (9.0 + 2.0 * s) / 21.0);
    let (a2, b2) = ((6.0 + s) / 21.0, (9.0 - 2.0 * s) / 21.0);
    let (w1, w2) = ((155.0 - s) / 1200.0, (155.0 + s) / 1200.0);
    let mut points = vec![[1.0 / 3.0; 3]];
    let mut weights = vec![9.0 / 40.0];
    for (a, b, w) in [(a1, b1, w1), (a2, b2, w2)] {
        for p in [[b, a, a], [a, b, a], [a, a, b]] {
            points.push(p);
            weights.push(w);
        }
    }
    Rule { points, weights }
}

/// Gauss-Legendre nodes and weights on [0, 1] (weights sum to 1).
pub fn gauss_legendre01(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut pp = 1.0;
        for _ in 0..100 {
            let (mut p1, mut p2) = (1.0, 0.0);
            for j in 1..=n {
                let p3 = p2;
                p2 = p1;
                p1 = ((2 * j - 1) as f64 * z * p2 - (j - 1) as f64 * p3) / j as f64;
            }
            pp = n as f64 * (z * p1 - p2) / (z * z - 1.0);
            let z1 = z;
            z = z1 - p1 / pp;
            if (z - z1).abs() < 1e-15 {
                break;
            }
        }
        let wi = 2.0 / ((1.0 - z * z) * pp * pp);
        x[i] = 0.5 * (1.0 - z);
        x[n - 1 - i] = 0.5 * (1.0 + z);
        w[i] = 0.5 * wi;
        w[n - 1 - i] = 0.5 * wi;
    }
    (x, w)
}

/// A conical product rule exact for polynomials of total degree `degree`.
pub fn collapsed(degree: usize) -> Rule {
    // x = s, y = (1 - s) t, Jacobian (1 - s): degree + 1 in s, degree in t
    let n = (degree + 2).div_ceil(2);
    let (x, w) = gauss_legendre01(n);
    let mut points = Vec::with_capacity(n * n);
    let mut weights = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let s = x[i];
            let t = x[j];
            let (px, py) = (s, (1.0 - s) * t);
            points.push([1.0 - px - py, px, py]);
            weights.push(2.0 * w[i] * w[j] * (1.0 - s));
        }
    }
    Rule { points, weights }
}

/// Gauss-Legendre on an edge: parameters in [0, 1] and weights summing to 1.
pub fn edge_rule(n: usize) -> (Vec<f64>, Vec<f64>) {
    gauss_legendre01(n)
}
