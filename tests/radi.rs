//! RADI against the dense reference (explicit null-space basis of G~^T,
//! Hamiltonian sign function) and against Newton-ADI, on small synthetic
//! bundles: index-2 coupled, index-2 plain, state space; control and filter.
mod common;

use common::radi_run::check_budget;
use flowlqr::bundle::Bundle;
use flowlqr::newton::Equation;
use flowlqr::radi_shifts::RadiShiftRule;
use flowlqr::synthetic::Synthetic;
use flowlqr::MemoryBudget;

/// The relative error of K against the dense reference, the largest over
/// Penzl's shifts cycled, residual Hamiltonian shifts with the default
/// reuse of factorized shifts and without reuse.
fn check(b: &Bundle, equation: Equation, lambda: f64) -> f64 {
    [
        RadiShiftRule::Cycle,
        RadiShiftRule::default(),
        RadiShiftRule::Hamiltonian {
            history: 0,
            reuse: 0.0,
        },
    ]
    .into_iter()
    .map(|rule| check_rule(b, equation, lambda, rule))
    .fold(0.0, f64::max)
}

fn check_rule(b: &Bundle, equation: Equation, lambda: f64, rule: RadiShiftRule) -> f64 {
    check_budget(b, equation, lambda, rule, MemoryBudget::Bytes(1 << 30)).0
}

#[test]
fn coupled_control_matches_dense_reference() {
    let b = Synthetic {
        nx: 16,
        ny: 12,
        ..Default::default()
    }
    .bundle();
    assert!(b.sizes().nc > 0);
    let e = check(&b, Equation::Control, 1.0);
    assert!(e < 1e-8, "relative error {e:.2e}");
    let e = check(&b, Equation::Control, 100.0);
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn filter_equation_matches_dense_dual() {
    let b = Synthetic {
        nx: 12,
        ny: 9,
        ..Default::default()
    }
    .bundle();
    let e = check(&b, Equation::Filter, 1.0);
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn plain_navier_stokes_and_state_space_match() {
    let plain = Synthetic {
        nx: 12,
        ny: 9,
        concentration: false,
        velocity_output: true,
        ..Default::default()
    }
    .bundle();
    let e = check(&plain, Equation::Control, 1.0);
    assert!(e < 1e-8, "relative error {e:.2e}");
    let mut ss = Synthetic {
        nx: 9,
        ny: 7,
        ..Default::default()
    }
    .bundle();
    ss.g = None;
    let e = check(&ss, Equation::Control, 2.0);
    assert!(e < 1e-8, "relative error {e:.2e}");
}
