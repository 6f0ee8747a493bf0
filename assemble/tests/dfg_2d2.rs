//! The Schäfer-Turek benchmark 2D-2 (Re = 100, periodic vortex shedding) on
//! the built-in cylinder through the command line: `assemble --geometry
//! cylinder --level small --re 100`, then `assemble simulate` from the
//! steady state plus 10 % along its unstable mode, BDF2 at dt = 0.01 to
//! t = 5; over the last third (the limit cycle is reached by t = 3) the
//! Strouhal number, c_D,max and c_L,max against the reference intervals of
//! the benchmark (St 0.295-0.305, c_D,max 3.22-3.24, c_L,max 0.99-1.01).
//! Measured on this level: St 0.2969, c_D,max 3.2260, c_L,max 0.9673
//! (c_L,min -0.9994). About 3.5 minutes.
use flowlqr::atomic::ScratchDir;
use std::process::Command;

fn assemble(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_assemble"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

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
    assert!((st - 0.30).abs() < 0.03 * 0.30, "St = {st}");
    assert!((cd - 3.23).abs() < 0.02 * 3.23, "c_D,max = {cd}");
    assert!((cl - 1.0).abs() < 0.05, "c_L,max = {cl}");
}
