//! The linear simulation (Crank-Nicolson on the index-2 DAE) against the
//! exact solution of the projected system by a dense matrix exponential:
//! second order in dt for the open and the closed loop, energy and outputs;
//! and on the external Re 300 data (skipped with a notice when absent): the
//! open-loop growth rate equals the real part of the unstable pair, at a
//! step a first-order scheme gets visibly wrong, and the LQR feedback makes
//! the perturbation decay.
mod common;
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::dense::{self, dense_system, expm, null_basis, reference_gain};
use flowlqr::operator::Operator;
use flowlqr::simulation::{on_manifold, simulate, SimOptions, Trajectory};
use flowlqr::synthetic::Synthetic;
use flowlqr::system::{input_matrix, output_matrix_t, with_operator, WithOperator};

struct Run<'a> {
    b: &'a Bundle,
    k: Option<Mat<f64>>,
    x0: Mat<f64>,
    dts: Vec<f64>,
    t_end: f64,
}

impl WithOperator for Run<'_> {
    type Output = Vec<Trajectory>;
    fn run<O: Operator>(self, op: &mut O, _setup: f64) -> flowlqr::Result<Vec<Trajectory>> {
        let (b, r) = (self.b, self);
        let (bm, ct) = (input_matrix(b), output_matrix_t(b));
        let (x0, _) = on_manifold(op, &r.x0)?;
        r.dts
            .iter()
            .map(|&dt| {
                let opts = SimOptions {
                    t_end: r.t_end,
                    dt,
                    every: 1,
                };
                simulate(op, &bm, r.k.as_ref(), &ct, &x0, &opts, &mut |_| {})
            })
            .collect()
    }
}

/// The exact state at `t` of `M x' = A_K x` on `ker G~^T` from `x0`:
/// `x = Θ ξ`, `ξ' = (Θ^T M Θ)^-1 Θ^T A_K Θ ξ`.
fn exact(b: &Bundle, k: Option<&Mat<f64>>, x0: &Mat<f64>, t: f64) -> Mat<f64> {
    let (m, a, gt) = dense_system(b);
    let ak = match k {
        Some(k) => &a - dense::dense_b(b) * k,
        None => a,
    };
    let th = null_basis(&gt).unwrap();
    let mp = th.transpose() * &m * &th;
    let lu = mp.partial_piv_lu();
    let f = faer::linalg::solvers::Solve::solve(&lu, th.transpose() * &ak * &th);
    // x0 on the manifold: M-orthogonal projection, as the simulation does
    let xi0 = faer::linalg::solvers::Solve::solve(&lu, th.transpose() * &m * x0);
    let xi = expm(&(&f * faer::Scale(t))) * xi0;
    &th * xi
}

/// A smooth initial state: the exact flow of a random state over a short
/// time, so that the stiff modes (which Crank-Nicolson does not damp, and
/// whose error would hide the order) carry no weight.
fn smooth_x0(b: &Bundle) -> Mat<f64> {
    let n = b.sizes().n();
    let r = flowlqr::shifts::start_vector(n, 77);
    exact(b, None, &r, 0.3)
}

/// Relative errors of the energy and the outputs at `t = 1` for the steps
/// `0.1 / 2^k`, and the exact outputs.
fn errors(b: &Bundle, k: Option<Mat<f64>>) -> (Vec<(f64, f64)>, Mat<f64>) {
    let x0 = smooth_x0(b);
    let t_end = 1.0;
    let dts = vec![0.1, 0.05, 0.025, 0.0125];
    let runs = with_operator(
        b,
        flowlqr::MemoryBudget::Bytes(1 << 30),
        Run {
            b,
            k: k.clone(),
            x0: x0.clone(),
            dts: dts.clone(),
            t_end,
        },
    )
    .unwrap();
    // the reference from the same M-normalized start
    let (m, _, _) = dense_system(b);
    let x0n = {
        let e = (x0.transpose() * &m * &x0)[(0, 0)];
        &x0 * faer::Scale(1.0 / e.sqrt())
    };
    let xt = exact(b, k.as_ref(), &x0n, t_end);
    let e_ref = (xt.transpose() * &m * &xt)[(0, 0)];
    let y_ref = dense::dense_ct(b).transpose() * &xt;
    let errs = runs
        .iter()
        .map(|tr| {
            let e = *tr.energy.last().unwrap();
            let y = tr.y.last().unwrap();
            let ey = (0..y.len())
                .map(|i| (y[i] - y_ref[(i, 0)]).powi(2))
                .sum::<f64>()
                .sqrt()
                / y_ref.norm_l2();
            ((e - e_ref).abs() / e_ref, ey)
        })
        .collect();
    (errs, y_ref)
}

