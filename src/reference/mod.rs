//! Independent references and test data: the dense Riccati solver that the
//! tests compare Newton-ADI with, and small synthetic coupled bundles.

pub mod dense;
pub mod spectral;
pub mod synthetic;

/// Say that a test skipped its checks, where it cannot be missed: straight to
/// the process's stderr (the test harness captures only `eprintln!`), so the
/// line shows in `cargo test`'s output, and, when `FLOWLQR_SKIP_LOG` names a
/// file, appended there for a summary at the end of a CI run.
pub fn skip_notice(what: &str) {
    use std::io::Write;
    let line = format!("SKIPPED: {what}\n");
    let _ = std::io::stderr().lock().write_all(line.as_bytes());
    if let Some(path) = std::env::var_os("FLOWLQR_SKIP_LOG") {
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
        {
            let _ = f.write_all(line.as_bytes());
        }
    }
}
