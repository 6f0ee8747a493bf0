//! 3-D bundles from `assemble`, end to end: a user's tetrahedral mesh
//! (`--mesh box.msh` with an inflow, an outflow, walls, an obstacle patch and
//! two control patches) whose K from `solve`'s library equals the dense
//! reference; the built-in DFG 3-D channel (`--geometry cylinder3d`), whose
//! 3D-1Z drag coefficient approaches the reference 6.18533 as the level
//! grows; and the files other tools read (meshio).
mod common;
use assemble::mesh::{Boundary, Tag};
use assemble::tet_domain::TetDomain;
use assemble::tet_space::TetMesh;
use common::assemble;
use flowlqr::atomic::ScratchDir;
use flowlqr::bundle::Bundle;
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

/// The box `[0, 1.5] x [0, 0.5] x [0, 0.5]` in `6 x 2 x 2` cubes: inflow at
/// x = 0 (its lower half in z also `control1`), outflow at x = 1.5, the
/// patch `x ∈ [0.5, 1]` of the floor z = 0 the obstacle (also `control2`),
/// walls elsewhere.
fn box_domain() -> TetDomain {
    let mesh = TetMesh::cuboid([6, 2, 2], [1.5, 0.5, 0.5]);
    let mut count: HashMap<[usize; 3], usize> = HashMap::new();
    for t in &mesh.tets {
        for skip in 0..4 {
            let mut f: Vec<usize> = (0..4).filter(|&k| k != skip).map(|k| t[k]).collect();
            f.sort_unstable();
            *count.entry([f[0], f[1], f[2]]).or_default() += 1;
        }
    }
    let mut faces: Vec<([usize; 3], Tag)> = count
        .into_iter()
        .filter(|x| x.1 == 1)
        .map(|(f, _)| {
            let p = f.map(|v| mesh.vertices[v]);
            let m = [0, 1, 2].map(|d| (p[0][d] + p[1][d] + p[2][d]) / 3.0);
            let tag = if m[0] < 1e-12 {
                Tag {
                    kind: Boundary::Inflow,
                    control: (m[2] < 0.25).then_some(1),
                }
            } else if m[0] > 1.5 - 1e-12 {
                Tag::plain(Boundary::Outflow)
            } else if m[2] < 1e-12 && m[0] > 0.5 && m[0] < 1.0 {
                Tag {
                    kind: Boundary::Obstacle,
                    control: Some(2),
                }
            } else {
                Tag::plain(Boundary::Wall)
            };
            (f, tag)
        })
        .collect();
    faces.sort_unstable_by_key(|f| f.0);
    TetDomain { mesh, faces }
}

fn problem(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("problem.json")).unwrap()).unwrap()
}

