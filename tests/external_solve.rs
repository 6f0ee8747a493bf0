//! Newton-ADI on the external NAVIER data (../shared/data/nse-cylinder-lvl1):
//! Re 100 from K0 = 0 and Re 300 from Feed0, to a normalized Riccati residual
//! of 1e-10, and closed loops whose converged rightmost Ritz values (through
//! saddle-point solves) lie in the left half plane. Skips with a notice when
//! the data are absent.
mod common;
use flowlqr::bundle::Bundle;
use flowlqr::closed_loop::ClosedLoop;
use flowlqr::newton::{NewtonForm, NewtonOptions};
use flowlqr::operator::Trans;
use flowlqr::saddle::SaddlePointOperator;
use flowlqr::shifts;
use flowlqr::system::{input_matrix, solve_bundle};

fn load(name: &str) -> Option<Bundle> {
    common::external::load(name, "tests/external_solve.rs")
}

fn op(b: &Bundle) -> SaddlePointOperator {
    SaddlePointOperator::from_bundle(b, flowlqr::MemoryBudget::Bytes(1 << 30)).unwrap()
}

/// Converged Ritz values of the closed loop in the right half plane.
fn unstable_ritz(b: &Bundle, k: Option<&faer::Mat<f64>>) -> Vec<(f64, f64)> {
    let mut o = op(b);
    let mut cl = ClosedLoop::new(
        &mut o,
        Trans::T,
        k.map(|k| k.transpose().to_owned()),
        input_matrix(b),
    );
    let (_, info) = shifts::penzl(&mut cl, 60, 60, 20).unwrap();
    info.unstable
}

/// Solve to a normalized residual of 1e-10: the residual form with the
/// default options gets there by itself; Kleinman's form (the paper's
/// Algorithm 1) needs tol_ADI = 1e-12, its residual cannot drop below it.
fn solve_to_1e10(b: &Bundle, form: NewtonForm) -> faer::Mat<f64> {
    let opts = match form {
        NewtonForm::Residual => NewtonOptions::default(),
        NewtonForm::Kleinman => NewtonOptions {
            adi_tol: 1e-12,
            form,
            ..Default::default()
        },
    };
    let out = solve_bundle(
        b,
        b.k0.as_ref(),
        &opts,
        flowlqr::MemoryBudget::Bytes(1 << 30),
        &mut |_| {},
    )
    .unwrap();
    let r = &out.result;
    assert!(r.converged, "{}", r.why);
    let last = r.steps.last().unwrap();
    eprintln!(
        "{} Newton steps, residual {:.2e}, factorizations {} + {}",
        r.steps.len(),
        last.residual,
        out.stats.factorizations_real,
        out.stats.factorizations_complex
    );
    assert!(
        last.residual <= 1e-10,
        "normalized residual {:.2e}",
        last.residual
    );
    // one factorization per distinct shift of each shift list (conjugates
    // share one), plus the q = 0 one of each Penzl run and the mass matrix's
    let distinct: usize = r
        .shift_sets
        .iter()
        .map(|s| s.iter().filter(|q| q.im >= 0.0).count())
        .sum();
    assert!(
        out.stats.factorizations_real + out.stats.factorizations_complex
            <= distinct + r.shift_sets.len() + 1,
        "{:?} for {} shift lists",
        out.stats,
        r.shift_sets.len()
    );
    r.k.clone()
}

#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn re100_from_zero_and_stable_closed_loop() {
    let Some(b) = load("nse-re100") else { return };
    assert!(
        unstable_ritz(&b, None).is_empty(),
        "Re 100 open loop should be stable"
    );
    let k = solve_to_1e10(&b, NewtonForm::Kleinman);
    assert!(unstable_ritz(&b, Some(&k)).is_empty());
}

#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn re300_from_feed0_and_stable_closed_loop() {
    let Some(b) = load("nse-re300") else { return };
    // the open loop is unstable, and the check sees it (the check is not vacuous)
    let open = unstable_ritz(&b, None);
    assert!(
        !open.is_empty(),
        "Re 300 open loop must show unstable Ritz values"
    );
    assert!(
        unstable_ritz(&b, b.k0.as_ref()).is_empty(),
        "Feed0 must stabilize"
    );
    let k = solve_to_1e10(&b, NewtonForm::Residual);
    assert!(unstable_ritz(&b, Some(&k)).is_empty());
}
