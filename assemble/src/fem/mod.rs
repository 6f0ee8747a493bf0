//! The finite elements: quadrature rules, the P1/P2 elements, the unknowns
//! and their boundary conditions, and the assembly of the element matrices.

pub mod assembly;
pub mod dofs;
pub mod elements;
pub mod quadrature;
