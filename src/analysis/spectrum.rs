//! The rightmost finite eigenvalues of the closed-loop pencil on the hidden
//! manifold, without forming the projection.
//!
//! The pencil is the one Newton works with, `(T, M)` with
//! `T = op(A) - U V^T` ([`ClosedLoop`]: `(A - B K)^T` for the control equation,
//! `A - L C` for the filter; `K = 0` is the open loop). Its finite eigenvalues
//! are those of the projected pencil `(Θ^T T Θ, Θ^T M Θ)` (seed paper, eq.
//! 2.14), `n - np` of them; the `2 np` infinite ones never appear, because every
//! vector of the Krylov spaces comes out of a constrained solve
//! `[[T - σ M, G~], [G~^T, 0]] [y; *] = [M x; 0]` and so lies on the manifold
//! `G~^T y = 0` (the purification that index-2 pencils need).
//!
//! Shift-invert Arnoldi at several shifts `σ`: the eigenvalues nearest to `σ`
//! converge first (`θ = 1 / (λ - σ)`). Each run certifies the eigenvalues
//! inside a disc around its shift (radius: the distance to the nearest Ritz
//! value that did not converge). The shifts cover the segment
//! `i [0, omega_max]` of the search region ([`crate::region`]: where
//! eigenvalues with `Re λ >= 0` can be): from 0 up the axis, the next
//! height goes where a disc of 0.9 times the chord-to-height ratio of the
//! disc that ends the covered segment would touch it (chords grow about in
//! proportion to the distance from the eigenvalues near the axis, so the
//! shifts go up geometrically), or into the middle of a gap left below;
//! each shift but the one at 0 lies right of the axis by the chord it is
//! expected to certify ([`OFFSET`]: the nearest eigenvalues lie left of
//! the axis, so such a disc holds a longer chord of it and is more often
//! empty); then the gaps that remain are filled, the widest first, until
//! the segment is covered or `max_shifts` shifts walked it. Eigenvalues
//! of a real pencil come in conjugate pairs, so the upper half plane is
//! enough.
//!
//! With two lanes ([`SpectrumOptions::lanes`]) a second run goes beside each
//! one, a little below where the rule is expected to put the next shift
//! (both count against `max_shifts`), unless discs already certify the
//! axis there; the next shift is then placed from the end of the segment
//! the discs cover. Once discs cover the top of the segment, a run that
//! fills a gap below has beside it a run in the next gap, or one off the
//! axis where `cover_region` would go next.
//! Every eigenpair is accepted only with a small residual in the original
//! pencil, `||Π~ (T x - λ M x)|| <= tol (||Π~ T x|| + |λ| ||M x||)`.
//!
//! What this guarantees: every eigenvalue inside the union of the discs
//! reported in [`ShiftRun::radius`] has been found; the parts of the
//! segment they leave out are listed in [`Spectrum::gaps`]. Once the
//! segment is covered, the search region's polygon right of it is covered
//! too, by shifts off the axis (`cover_region`, decided exactly by
//! [`crate::cover`]); what stays out is [`Spectrum::uncovered`]. The
//! verdict ([`Spectrum::verdict`]) is `Some(true)` only without either. An eigenvalue
//! in a gap can be missed: add a shift near it
//! ([`SpectrumOptions::extra_shifts`]).
//! Each distinct shift costs one factorization (complex for `Im σ != 0`),
//! cached by the operator and reused for every feedback; a shift of the
//! walk near one whose factorization the operator holds already (RADI's,
//! ADI's) moves there ([`CACHED_REACH`]).

use crate::analysis::cover::{dist, uncovered_points, Disc};
use crate::analysis::region::{search_region, RegionOptions, SearchRegion};
use crate::error::{Error, Result};
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::{join, split, Operator};
use faer::{c64, Mat, MatRef};
use serde::Serialize;
use std::time::Instant;

/// How the spectrum is searched.
#[derive(Clone, Debug)]
pub struct SpectrumOptions {
    /// Krylov dimension per shift.
    pub krylov: usize,
    /// The shifts cover the imaginary axis from 0 to `omega_max`; `None`:
    /// the search region's bound derived from the pencil
    /// ([`crate::region::search_region`]).
    pub omega_max: Option<f64>,
    /// At most this many shifts along the imaginary axis (their centres
    /// right of it), the first pass and the shifts that fill its gaps
    /// together.
    pub max_shifts: usize,
    /// At most this many shifts off the axis, where the discs along it leave
    /// a part of the search region right of the axis uncovered.
    pub max_off_axis: usize,
    /// How far right of the axis the walk puts its shifts, in the axis
    /// chords they are expected to certify ([`OFFSET`]; `0`: on the axis).
    pub offset: f64,
    /// How the search region is estimated (when `omega_max` is `None`).
    pub region: RegionOptions,
    /// A region already known to hold every eigenvalue with `Re λ >= 0`
    /// (the closed loop of a Riccati solution: the open loop's, widened by
    /// [`crate::region::riccati_margin`]); used when `omega_max` is `None`.
    pub known_region: Option<SearchRegion>,
    /// Shifts added by the user (the upper one of a pair is enough).
    pub extra_shifts: Vec<c64>,
    /// A shift of the walk up the axis moves to a shift whose factorization
    /// the operator already holds (RADI's or ADI's) within this many times
    /// the radius the run is expected to certify ([`CACHED_REACH`]; 0:
    /// never).
    pub cached_reach: f64,
    /// Acceptance tolerance of the relative eigenpair residual.
    pub tol: f64,
    /// Keep the eigenvectors (for the Bernoulli feedback, for simulations).
    pub keep_vectors: bool,
    /// Shift-invert runs at once on this many threads (1 or 2): the next
    /// shift along the axis runs beside the current one; with 2, `solve`
    /// also computes the open loop's search region beside the Riccati
    /// iteration.
    pub lanes: usize,
}

impl Default for SpectrumOptions {
    fn default() -> Self {
        SpectrumOptions {
            krylov: 30,
            omega_max: None,
            max_shifts: 24,
            max_off_axis: 8,
            offset: OFFSET,
            region: RegionOptions::default(),
            known_region: None,
            extra_shifts: Vec::new(),
            cached_reach: CACHED_REACH,
            tol: 1e-8,
            keep_vectors: false,
            lanes: crate::machine::default_lanes(),
        }
    }
}

/// One accepted eigenpair.
#[derive(Clone, Debug, Serialize)]
pub struct Eigen {
    pub re: f64,
    pub im: f64,
    /// Relative residual in the original pencil.
    pub residual: f64,
    /// The shift of the run that found it.
    pub shift: [f64; 2],
    /// Right eigenvector of `(T, M)`, `x^H M x = 1` (when kept).
    #[serde(skip)]
    pub vector: Option<Mat<c64>>,
}

impl Eigen {
    pub fn value(&self) -> c64 {
        c64::new(self.re, self.im)
    }
}

/// One shift-invert run.
#[derive(Clone, Debug, Serialize)]
pub struct ShiftRun {
    pub shift: [f64; 2],
    /// Krylov dimension reached.
    pub krylov: usize,
    /// Eigenpairs accepted in this run.
    pub accepted: usize,
    /// Every eigenvalue within this distance of the shift was found.
    pub radius: f64,
    /// The shift's factorization was held before the run (made for RADI,
    /// ADI or an earlier run): the run cost only its solves.
    pub reused: bool,
}

impl ShiftRun {
    /// The part `i (a, b)` of the imaginary axis (upper half) inside the
    /// certified disc, if any.
    pub fn axis_interval(&self) -> Option<(f64, f64)> {
        axis_interval(self.shift, self.radius)
    }

    /// Whether `z` lies inside the certified disc of this run.
    pub fn contains(&self, z: c64) -> bool {
        (z - c64::new(self.shift[0], self.shift[1])).norm() < self.radius
    }
}

/// What the second lane runs beside a run of the walk.
#[derive(Clone, Copy)]
enum Beside {
    /// A run ahead, where the walk is expected to go next.
    Ahead(c64),
    /// A run in another gap `i [a, b]` of the axis ([`fill_gaps`]).
    Gap([f64; 2]),
    /// A run off the axis, in the part of the search region right of it
    /// ([`cover_region`]).
    Off(c64),
}

