//! Spectra of the closed-loop pencil against a dense generalized eigensolver
//! of the projected pencil (explicit null-space basis of G~^T), and the
//! Bernoulli start on unstable bundles against the dense Riccati reference.
mod common;
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use flowlqr::bundle::Bundle;
use flowlqr::dense;
use flowlqr::newton::{Equation, NewtonOptions};
use flowlqr::spectrum::SpectrumOptions;
use flowlqr::synthetic::Synthetic;
use flowlqr::system::{bundle_spectrum, Initial};

/// Eigenvalues of the projected pencil (Θ^T (A - B K) Θ, Θ^T M Θ).
fn dense_eigs(b: &Bundle, k: Option<&Mat<f64>>) -> Vec<c64> {
    let (m, mut a, gt) = dense::dense_system(b);
    if let Some(k) = k {
        a -= dense::dense_b(b) * k;
    }
    let mut v = dense::manifold_eigenvalues(&m, &a, &gt).unwrap();
    v.sort_by(|x, y| y.re.total_cmp(&x.re));
    v
}

/// [`compare_lanes`] on one thread and on two (runs ahead beside the
/// runs, shared factorizations): both right, the same rightmost eigenvalue.
fn compare(b: &Bundle, k: Option<&Mat<f64>>) -> (usize, c64) {
    let (_, one) = compare_lanes(b, k, 1);
    let (covered, two) = compare_lanes(b, k, 2);
    assert!(
        (one - two).norm() <= 1e-9 * one.norm().max(1.0),
        "{one} vs {two}"
    );
    (covered, two)
}

/// Every eigenvalue found is a dense eigenvalue (to 1e-8 relative), and every
/// dense eigenvalue of the upper half plane inside a certified disc is found.
fn compare_lanes(b: &Bundle, k: Option<&Mat<f64>>, lanes: usize) -> (usize, c64) {
    let reference = dense_eigs(b, k);
    let opts = SpectrumOptions {
        tol: 1e-10,
        lanes,
        ..Default::default()
    };
    let (sp, _) = bundle_spectrum(
        b,
        k,
        Equation::Control,
        &opts,
        flowlqr::MemoryBudget::Bytes(1 << 30),
    )
    .unwrap();
    assert!(!sp.eigenvalues.is_empty());
    // the rightmost ones to 1e-8, every one found to 1e-6
    // (a multiple eigenvalue is computed densely only to ~sqrt(eps): compare
    // with the mean of the dense cluster around it)
    let dist = |l: c64| {
        let near: Vec<c64> = reference
            .iter()
            .copied()
            .filter(|r| (r - l).norm() <= 1e-6 * l.norm().max(1.0))
            .collect();
        if near.is_empty() {
            return f64::INFINITY;
        }
        let mean =
            near.iter().fold(c64::new(0.0, 0.0), |a, b| a + b) / c64::new(near.len() as f64, 0.0);
        (mean - l).norm()
    };
    for (i, e) in sp.eigenvalues.iter().enumerate() {
        let l = e.value();
        let d = dist(l);
        let tol = if i < 6 { 1e-8 } else { 1e-6 };
        assert!(
            d <= tol * l.norm().max(1.0),
            "{l} (#{i}) is {d:.1e} from the dense spectrum"
        );
    }
    let covered = certified_dense_found(&sp, &reference);
    // the rightmost eigenvalue is found
    let top = reference[0];
    let got = sp.rightmost().unwrap().value();
    assert!(
        (got - c64::new(top.re, top.im.abs())).norm() <= 1e-8 * top.norm().max(1.0),
        "rightmost {got} vs dense {top}"
    );
    eprintln!(
        "{lanes} lane(s): {} eigenvalues found, {covered} dense ones certified, rightmost {got}; runs {:?}",
        sp.eigenvalues.len(),
        sp.shifts
    );
    (covered, got)
}

/// Every dense eigenvalue of the upper half plane inside a certified disc of
/// `sp` was found (to 1e-6 relative); returns how many discs held.
fn certified_dense_found(sp: &flowlqr::spectrum::Spectrum, reference: &[c64]) -> usize {
    let mut covered = 0;
    for r in reference.iter().filter(|r| r.im >= 0.0) {
        let inside = sp
            .shifts
            .iter()
            .any(|s| (r - c64::new(s.shift[0], s.shift[1])).norm() < 0.999 * s.radius);
        if inside {
            covered += 1;
            let d = sp
                .eigenvalues
                .iter()
                .map(|e| (e.value() - r).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                d <= 1e-6 * r.norm().max(1.0),
                "dense eigenvalue {r} in a certified disc was missed"
            );
        }
    }
    covered
}

