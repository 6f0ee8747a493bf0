//! The second built-in geometry: the Schäfer-Turek channel with a cylinder
//! (Schäfer & Turek 1996, "Benchmark computations of laminar flow around a
//! cylinder"): channel `[0, 2.2] x [0, 0.41]`, cylinder of diameter 0.1
//! centred at (0.2, 0.2), parabolic inflow on x = 0, outflow on x = 2.2.
//!
//! Scaling (the benchmark's): `ν = 1e-3`, so `Re = U_mean D / ν` with the
//! mean inflow velocity `U_mean = 2/3 U_peak`: `--re 20` is the steady case
//! 2D-1 (`U_peak = 0.3`), `--re 100` the periodic case 2D-2 (`U_peak = 1.5`),
//! whose steady state is unstable (the wake sheds vortices).
//!
//! Control: `controls` segments on the cylinder surface (1: an arc around the
//! top, 2: arcs around the top and the bottom, symmetric about the horizontal
//! axis as in the NSE cylinder data of `../shared/data`), each `control_arc`
//! degrees wide (default 45: two edges of the coarse circle, 25 % of the
//! surface for two; an edge belongs to an arc when its midpoint does), in
//! `obstacle` as well. Outputs: the vertical velocity at the wake probes [`PROBES`].
//!
//! The coarse mesh is structured: an O-grid of four mapped blocks between the
//! cylinder and the square `[0.1, 0.3]^2` (graded towards the cylinder) and
//! tensor-grid blocks for the rest of the channel; every quadrilateral cut
//! along one diagonal, the refinement edge of both halves (the compatible
//! labelling newest-vertex bisection needs). Refinement puts every new
//! vertex of the cylinder's boundary on the circle ([`snap_to_circle`]).

use crate::levels::Level;
use crate::mesh::{Boundary, Mesh, Tag};
use crate::refinement::Rule;
use flowlqr::{Error, Result};
use std::collections::HashMap;
use std::f64::consts::PI;

/// Channel length.
pub const L: f64 = 2.2;
/// Channel height.
pub const H: f64 = 0.41;
/// Cylinder centre and radius.
pub const CX: f64 = 0.2;
pub const CY: f64 = 0.2;
pub const R: f64 = 0.05;
/// Kinematic viscosity of the benchmark.
pub const NU: f64 = 1e-3;
/// Wake probes (x, y): the outputs are the vertical velocity there.
pub const PROBES: [[f64; 2]; 3] = [[0.35, 0.2], [0.5, 0.2], [0.7, 0.2]];

/// The peak inflow velocity of a Reynolds number `U_mean D / ν`.
pub fn inflow_peak(re: f64) -> f64 {
    1.5 * re * NU / (2.0 * R)
}

/// The channel with the cylinder.
#[derive(Clone, Debug, PartialEq)]
pub struct Cylinder {
    /// Control segments on the cylinder: 0, 1 (top) or 2 (top and bottom).
    pub controls: usize,
    /// Width of each control arc, degrees.
    pub control_arc: f64,
    /// Cells along each quarter of the circle.
    pub na: usize,
    /// Cells across the O-grid ring.
    pub nr: usize,
    /// Cells in y below and above the square.
    pub ny_lo: usize,
    pub ny_hi: usize,
    /// Cells in x left of and right of the square.
    pub nx_left: usize,
    pub nx_right: usize,
}

impl Default for Cylinder {
    fn default() -> Self {
        Cylinder {
            controls: 2,
            control_arc: 45.0,
            na: 4,
            nr: 3,
            ny_lo: 2,
            ny_hi: 2,
            nx_left: 2,
            nx_right: 16,
        }
    }
}

/// The levels of the cylinder: (global, wake, cylinder) bisection counts,
/// the wake being `[0.15, 1.2] x [0.1, 0.3]`.
pub const LEVELS: [Level; 5] = [
    Level {
        name: "coarse",
        global: 0,
        outflow: 0,
        obstacle: 0,
        note: "the coarse mesh itself (tests)",
    },
    Level {
        name: "tiny",
        global: 1,
        outflow: 3,
        obstacle: 4,
        note: "quick end-to-end runs and CI",
    },
    Level {
        name: "small",
        global: 2,
        outflow: 4,
        obstacle: 6,
        note: "a few seconds per solve",
    },
    Level {
        name: "medium",
        global: 3,
        outflow: 6,
        obstacle: 8,
        note: "the DFG benchmarks to a few per cent",
    },
    Level {
        name: "fine",
        global: 5,
        outflow: 8,
        obstacle: 10,
        note: "the DFG benchmarks to a fraction of a per cent",
    },
];

