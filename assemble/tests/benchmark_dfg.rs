//! The steady solver and the force formula against the standard benchmark of
//! Schäfer & Turek (1996), "Benchmark computations of laminar flow around a
//! cylinder", case 2D-1 (Re = 20): channel [0, 2.2] x [0, 0.41], cylinder of
//! diameter 0.1 at (0.2, 0.2), parabolic inflow with peak 0.3, ν = 1e-3.
//! Reference values (John & Matthies, accurate to all digits shown):
//! c_D = 5.57953523384, c_L = 0.010618948146, Δp = 0.11752016697.

use assemble::linearization::{assemble, Params};
use assemble::mesh::{Boundary, Mesh, Tag};
use std::collections::HashMap;
use std::f64::consts::PI;

const CX: f64 = 0.2;
const CY: f64 = 0.2;
const R: f64 = 0.05;
const H: f64 = 0.41;
const L: f64 = 2.2;

/// Structured blocks: an O-grid ring of 4 blocks between the cylinder and the
/// square [0.1, 0.3]^2, and tensor-grid blocks for the rest of the channel.
fn cylinder_mesh(
    na: usize,
    nr: usize,
    ny_lo: usize,
    ny_hi: usize,
    nx_left: usize,
    nx_right: usize,
) -> Mesh {
    let mut verts: Vec<[f64; 2]> = Vec::new();
    let mut index: HashMap<(i64, i64), usize> = HashMap::new();
    let mut vid = |p: [f64; 2], verts: &mut Vec<[f64; 2]>| -> usize {
        let k = ((p[0] * 1e9).round() as i64, (p[1] * 1e9).round() as i64);
        *index.entry(k).or_insert_with(|| {
            verts.push(p);
            verts.len() - 1
        })
    };
    let mut tris: Vec<[usize; 3]> = Vec::new();
    let mut block = |f: &dyn Fn(f64, f64) -> [f64; 2],
                     nx: usize,
                     ny: usize,
                     verts: &mut Vec<[f64; 2]>,
                     tris: &mut Vec<[usize; 3]>| {
        let mut id = vec![0; (nx + 1) * (ny + 1)];
        for j in 0..=ny {
            for i in 0..=nx {
                id[j * (nx + 1) + i] = vid(f(i as f64 / nx as f64, j as f64 / ny as f64), verts);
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
                    let (p, q, r) = (verts[t[0]], verts[t[1]], verts[t[2]]);
                    let ar = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
                    tris.push(if ar > 0.0 { t } else { [t[0], t[2], t[1]] });
                }
            }
        }
    };
    // ring: side k of the square from corner angle θ0 to θ0 + π/2
    let corners = [[0.3, 0.1], [0.3, 0.3], [0.1, 0.3], [0.1, 0.1]];
    for k in 0..4 {
        let (p0, p1) = (corners[k], corners[(k + 1) % 4]);
        let th0 = -PI / 4.0 + k as f64 * PI / 2.0;
        let f = move |s: f64, t: f64| {
            let th = th0 + s * PI / 2.0;
            let c = [CX + R * th.cos(), CY + R * th.sin()];
            let q = [p0[0] + s * (p1[0] - p0[0]), p0[1] + s * (p1[1] - p0[1])];
            // grade towards the cylinder
            let t = t * t * 0.5 + t * 0.5;
            [c[0] + t * (q[0] - c[0]), c[1] + t * (q[1] - c[1])]
        };
        block(&f, na, nr, &mut verts, &mut tris);
    }
    let rect = |x0: f64, x1: f64, y0: f64, y1: f64, gx: f64| {
        move |s: f64, t: f64| [x0 + (x1 - x0) * s.powf(gx), y0 + (y1 - y0) * t]
    };
    let ys = [(0.0, 0.1, ny_lo), (0.1, 0.3, na), (0.3, H, ny_hi)];
    for (y0, y1, ny) in ys {
        block(
            &rect(0.0, 0.1, y0, y1, 1.0),
            nx_left,
            ny,
            &mut verts,
            &mut tris,
        );
        block(
            &rect(0.3, L, y0, y1, 1.6),
            nx_right,
            ny,
            &mut verts,
            &mut tris,
        );
    }
    block(
        &rect(0.1, 0.3, 0.0, 0.1, 1.0),
        na,
        ny_lo,
        &mut verts,
        &mut tris,
    );
    block(
        &rect(0.1, 0.3, 0.3, H, 1.0),
        na,
        ny_hi,
        &mut verts,
        &mut tris,
    );
    // boundary edges (count 1), oriented with the domain on the left
    let mut count: HashMap<(usize, usize), (usize, usize, u8)> = HashMap::new();
    for t in &tris {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            count.entry((a.min(b), a.max(b))).or_insert((a, b, 0)).2 += 1;
        }
    }
    let mut boundary: Vec<([usize; 2], Tag)> = count
        .values()
        .filter(|c| c.2 == 1)
        .map(|&(a, b, _)| {
            let m = [
                0.5 * (verts[a][0] + verts[b][0]),
                0.5 * (verts[a][1] + verts[b][1]),
            ];
            let kind = if m[0] < 1e-12 {
                Boundary::Inflow
            } else if m[0] > L - 1e-12 {
                Boundary::Outflow
            } else if ((m[0] - CX).powi(2) + (m[1] - CY).powi(2)).sqrt() < 2.0 * R {
                Boundary::Obstacle
            } else {
                Boundary::Wall
            };
            ([a, b], Tag::plain(kind))
        })
        .collect();
    boundary.sort();
    let gen = vec![0; tris.len()];
    Mesh::new(verts, tris, gen, boundary).unwrap()
}

