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

impl Synthetic {
    /// Build the bundle in memory.
    pub fn bundle(&self) -> Bundle {
        let (nx, ny) = (self.nx, self.ny);
        let h = 1.0 / ny as f64;
        let lx = nx as f64 * h;
        let nu_u = (nx - 1) * ny;
        let nv_v = nx * (ny - 1);
        let nv = nu_u + nv_v;
        let u = |i: usize, j: usize| (i - 1) * ny + j; // i in 1..nx, j in 0..ny
        let v = |i: usize, j: usize| nu_u + i * (ny - 1) + (j - 1); // i in 0..nx, j in 1..ny
        let pc = |i: usize, j: usize| i * ny + j;
        let npall = nx * ny;
        let (a, b) = self.wind;
        // velocity operator: 5-point stencil on each component grid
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
                let e = (i + 1 < nx).then(|| u(i + 1, j));
                let w = (i > 1).then(|| u(i - 1, j));
                let n = (j + 1 < ny).then(|| u(i, j + 1));
                let s = (j > 0).then(|| u(i, j - 1));
                stencil(&mut az, u(i, j), [e, w, n, s]);
            }
        }
        for i in 0..nx {
            for j in 1..ny {
                let e = (i + 1 < nx).then(|| v(i + 1, j));
                let w = (i > 0).then(|| v(i - 1, j));
                let n = (j + 1 < ny).then(|| v(i, j + 1));
                let s = (j > 1).then(|| v(i, j - 1));
                stencil(&mut az, v(i, j), [e, w, n, s]);
            }
        }
        let az = az.csc(nv, nv);
        let mz = Csc::identity(nv).scaled(h * h);
        // G = D^T, D = cell divergence times h; drop the last pressure column
        let mut g = Trip::new();
        for i in 0..nx {
            for j in 0..ny {
                let p = pc(i, j);
                if p == npall - 1 {
                    continue;
                }
                if i + 1 < nx {
                    g.add(u(i + 1, j), p, h);
                }
                if i > 0 {
                    g.add(u(i, j), p, -h);
                }
                if j + 1 < ny {
                    g.add(v(i, j + 1), p, h);
                }
                if j > 0 {
                    g.add(v(i, j), p, -h);
                }
            }
        }
        let g = g.csc(nv, npall - 1);
        // inputs: two smooth forcing patterns
        let bump = |x: f64, y: f64, x0: f64, y0: f64| {
            (-((x - x0).powi(2) + (y - y0).powi(2)) / 0.05).exp()
        };
        let mut bz = Mat::<f64>::zeros(nv, 2);
        for i in 1..nx {
            for j in 0..ny {
                let (x, y) = (i as f64 * h, (j as f64 + 0.5) * h);
                bz[(u(i, j), 0)] = h * h * bump(x, y, 0.25 * lx, 0.3);
            }
        }
        for i in 0..nx {
            for j in 1..ny {
                let (x, y) = ((i as f64 + 0.5) * h, j as f64 * h);
                bz[(v(i, j), 1)] = h * h * bump(x, y, 0.5 * lx, 0.7);
            }
        }
        let mut cz = None;
        if self.velocity_output {
            let mut c = Mat::<f64>::zeros(1, nv);
            for i in 1..nx {
                for j in 0..ny {
                    // lower half only: the flux through a whole column vanishes on div-free fields
                    if i as f64 * h > 0.6 * lx && (j as f64 + 0.5) * h < 0.5 {
                        c[(0, u(i, j))] = h * h;
                    }
                }
            }
            cz = Some(c);
        }
        let (mut mc, mut ac, mut rw, mut cc) = (None, None, None, None);
        if self.concentration {
            let nc = nx * ny;
            let mut t = Trip::new();
            for i in 0..nx {
                for j in 0..ny {
                    let me = pc(i, j);
                    let mut diag = 0.0;
                    let nb = [
                        ((i + 1 < nx).then(|| pc(i + 1, j)), -a * h / 2.0),
                        ((i > 0).then(|| pc(i - 1, j)), a * h / 2.0),
                        ((j + 1 < ny).then(|| pc(i, j + 1)), -b * h / 2.0),
                        ((j > 0).then(|| pc(i, j - 1)), b * h / 2.0),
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
            ac = Some(t.csc(nc, nc));
            mc = Some(Csc::identity(nc).scaled(h * h));
            let mut r = Trip::new();
            let mut c = Mat::<f64>::zeros(1, nc);
            for i in 0..nx {
                for j in 0..ny {
                    let (x, y) = ((i as f64 + 0.5) * h, (j as f64 + 0.5) * h);
                    let (dx, dy) = (
                        1.0 / lx,
                        0.3 * std::f64::consts::PI * (std::f64::consts::PI * y).cos(),
                    );
                    let me = pc(i, j);
                    if i + 1 < nx {
                        r.add(me, u(i + 1, j), 0.5 * h * h * dx);
                    }
                    if i > 0 {
                        r.add(me, u(i, j), 0.5 * h * h * dx);
                    }
                    if j + 1 < ny {
                        r.add(me, v(i, j + 1), 0.5 * h * h * dy);
                    }
                    if j > 0 {
                        r.add(me, v(i, j), 0.5 * h * h * dy);
                    }
                    if x > 0.7 * lx && y < 0.5 {
                        c[(0, me)] = h * h;
                    }
                }
            }
            rw = Some(r.csc(nc, nv));
            cc = Some(c);
        }
        // Cz and Cc must have the same number of rows: pad with zeros
        if cz.is_none() && cc.is_none() {
            let mut c = Mat::<f64>::zeros(1, nv);
            for j in 0..ny / 2 {
                c[(0, u(nx / 2, j))] = h * h;
            }
            cz = Some(c);
        }
        let mut manifest = Manifest::new();
        let nc = mc.as_ref().map_or(0, |m: &Csc| m.nrows);
        manifest.nv = Some(nv);
        manifest.np = Some(npall - 1);
        manifest.nc = Some(nc);
        manifest.m = Some(2);
        manifest.mc = Some(0);
        manifest.p = Some(1);
        manifest.description = format!(
            "synthetic MAC Oseen{} box, nx = {nx}, ny = {ny}, nu = {}, kappa = {}, wind = {:?}, sigma = {}",
            if self.concentration { " + transport" } else { "" },
            self.nu,
            self.kappa,
            self.wind,
            self.sigma
        );
        Bundle {
            dir: PathBuf::from("<synthetic>"),
            manifest,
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
}
