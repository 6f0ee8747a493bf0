//! Helpers shared by the command-line tests of `solve`: the binary run as a
//! user runs it, scratch folders, reading what it wrote.
#![allow(dead_code)]
use flowlqr::atomic::ScratchDir;
use flowlqr::bundle::Bundle;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh scratch folder `flowlqr-<tag>-<pid>` under the temp directory.
pub fn tmp(tag: &str) -> ScratchDir {
    ScratchDir::new(&format!("flowlqr-{tag}"))
}

/// The repository's root (where the README's commands run).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `(exit code, stderr)` of `solve args`, run from the repository's root.
pub fn solve(args: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_solve"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A JSON file read back.
pub fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A bundle written as its canonical files.
pub fn write(b: &Bundle, dir: &Path) {
    b.writer(b.manifest.clone()).write(dir).unwrap();
}

/// `||K_a - K_b|| / ||K_a||` of the gains in two output directories.
pub fn gain_difference(a: &Path, b: &Path) -> f64 {
    let k = |d: &Path| flowlqr::mtx::read(&d.join("K.mtx")).unwrap().into_dense();
    let (ka, kb) = (k(a), k(b));
    (&ka - &kb).norm_l2() / ka.norm_l2()
}