impl Beside {
    /// The run on the second lane (`left`, `floor`: those of a run ahead,
    /// see [`shift_invert`]; a run in a gap has its own, and one off the
    /// axis none).
    fn run<O: Operator>(
        self,
        cl: &ClosedLoop<'_, O>,
        opts: &SpectrumOptions,
        left: Option<[f64; 2]>,
        floor: Option<f64>,
        seed: u64,
    ) -> Result<(ShiftRun, Vec<Pair>)> {
        match self {
            Beside::Ahead(g) => shift_invert(cl, g, opts, left, floor, seed),
            Beside::Gap(g) => shift_invert(cl, gap_shift(g, opts), opts, Some(g), Some(g[0]), seed),
            Beside::Off(p) => shift_invert(cl, p, opts, None, None, 2000 + seed),
        }
    }
}

/// Whether a certified disc of `runs` holds `i omega`.
fn axis_covered_at(runs: &[ShiftRun], omega: f64) -> bool {
    runs.iter()
        .filter_map(|r| r.axis_interval())
        .any(|(a, b)| a < omega && omega < b)
}

/// The part `i (a, b)` of the imaginary axis (upper half) inside the disc
/// of `radius` around `shift`, if any.
fn axis_interval([re, im]: [f64; 2], radius: f64) -> Option<(f64, f64)> {
    (radius > re.abs()).then(|| {
        let h = (radius * radius - re * re).sqrt();
        (im.abs() - h, im.abs() + h)
    })
}

/// The rightmost eigenvalues found, rightmost first; with a complex pair only
/// the member with `Im λ > 0` is listed.
#[derive(Clone, Debug, Serialize)]
pub struct Spectrum {
    pub eigenvalues: Vec<Eigen>,
    pub shifts: Vec<ShiftRun>,
    /// Intervals `[a, b]` of the imaginary axis between 0 and the search
    /// region's `omega_max` that no certified disc covers: an eigenvalue near
    /// `i [a, b]` may have been missed (add a shift there).
    pub gaps: Vec<[f64; 2]>,
    /// Where eigenvalues with `Re λ >= 0` can be (see [`crate::region`]).
    pub region: SearchRegion,
    /// Points of the search region (a polygon in the right half plane)
    /// that no certified disc holds, when the segment of the imaginary
    /// axis is covered but the region right of it is not
    /// ([`crate::cover`]): an eigenvalue there may have been missed.
    /// Empty for a region the user gave (`--omega-max`), which is the
    /// segment alone.
    pub uncovered: Vec<[f64; 2]>,
    /// How far into the right half plane the discs reach along the whole
    /// segment `i [0, omega_max]`: every eigenvalue with
    /// `0 <= Re λ < depth` and `|Im λ| <= omega_max` was found (`0` where
    /// a gap remains).
    pub depth: f64,
    /// `Some(false)`: an eigenvalue with `Re λ > 0` was found;
    /// `Some(true)`: none was, and the certified discs cover the search
    /// region (its segment of the imaginary axis without gaps and the
    /// polygon right of it), or the region is empty; `None`: neither (the
    /// gaps and `uncovered` say where it could not see).
    pub verdict: Option<bool>,
    pub seconds: f64,
}

impl Spectrum {
    /// Eigenvalues with `Re λ > 0` (each pair once, `Im λ >= 0`).
    pub fn unstable(&self) -> Vec<&Eigen> {
        self.eigenvalues.iter().filter(|e| is_unstable(e)).collect()
    }

    /// No eigenvalue found in the closed right half plane (which is not a
    /// certificate: see [`Spectrum::verdict`]).
    pub fn none_unstable_found(&self) -> bool {
        self.unstable().is_empty()
    }

    /// Certified stable: no unstable eigenvalue found and the search region
    /// covered ([`Spectrum::verdict`] is `Some(true)`).
    pub fn certified_stable(&self) -> bool {
        self.verdict == Some(true)
    }

    /// `stable`, `unstable` or `uncertified`.
    pub fn verdict_word(&self) -> &'static str {
        verdict_word(self.verdict)
    }

    /// What the discs leave out, as text: the gaps of the axis,
    /// `i[0.25, 2.77], i[3.9, 6.1]`, or the part of the search region off
    /// the axis, `the search region right of the axis near 1.23+4.56i`.
    pub fn describe_gaps(&self) -> String {
        let mut parts: Vec<String> = self
            .gaps
            .iter()
            .map(|g| format!("i[{:.3}, {:.3}]", g[0], g[1]))
            .collect();
        if let Some(p) = self.uncovered.iter().max_by(|a, b| a[0].total_cmp(&b[0])) {
            parts.push(format!(
                "the search region right of the axis (up to Re {:.3}) near {:.3}{:+.3}i",
                self.region.re_max, p[0], p[1]
            ));
        }
        parts.join(", ")
    }

    /// The rightmost eigenvalue found.
    pub fn rightmost(&self) -> Option<&Eigen> {
        self.eigenvalues.first()
    }

    /// The unstable eigenvalues as text, `0.145 ± 4.39i, ...`.
    pub fn describe_unstable(&self) -> String {
        self.unstable()
            .iter()
            .map(|e| format_eigenvalue(e.value()))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The first `count` eigenvalues.
    pub fn truncate(&mut self, count: usize) {
        self.eigenvalues.truncate(count);
    }
}

/// The word of a three-valued verdict: `stable`, `unstable`, `uncertified`.
pub fn verdict_word(v: Option<bool>) -> &'static str {
    match v {
        Some(true) => "stable",
        Some(false) => "unstable",
        None => "uncertified",
    }
}

/// `Re λ > 0` up to rounding (relative to `|λ|`).
fn is_unstable(e: &Eigen) -> bool {
    e.re > 1e-12 * e.value().norm().max(1e-300)
}

/// `a ± bi` for a pair, `a` for a real eigenvalue.
pub fn format_eigenvalue(l: c64) -> String {
    if l.im.abs() > 0.0 {
        format!("{:.6e} ± {:.6e}i", l.re, l.im.abs())
    } else {
        format!("{:.6e}", l.re)
    }
}

