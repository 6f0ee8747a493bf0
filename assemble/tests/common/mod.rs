//! Meshes shared by the finite element tests.
#![allow(dead_code)]
use assemble::geometry::{rectangle, Rect, Side};
use assemble::mesh::{Boundary, Mesh, Tag};

/// The rectangle [0, len] x [0, height] with `nx x ny` cells: inflow on the
/// left, outflow on the right, the lower side tagged `obstacle`, the upper `wall`.
pub fn channel(nx: usize, ny: usize, len: f64, height: f64) -> Mesh {
    rectangle(
        Rect {
            x0: 0.0,
            y0: 0.0,
            x1: len,
            y1: height,
        },
        nx,
        ny,
        |s, _| match s {
            Side::Left => Tag::plain(Boundary::Inflow),
            Side::Right => Tag::plain(Boundary::Outflow),
            Side::Bottom => Tag::plain(Boundary::Obstacle),
            Side::Top => Tag::plain(Boundary::Wall),
        },
    )
    .unwrap()
}

/// Robin data that is zero everywhere (no control segments in these meshes).
pub fn zero_robin(_: &Tag, _: usize, _: usize, _: f64, _: [f64; 2]) -> [f64; 2] {
    [0.0; 2]
}

/// The unit square in 3 x 3 cells with each side's boundary part from `kind`.
pub fn square(kind: impl Fn(Side) -> Boundary) -> Mesh {
    rectangle(
        Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 1.0,
            y1: 1.0,
        },
        3,
        3,
        |s, _| Tag::plain(kind(s)),
    )
    .unwrap()
}

/// `assemble ARGS`: exit code, stdout, stderr.
pub fn assemble(args: &[&str]) -> (i32, String, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_assemble"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `assemble ARGS`, which must succeed.
pub fn assemble_ok(args: &[&str]) {
    let (code, _, err) = assemble(args);
    assert_eq!(code, 0, "{err}");
}

/// A bundle's `problem.json`.
pub fn manifest(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("problem.json")).unwrap()).unwrap()
}