/// A cylinder level by name, or `G/W/C` counts.
pub fn level(name: &str) -> Result<Level> {
    if let Some(l) = LEVELS.iter().find(|l| l.name.eq_ignore_ascii_case(name)) {
        return Ok(*l);
    }
    let lv = crate::levels::level(name).map_err(|_| {
        let names: Vec<_> = LEVELS.iter().map(|l| l.name).collect();
        Error::Input(format!(
            "unknown cylinder level `{name}`; levels are {} or G/W/C bisection counts (global, wake, cylinder) such as 2/4/6",
            names.join(", ")
        ))
    })?;
    if lv.name != "custom" {
        let names: Vec<_> = LEVELS.iter().map(|l| l.name).collect();
        return Err(Error::Input(format!(
            "`{name}` is a level of the reactor; the cylinder's are {} or G/W/C",
            names.join(", ")
        )));
    }
    Ok(lv)
}

/// The refinement rules of a level on the cylinder.
pub fn rules(lv: &Level) -> Vec<Rule> {
    vec![
        Rule::Everywhere(lv.global),
        Rule::Region {
            x0: 0.15,
            y0: 0.1,
            x1: 1.2,
            y1: 0.3,
            k: lv.outflow,
        },
        Rule::Touching(Boundary::Obstacle, lv.obstacle),
    ]
}

/// Move every vertex of the cylinder's boundary radially onto the circle
/// (after each bisection round: the new midpoints of its chords).
pub fn snap_to_circle(mesh: &mut Mesh) {
    let mut on = vec![false; mesh.vertices.len()];
    for ([a, b], t) in &mesh.boundary {
        if t.kind == Boundary::Obstacle {
            on[*a] = true;
            on[*b] = true;
        }
    }
    for (v, p) in mesh.vertices.iter_mut().enumerate() {
        if on[v] {
            let (dx, dy) = (p[0] - CX, p[1] - CY);
            let d = (dx * dx + dy * dy).sqrt();
            if d > 0.0 {
                *p = [CX + R * dx / d, CY + R * dy / d];
            }
        }
    }
}

impl Cylinder {
    /// Check the parameters.
    pub fn validate(&self) -> Result<()> {
        if self.controls > 2 {
            return Err(Error::Input(format!(
                "the cylinder takes 0, 1 or 2 control segments, got --controls {}",
                self.controls
            )));
        }
        if !(self.control_arc > 0.0 && self.control_arc <= 90.0) {
            return Err(Error::Input(format!(
                "control arcs must be in (0, 90] degrees, got {}",
                self.control_arc
            )));
        }
        Ok(())
    }

    /// The coarse mesh (module docs).
    pub fn coarse_mesh(&self) -> Result<Mesh> {
        self.validate()?;
        let mut b = Blocks::default();
        // ring: side k of the square from the corner at angle θ0 to θ0 + π/2
        let corners = [[0.3, 0.1], [0.3, 0.3], [0.1, 0.3], [0.1, 0.1]];
        for k in 0..4 {
            let (p0, p1) = (corners[k], corners[(k + 1) % 4]);
            let th0 = -PI / 4.0 + k as f64 * PI / 2.0;
            let f = move |s: f64, t: f64| {
                let th = th0 + s * PI / 2.0;
                let c = [CX + R * th.cos(), CY + R * th.sin()];
                let q = [p0[0] + s * (p1[0] - p0[0]), p0[1] + s * (p1[1] - p0[1])];
                // graded towards the cylinder
                let t = t * t * 0.5 + t * 0.5;
                [c[0] + t * (q[0] - c[0]), c[1] + t * (q[1] - c[1])]
            };
            b.block(&f, self.na, self.nr);
        }
        let rect = |x0: f64, x1: f64, y0: f64, y1: f64, gx: f64| {
            move |s: f64, t: f64| [x0 + (x1 - x0) * s.powf(gx), y0 + (y1 - y0) * t]
        };
        b.block(&rect(0.1, 0.3, 0.0, 0.1, 1.0), self.na, self.ny_lo);
        b.block(&rect(0.1, 0.3, 0.3, H, 1.0), self.na, self.ny_hi);
        for (y0, y1, ny) in [
            (0.0, 0.1, self.ny_lo),
            (0.1, 0.3, self.na),
            (0.3, H, self.ny_hi),
        ] {
            b.block(&rect(0.0, 0.1, y0, y1, 1.0), self.nx_left, ny);
            b.block(&rect(0.3, L, y0, y1, 1.6), self.nx_right, ny);
        }
        let boundary = b.boundary(|m| self.tag(m));
        let gen = vec![0; b.tris.len()];
        Mesh::new(b.verts, b.tris, gen, boundary)
    }

