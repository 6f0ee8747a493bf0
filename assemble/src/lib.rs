//! The `assemble` side of the pipeline (the part NAVIER played in the seed
//! paper): reactor geometry (or the [`cylinder`] channel) -> coarse mesh -> newest-vertex bisection ->
//! numbering -> finite elements -> steady state -> linearization -> bundle.
//!
//! Data flows one way: [`geometry`] -> [`mesh`] -> [`refinement`] ([`levels`])
//! -> [`numbering`] (-> [`gmsh`], [`vtu`]) -> [`dofs`] ([`elements`],
//! [`quadrature`]) -> [`assembly`] -> [`steady`] -> [`linearization`] ->
//! [`output`].
//!
//! The modules are grouped by layer, [`mesh`], [`fem`], [`flow`], [`io`],
//! and each is also reachable at the crate root (`assemble::geometry`, ...),
//! the paths of earlier versions.

pub mod fem;
pub mod flow;
pub mod io;
pub mod mesh;

pub use fem::{assembly, dofs, elements, quadrature, tet_flow, tet_space, tetrahedra};
pub use flow::{
    linearization, linearization3d, profile3d, steady, steady3d, transient, transient3d,
};
pub use io::{gmsh, gmsh3d, output, output3d, vtu};
pub use mesh::{cylinder, cylinder3d, geometry, levels, numbering, refinement, tet_domain};
