//! The external NAVIER data in ../shared/data/nse-cylinder-lvl1, through the
//! committed manifests in matrices/. Skips with a notice where it is absent.
use flowlqr::bundle::Bundle;
use std::path::{Path, PathBuf};

pub fn external_available() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = root.join("../shared/data/nse-cylinder-lvl1");
    if d.join("re300_A.mtx").is_file() {
        Some(root.to_path_buf())
    } else {
        flowlqr::reference::skip_notice(
            "../shared/data/nse-cylinder-lvl1 is absent: tests/external.rs skips loading the external bundles",
        );
        None
    }
}

#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn both_external_bundles_load_with_their_sizes() {
    let Some(root) = external_available() else {
        return;
    };
    for (name, k0) in [("nse-re100", false), ("nse-re300", true)] {
        let b = Bundle::load(&root.join("matrices").join(name)).unwrap();
        let s = b.sizes();
        assert_eq!((s.nv, s.np, s.nc, s.m, s.p), (3142, 453, 0, 2, 7), "{name}");
        assert_eq!(b.k0.is_some(), k0, "{name}");
        assert_eq!(b.mz.nnz(), 33886);
        assert_eq!(b.az.nnz(), 67820);
        assert_eq!(b.manifest.parameters["Re"], if k0 { 300 } else { 100 });
    }
}
