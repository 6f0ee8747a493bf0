//! The verdict on an unstable pair that the discs of a fixed, 20-wide axis
//! placement would leave in a gap (issue 24): a coupled index-2 bundle with
//! a chosen spectrum ([`flowlqr::spectral`]): a cluster of slow stable
//! transport modes near 0, one unstable flow pair `0.26 ± 2.65i`, stable flow
//! pairs up to `20i`. Solved with Newton's options and with the defaults,
//! both against the dense reference K; the spectrum lists the pair; a run
//! whose coverage is limited never says `stable`.
use faer::Mat;
use flowlqr::atomic::ScratchDir;
use flowlqr::bundle::Bundle;
use flowlqr::spectral::Spectral;
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;
use common::{json, solve, write};

/// The dense reference gain of the bundle (λ = 1).
fn reference(b: &Bundle) -> Mat<f64> {
    let (m, a, gt) = flowlqr::dense::dense_system(b);
    let s = b.sizes();
    let n = s.n();
    let bq = Mat::from_fn(n, s.m, |i, j| if i < s.nv { b.bz[(i, j)] } else { 0.0 });
    let (cz, cc) = (b.cz.as_ref().unwrap(), b.cc.as_ref().unwrap());
    let cq = Mat::from_fn(n, s.p, |i, j| {
        if i < s.nv {
            cz[(j, i)]
        } else {
            cc[(j, i - s.nv)]
        }
    });
    flowlqr::dense::reference_gain(&m, &a, &gt, &bq, &cq, 1.0).unwrap()
}

/// A scratch folder `tag` with the bundle of the slow cluster and the
/// unstable pair written in its `bundle` folder.
fn pair_bundle(tag: &str) -> (ScratchDir, Bundle, PathBuf) {
    let d = ScratchDir::new(tag);
    let b = Spectral::slow_cluster_with_unstable_pair().bundle();
    let bdir = d.join("bundle");
    write(&b, &bdir);
    (d, b, bdir)
}

fn k_error(dir: &Path, kref: &Mat<f64>) -> f64 {
    let k = flowlqr::mtx::read(&dir.join("K.mtx")).unwrap().into_dense();
    (&k - kref).norm_l2() / kref.norm_l2()
}

