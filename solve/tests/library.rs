//! One policy under both entry points: `flowlqr::system::solve` with
//! `SolveOptions::default()` makes the same choices as `solve BUNDLE --out
//! DIR` (method, start, memory budget, tolerance) and gives the same K, to
//! the last bit; likewise for `--method newton` and `method:
//! Some(Method::Newton)`.
mod common;

use common::{json, root, solve, tmp};
use flowlqr::bundle::Bundle;
use flowlqr::system::{Method, SolveOptions};

fn library_and_command_line_agree(tag: &str, extra: &[&str], opts: SolveOptions) {
    // as `solve` (--threads 1): faer on one thread, so that sums run in one order
    faer::set_global_parallelism(faer::Par::Seq);
    let bundle = root().join("matrices/reactor-tiny");
    let d = tmp(tag);
    let out = d.join("o");
    let mut args = vec![
        bundle.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let (code, err) = solve(&args);
    assert_eq!(code, 0, "{err}");
    let rep = json(&out.join("report.json"));
    let b = Bundle::load(&bundle).unwrap();
    let outs = flowlqr::system::solve(&b, &opts, &mut |_| {}).unwrap();
    let lib = &outs[0];
    assert_eq!(rep["method"], serde_json::json!(opts.method_for(&b)));
    // the same memory plan (its bytes follow the factor size each process
    // measures, with solve's counting allocator or without it here)
    assert_eq!(
        rep["options"]["memory_budget"].as_str(),
        Some(opts.budget_for(&b).describe().as_str()),
        "the same memory budget"
    );
    assert_eq!(rep["initial_feedback"]["source"], lib.initial.source);
    assert_eq!(
        rep["iterations"].as_u64(),
        Some(lib.result.iterations() as u64)
    );
    let k_cli = flowlqr::mtx::read(&out.join("K.mtx")).unwrap().into_dense();
    let k_lib = &lib.result.k;
    assert_eq!(
        (k_cli.nrows(), k_cli.ncols()),
        (k_lib.nrows(), k_lib.ncols())
    );
    let diff = (&k_cli - k_lib).norm_l2() / k_lib.norm_l2();
    // K.mtx holds 17 significant digits: the same numbers
    assert!(diff < 1e-15, "K differs by {diff:e}");
    assert_eq!(
        rep["closed_loop_stable"],
        serde_json::json!(lib.spectra.closed_loop_stable)
    );
}

#[test]
fn the_default_solve_is_the_default_library_call() {
    let b = Bundle::load(&root().join("matrices/reactor-tiny")).unwrap();
    assert_eq!(SolveOptions::default().method_for(&b), Method::Radi);
    library_and_command_line_agree("library-default", &[], SolveOptions::default());
}

#[test]
fn method_newton_is_the_library_call_with_newton() {
    let opts = SolveOptions {
        method: Some(Method::Newton),
        ..Default::default()
    };
    library_and_command_line_agree("library-newton", &["--method", "newton"], opts);
}
