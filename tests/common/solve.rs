//! The tests' way to call the library's solve: `method` on `riccati`, λ = 1,
//! a 1 GiB budget, no K0 but one given in the options.

use flowlqr::bundle::Bundle;
use flowlqr::newton::NewtonOptions;
use flowlqr::system::{Method, SolveOptions, SolveOutcome};

/// The options of a test's solve.
pub fn options(riccati: &NewtonOptions, method: Method) -> SolveOptions {
    SolveOptions {
        riccati: riccati.clone(),
        method: Some(method),
        budget: Some(flowlqr::MemoryBudget::Bytes(1 << 30)),
        bundle_k0: false,
        ..Default::default()
    }
}

/// The outcome of the first λ.
pub fn solve_one(b: &Bundle, opts: &SolveOptions) -> flowlqr::Result<SolveOutcome> {
    Ok(flowlqr::system::solve(b, opts, &mut |_| {})?.remove(0))
}
