//! `flowlqr`: Riccati feedback stabilization of multi-field flows.
//!
//! The library behind the two binaries `assemble` and `solve`. Data flows one
//! way: matrices -> [`bundle`] -> [`operator`] ([`saddle`], [`statespace`]) ->
//! [`newton`] -> [`adi`] (with [`shifts`]) -> [`closed_loop`] (Woodbury) ->
//! saddle-point solve ([`factor`]) -> K. Notation follows the seed paper
//! (Bänsch, Benner, Saak, Weichelt, "Optimal control-based feedback
//! stabilization of multi-field flow problems"): `mz`, `az`, `g`, `mc`, `ac`,
//! `rw`, `bz`, `cc`, shifts `q`.

pub mod adi;
pub mod atomic;
pub mod bundle;
pub mod closed_loop;
pub mod dense;
pub mod error;
pub mod factor;
pub mod lowrank;
pub mod mtx;
pub mod newton;
pub mod operator;
pub mod ordering;
pub mod plot;
pub mod report;
pub mod saddle;
pub mod shifts;
pub mod sparse;
pub mod statespace;
pub mod synthetic;
pub mod system;

pub use error::{Error, Result};
