//! The subcommands of the `assemble` binary, thin over the library.

pub mod assemble3_cmd;
pub mod assemble_cmd;
pub mod mesh_cmd;
pub mod simulate_cmd;
