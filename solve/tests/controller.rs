//! `solve controller` against dense references on the projected system
//! (`Θ` an orthonormal basis of `ker G~^T`): the LQG characteristic values
//! from the dense control and filter Riccati solutions, the separation
//! principle of the full-order compensator, the closed loop of plant +
//! reduced controller (eigenvalues, and the verdict of the shift-invert
//! machinery on the eliminated controller block), Meyer's error bound on the
//! normalized coprime factors at sampled frequencies, the closed loops
//! approaching the full compensator's as the order grows; and the 2-D
//! cylinder wake at Re 100 stabilized by a controller of order 20 that reads
//! the three wake probes only.
mod common;

use common::{json, root, tmp};
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use flowlqr::bundle::Bundle;
use flowlqr::controller::{design, ControllerOptions, Order};
use flowlqr::dense;
use std::path::Path;

/// The projected dense system: `(Θ, Mp, Ap, Bp, Cp)`.
struct Projected {
    th: Mat<f64>,
    mp: Mat<f64>,
    ap: Mat<f64>,
    bp: Mat<f64>,
    cp: Mat<f64>,
    m: Mat<f64>,
    a: Mat<f64>,
    gt: Mat<f64>,
    bm: Mat<f64>,
    ct: Mat<f64>,
}

fn projected(b: &Bundle) -> Projected {
    let (m, a, gt) = dense::dense_system(b);
    let (bm, ct) = (dense::dense_b(b), dense::dense_ct(b));
    let th = dense::null_basis(&gt).unwrap();
    Projected {
        mp: th.transpose() * &m * &th,
        ap: th.transpose() * &a * &th,
        bp: th.transpose() * &bm,
        cp: ct.transpose() * &th,
        th,
        m,
        a,
        gt,
        bm,
        ct,
    }
}

fn read(dir: &Path, name: &str) -> Mat<f64> {
    flowlqr::mtx::read(&dir.join(name))
        .unwrap()
        .try_into_dense()
        .unwrap()
}

/// Eigenvalues of the dense pencil `(a, m)`, rightmost first.
fn eig(a: &Mat<f64>, m: &Mat<f64>) -> Vec<c64> {
    let f = m.partial_piv_lu().solve(a);
    let mut e = f.eigenvalues().unwrap();
    e.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
    e
}

fn block(a: &Mat<f64>, b: &Mat<f64>, c: &Mat<f64>, d: &Mat<f64>) -> Mat<f64> {
    let (n1, n2) = (a.nrows(), d.nrows());
    let mut out = Mat::zeros(n1 + n2, n1 + n2);
    out.as_mut().submatrix_mut(0, 0, n1, n1).copy_from(a);
    out.as_mut().submatrix_mut(0, n1, n1, n2).copy_from(b);
    out.as_mut().submatrix_mut(n1, 0, n2, n1).copy_from(c);
    out.as_mut().submatrix_mut(n1, n1, n2, n2).copy_from(d);
    out
}

fn diag2(a: &Mat<f64>, d: &Mat<f64>) -> Mat<f64> {
    block(
        a,
        &Mat::zeros(a.nrows(), d.nrows()),
        &Mat::zeros(d.nrows(), a.nrows()),
        d,
    )
}

/// The closed loop of the projected plant with `(ak, bk, ck)`: `(A, M)`.
fn with_controller(
    p: &Projected,
    ak: &Mat<f64>,
    bk: &Mat<f64>,
    ck: &Mat<f64>,
) -> (Mat<f64>, Mat<f64>) {
    let r = ak.nrows();
    (
        block(&p.ap, &(&p.bp * ck), &(bk * &p.cp), ak),
        diag2(&p.mp, &Mat::identity(r, r)),
    )
}

