//! `flowlqr`: Riccati feedback stabilization of multi-field flows.
//!
//! The library behind the two binaries `assemble` and `solve`, in layers whose
//! dependencies run one way: each row uses only rows above it.
//!
//! | layer | modules | what it is |
//! | --- | --- | --- |
//! | [`machine`] | [`allocated`] | memory probes and the counting allocator |
//! | [`output`] | [`report`], [`plot`] | time stamps, figures (SVG; PNG with the feature `png`) |
//! | [`algebra`] | [`sparse`], [`algebra::scalar`], [`algebra::krylov`], [`factor`], [`multifrontal`], [`ordering`], [`lowrank`] | sparse and dense algebra, Arnoldi, sparse LU and its cache |
//! | [`format`](mod@format) | [`mtx`], [`bundle`], [`atomic`] | files: Matrix Market, the bundle, atomic writes |
//! | [`operator`] | [`saddle`], [`statespace`], [`closed_loop`] | what the algorithms know of a system (the trait) and its implementations |
//! | [`analysis`] | [`spectrum`], [`region`], [`cover`], [`simulation`] | rightmost eigenvalues of the open and closed loop, the region they are searched in and its cover by discs; the linearized system in time |
//! | [`riccati`] | [`newton`], [`adi`], [`shifts`], [`radi`], [`bernoulli`], [`riccati::result`] | the algorithms, written once against [`operator::Operator`] (the Bernoulli start uses the spectrum's eigenvectors) |
//! | [`system`] | | the driver: bundle -> operator -> Newton or RADI -> K, and the policy of a run |
//! | [`solve_report`], [`spectrum_report`], [`simulation_report`] | | the typed reports of `solve` (`report.json`), `solve spectrum` (`spectrum.json`) and `solve simulate` (`simulation.json`) |
//! | [`reference`](mod@reference) | [`dense`], [`spectral`], [`synthetic`] | independent references and test data (tests only reach down into it) |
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
pub mod controller;
pub mod error;
pub mod format;
pub mod machine;
pub mod operator;
pub mod output;
pub mod reference;
pub mod riccati;
pub mod simulation_report;
pub mod solve_report;
pub mod spectrum_report;
pub mod system;

#[cfg(feature = "mumps")]
pub use algebra::mumps;
pub use algebra::{allocated, factor, lowrank, multifrontal, ordering, sparse};
pub use analysis::{cover, region, simulation, spectrum};
pub use error::{Error, Result};
pub use format::{atomic, bundle, mtx};
pub use operator::{closed_loop, saddle, statespace, MemoryBudget};
pub use output::{plot, report};
pub use reference::{dense, spectral, synthetic};
pub use riccati::{adi, bernoulli, newton, radi, radi_shifts, shifts};
