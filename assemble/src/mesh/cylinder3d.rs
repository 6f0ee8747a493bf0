//! The third built-in geometry: the DFG 3-D channel with a cylinder
//! (Schäfer & Turek 1996, cases 3D-1Z and 3D-2Z): the channel `[0, 2.5] x
//! [0, 0.41] x [0, 0.41]`, a circular cylinder of diameter 0.1 along z
//! through (0.5, 0.2), spanning the channel; the inflow on x = 0 is the
//! product parabola `16 U y z (H - y)(H - z) / H^4`, the outflow x = 2.5,
//! every other face a no-slip wall.
//!
//! Scaling (the benchmark's): `ν = 1e-3`, `Re = U_mean D / ν` with the mean
//! inflow velocity `U_mean = 4/9 U_peak` over the square cross-section:
//! `--re 20` is 3D-1Z (`U_peak = 0.45`, c_D = 6.18533, c_L = 0.009401 by
//! Braack & Richter 2006), `--re 100` 3D-2Z (`U_peak = 2.25`), whose steady
//! state is unstable.
//!
//! **The mesh** is the 2-D cylinder mesh of [`crate::cylinder`] (the O-grid
//! around the cylinder, refined by bisection in the wake and at the
//! cylinder with every new boundary vertex on the circle), moved to the 3-D channel (x ↦ 4x left of the O-grid's
//! square, x + 0.3 from it on, so the cylinder's centre goes from 0.2 to
//! 0.5 and the channel from 2.2 to 2.5) and extruded over `nz` layers in
//! z; each prism is cut into three tetrahedra by the rule of the sorted
//! vertex numbers (the diagonal of every side face runs from the bottom
//! vertex of the larger number to the top vertex of the smaller), which
//! makes neighbouring prisms conform. The vertices of the cylinder's
//! surface lie on the cylinder at every level.
//!
//! **Control**: the 2-D mesh's arcs extruded along the span, two strips on
//! the cylinder (top and bottom, 45 degrees each; `control1`, `control2`,
//! also in `obstacle`). **Outputs**: the vertical velocity at the wake
//! probes [`PROBES`] on the mid-plane z = 0.205.

use crate::cylinder::{self, Cylinder};
use crate::fem::tet_space::TetMesh;
use crate::mesh::{Boundary, Mesh, Tag};
use crate::tet_domain::TetDomain;
use flowlqr::{Error, Result};

/// Channel length, height and width.
pub const L: f64 = 2.5;
pub const H: f64 = 0.41;
/// Cylinder axis (x, y) and radius.
pub const CX: f64 = 0.5;
pub const CY: f64 = 0.2;
pub const R: f64 = 0.05;
/// Kinematic viscosity of the benchmark.
pub const NU: f64 = 1e-3;
/// Wake probes (x, y, z): the outputs are the vertical velocity there.
pub const PROBES: [[f64; 3]; 3] = [[0.65, 0.2, 0.205], [0.8, 0.2, 0.205], [1.0, 0.2, 0.205]];
/// Reference drag and lift coefficients of 3D-1Z (Braack & Richter 2006).
pub const CD_3D1Z: f64 = 6.18533;
pub const CL_3D1Z: f64 = 0.009401;

/// The peak inflow velocity of a Reynolds number `U_mean D / ν`
/// (`U_mean = 4/9 U_peak`).
pub fn inflow_peak(re: f64) -> f64 {
    2.25 * re * NU / (2.0 * R)
}

/// Drag or lift coefficient of a force: `2 F / (U_mean^2 D H)`.
pub fn coefficient(force: f64, re: f64) -> f64 {
    let u_mean = re * NU / (2.0 * R);
    2.0 * force / (u_mean * u_mean * 2.0 * R * H)
}

/// A level: the 2-D cross-section's bisection counts (global, wake,
/// cylinder, as the 2-D cylinder's levels) and the layers in z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level3 {
    pub name: &'static str,
    /// Bisections of the cross-section: everywhere, in the wake, at the cylinder.
    pub section: [u32; 3],
    pub nz: usize,
    pub note: &'static str,
}

/// All levels, coarsest first.
pub const LEVELS: [Level3; 4] = [
    Level3 {
        name: "tiny",
        section: [0, 2, 2],
        nz: 2,
        note: "tests and CI (seconds)",
    },
    Level3 {
        name: "coarse",
        section: [0, 2, 2],
        nz: 6,
        note: "3D-1Z's c_D within 1 %",
    },
    Level3 {
        name: "small",
        section: [1, 3, 4],
        nz: 6,
        note: "the 3-D wake, 144 710 unknowns: assembly + solve ~22 min",
    },
    Level3 {
        name: "medium",
        section: [1, 3, 4],
        nz: 12,
        note: "twice small in z; not solved on 24 GiB yet",
    },
];

