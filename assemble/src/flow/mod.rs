//! The flow: the steady state (Newton with continuation), its linearization
//! into the bundle's matrices (with the control and the outputs), and the
//! nonlinear flow in time.

pub mod linearization;
pub mod linearization3d;
pub mod profile3d;
pub mod steady;
pub mod steady3d;
pub mod transient;
pub mod transient3d;
