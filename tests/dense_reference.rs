//! Newton-ADI against an independent dense reference (explicit null-space
//! basis of G~^T, Hamiltonian sign function) on small synthetic bundles.
mod common;
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::dense;
use flowlqr::newton::{Equation, NewtonForm, NewtonOptions, ShiftSource};
use flowlqr::synthetic::Synthetic;
use flowlqr::system::solve_bundle;

fn rel_err(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    (a - b).norm_l2() / b.norm_l2()
}

fn tight(equation: Equation, lambda: f64) -> NewtonOptions {
    NewtonOptions {
        equation,
        lambda,
        newton_tol: 1e-12,
        adi_tol: 1e-14,
        max_adi: 2000,
        max_newton: 40,
        ..Default::default()
    }
}

fn check(b: &Bundle, k0: Option<&Mat<f64>>, opts: &NewtonOptions) -> f64 {
    let (m, a, gt) = dense::dense_system(b);
    let (bm, ct) = (dense::dense_b(b), dense::dense_ct(b));
    let kref = match opts.equation {
        Equation::Control => dense::reference_gain(&m, &a, &gt, &bm, &ct, opts.lambda).unwrap(),
        Equation::Filter => {
            dense::reference_gain(&m, &a.transpose().to_owned(), &gt, &ct, &bm, opts.lambda)
                .unwrap()
        }
    };
    let out = solve_bundle(
        b,
        k0,
        opts,
        flowlqr::MemoryBudget::Bytes(1 << 30),
        &mut |_| {},
    )
    .unwrap();
    assert!(out.result.converged, "{}", out.result.why);
    let e = rel_err(&out.result.k, &kref);
    eprintln!(
        "steps {} rel err {e:.2e} residual {:.2e}",
        out.result.steps.len(),
        out.result.steps.last().unwrap().residual
    );
    e
}

