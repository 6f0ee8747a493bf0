//! The typed report of a solve (`flowlqr::solve_report`): what a library
//! caller gets is what `solve` writes as report.json, with the documented
//! keys and values that follow from the outcome.
mod common;
use flowlqr::newton::NewtonOptions;
use flowlqr::solve_report::{ReportContext, SolveReport};
use flowlqr::synthetic::Synthetic;
use flowlqr::system::{Method, StartOptions};
use flowlqr::MemoryBudget;

#[test]
fn a_library_solve_gets_the_report_solve_writes() {
    let b = Synthetic::default().bundle();
    let opts = NewtonOptions::default();
    for method in [Method::Radi, Method::Newton] {
        let start = StartOptions {
            method,
            ..Default::default()
        };
        let budget = MemoryBudget::Bytes(1 << 30);
        let out =
            common::solve::solve_one(&b, &common::solve::options(&opts, start.method)).unwrap();
        let rep = SolveReport::new(
            &b,
            &out,
            &opts,
            &start,
            1.0,
            budget,
            &ReportContext::default(),
        );
        assert!(rep.status.converged, "{}", rep.status.why);
        assert_eq!(rep.method, method);
        match method {
            Method::Radi => {
                let last = out.result.radi.last().unwrap();
                assert_eq!(rep.iterations, last.step);
                assert_eq!(rep.solution_rank, Some(last.rank));
                assert_eq!(rep.options.residual_tol, Some(1e-10));
                assert!(
                    rep.status.why.contains("below residual_tol 1e-10"),
                    "{}",
                    rep.status.why
                );
                assert!(rep.final_residual.unwrap() <= 1e-10);
                assert_eq!(rep.newton_steps, 0);
            }
            Method::Newton => {
                assert_eq!(rep.iterations, out.result.steps.len());
                assert_eq!(rep.solution_rank, None);
                assert_eq!(rep.options.residual_tol, None);
                assert!(
                    rep.status.why.contains("below newton_tol"),
                    "{}",
                    rep.status.why
                );
                assert_eq!(
                    rep.adi_steps_total,
                    out.result.steps.iter().map(|s| s.adi_steps).sum::<usize>()
                );
            }
        }
        assert_eq!(rep.closed_loop_stable, Some(true));
        assert_eq!(rep.closed_loop_verdict, "stable");
        assert_eq!(rep.sizes.n, b.sizes().n());
        assert_eq!(rep.sizes.manifold_dim, b.sizes().n() - b.sizes().np);
        // the documented keys of report.json (docs/solve.md), all present
        let v: serde_json::Value = serde_json::from_str(&rep.to_json()).unwrap();
        for key in [
            "method",
            "initial_feedback",
            "status",
            "iterations",
            "solution_rank",
            "final_residual",
            "radi_steps",
            "steps",
            "closed_loop_stable",
            "closed_loop_verdict",
            "spectra",
            "options",
            "seconds",
            "memory",
            "files",
            "newton_steps",
            "adi_steps_total",
        ] {
            assert!(v.get(key).is_some(), "report.json lacks {key}");
        }
        assert_eq!(
            v["method"],
            if method == Method::Radi {
                "radi"
            } else {
                "newton"
            }
        );
        assert_eq!(v["options"]["initial"], "bernoulli");
    }
}

/// summary.json as a type: one row per λ, in order, with the method's steps.
#[test]
fn the_summary_has_a_row_per_lambda() {
    use flowlqr::solve_report::SolveSummary;
    let b = Synthetic::default().bundle();
    let opts = NewtonOptions::default();
    let start = StartOptions {
        method: Method::Radi,
        ..Default::default()
    };
    let lambdas = [1.0, 100.0];
    let outs = flowlqr::system::solve(
        &b,
        &flowlqr::system::SolveOptions {
            lambdas: lambdas.to_vec(),
            ..common::solve::options(&opts, start.method)
        },
        &mut |_| {},
    )
    .unwrap();
    let sum = SolveSummary::new(
        &lambdas,
        &outs,
        &|l| format!("lambda_{l}"),
        &ReportContext::default(),
    );
    assert_eq!(sum.lambdas.len(), 2);
    assert!(sum.all_converged);
    for ((row, l), o) in sum.lambdas.iter().zip(lambdas).zip(&outs) {
        assert_eq!(row.lambda, l);
        assert_eq!(row.dir, format!("lambda_{l}"));
        assert_eq!(row.iterations, o.result.radi.last().unwrap().step);
        assert_eq!(row.closed_loop_verdict, "stable");
    }
    let v: serde_json::Value = serde_json::from_str(&sum.to_json()).unwrap();
    assert_eq!(v["lambdas"][1]["method"], "radi");
}
