//! What the algorithms need to know of the system, and nothing more: the
//! analogue of M-M.E.S.S.'s "user supplied functions". Newton ([`crate::riccati::newton`])
//! and ADI ([`crate::riccati::adi`]) are written once against [`Operator`]; the index-2
//! saddle-point case ([`crate::operator::saddle::SaddlePointOperator`], coupled or plain
//! Navier-Stokes) and the ordinary state-space case
//! ([`crate::operator::statespace::StateSpaceOperator`]) implement it.
//!
//! All vectors are of the state dimension `n = nv + nc`. For the index-2 case
//! every solve is constrained: it returns the part `y` of the solution of
//! `[[F, G~], [G~^T, 0]] [y; *] = [x; 0]`, so `y` lies on the hidden manifold
//! `G~^T y = 0` and the projector `Π~` is never formed (seed paper, eq. 2.20).

pub mod closed_loop;
pub(crate) mod factors;
pub mod saddle;
pub mod statespace;

use crate::algebra::factor::FactorCache;
pub use crate::algebra::factor::{Room, COMPLEX_TO_REAL};
use crate::algebra::sparse::Csc;
use crate::error::Result;
use faer::{c64, Mat, MatRef};
use serde::Serialize;

/// Which of the two shifted operators is meant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Trans {
    /// `A + q M`: the filter (dual) equation.
    N,
    /// `A^T + q M`: the control equation (eq. 2.20).
    T,
}

impl Trans {
    /// The other one: solves with it are the transposed solves.
    pub fn flip(self) -> Trans {
        match self {
            Trans::N => Trans::T,
            Trans::T => Trans::N,
        }
    }
}

impl std::str::FromStr for MemoryBudget {
    type Err = String;
    /// [`MemoryBudget::parse`].
    fn from_str(s: &str) -> std::result::Result<MemoryBudget, String> {
        MemoryBudget::parse(s)
    }
}

/// How much memory the cached shift factorizations may take. Every distinct
/// shift is a factorization; the budget is what decides how many are kept,
/// and the algorithms plan with it ([`Operator::room`]): RADI reuses a cached
/// shift instead of factoring a new one when no room is left, Newton-ADI
/// keeps the leading Penzl shifts that fit, the spectrum runs its second
/// lane only when two complex factorizations fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MemoryBudget {
    /// At most this many bytes.
    Bytes(usize),
    /// Room for `count` real factorizations (a complex one counts as its
    /// size, about [`COMPLEX_TO_REAL`] real ones), sized by the first
    /// factorizations, never less than `floor` bytes (where memory is no
    /// concern, everything stays cached) and at most `cap` bytes.
    Factorizations {
        count: f64,
        floor: usize,
        cap: usize,
    },
}

impl MemoryBudget {
    /// The default plan: room for this many real factorizations.
    pub const DEFAULT_FACTORIZATIONS: f64 = 5.0;

    /// The default plan never holds less than this (small systems keep all
    /// their shifts, e.g. across the λ of a list).
    pub const DEFAULT_FLOOR: usize = 512 << 20;

    /// The default: [`MemoryBudget::DEFAULT_FACTORIZATIONS`], at least
    /// [`MemoryBudget::DEFAULT_FLOOR`].
    pub fn planned() -> MemoryBudget {
        match Self::factorizations(Self::DEFAULT_FACTORIZATIONS) {
            MemoryBudget::Factorizations { count, cap, .. } => MemoryBudget::Factorizations {
                count,
                floor: Self::DEFAULT_FLOOR.min(cap),
                cap,
            },
            b => b,
        }
    }