/// The characteristic values from the dense Riccati solutions:
/// `sqrt(eig(Y M X M))` on the manifold, descending.
fn dense_characteristic_values(p: &Projected, lambda: f64, w: f64) -> Vec<f64> {
    let x = dense::reference_solution(&p.m, &p.a, &p.gt, &p.bm, &p.ct, lambda).unwrap();
    let at = p.a.transpose().to_owned();
    let y = dense::reference_solution(&p.m, &at, &p.gt, &p.ct, &p.bm, w).unwrap();
    // projected: X~ = Θ^T X Θ; eig(Y M X M) = eig(Y~ S), S = Mp X~ Mp
    let xt = p.th.transpose() * &x * &p.th;
    let yt = p.th.transpose() * &y * &p.th;
    let s = &p.mp * &xt * &p.mp;
    let s = (&s + s.transpose()) * 0.5;
    let e = s.self_adjoint_eigen(faer::Side::Lower).unwrap();
    let (u, d) = (e.U(), e.S());
    let half = Mat::from_fn(u.nrows(), u.ncols(), |i, j| {
        u[(i, j)] * d[j].max(0.0).sqrt()
    });
    let sym = half.transpose() * &yt * &half;
    let sym = (&sym + sym.transpose()) * 0.5;
    let mut v: Vec<f64> = sym
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .unwrap()
        .into_iter()
        .map(|l| l.max(0.0).sqrt())
        .collect();
    v.sort_by(|a, b| b.total_cmp(a));
    v
}

