//! Small synthetic bundles with the structure of the seed paper's system: a
//! marker-and-cell (MAC) finite-difference discretization of the Oseen
//! equations in a closed rectangular box `[0, nx h] x [0, 1]` (no-slip walls),
//! coupled to a cell-centred diffusion-convection equation, all with the
//! lumped mass `h^2`:
//!
//! ```text
//! Mz z' = (-ν S - N_w + σ Mz) z + G p + Bz u,   0 = G^T z
//! Mc c' = (-κ S_c - N_w) c - Rw z,               y = Cz z + Cc c
//! ```
//!
//! `N_w` is centred convection by a constant wind, `Rw` discretizes
//! `(z·∇) c_w` for the field `c_w = x / Lx + 0.3 sin(π y)`, and `σ > 0`
//! destabilizes the flow. `G = D^T` with `D` the cell divergence, with one
//! pressure unknown removed (the box fixes the pressure only up to a constant),
//! so `G` has full column rank. The concentration is fixed (Dirichlet) on the
//! left wall, insulated elsewhere. Used by tests against the dense reference
//! and as the `assemble synthetic` example generator.

use crate::algebra::sparse::Csc;
use crate::format::bundle::{Bundle, Manifest};
use faer::Mat;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Parameters of a synthetic bundle.
#[derive(Clone, Debug)]
pub struct Synthetic {
    pub nx: usize,
    pub ny: usize,
    /// Viscosity ν.
    pub nu: f64,
    /// Diffusivity κ.
    pub kappa: f64,
    /// Constant wind (a, b).
    pub wind: (f64, f64),
    /// Destabilizing reaction σ.
    pub sigma: f64,
    /// Include the concentration (nc = nx ny).
    pub concentration: bool,
    /// Include a velocity output row Cz.
    pub velocity_output: bool,
}

impl Default for Synthetic {
    fn default() -> Self {
        Synthetic {
            nx: 8,
            ny: 6,
            nu: 0.05,
            kappa: 0.05,
            wind: (1.0, 0.2),
            sigma: 0.0,
            concentration: true,
            velocity_output: false,
        }
    }
}

struct Trip {
    r: Vec<usize>,
    c: Vec<usize>,
    v: Vec<f64>,
}
impl Trip {
    fn new() -> Self {
        Trip {
            r: vec![],
            c: vec![],
            v: vec![],
        }
    }
    fn add(&mut self, i: usize, j: usize, x: f64) {
        self.r.push(i);
        self.c.push(j);
        self.v.push(x);
    }
    fn csc(&self, n: usize, m: usize) -> Csc {
        Csc::from_triplets(n, m, &self.r, &self.c, &self.v)
    }
}

/// The MAC grid of `nx x ny` cells of width `h` and its unknowns: `u` on
/// the vertical faces `(i, j)`, `i in 1..nx`, `v` on the horizontal faces,
/// `j in 1..ny`, `p` and `c` in the cells.
struct Grid {
    nx: usize,
    ny: usize,
    h: f64,
    lx: f64,
    nu_u: usize,
}

impl Grid {
    fn new(nx: usize, ny: usize) -> Grid {
        let h = 1.0 / ny as f64;
        Grid {
            nx,
            ny,
            h,
            lx: nx as f64 * h,
            nu_u: (nx - 1) * ny,
        }
    }
    /// Velocity unknowns.
    fn nv(&self) -> usize {
        self.nu_u + self.nx * (self.ny - 1)
    }
    /// Cells.
    fn cells(&self) -> usize {
        self.nx * self.ny
    }
    fn u(&self, i: usize, j: usize) -> usize {
        (i - 1) * self.ny + j
    }
    fn v(&self, i: usize, j: usize) -> usize {
        self.nu_u + i * (self.ny - 1) + (j - 1)
    }
    fn pc(&self, i: usize, j: usize) -> usize {
        i * self.ny + j
    }
}

