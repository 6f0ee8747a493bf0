//! `flowlqr`: Riccati feedback stabilization of multi-field flows.
//!
//! The library behind the two binaries `assemble` and `solve`, in layers whose
//! dependencies run one way, bottom to top:
//!
//! | layer | modules | what it is |
//! | --- | --- | --- |
//! | [`machine`] | [`allocated`] | memory probes and the counting allocator |
//! | [`format`] | [`mtx`], [`bundle`], [`atomic`] | files: Matrix Market, the bundle, atomic writes |
//! | [`algebra`] | [`sparse`], [`algebra::scalar`], [`factor`], [`multifrontal`], [`ordering`], [`lowrank`] | sparse and dense algebra, sparse LU and its cache |
//! | [`operator`] | [`saddle`], [`statespace`], [`closed_loop`] | what the algorithms know of a system (the trait) and its implementations |
//! | [`riccati`] | [`newton`], [`adi`], [`shifts`], [`bernoulli`] | the algorithms, written once against [`operator::Operator`] |
//! | [`analysis`] | [`spectrum`], [`region`], [`cover`], [`simulation`] | rightmost eigenvalues of the open and closed loop, the region they are searched in and its cover by discs; the linearized system in time |
//! | [`system`] | | the driver: bundle -> operator -> Newton -> K |
//! | [`solve_report`] | | the typed report of a solve (`report.json`) |
//! | [`output`] | [`report`], [`plot`] | reports and figures |
//! | [`reference`] | [`dense`], [`spectral`], [`synthetic`] | independent references and test data |
//!
//! Data flows one way: matrices -> [`bundle`] -> [`operator`] ([`saddle`],
//! [`statespace`]) -> [`newton`] -> [`adi`] (with [`shifts`]) ->
//! [`closed_loop`] (Woodbury) -> saddle-point solve ([`factor`]) -> K. Notation
//! follows the seed paper (Bänsch, Benner, Saak, Weichelt, "Optimal
//! control-based feedback stabilization of multi-field flow problems"): `mz`,
//! `az`, `g`, `mc`, `ac`, `rw`, `bz`, `cc`, shifts `q`.
//!
//! Every module is also reachable at the crate root (`flowlqr::mtx`,
//! `flowlqr::newton`, ...), the paths of earlier versions.

pub mod algebra;
pub mod analysis;
pub mod error;
pub mod format;
pub mod machine;
pub mod operator;
pub mod output;
pub mod reference;
pub mod riccati;
pub mod solve_report;
pub mod system;

pub use algebra::{allocated, factor, lowrank, multifrontal, ordering, sparse};
pub use analysis::{cover, region, simulation, spectrum};
pub use error::{Error, Result};
pub use format::{atomic, bundle, mtx};
pub use operator::{closed_loop, saddle, statespace, MemoryBudget};
pub use output::{plot, report};
pub use reference::{dense, spectral, synthetic};
pub use riccati::{adi, bernoulli, newton, radi, radi_shifts, shifts};
