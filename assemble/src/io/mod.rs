//! Files: Gmsh meshes, VTK fields for ParaView, the bundle with its
//! manifest, and the typed report of `assemble simulate`.

pub mod gmsh;
pub mod gmsh3d;
pub mod output;
pub mod output3d;
pub mod simulation_report;
pub mod vtu;
