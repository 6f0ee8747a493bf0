//! Sparse and dense algebra: the CSC matrix and its products, sparse LU of
//! shifted matrices with the factorization cache and its orderings, and
//! symmetric low-rank matrices (Riccati residuals).

// the counting allocator lives in crate::machine; this path stays
pub use crate::machine::allocated;
pub mod factor;
pub mod krylov;
pub mod lowrank;
pub mod multifrontal;
#[cfg(feature = "mumps")]
pub mod mumps;
pub mod ordering;
pub mod scalar;
pub mod sparse;