fn assert_second_order(errs: &[(f64, f64)], what: &str) {
    eprintln!("{what}: relative errors (energy, outputs) at dt = 0.1/2^k: {errs:?}");
    for w in errs.windows(2) {
        for (coarse, fine, name) in [(w[0].0, w[1].0, "energy"), (w[0].1, w[1].1, "outputs")] {
            let rate = (coarse / fine).log2();
            assert!(
                (1.8..2.3).contains(&rate),
                "{what}, {name}: observed order {rate:.2} ({coarse:.2e} -> {fine:.2e}), not 2"
            );
        }
    }
    assert!(
        errs.last().unwrap().0 < 1e-3 && errs.last().unwrap().1 < 1e-3,
        "{what}: {errs:?}"
    );
}

#[test]
fn crank_nicolson_is_second_order_against_the_matrix_exponential() {
    // coupled index 2 with an unstable reaction: the energy grows
    let b = Synthetic {
        nx: 8,
        ny: 6,
        sigma: 0.4,
        velocity_output: true,
        ..Default::default()
    }
    .bundle();
    let (errs, y_open) = errors(&b, None);
    assert_second_order(&errs, "open loop");
    // the closed loop with the dense LQR gain of a large output weight, so
    // that the feedback term visibly changes the trajectory
    let (m, a, gt) = dense_system(&b);
    let k = reference_gain(&m, &a, &gt, &dense::dense_b(&b), &dense::dense_ct(&b), 1e4).unwrap();
    let (errs, y_closed) = errors(&b, Some(k));
    assert_second_order(&errs, "closed loop");
    let acts = (&y_closed - &y_open).norm_l2() / y_open.norm_l2();
    eprintln!("exact outputs at t = 1: closed loop differs from open loop by {acts:.2}");
    assert!(acts > 0.05, "the feedback hardly acts: {acts}");
}

#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn re300_open_loop_grows_at_the_unstable_rate_and_the_feedback_damps_it() {
    let Some(b) =
        common::external::load("nse-re300", "tests/simulation.rs (the Re 300 simulation)")
    else {
        return;
    };
    // the LQR gain (the default run: from no K0)
    let opts = flowlqr::newton::NewtonOptions {
        residual_tol: Some(1e-10),
        ..Default::default()
    };
    let k = common::solve::solve_one(
        &b,
        &common::solve::options(&opts, flowlqr::system::Method::Newton),
    )
    .unwrap()
    .result
    .k;
    struct Growth<'a>(&'a Bundle, Mat<f64>);
    impl WithOperator for Growth<'_> {
        type Output = (faer::c64, f64, f64, f64);
        fn run<O: Operator>(self, op: &mut O, _s: f64) -> flowlqr::Result<Self::Output> {
            let Growth(b, k) = self;
            let (x0, lambda) = flowlqr::simulation::rightmost_state(op)?;
            let (bm, ct) = (input_matrix(b), output_matrix_t(b));
            let opts = SimOptions {
                t_end: 20.0,
                dt: 0.04,
                every: 10,
            };
            let open = simulate(op, &bm, None, &ct, &x0, &opts, &mut |_| {})?;
            let closed = simulate(op, &bm, Some(&k), &ct, &x0, &opts, &mut |_| {})?;
            let fall = closed.energy.last().unwrap() / closed.energy[0];
            Ok((lambda, open.growth_rate, closed.growth_rate, fall))
        }
    }
    let (lambda, open, closed, fall) =
        with_operator(&b, flowlqr::MemoryBudget::Bytes(1 << 30), Growth(&b, k)).unwrap();
    // the data's README: one unstable pair 0.145 ± 4.39i
    assert!(
        (lambda.re - 0.145).abs() < 1e-3 && (lambda.im.abs() - 4.39).abs() < 1e-2,
        "{lambda}"
    );
    let rel = (open - lambda.re).abs() / lambda.re;
    eprintln!("Re 300: rightmost {lambda}, open-loop growth rate {open:.5} ({:.2} % off), closed loop {closed:.4}, energy falls by {fall:.1e}", 100.0 * rel);
    assert!(
        rel < 0.02,
        "open-loop growth rate {open} vs Re λ = {}",
        lambda.re
    );
    assert!(
        (open - 0.145).abs() / 0.145 < 0.02,
        "{open} vs the README's 0.145"
    );
    // at this step implicit Euler would be visibly wrong: its growth factor
    // per step for λ is 1 / |1 - h λ|, a rate of the wrong sign here
    let h = 0.04;
    let euler = -(faer::c64::new(1.0, 0.0) - lambda * faer::c64::new(h, 0.0))
        .norm()
        .ln()
        / h;
    assert!(
        (euler - lambda.re).abs() / lambda.re > 0.5,
        "implicit Euler rate {euler}"
    );
    // the feedback damps the perturbation
    assert!(closed < -0.05, "closed-loop growth rate {closed}");
    assert!(fall < 1e-3, "closed-loop energy falls only by {fall:.1e}");
}
