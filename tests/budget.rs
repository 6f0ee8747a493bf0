//! The memory budget as a plan (issue 14): RADI within room for three real
//! factorizations, against the dense reference and against RADI without a
//! limit. A test binary of its own: factorization sizes are counted by the
//! allocator (installed here), which tests running beside it would blur.
mod common;

use common::radi_run::check_budget;
use flowlqr::newton::Equation;
use flowlqr::radi_shifts::RadiShiftRule;
use flowlqr::synthetic::Synthetic;
use flowlqr::MemoryBudget;

/// Room for three real factorizations (RADI takes five or six distinct
/// shifts here without a limit): the cached factorizations never hold more
/// than the budget, the plan had to choose (evictions), no shift is
/// factored twice (one factorization per distinct shift, besides the mass
/// saddle point and Penzl's `q = 0`), and K is the dense reference's.
#[global_allocator]
static ALLOC: flowlqr::allocated::CountingAllocator = flowlqr::allocated::CountingAllocator;

#[test]
fn a_tight_budget_bounds_memory_without_refactorizations() {
    let b = Synthetic {
        nx: 16,
        ny: 12,
        ..Default::default()
    }
    .bundle();
    ALLOC.activate();
    let rule = RadiShiftRule::default();
    let (_, free_r, free) = check_budget(
        &b,
        Equation::Control,
        1.0,
        rule.clone(),
        MemoryBudget::Bytes(1 << 30),
    );
    let plan = MemoryBudget::Factorizations {
        count: 3.0,
        floor: 0,
        cap: 1 << 30,
    };
    let (e, r, stats) = check_budget(&b, Equation::Control, 1.0, rule, plan);
    eprintln!(
        "without a limit: {} shifts, peak {} bytes, {} evictions; planned: {} shifts, {} + {} factorizations, {} evictions, peak {} of {} bytes",
        free_r.distinct_shifts,
        free.peak_factor_bytes,
        free.evictions,
        r.distinct_shifts,
        stats.factorizations_real,
        stats.factorizations_complex,
        stats.evictions,
        stats.peak_factor_bytes,
        stats.factor_budget_bytes
    );
    assert!(e < 1e-8, "relative error {e:.2e}");
    assert_eq!(free.evictions, 0);
    assert!(stats.peak_factor_bytes <= stats.factor_budget_bytes);
    assert!(stats.evictions > 0, "the plan never had to choose");
    assert!(
        stats.peak_factor_bytes < free.peak_factor_bytes,
        "the plan held as much as no limit"
    );
    let made = stats.factorizations_real + stats.factorizations_complex;
    assert!(
        made <= r.distinct_shifts + 2,
        "{made} factorizations for {} distinct shifts: some were made twice",
        r.distinct_shifts
    );
}

/// The rule for spares kept outside every budget
/// (`flowlqr::machine::spare_fits`), against the ceiling it reads: with
/// this small test process (far below a third of the ceiling) a block up to
/// a sixteenth of the ceiling may stay, a larger one may not.
#[test]
fn a_spare_fits_while_the_process_holds_little() {
    ALLOC.activate();
    let Some(ceiling) = flowlqr::machine::memory_ceiling_bytes() else {
        flowlqr::reference::skip_notice(
            "a_spare_fits_while_the_process_holds_little: this machine does not tell its memory",
        );
        return;
    };
    let live = flowlqr::allocated::live_bytes().unwrap();
    assert!(
        live * 3 < ceiling,
        "the test process holds {live} of {ceiling} bytes"
    );
    let sixteenth = ceiling / 16;
    assert!(flowlqr::machine::spare_fits(1 << 20));
    assert!(flowlqr::machine::spare_fits(sixteenth - 1));
    assert!(!flowlqr::machine::spare_fits(sixteenth + 16));
    assert!(!flowlqr::machine::spare_fits(ceiling));
}