/// The rightmost eigenvalues of the closed loop `cl` (see the module docs).
pub fn rightmost<O: Operator>(cl: &ClosedLoop<'_, O>, opts: &SpectrumOptions) -> Result<Spectrum> {
    let t = Instant::now();
    if opts.krylov < 2 || opts.max_shifts < 1 || !opts.omega_max.is_none_or(|w| w >= 0.0) {
        return Err(Error::Input(format!(
            "spectrum: Krylov dimension {} (>= 2), shifts {} (>= 1) and omega_max {:?} (>= 0) out of range",
            opts.krylov, opts.max_shifts, opts.omega_max
        )));
    }
    let region = match (opts.omega_max, &opts.known_region) {
        (Some(w), _) => SearchRegion::user(w, f64::INFINITY),
        (None, Some(r)) => r.clone(),
        (None, None) => search_region(cl, &opts.region)?,
    };
    // an empty region still gets the run at 0, for the rightmost eigenvalues
    let omega_max = region.omega_max;
    let mut found = Found {
        cached: cached_centres(cl, omega_max),
        cached_reach: opts.cached_reach,
        ..Found::default()
    };
    // a bounded region is covered by discs off the axis (`cover_region`):
    // Ritz values of M^-1 T right of the axis are then needed only where
    // that cover falls short
    let bounded = region.is_empty() || region.is_polygon();
    let polygon = region.is_polygon().then(|| region.polygon());
    let right = walk_axis(
        cl,
        opts,
        omega_max,
        !bounded,
        polygon.as_deref(),
        &mut found,
    )?;
    fill_gaps(cl, opts, omega_max, polygon.as_deref(), &mut found)?;
    for (k, &s) in opts.extra_shifts.iter().enumerate() {
        let s = if s.im < 0.0 { s.conj() } else { s };
        found.add(shift_invert(cl, s, opts, None, None, 1000 + k as u64)?);
    }
    let axis_covered = axis_gaps(&found.runs, omega_max).is_empty();
    let mut uncovered = if axis_covered {
        cover_region(cl, opts, &region, &mut found)?
    } else {
        vec![]
    };
    // the right half plane away from the axis, where no region's cover
    // certifies it: shifts at uncovered Ritz values of M^-1 T (at most two)
    if !(region.is_empty() || (bounded && axis_covered && uncovered.is_empty())) {
        let right = match right {
            Some(r) => r,
            None => right_ritz(cl, opts.krylov)?,
        };
        let targets: Vec<c64> = uncovered_ritz(&right, &found.runs)
            .into_iter()
            .take(2)
            .collect();
        for (k, t) in targets.into_iter().enumerate() {
            if !found.runs.iter().any(|r| r.contains(t)) {
                found.add(shift_invert(cl, t, opts, None, None, 500 + k as u64)?);
            }
        }
        if !uncovered.is_empty() {
            uncovered = uncovered_points(&region.polygon(), &discs_of(&found.runs));
        }
    }
    let Found {
        mut eigenvalues,
        runs,
        ..
    } = found;
    eigenvalues.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    let gaps = axis_gaps(&runs, omega_max);
    let depth = if gaps.is_empty() {
        coverage_depth(&runs, omega_max)
    } else {
        0.0
    };
    let any_unstable = eigenvalues.iter().any(is_unstable);
    let verdict = if any_unstable {
        Some(false)
    } else if (gaps.is_empty() && uncovered.is_empty()) || region.is_empty() {
        Some(true)
    } else {
        None
    };
    Ok(Spectrum {
        eigenvalues,
        shifts: runs,
        gaps,
        uncovered,
        region,
        depth,
        verdict,
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// The shifts whose factorizations the operator holds (RADI's or ADI's
/// shifts `q`, `Re q < 0`, are the spectrum's `σ = -q`, right of the axis)
/// where a run of the walk could go: `0 < Im σ <= omega_max` and
/// `CACHED_OFFSET_MIN Im σ <= Re σ <= Im σ`. Nearer the axis than that, a
/// disc is small against its height (the eigenvalues nearest the axis lie
/// left of it, see [`OFFSET`]): on the 38 318-unknown 3-D bundle a cached
/// shift at `14.3 + 133.4i` took 60 vectors for a radius of 29 where the
/// walk's own run nearby certified 48 (2026-12-25).
fn cached_centres<O: Operator>(cl: &ClosedLoop<'_, O>, omega_max: f64) -> Vec<c64> {
    cl.op
        .cached_shifts()
        .into_iter()
        .map(|q| {
            let s = shift_of(q);
            c64::new(s.re, s.im.abs())
        })
        .filter(|s| {
            s.im > 0.0 && s.im <= omega_max && s.re >= CACHED_OFFSET_MIN * s.im && s.re <= s.im
        })
        .collect()
}

/// See [`cached_centres`].
const CACHED_OFFSET_MIN: f64 = 0.25;

/// Shifts inside the gaps the first pass left on `i [0, omega_max]`, widest
/// gap first, at its middle, until the segment is covered or the runs on
/// the axis reach `opts.max_shifts`.
fn fill_gaps<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    opts: &SpectrumOptions,
    omega_max: f64,
    polygon: Option<&[[f64; 2]]>,
    found: &mut Found,
) -> Result<()> {
    let lanes = lanes(cl, opts);
    while found.walked < opts.max_shifts {
        let mut gaps = axis_gaps(&found.runs, omega_max);
        gaps.sort_by(|x, y| (y[1] - y[0]).total_cmp(&(x[1] - x[0])));
        let Some(&first) = gaps.first() else {
            break;
        };
        let seed = 200 + found.runs.len() as u64;
        let here = gap_shift(first, opts);
        let run = |gap: [f64; 2], seed: u64| Beside::Gap(gap).run(cl, opts, None, None, seed);
        // the second lane: the next gap, else the region right of the axis
        let beside = if lanes < 2 {
            None
        } else if let (Some(&second), true) = (gaps.get(1), found.walked + 1 < opts.max_shifts) {
            Some(Beside::Gap(second))
        } else {
            off_axis_beside(polygon, found, opts, here, first[0]).map(Beside::Off)
        };
        match beside {
            None => found.add_walk(run(first, seed)?),
            Some(b) => {
                let (done, extra) = both(
                    |_: ()| run(first, seed),
                    |_: ()| b.run(cl, opts, None, None, seed + 1),
                );
                found.add_walk(done?);
                found.add_beside(b, extra?);
            }
        }
    }
    Ok(())
}

/// The shift that fills the gap `i [a, b]`: at its middle, right of the
/// axis by half the gap's half-width (a disc there covers the gap with a
/// radius of 1.12 times the half-width, and its nearest eigenvalues, left
/// of the axis, are farther).
fn gap_shift([a, b]: [f64; 2], opts: &SpectrumOptions) -> c64 {
    c64::new((0.25 * (b - a)).min(opts.offset * (b - a)), 0.5 * (a + b))
}

/// A run off the axis for the second lane while the first, at `here`,
/// fills a gap of the axis from `i gap_start` up: where [`cover_region`]
/// would go next, among the uncovered points of the search region's
/// `polygon` off the axis and outside the disc that the run in the gap
/// needs to fill it (points inside, it is likely to hold); `None` without
/// a polygon or once `max_off_axis` runs went off the axis.
fn off_axis_beside(
    polygon: Option<&[[f64; 2]]>,
    found: &Found,
    opts: &SpectrumOptions,
    here: c64,
    gap_start: f64,
) -> Option<c64> {
    let poly = polygon.filter(|_| found.off_axis < opts.max_off_axis)?;
    let open = uncovered_points(poly, &discs_of(&found.runs));
    let here = [here.re, here.im];
    // the radius the run in the gap needs to fill it
    let near = dist(here, [0.0, gap_start]);
    off_axis_target(&open, found, |p| p[0] > 0.0 && dist(*p, here) >= near)
}

/// How deep into the right half plane the union of the discs reaches along
/// all of `i [0, omega_max]`: the least, over the segment, of the largest
/// `x` with `x + i y` in some disc. Each disc's reach
/// `sqrt(r^2 - (y - c)^2) + Re σ` is concave in `y`, so the least of their
/// maximum lies at the segment's ends or where two reaches cross; those
/// points are checked.
pub fn coverage_depth(runs: &[ShiftRun], omega_max: f64) -> f64 {
    let reach = |r: &ShiftRun, y: f64| -> f64 {
        let d = r.radius * r.radius - (y - r.shift[1]).powi(2);
        if d <= 0.0 {
            f64::NEG_INFINITY
        } else {
            r.shift[0] + d.sqrt()
        }
    };
    // discs whose part at Re >= 0 reaches the axis
    let discs: Vec<&ShiftRun> = runs
        .iter()
        .filter(|r| r.axis_interval().is_some())
        .collect();
    let mut ys = vec![0.0, omega_max];
    for (i, a) in discs.iter().enumerate() {
        for b in &discs[i + 1..] {
            ys.extend(crossings(a, b));
        }
    }
    ys.into_iter()
        .filter(|y| (0.0..=omega_max).contains(y))
        .map(|y| {
            discs
                .iter()
                .map(|r| reach(r, y))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
        .max(0.0)
}

/// The heights `y` where the reaches of two discs are equal (on the circles:
/// the real solutions of `Re a + sqrt(ra^2 - (y - ca)^2) = Re b + sqrt(...)`,
/// by bisection on the overlap of their spans).
fn crossings(a: &ShiftRun, b: &ShiftRun) -> Vec<f64> {
    let span = |r: &ShiftRun| (r.shift[1] - r.radius, r.shift[1] + r.radius);
    let ((a0, a1), (b0, b1)) = (span(a), span(b));
    let (lo, hi) = (a0.max(b0), a1.min(b1));
    if !(lo < hi) {
        return vec![];
    }
    let f = |y: f64| {
        let ra = (a.radius * a.radius - (y - a.shift[1]).powi(2))
            .max(0.0)
            .sqrt()
            + a.shift[0];
        let rb = (b.radius * b.radius - (y - b.shift[1]).powi(2))
            .max(0.0)
            .sqrt()
            + b.shift[0];
        ra - rb
    };
    // f is a difference of two concave functions: sample, then bisect each
    // sign change
    let n = 64;
    let mut out = Vec::new();
    let mut y0 = lo;
    let mut f0 = f(lo);
    for k in 1..=n {
        let y1 = lo + (hi - lo) * k as f64 / n as f64;
        let f1 = f(y1);
        if f0 == 0.0 {
            out.push(y0);
        } else if f0 * f1 < 0.0 {
            let (mut u, mut v, mut fu) = (y0, y1, f0);
            for _ in 0..60 {
                let m = 0.5 * (u + v);
                let fm = f(m);
                if fm * fu <= 0.0 {
                    v = m;
                } else {
                    u = m;
                    fu = fm;
                }
            }
            out.push(0.5 * (u + v));
        }
        y0 = y1;
        f0 = f1;
    }
    out
}

/// The eigenpairs accepted so far and the runs that certify them.
#[derive(Default)]
struct Found {
    eigenvalues: Vec<Eigen>,
    runs: Vec<ShiftRun>,
    /// Runs that walked up the axis or filled its gaps (those that count
    /// against [`SpectrumOptions::max_shifts`]).
    walked: usize,
    /// Height and axis chord (half-length) of the last such run above 0.
    last_walk: Option<(f64, f64)>,
    /// Runs off the axis (those that count against
    /// [`SpectrumOptions::max_off_axis`]).
    off_axis: usize,
    /// Shifts whose factorizations the operator held when the search began
    /// ([`cached_centres`]), and how near a planned shift one must be to
    /// take its place ([`SpectrumOptions::cached_reach`]).
    cached: Vec<c64>,
    cached_reach: f64,
}

impl Found {
    /// Merge the accepted pairs of a run and record the run.
    fn add(&mut self, (run, pairs): (ShiftRun, Vec<Pair>)) {
        let sigma = c64::new(run.shift[0], run.shift[1]);
        for (lambda, rel, x) in pairs {
            merge(&mut self.eigenvalues, lambda, rel, sigma, x);
        }
        self.runs.push(run);
    }

    /// [`Found::add`] for a run off the axis ([`cover_region`]).
    fn add_off_axis(&mut self, done: (ShiftRun, Vec<Pair>)) {
        self.off_axis += 1;
        self.add(done);
    }

    /// [`Found::add`] for a run of the second lane.
    fn add_beside(&mut self, b: Beside, done: (ShiftRun, Vec<Pair>)) {
        match b {
            Beside::Off(_) => self.add_off_axis(done),
            Beside::Ahead(_) | Beside::Gap(_) => self.add_walk(done),
        }
    }

    /// [`Found::add`] for a run of the walk up the axis or of its gaps.
    fn add_walk(&mut self, done: (ShiftRun, Vec<Pair>)) {
        let (w, h) = (done.0.shift[1], half_chord(&done.0));
        if w > 0.0 {
            self.last_walk = Some((w, h));
        }
        self.walked += 1;
        self.add(done);
    }

    /// The cached shift ([`Found::cached`]) nearest to `planned`, when
    /// within `cached_reach` times `radius` of it and not run yet (nor
    /// `taken` by the run beside).
    fn cached_near(&self, planned: c64, radius: f64, taken: Option<c64>) -> Option<c64> {
        let ran = |c: c64| taken == Some(c) || self.runs.iter().any(|r| r.shift == [c.re, c.im]);
        self.cached
            .iter()
            .copied()
            .filter(|&c| !ran(c))
            .map(|c| (c, (c - planned).norm()))
            .filter(|&(_, d)| d <= self.cached_reach * radius)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(c, _)| c)
    }

    /// The axis chord a run at height `omega` is expected to certify
    /// before it ran: 0.9 times the ratio chord / height of the last run of
    /// the walk above 0 (chords grow about in proportion to the distance
    /// from the eigenvalues near 0; a little less, so that a run placed by
    /// it falls where the rule accepts it as the next one), or the radius
    /// of the run at 0 when none ran above it.
    fn expected_chord(&self, omega: f64) -> f64 {
        match self.last_walk {
            Some((w, h)) => 0.9 * h / w * omega,
            None => self.runs.first().map_or(0.0, half_chord),
        }
    }
}

/// The shift of the walk at height `omega`: right of the axis by
/// `offset` ([`SpectrumOptions::offset`]) times the chord `c` it is
/// expected to certify, or a cached shift within `cached_reach` times the
/// disc's expected radius `sqrt(x^2 + c^2)` of it ([`Found::cached_near`];
/// not the one `taken` by the run beside).
fn walk_shift(found: &Found, offset: f64, omega: f64, taken: Option<c64>) -> c64 {
    let c = found.expected_chord(omega);
    let planned = c64::new(offset * c, omega);
    found
        .cached_near(planned, planned.re.hypot(c), taken)
        .unwrap_or(planned)
}

/// Half the length of the part of the imaginary axis inside a run's disc.
fn half_chord(run: &ShiftRun) -> f64 {
    run.axis_interval().map_or(0.0, |(a, b)| 0.5 * (b - a))
}

/// The runs up the imaginary axis (see the module docs), with a run ahead
/// on the second lane; returns the Ritz values of `M^-1 T` when the second
/// lane computed them beside the first run.
fn walk_axis<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    opts: &SpectrumOptions,
    omega_max: f64,
    want_right: bool,
    polygon: Option<&[[f64; 2]]>,
    found: &mut Found,
) -> Result<Option<Vec<c64>>> {
    let lanes = lanes(cl, opts);
    let mut right = None;
    let mut omega = Some(0.0f64);
    while let Some(w) = omega.filter(|_| found.walked < opts.max_shifts) {
        // what is left of the axis above the discs so far: a disc that
        // covers it needs to grow no further
        let top = axis_top(&found.runs);
        let left = (top < omega_max).then_some([top, omega_max]);
        let seed = found.runs.len() as u64;
        // the first run at 0 (real); then right of the axis (see OFFSET)
        let here = if w > 0.0 {
            walk_shift(found, opts.offset, w, None)
        } else {
            c64::new(0.0, 0.0)
        };
        // an early stop needs the disc to reach down to the end of the
        // segment covered from 0 (below a disc above a gap, the gap's
        // lower end, not that disc's top)
        let reach = frontier(&found.runs).0;
        let run = |_: ()| shift_invert(cl, here, opts, left, Some(reach), seed);
        // the run ahead stops early only reaching down to where this one is
        // expected to end
        let ahead_floor = Some(w + found.expected_chord(w));
        // the second lane: a run at where the rule is expected to put the
        // next shift
        let guess = (lanes > 1 && found.walked + 1 < opts.max_shifts)
            .then(|| w + 0.7 * (next_shift(w, found.expected_chord(w)) - w))
            .filter(|&g| g <= omega_max && g > w && !axis_covered_at(&found.runs, g))
            .map(|g| walk_shift(found, opts.offset, g, Some(here)));
        // (none where the guess falls on a part of the axis that discs
        // certify already: it would certify nothing there). Without one,
        // once discs cover the axis above (this run fills a gap below),
        // the second lane goes off the axis, where `cover_region` would
        // go next. (Before that, the run that extends the top decides
        // much of what is left right of the axis: a run off the axis
        // chosen before it cost the paper reactor a run more on
        // 2026-12-24.)
        let beside = match guess {
            Some(g) => Some(Beside::Ahead(g)),
            None if lanes > 1 && w > 0.0 && left.is_none() => {
                let gap_start = frontier(&found.runs).0;
                off_axis_beside(polygon, found, opts, here, gap_start).map(Beside::Off)
            }
            None => None,
        };
        let (done, ahead) = if lanes > 1 {
            // the Ritz values of M^-1 T (once) after the run at 0, whose
            // real solves are the cheapest, so that the two lanes take
            // about as long
            let need_right = want_right && right.is_none();
            let ((done, r), ahead) = both(
                |_: ()| (run(()), need_right.then(|| right_ritz(cl, opts.krylov))),
                |_: ()| beside.map(|b| b.run(cl, opts, left, ahead_floor, seed + 1)),
            );
            if let Some(r) = r {
                right = Some(r?);
            }
            (done?, ahead.transpose()?)
        } else {
            (run(())?, None)
        };
        found.add_walk(done);
        if let (Some(b), Some(extra)) = (beside, ahead) {
            found.add_beside(b, extra);
        }
        // the next shift from the end of the covered segment i [0, reach]
        // (the run ahead may have extended it, or left a gap that the next
        // shift then fills)
        let (reach, w_top, r_top) = frontier(&found.runs);
        omega = (reach < omega_max).then(|| {
            let next = if w_top <= 0.0 {
                2.0 * r_top
            } else {
                next_shift(w_top, r_top)
            };
            // a disc above the segment that does not reach back to it:
            // the next shift goes into the gap between (at most at its middle)
            let above = found
                .runs
                .iter()
                .filter_map(|r| r.axis_interval())
                .map(|(a, _)| a)
                .filter(|&a| a > reach)
                .fold(f64::INFINITY, f64::min);
            let end = above.min(omega_max);
            last_disc(found, reach, end)
                .unwrap_or_else(|| next.min(0.5 * (reach + above)).min(omega_max))
        });
    }
    Ok(right)
}

/// The height of the last run the segment `i [reach, end]` left to cover
/// needs: its middle, when the chord a disc there is expected to certify
/// ([`Found::expected_chord`]) spans it. Centred there the disc has the same
/// margin at both ends; the walk's own next height (where it would touch
/// the covered segment) can lie at or beyond `end`, where half its chord
/// is wasted and its lower end is all margin it has: on the 38 318-unknown
/// 3-D bundle (2026-12-25) the run placed at `omega_max` = 197 certified a
/// chord down to 133 where the segment ended at 117, and the gap cost a run
/// of its own; at the middle, 157, the run certified `157 ± 48`.
fn last_disc(found: &Found, reach: f64, end: f64) -> Option<f64> {
    let mid = 0.5 * (reach + end);
    (found.last_walk.is_some() && found.expected_chord(mid) >= 0.5 * (end - reach)).then_some(mid)
}

/// How many runs go at once: two need two complex factorizations in the
/// budget at once (otherwise each run would evict the other's, step after
/// step).
fn lanes<O: Operator>(cl: &ClosedLoop<'_, O>, opts: &SpectrumOptions) -> usize {
    if cl.op.capacity().complex >= 2 {
        opts.lanes.clamp(1, 2)
    } else {
        1
    }
}

/// The end `reach` of the segment `i [0, reach]` that the discs cover
/// without a gap, and the height and axis chord (half-length) of the disc
/// that reaches it.
fn frontier(runs: &[ShiftRun]) -> (f64, f64, f64) {
    let mut iv: Vec<(f64, f64, f64, f64)> = runs
        .iter()
        .filter_map(|r| {
            r.axis_interval()
                .map(|(a, b)| (a, b, r.shift[1].abs(), 0.5 * (b - a)))
        })
        .collect();
    iv.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut reach, mut w, mut r) = (0.0, 0.0, 0.0);
    for (a, b, wi, ri) in iv {
        if a > reach {
            break;
        }
        if b > reach {
            (reach, w, r) = (b, wi, ri);
        }
    }
    (reach, w, r)
}

/// From a run at height `w` whose disc holds `i [w - radius, w + radius]`
/// of the axis to the next height: where a disc whose chord has 0.9 times
/// the same ratio to its height touches this one (`next - ρ' next = w +
/// radius`, `ρ' = 0.9 radius / w`, at most 1/2: chords grow about in
/// proportion to the distance from the eigenvalues near the axis, so the
/// shifts go up geometrically, at most doubling the disc's top), one
/// diameter from 0.
fn next_shift(w: f64, radius: f64) -> f64 {
    let top = w + radius;
    if w <= 0.0 {
        return 2.0 * radius;
    }
    let rho = (0.9 * radius / w).min(0.5);
    top / (1.0 - rho)
}

/// The highest point of the imaginary axis that a disc of `runs` covers.
fn axis_top(runs: &[ShiftRun]) -> f64 {
    runs.iter()
        .filter_map(|r| r.axis_interval())
        .map(|(_, b)| b)
        .fold(0.0, f64::max)
}

/// Run `a` and `b` at once on two threads (they share the closed loop and
/// its operator, whose solves take `&self`).
fn both<A: Send, B: Send>(
    a: impl FnOnce(()) -> A + Send,
    b: impl FnOnce(()) -> B + Send,
) -> (A, B) {
    std::thread::scope(|s| {
        let hb = s.spawn(|| b(()));
        let ra = a(());
        let rb = match hb.join() {
            Ok(rb) => rb,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        (ra, rb)
    })
}

/// The parts of `i [0, omega_max]` outside every certified disc.
pub fn axis_gaps(runs: &[ShiftRun], omega_max: f64) -> Vec<[f64; 2]> {
    let mut iv: Vec<(f64, f64)> = runs.iter().filter_map(|r| r.axis_interval()).collect();
    iv.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut gaps = Vec::new();
    let mut reach = 0.0f64;
    for (a, b) in iv {
        if a > reach && reach < omega_max {
            gaps.push([reach, a.min(omega_max)]);
        }
        reach = reach.max(b);
    }
    if reach < omega_max {
        gaps.push([reach, omega_max]);
    }
    gaps
}

/// The operator's shift `q = -σ` of the shift-invert point `σ` (`0.0 - σ`:
/// never `-0.0`, whose bits would miss the cached `q = 0` factorization).
fn shift_of(sigma: c64) -> c64 {
    c64::new(0.0 - sigma.re, 0.0 - sigma.im)
}

/// `(T - σ M)^-1 M x`, constrained (complex); a real `x` with a real shift
/// costs one real solve.
fn apply_si<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    sigma: c64,
    x: MatRef<'_, c64>,
) -> Result<Mat<c64>> {
    let (re, im) = split(x);
    let q = shift_of(sigma);
    if sigma.im == 0.0 && im.col_iter().all(|c| c.iter().all(|v| *v == 0.0)) {
        let y = cl.solve_real(q.re, cl.op.mul_m(re.as_ref()).as_ref())?;
        return Ok(Mat::from_fn(y.nrows(), y.ncols(), |i, j| {
            c64::new(y[(i, j)], 0.0)
        }));
    }
    let mx = join(
        cl.op.mul_m(re.as_ref()).as_ref(),
        cl.op.mul_m(im.as_ref()).as_ref(),
    );
    cl.solve_complex(q, mx.as_ref())
}

/// `(T - σ M) x` for complex `x`.
fn mul_shifted<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    sigma: c64,
    x: MatRef<'_, c64>,
) -> (Mat<f64>, Mat<f64>) {
    let (re, im) = split(x);
    let (ar, ai) = (cl.mul_a(re.as_ref()), cl.mul_a(im.as_ref()));
    let (mr, mi) = (cl.op.mul_m(re.as_ref()), cl.op.mul_m(im.as_ref()));
    // (T - σ M)(xr + i xi) = (T xr - σr M xr + σi M xi) + i (T xi - σr M xi - σi M xr)
    let r = &ar - sigma.re * &mr + sigma.im * &mi;
    let i = &ai - sigma.re * &mi - sigma.im * &mr;
    (r, i)
}

