//! What a user asks of a system and a feedback besides the Riccati solution:
//! the rightmost eigenvalues of the open and closed loop ([`spectrum`]).
//! Built on the operator trait, beside the algorithms of [`crate::riccati`].

pub mod spectrum;