/// Measured on this mesh (nv = 20 726): c_D = 5.5745 (-0.09 %), c_L = 0.01063
/// (+0.1 %), Δp = 0.11763 (+0.1 %); the tolerances would catch a wrong
/// viscosity scaling, a missing convection term or a sign error in the forces.
#[test]
fn schaefer_turek_2d1_drag_and_lift() {
    let m = cylinder_mesh(16, 10, 6, 7, 6, 56);
    let p = Params {
        re: 1000.0,
        sc: 1.0,
        inflow_peak: 0.3,
        ..Default::default()
    };
    let a = assemble(m, &p, &mut |_| {}).unwrap();
    // c = 2 F / (ρ U_mean^2 D), U_mean = 2/3 * 0.3 = 0.2, D = 0.1
    let scale = 2.0 / (0.2 * 0.2 * 0.1);
    let (cd, cl) = (a.drag * scale, a.lift * scale);
    // pressure difference between the front and back of the cylinder
    let s = &a.space;
    let near = |x: f64, y: f64| {
        (0..s.nvert())
            .min_by(|&i, &j| {
                let d = |k: usize| {
                    (s.mesh.vertices[k][0] - x).powi(2) + (s.mesh.vertices[k][1] - y).powi(2)
                };
                d(i).partial_cmp(&d(j)).unwrap()
            })
            .unwrap()
    };
    let dp = a.flow.p[near(0.15, 0.2)] - a.flow.p[near(0.25, 0.2)];
    eprintln!(
        "nv = {}: c_D = {cd:.5} c_L = {cl:.5} Δp = {dp:.5}",
        a.mz.nrows
    );
    assert!((cd - 5.57953523384).abs() < 0.003 * 5.5795, "c_D = {cd}");
    assert!((cl - 0.010618948146).abs() < 0.02 * 0.010619, "c_L = {cl}");
    assert!((dp - 0.11752016697).abs() < 0.005 * 0.1175, "Δp = {dp}");
}

/// The same mesh with two control segments on the cylinder (arcs of 36°
/// around the top and the bottom, 20 % of its surface, symmetric about the
/// horizontal axis, as in the NSE cylinder data), still in `obstacle`.
fn with_controls_on_the_cylinder(m: &Mesh) -> Mesh {
    let boundary = m
        .boundary
        .iter()
        .map(|&([a, b], tag)| {
            let (pa, pb) = (m.vertices[a], m.vertices[b]);
            let th = (0.5 * (pa[1] + pb[1]) - CY).atan2(0.5 * (pa[0] + pb[0]) - CX);
            let control = if tag.kind != Boundary::Obstacle {
                None
            } else if (th - PI / 2.0).abs() < PI / 10.0 {
                Some(1)
            } else if (th + PI / 2.0).abs() < PI / 10.0 {
                Some(2)
            } else {
                None
            };
            ([a, b], Tag { kind: tag.kind, control })
        })
        .collect();
    Mesh::new(m.vertices.clone(), m.triangles.clone(), m.generation.clone(), boundary).unwrap()
}

/// Drag and lift must count the force on control segments that lie on the
/// body: with zero control the Robin segments are penalized no-slip, so the
/// forces agree with the mesh without them to the order of the penalty, and
/// c_D stays at the benchmark's value (before the fix the control segments'
/// traction was lost: c_D 4.5 instead of 5.6).
#[test]
fn control_segments_on_the_cylinder_keep_the_forces() {
    let plain = cylinder_mesh(16, 8, 5, 6, 5, 40);
    let ctrl = with_controls_on_the_cylinder(&plain);
    let n_ctrl = ctrl.boundary.iter().filter(|(_, t)| t.control.is_some()).count();
    let n_body = ctrl.boundary.iter().filter(|(_, t)| t.kind == Boundary::Obstacle).count();
    assert!(n_ctrl * 10 >= n_body && n_ctrl * 10 <= 3 * n_body, "{n_ctrl} of {n_body}");
    let scale = 2.0 / (0.2 * 0.2 * 0.1);
    let run = |m: &Mesh, penalty: f64| {
        let p = Params {
            re: 1000.0,
            sc: 1.0,
            inflow_peak: 0.3,
            penalty,
            ..Default::default()
        };
        let a = assemble(m.clone(), &p, &mut |_| {}).unwrap();
        (a.drag * scale, a.lift * scale)
    };
    let (cd0, cl0) = run(&plain, 1e-3);
    let mut diffs = Vec::new();
    for eps in [1e-3, 1e-4] {
        let (cd, cl) = run(&ctrl, eps);
        eprintln!("penalty {eps:e}: c_D = {cd:.5} (without controls {cd0:.5}), c_L = {cl:.5} ({cl0:.5})");
        assert!((cd - 5.5795).abs() < 0.01 * 5.5795, "c_D = {cd} with control segments");
        diffs.push(((cd - cd0).abs(), (cl - cl0).abs()));
    }
    // the difference is the penalty's: it shrinks with ε
    eprintln!("|Δc_D|, |Δc_L| at ε = 1e-3, 1e-4: {diffs:?}");
    assert!(diffs[0].0 < 0.01 * cd0, "{diffs:?}");
    assert!(diffs[1].0 < 0.3 * diffs[0].0 + 1e-4, "{diffs:?}");
}
