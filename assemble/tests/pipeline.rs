//! `assemble` bundles through `solve`'s loader and solver: validation, a dense
//! reference on the coarse reactor, a converged stabilizing feedback, and the
//! paper's five (Re, Sc) sets on the paper's level.

use assemble::geometry::Reactor;
use assemble::levels::level;
use assemble::linearization::{assemble, Assembled, Params};
use assemble::output::write_bundle;
use flowlqr::atomic::ScratchDir;
use flowlqr::bundle::{Bundle, Manifest};
use flowlqr::closed_loop::ClosedLoop;
use flowlqr::dense;
use flowlqr::newton::NewtonOptions;
use flowlqr::operator::Trans;
use flowlqr::saddle::SaddlePointOperator;
use flowlqr::shifts;
use flowlqr::system::{input_matrix, output_matrix_t, solve_bundle};

fn tmp(tag: &str) -> ScratchDir {
    ScratchDir::new(&format!("assemble-pipe-{tag}"))
}

fn build(name: &str, re: f64, sc: f64) -> Assembled {
    let m = level(name).unwrap().build(&Reactor::default()).unwrap();
    assemble(
        m,
        &Params {
            re,
            sc,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap()
}

fn write_and_load(a: &Assembled, tag: &str) -> Bundle {
    let d = tmp(tag);
    write_bundle(a, &d, Manifest::new()).unwrap();
    let b = Bundle::load(&d).unwrap();
    for f in ["mesh.msh", "steady.vtu", "dofs_z.mtx", "dofs_c.mtx"] {
        assert!(d.join(f).is_file(), "{f} missing");
    }
    b
}

#[test]
fn coarse_reactor_matches_the_dense_reference() {
    let a = build("coarse", 10.0, 10.0);
    let b = write_and_load(&a, "coarse");
    let s = b.sizes();
    assert_eq!(
        (s.nv, s.np, s.nc, s.m, s.p),
        (
            a.matrices.mz.nrows,
            a.matrices.g.ncols,
            a.matrices.mc.nrows,
            2,
            1
        )
    );
    let (m, am, gt) = dense::dense_system(&b);
    let (bm, ct) = (input_matrix(&b), output_matrix_t(&b));
    for lambda in [1.0, 100.0] {
        let kref = dense::reference_gain(&m, &am, &gt, &bm, &ct, lambda).unwrap();
        let opts = NewtonOptions {
            lambda,
            newton_tol: 1e-12,
            adi_tol: 1e-13,
            max_adi: 3000,
            ..Default::default()
        };
        let out = solve_bundle(
            &b,
            None,
            &opts,
            flowlqr::MemoryBudget::Bytes(1 << 30),
            &mut |_| {},
        )
        .unwrap();
        assert!(out.result.converged, "{}", out.result.why);
        let e = (&out.result.k - &kref).norm_l2() / kref.norm_l2();
        eprintln!(
            "λ = {lambda}: {} Newton steps, rel. error {e:.2e}",
            out.result.steps.len()
        );
        assert!(e < 1e-8, "λ = {lambda}: relative error {e:.2e}");
    }
}

#[test]
fn tiny_set_v_solves_to_a_stabilizing_feedback() {
    let a = build("tiny", 10.0, 10.0);
    let b = write_and_load(&a, "tiny");
    let opts = NewtonOptions {
        adi_tol: 1e-10,
        ..Default::default()
    };
    let out = solve_bundle(
        &b,
        None,
        &opts,
        flowlqr::MemoryBudget::Bytes(1 << 30),
        &mut |_| {},
    )
    .unwrap();
    let r = &out.result;
    assert!(r.converged, "{}", r.why);
    assert!(r.steps.last().unwrap().residual < 1e-8);
    // quadratic convergence once close: rel. change squares from step to step
    let rc: Vec<f64> = r.steps.iter().map(|s| s.rel_change).collect();
    let i = rc.iter().position(|&c| c < 1e-2).unwrap();
    assert!(rc[i + 1] < 10.0 * rc[i] * rc[i], "{rc:?}");
    let mut op =
        SaddlePointOperator::from_bundle(&b, flowlqr::MemoryBudget::Bytes(1 << 30)).unwrap();
    let mut cl = ClosedLoop::new(
        &mut op,
        Trans::T,
        Some(r.k.transpose().to_owned()),
        input_matrix(&b),
    );
    let (_, info) = shifts::penzl(&mut cl, 40, 40, 20).unwrap();
    assert!(
        info.unstable.is_empty(),
        "unstable closed loop: {:?}",
        info.unstable
    );
}

#[test]
fn the_papers_five_sets_assemble_on_the_paper_level() {
    for (re, sc) in [
        (1.0, 1.0),
        (1.0, 10.0),
        (10.0, 1.0),
        (1.0, 100.0),
        (10.0, 10.0),
    ] {
        let a = build("paper", re, sc);
        assert!(
            a.flow.relative_residual < 1e-10,
            "Re {re} Sc {sc}: steady residual {}",
            a.flow.relative_residual
        );
        assert!(
            a.q < 0.0 && a.drag > 0.0,
            "Re {re} Sc {sc}: q {} drag {}",
            a.q,
            a.drag
        );
        let b = write_and_load(&a, &format!("paper-{re}-{sc}"));
        assert_eq!(b.manifest.parameters["Re"], serde_json::json!(re));
        let _ = std::fs::remove_dir_all(&b.dir);
    }
}