    /// The default plan of Newton-ADI, which cycles a fixed list of
    /// `num_shifts` Penzl shifts: room for all of them (a complex pair
    /// counting about 2.5 / 2 per shift, so 1.25 each), for `q = 0` and for
    /// the first complex shifts of the final check (`spectrum_shifts`, at
    /// most 4 of them, and one more), and never less than
    /// [`MemoryBudget::planned`], so that the default never changes Newton's
    /// shifts and a λ list never refactors them (`solve --method newton`
    /// and library callers get the same cache).
    pub fn planned_for_newton(num_shifts: usize, spectrum_shifts: usize) -> MemoryBudget {
        Self::planned().with_count(
            (1.25 * num_shifts as f64
                + 1.0
                + COMPLEX_TO_REAL * (spectrum_shifts.min(4) + 1) as f64)
                .max(Self::DEFAULT_FACTORIZATIONS),
        )
    }

    /// The same plan with room for `count` real factorizations (a budget in
    /// bytes stays as it is).
    pub fn with_count(self, count: f64) -> MemoryBudget {
        match self {
            MemoryBudget::Factorizations { floor, cap, .. } => {
                MemoryBudget::Factorizations { count, floor, cap }
            }
            b => b,
        }
    }

    /// Room for `count` real factorizations within half the machine's
    /// memory (4 GiB where the OS does not tell).
    pub fn factorizations(count: f64) -> MemoryBudget {
        let cap = crate::machine::total_memory_bytes()
            .map(|b| (b / 2) as usize)
            .unwrap_or(4 << 30);
        MemoryBudget::Factorizations {
            count,
            floor: 0,
            cap,
        }
    }

    /// Read a budget as `--memory-budget` takes it: a count of
    /// factorizations `6x` (a number >= 1 before `x`), or bytes `8G`,
    /// `512M`, `1.5GiB`, `4096K`, `100000` (binary units).
    pub fn parse(s: &str) -> std::result::Result<MemoryBudget, String> {
        if let Some(count) = s.strip_suffix('x') {
            return match count.parse::<f64>() {
                Ok(c) if c >= 1.0 && c.is_finite() => Ok(MemoryBudget::factorizations(c)),
                _ => Err(format!(
                    "cannot read '{s}' (a count of factorizations is a number >= 1 before 'x', e.g. 6x)"
                )),
            };
        }
        crate::machine::parse_bytes(s)
            .map(MemoryBudget::Bytes)
            .ok_or_else(|| format!("cannot read '{s}' (e.g. 8G, 512M, or 6x)"))
    }

    /// As the report shows it: `"8.0 GiB"` given, or the plan.
    pub fn describe(&self) -> String {
        let gib = |b: usize| b as f64 / (1u64 << 30) as f64;
        match *self {
            MemoryBudget::Bytes(b) => format!("{:.2} GiB (given)", gib(b)),
            MemoryBudget::Factorizations { count, floor, cap } => format!(
                "room for {count} real factorizations (a complex one counts its size, about {COMPLEX_TO_REAL}), at least {:.2} GiB, at most {:.2} GiB",
                gib(floor),
                gib(cap)
            ),
        }
    }

    /// The cache this budget gives; `estimate`: the expected size of a real
    /// shifted factorization (a factorization of the same pattern).
    pub(crate) fn cache<F>(&self, estimate: usize) -> FactorCache<F> {
        match *self {
            MemoryBudget::Bytes(b) => FactorCache::new(b),
            MemoryBudget::Factorizations { count, floor, cap } => {
                FactorCache::planned(count, floor, cap, estimate)
            }
        }
    }
}

/// Counters an operator keeps for the report.
#[derive(Clone, Debug, Default, Serialize)]
pub struct OpStats {
    /// Numeric factorizations in real arithmetic.
    pub factorizations_real: usize,
    /// Numeric factorizations in complex arithmetic.
    pub factorizations_complex: usize,
    /// Factorizations evicted to stay within the memory budget.
    pub evictions: usize,
    /// Of `evictions`, those made because the rest of the process left the
    /// cache less than its budget under the machine's ceiling
    /// ([`crate::machine::MEMORY_CEILING`]).
    pub evictions_for_memory: usize,
    /// Shifted solves (counted per right-hand side column).
    pub solves: usize,
    /// Solves with the mass saddle point (projections, Arnoldi with M^-1 A).
    pub mass_solves: usize,
    /// Seconds in numeric factorizations.
    pub factor_seconds: f64,
    /// Seconds in triangular solves.
    pub solve_seconds: f64,
    /// Largest memory held by cached factorizations at once (bytes, estimated).
    pub peak_factor_bytes: usize,
    /// Bytes the cached factorizations may hold (the memory budget).
    pub factor_budget_bytes: usize,
}

