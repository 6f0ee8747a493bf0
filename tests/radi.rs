//! RADI against the dense reference (explicit null-space basis of G~^T,
//! Hamiltonian sign function) and against Newton-ADI, on small synthetic
//! bundles: index-2 coupled, index-2 plain, state space; control and filter.
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::closed_loop::ClosedLoop;
use flowlqr::dense;
use flowlqr::newton::Equation;
use flowlqr::operator::Operator;
use flowlqr::radi::{radi, RadiOptions, RadiResult};
use flowlqr::radi_shifts::RadiShiftRule;
use flowlqr::shifts::penzl;
use flowlqr::synthetic::Synthetic;
use flowlqr::system::{gain_blocks, input_matrix, output_matrix_t, with_operator, WithOperator};

struct Radi {
    equation: Equation,
    lambda: f64,
    bq: Mat<f64>,
    cq: Mat<f64>,
    rule: RadiShiftRule,
}

impl WithOperator for Radi {
    type Output = RadiResult;
    fn run<O: Operator>(self, op: &mut O, _setup: f64) -> flowlqr::Result<RadiResult> {
        let trans = self.equation.trans();
        let r0 = op.project(self.cq.as_ref())? * self.lambda.sqrt();
        let shifts = {
            let mut cl = ClosedLoop::new(op, trans, None, self.bq.clone());
            penzl(&mut cl, 30, 20, 12)?.0
        };
        let opts = RadiOptions {
            tol: 1e-13,
            max_steps: 4000,
            shifts: self.rule,
            prior: Vec::new(),
        };
        radi(op, trans, &self.bq, r0, None, &shifts, &opts, &mut |_| {})
    }
}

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
    let (m, a, gt) = dense::dense_system(b);
    let (bm, ct) = (input_matrix(b), output_matrix_t(b));
    let kref = match equation {
        Equation::Control => dense::reference_gain(&m, &a, &gt, &bm, &ct, lambda).unwrap(),
        Equation::Filter => {
            dense::reference_gain(&m, &a.transpose().to_owned(), &gt, &ct, &bm, lambda).unwrap()
        }
    };
    let (bq, cq) = gain_blocks(b, equation);
    let r = with_operator(
        b,
        1 << 30,
        Radi {
            equation,
            lambda,
            bq,
            cq,
            rule: rule.clone(),
        },
    )
    .unwrap();
    assert!(r.converged, "{}", r.why);
    let k = r.kt.transpose().to_owned();
    let e = (&k - &kref).norm_l2() / kref.norm_l2();
    let last = r.steps.last().unwrap();
    eprintln!(
        "RADI ({rule:?}): {} steps, {} shifts, rank {}, residual {:.1e}, dropped imaginary parts {:.1e}, rel. error of K {e:.2e}",
        last.step, r.distinct_shifts, last.rank, last.residual, r.dropped_imag
    );
    // the residual is monotone in exact arithmetic for RADI: no step may
    // raise it by more than rounding
    for w in r.steps.windows(2) {
        assert!(w[1].residual <= w[0].residual * (1.0 + 1e-8), "{:?}", w);
    }
    assert!(r.dropped_imag < 1e-8, "{}", r.dropped_imag);
    e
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
