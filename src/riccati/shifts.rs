//! ADI shift parameters `q` for the projected pencil, never projected
//! explicitly: Arnoldi runs on `M^-1 A` and `A^-1 M` restricted to the hidden
//! manifold, each step one constrained solve.
//!
//! * [`penzl`]: Penzl's heuristic (Penzl 1999/2000, `lp_mnmx`) on the stable
//!   Ritz values of both Arnoldi processes; unstable Ritz values are never
//!   shifts; conjugate pairs stay together.
//! * [`projection`]: self-generating shifts, the stable eigenvalues of the
//!   pencil projected onto the span of recent ADI iterates (Benner, Kürschner,
//!   Saak 2014).
//! * [`read_file`]: shifts given by the user.

use crate::error::{Error, Result};
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::Operator;
use crate::operator::Room;
use faer::linalg::solvers::Solve;
use faer::{c64, Mat, MatRef};
use std::path::Path;

// Arnoldi and its start vectors are plain algebra (crate::algebra::krylov),
// shared with the spectra; these paths stay
pub use crate::algebra::krylov::{arnoldi, start_vector, Arnoldi};

/// The shift `q`, moved 1 % outwards (`q (1 + 0.01)`, still stable) when it
/// lies within `1e-3 |a|` of a point `a` of `avoid` or of its conjugate:
/// there `op(A) + q M` of the open loop, which the closed-loop solves
/// factor, is (nearly) singular (see
/// [`crate::riccati::newton::NewtonOptions::avoid_shifts`]). Any stable
/// shift is a valid ADI or RADI shift, so the step stays exact.
pub fn keep_off(q: c64, avoid: &[c64]) -> c64 {
    let near =
        |a: &c64| (q - a).norm() <= 1e-3 * a.norm() || (q - a.conj()).norm() <= 1e-3 * a.norm();
    if avoid.iter().any(near) {
        q * 1.01
    } else {
        q
    }
}

/// What Penzl's heuristic saw and chose.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ShiftInfo {
    pub ritz_large: Vec<(f64, f64)>,
    pub ritz_small: Vec<(f64, f64)>,
    /// Converged Ritz values in the closed right half plane: proof of instability.
    pub unstable: Vec<(f64, f64)>,
}

/// `prod |(t - p) / (t + p)|` over `p` in `ps`.
fn rat(ps: &[c64], t: c64) -> f64 {
    ps.iter().map(|&p| ((t - p) / (t + p)).norm()).product()
}

/// Penzl's `lp_mnmx`: choose up to `l0` (`l0 + 1` to keep a pair) shifts from
/// the stable candidate set `rv` (closed under conjugation), minimizing
/// greedily the max of the ADI rational function over `rv`.
pub fn lp_mnmx(rv: &[c64], l0: usize) -> Vec<c64> {
    let with_conj = |p: c64| {
        if p.im != 0.0 {
            vec![p, p.conj()]
        } else {
            vec![p]
        }
    };
    if rv.is_empty() {
        return vec![];
    }
    if rv.len() <= l0 {
        return normalize_pairs(rv.to_vec());
    }
    // first shift: the candidate whose rational function (with its conjugate) has the smallest max
    let mut best = (f64::INFINITY, rv[0]);
    for &x in rv {
        if x.im < 0.0 {
            continue;
        }
        let ps = with_conj(x);
        let m = rv.iter().map(|&t| rat(&ps, t)).fold(0.0, f64::max);
        if m < best.0 {
            best = (m, x);
        }
    }
    let mut p = with_conj(best.1);
    while p.len() < l0 {
        let (mut worst, mut arg) = (-1.0, None);
        for &t in rv {
            let v = rat(&p, t);
            if v > worst {
                worst = v;
                arg = Some(t);
            }
        }
        match arg {
            Some(t) if worst > 0.0 => p.extend(with_conj(if t.im < 0.0 { t.conj() } else { t })),
            _ => break,
        }
    }
    normalize_pairs(p)
}

/// Order shifts so that each complex shift with positive imaginary part is
/// followed by its conjugate; drop duplicates; add missing conjugates.
pub fn normalize_pairs(ps: Vec<c64>) -> Vec<c64> {
    let mut out: Vec<c64> = Vec::new();
    for p in ps {
        let p = if p.im < 0.0 { p.conj() } else { p };
        let tol = 1e-12 * p.norm();
        if out.iter().any(|&o| (o - p).norm() <= tol) {
            continue;
        }
        out.push(p);
        if p.im != 0.0 {
            out.push(p.conj());
        }
    }
    out
}

