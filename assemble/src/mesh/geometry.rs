//! The reactor of the seed paper (Sect. 3, Fig. 1) and its coarse mesh.
//!
//! An inflow channel on the left and an outflow channel on the right, both of
//! width 1.0 and length 3.0; a reactor chamber of 5.0 x 7.0 between them; a
//! square obstacle of 1.5 x 1.5 inside the chamber. The paper leaves the
//! placements open; our defaults (all settable, see [`Reactor`]):
//!
//! * the chamber is 7.0 long in the flow direction (x) and 5.0 high (y);
//! * both channels are centred on the chamber's mid-height, y in [2, 3];
//! * the obstacle sits in the middle of the chamber in x (x in [5.75, 7.25])
//!   and is shifted up by half a channel width, y in [2.5, 4.0], so the
//!   inflow jet hits its lower half. This breaks the up-down symmetry of the
//!   flow (as any real reactor does) and keeps every coarse cell at an aspect
//!   ratio of at most 2: a centred obstacle would leave 0.25-wide strips
//!   between the obstacle's and the channel's edges.
//!
//! The origin is the lower-left corner of the inflow channel's bounding box:
//! the inflow boundary Γ_in is x = 0, the outflow boundary Γ_out is
//! x = 2 * channel_length + chamber_length.
//!
//! The coarse mesh is a tensor grid on the breakpoints of the geometry (channel
//! mouths, obstacle corners, control-segment ends), every interval split into
//! pieces no longer than `hmax`, every rectangle cut along one diagonal into two
//! right triangles whose refinement edge is that diagonal. Each pair shares its
//! refinement edge, which is the compatible labelling newest-vertex bisection
//! needs (see [`crate::refinement`]).

use crate::mesh::{Boundary, Mesh, Tag};
use flowlqr::{Error, Result};

/// Dimensions and placements of the reactor. Lengths in the units of the
/// paper (the channel width is 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Reactor {
    /// Length (x) of the inflow and of the outflow channel.
    pub channel_length: f64,
    /// Width (y) of both channels.
    pub channel_width: f64,
    /// Length of the chamber in the flow direction (x).
    pub chamber_length: f64,
    /// Height of the chamber (y).
    pub chamber_height: f64,
    /// Lower edge of both channels, measured from the chamber's bottom wall.
    pub channel_y: f64,
    /// Side of the square obstacle.
    pub obstacle_size: f64,
    /// Lower-left corner of the obstacle, measured from the chamber's lower-left corner.
    pub obstacle_x: f64,
    pub obstacle_y: f64,
    /// Number of control segments the inflow boundary is split into (equal parts,
    /// numbered from the bottom: `control1`, `control2`, ...). 0: no control segments.
    pub controls: usize,
    /// Longest edge of a coarse cell.
    pub hmax: f64,
}

impl Default for Reactor {
    fn default() -> Self {
        Reactor {
            channel_length: 3.0,
            channel_width: 1.0,
            chamber_length: 7.0,
            chamber_height: 5.0,
            channel_y: 2.0,
            obstacle_size: 1.5,
            obstacle_x: 2.75,
            obstacle_y: 2.5,
            controls: 2,
            hmax: 1.0,
        }
    }
}

/// An axis-aligned box `[x0, x1] x [y0, y1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] > self.x0 && p[0] < self.x1 && p[1] > self.y0 && p[1] < self.y1
    }
    pub fn area(&self) -> f64 {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }
}

impl Reactor {
    /// The inflow channel.
    pub fn inflow_channel(&self) -> Rect {
        Rect {
            x0: 0.0,
            y0: self.channel_y,
            x1: self.channel_length,
            y1: self.channel_y + self.channel_width,
        }
    }
    /// The chamber (obstacle included).
    pub fn chamber(&self) -> Rect {
        Rect {
            x0: self.channel_length,
            y0: 0.0,
            x1: self.channel_length + self.chamber_length,
            y1: self.chamber_height,
        }
    }
    /// The outflow channel.
    pub fn outflow_channel(&self) -> Rect {
        let x0 = self.channel_length + self.chamber_length;
        Rect {
            x0,
            y0: self.channel_y,
            x1: x0 + self.channel_length,
            y1: self.channel_y + self.channel_width,
        }
    }
    /// The obstacle.
    pub fn obstacle(&self) -> Rect {
        let x0 = self.channel_length + self.obstacle_x;
        Rect {
            x0,
            y0: self.obstacle_y,
            x1: x0 + self.obstacle_size,
            y1: self.obstacle_y + self.obstacle_size,
        }
    }
    /// Exact area of the flow domain.
    pub fn area(&self) -> f64 {
        self.inflow_channel().area() + self.chamber().area() + self.outflow_channel().area()
            - self.obstacle().area()
    }
    /// Exact length of the boundary part `b`; for `Boundary::Inflow` with
    /// `control = Some(k)`, see [`Reactor::control_length`].
    pub fn boundary_length(&self, b: Boundary) -> f64 {
        match b {
            Boundary::Inflow | Boundary::Outflow => self.channel_width,
            Boundary::Obstacle => 4.0 * self.obstacle_size,
            Boundary::Wall => {
                4.0 * self.channel_length
                    + 2.0 * (self.chamber_height - self.channel_width)
                    + 2.0 * self.chamber_length
            }
        }
    }
    /// Exact length of one control segment.
    pub fn control_length(&self) -> f64 {
        self.channel_width / self.controls.max(1) as f64
    }