impl Level3 {
    /// The cross-section's counts as `G/W/C`.
    pub fn section_name(&self) -> String {
        let [g, w, c] = self.section;
        format!("{g}/{w}/{c}")
    }
}

/// A level by name, or `G/W/C/NZ` (the cross-section's bisection counts and
/// the layers in z, such as `1/3/4/8`).
pub fn level(name: &str) -> Result<Level3> {
    if let Some(l) = LEVELS.iter().find(|l| l.name.eq_ignore_ascii_case(name)) {
        return Ok(*l);
    }
    let names: Vec<_> = LEVELS.iter().map(|l| l.name).collect();
    let bad = || {
        Error::Input(format!(
            "unknown cylinder3d level `{name}`; levels are {} or G/W/C/NZ (the cross-section's bisections: global, wake, cylinder; and at least 2 layers in z, such as 1/3/4/8)",
            names.join(", ")
        ))
    };
    let v: Vec<usize> = name
        .split('/')
        .map(|x| x.parse().map_err(|_| bad()))
        .collect::<Result<_>>()?;
    if v.len() != 4 || v[3] < 2 || v[..3].iter().any(|&k| k > 12) {
        return Err(bad());
    }
    Ok(Level3 {
        name: "custom",
        section: [v[0] as u32, v[1] as u32, v[2] as u32],
        nz: v[3],
        note: "",
    })
}

/// The 2-D cross-section of a level, in the 3-D channel's x.
pub fn section(lv: &Level3, controls: usize) -> Result<Mesh> {
    let [global, outflow, obstacle] = lv.section;
    let sec = crate::levels::Level {
        name: "section",
        global,
        outflow,
        obstacle,
        note: "",
    };
    let c = Cylinder {
        controls,
        nx_left: 6,
        ..Default::default()
    };
    let mut m = c.coarse_mesh()?;
    crate::refinement::refine_by_rules_with(
        &mut m,
        &cylinder::rules(&sec),
        &mut cylinder::snap_to_circle,
    );
    crate::numbering::renumber(&mut m);
    for p in &mut m.vertices {
        p[0] = if p[0] <= 0.1 { 4.0 * p[0] } else { p[0] + 0.3 };
    }
    Ok(m)
}

/// The tetrahedral domain of a level with `controls` strips (0, 1 or 2).
pub fn build(lv: &Level3, controls: usize) -> Result<TetDomain> {
    Ok(extrude(&section(lv, controls)?, lv.nz, H))
}