#[test]
fn coupled_control_matches_dense_reference() {
    // n = nv + nc = 1254 unknowns, 823 on the manifold
    let b = Synthetic {
        nx: 24,
        ny: 18,
        ..Default::default()
    }
    .bundle();
    assert!(b.sizes().nc > 0);
    let e = check(&b, None, &tight(Equation::Control, 1.0));
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn navier_stokes_only_with_lambda_10_matches() {
    let b = Synthetic {
        nx: 12,
        ny: 8,
        concentration: false,
        velocity_output: true,
        wind: (2.0, 0.5),
        ..Default::default()
    }
    .bundle();
    assert_eq!(b.sizes().nc, 0);
    let e = check(&b, None, &tight(Equation::Control, 10.0));
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn unstable_flow_from_stabilizing_k0_matches() {
    let b = Synthetic {
        nx: 10,
        ny: 8,
        sigma: 6.0,
        velocity_output: true,
        ..Default::default()
    }
    .bundle();
    let (m, a, gt) = dense::dense_system(&b);
    let (bm, ct) = (dense::dense_b(&b), dense::dense_ct(&b));
    // the open loop is unstable: the projected pencil has eigenvalues in C+
    let th = dense::null_basis(&gt).unwrap();
    use faer::linalg::solvers::Solve;
    let f = (th.transpose() * &m * &th)
        .partial_piv_lu()
        .solve(th.transpose() * &a * &th);
    let maxre = f
        .eigenvalues()
        .unwrap()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        maxre > 0.1,
        "test problem must be unstable, max Re = {maxre}"
    );
    // without K0 and with --initial zero the solver refuses
    let err = common::solve::solve_one(
        &b,
        &flowlqr::system::SolveOptions {
            initial: flowlqr::system::Initial::Zero,
            lambdas: vec![10.0],
            ..common::solve::options(
                &tight(Equation::Control, 10.0),
                flowlqr::system::Method::Newton,
            )
        },
    )
    .err()
    .expect("must refuse");
    assert!(err.to_string().contains("unstable"), "{err}");
    // by default it starts from the Bernoulli feedback and reaches the same K
    let e = check(&b, None, &tight(Equation::Control, 10.0));
    assert!(e < 1e-8, "relative error {e:.2e} from the Bernoulli start");
    // a stabilizing K0: the LQR gain for another weight, computed densely
    let k0 = dense::reference_gain(&m, &a, &gt, &bm, &ct, 0.5).unwrap();
    let e = check(&b, Some(&k0), &tight(Equation::Control, 10.0));
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn filter_equation_matches_dense_dual() {
    let b = Synthetic {
        nx: 10,
        ny: 8,
        ..Default::default()
    }
    .bundle();
    let e = check(&b, None, &tight(Equation::Filter, 3.0));
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn state_space_bundle_without_g_matches() {
    let mut b = Synthetic {
        nx: 9,
        ny: 7,
        ..Default::default()
    }
    .bundle();
    b.g = None;
    let e = check(&b, None, &tight(Equation::Control, 2.0));
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn projection_shifts_converge_to_the_same_gain() {
    let b = Synthetic {
        nx: 10,
        ny: 8,
        wind: (3.0, 1.0),
        ..Default::default()
    }
    .bundle();
    let opts = NewtonOptions {
        shifts: ShiftSource::Projection,
        ..tight(Equation::Control, 1.0)
    };
    let e = check(&b, None, &opts);
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn complex_shifts_are_used_and_keep_k_real() {
    // strong convection makes the spectrum complex: Penzl picks conjugate pairs
    let b = Synthetic {
        nx: 12,
        ny: 8,
        wind: (6.0, 2.0),
        nu: 0.02,
        kappa: 0.02,
        ..Default::default()
    }
    .bundle();
    let opts = tight(Equation::Control, 1.0);
    let out = solve_bundle(
        &b,
        None,
        &opts,
        flowlqr::MemoryBudget::Bytes(1 << 30),
        &mut |_| {},
    )
    .unwrap();
    assert!(
        out.result.shifts.iter().any(|q| q.im != 0.0),
        "expected complex shifts: {:?}",
        out.result.shifts
    );
    assert!(out.stats.factorizations_complex > 0);
    let e = check(&b, None, &opts);
    assert!(e < 1e-8, "relative error {e:.2e}");
}

#[test]
fn newton_converges_quadratically_once_close() {
    let b = Synthetic {
        nx: 10,
        ny: 8,
        sigma: 3.0,
        ..Default::default()
    }
    .bundle();
    let (m, a, gt) = dense::dense_system(&b);
    let k0 = dense::reference_gain(&m, &a, &gt, &dense::dense_b(&b), &dense::dense_ct(&b), 1e-3)
        .unwrap();
    let out = solve_bundle(
        &b,
        Some(&k0),
        &tight(Equation::Control, 100.0),
        flowlqr::MemoryBudget::Bytes(1 << 30),
        &mut |_| {},
    )
    .unwrap();
    let rc: Vec<f64> = out.result.steps.iter().map(|s| s.rel_change).collect();
    eprintln!("relative changes {rc:?}");
    assert!(rc.len() >= 4, "{rc:?}");
    // some step with change < 1e-2 is followed by one below 10 * change^2 (quadratic)
    let quad = rc
        .windows(2)
        .any(|w| w[0] < 1e-2 && w[0] > 1e-10 && w[1] < 10.0 * w[0] * w[0]);
    assert!(quad, "no quadratic step in {rc:?}");
}

#[test]
fn output_that_vanishes_on_the_manifold_is_refused() {
    // the net flux through a whole column of faces is zero for every
    // discretely divergence-free field: such an output observes nothing
    let mut b = Synthetic {
        nx: 8,
        ny: 6,
        concentration: false,
        ..Default::default()
    }
    .bundle();
    let nv = b.sizes().nv;
    let ny = 6;
    let mut cz = Mat::<f64>::zeros(1, nv);
    for j in 0..ny {
        cz[(0, 3 * ny + j)] = 1.0;
    }
    b.cz = Some(cz);
    let err = solve_bundle(
        &b,
        None,
        &tight(Equation::Control, 1.0),
        flowlqr::MemoryBudget::Bytes(1 << 30),
        &mut |_| {},
    )
    .err()
    .expect("must refuse");
    assert!(
        err.to_string().contains("vanishes on the manifold"),
        "{err}"
    );
}

#[test]
fn residual_and_kleinman_forms_at_default_tolerances() {
    // the same Newton steps, different right-hand sides: at the default
    // tolerances (tol_ADI = 1e-7, inexact Newton) Kleinman's residual stops
    // near tol_ADI, the residual form (indefinite LDL^T right-hand sides)
    // goes on falling, and both gains agree with the dense reference
    let b = Synthetic {
        nx: 24,
        ny: 18,
        ..Default::default()
    }
    .bundle();
    let mut errs = Vec::new();
    for form in [NewtonForm::Residual, NewtonForm::Kleinman] {
        let opts = NewtonOptions {
            form,
            ..Default::default()
        };
        let e = check(&b, None, &opts);
        let out = solve_bundle(
            &b,
            None,
            &opts,
            flowlqr::MemoryBudget::Bytes(1 << 30),
            &mut |_| {},
        )
        .unwrap();
        let tols: Vec<f64> = out.result.steps.iter().map(|s| s.adi_tol).collect();
        eprintln!("{form:?}: ADI tolerances {tols:?}");
        errs.push((e, out.result.steps.last().unwrap().residual, tols));
    }
    let (e_res, r_res, tols_res) = &errs[0];
    let (e_kl, r_kl, _) = &errs[1];
    assert!(*e_res < 1e-9, "residual form: relative error {e_res:.2e}");
    // Kleinman's accuracy is bounded by tol_ADI = 1e-7, the residual form's is not
    assert!(*e_kl < 1e-6, "Kleinman form: relative error {e_kl:.2e}");
    assert!(
        *r_res < 1e-9 && *r_kl < 1e-6,
        "residuals {r_res:.2e}, {r_kl:.2e}"
    );
    // inexact Newton: the first steps are solved loosely, the last ones tighter
    assert!(tols_res[0] >= 1e-2, "{tols_res:?}");
    assert!(
        tols_res.iter().skip(1).any(|&t| t < tols_res[0]),
        "{tols_res:?}"
    );
}
