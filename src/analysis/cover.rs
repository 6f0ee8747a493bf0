//! Whether a union of discs covers a convex polygon, decided exactly (up to
//! rounding) from finitely many points.
//!
//! The search region of the unstable eigenvalues ([`crate::region`]) is a
//! convex polygon `P` in the closed right half plane, and every shift-invert
//! run certifies an open disc in which all eigenvalues were found. "No
//! eigenvalue with `Re λ >= 0` was missed" needs `P` inside the union of
//! the discs, not only the segment of the imaginary axis.
//!
//! The test: if a part `U` of `P` is outside every disc, the boundary of `U`
//! is made of pieces of `P`'s edges and of circle arcs, and it has a corner:
//! a vertex of `P`, a point where a circle crosses an edge, or a point where
//! two circles cross (a component bounded by a single closed arc would lie
//! outside that disc with no corner, which a bounded `P` cut off by edges
//! does not allow). Such a corner lies in no disc's interior. So `P` is
//! covered exactly when every one of these candidate points inside `P` lies
//! strictly inside some disc; a candidate that does not is an uncovered
//! point (or on the boundary of the union: the test errs on the side of
//! "not covered").

/// A disc: centre `(x, y)` and radius.
#[derive(Clone, Copy, Debug)]
pub struct Disc {
    pub centre: [f64; 2],
    pub radius: f64,
}

/// The candidate points of `poly` (a convex polygon, vertices in order)
/// that no disc holds strictly inside: empty when the discs cover `poly`.
pub fn uncovered_points(poly: &[[f64; 2]], discs: &[Disc]) -> Vec<[f64; 2]> {
    if poly.is_empty() {
        return vec![];
    }
    let scale = poly
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(0.0, f64::max)
        .max(1e-300);
    let tol = 1e-9 * scale;
    let inside_poly = |p: [f64; 2]| inside(poly, p, tol);
    let strictly_covered = |p: [f64; 2]| discs.iter().any(|d| dist(p, d.centre) < d.radius - tol);
    let mut candidates: Vec<[f64; 2]> = poly.to_vec();
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        for d in discs {
            candidates.extend(circle_segment(d, a, b));
        }
    }
    for (i, d) in discs.iter().enumerate() {
        for e in &discs[i + 1..] {
            candidates.extend(circle_circle(d, e).into_iter().filter(|p| inside_poly(*p)));
        }
    }
    candidates
        .into_iter()
        .filter(|p| !strictly_covered(*p))
        .collect()
}

/// Euclidean distance of two points of the plane.
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// `p` in the convex polygon (either orientation), up to `tol`.
fn inside(poly: &[[f64; 2]], p: [f64; 2], tol: f64) -> bool {
    if poly.len() < 3 {
        return poly.iter().any(|q| dist(*q, p) <= tol);
    }
    let cross = |a: [f64; 2], b: [f64; 2]| {
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = ex.hypot(ey).max(1e-300);
        (ex * (p[1] - a[1]) - ey * (p[0] - a[0])) / len
    };
    let signs: Vec<f64> = (0..poly.len())
        .map(|i| cross(poly[i], poly[(i + 1) % poly.len()]))
        .collect();
    signs.iter().all(|&s| s >= -tol) || signs.iter().all(|&s| s <= tol)
}

/// Where the circle of `d` crosses the segment `[a, b]`.
fn circle_segment(d: &Disc, a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let (fx, fy) = (a[0] - d.centre[0], a[1] - d.centre[1]);
    let qa = ex * ex + ey * ey;
    if qa == 0.0 {
        return vec![];
    }
    let qb = 2.0 * (fx * ex + fy * ey);
    let qc = fx * fx + fy * fy - d.radius * d.radius;
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 {
        return vec![];
    }
    let s = disc.sqrt();
    [(-qb - s) / (2.0 * qa), (-qb + s) / (2.0 * qa)]
        .into_iter()
        .filter(|t| (0.0..=1.0).contains(t))
        .map(|t| [a[0] + t * ex, a[1] + t * ey])
        .collect()
}