/// Extrude a triangle mesh over `nz` equal layers of `[0, height]`: three
/// tetrahedra per prism (module docs), the side faces tagged as their 2-D
/// edges, the bottom and top faces walls.
///
/// The vertex order that cuts the prisms may differ from layer to layer
/// (prisms meet across side faces only within a layer): in the bottom
/// layer the 2-D corners (vertices of one triangle) come last, in the top
/// layer first, so that a corner of the box is in three tetrahedra, not in
/// one whose ten P2 nodes all lie on walls (its pressure would have no free
/// velocity to act on, and G would lose rank). `nz >= 2` for that.
pub fn extrude(m: &Mesh, nz: usize, height: f64) -> TetDomain {
    let nv = m.vertices.len();
    let id = |v: usize, k: usize| k * nv + v;
    let mut in_triangles = vec![0usize; nv];
    for t in &m.triangles {
        for &v in t {
            in_triangles[v] += 1;
        }
    }
    // the sort key of a 2-D vertex in layer k
    let key = |v: usize, k: usize| {
        let corner = in_triangles[v] == 1;
        let rank = if k + 1 == nz {
            !corner
        } else {
            k == 0 && corner
        };
        (rank, v)
    };
    let mut vertices = Vec::with_capacity(nv * (nz + 1));
    for k in 0..=nz {
        let z = height * k as f64 / nz as f64;
        vertices.extend(m.vertices.iter().map(|p| [p[0], p[1], z]));
    }
    let mut tets = Vec::with_capacity(3 * nz * m.triangles.len());
    let mut faces = Vec::new();
    for k in 0..nz {
        for t in &m.triangles {
            let mut s = *t;
            s.sort_unstable_by_key(|&v| key(v, k));
            let [a, b, c] = s;
            let (lo, hi) = (|v| id(v, k), |v| id(v, k + 1));
            tets.push([lo(a), lo(b), lo(c), hi(a)]);
            tets.push([lo(b), lo(c), hi(a), hi(b)]);
            tets.push([lo(c), hi(a), hi(b), hi(c)]);
        }
        for ([a, b], tag) in &m.boundary {
            let (s, l) = if key(*a, k) < key(*b, k) {
                (*a, *b)
            } else {
                (*b, *a)
            };
            faces.push(([id(s, k), id(l, k), id(s, k + 1)], *tag));
            faces.push(([id(l, k), id(l, k + 1), id(s, k + 1)], *tag));
        }
    }
    for t in &m.triangles {
        faces.push((t.map(|v| id(v, 0)), Tag::plain(Boundary::Wall)));
        faces.push((t.map(|v| id(v, nz)), Tag::plain(Boundary::Wall)));
    }
    for f in &mut faces {
        f.0.sort_unstable();
    }
    faces.sort_unstable_by_key(|f| f.0);
    let mut mesh = TetMesh { vertices, tets };
    mesh.orient();
    TetDomain { mesh, faces }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn the_channel_is_conforming_and_has_the_benchmarks_shape() {
        let d = build(&level("tiny").unwrap(), 2).unwrap();
        // every face of the tetrahedra is shared by two of them or is one of
        // the tagged boundary faces, exactly once
        let mut count: HashMap<[usize; 3], usize> = HashMap::new();
        for t in &d.mesh.tets {
            for skip in 0..4 {
                let mut f = [0; 3];
                let mut k = 0;
                for (i, &v) in t.iter().enumerate() {
                    if i != skip {
                        f[k] = v;
                        k += 1;
                    }
                }
                f.sort_unstable();
                *count.entry(f).or_default() += 1;
            }
        }
        assert!(count.values().all(|&c| c <= 2));
        let mut boundary: Vec<[usize; 3]> = count
            .iter()
            .filter(|(_, &c)| c == 1)
            .map(|(f, _)| *f)
            .collect();
        boundary.sort_unstable();
        let tagged: Vec<[usize; 3]> = d.faces.iter().map(|f| f.0).collect();
        assert_eq!(boundary, tagged);
        // volume: the box minus the cylinder, up to the polygon's chords
        let exact = L * H * H - std::f64::consts::PI * R * R * H;
        let vol = d.volume();
        assert!(
            vol > exact && vol < exact * (1.0 + 1e-3),
            "{vol} vs {exact}"
        );
        // inflow face: the square H x H; outflow likewise
        for kind in [Boundary::Inflow, Boundary::Outflow] {
            assert!((d.area(|t| t.kind == kind) - H * H).abs() < 1e-12);
        }
        // the cylinder's surface vertices lie on it, its area near π D H
        let area = d.area(|t| t.kind == Boundary::Obstacle);
        let exact = std::f64::consts::PI * 2.0 * R * H;
        assert!(area < exact && area > 0.98 * exact, "{area} vs {exact}");
        for (f, t) in &d.faces {
            if t.kind == Boundary::Obstacle {
                for &v in f {
                    let p = d.mesh.vertices[v];
                    let r = ((p[0] - CX).powi(2) + (p[1] - CY).powi(2)).sqrt();
                    assert!((r - R).abs() < 1e-12);
                }
            }
        }
        assert_eq!(d.controls(), 2);
        // the strips span the channel: each has area about 45/360 of the surface
        for k in 1..=2u16 {
            let a = d.area(|t| t.control == Some(k));
            assert!((a / exact - 0.125).abs() < 0.01, "control {k}: {a}");
        }
    }

    #[test]
    fn the_reynolds_number_and_the_coefficients_follow_the_benchmark() {
        assert!((inflow_peak(20.0) - 0.45).abs() < 1e-15);
        assert!((inflow_peak(100.0) - 2.25).abs() < 1e-14);
        // F = c U_mean^2 D H / 2 at U_mean = 0.2 (3D-1Z)
        let f = CD_3D1Z * 0.04 * 0.1 * 0.41 / 2.0;
        assert!((coefficient(f, 20.0) - CD_3D1Z).abs() < 1e-12);
        assert!(level("nope").is_err());
        assert!(level("1/2/3/1").is_err());
        assert_eq!(level("1/2/3/5").unwrap().section, [1, 2, 3]);
        assert_eq!(level("1/2/3/5").unwrap().nz, 5);
    }
}