/// A deterministic complex start vector.
fn start(n: usize, seed: u64) -> Mat<c64> {
    let r = crate::algebra::krylov::start_vector(n, 0x2545F4914F6CDD1D ^ seed.wrapping_mul(0x9E37));
    Mat::from_fn(n, 1, |i, _| c64::new(r[(i, 0)], 0.0))
}

/// A disc whose radius is below this fraction of its distance from 0 is
/// small: the axis near it holds eigenvalues close together (advective 3-D
/// flows: radii of 3-4 at heights 40-90), and covering it disc by disc would
/// take many runs; such a run goes on to [`SMALL_DISC_KRYLOV`] times the
/// Krylov dimension, until its Ritz values there converge and it grows.
const SMALL_DISC: f64 = 0.35;

/// The walk up the axis puts its shifts right of it, at this many times
/// the axis chord a run is expected to certify (`x = OFFSET h`): the
/// eigenvalues nearest the axis lie left of it, so a disc centred at `x`
/// reaches about `x` farther and holds a chord of about
/// `sqrt(r0^2 + 2 r0 x)` where a disc on the axis holds `r0`; and it is
/// empty more often (no eigenvalue to converge: a short run). On the Re
/// 300 closed loop (2026-12-22) a run at `4 + 16i` certified a chord of
/// 5.6 with 25 vectors, one at `16i` a chord of 3.9 with 60, and the
/// radii of empty discs lay within 5 % of the distance to the nearest
/// eigenvalue of the dense pencil.
pub const OFFSET: f64 = 1.0;

