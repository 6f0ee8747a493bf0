//! The parts of the `solve` command line that a Rust caller can use and test
//! without spawning it. Today: [`study`], the runner behind `solve study`
//! (its study file, the runs it reads back from the reports, and the
//! paper's findings checked on them). The solver itself is the `flowlqr`
//! library; the binary (`src/main.rs`) is its command line.

pub mod study;