    /// The tag of a boundary edge with midpoint `m`.
    fn tag(&self, m: [f64; 2]) -> Tag {
        let kind = if m[0] < 1e-12 {
            Boundary::Inflow
        } else if m[0] > L - 1e-12 {
            Boundary::Outflow
        } else if ((m[0] - CX).powi(2) + (m[1] - CY).powi(2)).sqrt() < 2.0 * R {
            Boundary::Obstacle
        } else {
            Boundary::Wall
        };
        let half = 0.5 * self.control_arc.to_radians();
        let th = (m[1] - CY).atan2(m[0] - CX);
        let control = if kind != Boundary::Obstacle {
            None
        } else if self.controls >= 1 && (th - PI / 2.0).abs() < half {
            Some(1)
        } else if self.controls >= 2 && (th + PI / 2.0).abs() < half {
            Some(2)
        } else {
            None
        };
        Tag { kind, control }
    }
}

/// Structured blocks glued at coinciding vertices.
#[derive(Default)]
struct Blocks {
    verts: Vec<[f64; 2]>,
    index: HashMap<(i64, i64), usize>,
    tris: Vec<[usize; 3]>,
}

impl Blocks {
    fn vid(&mut self, p: [f64; 2]) -> usize {
        let k = ((p[0] * 1e9).round() as i64, (p[1] * 1e9).round() as i64);
        let verts = &mut self.verts;
        *self.index.entry(k).or_insert_with(|| {
            verts.push(p);
            verts.len() - 1
        })
    }

    /// The image of the unit square under `f`, `nx x ny` cells, each cut
    /// along its diagonal (the refinement edge of both halves; entry 0 of a
    /// triangle is its newest vertex).
    fn block(&mut self, f: &dyn Fn(f64, f64) -> [f64; 2], nx: usize, ny: usize) {
        let mut id = vec![0; (nx + 1) * (ny + 1)];
        for j in 0..=ny {
            for i in 0..=nx {
                id[j * (nx + 1) + i] = self.vid(f(i as f64 / nx as f64, j as f64 / ny as f64));
            }
        }
        for j in 0..ny {
            for i in 0..nx {
                let (a, b, c, d) = (
                    id[j * (nx + 1) + i],
                    id[j * (nx + 1) + i + 1],
                    id[(j + 1) * (nx + 1) + i + 1],
                    id[(j + 1) * (nx + 1) + i],
                );
                for t in [[b, c, a], [d, a, c]] {
                    let (p, q, r) = (self.verts[t[0]], self.verts[t[1]], self.verts[t[2]]);
                    let ar = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
                    self.tris
                        .push(if ar > 0.0 { t } else { [t[0], t[2], t[1]] });
                }
            }
        }
    }

    /// The edges used once, oriented with the domain on the left, tagged.
    fn boundary(&self, tag: impl Fn([f64; 2]) -> Tag) -> Vec<([usize; 2], Tag)> {
        let mut count: HashMap<(usize, usize), (usize, usize, u8)> = HashMap::new();
        for t in &self.tris {
            for i in 0..3 {
                let (a, b) = (t[i], t[(i + 1) % 3]);
                count.entry((a.min(b), a.max(b))).or_insert((a, b, 0)).2 += 1;
            }
        }
        let mut boundary: Vec<([usize; 2], Tag)> = count
            .values()
            .filter(|c| c.2 == 1)
            .map(|&(a, b, _)| {
                let (pa, pb) = (self.verts[a], self.verts[b]);
                ([a, b], tag([0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])]))
            })
            .collect();
        boundary.sort_by_key(|e| e.0);
        boundary
    }
}