/// Default of [`SpectrumOptions::cached_reach`]. A run at a cached shift
/// costs its solves but no factorization; the walk then goes on from the
/// end of the segment the discs cover, so a disc a little off the planned
/// one changes where the next shift goes, not what is certified. On the
/// paper reactor's final check (2026-12-25) RADI's shifts at `0.24 +
/// 0.29i` and `0.36 + 1.16i` took the places of the walk's at `0.08 +
/// 0.35i` and `1.04 + 1.31i`.
pub const CACHED_REACH: f64 = 0.5;
const SMALL_DISC_KRYLOV: usize = 2;

/// Checkpoints before 20 vectors, for runs off 0: an empty disc (no Ritz
/// pair accepted, and the Ritz value nearest the shift far from converged:
/// relative residual at least [`EARLY_EDGE`]) whose radius changed by at
/// most 5 % from the checkpoint before stops there. On the paper reactor's
/// closed loop (2026-12-24) the radii of its ten empty discs at 15 vectors
/// lay within -2 % and +2.2 % of those at 25, and the residuals of their
/// nearest Ritz values between 1e-2 and 1; such a disc keeps
/// [`EARLY_SAFETY`] of the smaller of its last two radii. A run with an
/// eigenvalue inside, or one whose nearest Ritz value is converging to an
/// eigenvalue (residual 4.5e-6 at 15 vectors for the Re 300 open loop's
/// unstable pair), goes on as before: once that eigenvalue is accepted the
/// disc grows past it.
///
/// A radius that still shrank from the check before may shrink as much
/// again: the kept radius is less that shrinkage too. On the closed loop
/// of the default solve of the Re 300 data (2026-12-25) a disc at
/// `0.78 + 3.43i` settled from 2.158 at 10 vectors to 2.081 at 15; 0.97
/// of the smaller, 2.019, held the eigenvalue `-1.19 + 3.72i` of the dense
/// pencil at 1.991 unfound. With the shrinkage taken off it keeps 1.945.
/// Discs that settled lose little: the final checks of the paper reactor
/// and of the 38 318-unknown 3-D bundle kept their 7 runs (181 and 166
/// solves); the Re 300 data's takes 8 runs and 219 solves against 7 and
/// 181, the price of the disc that held an eigenvalue unfound.
const EARLY_CHECKS: [usize; 2] = [10, 15];
const EARLY_SAFETY: f64 = 0.97;
const EARLY_EDGE: f64 = 1e-3;