impl OpStats {
    /// Counters of two phases together (peak memory: the larger).
    pub fn plus(&self, other: &OpStats) -> OpStats {
        OpStats {
            factorizations_real: self.factorizations_real + other.factorizations_real,
            factorizations_complex: self.factorizations_complex + other.factorizations_complex,
            evictions: self.evictions + other.evictions,
            evictions_for_memory: self.evictions_for_memory + other.evictions_for_memory,
            solves: self.solves + other.solves,
            mass_solves: self.mass_solves + other.mass_solves,
            factor_seconds: self.factor_seconds + other.factor_seconds,
            solve_seconds: self.solve_seconds + other.solve_seconds,
            peak_factor_bytes: self.peak_factor_bytes.max(other.peak_factor_bytes),
            factor_budget_bytes: self.factor_budget_bytes.max(other.factor_budget_bytes),
        }
    }

    /// Counters accumulated since `before` (peak memory stays absolute).
    pub fn since(&self, before: &OpStats) -> OpStats {
        OpStats {
            factorizations_real: self.factorizations_real - before.factorizations_real,
            factorizations_complex: self.factorizations_complex - before.factorizations_complex,
            evictions: self.evictions - before.evictions,
            evictions_for_memory: self.evictions_for_memory - before.evictions_for_memory,
            solves: self.solves - before.solves,
            mass_solves: self.mass_solves - before.mass_solves,
            factor_seconds: self.factor_seconds - before.factor_seconds,
            solve_seconds: self.solve_seconds - before.solve_seconds,
            peak_factor_bytes: self.peak_factor_bytes,
            factor_budget_bytes: self.factor_budget_bytes,
        }
    }
}

/// The pencil's matrices as sparse matrices of the whole state, for
/// factorizations other than the shifted ones (the certified search region,
/// [`crate::analysis::inertia`]): `A` and `M` (`n x n`) and, in the index-2
/// case, `G~` (`n x np`).
pub struct SparsePencil {
    pub a: Csc,
    pub m: Csc,
    pub g: Option<Csc>,
}

/// The system `M x' = A x + G~ p + B u, 0 = G~^T x` as the algorithms see it.
/// Solves take `&self`, so several threads may solve at once (the operator
/// is `Sync`; its cache of factorizations is shared, see `factors`).
pub trait Operator: Sync {
    /// State dimension `n = nv + nc`.
    fn n(&self) -> usize;

    /// Whether solves carry the index-2 constraint `G~^T y = 0`.
    fn constrained(&self) -> bool;

