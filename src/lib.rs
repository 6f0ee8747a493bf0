//! `flowlqr`: Riccati feedback stabilization of multi-field flows.
//!
//! The library behind the two binaries `assemble` and `solve`. Data flows one
//! way: matrices -> [`bundle`] -> [`operator`] -> [`newton`] -> [`adi`] ->
//! saddle-point solve -> K. Notation follows the seed paper (Bänsch, Benner,
//! Saak, Weichelt, "Optimal control-based feedback stabilization of
//! multi-field flow problems"): `mz`, `az`, `g`, `mc`, `ac`, `rw`, `bz`, `cc`,
//! shifts `q`.

pub mod atomic;
pub mod bundle;
pub mod error;
pub mod mtx;
pub mod report;
pub mod sparse;

pub use error::{Error, Result};
