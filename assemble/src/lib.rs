//! The `assemble` side of the pipeline (the part NAVIER played in the seed
//! paper): reactor geometry (or the [`cylinder`] channel) -> coarse mesh -> newest-vertex bisection ->
//! numbering -> finite elements -> steady state -> linearization -> bundle.
//!
//! Data flows one way: [`geometry`] -> [`mesh`] -> [`refinement`] ([`levels`])
//! -> [`numbering`] (-> [`gmsh`], [`vtu`]) -> [`dofs`] ([`elements`],
//! [`quadrature`]) -> [`assembly`] -> [`steady`] -> [`linearization`] ->
//! [`output`].

pub mod assembly;
pub mod cylinder;
pub mod dofs;
pub mod elements;
pub mod geometry;
pub mod gmsh;
pub mod levels;
pub mod linearization;
pub mod mesh;
pub mod numbering;
pub mod output;
pub mod quadrature;
pub mod refinement;
pub mod steady;
pub mod transient;
pub mod vtu;