/// The leading shifts of `shifts` (pairs adjacent, as from [`normalize_pairs`])
/// whose factorizations fit together in `capacity` (a pair is one complex
/// factorization): the memory budget as a plan, so that cycling through them
/// never refactors. Penzl's shifts come in the greedy order of `lp_mnmx`, so
/// a prefix keeps the ones that matter most; a later real shift still takes
/// room a complex one left. At least the first shift is kept.
pub fn fit_capacity(shifts: &[c64], capacity: Room) -> Vec<c64> {
    let mut used = 0.0;
    let mut out = Vec::new();
    for &p in shifts.iter().filter(|p| p.im >= 0.0) {
        let fits = capacity.of(p.im != 0.0);
        let cost = if fits == 0 {
            f64::INFINITY
        } else {
            1.0 / fits as f64
        };
        if out.is_empty() || used + cost <= 1.0 + 1e-12 {
            used += cost;
            out.push(p);
        }
    }
    normalize_pairs(out)
}

/// Penzl's heuristic for the closed loop `cl`: `kp` Arnoldi steps with
/// `M^-1 op(A - BK)`, `km` with its inverse, `l0` shifts.
pub fn penzl<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    kp: usize,
    km: usize,
    l0: usize,
) -> Result<(Vec<c64>, ShiftInfo)> {
    penzl_lanes(cl, kp, km, l0, 1)
}

/// [`penzl`] with its two Arnoldi processes on two threads at once when
/// `lanes > 1` (the same result: they are independent).
pub fn penzl_lanes<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    kp: usize,
    km: usize,
    l0: usize,
    lanes: usize,
) -> Result<(Vec<c64>, ShiftInfo)> {
    let n = cl.n();
    let r0 = start_vector(n, 0x9E3779B97F4A7C15);
    let v0 = cl.op.solve_m(r0.as_ref())?; // on the manifold
    let large = || {
        arnoldi(
            |x| {
                let ax = cl.mul_a(x);
                cl.op.solve_m(ax.as_ref())
            },
            v0.as_ref(),
            kp,
        )
    };
    let small = || {
        arnoldi(
            |x| {
                let mx = cl.op.mul_m(x);
                cl.solve_real(0.0, mx.as_ref())
            },
            v0.as_ref(),
            km,
        )
    };
    let (large, small) = if lanes > 1 {
        std::thread::scope(|s| {
            let h = s.spawn(small);
            let l = large();
            let sm = h.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
            (l, sm)
        })
    } else {
        (large(), small())
    };
    let (large, small) = (large?, small?);
    let mut info = ShiftInfo::default();
    let mut rv = Vec::new();
    let conv_tol = 1e-6;
    for (i, &t) in large.ritz.iter().enumerate() {
        info.ritz_large.push((t.re, t.im));
        if t.re < 0.0 {
            rv.push(t);
        } else if large.rel_residual[i] < conv_tol {
            info.unstable.push((t.re, t.im));
        }
    }
    for (i, &mu) in small.ritz.iter().enumerate() {
        if mu.norm() == 0.0 {
            continue;
        }
        let t = c64::new(1.0, 0.0) / mu;
        info.ritz_small.push((t.re, t.im));
        if t.re < 0.0 {
            rv.push(t);
        } else if small.rel_residual[i] < conv_tol {
            info.unstable.push((t.re, t.im));
        }
    }
    // make the candidate set closed under conjugation
    let mut full = Vec::new();
    for t in rv {
        full.push(t);
        if t.im != 0.0
            && !full
                .iter()
                .any(|&o: &c64| (o - t.conj()).norm() <= 1e-10 * t.norm())
        {
            full.push(t.conj());
        }
    }
    Ok((lp_mnmx(&full, l0), info))
}

/// Self-generating projection shifts: the stable eigenvalues of
/// `(U^T op(A - BK) U, U^T M U)` with `U` an orthonormal basis of `span(vs)`
/// (vectors on the manifold). At most `max` shifts, by `lp_mnmx` when more.
pub fn projection<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    vs: MatRef<'_, f64>,
    max: usize,
) -> Result<Vec<c64>> {
    if vs.ncols() == 0 {
        return Ok(vec![]);
    }
    let qr = vs.qr();
    let q = qr.compute_thin_Q();
    let r = qr.thin_R();
    // drop directions that are numerically dependent
    let rmax = (0..r.ncols().min(r.nrows()))
        .map(|i| r[(i, i)].abs())
        .fold(0.0, f64::max);
    let keep: Vec<usize> = (0..r.ncols().min(r.nrows()))
        .filter(|&i| r[(i, i)].abs() > 1e-10 * rmax)
        .collect();
    let u = Mat::from_fn(q.nrows(), keep.len(), |i, j| q[(i, keep[j])]);
    if u.ncols() == 0 {
        return Ok(vec![]);
    }
    let au = cl.mul_a(u.as_ref());
    let mu = cl.op.mul_m(u.as_ref());
    let ah = u.transpose() * &au;
    let mh = u.transpose() * &mu;
    let f = mh.partial_piv_lu().solve(&ah);
    let ev = f
        .eigenvalues()
        .map_err(|e| Error::Numerical(format!("projection shifts: eigenvalues failed: {e:?}")))?;
    // unstable Ritz values of the projection are mirrored, not dropped (a
    // projection of a stable pencil need not be stable; its mirror image
    // still damps that part of the spectrum)
    let stable: Vec<c64> = ev
        .into_iter()
        .filter(|t| t.re.is_finite() && t.im.is_finite() && t.norm() > 0.0)
        .map(|t| if t.re > 0.0 { -t } else { t })
        .map(|t| {
            if t.im.abs() < 1e-12 * t.norm() {
                c64::new(t.re, 0.0)
            } else {
                t
            }
        })
        .filter(|t| t.re < 0.0)
        .collect();
    Ok(lp_mnmx(&stable, max))
}