/// One shift-invert Arnoldi run at `sigma` and its accepted eigenpairs (see
/// [`ritz_pairs`]). `left`: the part of the axis above the discs so far (a
/// disc that covers it needs to grow no further); `floor`: the height the
/// disc must reach down to for an early stop ([`EARLY_CHECKS`]; the end of
/// the covered segment below it, else a gap would cost another run), `None`
/// for no early stop (the runs off the axis, which cover what is left of
/// the search region with the radius a full run reaches).
fn shift_invert<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    sigma: c64,
    opts: &SpectrumOptions,
    left: Option<[f64; 2]>,
    floor: Option<f64>,
    seed: u64,
) -> Result<(ShiftRun, Vec<Pair>)> {
    let n = cl.n();
    let reused = cl.op.is_cached(shift_of(sigma));
    let kbase = opts.krylov.min(n.saturating_sub(1)).max(1);
    // a disc small against its height may grow to twice the vectors
    let kmax = (SMALL_DISC_KRYLOV * opts.krylov)
        .min(n.saturating_sub(1))
        .max(1);
    // room for the common case; a small disc's run grows it to kmax
    let mut v = start_basis(cl, sigma, kbase + 1, seed)?;
    let mut h = Mat::<c64>::zeros(kbase + 1, kbase);
    // ||M x|| <= m_bound for ||x|| = 1 (once per run): a candidate whose
    // residual cannot pass even with it is priced without forming its vector
    let m_bound = cl.op.mass_norm_bound();
    let shift = [sigma.re, sigma.im];
    let mut last: Option<Picture> = None;
    let mut early: Option<Picture> = None;
    let mut checked: Option<(Vec<Pair>, Picture)> = None;
    let mut k = kmax;
    for j in 0..kmax {
        if j + 1 >= v.ncols() {
            let zero = |_, _| c64::new(0.0, 0.0);
            v.resize_with(n, kmax + 1, zero);
            h.resize_with(kmax + 1, kmax, zero);
        }
        let w = apply_si(cl, sigma, v.as_ref().subcols(j, 1))?;
        if arnoldi_step(&mut v, &mut h, j, w)? {
            k = j + 1;
            break;
        }
        let at_base = j + 1 == kbase;
        if sigma != c64::new(0.0, 0.0) && EARLY_CHECKS.contains(&(j + 1)) && j + 1 < kbase {
            let (pairs, now) = ritz_pairs(cl, sigma, &v, &h, j + 1, opts.tol, m_bound, false)?;
            if let Some(radius) = early_stop(shift, &now, early.as_ref(), floor) {
                k = j + 1;
                checked = Some((pairs, Picture { radius, ..now }));
                break;
            }
            early = Some(now);
        }
        if (j + 1 >= 20 && (j + 1) % 5 == 0 && j + 1 < kmax) || (at_base && j + 1 < kmax) {
            let (pairs, now) = ritz_pairs(cl, sigma, &v, &h, j + 1, opts.tol, m_bound, false)?;
            if checkpoint_stop(shift, &now, last.as_ref(), left, j + 1 >= kbase) {
                k = j + 1;
                checked = Some((pairs, now));
                break;
            }
            last = Some(now);
        }
    }
    // the last checkpoint's pairs when it ended the run (without vectors)
    let (pairs, picture) = match checked {
        Some(done) if !opts.keep_vectors => done,
        checked => {
            let (pairs, now) =
                ritz_pairs(cl, sigma, &v, &h, k, opts.tol, m_bound, opts.keep_vectors)?;
            let radius = checked.map_or(now.radius, |(_, p)| p.radius.min(now.radius));
            (pairs, Picture { radius, ..now })
        }
    };
    let run = ShiftRun {
        shift: [sigma.re, sigma.im],
        krylov: k,
        accepted: pairs.len(),
        radius: picture.radius,
        reused,
    };
    Ok((run, pairs))
}

/// Room for `cols` Arnoldi vectors, the first one the normalized start
/// vector after one application of `(T - σ M)^-1 M` (which puts it on the
/// manifold).
fn start_basis<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    sigma: c64,
    cols: usize,
    seed: u64,
) -> Result<Mat<c64>> {
    let n = cl.n();
    let v0 = apply_si(cl, sigma, start(n, seed).as_ref())?;
    let nrm = v0.col(0).norm_l2();
    if !(nrm > 0.0) || !nrm.is_finite() {
        return Err(Error::Numerical(
            "spectrum: the start vector vanished on the manifold".into(),
        ));
    }
    let mut v = Mat::<c64>::zeros(n, cols);
    for i in 0..n {
        v[(i, 0)] = v0[(i, 0)] / c64::new(nrm, 0.0);
    }
    Ok(v)
}

/// The early checks ([`EARLY_CHECKS`]): the radius an empty disc keeps
/// when it stops at this check, or `None` to go on. It stops when its
/// radius settled since the check `before`, nothing was accepted, the Ritz
/// value nearest the shift is far from converged ([`EARLY_EDGE`]), the
/// disc is not small, and it reaches down to `floor` (`None`: never early).
fn early_stop(
    shift: [f64; 2],
    now: &Picture,
    before: Option<&Picture>,
    floor: Option<f64>,
) -> Option<f64> {
    let before = before?;
    let small = now.radius < SMALL_DISC * shift[0].hypot(shift[1]);
    let empty = now.accepted == 0 && now.edge >= EARLY_EDGE;
    // a radius still shrinking may shrink as much again
    let trend = (before.radius - now.radius).max(0.0);
    let radius = EARLY_SAFETY * (now.radius.min(before.radius) - trend);
    let reaches =
        floor.is_some_and(|a| axis_interval(shift, radius).is_some_and(|(lo, _)| lo <= a));
    (!small && empty && reaches && now.settled(before)).then_some(radius)
}

