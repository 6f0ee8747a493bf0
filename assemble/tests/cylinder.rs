//! The built-in cylinder geometry (Schäfer-Turek channel): its mesh (the
//! cylinder's boundary on the circle at every level, two symmetric control
//! arcs), the DFG 2D-1 forces through the command line, and the whole story
//! of an unstable flow at Re 100: the steady wake is unstable, the feedback
//! from no K0 stabilizes it, the linear simulation shows the open loop
//! growing at the rate of its eigenvalue and the closed loop decaying.

mod common;
use assemble::cylinder::{self, Cylinder, CX, CY, R};
use assemble::mesh::Boundary;
use assemble::refinement::refine_by_rules_with;
use faer::Mat;
use flowlqr::atomic::ScratchDir;
use flowlqr::bundle::Bundle;
use flowlqr::operator::Operator;
use flowlqr::simulation::{rightmost_state, simulate, SimOptions};
use flowlqr::system::{input_matrix, output_matrix_t, with_operator, Method, WithOperator};
use std::process::Command;

fn assemble_cli(args: &[&str]) -> (i32, String) {
    let (code, _, err) = common::assemble(args);
    (code, err)
}

#[test]
fn cylinder_boundary_stays_on_the_circle_with_symmetric_control_arcs() {
    let lv = cylinder::level("small").unwrap();
    let mut m = Cylinder::default().coarse_mesh().unwrap();
    refine_by_rules_with(&mut m, &cylinder::rules(&lv), &mut cylinder::snap_to_circle);
    let (mut body, mut ctrl) = (0.0, [0.0f64; 2]);
    let mut mid = [Vec::new(), Vec::new()];
    for ([a, b], t) in &m.boundary {
        if t.kind != Boundary::Obstacle {
            continue;
        }
        let (pa, pb) = (m.vertices[*a], m.vertices[*b]);
        for p in [pa, pb] {
            let d = ((p[0] - CX).powi(2) + (p[1] - CY).powi(2)).sqrt();
            assert!(
                (d - R).abs() < 1e-12,
                "vertex {p:?} off the circle by {:.1e}",
                d - R
            );
        }
        let len = ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2)).sqrt();
        body += len;
        if let Some(k) = t.control {
            ctrl[k as usize - 1] += len;
            mid[k as usize - 1].push([0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])]);
        }
    }
    // the polygon's perimeter converges to the circle's
    assert!(
        (body - 2.0 * std::f64::consts::PI * R).abs() < 1e-3 * body,
        "{body}"
    );
    for c in ctrl {
        assert!(
            (c / body - 0.125).abs() < 0.002,
            "control arc {:.4} of the surface",
            c / body
        );
    }
    // control2 mirrors control1 about y = CY
    for p in &mid[0] {
        let q = [p[0], 2.0 * CY - p[1]];
        assert!(
            mid[1]
                .iter()
                .any(|r| (r[0] - q[0]).abs() < 1e-9 && (r[1] - q[1]).abs() < 1e-9),
            "no mirror of {p:?}"
        );
    }
    assert!(m.quality().min_angle > 14.0, "{}", m.quality().min_angle);
    assert!(m.triangles.iter().all(|t| {
        let [a, b, c] = t.map(|i| m.vertices[i]);
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 0.0
    }));
}

