//! Independent references and test data: the dense Riccati solver that the
//! tests compare Newton-ADI with, and small synthetic coupled bundles.

pub mod dense;
pub mod synthetic;
