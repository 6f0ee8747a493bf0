//! The finite elements: quadrature rules, the P1/P2 elements, the unknowns
//! and their boundary conditions, and the assembly of the element matrices;
//! `tetrahedra` and `tet_space`: the quadrature, geometry, P2 element, P2
//! numbering and Stokes blocks of the 3-D assembly to come.

pub mod assembly;
pub mod dofs;
pub mod elements;
pub mod quadrature;
pub mod tet_flow;
pub mod tet_space;
pub mod tetrahedra;
