//! Files: Gmsh meshes, VTK fields for ParaView, and the bundle with its
//! manifest.

pub mod gmsh;
pub mod output;
pub mod vtu;
