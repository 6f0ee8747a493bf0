//! The algorithms, written once against [`crate::operator::Operator`]:
//! Newton's method for the Riccati equations ([`newton`]), low-rank ADI for
//! its Lyapunov equations ([`adi`]) and the ADI shifts ([`shifts`]).

pub mod adi;
pub mod bernoulli;
pub mod newton;
pub mod shifts;
