//! The external NAVIER data (`../shared/data/nse-cylinder-lvl1`) through the
//! committed manifests of `matrices/`: one loader for every test that uses
//! them (those tests are `#[ignore]`d; this notice is for a run with
//! `--include-ignored` where the data are absent).

use flowlqr::bundle::Bundle;
use std::path::Path;

/// Where the data must be, relative to the repository.
pub const DATA: &str = "../shared/data/nse-cylinder-lvl1";

/// The bundle `matrices/NAME`, or `None` with a SKIPPED notice naming
/// `test` when the data are absent.
pub fn load(name: &str, test: &str) -> Option<Bundle> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    if !root.join(DATA).join("re300_A.mtx").is_file() {
        flowlqr::reference::skip_notice(&format!("{DATA} is absent: {test} skips {name}"));
        return None;
    }
    Some(Bundle::load(&root.join("matrices").join(name)).unwrap())
}