/// `assemble --geometry cylinder --re 20` is the DFG case 2D-1: c_D 5.5795,
/// c_L 0.010619 (measured on `small`: 5.5818, 0.01073; `medium`: 5.5797,
/// 0.01060); forces include the control arcs on the body.
#[test]
fn dfg_2d1_through_the_command_line() {
    let d = ScratchDir::new("assemble-cyl-2d1");
    let out = d.join("b");
    let (code, err) = assemble_cli(&[
        "--geometry",
        "cylinder",
        "--level",
        "small",
        "--re",
        "20",
        "--sc",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let man: serde_json::Value = common::manifest(&out);
    // c = 2 F / (U_mean^2 D), U_mean = 0.2, D = 0.1
    let scale = 2.0 / (0.2 * 0.2 * 0.1);
    let cd = man["drag"].as_f64().unwrap() * scale;
    let cl = man["lift"].as_f64().unwrap() * scale;
    assert!((cd - 5.5795).abs() < 0.005 * 5.5795, "c_D = {cd}");
    assert!((cl - 0.010619).abs() < 0.05 * 0.010619, "c_L = {cl}");
    assert_eq!(man["parameters"]["Re"], 20.0);
    assert_eq!(man["parameters"]["geometry"], "cylinder");
    assert!((man["parameters"]["inflow_peak"].as_f64().unwrap() - 0.3).abs() < 1e-12);
    assert_eq!(man["p"], cylinder::PROBES.len());
    assert_eq!(man["m"], 2);
    // a reactor level name is refused for the cylinder, --inflow-peak too
    let (code, err) = assemble_cli(&[
        "--geometry",
        "cylinder",
        "--level",
        "paper",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("reactor"), "{err}");
    let (code, err) = assemble_cli(&[
        "--geometry",
        "cylinder",
        "--level",
        "tiny",
        "--inflow-peak",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--inflow-peak"), "{err}");
}

struct Sim<'a>(&'a Bundle, Mat<f64>);

impl WithOperator for Sim<'_> {
    type Output = (faer::c64, f64, f64, f64);
    fn run<O: Operator>(self, op: &mut O, _s: f64) -> flowlqr::Result<Self::Output> {
        let Sim(b, k) = self;
        let (x0, lambda) = rightmost_state(op)?;
        let (bm, ct) = (input_matrix(b), output_matrix_t(b));
        let opts = SimOptions {
            t_end: 4.0,
            dt: 0.005,
            every: 20,
        };
        let open = simulate(op, &bm, None, &ct, &x0, &opts, &mut |_| {})?;
        let closed = simulate(op, &bm, Some(&k), &ct, &x0, &opts, &mut |_| {})?;
        let fall = closed.energy.last().unwrap() / closed.energy[0];
        Ok((lambda, open.growth_rate, closed.growth_rate, fall))
    }
}

/// The scripted example of the README on the tiny level: the steady wake at
/// Re 100 is unstable (its rightmost pair, 2.55 ± 17.25i on this level, the
/// shedding frequency St = 0.275, equals ARPACK's on the same files), RADI from no K0 gives a stabilizing feedback, and the
/// perturbation along the unstable mode grows at its rate in the open loop
/// and decays in the closed loop.
#[test]
fn re100_wake_is_unstable_and_the_feedback_stabilizes_it() {
    let d = ScratchDir::new("assemble-cyl-100");
    let out = d.join("b");
    let (code, err) = assemble_cli(&[
        "--geometry",
        "cylinder",
        "--level",
        "tiny",
        "--re",
        "100",
        "--sc",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let b = Bundle::load(&out).unwrap();
    let opts = flowlqr::newton::NewtonOptions {
        residual_tol: Some(1e-10),
        ..Default::default()
    };
    let r = flowlqr::system::solve(
        &b,
        &flowlqr::system::SolveOptions {
            riccati: opts,
            method: Some(Method::Radi),
            budget: Some(flowlqr::MemoryBudget::Bytes(1 << 30)),
            bundle_k0: false,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap()
    .remove(0);
    assert!(r.result.converged, "{}", r.result.why);
    assert_eq!(r.spectra.closed_loop_stable, Some(true));
    let kfile = d.join("K.mtx");
    flowlqr::mtx::write_dense(&kfile, r.result.k.as_ref(), "test").unwrap();
    let (lambda, open, closed, fall) = with_operator(
        &b,
        flowlqr::MemoryBudget::Bytes(1 << 30),
        Sim(&b, r.result.k),
    )
    .unwrap();
    eprintln!("cylinder Re 100 tiny: rightmost {lambda}, open-loop growth {open:.4}, closed loop {closed:.4}, energy falls by {fall:.1e}");
    // the rightmost eigenvalue against an independent computation (scipy's
    // ARPACK and SuperLU on the full index-2 pencil read from the files);
    // without scipy, at least unstable with a shedding frequency
    match arpack_rightmost(&out) {
        Some(reference) => {
            let l = faer::c64::new(lambda.re, lambda.im.abs());
            eprintln!("ARPACK's rightmost: {reference}");
            assert!(
                (l - reference).norm() <= 1e-6 * reference.norm(),
                "{lambda} vs ARPACK's {reference}"
            );
        }
        None => assert!(lambda.re > 0.0 && lambda.im.abs() > 1.0, "{lambda}"),
    }
    assert!(
        (open - lambda.re).abs() < 0.02 * lambda.re,
        "{open} vs {}",
        lambda.re
    );
    assert!(closed < -0.1, "{closed}");
    assert!(fall < 1e-3, "{fall:.1e}");
    nonlinear(&out, &kfile, d.join("nl").as_path());
}

/// The rightmost eigenvalue (upper member) of a bundle's pencil from
/// `tests/reference/rightmost_arpack.py` (shifts `i w`, `w = 0, 6, ..., 30`),
/// or `None` with a notice when python3 has no scipy.
fn arpack_rightmost(bundle: &std::path::Path) -> Option<faer::c64> {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/reference/rightmost_arpack.py");
    let has_scipy = Command::new("python3")
        .args(["-c", "import scipy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_scipy {
        flowlqr::reference::skip_notice(
            "cylinder: python3 has no scipy (pip install scipy): the Re 100 eigenvalue is not compared with ARPACK",
        );
        return None;
    }
    let o = Command::new("python3")
        .arg(&script)
        .arg(bundle)
        .args(["30", "6", "8"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let first = text.lines().next().expect("ARPACK found no eigenvalue");
    let v: Vec<f64> = first
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    Some(faer::c64::new(v[0], v[1]))
}

/// `assemble simulate`: the steady state stays put without a perturbation;
/// from 1 % along the unstable mode the open loop grows by orders of
/// magnitude towards shedding, and the feedback through the boundary control
/// brings the nonlinear flow back to the steady state.
fn nonlinear(bundle: &std::path::Path, k: &std::path::Path, out: &std::path::Path) {
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "simulate",
            bundle.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ];
        args.extend_from_slice(extra);
        let (code, err) = assemble_cli(&args);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&std::fs::read_to_string(out.join("simulation.json")).unwrap())
            .unwrap()
    };
    let rep = run(&["--perturb", "0", "--t-end", "0.1", "--dt", "0.01"]);
    let e = rep["runs"]["open"]["energy_final"].as_f64().unwrap();
    assert!(e < 1e-20, "the steady state drifts: energy {e:.1e}");
    let rep = run(&[
        "--k",
        k.to_str().unwrap(),
        "--t-end",
        "3",
        "--dt",
        "0.02",
        "--perturb",
        "0.01",
        "--vtu-every",
        "50",
    ]);
    let (o, c) = (&rep["runs"]["open"], &rep["runs"]["closed"]);
    let e0 = o["energy_initial"].as_f64().unwrap();
    let (eo, ec) = (
        o["energy_final"].as_f64().unwrap(),
        c["energy_final"].as_f64().unwrap(),
    );
    eprintln!(
        "nonlinear Re 100: energy {e0:.2e} -> open {eo:.2e}, closed {ec:.2e}; {} s per step",
        o["seconds_per_step"]
    );
    assert!(
        eo > 100.0 * e0,
        "the open loop does not grow: {e0:.2e} -> {eo:.2e}"
    );
    assert!(
        ec < 1e-3 * e0,
        "the closed loop does not return: {e0:.2e} -> {ec:.2e}"
    );
    // the files of the issue
    let head = std::fs::read_to_string(out.join("closed.csv")).unwrap();
    assert!(
        head.starts_with("t,energy,drag,lift,q,u1,u2\n"),
        "{}",
        &head[..60]
    );
    let pvd = std::fs::read_to_string(out.join("open.pvd")).unwrap();
    assert!(pvd.contains("open_00050.vtu") && out.join("closed_00150.vtu").is_file());
    strong_gain(bundle, k, out, e0);
    failure_keeps_what_was_computed(bundle, k, out);
}

/// An LQR gain keeps the closed loop stable when it is multiplied by any
/// factor >= 1/2 (the gain margin of LQR, R = I), and a large factor makes
/// the feedback stiff: `200 K` at the open loop's time step must run to the
/// end, its energy falling over the second half and staying below the open
/// loop's, which only a feedback implicit in the time step allows (with the
/// feedback of the extrapolated state, an explicit term, the step's Newton
/// stops at t = 0.02: "did not converge (residual 5.78e2 after 4
/// iterations)", 2026-12-19, commit 187d375).
fn strong_gain(bundle: &std::path::Path, k: &std::path::Path, out: &std::path::Path, e0: f64) {
    let kk = flowlqr::mtx::read(k).unwrap().into_dense() * 200.0;
    let kfile = out.with_extension("k200.mtx");
    flowlqr::mtx::write_dense(&kfile, kk.as_ref(), "200 K").unwrap();
    let o2 = out.with_extension("strong");
    let (code, err) = assemble_cli(&[
        "simulate",
        bundle.to_str().unwrap(),
        "--out",
        o2.to_str().unwrap(),
        "--quiet",
        "--k",
        kfile.to_str().unwrap(),
        "--t-end",
        "1",
        "--dt",
        "0.02",
        "--perturb",
        "0.01",
    ]);
    assert_eq!(code, 0, "{err}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o2.join("simulation.json")).unwrap())
            .unwrap();
    let (c, o) = (&rep["runs"]["closed"], &rep["runs"]["open"]);
    assert_eq!(c["completed"], true, "{c}");
    let (ec, eo) = (
        c["energy_final"].as_f64().unwrap(),
        o["energy_final"].as_f64().unwrap(),
    );
    let text = std::fs::read_to_string(o2.join("closed.csv")).unwrap();
    let at = |t: f64| -> f64 {
        text.lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .find(|v| (v[0] - t).abs() < 1e-9)
            .map(|v| v[1])
            .unwrap()
    };
    let half = at(0.5);
    eprintln!("200 K at dt = 0.02: energy {e0:.2e} -> {half:.2e} at t = 0.5 -> {ec:.2e} at t = 1 (open loop {eo:.2e})");
    assert!(
        ec < half && ec < 0.5 * eo,
        "200 K: {half:.2e} -> {ec:.2e}, open {eo:.2e}"
    );
}

/// A run that stops early (one Newton iteration per step at a time step far
/// too large) exits 1 with the reason, and its csv and simulation.json still
/// hold what it computed.
fn failure_keeps_what_was_computed(
    bundle: &std::path::Path,
    k: &std::path::Path,
    out: &std::path::Path,
) {
    let o3 = out.with_extension("fail");
    let (code, err) = assemble_cli(&[
        "simulate",
        bundle.to_str().unwrap(),
        "--out",
        o3.to_str().unwrap(),
        "--quiet",
        "--k",
        k.to_str().unwrap(),
        "--t-end",
        "20",
        "--dt",
        "2",
        "--max-newton",
        "1",
        "--perturb",
        "0.05",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("stopped at t ="), "{err}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o3.join("simulation.json")).unwrap())
            .unwrap();
    let failed: Vec<&str> = ["open", "closed"]
        .into_iter()
        .filter(|r| rep["runs"][r]["completed"] == false)
        .collect();
    assert!(!failed.is_empty(), "{rep}");
    for r in failed {
        let why = rep["runs"][r]["failure"].as_str().unwrap();
        assert!(why.contains("did not converge"), "{why}");
        let csv = std::fs::read_to_string(o3.join(format!("{r}.csv"))).unwrap();
        assert!(csv.lines().count() >= 2, "{csv}");
    }
}

/// BDF2 is second order in time for the nonlinear flow: the lift after
/// about one shedding period (t = 0.32) from the same perturbed state,
/// at dt = 0.02, 0.01, 0.005 against dt = 0.00125 (ω dt = 0.34 .. 0.09 for
/// the shedding frequency ω = 17); the error falls about 4x per halving
/// once ω dt is small.
#[test]
fn nonlinear_lift_converges_at_second_order_in_dt() {
    let d = ScratchDir::new("assemble-cyl-dt");
    let b = d.join("b");
    let (code, err) = assemble_cli(&[
        "--geometry",
        "cylinder",
        "--level",
        "tiny",
        "--re",
        "100",
        "--sc",
        "1",
        "--out",
        b.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let lift = |dt: &str| -> f64 {
        let out = d.join(format!("dt{dt}"));
        let (code, err) = assemble_cli(&[
            "simulate",
            b.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--t-end",
            "0.32",
            "--dt",
            dt,
            "--perturb",
            "0.05",
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
        let text = std::fs::read_to_string(out.join("open.csv")).unwrap();
        let last: Vec<f64> = text
            .lines()
            .last()
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        assert!((last[0] - 0.32).abs() < 1e-12);
        last[3]
    };
    let reference = lift("0.00125");
    let errs: Vec<f64> = ["0.02", "0.01", "0.005"]
        .iter()
        .map(|dt| (lift(dt) - reference).abs())
        .collect();
    eprintln!(
        "lift at t = 0.32: reference {reference:.6e}, errors at dt = 0.02, 0.01, 0.005: {errs:?}"
    );
    let rates: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    assert!(
        rates[0] > 1.4 && (1.7..2.5).contains(&rates[1]),
        "observed orders {rates:?}: {errs:?}"
    );
}
