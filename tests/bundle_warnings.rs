//! A matrix file beside the manifest that its `matrices` list leaves out is
//! named in a warning (it would otherwise be silently unused).
use flowlqr::atomic::ScratchDir;
use flowlqr::bundle::Bundle;
use std::path::Path;

#[test]
fn unlisted_default_named_file_is_warned_about() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("matrices/reactor-tiny");
    let d = ScratchDir::new("bundle-warnings");
    let listed = ["Mz", "Az", "G", "Mc", "Ac", "Rw", "Bz", "Cc"];
    for name in listed.iter().chain(["Cz"].iter()) {
        std::fs::copy(
            src.join(format!("{name}.mtx")),
            d.join(format!("{name}.mtx")),
        )
        .unwrap();
    }
    let matrices: serde_json::Map<String, serde_json::Value> = listed
        .iter()
        .map(|n| (n.to_string(), format!("{n}.mtx").into()))
        .collect();
    let manifest =
        serde_json::json!({"format": "flowlqr-bundle", "version": 1, "matrices": matrices});
    std::fs::write(d.join("problem.json"), manifest.to_string()).unwrap();
    let b = Bundle::load(&d).unwrap();
    assert!(b.cz.is_none());
    let w = b.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("Cz.mtx") && w[0].contains("not used"),
        "{w:?}"
    );
    // listed, no warning
    let b = Bundle::load(&src).unwrap();
    assert!(b.warnings().is_empty());
}