/// The checks from 20 vectors on: stop once past the Krylov dimension
/// (`past_base`) unless the disc is small against its height ([`SMALL_DISC`]:
/// many more runs would be needed to cover the axis there; its Ritz values
/// near the shift converge later, and then it grows), or once the picture
/// settled since the check `before` ([`Picture::settled`]: shifts far from
/// any eigenvalue stay cheap), or once the disc covers what is `left` of
/// the axis with the eigenvalues it had before (a larger disc would certify
/// nothing more there). Earlier stops miss eigenvalues inside the disc that
/// no Ritz value approaches yet, except for the empty discs of
/// [`early_stop`].
fn checkpoint_stop(
    shift: [f64; 2],
    now: &Picture,
    before: Option<&Picture>,
    left: Option<[f64; 2]>,
    past_base: bool,
) -> bool {
    let small = now.radius < SMALL_DISC * shift[0].hypot(shift[1]);
    if !small && past_base {
        return true;
    }
    let covers = left.is_some_and(|[a, b]| {
        axis_interval(shift, now.radius).is_some_and(|(lo, hi)| lo <= a && hi >= b)
    });
    before.is_some_and(|before| {
        (now.settled(before) && !small) || (now.accepted == before.accepted && covers)
    })
}

/// One Arnoldi step: orthogonalize `w = S v_j` against `v_0..v_j` (classical
/// Gram-Schmidt, twice) into `h`, store `v_{j+1}`. Returns `true` on an
/// invariant subspace.
fn arnoldi_step(v: &mut Mat<c64>, h: &mut Mat<c64>, j: usize, mut w: Mat<c64>) -> Result<bool> {
    for _ in 0..2 {
        let coef = v.as_ref().subcols(0, j + 1).adjoint() * &w;
        w -= v.as_ref().subcols(0, j + 1) * &coef;
        for i in 0..=j {
            h[(i, j)] += coef[(i, 0)];
        }
    }
    let beta = w.col(0).norm_l2();
    if !beta.is_finite() {
        return Err(Error::Numerical(
            "spectrum: Arnoldi vector not finite (singular shifted matrix?)".into(),
        ));
    }
    h[(j + 1, j)] = c64::new(beta, 0.0);
    let hn = h.as_ref().submatrix(0, 0, j + 2, j + 1).norm_l2();
    if !(beta > 1e-12 * hn) {
        return Ok(true);
    }
    for i in 0..w.nrows() {
        v[(i, j + 1)] = w[(i, 0)] / c64::new(beta, 0.0);
    }
    Ok(false)
}

/// A candidate eigenpair: value, relative residual, vector when kept.
type Pair = (c64, f64, Option<Mat<c64>>);

/// What a run shows at a checkpoint.
#[derive(Clone, Copy, Debug)]
struct Picture {
    accepted: usize,
    /// Distance from the shift to the nearest Ritz value not accepted.
    radius: f64,
    /// The relative residual (a lower bound of it) of that Ritz value.
    edge: f64,
}

impl Picture {
    /// Settled since `before`: the same eigenvalues accepted and the radius
    /// within 5 % (an empty disc, or a converged picture).
    fn settled(&self, before: &Picture) -> bool {
        self.accepted == before.accepted
            && (self.radius - before.radius).abs() <= 0.05 * before.radius
    }
}

/// The certified radius is this fraction of the distance to the nearest
/// Ritz value not accepted: that Ritz value approaches the eigenvalue
/// nearest the shift from inside the spectrum's hull, so the eigenvalue can
/// lie a little closer (on the Re 300 closed loop, 2026-12-22: up to 1.6 %
/// for a run right of the axis, against the dense pencil).
const RADIUS_SAFETY: f64 = 0.98;

/// The accepted Ritz pairs of a `k`-step run and the certified radius.
///
/// Residuals come from the Arnoldi relation `S V_k = V_k H_k + β v_{k+1}
/// e_k^T` with `S = (T - σ M)^-1 M`: for a Ritz pair `(θ, y)`, `x = V_k y`,
/// `λ = σ + 1/θ`, the residual in the original pencil is
/// `T x - λ M x = -(λ - σ) β y_k (T - σ M) v_{k+1}` (modulo `G~`), so one
/// projection of `(T - σ M) v_{k+1}` prices every candidate.
#[allow(clippy::too_many_arguments)]
fn ritz_pairs<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    sigma: c64,
    v: &Mat<c64>,
    h: &Mat<c64>,
    k: usize,
    tol: f64,
    m_bound: f64,
    keep: bool,
) -> Result<(Vec<Pair>, Picture)> {
    let n = v.nrows();
    let hk = h.as_ref().submatrix(0, 0, k, k).to_owned();
    let beta = h[(k, k - 1)].norm();
    // ||Π~ (T - σ M) v_{k+1}||
    let tail = if beta > 0.0 {
        let (r, i) = mul_shifted(cl, sigma, v.as_ref().subcols(k, 1));
        let p = cl
            .op
            .project(crate::algebra::sparse::hcat(r.as_ref(), i.as_ref()).as_ref())?;
        p.norm_l2()
    } else {
        0.0
    };
    let eig = hk
        .eigen()
        .map_err(|e| Error::Numerical(format!("spectrum: Hessenberg eigenvalues failed: {e:?}")))?;
    let (s, u) = (eig.S(), eig.U());
    let mut pairs = Vec::new();
    let mut radius = f64::INFINITY;
    let mut edge = f64::INFINITY;
    let mut farthest: f64 = 0.0;
    // |θ| tiny: eigenvalues at "infinity" (numerically: far beyond the
    // spectrum of interest), never accepted
    let tmax = (0..k).map(|i| s[i].norm()).fold(0.0, f64::max);
    for i in 0..k {
        let theta = s[i];
        if !(theta.norm() > 1e-10 * tmax) {
            continue;
        }
        let lambda = sigma + c64::new(1.0, 0.0) / theta;
        let dist = (lambda - sigma).norm();
        let y = u.col(i);
        let ynorm = y.norm_l2().max(1e-300);
        let res = dist * beta * (y[k - 1].norm() / ynorm) * tail;
        let rel_best = res / (2.0 * lambda.norm() * m_bound).max(1e-300);
        if rel_best > tol {
            if RADIUS_SAFETY * dist < radius {
                (radius, edge) = (RADIUS_SAFETY * dist, rel_best);
            }
            continue;
        }
        let xc = v.as_ref().subcols(0, k) * y;
        let x = Mat::from_fn(n, 1, |r, _| xc[r] / c64::new(ynorm, 0.0));
        let (xr, xi) = split(x.as_ref());
        let (mxr, mxi) = (cl.op.mul_m(xr.as_ref()), cl.op.mul_m(xi.as_ref()));
        let mnorm = (mxr.norm_l2().powi(2) + mxi.norm_l2().powi(2)).sqrt();
        let rel = res / (2.0 * lambda.norm() * mnorm).max(1e-300);
        if rel <= tol {
            let vec = keep.then(|| {
                let xmx: f64 = (0..n)
                    .map(|r| (x[(r, 0)].conj() * c64::new(mxr[(r, 0)], mxi[(r, 0)])).re)
                    .sum();
                normalize(&x, xmx)
            });
            pairs.push((lambda, rel, vec));
            farthest = farthest.max(dist);
        } else if RADIUS_SAFETY * dist < radius {
            (radius, edge) = (RADIUS_SAFETY * dist, rel);
        }
    }
    if !radius.is_finite() {
        radius = farthest;
    }
    let picture = Picture {
        accepted: pairs.len(),
        radius,
        edge,
    };
    Ok((pairs, picture))
}

