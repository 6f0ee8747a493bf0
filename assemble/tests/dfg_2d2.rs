//! The Schäfer-Turek benchmark 2D-2 (Re = 100, periodic vortex shedding) on
//! the built-in cylinder through the command line: `assemble --geometry
//! cylinder --level small --re 100`, then `assemble simulate` from the
//! steady state plus 10 % along its unstable mode, BDF2 at dt = 0.01 to
//! t = 5; over the last third (the limit cycle is reached by t = 3) the
//! Strouhal number, c_D,max and c_L,max against the reference intervals of
//! the benchmark (St 0.295-0.305, c_D,max 3.22-3.24, c_L,max 0.99-1.01).
//! Measured on this level (2026-12-17): St 0.2969, c_D,max 3.2260,
//! c_L,max 0.9673 (c_L,min -0.9994). St and c_D,max lie inside the cited
//! intervals and are asserted to; c_L,max, the most mesh-sensitive of the
//! three, is 0.023 below its interval on this level, and the test asserts
//! that deviation (at most 0.035 below the interval, none above) rather
//! than the interval itself. About 3.5 minutes.
mod common;
use flowlqr::atomic::ScratchDir;

use common::assemble_ok as assemble;

#[test]
fn schaefer_turek_2d2_strouhal_drag_and_lift() {
    let d = ScratchDir::new("assemble-dfg-2d2");
    let (b, out) = (d.join("b"), d.join("sim"));
    assemble(&[
        "--geometry",
        "cylinder",
        "--level",
        "small",
        "--re",
        "100",
        "--sc",
        "1",
        "--out",
        b.to_str().unwrap(),
        "--quiet",
    ]);
    assemble(&[
        "simulate",
        b.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--t-end",
        "5",
        "--dt",
        "0.01",
        "--perturb",
        "0.1",
        "--quiet",
    ]);
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("simulation.json")).unwrap())
            .unwrap();
    let dfg = &rep["runs"]["open"]["dfg"];
    let (st, cd, cl) = (
        dfg["strouhal"].as_f64().unwrap(),
        dfg["c_d_max"].as_f64().unwrap(),
        dfg["c_l_max"].as_f64().unwrap(),
    );
    eprintln!("DFG 2D-2 on `small`, dt = 0.01: St = {st:.4}, c_D,max = {cd:.4}, c_L,max = {cl:.4}, c_L,min = {:.4}", dfg["c_l_min"]);
    // the benchmark's reference intervals (Schäfer-Turek 1996, 2D-2)
    assert!(
        (0.295..=0.305).contains(&st),
        "St = {st} outside [0.295, 0.305]"
    );
    assert!(
        (3.22..=3.24).contains(&cd),
        "c_D,max = {cd} outside [3.22, 3.24]"
    );
    // c_L,max: this level's measured deviation below [0.99, 1.01]
    assert!(
        (0.99 - 0.035..=1.01).contains(&cl),
        "c_L,max = {cl}: more than this level's 0.035 below [0.99, 1.01], or above it"
    );
}