/// Where the circles of `d` and `e` cross.
fn circle_circle(d: &Disc, e: &Disc) -> Vec<[f64; 2]> {
    let l = dist(d.centre, e.centre);
    if l == 0.0 || l > d.radius + e.radius || l < (d.radius - e.radius).abs() {
        return vec![];
    }
    let a = (d.radius * d.radius - e.radius * e.radius + l * l) / (2.0 * l);
    let h = (d.radius * d.radius - a * a).max(0.0).sqrt();
    let (ux, uy) = (
        (e.centre[0] - d.centre[0]) / l,
        (e.centre[1] - d.centre[1]) / l,
    );
    let (mx, my) = (d.centre[0] + a * ux, d.centre[1] + a * uy);
    vec![[mx - h * uy, my + h * ux], [mx + h * uy, my - h * ux]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(x: f64, y: f64, r: f64) -> Disc {
        Disc {
            centre: [x, y],
            radius: r,
        }
    }

    const SQUARE: [[f64; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];

    #[test]
    fn one_big_disc_covers_the_square() {
        assert!(uncovered_points(&SQUARE, &[disc(0.5, 0.5, 0.75)]).is_empty());
        // the corners lie at 0.7071 from the centre: a disc of 0.7 misses them
        let u = uncovered_points(&SQUARE, &[disc(0.5, 0.5, 0.7)]);
        for c in SQUARE {
            assert!(u.contains(&c), "{u:?}");
        }
        // and the circle's crossings of the edges, where the uncovered corners begin
        assert_eq!(u.len(), 4 + 8, "{u:?}");
    }

    /// A hole between four discs that each reach every vertex but leave the
    /// centre out: no vertex is uncovered, the crossings of the circles are.
    #[test]
    fn a_hole_inside_is_found() {
        let r = 0.69; // centred at the corners, short of the centre (0.7071)
        let discs = [
            disc(0.0, 0.0, r),
            disc(1.0, 0.0, r),
            disc(1.0, 1.0, r),
            disc(0.0, 1.0, r),
        ];
        // the centre (0.5, 0.5) is at 0.7071 from every corner: uncovered
        let u = uncovered_points(&SQUARE, &discs);
        assert!(!u.is_empty());
        for p in &u {
            assert!(
                p[0] > 0.0 && p[0] < 1.0 && p[1] > 0.0 && p[1] < 1.0,
                "{p:?}"
            );
        }
        // with a fifth disc over the centre, covered
        let mut more = discs.to_vec();
        more.push(disc(0.5, 0.5, 0.3));
        assert!(uncovered_points(&SQUARE, &more).is_empty());
    }

    /// A strip of the square right of the discs along the left edge.
    #[test]
    fn a_strip_left_out_is_found() {
        let discs = [disc(0.0, 0.25, 0.6), disc(0.0, 0.75, 0.6)];
        let u = uncovered_points(&SQUARE, &discs);
        assert!(u.iter().any(|p| p[0] > 0.5), "{u:?}");
        let mut more = discs.to_vec();
        more.push(disc(1.0, 0.5, 0.8));
        assert!(uncovered_points(&SQUARE, &more).is_empty());
    }

    /// Random discs against a dense sample of the polygon: "covered" never
    /// holds where a sample point is outside every disc, and an uncovered
    /// sample point means a non-empty answer.
    #[test]
    fn agrees_with_a_dense_sample() {
        let tri = [[0.0, 0.0], [2.0, 0.0], [0.0, 3.0]];
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..300 {
            let discs: Vec<Disc> = (0..1 + (rnd() * 6.0) as usize)
                .map(|_| disc(rnd() * 2.5 - 0.25, rnd() * 3.5 - 0.25, 0.3 + rnd() * 1.5))
                .collect();
            let u = uncovered_points(&tri, &discs);
            let mut sample_out = false;
            for i in 0..=60 {
                for j in 0..=60 {
                    let p = [2.0 * i as f64 / 60.0, 3.0 * j as f64 / 60.0];
                    if p[0] / 2.0 + p[1] / 3.0 > 1.0 {
                        continue;
                    }
                    if !discs.iter().any(|d| dist(p, d.centre) < d.radius) {
                        sample_out = true;
                    }
                }
            }
            if sample_out {
                assert!(
                    !u.is_empty(),
                    "a sample point is uncovered but the test says covered: {discs:?}"
                );
            }
        }
    }
}