#[test]
fn coupled_open_and_closed_loop_match_dense() {
    let b = Synthetic {
        nx: 12,
        ny: 8,
        kappa: 0.2,
        nu: 0.1,
        ..Default::default()
    }
    .bundle();
    assert!(b.sizes().nc > 0);
    let (covered, _) = compare(&b, None);
    assert!(covered >= 4, "{covered}");
    // a closed loop: the LQR gain, computed densely
    let (m, a, gt) = dense::dense_system(&b);
    let k =
        dense::reference_gain(&m, &a, &gt, &dense::dense_b(&b), &dense::dense_ct(&b), 1.0).unwrap();
    compare(&b, Some(&k));
}

/// A plain Navier-Stokes bundle (no concentration) with an unstable open
/// loop.
fn unstable_navier_stokes() -> Bundle {
    Synthetic {
        nx: 12,
        ny: 8,
        sigma: 8.0,
        concentration: false,
        velocity_output: true,
        ..Default::default()
    }
    .bundle()
}

#[test]
fn plain_navier_stokes_unstable_matches_dense() {
    let b = unstable_navier_stokes();
    let (_, top) = compare(&b, None);
    assert!(top.re > 0.0);
}

/// Runs whose empty disc settled before 20 vectors stop there: their discs
/// hold no dense eigenvalue, and reach most of the way to the nearest one
/// (a radius shrunk to nothing would still be "valid" but cover nothing).
/// A pencil of known spectrum with a branch of eigenvalues along the axis
/// (as 3-D wakes have), fast real ones and a transport cluster.
fn axis_branch() -> Bundle {
    flowlqr::spectral::Spectral {
        flow: (0..30)
            .map(|k| (-0.2 - 0.02 * k as f64, 0.3 + 0.3 * k as f64))
            .chain((0..24).map(|k| (-1e4 * (1.0 + k as f64), 0.0)))
            .collect(),
        transport: (0..12)
            .map(|k| (-0.05 - 0.02 * k as f64, 0.05 + 0.1 * k as f64))
            .collect(),
        np: 8,
        m: 2,
        p: 2,
        seed: 7,
    }
    .bundle()
}

#[test]
fn empty_discs_stopped_early_hold_no_eigenvalue() {
    // an unstable Navier-Stokes bundle, and a pencil of known spectrum
    // with a branch of eigenvalues along the axis (as 3-D wakes have)
    let spectral = axis_branch();
    let mut stopped = 0;
    for b in [unstable_navier_stokes(), spectral] {
        let reference = dense_eigs(&b, None);
        let opts = SpectrumOptions {
            lanes: 1,
            ..Default::default()
        };
        let (sp, _) = bundle_spectrum(
            &b,
            None,
            Equation::Control,
            &opts,
            flowlqr::MemoryBudget::Bytes(1 << 30),
        )
        .unwrap();
        for r in sp
            .shifts
            .iter()
            .filter(|r| r.krylov < 20 && r.accepted == 0)
        {
            let c = c64::new(r.shift[0], r.shift[1]);
            let nearest = reference
                .iter()
                .map(|l| (l - c).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                r.radius < nearest && r.radius > 0.8 * nearest,
                "run {:?}: radius {} against the nearest dense eigenvalue at {nearest}",
                r.shift,
                r.radius
            );
            stopped += 1;
        }
    }
    assert!(stopped >= 3, "{stopped} runs stopped early");
}

/// The synthetic unstable coupled bundle of the Bernoulli tests: several
/// unstable eigenvalues, real ones and complex pairs.
fn unstable_coupled() -> Bundle {
    Synthetic {
        nx: 10,
        ny: 8,
        sigma: 4.5,
        wind: (0.3, 0.1),
        velocity_output: true,
        ..Default::default()
    }
    .bundle()
}