impl Synthetic {
    /// Build the bundle in memory: the velocity blocks, the inputs and
    /// outputs, the concentration blocks, the manifest.
    pub fn bundle(&self) -> Bundle {
        let gr = Grid::new(self.nx, self.ny);
        let nv = gr.nv();
        let (mz, az, g) = (
            Csc::identity(nv).scaled(gr.h * gr.h),
            self.velocity_operator(&gr),
            gradient(&gr),
        );
        let bz = inputs(&gr);
        let mut cz = self.velocity_output.then(|| velocity_output(&gr));
        let (mut mc, mut ac, mut rw, mut cc) = (None, None, None, None);
        if self.concentration {
            let nc = gr.cells();
            mc = Some(Csc::identity(nc).scaled(gr.h * gr.h));
            ac = Some(self.transport_operator(&gr));
            let (r, c) = coupling_and_output(&gr);
            (rw, cc) = (Some(r), Some(c));
        }
        // Cz and Cc must have the same number of rows: pad with zeros
        if cz.is_none() && cc.is_none() {
            let mut c = Mat::<f64>::zeros(1, nv);
            for j in 0..gr.ny / 2 {
                c[(0, gr.u(gr.nx / 2, j))] = gr.h * gr.h;
            }
            cz = Some(c);
        }
        let nc = mc.as_ref().map_or(0, |m: &Csc| m.nrows);
        Bundle {
            dir: PathBuf::from("<synthetic>"),
            manifest: self.manifest(nv, g.ncols, nc),
            mz,
            az,
            g: Some(g),
            mc,
            ac,
            rw,
            bz,
            bc: None,
            cz,
            cc,
            k0: None,
            files: BTreeMap::new(),
        }
    }

    /// `-ν S - N_w + σ Mz`: the 5-point stencil on each component grid, the
    /// centred convection by the wind, the destabilizing reaction.
    fn velocity_operator(&self, gr: &Grid) -> Csc {
        let (nx, ny, h) = (gr.nx, gr.ny, gr.h);
        let (a, b) = self.wind;
        let mut az = Trip::new();
        let stencil = |t: &mut Trip, me: usize, nbrs: [Option<usize>; 4]| {
            // nbrs: east, west, north, south
            t.add(me, me, -4.0 * self.nu + self.sigma * h * h);
            for (k, nb) in nbrs.iter().enumerate() {
                if let Some(o) = nb {
                    let conv = match k {
                        0 => -a * h / 2.0,
                        1 => a * h / 2.0,
                        2 => -b * h / 2.0,
                        _ => b * h / 2.0,
                    };
                    t.add(me, *o, self.nu + conv);
                }
            }
        };
        for i in 1..nx {
            for j in 0..ny {
                let e = (i + 1 < nx).then(|| gr.u(i + 1, j));
                let w = (i > 1).then(|| gr.u(i - 1, j));
                let n = (j + 1 < ny).then(|| gr.u(i, j + 1));
                let s = (j > 0).then(|| gr.u(i, j - 1));
                stencil(&mut az, gr.u(i, j), [e, w, n, s]);
            }
        }
        for i in 0..nx {
            for j in 1..ny {
                let e = (i + 1 < nx).then(|| gr.v(i + 1, j));
                let w = (i > 0).then(|| gr.v(i - 1, j));
                let n = (j + 1 < ny).then(|| gr.v(i, j + 1));
                let s = (j > 1).then(|| gr.v(i, j - 1));
                stencil(&mut az, gr.v(i, j), [e, w, n, s]);
            }
        }
        az.csc(gr.nv(), gr.nv())
    }

    /// `-κ S_c - N_w` on the cells, Dirichlet on the left wall, insulated
    /// elsewhere.
    fn transport_operator(&self, gr: &Grid) -> Csc {
        let (nx, ny, h) = (gr.nx, gr.ny, gr.h);
        let (a, b) = self.wind;
        let mut t = Trip::new();
        for i in 0..nx {
            for j in 0..ny {
                let me = gr.pc(i, j);
                let mut diag = 0.0;
                let nb = [
                    ((i + 1 < nx).then(|| gr.pc(i + 1, j)), -a * h / 2.0),
                    ((i > 0).then(|| gr.pc(i - 1, j)), a * h / 2.0),
                    ((j + 1 < ny).then(|| gr.pc(i, j + 1)), -b * h / 2.0),
                    ((j > 0).then(|| gr.pc(i, j - 1)), b * h / 2.0),
                ];
                for (o, conv) in nb {
                    if let Some(o) = o {
                        t.add(me, o, self.kappa + conv);
                        diag -= self.kappa;
                    }
                }
                if i == 0 {
                    diag -= 2.0 * self.kappa; // Dirichlet on the left wall
                }
                t.add(me, me, diag);
            }
        }
        t.csc(gr.cells(), gr.cells())
    }