    /// Check that the placements describe a connected domain with the obstacle
    /// strictly inside the chamber.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::Input(format!("reactor geometry: {m}")));
        let all = [
            self.channel_length,
            self.channel_width,
            self.chamber_length,
            self.chamber_height,
            self.obstacle_size,
            self.hmax,
        ];
        if all.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return bad("lengths, widths, the obstacle size and hmax must be positive");
        }
        if self.channel_y < 0.0 || self.channel_y + self.channel_width > self.chamber_height {
            return bad("the channels must open into the chamber (0 <= channel_y, channel_y + channel_width <= chamber_height)");
        }
        let (ox, oy, s) = (self.obstacle_x, self.obstacle_y, self.obstacle_size);
        if !(ox > 0.0 && oy > 0.0 && ox + s < self.chamber_length && oy + s < self.chamber_height) {
            return bad("the obstacle must lie strictly inside the chamber");
        }
        if self.controls > 64 {
            return bad("at most 64 control segments");
        }
        Ok(())
    }

    fn inside(&self, p: [f64; 2]) -> bool {
        (self.chamber().contains(p)
            || self.inflow_channel().contains(p)
            || self.outflow_channel().contains(p))
            && !self.obstacle().contains(p)
    }

    /// The coarse mesh described in the module documentation.
    pub fn coarse_mesh(&self) -> Result<Mesh> {
        self.validate()?;
        let ic = self.inflow_channel();
        let ch = self.chamber();
        let oc = self.outflow_channel();
        let ob = self.obstacle();
        let mut xs = vec![ic.x0, ic.x1, ob.x0, ob.x1, oc.x0, oc.x1];
        let mut ys = vec![ch.y0, ic.y0, ic.y1, ob.y0, ob.y1, ch.y1];
        for k in 1..self.controls {
            ys.push(ic.y0 + self.channel_width * k as f64 / self.controls as f64);
        }
        let xs = subdivide(&mut xs, self.hmax);
        let ys = subdivide(&mut ys, self.hmax);
        let (nx, ny) = (xs.len(), ys.len());
        let cell_inside = |i: usize, j: usize| -> bool {
            i + 1 < nx
                && j + 1 < ny
                && self.inside([0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1])])
        };
        // vertices of inside cells, numbered row by row
        let mut vid = vec![usize::MAX; nx * ny];
        let mut vertices = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let used = (i > 0 && j > 0 && cell_inside(i - 1, j - 1))
                    || (j > 0 && cell_inside(i, j - 1))
                    || (i > 0 && cell_inside(i - 1, j))
                    || cell_inside(i, j);
                if used {
                    vid[j * nx + i] = vertices.len();
                    vertices.push([xs[i], ys[j]]);
                }
            }
        }
        let v = |i: usize, j: usize| vid[j * nx + i];
        let mut triangles = Vec::new();
        let mut boundary = Vec::new();
        let xout = oc.x1;
        let tag_of = |a: [f64; 2], b: [f64; 2]| -> Tag {
            let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
            let on = |x: f64, y: f64| (x - y).abs() <= 1e-12 * (1.0 + y.abs());
            if on(mid[0], 0.0) {
                let control = if self.controls > 0 {
                    let k = ((mid[1] - ic.y0) / self.control_length()).floor() as usize;
                    Some(k.min(self.controls - 1) as u16 + 1)
                } else {
                    None
                };
                Tag {
                    kind: Boundary::Inflow,
                    control,
                }
            } else if on(mid[0], xout) {
                Tag::plain(Boundary::Outflow)
            } else if mid[0] >= ob.x0 - 1e-12
                && mid[0] <= ob.x1 + 1e-12
                && mid[1] >= ob.y0 - 1e-12
                && mid[1] <= ob.y1 + 1e-12
            {
                Tag::plain(Boundary::Obstacle)
            } else {
                Tag::plain(Boundary::Wall)
            }
        };
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                if !cell_inside(i, j) {
                    continue;
                }
                let (p00, p10, p11, p01) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
                if (i + j) % 2 == 0 {
                    triangles.push([p10, p11, p00]);
                    triangles.push([p01, p00, p11]);
                } else {
                    triangles.push([p00, p10, p01]);
                    triangles.push([p11, p01, p10]);
                }
                // boundary sides, counter-clockwise around the cell
                let sides = [
                    (p00, p10, j == 0 || !cell_inside(i, j - 1)),
                    (p10, p11, !cell_inside(i + 1, j)),
                    (p11, p01, !cell_inside(i, j + 1)),
                    (p01, p00, i == 0 || !cell_inside(i - 1, j)),
                ];
                for (a, b, on_boundary) in sides {
                    if on_boundary {
                        boundary.push(([a, b], tag_of(vertices[a], vertices[b])));
                    }
                }
            }
        }
        let generation = vec![0; triangles.len()];
        Mesh::new(vertices, triangles, generation, boundary)
    }
}