#[test]
fn bernoulli_start_reaches_the_dense_gain() {
    let b = unstable_coupled();
    let unstable: Vec<c64> = dense_eigs(&b, None)
        .into_iter()
        .filter(|l| l.re > 0.0)
        .collect();
    eprintln!("unstable: {unstable:?}");
    assert!(
        unstable.iter().any(|l| l.im.abs() > 1e-8),
        "test bundle must have a complex unstable pair"
    );
    assert!(
        unstable.iter().any(|l| l.im == 0.0),
        "test bundle must have a real unstable eigenvalue"
    );
    let (m, a, gt) = dense::dense_system(&b);
    let kref =
        dense::reference_gain(&m, &a, &gt, &dense::dense_b(&b), &dense::dense_ct(&b), 1.0).unwrap();
    let opts = NewtonOptions {
        newton_tol: 1e-12,
        adi_tol: 1e-14,
        max_adi: 2000,
        max_newton: 40,
        ..Default::default()
    };
    let out = common::solve::solve_one(
        &b,
        &common::solve::options(&opts, flowlqr::system::Method::Newton),
    )
    .unwrap();
    assert_eq!(out.initial.source, "bernoulli");
    // every unstable eigenvalue was mirrored
    assert_eq!(
        out.initial.moved.len(),
        unstable.iter().filter(|l| l.im >= 0.0).count()
    );
    for mv in &out.initial.moved {
        assert!(
            (mv.to[0] + mv.from[0]).abs() < 1e-8 * mv.from[0].abs().max(1.0),
            "{mv:?}"
        );
        assert!(
            (mv.to[1] - mv.from[1]).abs() < 1e-8 * mv.from[1].abs().max(1.0),
            "{mv:?}"
        );
    }
    // the closed loop with K0: unstable eigenvalues mirrored, the stable ones kept
    let k0_eigs = out.spectra.initial.as_ref().unwrap();
    assert!(k0_eigs.certified_stable(), "{:?}", k0_eigs.gaps);
    assert!(out.result.converged, "{}", out.result.why);
    let e = (&out.result.k - &kref).norm_l2() / kref.norm_l2();
    eprintln!(
        "Bernoulli start: {} Newton steps, K error {e:.2e}",
        out.result.steps.len()
    );
    assert!(e < 1e-8, "relative error {e:.2e}");
    assert_eq!(out.spectra.closed_loop_stable, Some(true));
}

#[test]
fn bernoulli_mirrors_only_the_unstable_eigenvalues() {
    let b = unstable_coupled();
    let opts = NewtonOptions {
        max_newton: 1,
        ..Default::default()
    };
    let out = common::solve::solve_one(
        &b,
        &common::solve::options(&opts, flowlqr::system::Method::Newton),
    )
    .unwrap();
    // K0 itself, from the report's closed-loop spectrum: compare densely
    let open = dense_eigs(&b, None);
    let sp = out.spectra.initial.as_ref().unwrap();
    for e in &sp.eigenvalues {
        let l = e.value();
        // either an open-loop stable eigenvalue, or the mirror of an unstable one
        let stay = open
            .iter()
            .filter(|r| r.re < 0.0)
            .map(|r| (r - l).norm())
            .fold(f64::INFINITY, f64::min);
        let mirror = open
            .iter()
            .filter(|r| r.re > 0.0)
            .map(|r| (c64::new(-r.re, r.im) - l).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            stay.min(mirror) < 1e-7 * l.norm().max(1.0),
            "{l}: {stay:.1e} / {mirror:.1e}"
        );
    }
}

#[test]
fn initial_zero_refuses_an_unstable_open_loop_naming_the_eigenvalues() {
    let b = unstable_coupled();
    let err = common::solve::solve_one(
        &b,
        &flowlqr::system::SolveOptions {
            initial: Initial::Zero,
            ..common::solve::options(&NewtonOptions::default(), flowlqr::system::Method::Newton)
        },
    )
    .err()
    .expect("must refuse");
    let msg = err.to_string();
    assert!(msg.contains("unstable") && msg.contains("e0"), "{msg}");
    assert_eq!(err.exit_code(), 2);
}