/// `solve controller` on the synthetic coupled bundle: its characteristic
/// values against the dense Riccati solutions, the separation principle of
/// its full-order gains, and its reduced controller's closed loop against
/// the dense one (the shift-invert verdict and the rightmost eigenvalue),
/// also through `solve spectrum --controller`.
#[test]
fn controller_against_the_dense_reference() {
    let d = tmp("controller-dense");
    let out = d.join("ctl");
    let bundle = "matrices/synthetic-coupled";
    let (code, err) = common::solve(&[
        "controller",
        bundle,
        "--out",
        out.to_str().unwrap(),
        "--order",
        "4",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let rep = json(&out.join("controller.json"));
    assert_eq!(rep["order"], 4);
    assert_eq!(rep["closed_loop_stable"], true, "{rep}");
    let sigma: Vec<f64> = rep["characteristic_values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let b = Bundle::load(&root().join(bundle)).unwrap();
    let p = projected(&b);
    let reference = dense_characteristic_values(&p, 1.0, 1.0);
    let first = reference[0];
    let mut compared = 0;
    for (i, (&s, &r)) in sigma.iter().zip(&reference).enumerate() {
        if r < 1e-6 * first {
            break;
        }
        compared += 1;
        assert!(
            (s - r).abs() <= 1e-8 * first.max(r) + 1e-6 * r,
            "σ_{} = {s:.12e} against the dense {r:.12e}",
            i + 1
        );
    }
    assert!(compared >= 5, "only {compared} values compared: {sigma:?}");
    eprintln!("characteristic values: {compared} compared, σ_1 = {first:.6e}");

    // the full-order gains: stabilizing, and the compensator's closed loop
    // has exactly the eigenvalues of A - B K and A - L C (separation)
    let (k, l) = (read(&out, "K.mtx"), read(&out, "L.mtx"));
    let kp = &k * &p.th;
    let lp = p.th.transpose() * &l;
    let abk = &p.ap - &p.bp * &kp;
    let alc = &p.ap - &lp * &p.cp;
    let (e1, e2) = (eig(&abk, &p.mp), eig(&alc, &p.mp));
    assert!(e1[0].re < 0.0 && e2[0].re < 0.0, "{:?} {:?}", e1[0], e2[0]);
    let comp = block(
        &p.ap,
        &-(&p.bp * &kp),
        &(&lp * &p.cp),
        &(&p.ap - &p.bp * &kp - &lp * &p.cp),
    );
    let both = eig(&comp, &diag2(&p.mp, &p.mp));
    let mut union: Vec<c64> = e1.iter().chain(&e2).copied().collect();
    union.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
    let scale = union.iter().map(|z| z.norm()).fold(0.0, f64::max);
    // matched greedily (equal real parts may sort differently)
    let mut left = union.clone();
    for z in &both {
        let (i, dist) = left
            .iter()
            .enumerate()
            .map(|(i, w)| (i, (z - w).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        // (eigenvalues that K and L both leave in place appear twice, a
        // double eigenvalue whose computed copies split by ~sqrt(eps))
        assert!(
            dist <= 1e-6 * scale,
            "{z:?}: nearest of A - BK, A - LC at {dist:.2e}"
        );
        left.swap_remove(i);
    }

    // plant + reduced controller: dense against the shift-invert verdict
    let (ak, bk, ck) = (
        read(&out, "Ak.mtx"),
        read(&out, "Bk.mtx"),
        read(&out, "Ck.mtx"),
    );
    assert_eq!((ak.nrows(), bk.ncols(), ck.nrows()), (4, 1, 2));
    let (acl, mcl) = with_controller(&p, &ak, &bk, &ck);
    let e = eig(&acl, &mcl);
    assert!(e[0].re < 0.0, "{:?}", e[0]);
    let right = &rep["closed_loop"]["rightmost"][0];
    let found = c64::new(right[0].as_f64().unwrap(), right[1].as_f64().unwrap().abs());
    let want = c64::new(e[0].re, e[0].im.abs());
    assert!(
        (found - want).norm() <= 1e-7 * want.norm(),
        "{found:?} against dense {want:?}"
    );

    // solve spectrum --controller DIR says the same
    let sdir = d.join("spectrum");
    let (code, err) = common::solve(&[
        "spectrum",
        bundle,
        "--controller",
        out.to_str().unwrap(),
        "--out",
        sdir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let s = json(&sdir.join("spectrum.json"));
    assert_eq!(s["closed_loop_stable"], true);
    let e0 = &s["spectrum"]["eigenvalues"][0];
    let got = c64::new(e0["re"].as_f64().unwrap(), e0["im"].as_f64().unwrap().abs());
    assert!(
        (got - want).norm() <= 1e-7 * want.norm(),
        "{got:?} against dense {want:?}"
    );
    // a controller that does not fit the bundle: one line naming the file
    let bad = d.join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    for f in ["Ak.mtx", "Ck.mtx"] {
        std::fs::copy(out.join(f), bad.join(f)).unwrap();
    }
    flowlqr::mtx::write_dense(&bad.join("Bk.mtx"), bk.transpose(), "wrong shape").unwrap();
    let (code, err) = common::solve(&[
        "spectrum",
        bundle,
        "--controller",
        bad.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("Bk.mtx"), "{err}");
}

/// `solve simulate --controller`: plant + controller in time against the
/// dense exponential of the projected closed loop (the trapezoidal rule's
/// error is O(h^2)), and the controller's state in the last column.
#[test]
fn linear_simulation_with_the_controller_against_the_dense_exponential() {
    let d = tmp("controller-sim");
    let bundle = "matrices/synthetic-coupled";
    let ctl = d.join("ctl");
    let (code, err) = common::solve(&[
        "controller",
        bundle,
        "--out",
        ctl.to_str().unwrap(),
        "--order",
        "4",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let b = Bundle::load(&root().join(bundle)).unwrap();
    let p = projected(&b);
    // an initial state on the manifold: x0 = Θ z
    let nth = p.th.ncols();
    let z = Mat::from_fn(nth, 1, |i, _| ((i * 7919 % 97) as f64 / 97.0) - 0.5);
    let x0 = &p.th * &z;
    let x0_file = d.join("x0.mtx");
    flowlqr::mtx::write_dense(&x0_file, x0.as_ref(), "x0").unwrap();
    let sim = d.join("sim");
    let (code, err) = common::solve(&[
        "simulate",
        bundle,
        "--controller",
        ctl.to_str().unwrap(),
        "--x0",
        x0_file.to_str().unwrap(),
        "--t-end",
        "1",
        "--dt",
        "0.005",
        "--quiet",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(sim.join("closed.csv")).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.ends_with(",xk_norm"), "{header}");
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let (energy, xk_norm) = (last[1], *last.last().unwrap());
    // dense: d/dt [z; xk] = Mcl^-1 Acl [z; xk]
    let (ak, bk, ck) = (
        read(&ctl, "Ak.mtx"),
        read(&ctl, "Bk.mtx"),
        read(&ctl, "Ck.mtx"),
    );
    let (acl, mcl) = with_controller(&p, &ak, &bk, &ck);
    let f = mcl.partial_piv_lu().solve(&acl);
    let e = dense::expm(&f);
    let mut s0 = Mat::zeros(nth + 4, 1);
    s0.as_mut().subrows_mut(0, nth).copy_from(&z);
    let s1 = &e * &s0;
    let z1 = s1.as_ref().subrows(0, nth).to_owned();
    // (solve simulate scales the initial state to x0^T M x0 = 1)
    let e0 = (z.transpose() * &p.mp * &z)[(0, 0)];
    let want_energy = (z1.transpose() * &p.mp * &z1)[(0, 0)] / e0;
    let want_xk = s1.as_ref().subrows(nth, 4).norm_l2() / e0.sqrt();
    eprintln!(
        "energy {energy:.10e} against {want_energy:.10e}; |xk| {xk_norm:.6e} against {want_xk:.6e}"
    );
    assert!(
        (energy - want_energy).abs() <= 1e-4 * want_energy,
        "{energy} against {want_energy}"
    );
    assert!(
        (xk_norm - want_xk).abs() <= 1e-3 * want_xk + 1e-12,
        "{xk_norm} against {want_xk}"
    );
    assert!(want_xk > 0.0);
}

/// The largest singular value of a complex matrix.
fn norm2(a: &Mat<c64>) -> f64 {
    a.singular_values().unwrap().into_iter().fold(0.0, f64::max)
}

/// Reduced controllers of growing order: Meyer's bound holds for the
/// normalized coprime factors at sampled frequencies, the closed loop is
/// stable from a small order on, and its rightmost eigenvalue approaches the
/// full-order compensator's.
#[test]
fn reduced_orders_obey_the_bound_and_converge() {
    let b = Bundle::load(&root().join("matrices/synthetic-coupled")).unwrap();
    let p = projected(&b);
    let mut distances = Vec::new();
    let mut full_right = None;
    for r in [1usize, 2, 4, 6, 8, 10, 12, 14] {
        let opts = ControllerOptions {
            order: Order::Fixed(r),
            ..Default::default()
        };
        let out = design(&b, &opts, &mut |_| {}).unwrap();
        let red = &out.reduced;
        assert_eq!(red.order, r);
        let bound = red.error_bound.unwrap();
        // the full plant's normalized right coprime factors with its gain K
        let kp = &out.control.result.k * &p.th;
        let kr = -&red.ck;
        let (m, nin) = (kp.nrows(), p.bp.ncols());
        let c = |x: &Mat<f64>| Mat::from_fn(x.nrows(), x.ncols(), |i, j| c64::new(x[(i, j)], 0.0));
        let mut worst: f64 = 0.0;
        for j in 0..25 {
            let w = 10f64.powf(-2.0 + 4.0 * j as f64 / 24.0);
            let s = c64::new(0.0, w);
            let f = c(&p.mp) * faer::Scale(s) - c(&(&p.ap - &p.bp * &kp));
            let x = f.partial_piv_lu().solve(c(&p.bp));
            let n_full = c(&p.cp) * &x;
            let m_full = Mat::<c64>::identity(m, nin) - c(&kp) * &x;
            let fr = Mat::<c64>::identity(r, r) * faer::Scale(s) - c(&(&red.ar - &red.br * &kr));
            let xr = fr.partial_piv_lu().solve(c(&red.br));
            let n_red = c(&red.cr) * &xr;
            let m_red = Mat::<c64>::identity(m, nin) - c(&kr) * &xr;
            let pn = n_full.nrows();
            let mut diff = Mat::<c64>::zeros(pn + m, nin);
            diff.as_mut()
                .subrows_mut(0, pn)
                .copy_from(&(&n_full - &n_red));
            diff.as_mut()
                .subrows_mut(pn, m)
                .copy_from(&(&m_full - &m_red));
            worst = worst.max(norm2(&diff));
        }
        // (the bound is for exact Riccati solutions; the computed ones, at a
        // normalized residual of 1e-11, floor the error near 1e-10)
        assert!(
            worst <= bound * (1.0 + 1e-6) + 1e-9,
            "order {r}: coprime-factor error {worst:.3e} above the bound {bound:.3e}"
        );
        let (acl, mcl) = with_controller(&p, &red.ak, &red.bk, &red.ck);
        let e = eig(&acl, &mcl);
        if r >= 2 {
            assert!(e[0].re < 0.0, "order {r}: closed loop unstable: {:?}", e[0]);
        }
        // the full compensator's closed loop: A - BK and A - LC
        let full = full_right.get_or_insert_with(|| {
            let lp = p.th.transpose() * &out.filter.result.k.transpose();
            let mut all = eig(&(&p.ap - &p.bp * &kp), &p.mp);
            all.extend(eig(&(&p.ap - &lp * &p.cp), &p.mp));
            all
        });
        // the decay rate: the gap between the reduced loop's rightmost real
        // part and the full compensator's (the reduced loop keeps the
        // plant's A - BK modes; its controller modes approximate the I/O
        // behaviour, not each eigenvalue of A - LC)
        let full_re = full.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        let dist = e[0].re - full_re;
        eprintln!("order {r}: bound {bound:.3e}, sampled error {worst:.3e}, rightmost {:?}, full compensator's rightmost real part {full_re:.4}", e[0]);
        distances.push(dist);
    }
    let (first, last) = (distances[0], *distances.last().unwrap());
    assert!(distances.iter().all(|&d| d > -1e-6), "{distances:?}");
    assert!(last < 0.15 * first, "{distances:?}");
    for w in distances.windows(2) {
        assert!(w[1] <= 1.1 * w[0] + 1e-9, "{distances:?}");
    }
}

/// The 2-D cylinder wake at Re 100 (unstable) stabilized by a controller of
/// order 20 that reads only the three wake probes.
#[test]
fn cylinder_wake_stabilized_by_a_controller_of_order_20() {
    let d = tmp("controller-wake");
    let bundle = d.join("wake");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
        .current_dir(root())
        .arg("--version")
        .output()
        .unwrap();
    assert!(o.status.success());
    let assemble = root().join("target/release/assemble");
    if !assemble.exists() {
        flowlqr::reference::skip_notice("the wake controller test: target/release/assemble is not built (cargo build --release)");
        return;
    }
    let st = std::process::Command::new(&assemble)
        .current_dir(root())
        .args([
            "--geometry",
            "cylinder",
            "--level",
            "tiny",
            "--re",
            "100",
            "--quiet",
            "--out",
        ])
        .arg(&bundle)
        .status()
        .unwrap();
    assert!(st.success());
    let out = d.join("ctl");
    let (code, err) = common::solve(&[
        "controller",
        bundle.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--order",
        "20",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let rep = json(&out.join("controller.json"));
    assert_eq!(rep["order"], 20);
    assert_eq!(rep["closed_loop_stable"], true, "{}", rep["closed_loop"]);
    // the open loop was unstable: both equations started from the Bernoulli feedback
    assert_eq!(
        rep["control"]["initial"]["source"], "bernoulli",
        "{}",
        rep["control"]
    );
    assert_eq!(
        rep["filter"]["initial"]["source"], "bernoulli",
        "{}",
        rep["filter"]
    );
    let right = rep["closed_loop"]["rightmost"][0][0].as_f64().unwrap();
    assert!(right < 0.0, "{right}");
    let ck = read(&out, "Ck.mtx");
    let bk = read(&out, "Bk.mtx");
    assert_eq!(
        (ck.nrows(), ck.ncols(), bk.nrows(), bk.ncols()),
        (2, 20, 20, 3)
    );
}