/// Read shifts from a text file: one per line, `re` or `re im`; `#` comments.
/// Shifts must have negative real part; missing conjugates are added.
pub fn read_file(path: &Path) -> Result<Vec<c64>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read shift file", e))?;
    let mut out = Vec::new();
    for (no, line) in text.lines().enumerate() {
        let l = line.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let parts: Vec<&str> = l
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        let parse = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
        let q = match parts.as_slice() {
            [re] => parse(re).map(|r| c64::new(r, 0.0)),
            [re, im] => parse(re).zip(parse(im)).map(|(r, i)| c64::new(r, i)),
            _ => None,
        }
        .ok_or_else(|| {
            Error::parse(path, no + 1, format!("expected 're' or 're im', got '{l}'"))
        })?;
        if !(q.re < 0.0) {
            return Err(Error::parse(
                path,
                no + 1,
                format!("shift {l} must have negative real part"),
            ));
        }
        out.push(q);
    }
    if out.is_empty() {
        return Err(Error::parse(path, 1, "no shifts in file"));
    }
    Ok(normalize_pairs(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lp_mnmx_keeps_pairs_and_stability() {
        let rv: Vec<c64> = (1..30)
            .flat_map(|k| {
                let t = c64::new(-(k as f64), (k % 3) as f64);
                if t.im != 0.0 {
                    vec![t, t.conj()]
                } else {
                    vec![t]
                }
            })
            .collect();
        let p = lp_mnmx(&rv, 8);
        assert!(p.len() >= 8 && p.len() <= 9);
        let mut i = 0;
        while i < p.len() {
            assert!(p[i].re < 0.0);
            if p[i].im != 0.0 {
                assert_eq!(p[i + 1], p[i].conj());
                i += 2;
            } else {
                i += 1;
            }
        }
        // the chosen set must beat a naive choice of the 8 smallest magnitudes on the max of |r|
        let score = |ps: &[c64]| rv.iter().map(|&t| rat(ps, t)).fold(0.0, f64::max);
        let naive = normalize_pairs(rv[..8].to_vec());
        assert!(score(&p) < score(&naive));
    }

    #[test]
    fn arnoldi_finds_eigenvalues_of_a_diagonal() {
        let d: Vec<f64> = (1..=40).map(|k| -(k as f64)).collect();
        let v0 = Mat::from_fn(40, 1, |i, _| 1.0 + i as f64 * 0.01);
        let a = arnoldi(
            |x| Ok(Mat::from_fn(40, 1, |i, _| d[i] * x[(i, 0)])),
            v0.as_ref(),
            40,
        )
        .unwrap();
        let mut r: Vec<f64> = a.ritz.iter().map(|z| z.re).collect();
        r.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for (k, x) in r.iter().enumerate() {
            assert!((x - (-(40.0 - k as f64))).abs() < 1e-8, "{r:?}");
        }
    }

    #[test]
    fn fit_capacity_keeps_the_leading_shifts_that_fit() {
        let c = |re: f64, im: f64| c64::new(re, im);
        let ps = normalize_pairs(vec![c(-1.0, 0.0), c(-2.0, 3.0), c(-4.0, 0.0), c(-8.0, 0.0)]);
        // room for 4 real or 1 complex: -1 (1/4) then the pair (1) does not
        // fit, -4 and -8 do (3/4)
        let cap = Room {
            real: 4,
            complex: 1,
        };
        assert_eq!(
            fit_capacity(&ps, cap),
            vec![c(-1.0, 0.0), c(-4.0, 0.0), c(-8.0, 0.0)]
        );
        // room for 8 real or 3 complex: everything (1/8 + 1/3 + 1/8 + 1/8)
        let cap = Room {
            real: 8,
            complex: 3,
        };
        assert_eq!(fit_capacity(&ps, cap), ps);
        // no limit; and the first shift is kept even when nothing fits
        assert_eq!(fit_capacity(&ps, Room::UNBOUNDED), ps);
        let none = Room {
            real: 0,
            complex: 0,
        };
        assert_eq!(fit_capacity(&ps, none), vec![c(-1.0, 0.0)]);
    }
}
