//! The finite elements: quadrature rules, the P1/P2 elements, the unknowns
//! and their boundary conditions, and the assembly of the element matrices;
//! `tetrahedra`: the quadrature, geometry and P1/P2 elements of the 3-D
//! assembly to come.

pub mod assembly;
pub mod dofs;
pub mod elements;
pub mod quadrature;
pub mod tetrahedra;