    /// The manifest: sizes and a description of the parameters.
    fn manifest(&self, nv: usize, np: usize, nc: usize) -> Manifest {
        let mut manifest = Manifest::new();
        manifest.nv = Some(nv);
        manifest.np = Some(np);
        manifest.nc = Some(nc);
        manifest.m = Some(2);
        manifest.mc = Some(0);
        manifest.p = Some(1);
        manifest.description = format!(
            "synthetic MAC Oseen{} box, nx = {}, ny = {}, nu = {}, kappa = {}, wind = {:?}, sigma = {}",
            if self.concentration { " + transport" } else { "" },
            self.nx,
            self.ny,
            self.nu,
            self.kappa,
            self.wind,
            self.sigma
        );
        manifest
    }
}

/// `G = D^T`, `D` the cell divergence times `h`, without the last pressure
/// column (the closed box fixes the pressure up to a constant only).
fn gradient(gr: &Grid) -> Csc {
    let (nx, ny, h) = (gr.nx, gr.ny, gr.h);
    let mut g = Trip::new();
    for i in 0..nx {
        for j in 0..ny {
            let p = gr.pc(i, j);
            if p == gr.cells() - 1 {
                continue;
            }
            if i + 1 < nx {
                g.add(gr.u(i + 1, j), p, h);
            }
            if i > 0 {
                g.add(gr.u(i, j), p, -h);
            }
            if j + 1 < ny {
                g.add(gr.v(i, j + 1), p, h);
            }
            if j > 0 {
                g.add(gr.v(i, j), p, -h);
            }
        }
    }
    g.csc(gr.nv(), gr.cells() - 1)
}

/// Two smooth forcing patterns: a bump on `u` at (0.25 Lx, 0.3), one on `v`
/// at (0.5 Lx, 0.7).
fn inputs(gr: &Grid) -> Mat<f64> {
    let (nx, ny, h, lx) = (gr.nx, gr.ny, gr.h, gr.lx);
    let bump =
        |x: f64, y: f64, x0: f64, y0: f64| (-((x - x0).powi(2) + (y - y0).powi(2)) / 0.05).exp();
    let mut bz = Mat::<f64>::zeros(gr.nv(), 2);
    for i in 1..nx {
        for j in 0..ny {
            let (x, y) = (i as f64 * h, (j as f64 + 0.5) * h);
            bz[(gr.u(i, j), 0)] = h * h * bump(x, y, 0.25 * lx, 0.3);
        }
    }
    for i in 0..nx {
        for j in 1..ny {
            let (x, y) = ((i as f64 + 0.5) * h, j as f64 * h);
            bz[(gr.v(i, j), 1)] = h * h * bump(x, y, 0.5 * lx, 0.7);
        }
    }
    bz
}

/// The horizontal flux through the lower half of the right part of the box
/// (the flux through a whole column vanishes on divergence-free fields).
fn velocity_output(gr: &Grid) -> Mat<f64> {
    let (nx, ny, h, lx) = (gr.nx, gr.ny, gr.h, gr.lx);
    let mut c = Mat::<f64>::zeros(1, gr.nv());
    for i in 1..nx {
        for j in 0..ny {
            if i as f64 * h > 0.6 * lx && (j as f64 + 0.5) * h < 0.5 {
                c[(0, gr.u(i, j))] = h * h;
            }
        }
    }
    c
}

/// `Rw`, the discrete `(z·∇) c_w` for `c_w = x / Lx + 0.3 sin(π y)`, and
/// the concentration output (its mass in the lower right part).
fn coupling_and_output(gr: &Grid) -> (Csc, Mat<f64>) {
    let (nx, ny, h, lx) = (gr.nx, gr.ny, gr.h, gr.lx);
    let mut r = Trip::new();
    let mut c = Mat::<f64>::zeros(1, gr.cells());
    for i in 0..nx {
        for j in 0..ny {
            let (x, y) = ((i as f64 + 0.5) * h, (j as f64 + 0.5) * h);
            let (dx, dy) = (
                1.0 / lx,
                0.3 * std::f64::consts::PI * (std::f64::consts::PI * y).cos(),
            );
            let me = gr.pc(i, j);
            if i + 1 < nx {
                r.add(me, gr.u(i + 1, j), 0.5 * h * h * dx);
            }
            if i > 0 {
                r.add(me, gr.u(i, j), 0.5 * h * h * dx);
            }
            if j + 1 < ny {
                r.add(me, gr.v(i, j + 1), 0.5 * h * h * dy);
            }
            if j > 0 {
                r.add(me, gr.v(i, j), 0.5 * h * h * dy);
            }
            if x > 0.7 * lx && y < 0.5 {
                c[(0, me)] = h * h;
            }
        }
    }
    (r.csc(gr.cells(), gr.nv()), c)
}