#[test]
fn unstable_pair_in_a_fixed_placement_gap_is_found_and_stabilized() {
    let (d, b, bdir) = pair_bundle("flowlqr-verdict");
    let bs = bdir.to_str().unwrap();
    // the builder's claim, independently: the projected pencil has the pair
    let (m, a, gt) = flowlqr::dense::dense_system(&b);
    let ev = flowlqr::dense::manifold_eigenvalues(&m, &a, &gt).unwrap();
    let unstable: Vec<_> = ev.iter().filter(|z| z.re > 0.0).collect();
    assert_eq!(unstable.len(), 2, "{unstable:?}");
    assert!((unstable[0].re - 0.26).abs() < 1e-8 && (unstable[0].im.abs() - 2.65).abs() < 1e-8);
    let slow = ev.iter().filter(|z| z.re > -0.4 && z.re < 0.0).count();
    assert!(slow >= 30, "the slow cluster: {slow}");
    let kref = reference(&b);

    // Newton's options: Newton from zero, which must not start there
    let newton = d.join("newton");
    let (code, err) = solve(&[
        bs,
        "--out",
        newton.to_str().unwrap(),
        "--newton-tol",
        "1e-12",
        "--adi-tol",
        "1e-12",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let rep = json(&newton.join("report.json"));
    assert_eq!(rep["closed_loop_verdict"], "stable", "{rep}");
    assert_eq!(rep["closed_loop_stable"], true);
    let init = rep["initial_feedback"].to_string();
    assert!(
        init.contains("bernoulli") || init.contains("radi"),
        "{init}"
    );
    let e = k_error(&newton, &kref);
    assert!(e < 1e-8, "Newton with its options: K error {e:.2e}");

    // the defaults
    let def = d.join("defaults");
    let (code, err) = solve(&[bs, "--out", def.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    let rep = json(&def.join("report.json"));
    assert_eq!(rep["closed_loop_verdict"], "stable", "{rep}");
    let e = k_error(&def, &kref);
    assert!(e < 1e-8, "defaults: K error {e:.2e}");

    // the open-loop spectrum lists the pair and says unstable
    let sp = d.join("spectrum");
    let (code, err) = solve(&["spectrum", bs, "--out", sp.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    let s = json(&sp.join("spectrum.json"));
    assert_eq!(s["verdict"], "unstable", "{s}");
    assert_eq!(s["closed_loop_stable"], false);
    let eigs = s["spectrum"]["eigenvalues"].as_array().unwrap();
    assert!(
        eigs.iter().any(|e| {
            (e["re"].as_f64().unwrap() - 0.26).abs() < 1e-7
                && (e["im"].as_f64().unwrap() - 2.65).abs() < 1e-7
        }),
        "{eigs:?}"
    );
    // the search region holds the pair
    let w = s["search_region"]["omega_max"].as_f64().unwrap();
    assert!(w >= 2.65, "omega_max {w}");

    // the stable closed loop with coverage limited to one shift: null, gaps
    let lim = d.join("limited");
    let kfile = def.join("K.mtx");
    let (code, err) = solve(&[
        "spectrum",
        bs,
        "--k",
        kfile.to_str().unwrap(),
        "--spectrum-shifts",
        "1",
        "--out",
        lim.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let s = json(&lim.join("spectrum.json"));
    assert_eq!(s["closed_loop_stable"], Value::Null, "{s}");
    assert_eq!(s["verdict"], "uncertified");
    assert!(!s["gaps"].as_array().unwrap().is_empty());
    assert!(
        err.contains("not covered") || err.contains("uncertified"),
        "{err}"
    );
    // and with the default coverage the same closed loop is certified
    let full = d.join("full");
    let (code, err) = solve(&[
        "spectrum",
        bs,
        "--k",
        kfile.to_str().unwrap(),
        "--out",
        full.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let s = json(&full.join("spectrum.json"));
    assert_eq!(s["closed_loop_stable"], true, "{s}");
    assert!(s["gaps"].as_array().unwrap().is_empty());
}

#[test]
fn initial_zero_on_an_unstable_open_loop_is_refused() {
    let (d, _, bdir) = pair_bundle("flowlqr-verdict-zero");
    let out = d.join("out");
    let (code, err) = solve(&[
        bdir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--method",
        "newton",
        "--initial",
        "zero",
        "--quiet",
    ]);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("unstable"), "{err}");
    assert!(!out.join("K.mtx").exists());
}

/// The start from a Bernoulli K0 (issue 24): its closed loop has the mirrored
/// eigenvalues `-conj(λ)` exactly, so Penzl's and RADI's shifts land on them,
/// where `A^T + q M` of the open loop (which the Woodbury solves factor) is
/// singular. A dense cluster of slow transport modes, and the unstable pair
/// alone in the flow: RADI (the default, from zero: it needs no stabilizing
/// start) and Newton-ADI with its options (from the Bernoulli K0) both reach
/// the dense reference without a fallback.
#[test]
fn bernoulli_start_reaches_the_reference_with_both_methods() {
    let d = ScratchDir::new("flowlqr-verdict-bernoulli");
    let mut sp = Spectral::slow_cluster_with_unstable_pair();
    sp.flow
        .retain(|&(re, im)| !(re < 0.0 && (3.2..4.5).contains(&im)));
    sp.transport.clear();
    for k in 0..18 {
        let k = k as f64;
        sp.transport.push((-0.01 - 0.02 * k, 0.012 * k + 0.01));
    }
    for k in 0..6 {
        sp.transport.push((-0.03 - 0.05 * k as f64, 0.0));
    }
    let b = sp.bundle();
    let bdir = d.join("bundle");
    write(&b, &bdir);
    let bs = bdir.to_str().unwrap();
    let kref = reference(&b);
    for (name, extra) in [
        ("defaults", vec![]),
        (
            "newton",
            vec![
                "--method",
                "newton",
                "--newton-tol",
                "1e-12",
                "--adi-tol",
                "1e-12",
            ],
        ),
    ] {
        let out = d.join(name);
        let mut args = vec![bs, "--out", out.to_str().unwrap(), "--quiet"];
        args.extend(extra);
        let (code, err) = solve(&args);
        assert_eq!(code, 0, "{name}: {err}");
        let rep = json(&out.join("report.json"));
        // RADI needs no stabilizing start: from zero, the mirrored unstable
        // Ritz values among its first shifts; Newton-ADI from the Bernoulli K0
        let start = if name == "defaults" {
            "zero"
        } else {
            "bernoulli"
        };
        assert_eq!(rep["initial_feedback"]["source"], start, "{name}: {rep}");
        if name == "defaults" {
            let seen = rep["ritz_values"]["unstable"].as_array().unwrap();
            assert!(
                !seen.is_empty(),
                "the open loop's Ritz values show the pair"
            );
        }
        assert_eq!(rep["closed_loop_verdict"], "stable", "{name}");
        let e = k_error(&out, &kref);
        assert!(e < 1e-8, "{name}: K error {e:.2e}");
    }
}

/// The open loop's search region that the final check widens is computed on
/// a second thread beside the Riccati iteration (two lanes): the same lines
/// as the one computed after the iteration with `--lanes 1`, and the same K.
#[test]
fn search_region_beside_the_iteration_is_the_one_computed_after_it() {
    let (d, b, bdir) = pair_bundle("flowlqr-region-beside");
    let bs = bdir.to_str().unwrap();
    let kref = reference(&b);
    let region_of = |lanes: &str| {
        let out = d.join(format!("lanes{lanes}"));
        let (code, err) = solve(&[
            bs,
            "--out",
            out.to_str().unwrap(),
            "--lanes",
            lanes,
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
        let rep = json(&out.join("report.json"));
        assert_eq!(rep["closed_loop_verdict"], "stable", "{rep}");
        let e = k_error(&out, &kref);
        assert!(e < 1e-8, "--lanes {lanes}: K error {e:.2e}");
        rep["spectra"]["final"]["region"].clone()
    };
    let (two, one) = (region_of("2"), region_of("1"));
    assert_eq!(two["source"], "open loop + Riccati margin", "{two}");
    assert_eq!(one["source"], two["source"]);
    let lines = |r: &Value| -> Vec<f64> {
        r["lines"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|l| l.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
            .collect()
    };
    let (l2, l1) = (lines(&two), lines(&one));
    assert!(l2.len() >= 2 && l2.len() == l1.len(), "{two} / {one}");
    for (a, b) in l2.iter().zip(&l1) {
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{two} / {one}");
    }
    // the region holds the open loop's unstable pair (0.26 + 2.65i)
    let w = two["omega_max"].as_f64().unwrap();
    assert!(w >= 2.65, "omega_max {w}");
    assert!(two["seconds"].as_f64().unwrap() > 0.0);
}

/// The external Re 300 data's default solve: every eigenvalue of the dense
/// closed-loop pencil (the `K.mtx` written, projected onto the manifold)
/// that lies inside a disc of the final check's report was found. Before
/// 2026-12-25 an empty disc stopped early at `0.78 + 3.43i` held
/// `-1.19 + 3.72i` unfound (at 0.986 of its radius).
#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn re300_final_check_finds_every_dense_eigenvalue_inside_its_discs() {
    let data = common::root().join("../shared/data/nse-cylinder-lvl1/re300_A.mtx");
    if !data.is_file() {
        flowlqr::reference::skip_notice(
            "../shared/data is absent: solve/tests/verdict.rs skips the Re 300 discs",
        );
        return;
    }
    let d = common::tmp("re300-discs");
    let out = d.join("out");
    let (code, err) = solve(&[
        "matrices/nse-re300",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let b = Bundle::load(&common::root().join("matrices/nse-re300")).unwrap();
    let k = flowlqr::mtx::read(&out.join("K.mtx")).unwrap().into_dense();
    let (m, a, gt) = flowlqr::dense::dense_system(&b);
    let a = a - flowlqr::dense::dense_b(&b) * &k;
    let dense = flowlqr::dense::manifold_eigenvalues(&m, &a, &gt).unwrap();
    let report = json(&out.join("report.json"));
    let fin = &report["spectra"]["final"];
    let c = |v: &Value| faer::c64::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
    let discs: Vec<(faer::c64, f64)> = fin["shifts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (c(&r["shift"]), r["radius"].as_f64().unwrap()))
        .collect();
    let found: Vec<faer::c64> = fin["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| faer::c64::new(e["re"].as_f64().unwrap(), e["im"].as_f64().unwrap()))
        .collect();
    assert_eq!(fin["verdict"], Value::Bool(true), "{fin}");
    let mut inside = 0;
    for l in dense.iter().filter(|l| l.im >= 0.0) {
        if let Some((s, r)) = discs.iter().find(|(s, r)| (l - s).norm() < *r) {
            inside += 1;
            let d = found
                .iter()
                .map(|e| (e - l).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                d <= 1e-6 * l.norm().max(1.0),
                "dense eigenvalue {l} lies in the disc of radius {r} at {s} ({:.4} of it) and was not found",
                (l - s).norm() / r
            );
        }
    }
    // the discs hold the rightmost eigenvalues (two real ones at least)
    assert!(inside >= 2, "{inside} dense eigenvalues inside the discs");
}