#[test]
fn filter_equation_from_bernoulli_matches_dense_dual() {
    let b = unstable_coupled();
    let (m, a, gt) = dense::dense_system(&b);
    let lref = dense::reference_gain(
        &m,
        &a.transpose().to_owned(),
        &gt,
        &dense::dense_ct(&b),
        &dense::dense_b(&b),
        1.0,
    )
    .unwrap();
    let opts = NewtonOptions {
        equation: Equation::Filter,
        newton_tol: 1e-12,
        adi_tol: 1e-14,
        max_adi: 2000,
        max_newton: 40,
        ..Default::default()
    };
    let out = common::solve::solve_one(
        &b,
        &common::solve::options(&opts, flowlqr::system::Method::Newton),
    )
    .unwrap();
    assert_eq!(out.initial.source, "bernoulli");
    assert!(out.result.converged, "{}", out.result.why);
    let e = (&out.result.k - &lref).norm_l2() / lref.norm_l2();
    assert!(e < 1e-8, "relative error {e:.2e}");
    assert_eq!(out.spectra.closed_loop_stable, Some(true));
}

/// The search region reaches far right of the imaginary axis (Re up to
/// `re_max`), the discs along the axis only a little way into it: a
/// verdict `stable` needs the whole region covered, which takes shifts off
/// the axis. Without them (`max_off_axis: 0`) the verdict is `uncertified`
/// with the uncovered part named, never `stable`; with them (the default)
/// `stable` on a stable pencil and the far unstable pair found on an
/// unstable one, as the dense eigensolver has it.
#[test]
fn the_region_right_of_the_axis_is_covered_before_a_verdict() {
    let pencil = |far: (f64, f64)| {
        let mut flow = vec![far];
        for k in 0..30 {
            let k = k as f64;
            flow.push((-0.2 - 0.02 * k, 0.3 + 0.3 * k));
        }
        for k in 0..24 {
            flow.push((-1e4 * (1.0 + k as f64), 0.0));
        }
        let transport = (0..12)
            .map(|k| (-0.05 - 0.02 * k as f64, 0.05 + 0.1 * k as f64))
            .collect();
        flowlqr::spectral::Spectral {
            flow,
            transport,
            np: 8,
            m: 2,
            p: 2,
            seed: 7,
        }
        .bundle()
    };
    // the walk on the axis itself (`offset: 0`, the placement before
    // 2026-12-22): its discs reach little into the right half plane
    let run_lanes = |b: &Bundle, max_off_axis: usize, offset: f64, lanes: usize| {
        let opts = SpectrumOptions {
            max_off_axis,
            offset,
            lanes,
            ..Default::default()
        };
        bundle_spectrum(
            b,
            None,
            Equation::Control,
            &opts,
            flowlqr::MemoryBudget::Bytes(1 << 30),
        )
        .unwrap()
        .0
    };
    let run_at =
        |b: &Bundle, max_off_axis: usize, offset: f64| run_lanes(b, max_off_axis, offset, 1);
    let run = |b: &Bundle, max_off_axis: usize| run_at(b, max_off_axis, 0.0);
    // stable: the far pair at -15 ± 2i
    let b = pencil((-15.0, 2.0));
    assert!(dense_eigs(&b, None)[0].re < 0.0);
    let blind = run(&b, 0);
    assert!(
        blind.gaps.is_empty(),
        "the axis is covered: {:?}",
        blind.gaps
    );
    assert!(
        blind.region.re_max > 2.0 * blind.depth,
        "the region reaches beyond the axis discs: {:?}, depth {}",
        blind.region,
        blind.depth
    );
    assert_eq!(blind.verdict, None, "not stable on the axis alone");
    assert!(!blind.uncovered.is_empty());
    assert!(
        blind.describe_gaps().contains("right of the axis"),
        "{}",
        blind.describe_gaps()
    );
    let seen = run(&b, 8);
    assert!(seen.uncovered.is_empty(), "{:?}", seen.uncovered);
    assert_eq!(seen.verdict, Some(true));
    assert!(
        seen.shifts.iter().any(|r| r.shift[0] > 0.0),
        "a shift off the axis"
    );
    // unstable: the far pair at 15 ± 2i is found
    let b = pencil((15.0, 2.0));
    let far = dense_eigs(&b, None)[0];
    assert!(
        (far.re - 15.0).abs() < 1e-6 && (far.im.abs() - 2.0).abs() < 1e-6,
        "{far}"
    );
    let seen = run(&b, 8);
    assert_eq!(seen.verdict, Some(false));
    let top = seen.rightmost().unwrap().value();
    assert!((top - c64::new(15.0, 2.0)).norm() < 1e-6, "{top}");
    // the default walk, right of the axis, on both pencils, on one lane and
    // on two (whose second lane runs ahead on the axis, in a second gap, or
    // off the axis): the same verdicts, the far pair found
    for (far, verdict, lanes) in [
        ((-15.0, 2.0), Some(true), 1),
        ((15.0, 2.0), Some(false), 1),
        ((-15.0, 2.0), Some(true), 2),
        ((15.0, 2.0), Some(false), 2),
    ] {
        let b = pencil(far);
        let seen = run_lanes(&b, 8, flowlqr::spectrum::OFFSET, lanes);
        assert!(
            seen.uncovered.is_empty() && seen.gaps.is_empty(),
            "{}",
            seen.describe_gaps()
        );
        assert_eq!(seen.verdict, verdict, "far pair {far:?}, {lanes} lane(s)");
        if verdict == Some(false) {
            let top = seen.rightmost().unwrap().value();
            assert!((top - c64::new(15.0, 2.0)).norm() < 1e-6, "{top}");
        }
    }
}