/// Sort and deduplicate breakpoints, then split every interval into equal
/// pieces no longer than `hmax`.
fn subdivide(p: &mut Vec<f64>, hmax: f64) -> Vec<f64> {
    p.sort_by(|a, b| a.total_cmp(b));
    p.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * (1.0 + b.abs()));
    let mut out = vec![p[0]];
    for w in p.windows(2) {
        let n = ((w[1] - w[0]) / hmax - 1e-9).ceil().max(1.0) as usize;
        for k in 1..=n {
            out.push(if k == n {
                w[1]
            } else {
                w[0] + (w[1] - w[0]) * k as f64 / n as f64
            });
        }
    }
    out
}

/// Sides of a rectangle, for [`rectangle`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Bottom,
    Right,
    Top,
    Left,
}

/// A structured mesh of the rectangle `[x0, x1] x [y0, y1]` with `nx x ny`
/// cells cut along alternating diagonals (compatible newest-vertex labelling),
/// boundary edges tagged by `tag(side, midpoint)`. Used for channels and
/// manufactured solutions.
pub fn rectangle(
    r: Rect,
    nx: usize,
    ny: usize,
    tag: impl Fn(Side, [f64; 2]) -> Tag,
) -> Result<Mesh> {
    if nx == 0 || ny == 0 || !(r.x1 > r.x0 && r.y1 > r.y0) {
        return Err(Error::Input("rectangle: empty".into()));
    }
    let xs: Vec<f64> = (0..=nx)
        .map(|i| r.x0 + (r.x1 - r.x0) * i as f64 / nx as f64)
        .collect();
    let ys: Vec<f64> = (0..=ny)
        .map(|j| r.y0 + (r.y1 - r.y0) * j as f64 / ny as f64)
        .collect();
    let v = |i: usize, j: usize| j * (nx + 1) + i;
    let mut vertices = Vec::with_capacity((nx + 1) * (ny + 1));
    for y in &ys {
        for x in &xs {
            vertices.push([*x, *y]);
        }
    }
    let mut triangles = Vec::new();
    let mut boundary = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (p00, p10, p11, p01) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
            if (i + j) % 2 == 0 {
                triangles.push([p10, p11, p00]);
                triangles.push([p01, p00, p11]);
            } else {
                triangles.push([p00, p10, p01]);
                triangles.push([p11, p01, p10]);
            }
        }
    }
    let mid = |a: usize, b: usize, vs: &Vec<[f64; 2]>| {
        [0.5 * (vs[a][0] + vs[b][0]), 0.5 * (vs[a][1] + vs[b][1])]
    };
    for i in 0..nx {
        let (a, b) = (v(i, 0), v(i + 1, 0));
        boundary.push(([a, b], tag(Side::Bottom, mid(a, b, &vertices))));
        let (a, b) = (v(i + 1, ny), v(i, ny));
        boundary.push(([a, b], tag(Side::Top, mid(a, b, &vertices))));
    }
    for j in 0..ny {
        let (a, b) = (v(nx, j), v(nx, j + 1));
        boundary.push(([a, b], tag(Side::Right, mid(a, b, &vertices))));
        let (a, b) = (v(0, j + 1), v(0, j));
        boundary.push(([a, b], tag(Side::Left, mid(a, b, &vertices))));
    }
    let generation = vec![0; triangles.len()];
    Mesh::new(vertices, triangles, generation, boundary)
}