    /// `A x` (`Trans::N`) or `A^T x` (`Trans::T`).
    fn mul_a(&self, trans: Trans, x: MatRef<'_, f64>) -> Mat<f64>;

    /// `M x` (M is symmetric).
    fn mul_m(&self, x: MatRef<'_, f64>) -> Mat<f64>;

    /// An upper bound of `||M||_2` (default: none known, `inf`).
    fn mass_norm_bound(&self) -> f64 {
        f64::INFINITY
    }

    /// `y` with `[[M, G~], [G~^T, 0]] [y; *] = [x; 0]`: `y = M^-1 x` in the
    /// state-space case; in the index-2 case `y = Θ (Θ^T M Θ)^-1 Θ^T x`.
    fn solve_m(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>>;

    /// `Π~ x = M solve_m(x)`: the projection of a right-hand-side factor onto
    /// the range in which the projected residuals live (seed paper, Sect. 2.3).
    fn project(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let y = self.solve_m(x)?;
        Ok(self.mul_m(y.as_ref()))
    }

    /// `y` with `[[op(A) + q M, G~], [G~^T, 0]] [y; *] = [x; 0]` for a real shift.
    fn solve_real(&self, q: f64, trans: Trans, x: MatRef<'_, f64>) -> Result<Mat<f64>>;

    /// The same for a complex shift. A real `q` goes to [`Operator::solve_real`]
    /// with the real and imaginary parts stacked; `conj(q)` is served by the
    /// factorization for `q` through `(F + conj(q) M)^-1 x = conj((F + q M)^-1 conj(x))`.
    fn solve_complex(&self, q: c64, trans: Trans, x: MatRef<'_, c64>) -> Result<Mat<c64>> {
        if q.im == 0.0 {
            let (re, im) = split(x);
            let both = crate::algebra::sparse::hcat(re.as_ref(), im.as_ref());
            let y = self.solve_real(q.re, trans, both.as_ref())?;
            let k = x.ncols();
            return Ok(join(y.as_ref().subcols(0, k), y.as_ref().subcols(k, k)));
        }
        if q.im > 0.0 {
            return self.solve_complex_upper(q, trans, x);
        }
        let y = self.solve_complex_upper(q.conj(), trans, conj(x).as_ref())?;
        Ok(conj(y.as_ref()))
    }

    /// Constrained solve for a shift with `Im q > 0`.
    fn solve_complex_upper(&self, q: c64, trans: Trans, x: MatRef<'_, c64>) -> Result<Mat<c64>>;

    /// Counters so far.
    fn stats(&self) -> OpStats;

    /// One line describing the operator and its factorization strategy.
    fn describe(&self) -> String;

    /// The cache of shifted factorizations behind the four methods below
    /// (default: none, so nothing is cached and the budget has no limit).
    /// An implementation with a cache returns it and inherits them.
    fn factorizations(&self) -> Option<&dyn FactorizationCache> {
        None
    }

    /// Drop the cached shifted factorizations (the shifts were renewed, the
    /// old ones will not be asked for again).
    fn forget_shifted_factorizations(&self) {
        if let Some(c) = self.factorizations() {
            c.clear();
        }
    }

    /// How many more shifted factorizations fit in the memory budget beside
    /// the cached ones, without evicting.
    fn room(&self) -> Room {
        self.factorizations().map_or(Room::UNBOUNDED, |c| c.room())
    }

    /// How many shifted factorizations of each kind the whole budget holds.
    fn capacity(&self) -> Room {
        self.factorizations()
            .map_or(Room::UNBOUNDED, |c| c.capacity())
    }

    /// Whether the factorization for `q` (or `conj(q)`) is cached.
    fn is_cached(&self, q: c64) -> bool {
        self.factorizations().is_some_and(|c| c.is_cached(q))
    }

    /// The shifts whose factorizations are cached (`Im >= 0`).
    fn cached_shifts(&self) -> Vec<c64> {
        self.factorizations().map_or(Vec::new(), |c| c.shifts())
    }

    /// Set `bytes` aside for work beside the shifted factorizations that is
    /// about to allocate them (an inertia proof's factorization on the
    /// search region's thread): cached factorizations leave until the
    /// machine's ceiling holds them too, and none is admitted that would
    /// not, for as long as the guard lives.
    fn set_aside(&self, bytes: usize) -> Aside<'_> {
        let cache = self.factorizations();
        if let Some(c) = cache {
            c.set_aside(bytes);
        }
        Aside { cache, bytes }
    }

    /// `A`, `M` and `G~` as sparse matrices (default: none, an operator
    /// known only by its products and solves).
    fn sparse_pencil(&self) -> Option<SparsePencil> {
        None
    }
}

/// What an operator's cache of shifted factorizations tells the algorithms
/// (see [`Operator::factorizations`]).
pub trait FactorizationCache {
    /// Drop every cached factorization.
    fn clear(&self);
    /// Room left in the budget beside the cached factorizations.
    fn room(&self) -> Room;
    /// What the whole budget holds.
    fn capacity(&self) -> Room;
    /// Whether `q` (or its conjugate) is cached.
    fn is_cached(&self, q: c64) -> bool;
    /// The cached shifts (`Im >= 0`).
    fn shifts(&self) -> Vec<c64>;
    /// Set `bytes` aside for work beside the cache ([`Operator::set_aside`]).
    fn set_aside(&self, bytes: usize);
    /// Give back bytes set aside.
    fn give_back(&self, bytes: usize);
}

/// Memory set aside beside an operator's cached factorizations, given back
/// when dropped ([`Operator::set_aside`]).
pub struct Aside<'a> {
    cache: Option<&'a dyn FactorizationCache>,
    bytes: usize,
}

impl Aside<'_> {
    /// A guard that sets nothing aside (no cache beside the work).
    #[cfg(test)]
    pub(crate) fn nothing() -> Aside<'static> {
        Aside {
            cache: None,
            bytes: 0,
        }
    }
}

impl Drop for Aside<'_> {
    fn drop(&mut self) {
        if let Some(c) = self.cache {
            c.give_back(self.bytes);
        }
    }
}