/// The synthetic bundle with a slow cluster and an unstable pair, and its
/// saddle-point operator.
fn slow_cluster_operator() -> (Bundle, flowlqr::saddle::SaddlePointOperator) {
    let b = flowlqr::spectral::Spectral::slow_cluster_with_unstable_pair().bundle();
    let op = flowlqr::saddle::SaddlePointOperator::from_bundle(
        &b,
        flowlqr::MemoryBudget::Bytes(1 << 28),
    )
    .unwrap();
    (b, op)
}

/// The Riccati margin's `ρ = max x^H R x / x^H M x` on the manifold, from
/// the low-rank residual and one constrained mass solve
/// ([`flowlqr::region::residual_mass_top`]), against the dense generalized
/// eigenvalue of `(Θ^T R_+ Θ, Θ^T M Θ)` (`R_+` the positive part of `R`,
/// from a dense eigendecomposition); it bounds the top of `(Θ^T R Θ,
/// Θ^T M Θ)` and stays below the norm bound `||R_+||_2 / λ_min(Θ^T M Θ)` it
/// replaces. The residual has weights of both signs: taking `|s|` for
/// `s_+` or dropping the mass solve would miss the dense value.
#[test]
fn riccati_margin_is_the_pencil_top_of_the_residual_on_the_manifold() {
    use flowlqr::lowrank::SymLowRank;
    use flowlqr::operator::Operator;
    let (b, op) = slow_cluster_operator();
    let n = op.n();
    let f = Mat::from_fn(n, 3, |i, j| {
        (((i * 7 + j * 13 + i * i * (j + 1)) % 23) as f64 - 11.0) / 11.0
    });
    let pf = op.project(f.as_ref()).unwrap();
    let r = SymLowRank::weighted(pf.as_ref(), &[2.0, -1.5, 0.5]);
    let rho = flowlqr::region::residual_mass_top(&op, &r).unwrap();

    let (m, _, gt) = dense::dense_system(&b);
    assert_eq!(m.nrows(), n);
    let th = dense::null_basis(&gt).unwrap();
    let rd =
        &r.u * Mat::from_fn(
            r.s.len(),
            r.s.len(),
            |i, j| if i == j { r.s[i] } else { 0.0 },
        ) * r.u.transpose();
    let e = rd.self_adjoint_eigen(faer::Side::Lower).unwrap();
    let (s, u) = (e.S(), e.U());
    let rplus = Mat::from_fn(n, n, |i, j| {
        (0..n)
            .map(|k| s[k].max(0.0) * u[(i, k)] * u[(j, k)])
            .sum::<f64>()
    });
    let mp = th.transpose() * &m * &th;
    let top = |x: &Mat<f64>| -> f64 {
        let f = mp.partial_piv_lu().solve(th.transpose() * x * &th);
        f.eigenvalues()
            .unwrap()
            .iter()
            .map(|z: &c64| z.re)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (dense_plus, dense_r) = (top(&rplus), top(&rd));
    assert!(
        (rho - dense_plus).abs() <= 1e-9 * dense_plus,
        "rho {rho:e} against the dense {dense_plus:e}"
    );
    assert!(
        dense_r > 0.0 && rho >= dense_r * (1.0 - 1e-9),
        "{rho:e} < {dense_r:e}"
    );
    let lmin = mp
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .unwrap()
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    let plus_norm = (0..n).map(|k| s[k]).fold(0.0, f64::max);
    assert!(
        rho <= plus_norm / lmin * (1.0 + 1e-9),
        "{rho:e} > {:e}",
        plus_norm / lmin
    );
    // the margin on top: at most the input's M^-1/2 norm times sqrt(rho),
    // and the dense min_t λ_max(t P + Q / t) / 2 of the two forms
    let eps = flowlqr::region::riccati_margin(&op, flowlqr::system::input_matrix(&b).as_ref(), &r)
        .unwrap();
    let bq = flowlqr::system::input_matrix(&b);
    let bt = th.transpose() * &bq;
    // Θ^T M Θ = U D U^T, its inverse square root
    let em = mp.self_adjoint_eigen(faer::Side::Lower).unwrap();
    let (dm, um) = (em.S(), em.U());
    let isq = Mat::from_fn(mp.nrows(), mp.nrows(), |i, j| {
        (0..mp.nrows())
            .map(|k| um[(i, k)] * um[(j, k)] / dm[k].sqrt())
            .sum::<f64>()
    });
    let pl = &isq * &bt;
    let gb = pl.transpose() * &pl;
    let sym_top = |g: &Mat<f64>| {
        g.self_adjoint_eigenvalues(faer::Side::Lower)
            .unwrap()
            .into_iter()
            .fold(0.0, f64::max)
    };
    let bnorm = sym_top(&gb).sqrt();
    assert!(
        eps <= bnorm * dense_plus.sqrt() * (1.0 + 1e-9) && eps >= 0.5 * bnorm * dense_plus.sqrt(),
        "{eps:e} against the product bound {:e}",
        bnorm * dense_plus.sqrt()
    );
    // the forms in M-unit coordinates of the manifold: P = S B~ B~^T S,
    // Q = S Θ^T R_+ Θ S, S = (Θ^T M Θ)^-1/2
    let ql = &isq * (th.transpose() * &rplus * &th) * &isq;
    let p_form = &pl * pl.transpose();
    let grid = (0..4001)
        .map(|k| {
            let t = 10f64.powf(-8.0 + 16.0 * k as f64 / 4000.0);
            0.5 * sym_top(&(&p_form * t + &ql * (1.0 / t)))
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        eps <= grid * (1.0 + 1e-9) && eps >= grid * (1.0 - 1e-4),
        "{eps:e} against the dense minimum over t {grid:e}"
    );
    // and it bounds the product itself: sqrt((z^T P z)(z^T Q z)) at the top
    // eigenvectors of P + Q / t for many t
    let k = p_form.nrows();
    let mut best = 0.0f64;
    for e in -30..=30 {
        let t = 10f64.powf(e as f64 / 5.0);
        let h = &p_form * t + &ql * (1.0 / t);
        let ev = h.self_adjoint_eigen(faer::Side::Lower).unwrap();
        let z = ev.U().col(k - 1).to_owned();
        let f = |q: &Mat<f64>| -> f64 { z.transpose() * q * &z };
        best = best.max((f(&p_form) * f(&ql)).max(0.0).sqrt());
    }
    assert!(best <= eps * (1.0 + 1e-9), "{best:e} > {eps:e}");
    assert!(best >= 0.5 * eps, "{best:e} far below {eps:e}");
}

/// The Riccati margin holds where it is used: for rough solutions `X = α
/// X_ref` of the synthetic unstable bundle, whose closed loops keep
/// eigenvalues with `Re >= 0`, each such eigenvalue `μ` lies within the
/// margin of its own eigenvector's Rayleigh quotient `x^H A x / x^H M x`
/// (a point of the open loop's numerical range), the residual given to the
/// margin as the solver keeps it (projected, low-rank). A margin without its
/// positive part of `R`, or one from the negative part, fails here.
#[test]
fn riccati_margin_bounds_the_closed_loops_of_rough_solutions() {
    use flowlqr::lowrank::SymLowRank;
    use flowlqr::operator::Operator;
    let (b, op) = slow_cluster_operator();
    let (m, a, gt) = dense::dense_system(&b);
    let th = dense::null_basis(&gt).unwrap();
    let v = flowlqr::system::input_matrix(&b);
    let ct = dense::dense_ct(&b);
    let xref = dense::reference_solution(&m, &a, &gt, &v, &ct, 1.0).unwrap();
    let mut checked = 0;
    let mut closest = 0.0f64;
    for alpha in [0.02, 0.1, 0.3, 0.6] {
        let x = &xref * alpha;
        let k = v.transpose() * &x * &m;
        let r = a.transpose() * &x * &m + &m * &x * &a - k.transpose() * &k + &ct * ct.transpose();
        let e = r.self_adjoint_eigen(faer::Side::Lower).unwrap();
        let s: Vec<f64> = (0..r.nrows()).map(|i| e.S()[i]).collect();
        let u = op.project(e.U()).unwrap();
        let eps =
            flowlqr::region::riccati_margin(&op, v.as_ref(), &SymLowRank::weighted(u.as_ref(), &s))
                .unwrap();
        let ar = th.transpose() * (&a - &v * &k) * &th;
        let mr = th.transpose() * &m * &th;
        let ev = mr.partial_piv_lu().solve(&ar).eigen().unwrap();
        let (mu, y) = (ev.S(), ev.U());
        let ac = flowlqr::operator::to_complex((th.transpose() * &a * &th).as_ref());
        let mc = flowlqr::operator::to_complex(mr.as_ref());
        for i in 0..y.ncols() {
            if mu[i].re < 0.0 {
                continue;
            }
            let yi = y.col(i).as_mat();
            let num: c64 = (yi.adjoint() * &ac * yi)[(0, 0)];
            let den: c64 = (yi.adjoint() * &mc * yi)[(0, 0)];
            let dist = (mu[i] - num / den).norm();
            assert!(
                dist <= eps * (1.0 + 1e-9),
                "alpha {alpha}: {} lies {dist:e} from its Rayleigh quotient, margin {eps:e}",
                mu[i]
            );
            checked += 1;
            closest = closest.max(dist / eps);
        }
    }
    eprintln!("{checked} eigenvalues with Re >= 0 checked, largest distance / margin {closest:.3}");
    assert!(
        checked >= 2,
        "no closed loop kept an eigenvalue right of the axis"
    );
    assert!(closest > 1e-3, "the gains moved no eigenvalue: {closest:e}");
}

/// `β(μ)` of a bundle's open loop, dense ([`dense::numerical_range_support`]).
fn dense_support(b: &Bundle, mu: f64) -> f64 {
    let (m, a, gt) = dense::dense_system(b);
    dense::numerical_range_support(&m, &a, &gt, mu).unwrap()
}

/// The default spectrum of `b` with the gain `k` (`None`: the open loop),
/// after asserting that its search region is proved and that every line is
/// a bound of the dense numerical range of `ad` (that loop's `A`) on the
/// manifold, and a tight one; with the largest distance of those dense
/// tops from the open loop's, relative to their size.
fn proved_region_bounds(
    name: &str,
    b: &Bundle,
    k: Option<&Mat<f64>>,
    ad: &Mat<f64>,
) -> (flowlqr::spectrum::Spectrum, f64) {
    let (sp, _) = bundle_spectrum(
        b,
        k,
        Equation::Control,
        &SpectrumOptions::default(),
        flowlqr::MemoryBudget::Bytes(1 << 30),
    )
    .unwrap();
    let r = &sp.region;
    assert!(r.certified, "{name}: region not proved: {r:?}");
    assert!(r.factorizations > 0 && !r.lines.is_empty(), "{name}: {r:?}");
    let (m, _, gt) = dense::dense_system(b);
    let mut moved = 0.0f64;
    for &[mu, beta] in &r.lines {
        let exact = dense::numerical_range_support(&m, ad, &gt, mu).unwrap();
        let open = dense_support(b, mu);
        let scale = 1.0 + exact.abs();
        moved = moved.max((exact - open).abs() / scale);
        // a bound (a missing term or a wrong sign of S gives another
        // pencil, whose top the proof does not bound), and a tight one
        assert!(
            beta >= exact - 1e-8 * scale,
            "{name} mu {mu}: {beta} < dense {exact} (open loop {open})"
        );
        assert!(
            beta <= exact + 0.1 * scale,
            "{name} mu {mu}: {beta} far above dense {exact}"
        );
    }
    (sp, moved)
}

#[test]
fn the_search_region_is_proved_and_bounds_the_dense_numerical_range() {
    for (name, b) in [
        ("Navier-Stokes", unstable_navier_stokes()),
        ("coupled", unstable_coupled()),
    ] {
        let (_, a, _) = dense::dense_system(&b);
        let (sp, _) = proved_region_bounds(name, &b, None, &a);
        let r = &sp.region;
        // the unstable eigenvalues lie inside it
        for e in sp.eigenvalues.iter().filter(|e| e.re >= 0.0) {
            assert!(
                e.im.abs() <= r.omega_max && e.re <= r.re_max,
                "{name}: {e:?} outside {r:?}"
            );
        }
    }
}

/// A closed loop's own search region (no Riccati residual to widen the open
/// loop's by, as in `solve spectrum --k`) is proved as well (closed loops
/// were refused proofs before 2026-12-25), and bounds the dense numerical
/// range of `A - B K` tightly. The gain (three times the dense LQR gain)
/// moves the lines far from the open loop's. The count itself, a wrong
/// sign of the gain term or `V` and `U` swapped, is caught by the unit
/// tests of `analysis::inertia` and `analysis::region`: here the lines
/// start at Lanczos estimates of the closed loop, which such proofs also
/// let stand.
#[test]
fn a_closed_loops_own_region_is_proved_and_bounds_its_dense_numerical_range() {
    let b = unstable_navier_stokes();
    let (m, a, gt) = dense::dense_system(&b);
    let v = flowlqr::system::input_matrix(&b);
    let ct = dense::dense_ct(&b);
    let x = dense::reference_solution(&m, &a, &gt, &v, &ct, 1.0).unwrap();
    let k = (v.transpose() * &x * &m) * 3.0;
    let (_, moved) = proved_region_bounds("closed loop", &b, Some(&k), &(&a - &v * &k));
    assert!(moved > 0.2, "the gain hardly moves the lines ({moved})");
}

/// A check after another one (walking with other offsets) on the same
/// operator: the walk's shifts move to the factorizations the first check
/// left in the cache where they lie near (`SpectrumOptions::cached_reach`),
/// so it factors less than the same check without the reach, and it finds
/// the same eigenvalues with the same verdict; every dense eigenvalue
/// inside its certified discs is found.
#[test]
fn cached_factorizations_take_the_walks_places_and_change_no_eigenvalue() {
    use flowlqr::operator::Operator;
    use flowlqr::spectrum::Spectrum;
    let b = axis_branch();
    let reference = dense_eigs(&b, None);
    // a check walking with `offset` 0.8 (its factorizations stay cached),
    // then the default check with `reach`; the second's spectrum and its
    // new complex factorizations
    let after_another = |reach: f64| -> (Spectrum, usize) {
        let op = flowlqr::saddle::SaddlePointOperator::from_bundle(
            &b,
            flowlqr::MemoryBudget::Bytes(1 << 30),
        )
        .unwrap();
        let bq = flowlqr::system::gain_blocks(&b, Equation::Control).0;
        let cl = flowlqr::closed_loop::ClosedLoop::new(&op, Equation::Control.trans(), None, bq);
        let run = |offset: f64, reach: f64| {
            let opts = SpectrumOptions {
                lanes: 1,
                offset,
                cached_reach: reach,
                ..Default::default()
            };
            flowlqr::spectrum::rightmost(&cl, &opts).unwrap()
        };
        run(0.8, 0.0);
        let before = op.stats().factorizations_complex;
        let sp = run(flowlqr::spectrum::OFFSET, reach);
        (sp, op.stats().factorizations_complex - before)
    };
    let (plain, made_plain) = after_another(0.0);
    let (second, made_second) = after_another(flowlqr::spectrum::CACHED_REACH);
    let moved = second
        .shifts
        .iter()
        .filter(|r| r.reused && r.shift[1] > 0.0)
        .count();
    assert!(moved >= 2, "{:?}", second.shifts);
    assert!(
        made_second + 2 <= made_plain,
        "complex factorizations: {made_plain} without the reach, {made_second} with it"
    );
    assert_eq!(plain.verdict, second.verdict);
    assert_eq!(second.verdict, Some(reference[0].re < 0.0));
    for e in &second.eigenvalues {
        let d = reference
            .iter()
            .map(|r| (r - e.value()).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= 1e-8 * e.value().norm().max(1.0),
            "{} off the dense spectrum",
            e.value()
        );
    }
    assert!(certified_dense_found(&second, &reference) > 0);
    let top = |sp: &Spectrum| sp.rightmost().unwrap().value();
    assert!((top(&plain) - top(&second)).norm() <= 1e-9 * top(&plain).norm().max(1.0));
    eprintln!(
        "new complex factorizations {made_plain} -> {made_second}; runs {:?}",
        second.shifts
    );
}
