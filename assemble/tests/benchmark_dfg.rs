//! The steady solver and the force formula against the standard benchmark of
//! Schäfer & Turek (1996), "Benchmark computations of laminar flow around a
//! cylinder", case 2D-1 (Re = 20): channel [0, 2.2] x [0, 0.41], cylinder of
//! diameter 0.1 at (0.2, 0.2), parabolic inflow with peak 0.3, ν = 1e-3.
//! Reference values (John & Matthies, accurate to all digits shown):
//! c_D = 5.57953523384, c_L = 0.010618948146, Δp = 0.11752016697.

use assemble::cylinder::Cylinder;
use assemble::linearization::{assemble, Params};
use assemble::mesh::{Boundary, Mesh};

/// The structured DFG mesh of the built-in cylinder geometry
/// (`assemble::cylinder`) with the given cell counts and no control.
fn cylinder_mesh(
    na: usize,
    nr: usize,
    ny_lo: usize,
    ny_hi: usize,
    nx_left: usize,
    nx_right: usize,
) -> Mesh {
    Cylinder {
        controls: 0,
        na,
        nr,
        ny_lo,
        ny_hi,
        nx_left,
        nx_right,
        ..Default::default()
    }
    .coarse_mesh()
    .unwrap()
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
        a.matrices.mz.nrows
    );
    assert!((cd - 5.57953523384).abs() < 0.003 * 5.5795, "c_D = {cd}");
    assert!((cl - 0.010618948146).abs() < 0.02 * 0.010619, "c_L = {cl}");
    assert!((dp - 0.11752016697).abs() < 0.005 * 0.1175, "Δp = {dp}");
}

/// Drag and lift must count the force on control segments that lie on the
/// body: with zero control the Robin segments are penalized no-slip, so the
/// forces agree with the mesh without them to the order of the penalty, and
/// c_D stays at the benchmark's value (before the fix the control segments'
/// traction was lost: c_D 4.5 instead of 5.6).
#[test]
fn control_segments_on_the_cylinder_keep_the_forces() {
    let plain = cylinder_mesh(16, 8, 5, 6, 5, 40);
    // the same mesh with two control arcs of 36° around the top and the
    // bottom (20 % of the surface, symmetric about the horizontal axis, as
    // in the NSE cylinder data), still in `obstacle`
    let ctrl = Cylinder {
        controls: 2,
        control_arc: 36.0,
        na: 16,
        nr: 8,
        ny_lo: 5,
        ny_hi: 6,
        nx_left: 5,
        nx_right: 40,
    }
    .coarse_mesh()
    .unwrap();
    assert_eq!(ctrl.vertices, plain.vertices);
    let n_ctrl = ctrl
        .boundary
        .iter()
        .filter(|(_, t)| t.control.is_some())
        .count();
    let n_body = ctrl
        .boundary
        .iter()
        .filter(|(_, t)| t.kind == Boundary::Obstacle)
        .count();
    assert!(
        n_ctrl * 10 >= n_body && n_ctrl * 10 <= 3 * n_body,
        "{n_ctrl} of {n_body}"
    );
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
        eprintln!(
            "penalty {eps:e}: c_D = {cd:.5} (without controls {cd0:.5}), c_L = {cl:.5} ({cl0:.5})"
        );
        assert!(
            (cd - 5.5795).abs() < 0.01 * 5.5795,
            "c_D = {cd} with control segments"
        );
        diffs.push(((cd - cd0).abs(), (cl - cl0).abs()));
    }
    // the difference is the penalty's: it shrinks with ε
    eprintln!("|Δc_D|, |Δc_L| at ε = 1e-3, 1e-4: {diffs:?}");
    assert!(diffs[0].0 < 0.01 * cd0, "{diffs:?}");
    assert!(diffs[1].0 < 0.3 * diffs[0].0 + 1e-4, "{diffs:?}");
}
