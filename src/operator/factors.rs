//! The shifted factorizations of an operator and its counters, shared by
//! the threads that solve with it.
//!
//! Solves only read a factorization, so several threads may solve at once
//! (two shift-invert runs of the spectrum, the two Arnoldi processes of
//! Penzl's shifts): the cache hands out `Arc`s, a shift is factored once even
//! when two threads ask for it together (the second waits for the first), and
//! the memory budget counts the factorizations under way, so it holds also
//! with several of them running at once.

use crate::algebra::factor::{FactorCache, Room};
use crate::error::{Error, Result};
use crate::operator::{MemoryBudget, OpStats};
use faer::c64;
use std::collections::HashSet;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Instant;

struct State<F> {
    cache: FactorCache<Arc<F>>,
    /// Shifts being factored by some thread.
    pending: HashSet<(u64, u64)>,
    stats: OpStats,
}

impl<F> State<F> {
    /// The counters that the cache keeps: its evictions, peak and budget.
    fn follow_cache(&mut self) {
        self.stats.evictions = self.cache.evictions;
        self.stats.evictions_for_memory = self.cache.evictions_for_memory;
        self.stats.peak_factor_bytes = self.cache.peak;
        self.stats.factor_budget_bytes = self.cache.budget();
    }
}

/// Cached factorizations `F` keyed by shift, with the operator's counters.
pub(crate) struct Factors<F> {
    state: Mutex<State<F>>,
    changed: Condvar,
}

impl<F> Factors<F> {
    /// An empty cache within `budget`; `stats` are the counters so far
    /// (the factorizations made when the operator was built); `estimate`:
    /// the expected size of a real shifted factorization.
    pub fn new(budget: MemoryBudget, mut stats: OpStats, estimate: usize) -> Self {
        let cache = budget.cache(estimate);
        stats.factor_budget_bytes = cache.budget();
        Factors {
            state: Mutex::new(State {
                cache,
                pending: HashSet::new(),
                stats,
            }),
            changed: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, State<F>> {
        // a panic elsewhere leaves counters that are still usable
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn wait<'a>(&self, g: MutexGuard<'a, State<F>>) -> MutexGuard<'a, State<F>> {
        self.changed.wait(g).unwrap_or_else(|e| e.into_inner())
    }

    /// The factorization for `q` (`conj(q)` shares it), made by `factor`
    /// (which returns it and its size in bytes) when not cached.
    pub fn get_or_factor(
        &self,
        q: c64,
        factor: impl FnOnce() -> Result<(F, usize)>,
    ) -> Result<Arc<F>> {
        let key = FactorCache::<Arc<F>>::key(q);
        let complex = q.im != 0.0;
        let mut st = self.lock();
        let reservation = loop {
            if let Some(f) = st.cache.get(key) {
                return Ok(f.clone());
            }
            if st.pending.contains(&key) {
                st = self.wait(st);
                continue;
            }
            match st.cache.make_room(complex).map_err(Error::Input)? {
                Some(r) => break r,
                None => st = self.wait(st),
            }
        };
        st.pending.insert(key);
        drop(st);
        let t = Instant::now();
        let made = factor();
        let seconds = t.elapsed().as_secs_f64();
        let mut st = self.lock();
        st.pending.remove(&key);
        st.stats.factor_seconds += seconds;
        let out = match made {
            Ok((f, bytes)) => {
                if complex {
                    st.stats.factorizations_complex += 1;
                } else {
                    st.stats.factorizations_real += 1;
                }
                let f = Arc::new(f);
                st.cache
                    .insert(key, f.clone(), bytes, complex, reservation)
                    .map(|()| f)
                    .map_err(Error::Input)
            }
            Err(e) => {
                st.cache.release(reservation);
                Err(e)
            }
        };
        st.follow_cache();
        drop(st);
        self.changed.notify_all();
        out
    }

    /// Count `cols` shifted solves that took `seconds` (summed over threads).
    pub fn count_solves(&self, cols: usize, seconds: f64) {
        let mut st = self.lock();
        st.stats.solves += cols;
        st.stats.solve_seconds += seconds;
    }

    /// Count `cols` solves with the mass matrix.
    pub fn count_mass_solves(&self, cols: usize, seconds: f64) {
        let mut st = self.lock();
        st.stats.mass_solves += cols;
        st.stats.solve_seconds += seconds;
    }

    /// The counters so far.
    pub fn stats(&self) -> OpStats {
        self.lock().stats.clone()
    }

    /// Room left in the budget (see [`FactorCache::room`]).
    pub fn room(&self) -> Room {
        self.lock().cache.room()
    }

    /// What the whole budget holds (see [`FactorCache::capacity`]).
    pub fn capacity(&self) -> Room {
        self.lock().cache.capacity()
    }

    /// Whether `q` (or its conjugate) is cached.
    pub fn is_cached(&self, q: c64) -> bool {
        self.lock().cache.contains(FactorCache::<Arc<F>>::key(q))
    }

    /// The cached shifts (`Im >= 0`).
    pub fn shifts(&self) -> Vec<c64> {
        self.lock().cache.shifts()
    }

    /// [`FactorCache::set_aside`] (the counters follow its evictions).
    pub fn set_aside(&self, bytes: usize) {
        let mut st = self.lock();
        st.cache.set_aside(bytes);
        st.follow_cache();
    }

    /// [`FactorCache::give_back`]; a thread waiting for room may find it.
    pub fn give_back(&self, bytes: usize) {
        self.lock().cache.give_back(bytes);
        self.changed.notify_all();
    }

    /// Drop every cached factorization.
    pub fn clear(&self) {
        self.lock().cache.clear();
        self.changed.notify_all();
    }
}

impl<F> crate::operator::FactorizationCache for Factors<F> {
    fn clear(&self) {
        Factors::clear(self)
    }
    fn room(&self) -> Room {
        Factors::room(self)
    }
    fn capacity(&self) -> Room {
        Factors::capacity(self)
    }
    fn is_cached(&self, q: c64) -> bool {
        Factors::is_cached(self, q)
    }
    fn shifts(&self) -> Vec<c64> {
        Factors::shifts(self)
    }
    fn set_aside(&self, bytes: usize) {
        Factors::set_aside(self, bytes)
    }
    fn give_back(&self, bytes: usize) {
        Factors::give_back(self, bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two threads asking for one shift get one factorization; a budget of
    /// one factorization makes the second shift wait for room and evict.
    #[test]
    fn one_factorization_per_shift_and_the_budget_holds_across_threads() {
        let f: Factors<Vec<u8>> = Factors::new(MemoryBudget::Bytes(100), OpStats::default(), 0);
        let made = std::sync::atomic::AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    f.get_or_factor(c64::new(-1.0, 0.0), || {
                        made.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        std::thread::sleep(std::time::Duration::from_millis(50));
                        Ok((vec![0u8; 60], 60))
                    })
                    .unwrap();
                });
            }
        });
        assert_eq!(made.load(std::sync::atomic::Ordering::SeqCst), 1);
        let g = f
            .get_or_factor(c64::new(-2.0, 0.0), || Ok((vec![0u8; 60], 60)))
            .unwrap();
        assert_eq!(g.len(), 60);
        let st = f.stats();
        assert_eq!((st.factorizations_real, st.evictions), (2, 1));
        assert!(st.peak_factor_bytes <= 100, "{}", st.peak_factor_bytes);
        // a complex shift: expected twice a real one, more than the budget
        let e = f.get_or_factor(c64::new(-1.0, 1.0), || Ok((vec![0u8; 60], 60)));
        assert!(e.is_err());
    }
}
