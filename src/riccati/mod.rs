//! The algorithms, written once against [`crate::operator::Operator`]:
//! Newton's method for the Riccati equations ([`newton`]), low-rank ADI for
//! its Lyapunov equations ([`adi`]), the ADI shifts ([`shifts`]), RADI
//! ([`radi`], its shifts [`radi_shifts`]) and the Bernoulli initial feedback ([`bernoulli`]); what a
//! solve returns, for both methods, in [`result`].

pub mod adi;
pub mod bernoulli;
pub mod newton;
pub mod radi;
pub mod radi_shifts;
pub mod result;
pub mod shifts;