/// Split a complex matrix into real and imaginary parts.
pub fn split(x: MatRef<'_, c64>) -> (Mat<f64>, Mat<f64>) {
    (
        Mat::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)].re),
        Mat::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)].im),
    )
}

/// Combine real and imaginary parts.
pub fn join(re: MatRef<'_, f64>, im: MatRef<'_, f64>) -> Mat<c64> {
    Mat::from_fn(re.nrows(), re.ncols(), |i, j| {
        c64::new(re[(i, j)], im[(i, j)])
    })
}

/// Entrywise complex conjugate.
pub fn conj(x: MatRef<'_, c64>) -> Mat<c64> {
    Mat::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)].conj())
}

/// Real matrix as complex.
pub fn to_complex(x: MatRef<'_, f64>) -> Mat<c64> {
    Mat::from_fn(x.nrows(), x.ncols(), |i, j| c64::new(x[(i, j)], 0.0))
}

#[cfg(test)]
mod budget_tests {
    use super::*;

    #[test]
    fn budgets_read_as_the_command_line_writes_them() {
        assert_eq!(
            "8G".parse::<MemoryBudget>(),
            Ok(MemoryBudget::Bytes(8 << 30))
        );
        assert_eq!(
            "512M".parse::<MemoryBudget>(),
            Ok(MemoryBudget::Bytes(512 << 20))
        );
        assert_eq!(
            "1.5GiB".parse::<MemoryBudget>(),
            Ok(MemoryBudget::Bytes(3 << 29))
        );
        assert_eq!(
            "4096k".parse::<MemoryBudget>(),
            Ok(MemoryBudget::Bytes(4 << 20))
        );
        assert_eq!(
            "100000".parse::<MemoryBudget>(),
            Ok(MemoryBudget::Bytes(100_000))
        );
        match "6x".parse::<MemoryBudget>() {
            Ok(MemoryBudget::Factorizations { count, floor, .. }) => {
                assert_eq!((count, floor), (6.0, 0))
            }
            b => panic!("{b:?}"),
        }
        for bad in ["0.5x", "x", "-1G", "abc", "", "0"] {
            assert!(bad.parse::<MemoryBudget>().is_err(), "{bad}");
        }
    }

    /// Newton's default: room for its whole Penzl cycle (12 shifts: 15),
    /// q = 0 (1) and the final check's first 4 + 1 complex shifts (12.5).
    #[test]
    fn newtons_default_has_room_for_its_cycle() {
        match MemoryBudget::planned_for_newton(12, 24) {
            MemoryBudget::Factorizations { count, floor, .. } => {
                assert!(
                    (count - (15.0 + 1.0 + 5.0 * COMPLEX_TO_REAL)).abs() < 1e-12,
                    "{count}"
                );
                assert!(floor > 0);
            }
            b => panic!("{b:?}"),
        }
        match MemoryBudget::planned_for_newton(1, 0) {
            MemoryBudget::Factorizations { count, .. } => {
                assert_eq!(count, MemoryBudget::DEFAULT_FACTORIZATIONS)
            }
            b => panic!("{b:?}"),
        }
    }
}
