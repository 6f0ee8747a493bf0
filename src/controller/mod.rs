//! Controllers that read only the outputs `y = C x`: the LQG compensator
//! from the control and the filter Riccati equations, reduced by LQG
//! balanced truncation ([`balanced`]), the verdict of plant + controller
//! ([`controlled`]), the driver of `solve controller` ([`design`](mod@design)) and the
//! controller's files ([`files`]).

pub mod balanced;
pub mod controlled;
pub mod design;
pub mod files;

pub use balanced::{Order, Reduced};
pub use design::{design, ControllerOptions, ControllerOutcome};
