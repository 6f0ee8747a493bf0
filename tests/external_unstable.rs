//! Unstable flow without a given K0 on the external NAVIER data
//! (../shared/data/nse-cylinder-lvl1): the open-loop pair of Re 300 found,
//! the Bernoulli start reaching the K of the run from Feed0, the filter
//! equation from Feed1 and from no initial gain, Re 100 (stable) from zero.
//! Skips with a notice when the data are absent.
mod common;
use faer::{c64, Mat};
use flowlqr::bundle::Bundle;
use flowlqr::newton::{Equation, NewtonOptions};
use flowlqr::spectrum::SpectrumOptions;
use flowlqr::system::{bundle_spectrum, SolveOutcome};
use std::path::Path;

fn load(name: &str) -> Option<Bundle> {
    common::external::load(name, "tests/external_unstable.rs")
}

fn run(b: &Bundle, k0: Option<&Mat<f64>>, opts: &NewtonOptions) -> SolveOutcome {
    let out = common::solve::solve_one(
        b,
        &flowlqr::system::SolveOptions {
            k0: k0.cloned(),
            ..common::solve::options(&opts, flowlqr::system::Method::Newton)
        },
    )
    .unwrap();
    let r = &out.result;
    assert!(r.converged, "{}", r.why);
    let last = r.steps.last().unwrap();
    eprintln!(
        "from {}: {} Newton steps, residual {:.2e}",
        out.initial.source,
        r.steps.len(),
        last.residual
    );
    assert!(
        last.residual <= 1e-10,
        "normalized residual {:.2e}",
        last.residual
    );
    assert_eq!(out.spectra.closed_loop_stable, Some(true));
    out
}

fn rel(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    (a - b).norm_l2() / b.norm_l2()
}

#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn re300_open_loop_pair_is_found() {
    let Some(b) = load("nse-re300") else { return };
    let (sp, _) = bundle_spectrum(
        &b,
        None,
        Equation::Control,
        &SpectrumOptions::default(),
        flowlqr::MemoryBudget::Bytes(1 << 30),
    )
    .unwrap();
    let un = sp.unstable();
    assert_eq!(
        un.len(),
        1,
        "{:?}",
        sp.eigenvalues.iter().take(3).collect::<Vec<_>>()
    );
    // the data's README: 0.145 ± 4.39i
    assert!(
        (un[0].value() - c64::new(0.145, 4.39)).norm() < 5e-3,
        "{:?}",
        un[0]
    );
    assert!(un[0].residual < 1e-8);
    // with Feed0 the closed loop is stable
    let (sp, _) = bundle_spectrum(
        &b,
        b.k0.as_ref(),
        Equation::Control,
        &SpectrumOptions::default(),
        flowlqr::MemoryBudget::Bytes(1 << 30),
    )
    .unwrap();
    assert!(sp.certified_stable(), "{:?} {:?}", sp.verdict, sp.gaps);
}

#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn re300_from_no_k0_reaches_the_k_of_feed0() {
    let Some(b) = load("nse-re300") else { return };
    let opts = NewtonOptions {
        newton_tol: 1e-10,
        ..Default::default()
    };
    let from_feed0 = run(&b, b.k0.as_ref(), &opts);
    assert_eq!(from_feed0.initial.source, "given");
    let from_bernoulli = run(&b, None, &opts);
    assert_eq!(from_bernoulli.initial.source, "bernoulli");
    let mv = &from_bernoulli.initial.moved;
    assert_eq!(mv.len(), 1);
    assert!(
        (mv[0].to[0] + mv[0].from[0]).abs() < 1e-8 && (mv[0].to[1] - mv[0].from[1]).abs() < 1e-8,
        "{mv:?}"
    );
    let e = rel(&from_bernoulli.result.k, &from_feed0.result.k);
    eprintln!("K from Bernoulli vs from Feed0: {e:.2e}");
    assert!(e < 1e-8, "{e:.2e}");
}

#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn re300_filter_from_feed1_and_from_no_initial_gain() {
    let Some(b) = load("nse-re300") else { return };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let feed1 = flowlqr::mtx::read(&root.join("../shared/data/nse-cylinder-lvl1/re300_Feed1.mtx"))
        .unwrap()
        .into_dense();
    let l0 = feed1.transpose().to_owned(); // rows: L^T
    let opts = NewtonOptions {
        equation: Equation::Filter,
        newton_tol: 1e-10,
        ..Default::default()
    };
    let a = run(&b, Some(&l0), &opts);
    let c = run(&b, None, &opts);
    assert_eq!(c.initial.source, "bernoulli");
    let e = rel(&a.result.k, &c.result.k);
    eprintln!("filter gain from Feed1 vs from Bernoulli: {e:.2e}");
    // both at residuals ~1e-13; the filter gain is the more sensitive one
    assert!(e < 1e-7, "{e:.2e}");
}

#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn re100_is_stable_and_starts_from_zero() {
    let Some(b) = load("nse-re100") else { return };
    let out = run(&b, None, &NewtonOptions::default());
    assert_eq!(out.initial.source, "zero");
    assert!(out.initial.moved.is_empty());
}

/// RADI from zero on the shared data, both equations for Re 300 (unstable:
/// RADI builds its feedback as it goes and needs no stabilizing start) and
/// control for Re 100: the gains of Newton-ADI (the stabilizing solution is
/// unique), stable closed loops.
#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn radi_from_zero_reaches_newtons_gains() {
    let Some(b300) = load("nse-re300") else {
        return;
    };
    let b100 = load("nse-re100").unwrap();
    for (b, equation, k0) in [
        (&b300, Equation::Control, b300.k0.clone()),
        (&b300, Equation::Filter, None),
        (&b100, Equation::Control, None),
    ] {
        let opts = NewtonOptions {
            equation,
            residual_tol: Some(1e-11),
            max_adi: 3000,
            ..Default::default()
        };
        let newton = run(b, k0.as_ref(), &opts);
        let out = common::solve::solve_one(
            b,
            &common::solve::options(&opts, flowlqr::system::Method::Radi),
        )
        .unwrap();
        let r = &out.result;
        assert!(r.converged, "{}", r.why);
        let last = r.radi.last().unwrap();
        assert!(last.residual <= 1e-11, "{}", last.residual);
        assert_eq!(out.spectra.closed_loop_stable, Some(true));
        let e = rel(&r.k, &newton.result.k);
        eprintln!(
            "RADI {equation:?}: {} steps, rank {}, residual {:.1e}, K vs Newton {e:.1e}",
            last.step, last.rank, last.residual
        );
        // both at residuals ~1e-11: the gains agree to what that allows
        assert!(e < 1e-6, "RADI's gain differs from Newton's by {e:.1e}");
    }
}