#[test]
fn a_users_tetrahedral_mesh_gives_a_bundle_whose_k_is_the_dense_reference() {
    let d = ScratchDir::new("assemble3d-box");
    let msh = d.join("box.msh");
    assemble::gmsh3d::write(&box_domain(), &msh).unwrap();
    let out = d.join("b");
    let (code, _, err) = assemble(&[
        "--mesh",
        msh.to_str().unwrap(),
        "--re",
        "30",
        "--sc",
        "5",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let p = problem(&out);
    assert_eq!(p["dimension"], 3);
    assert_eq!((p["m"].as_u64(), p["p"].as_u64()), (Some(2), Some(1)));
    assert_eq!(p["inflow_patches"]["rectangles"], 1);
    // the flux through the obstacle is into it (c = 0 there, h_in = 1 upstream)
    assert!(p["q"].as_f64().unwrap() < 0.0, "{}", p["q"]);
    let b = Bundle::load(&out).unwrap();
    let s = b.sizes();
    assert!(s.nv > 200 && s.nc > 20 && s.np == 63, "{s:?}");
    let (m, a, gt) = flowlqr::dense::dense_system(&b);
    let (bm, ct) = (flowlqr::dense::dense_b(&b), flowlqr::dense::dense_ct(&b));
    let kref = flowlqr::dense::reference_gain(&m, &a, &gt, &bm, &ct, 1.0).unwrap();
    for method in [
        flowlqr::system::Method::Radi,
        flowlqr::system::Method::Newton,
    ] {
        let opts = flowlqr::system::SolveOptions {
            riccati: flowlqr::newton::NewtonOptions {
                residual_tol: Some(1e-12),
                newton_tol: 1e-12,
                adi_tol: 1e-13,
                ..Default::default()
            },
            method: Some(method),
            ..Default::default()
        };
        let run = flowlqr::system::solve(&b, &opts, &mut |_| {})
            .unwrap()
            .remove(0);
        assert!(run.result.converged, "{}", run.result.why);
        let e = (&run.result.k - &kref).norm_l2() / kref.norm_l2();
        eprintln!(
            "3-D box bundle (n = {}), {method:?}: K rel. error {e:.2e}",
            s.n()
        );
        assert!(e < 1e-8, "{method:?}: {e:e}");
        assert_eq!(run.spectra.closed_loop_stable, Some(true));
    }
}

#[test]
fn the_dfg_3d_1z_drag_approaches_the_reference_as_the_level_grows() {
    let d = ScratchDir::new("assemble3d-dfg");
    let mut errors = Vec::new();
    for level in ["tiny", "coarse"] {
        let out = d.join(level);
        let (code, _, err) = assemble(&[
            "--geometry",
            "cylinder3d",
            "--level",
            level,
            "--re",
            "20",
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
        let p = problem(&out);
        let cd = p["coefficients"]["c_D"].as_f64().unwrap();
        let cl = p["coefficients"]["c_L"].as_f64().unwrap();
        eprintln!("cylinder3d {level}: c_D = {cd:.5}, c_L = {cl:.5} (reference 6.18533, 0.009401)");
        errors.push(((cd - 6.18533) / 6.18533).abs());
        assert_eq!(p["parameters"]["inflow_peak"], 0.45);
        assert_eq!(p["m"], 2);
        assert_eq!(p["p"], 3);
    }
    assert!(errors[1] < errors[0] && errors[1] < 0.01, "{errors:?}");
}

#[test]
fn other_tools_read_the_3d_files() {
    let has = Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has {
        flowlqr::reference::skip_notice(
            "assemble/tests/assemble3d.rs: python3 has no meshio (pip install meshio): the 3-D steady.vtu and mesh.msh are not checked with another reader",
        );
        return;
    }
    let d = ScratchDir::new("assemble3d-files");
    let out = d.join("b");
    let (code, _, err) = assemble(&[
        "--geometry",
        "cylinder3d",
        "--level",
        "tiny",
        "--re",
        "20",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let b = Bundle::load(&out).unwrap();
    let p = problem(&out);
    let script = r#"
import sys, meshio, numpy as np
v = meshio.read(sys.argv[1] + "/steady.vtu")
t = v.cells_dict["tetra10"]
u = v.point_data["velocity"]
print(len(v.points), len(t), float(np.abs(u[:, 0]).max()))
m = meshio.read(sys.argv[1] + "/mesh.msh")
print(len(m.points), len(m.cells_dict["tetra"]), len(m.cells_dict["triangle"]))
"#;
    let o = Command::new("python3")
        .args(["-c", script, out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    // meshio may print notices of its own: keep the lines of numbers
    let lines: Vec<Vec<f64>> = text
        .lines()
        .filter_map(|l| {
            let v: Option<Vec<f64>> = l.split_whitespace().map(|x| x.parse().ok()).collect();
            v.filter(|v| v.len() == 3)
        })
        .collect();
    assert_eq!(lines.len(), 2, "{text}");
    let c = &p["mesh_counts"];
    let nodes = (c["vertices"].as_u64().unwrap() + c["edges"].as_u64().unwrap()) as f64;
    assert_eq!(lines[0][0], nodes);
    assert_eq!(lines[0][1], c["tetrahedra"].as_u64().unwrap() as f64);
    // the peak inflow velocity of 3D-1Z is 0.45; the steady flow exceeds it
    // a little beside the cylinder, never by a factor 2
    assert!(lines[0][2] > 0.45 && lines[0][2] < 0.9, "{}", lines[0][2]);
    assert_eq!(lines[1][0], c["vertices"].as_u64().unwrap() as f64);
    assert_eq!(lines[1][2], c["boundary_faces"].as_u64().unwrap() as f64);
    assert!(b.sizes().nv > 0);
}

/// The tiny 3-D wake at the Reynolds number of 3D-2Z (100): the open loop
/// is unstable (the spectrum finds an eigenvalue with Re λ > 0), `solve`'s
/// defaults stabilize it from no K0 (RADI from zero, its Ritz values having
/// seen the unstable pair), and the closed loop is certified stable; the
/// gain is a genuine feedback (nonzero, finite).
#[test]
fn the_tiny_3d_wake_at_re_100_is_unstable_and_stabilized_from_no_k0() {
    let d = ScratchDir::new("assemble3d-wake");
    let out = d.join("b");
    let (code, _, err) = assemble(&[
        "--geometry",
        "cylinder3d",
        "--level",
        "tiny",
        "--re",
        "100",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let b = Bundle::load(&out).unwrap();
    let opts = flowlqr::system::SolveOptions::default();
    let run = flowlqr::system::solve(&b, &opts, &mut |_| {})
        .unwrap()
        .remove(0);
    // RADI runs from zero (it needs no stabilizing start), so the solve has
    // no open-loop spectrum of its own: `solve spectrum`'s
    let (open, _) = flowlqr::system::bundle_spectrum(
        &b,
        None,
        flowlqr::newton::Equation::Control,
        &flowlqr::spectrum::SpectrumOptions::default(),
        flowlqr::MemoryBudget::Bytes(1 << 30),
    )
    .unwrap();
    let open = &open;
    let unstable: Vec<_> = open.eigenvalues.iter().filter(|e| e.re > 0.0).collect();
    eprintln!(
        "tiny 3-D wake, Re 100: unstable open-loop eigenvalues {:?}",
        unstable.iter().map(|e| (e.re, e.im)).collect::<Vec<_>>()
    );
    assert!(!unstable.is_empty() && open.verdict == Some(false));
    assert!(run.result.converged, "{}", run.result.why);
    assert_eq!(run.initial.source, "zero");
    assert!(!run.result.shift_info.unstable.is_empty());
    assert_eq!(run.spectra.closed_loop_stable, Some(true));
    let k = &run.result.k;
    assert!(k.norm_l2() > 0.0 && k.norm_l2().is_finite());
}

/// The nonlinear 3-D flow (`assemble simulate`) from the steady state plus a
/// small perturbation along the rightmost eigenvector follows the
/// linearization: after one period `T = 2π / Im λ` of the unstable pair the
/// deviation is `e^{Re λ T}` times the initial one, so its energy grows by
/// `e^{2 Re λ T}`, with λ as BDF2 with 33 steps per period sees it (its
/// principal root; 0.300 against Re λ = 0.313), to a few per cent (the
/// first step's BDF1 and the phase after one numerical period; with 66
/// steps the rate is 0.3083 and the Richardson value of the two 0.3136).
#[test]
fn the_nonlinear_3d_wake_grows_at_the_rate_of_its_unstable_pair() {
    let d = ScratchDir::new("assemble3d-nonlinear");
    let out = d.join("b");
    let (code, _, err) = assemble(&[
        "--geometry",
        "cylinder3d",
        "--level",
        "tiny",
        "--re",
        "100",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    // the pair: the eigenvalue the simulation perturbs along (one step to learn it)
    let sim = d.join("sim");
    let simulate = |t_end: f64, dt: f64| {
        let (code, _, err) = assemble(&[
            "simulate",
            out.to_str().unwrap(),
            "--out",
            sim.to_str().unwrap(),
            "--t-end",
            &format!("{t_end}"),
            "--dt",
            &format!("{dt}"),
            "--perturb",
            "1e-4",
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
        let rep: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(sim.join("simulation.json")).unwrap())
                .unwrap();
        let l = &rep["perturbation"]["eigenvalue"];
        (l[0].as_f64().unwrap(), l[1].as_f64().unwrap())
    };
    let (re, im) = simulate(0.01, 0.01);
    assert!(
        re > 0.0 && im.abs() > 0.1,
        "the rightmost eigenvalue {re} {im}"
    );
    let period = 2.0 * std::f64::consts::PI / im.abs();
    simulate(period, period / 33.0);
    let csv = std::fs::read_to_string(sim.join("open.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|r| r.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let (e0, e1) = (rows[0][1], rows.last().unwrap()[1]);
    let rate = (e1 / e0).ln() / (2.0 * period);
    // what BDF2 makes of λ: the principal root z of (3/2 - h λ) z^2 - 2 z + 1/2 = 0,
    // growth Re(ln z) / h (0.300 for 33 steps, against Re λ = 0.313)
    let (h, lam) = (period / 33.0, faer::c64::new(re, im));
    let a = faer::c64::new(1.5, 0.0) - lam * h;
    let disc = (faer::c64::new(4.0, 0.0) - a * 2.0).sqrt();
    let z = [
        (faer::c64::new(2.0, 0.0) + disc) / (a * 2.0),
        (faer::c64::new(2.0, 0.0) - disc) / (a * 2.0),
    ]
    .into_iter()
    .max_by(|p, q| p.norm().total_cmp(&q.norm()))
    .unwrap();
    let bdf2 = z.norm().ln() / h;
    eprintln!("nonlinear 3-D wake: energy {e0:.3e} -> {e1:.3e} over T = {period:.3}: rate {rate:.4}; BDF2 of the pair {bdf2:.4}, Re λ = {re:.4}");
    assert!((rate - bdf2).abs() < 0.04 * bdf2, "{rate} vs {bdf2}");
}