/// `x / sqrt(x^H M x)` with the largest entry made real (a canonical phase).
fn normalize(x: &Mat<c64>, xmx: f64) -> Mat<c64> {
    let n = x.nrows();
    let s = 1.0 / xmx.max(1e-300).sqrt();
    let imax = (0..n)
        .max_by(|&a, &b| x[(a, 0)].norm().total_cmp(&x[(b, 0)].norm()))
        .unwrap_or(0);
    let ph = x[(imax, 0)].conj() / x[(imax, 0)].norm().max(1e-300);
    Mat::from_fn(n, 1, |i, _| x[(i, 0)] * ph * s)
}

/// Ritz values of `M^-1 T` on the manifold (Arnoldi with mass solves only):
/// where the spectrum may reach out to the right, away from the imaginary
/// axis.
fn right_ritz<O: Operator>(cl: &ClosedLoop<'_, O>, k: usize) -> Result<Vec<c64>> {
    let n = cl.n();
    let r0 = crate::algebra::krylov::start_vector(n, 0x51A7);
    let v0 = cl.op.solve_m(r0.as_ref())?;
    let ar = crate::algebra::krylov::arnoldi(
        |x| {
            let ax = cl.mul_a(x);
            cl.op.solve_m(ax.as_ref())
        },
        v0.as_ref(),
        k,
    )?;
    Ok(ar.ritz)
}

/// The certified discs of `runs` and their mirror images (the pencil is
/// real: an eigenvalue `λ` comes with `conj(λ)`).
fn discs_of(runs: &[ShiftRun]) -> Vec<Disc> {
    runs.iter()
        .flat_map(|r| {
            [
                Disc {
                    centre: r.shift,
                    radius: r.radius,
                },
                Disc {
                    centre: [r.shift[0], -r.shift[1]],
                    radius: r.radius,
                },
            ]
        })
        .collect()
}

/// The search region right of the imaginary axis, covered by shifts off the
/// axis (module docs, "what this guarantees"): while a point of the
/// region's polygon lies in no certified disc, and at most
/// `opts.max_off_axis` times, a shift-invert run at the uncovered candidate
/// point farthest from every eigenvalue found (the disc a run certifies
/// reaches about that far; rightmost first when none was found). With two
/// lanes a second run goes beside it, at the farthest candidate outside the
/// disc the first one is expected to certify. Returns the candidate points
/// still uncovered (empty: covered). A region the user gave
/// (`--omega-max`) is the axis segment alone: nothing to do.
fn cover_region<O: Operator>(
    cl: &ClosedLoop<'_, O>,
    opts: &SpectrumOptions,
    region: &SearchRegion,
    found: &mut Found,
) -> Result<Vec<[f64; 2]>> {
    if !region.is_polygon() {
        return Ok(vec![]);
    }
    let lanes = lanes(cl, opts);
    let poly = region.polygon();
    loop {
        let open = uncovered_points(&poly, &discs_of(&found.runs));
        if open.is_empty() || found.off_axis >= opts.max_off_axis {
            return Ok(open);
        }
        let Some(first) = off_axis_target(&open, found, |_| true) else {
            return Ok(open);
        };
        // beside it: outside the disc it is expected to certify
        let at = [first.re, first.im];
        let r = expected_radius(&found.eigenvalues, at);
        let beside = (lanes > 1 && found.off_axis + 1 < opts.max_off_axis)
            .then(|| off_axis_target(&open, found, |p| dist(*p, at) >= r))
            .flatten();
        let run = |p: c64, seed: u64| shift_invert(cl, p, opts, None, None, seed);
        let seed = 2000 + found.off_axis as u64;
        match beside {
            Some(second) => {
                let (a, b) = both(|_: ()| run(first, seed), |_: ()| run(second, seed + 1));
                found.add_off_axis(a?);
                found.add_off_axis(b?);
            }
            None => found.add_off_axis(run(first, seed)?),
        }
    }
}

/// The next shift off the axis among the uncovered points `open` of the
/// search region that `keep` accepts: the one farthest from every
/// eigenvalue found (the disc a run certifies reaches about that far;
/// rightmost first when none was found).
fn off_axis_target(
    open: &[[f64; 2]],
    found: &Found,
    keep: impl Fn(&[f64; 2]) -> bool,
) -> Option<c64> {
    let reach = |p: &[f64; 2]| expected_radius(&found.eigenvalues, *p);
    open.iter()
        .filter(|p| keep(p))
        .max_by(|a, b| reach(a).total_cmp(&reach(b)))
        .map(|p| c64::new(p[0], p[1].max(0.0)))
}

/// The radius a run at `p` is expected to certify: the distance to the
/// nearest eigenvalue found (or its mirror image), a little more the
/// farther right (rightmost first when none was found).
fn expected_radius(eigenvalues: &[Eigen], p: [f64; 2]) -> f64 {
    eigenvalues
        .iter()
        .flat_map(|e| [e.value(), e.value().conj()])
        .map(|l| (l - c64::new(p[0], p[1])).norm())
        .fold(f64::INFINITY, f64::min)
        .min(1e300)
        + 1e-6 * p[0]
}

/// The Ritz values `ritz` in the right half plane that no certified disc
/// contains, rightmost first.
fn uncovered_ritz(ritz: &[c64], runs: &[ShiftRun]) -> Vec<c64> {
    let mut out: Vec<c64> = ritz
        .iter()
        .copied()
        .filter(|t| t.re > 0.0 && t.im >= 0.0)
        .filter(|t| !runs.iter().any(|r| r.contains(*t)))
        .collect();
    out.sort_by(|a, b| b.re.total_cmp(&a.re));
    out
}

/// Add `λ` (its upper member for a pair) to `found` unless it is there
/// already; keep the smaller residual.
fn merge(found: &mut Vec<Eigen>, lambda: c64, res: f64, sigma: c64, x: Option<Mat<c64>>) {
    // a real pencil: λ and conj(λ) are one pair; a real eigenvalue has Im ~ 0
    let real = lambda.im.abs() <= 1e-10 * lambda.norm().max(1e-300);
    let (value, x) = if real {
        (c64::new(lambda.re, 0.0), x)
    } else if lambda.im < 0.0 {
        (
            lambda.conj(),
            x.map(|x| Mat::from_fn(x.nrows(), 1, |i, _| x[(i, 0)].conj())),
        )
    } else {
        (lambda, x)
    };
    // the same eigenvalue from two runs differs by about its residual times
    // its condition: up to 1e3 times the larger residual (at most 1e-5)
    let tol = |e: &Eigen| (1e3 * res.max(e.residual)).clamp(1e-7, 1e-5) * value.norm().max(1e-12);
    if let Some(e) = found
        .iter_mut()
        .find(|e| (e.value() - value).norm() <= tol(e))
    {
        if res < e.residual {
            e.re = value.re;
            e.im = value.im;
            e.residual = res;
            e.shift = [sigma.re, sigma.im];
            e.vector = x;
        }
        return;
    }
    found.push(Eigen {
        re: value.re,
        im: value.im,
        residual: res,
        shift: [sigma.re, sigma.im],
        vector: x,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_of_the_axis_is_covered_inside_a_disc_only() {
        let run = ShiftRun {
            shift: [3.0, 10.0],
            krylov: 15,
            accepted: 0,
            radius: 5.0,
            reused: false,
        };
        // the chord: 10 ± 4
        assert!(axis_covered_at(&[run.clone()], 7.0));
        assert!(axis_covered_at(&[run.clone()], 13.9));
        assert!(!axis_covered_at(&[run.clone()], 5.9));
        assert!(!axis_covered_at(&[run], 14.1));
    }

    #[test]
    fn the_last_run_goes_to_the_middle_of_what_one_disc_is_expected_to_span() {
        // the last run of the walk: a chord of 5 at height 10, so a disc
        // at height w is expected to certify 0.9 * 0.5 * w
        let found = Found {
            last_walk: Some((10.0, 5.0)),
            ..Found::default()
        };
        // [20, 30]: a disc at 25 is expected to hold 25 ± 11.25
        assert_eq!(last_disc(&found, 20.0, 30.0), Some(25.0));
        // [20, 60]: at 40, 40 ± 18 falls short of both ends: no last run yet
        assert_eq!(last_disc(&found, 20.0, 60.0), None);
        // nothing walked above 0 yet: no ratio to go by
        assert_eq!(last_disc(&Found::default(), 0.1, 0.2), None);
    }
}
