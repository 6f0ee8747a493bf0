//! What a user asks of a system and a feedback besides the Riccati solution:
//! the rightmost eigenvalues of the open and closed loop ([`spectrum`]) and
//! the time evolution of a perturbation under the linearized dynamics
//! ([`simulation`]).
//! Built on the operator trait, beside the algorithms of [`crate::riccati`].

pub mod cover;
pub mod inertia;
pub mod region;
pub mod simulation;
pub mod spectrum;
