//! A 3-D bundle written by another finite element code: scikit-fem's
//! Taylor-Hood P2-P1 tetrahedra for the Oseen operator in a channel
//! (`tests/reference/skfem_oseen3d.py`), read from its Matrix Market files,
//! solved with `solve`'s defaults (RADI) and with Newton-ADI, and both K
//! against the dense reference (explicit null-space basis of G^T,
//! Hamiltonian sign function) to 1e-8. Skips with a notice where python3 has
//! no scikit-fem (`pip install scikit-fem`; `.ci/run` installs it).
use faer::Mat;
use flowlqr::atomic::ScratchDir;
use flowlqr::bundle::Bundle;
use flowlqr::dense;
use flowlqr::newton::NewtonOptions;
use flowlqr::system::{solve, Method, SolveOptions};
use std::path::Path;
use std::process::Command;

fn skfem_bundle(dir: &Path, cells: &str, re: &str) -> Option<Bundle> {
    let ok = Command::new("python3")
        .args(["-c", "import skfem, scipy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        flowlqr::reference::skip_notice(
            "tests/skfem_3d.rs: python3 has no scikit-fem/scipy (pip install scikit-fem scipy): the 3-D bundle from another FE code is not checked",
        );
        return None;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/skfem_oseen3d.py");
    let o = Command::new("python3")
        .arg(&script)
        .arg(dir)
        .args([cells, re])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    Some(Bundle::load(dir).unwrap())
}

fn rel_err(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    (a - b).norm_l2() / b.norm_l2()
}

#[test]
fn a_scikit_fem_tetrahedral_bundle_gives_the_dense_reference_k() {
    let d = ScratchDir::new("skfem-3d");
    let Some(b) = skfem_bundle(&d.join("b"), "2", "100") else {
        return;
    };
    let s = b.sizes();
    assert!(s.nv > 300 && s.np > 50 && s.p == 3, "{s:?}");
    let (m, a, gt) = dense::dense_system(&b);
    let (bm, ct) = (dense::dense_b(&b), dense::dense_ct(&b));
    let kref = dense::reference_gain(&m, &a, &gt, &bm, &ct, 1.0).unwrap();
    for method in [Method::Radi, Method::Newton] {
        let opts = SolveOptions {
            riccati: NewtonOptions {
                residual_tol: Some(1e-12),
                newton_tol: 1e-12,
                adi_tol: 1e-13,
                ..Default::default()
            },
            method: Some(method),
            ..Default::default()
        };
        let out = solve(&b, &opts, &mut |_| {}).unwrap().remove(0);
        assert!(out.result.converged, "{}", out.result.why);
        let e = rel_err(&out.result.k, &kref);
        eprintln!(
            "3-D scikit-fem bundle (n = {}), {method:?}: K rel. error {e:.2e}",
            s.n()
        );
        assert!(e < 1e-8, "{method:?}: {e:e}");
        assert_ne!(out.spectra.closed_loop_stable, Some(false));
    }
}
