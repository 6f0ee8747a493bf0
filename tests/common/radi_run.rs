//! RADI on a bundle's operator against the dense reference: shared by the
//! RADI tests and the memory-budget test.
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::closed_loop::ClosedLoop;
use flowlqr::dense;
use flowlqr::newton::Equation;
use flowlqr::operator::{OpStats, Operator};
use flowlqr::radi::{radi, RadiOptions, RadiResult};
use flowlqr::radi_shifts::RadiShiftRule;
use flowlqr::shifts::penzl;
use flowlqr::system::{gain_blocks, with_operator, WithOperator};
use flowlqr::MemoryBudget;

struct Radi {
    equation: Equation,
    lambda: f64,
    bq: Mat<f64>,
    cq: Mat<f64>,
    rule: RadiShiftRule,
}

impl WithOperator for Radi {
    type Output = (RadiResult, OpStats);
    fn run<O: Operator>(self, op: &mut O, _setup: f64) -> flowlqr::Result<(RadiResult, OpStats)> {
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
            avoid: Vec::new(),
        };
        let r = radi(op, trans, &self.bq, r0, None, &shifts, &opts, &mut |_| {})?;
        Ok((r, op.stats()))
    }
}

/// The relative error of K and the operator's counters, within `budget`.
pub fn check_budget(
    b: &Bundle,
    equation: Equation,
    lambda: f64,
    rule: RadiShiftRule,
    budget: MemoryBudget,
) -> (f64, RadiResult, OpStats) {
    let (m, a, gt) = dense::dense_system(b);
    let (bm, ct) = (dense::dense_b(b), dense::dense_ct(b));
    let kref = match equation {
        Equation::Control => dense::reference_gain(&m, &a, &gt, &bm, &ct, lambda).unwrap(),
        Equation::Filter => {
            dense::reference_gain(&m, &a.transpose().to_owned(), &gt, &ct, &bm, lambda).unwrap()
        }
    };
    let (bq, cq) = gain_blocks(b, equation);
    let (r, stats) = with_operator(
        b,
        budget,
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
    (e, r, stats)
}
