//! Sparse LU factorizations of shifted matrices `base + q * mass`, real or
//! complex, with the symbolic analysis done once per pattern, and a cache of
//! numeric factorizations kept within a memory budget.
//!
//! Engines: for (nearly) structurally symmetric patterns, as every matrix of
//! a finite-element bundle is, the multifrontal LU on the pattern `A + A^T`
//! of [`crate::algebra::multifrontal`] (Cholesky-like fill, pivoting inside
//! each front; AMD first, and where a saddle point needs its zero diagonals
//! paired, AMD or METIS's nested dissection by the smaller factor), each factorization checked by the backward error of one
//! solve and replaced by a general LU where that check or a pivot fails.
//! The general LUs: faer's LU with its COLAMD ordering (which also picks a
//! simplicial factorization for very sparse patterns), and, for patterns of
//! at least [`AMD_ATA_MIN_N`] unknowns, faer's supernodal LU with an AMD
//! ordering of `A^T A` (see [`crate::algebra::ordering`]). (A further
//! engine, faer's LU with AMD of `A + A^T`, is there for comparison only.)

use crate::algebra::multifrontal;
use crate::algebra::sparse::Csc;
use crate::error::{Error, Result};
use faer::c64;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::factor::PartialPivLuParams;
use faer::linalg::solvers::SolveCore;
use faer::perm::PermRef;
use faer::sparse::linalg::lu::supernodal::{self, SupernodalLu, SymbolicSupernodalLu};
use faer::sparse::linalg::qr;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::linalg::SymbolicSupernodalParams;
use faer::{Conj, Mat, MatMut, Spec};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};
use std::sync::{Arc, OnceLock};

/// Patterns with at least this many unknowns get the AMD(A^T A) ordering.
pub const AMD_ATA_MIN_N: usize = 20_000;

/// Fill-reducing ordering and factorization engine of a pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ordering {
    /// faer's LU with COLAMD (simplicial or supernodal, faer's choice).
    Colamd,
    /// faer's supernodal LU with an AMD ordering of the pattern of `A^T A`.
    AmdAta,
    /// faer's supernodal LU with an AMD ordering of `A + A^T` (for
    /// comparison only: much more fill with this LU).
    AmdSym,
    /// The multifrontal LU on the pattern `A + A^T`, its ordering AMD or
    /// METIS's nested dissection by the smaller factor, falling back to the
    /// general LU of the pattern's size where it fails.
    Multifrontal,
    /// The multifrontal LU with AMD (for comparison).
    MultifrontalAmd,
    /// The multifrontal LU with METIS's nested dissection (for comparison).
    MultifrontalNd,
    /// MUMPS over MPI (feature `mumps`; see `flowlqr::algebra::mumps` in a
    /// build with it).
    Mumps,
}

/// The LU engine of the shifted solves, as `solve --lu` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LuEngine {
    /// The default: the multifrontal LU from [`MULTIFRONTAL_MIN_N`] unknowns
    /// on (falling back to the general LU where it fails), faer's LU below.
    Multifrontal,
    /// faer's general LUs only (COLAMD, or AMD of `A^T A` from
    /// [`AMD_ATA_MIN_N`] unknowns on).
    Faer,
    /// MUMPS over MPI for every pattern (feature `mumps`, started by
    /// `flowlqr::algebra::mumps::start`).
    Mumps,
}

/// The engine of the process: MUMPS's MPI session is the process's, so the
/// choice is made once, by the binary, before any operator is built.
static ENGINE: OnceLock<LuEngine> = OnceLock::new();

/// Choose the LU engine for every pattern this process builds from now on
/// (once; a second, different choice is refused). `Mumps` needs the
/// feature and a started back end.
pub fn select_engine(engine: LuEngine) -> std::result::Result<(), String> {
    if engine == LuEngine::Mumps {
        #[cfg(not(feature = "mumps"))]
        return Err(MUMPS_MISSING.into());
        #[cfg(feature = "mumps")]
        if crate::algebra::mumps::ranks().is_none() {
            return Err("--lu mumps: the MUMPS back end is not started".into());
        }
    }
    let chosen = *ENGINE.get_or_init(|| engine);
    if chosen != engine {
        return Err(format!("the LU engine is already {chosen:?}"));
    }
    Ok(())
}

/// The engine chosen (the default where none was).
pub fn engine_in_use() -> LuEngine {
    ENGINE.get().copied().unwrap_or(LuEngine::Multifrontal)
}

/// What a build without the MUMPS back end says to `--lu mumps`.
pub const MUMPS_MISSING: &str = "--lu mumps needs a build with the MUMPS back end: cargo build --release -p solve --features mumps (with MUMPS and MPI installed, see docs/distributed.md)";

/// Patterns of at least this order get the multifrontal LU; below it faer's
/// LU. On the Re 300 data (n = 3 595) the multifrontal LU's factor is a
/// third of faer's (3-4 MiB against 10-11 MiB) and the default solve (RADI
/// and the closed-loop check) takes 0.90-0.93 of the time (2026-12-23, five
/// alternating runs each); Newton-ADI's many-column solves there are a
/// quarter slower with it, its whole run the same. (Until 2026-12-23 the
/// limit was 10 000, set when the multifrontal LU lost on that bundle,
/// before its solves were reworked in commit 66d2837.)
pub const MULTIFRONTAL_MIN_N: usize = 3_000;

/// Patterns with at least this fraction of their off-diagonal entries
/// mirrored get the multifrontal LU.
pub const SYMMETRIC_PATTERN_MIN: f64 = 0.5;

/// A multifrontal factorization whose one-solve backward error
/// `||A x - b|| / (||A|| ||x|| + ||b||)` (infinity norms) exceeds this is
/// replaced by a general LU (a stable one gives about 1e-16 or less).
pub const BACKWARD_ERROR_MAX: f64 = 1e-11;

/// The symbolic analysis of one pattern.
enum Symbolic {
    /// The multifrontal LU in stages: with the plain AMD ordering, then
    /// (after a failed pivot) with the ordering that pairs each zero-diagonal
    /// unknown with a neighbour, then the general LU; each stage's analysis
    /// is made when it is first needed, and a failure moves on for good.
    Multifrontal {
        plain: Arc<multifrontal::Symbolic>,
        paired: OnceLock<Option<Arc<multifrontal::Symbolic>>>,
        general: OnceLock<std::result::Result<Box<Symbolic>, String>>,
        zero_diagonal: Vec<bool>,
        stage: AtomicUsize,
        failures: AtomicUsize,
        choice: multifrontal::Choice,
    },
    Faer(SymbolicLu<usize>),
    #[cfg(feature = "mumps")]
    Mumps(Arc<crate::algebra::mumps::Pattern>),
    Supernodal {
        /// column permutation (forward, inverse)
        perm: Arc<(Vec<usize>, Vec<usize>)>,
        symb: Arc<SymbolicSupernodalLu<usize>>,
        /// pattern of the transpose, and for each of its entries the
        /// position of that entry in the pattern's values
        pat_t: Csc,
        t_map: Vec<usize>,
    },
}

pub use crate::algebra::scalar::{all_finite, Scalar};

/// The pattern of `base + q * mass` (union of both patterns), its two value
/// arrays on that pattern, and the symbolic LU, computed once.
pub struct ShiftedPattern {
    /// Name used in error messages ("Navier-Stokes saddle point", ...).
    pub name: String,
    pat: Csc,
    base: Vec<f64>,
    mass: Vec<f64>,
    symbolic: Symbolic,
    /// Largest factor size measured so far, real and complex (bytes; RSS
    /// growth, so with factorizations running at once an overestimate).
    measured: std::sync::Mutex<[usize; 2]>,
}

impl ShiftedPattern {
    /// `base` and `mass` are given as blocks (row offset, col offset, matrix)
    /// of an `n x n` matrix; the engine by size (see [`MULTIFRONTAL_MIN_N`],
    /// [`AMD_ATA_MIN_N`]).
    pub fn new(
        name: &str,
        n: usize,
        base: &[(usize, usize, &Csc)],
        mass: &[(usize, usize, &Csc)],
    ) -> Result<Self> {
        let ordering = match engine_in_use() {
            LuEngine::Mumps => Ordering::Mumps,
            LuEngine::Faer => general_ordering(n),
            LuEngine::Multifrontal if n >= MULTIFRONTAL_MIN_N => Ordering::Multifrontal,
            LuEngine::Multifrontal => general_ordering(n),
        };
        Self::with_ordering(name, n, base, mass, ordering)
    }

    /// The same with a given ordering.
    pub fn with_ordering(
        name: &str,
        n: usize,
        base: &[(usize, usize, &Csc)],
        mass: &[(usize, usize, &Csc)],
        ordering: Ordering,
    ) -> Result<Self> {
        // one pattern for both: the base's entries with zero mass, the
        // mass's with zero base
        let (mut rr, mut cc, mut vb) = crate::algebra::sparse::block_triplets(base);
        let (rm, cm, mut vm) = crate::algebra::sparse::block_triplets(mass);
        let nb = vb.len();
        rr.extend(rm);
        cc.extend(cm);
        vb.resize(nb + vm.len(), 0.0);
        let mut vm_full = vec![0.0; nb];
        vm_full.append(&mut vm);
        let vm = vm_full;
        let pb = Csc::from_triplets(n, n, &rr, &cc, &vb);
        let pm = Csc::from_triplets(n, n, &rr, &cc, &vm);
        debug_assert_eq!(pb.rowidx, pm.rowidx);
        let ordering = match ordering {
            Ordering::Multifrontal | Ordering::MultifrontalAmd | Ordering::MultifrontalNd
                if pattern_symmetry(&pb) < SYMMETRIC_PATTERN_MIN =>
            {
                general_ordering(n)
            }
            o => o,
        };
        let zero_diagonal: Vec<bool> = (0..n)
            .map(|j| match pb.col(j).0.binary_search(&j) {
                Ok(k) => pb.vals[k] == 0.0 && pm.vals[k] == 0.0,
                Err(_) => true,
            })
            .collect();
        let symbolic = general_symbolic(&pb, ordering, &zero_diagonal)
            .map_err(|e| Error::Numerical(format!("{name}: symbolic LU failed: {e}")))?;
        Ok(ShiftedPattern {
            name: name.into(),
            base: pb.vals.clone(),
            mass: pm.vals,
            pat: pb,
            symbolic,
            measured: Default::default(),
        })
    }

    pub fn n(&self) -> usize {
        self.pat.nrows
    }

    /// Replace the values of `base` by those of `a`, which must have the
    /// pattern this was built on (a time stepper's Jacobian, step after
    /// step): the symbolic LU is kept. `false` (nothing changed) when the
    /// pattern differs.
    pub fn set_base(&mut self, a: &Csc) -> bool {
        if a.nrows != self.pat.nrows
            || a.colptr != self.pat.colptr
            || a.rowidx != self.pat.rowidx
            || !self.mass.iter().all(|&m| m == 0.0)
        {
            return false;
        }
        self.base.copy_from_slice(&a.vals);
        true
    }

    pub fn nnz(&self) -> usize {
        self.pat.nnz()
    }

    /// Numeric LU of `base + q * mass`.
    pub fn factor<T: Scalar>(&self, q: T) -> Result<SparseLu<T>> {
        let vals: Vec<T> = self
            .base
            .iter()
            .zip(&self.mass)
            .map(|(&b, &m)| T::from_f64(b) + q * T::from_f64(m))
            .collect();
        let before = crate::machine::rss_bytes().unwrap_or(0);
        crate::machine::allocated::warm_thread();
        let held_before = crate::machine::allocated::thread_net();
        let failed = |e: String| {
            if matches!(
                self.symbolic,
                Symbolic::Faer(_) | Symbolic::Supernodal { .. } | Symbolic::Multifrontal { .. }
            ) {
                Error::Numerical(format!(
                    "{}: LU factorization failed (singular matrix?): {e}",
                    self.name
                ))
            } else {
                Error::Numerical(format!("{} at the shift q = {q:?}: {e}", self.name))
            }
        };
        let lu = self.numeric(&self.symbolic, &vals).map_err(failed)?;
        let after = crate::machine::rss_bytes().unwrap_or(0);
        // the bytes this thread kept (the factors, not the scratch) where the
        // binary counts them; else the RSS growth, which measures the factor
        // while the allocator has nothing to reuse (the first factorization
        // of a pattern), so later ones take the largest size seen (every
        // shift of a pattern has about the same fill)
        let kept = held_before
            .zip(crate::machine::allocated::thread_net())
            .map(|(b, a)| (a - b).max(0) as usize);
        let k = usize::from(T::BYTES == 16);
        // (at least the values and indices of the matrix itself: with
        // several threads factoring, part of the factor is allocated on
        // threads that are not counted here)
        let floor = self.nnz() * (T::BYTES + 8) * 2;
        let bytes = match (&lu, kept) {
            // known exactly (and its storage may come from a dropped
            // factorization, which the allocator would not count)
            (Engine::Multifrontal { sym, .. }, _) => sym.factor_bytes(T::BYTES),
            // MUMPS's own figure (the rank holding the most)
            #[cfg(feature = "mumps")]
            (Engine::Mumps(l), _) => l.bytes,
            (_, Some(b)) => b.max(floor),
            (_, None) => {
                let mut seen = self.measured.lock().unwrap_or_else(|e| e.into_inner());
                seen[k] = seen[k]
                    .max(after.saturating_sub(before) as usize)
                    .max(floor);
                seen[k]
            }
        };
        Ok(SparseLu {
            lu,
            n: self.n(),
            bytes,
        })
    }

    /// The numeric factorization of `vals` with the analysis `symbolic`.
    fn numeric<T: Scalar>(
        &self,
        symbolic: &Symbolic,
        vals: &[T],
    ) -> std::result::Result<Engine<T>, String> {
        Ok(match symbolic {
            Symbolic::Multifrontal {
                plain,
                paired,
                general,
                zero_diagonal,
                stage,
                failures,
                choice,
            } => loop {
                let at = stage.load(AtomicOrdering::Relaxed);
                let mf = match at {
                    0 => Some(plain.clone()),
                    1 => paired
                        .get_or_init(|| {
                            let any = zero_diagonal.iter().any(|&z| z);
                            any.then(|| {
                                multifrontal::Symbolic::with_choice(
                                    &self.pat,
                                    Some(zero_diagonal),
                                    *choice,
                                )
                                .ok()
                            })
                            .flatten()
                            .map(Arc::new)
                        })
                        .clone(),
                    _ => {
                        let general = general.get_or_init(|| {
                            general_symbolic(&self.pat, general_ordering(self.n()), &[])
                                .map(Box::new)
                        });
                        return match general {
                            Ok(g) => self.numeric(g, vals),
                            Err(e) => Err(format!("symbolic LU failed: {e}")),
                        };
                    }
                };
                if let Some(mf) = mf {
                    match mf.factor(vals) {
                        Ok(num)
                            if num.backward_error(&mf, &self.pat, vals) <= BACKWARD_ERROR_MAX =>
                        {
                            return Ok(Engine::Multifrontal { num, sym: mf });
                        }
                        _ => {
                            failures.fetch_add(1, AtomicOrdering::Relaxed);
                            // this stage is left for good: what it keeps
                            // for its next factorization is of no use
                            mf.release_spare();
                        }
                    }
                }
                stage.fetch_max(at + 1, AtomicOrdering::Relaxed);
            },
            #[cfg(feature = "mumps")]
            Symbolic::Mumps(p) => Engine::Mumps(p.factor(vals)?),
            Symbolic::Faer(sym) => Engine::Faer(
                Lu::try_new_with_symbolic(sym.clone(), self.pat.faer_view(vals))
                    .map_err(|e| format!("{e:?}"))?,
            ),
            Symbolic::Supernodal {
                perm,
                symb,
                pat_t,
                t_map,
            } => {
                let n = self.n();
                let vals_t: Vec<T> = t_map.iter().map(|&k| vals[k]).collect();
                let params: Spec<PartialPivLuParams, T> = Default::default();
                let mut mem =
                    MemBuffer::try_new(supernodal::factorize_supernodal_numeric_lu_scratch::<
                        usize,
                        T,
                    >(symb, params))
                    .map_err(|_| "out of memory".to_string())?;
                let (mut rp, mut rpi) = (vec![0usize; n], vec![0usize; n]);
                let mut lu = SupernodalLu::<usize, T>::new();
                supernodal::factorize_supernodal_numeric_lu(
                    &mut rp,
                    &mut rpi,
                    &mut lu,
                    self.pat.faer_view(vals),
                    pat_t.faer_view(&vals_t),
                    PermRef::new_checked(&perm.0, &perm.1, n),
                    symb,
                    faer::get_global_parallelism(),
                    MemStack::new(&mut mem),
                    params,
                )
                .map_err(|e| format!("{e:?}"))?;
                Engine::Supernodal {
                    lu,
                    row_perm: (rp, rpi),
                    col_perm: perm.clone(),
                }
            }
        })
    }

    /// How many factorizations the multifrontal LU could not make (or made
    /// with a backward error above [`BACKWARD_ERROR_MAX`]) and left to the
    /// general LU; `None` when this pattern does not use it.
    pub fn multifrontal_failures(&self) -> Option<usize> {
        match &self.symbolic {
            Symbolic::Multifrontal { failures, .. } => Some(failures.load(AtomicOrdering::Relaxed)),
            _ => None,
        }
    }

    /// The engine this pattern factors with.
    pub fn engine(&self) -> String {
        match &self.symbolic {
            Symbolic::Multifrontal {
                stage,
                plain,
                paired,
                ..
            } => {
                let at = stage.load(AtomicOrdering::Relaxed);
                let paired_ordering = paired.get().and_then(|p| p.as_ref()).map(|p| p.ordering());
                match (at, plain.ordering(), paired_ordering) {
                    (0, "METIS", _) => "multifrontal LU on A + A^T (METIS nested dissection)",
                    (0, _, _) => "multifrontal LU on A + A^T (AMD)",
                    (1, _, Some("METIS")) => {
                        "multifrontal LU on A + A^T (METIS nested dissection, zero diagonals paired)"
                    }
                    (1, _, _) => "multifrontal LU on A + A^T (AMD, zero diagonals paired)",
                    _ => "general LU (the multifrontal one failed)",
                }
                .into()
            }
            #[cfg(feature = "mumps")]
            Symbolic::Mumps(_) => crate::algebra::mumps::describe(),
            Symbolic::Faer(_) => "faer LU (COLAMD)".into(),
            Symbolic::Supernodal { .. } => "faer supernodal LU (AMD of A^T A)".into(),
        }
    }
}

/// The fraction of off-diagonal entries of `a` whose mirror is an entry too.
pub fn pattern_symmetry(a: &Csc) -> f64 {
    let (mut off, mut mirrored) = (0usize, 0usize);
    for j in 0..a.ncols {
        for &i in a.col(j).0 {
            if i != j {
                off += 1;
                if a.col(i).0.binary_search(&j).is_ok() {
                    mirrored += 1;
                }
            }
        }
    }
    if off == 0 {
        1.0
    } else {
        mirrored as f64 / off as f64
    }
}

/// The general LU's ordering for a pattern of order `n`.
fn general_ordering(n: usize) -> Ordering {
    if n >= AMD_ATA_MIN_N {
        Ordering::AmdAta
    } else {
        Ordering::Colamd
    }
}

/// The analysis of `pb`'s pattern for `ordering`.
fn general_symbolic(
    pb: &Csc,
    ordering: Ordering,
    zero_diagonal: &[bool],
) -> std::result::Result<Symbolic, String> {
    Ok(match ordering {
        Ordering::Multifrontal | Ordering::MultifrontalAmd | Ordering::MultifrontalNd => {
            let choice = match ordering {
                Ordering::MultifrontalAmd => multifrontal::Choice::Amd,
                Ordering::MultifrontalNd => multifrontal::Choice::NestedDissection,
                _ => multifrontal::Choice::Auto,
            };
            // the plain analysis of a saddle point: AMD (METIS's order puts
            // pressures on zero pivots and its paired one is larger where AMD's
            // plain one works, e.g. the reactor's fine level: 356 against 161
            // MiB); the choice is made where the pairing is (stage 1)
            let plain_choice =
                if choice == multifrontal::Choice::Auto && zero_diagonal.contains(&true) {
                    multifrontal::Choice::Amd
                } else {
                    choice
                };
            match multifrontal::Symbolic::with_choice(pb, None, plain_choice) {
                Ok(mf) => Symbolic::Multifrontal {
                    plain: Arc::new(mf),
                    paired: OnceLock::new(),
                    general: OnceLock::new(),
                    zero_diagonal: zero_diagonal.to_vec(),
                    stage: AtomicUsize::new(0),
                    failures: AtomicUsize::new(0),
                    choice,
                },
                Err(_) => general_symbolic(pb, general_ordering(pb.nrows), zero_diagonal)?,
            }
        }
        #[cfg(feature = "mumps")]
        Ordering::Mumps => Symbolic::Mumps(Arc::new(crate::algebra::mumps::Pattern::new(pb)?)),
        #[cfg(not(feature = "mumps"))]
        Ordering::Mumps => return Err(MUMPS_MISSING.into()),
        Ordering::Colamd => {
            Symbolic::Faer(SymbolicLu::try_new(pb.symbolic()).map_err(|e| format!("{e:?}"))?)
        }
        Ordering::AmdAta | Ordering::AmdSym => {
            let perm = if ordering == Ordering::AmdAta {
                crate::algebra::ordering::amd_ata(pb)
            } else {
                crate::algebra::ordering::amd_sym(pb)
            };
            supernodal_symbolic(pb, perm)?
        }
    })
}

/// Symbolic supernodal LU of `a`'s pattern with the column ordering `(fwd, inv)`.
fn supernodal_symbolic(
    a: &Csc,
    (fwd, inv): (Vec<usize>, Vec<usize>),
) -> std::result::Result<Symbolic, String> {
    let n = a.nrows;
    // transpose of the pattern, with the map from its entries to a's values
    let mut count = vec![0usize; n + 1];
    for &i in &a.rowidx {
        count[i + 1] += 1;
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let colptr = count.clone();
    let mut next = count;
    let mut rowidx = vec![0usize; a.nnz()];
    let mut t_map = vec![0usize; a.nnz()];
    for j in 0..n {
        for k in a.colptr[j]..a.colptr[j + 1] {
            let i = a.rowidx[k];
            rowidx[next[i]] = j;
            t_map[next[i]] = k;
            next[i] += 1;
        }
    }
    let pat_t = Csc {
        nrows: n,
        ncols: n,
        colptr,
        rowidx,
        vals: vec![0.0; a.nnz()],
    };
    let req = StackReq::any_of(&[
        qr::col_etree_scratch::<usize>(n, n),
        qr::postorder_scratch::<usize>(n),
        qr::column_counts_aat_scratch::<usize>(n, n),
        supernodal::factorize_supernodal_symbolic_lu_scratch::<usize>(n, n),
    ]);
    let mut mem = MemBuffer::try_new(req).map_err(|_| "out of memory".to_string())?;
    let stack = MemStack::new(&mut mem);
    let perm = PermRef::new_checked(&fwd, &inv, n);
    let mut etree = vec![0usize; n];
    let mut post = vec![0usize; n];
    let mut counts = vec![0usize; n];
    let mut min_col = vec![0usize; n];
    {
        let et = qr::col_etree(a.symbolic(), Some(perm), &mut etree, stack);
        qr::postorder(&mut post, et, stack);
    }
    {
        let et = qr::col_etree(a.symbolic(), Some(perm), &mut etree, stack);
        qr::column_counts_ata(
            &mut counts,
            &mut min_col,
            pat_t.symbolic(),
            Some(perm),
            et,
            &post,
            stack,
        );
    }
    let et = qr::col_etree(a.symbolic(), Some(perm), &mut etree, stack);
    let symb = supernodal::factorize_supernodal_symbolic_lu::<usize>(
        a.symbolic(),
        Some(perm),
        &min_col,
        et,
        &counts,
        stack,
        SymbolicSupernodalParams::default(),
    )
    .map_err(|e| format!("{e:?}"))?;
    Ok(Symbolic::Supernodal {
        perm: Arc::new((fwd, inv)),
        symb: Arc::new(symb),
        pat_t,
        t_map,
    })
}

/// The numeric factorization of one engine.
enum Engine<T: Scalar> {
    Multifrontal {
        num: multifrontal::Numeric<T>,
        sym: Arc<multifrontal::Symbolic>,
    },
    Faer(Lu<usize, T>),
    #[cfg(feature = "mumps")]
    Mumps(crate::algebra::mumps::Lu<T>),
    Supernodal {
        lu: SupernodalLu<usize, T>,
        row_perm: (Vec<usize>, Vec<usize>),
        col_perm: Arc<(Vec<usize>, Vec<usize>)>,
    },
}

/// A numeric sparse LU factorization.
pub struct SparseLu<T: Scalar> {
    lu: Engine<T>,
    n: usize,
    /// Estimated memory held by the factorization.
    pub bytes: usize,
}

impl<T: Scalar> SparseLu<T> {
    /// Solve `F x = b` (`transpose = false`) or `F^T x = b` in place
    /// (plain transpose, no conjugation).
    pub fn solve_in_place(&self, transpose: bool, rhs: MatMut<'_, T>) {
        debug_assert_eq!(rhs.nrows(), self.n);
        match &self.lu {
            Engine::Multifrontal { num, sym } => sym.solve_in_place(num, transpose, rhs),
            #[cfg(feature = "mumps")]
            Engine::Mumps(lu) => lu.solve_in_place(transpose, rhs),
            Engine::Faer(lu) => {
                if transpose {
                    lu.solve_transpose_in_place_with_conj(Conj::No, rhs);
                } else {
                    lu.solve_in_place_with_conj(Conj::No, rhs);
                }
            }
            Engine::Supernodal {
                lu,
                row_perm,
                col_perm,
            } => {
                let n = self.n;
                let rp = PermRef::new_checked(&row_perm.0, &row_perm.1, n);
                let cp = PermRef::new_checked(&col_perm.0, &col_perm.1, n);
                let mut work = Mat::<T>::zeros(n, rhs.ncols());
                let par = faer::get_global_parallelism();
                if transpose {
                    lu.solve_transpose_in_place_with_conj(
                        rp,
                        cp,
                        Conj::No,
                        rhs,
                        par,
                        work.as_mut(),
                    );
                } else {
                    lu.solve_in_place_with_conj(rp, cp, Conj::No, rhs, par, work.as_mut());
                }
            }
        }
    }
}

/// A cache of factorizations keyed by shift, evicting the least recently used
/// entries once the sum of their sizes exceeds the budget.
pub struct FactorCache<F> {
    budget: usize,
    /// The budget as a plan: room for this many real factorizations (a
    /// complex one counts as its size), at least `floor` and at most `cap`
    /// bytes; `budget` follows the sizes seen.
    plan: Option<(f64, usize, usize)>,
    entries: HashMap<(u64, u64), (F, usize, u64)>,
    clock: u64,
    /// Bytes currently held.
    pub held: usize,
    /// Largest number of bytes held at once.
    pub peak: usize,
    /// Factorizations evicted for the budget.
    pub evictions: usize,
    /// Largest entry seen, real and complex (bytes): what the next one of
    /// its kind is expected to take.
    seen: [usize; 2],
    /// Expected size of a real factorization before one was made (from a
    /// factorization of the same pattern, e.g. the mass saddle point).
    estimate: usize,
    /// Bytes set aside for factorizations under way (on other threads).
    reserved: usize,
    /// The most the process's live allocations may reach
    /// ([`crate::machine::memory_ceiling_bytes`]); `None`: no ceiling.
    ceiling: Option<usize>,
    /// The process's live allocations now ([`crate::machine::allocated::live_bytes`]).
    live: fn() -> Option<usize>,
    /// Bytes set aside for work beside the cache (an inertia proof's
    /// factorization about to be allocated, [`FactorCache::set_aside`]).
    aside: usize,
    /// Of [`FactorCache::evictions`], those the budget alone would not
    /// have made: made for the machine's memory.
    pub evictions_for_memory: usize,
}

/// A complex factorization takes about this many times a real one of the
/// same pattern (values twice as large, and more fill from the complex
/// pivoting: 2.5 measured on the reactor's saddle point).
pub const COMPLEX_TO_REAL: f64 = 2.5;

/// How many more factorizations fit: real and complex (each counted alone).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Room {
    pub real: usize,
    pub complex: usize,
}

impl Room {
    /// No limit known.
    pub const UNBOUNDED: Room = Room {
        real: usize::MAX,
        complex: usize::MAX,
    };

    /// Room for `n` of the kind of `complex`.
    pub fn of(&self, complex: bool) -> usize {
        if complex {
            self.complex
        } else {
            self.real
        }
    }
}

impl<F> FactorCache<F> {
    pub fn new(budget: usize) -> Self {
        FactorCache {
            budget,
            plan: None,
            entries: HashMap::new(),
            clock: 0,
            held: 0,
            peak: 0,
            evictions: 0,
            seen: [0; 2],
            estimate: 0,
            reserved: 0,
            ceiling: crate::machine::memory_ceiling_bytes(),
            live: crate::machine::allocated::live_bytes,
            aside: 0,
            evictions_for_memory: 0,
        }
    }

    /// The same cache under another memory ceiling, with another probe of
    /// the process's live allocations (for tests).
    #[cfg(test)]
    fn with_machine(mut self, ceiling: Option<usize>, live: fn() -> Option<usize>) -> Self {
        self.ceiling = ceiling;
        self.live = live;
        self
    }

    /// The most `held + reserved` and the next factorization may reach: the
    /// budget and, below it where the process's live allocations are
    /// counted, what the machine's ceiling leaves beside everything else
    /// the process holds and has set aside. `fresh`: bytes of a new
    /// factorization already allocated (so among the live ones) but not yet
    /// held.
    fn limit(&self, fresh: usize) -> usize {
        let machine = match (self.ceiling, (self.live)()) {
            (Some(ceiling), Some(live)) => {
                let outside = live.saturating_sub(self.held + fresh) + self.aside;
                ceiling.saturating_sub(outside)
            }
            _ => usize::MAX,
        };
        self.budget.min(machine)
    }

    /// Evict the least recently used entries while `held + reserved +
    /// next` exceeds `limit`.
    fn evict_over(&mut self, next: usize, limit: usize) {
        while self.held + self.reserved + next > limit && !self.entries.is_empty() {
            if self.held + self.reserved + next <= self.budget {
                self.evictions_for_memory += 1;
            }
            self.evict_oldest();
        }
    }

    /// Set `bytes` of memory aside for work beside the cache that is about
    /// to allocate them (an inertia proof's `LDL^H`): entries are evicted
    /// until the machine's ceiling holds them, and none is admitted that
    /// would not leave them, until [`FactorCache::give_back`].
    pub fn set_aside(&mut self, bytes: usize) {
        self.aside += bytes;
        let limit = self.limit(0);
        self.evict_over(0, limit);
    }

    /// Give back bytes of [`FactorCache::set_aside`] (their work has
    /// allocated them, so the live count holds them now, or has ended).
    pub fn give_back(&mut self, bytes: usize) {
        self.aside = self.aside.saturating_sub(bytes);
    }

    /// A cache whose budget is room for `count` real factorizations of
    /// `estimate` bytes each (until one is measured), at least `floor` and
    /// at most `cap` bytes.
    pub fn planned(count: f64, floor: usize, cap: usize, estimate: usize) -> Self {
        let mut c = FactorCache::new(cap);
        c.plan = Some((count, floor, cap));
        c.estimate = estimate;
        c.replan();
        c
    }

    /// The budget in bytes (for a plan: from the sizes seen so far).
    pub fn budget(&self) -> usize {
        self.budget
    }

    /// Expected size of the next factorization of each kind.
    fn expected(&self) -> [usize; 2] {
        let real = match self.seen {
            [r, _] if r > 0 => r,
            [_, c] if c > 0 => (c as f64 / COMPLEX_TO_REAL) as usize,
            _ => self.estimate,
        };
        let complex = match self.seen[1] {
            c if c > 0 => c,
            _ => (real as f64 * COMPLEX_TO_REAL) as usize,
        };
        [real, complex]
    }

    /// A plan's budget from the real size expected now.
    fn replan(&mut self) {
        if let Some((count, floor, cap)) = self.plan {
            let [real, complex] = self.expected();
            if real > 0 {
                // never less than a complex factorization beside a real one
                let want = ((count * real as f64) as usize)
                    .max(complex + real)
                    .max(floor);
                // (a first estimate too large, e.g. from a complex
                // factorization first, shrinks the budget, but never below
                // what it has let the cache hold)
                self.budget = want.min(cap).max(self.peak);
            }
        }
    }

    /// How many more factorizations of each kind fit beside those held and
    /// under way, without evicting.
    pub fn room(&self) -> Room {
        let free = self.limit(0).saturating_sub(self.held + self.reserved);
        self.count_in(free)
    }

    /// How many factorizations of each kind fit in the whole budget (and
    /// beside the rest of the process, under the machine's ceiling).
    pub fn capacity(&self) -> Room {
        self.count_in(self.limit(0))
    }

    fn count_in(&self, bytes: usize) -> Room {
        let [r, c] = self.expected();
        let n = |e: usize| bytes.checked_div(e).unwrap_or(usize::MAX);
        Room {
            real: n(r),
            complex: n(c),
        }
    }

    /// Key of a shift; `q` and its conjugate share one factorization.
    pub fn key(q: c64) -> (u64, u64) {
        (q.re.to_bits(), q.im.abs().to_bits())
    }

    pub fn get(&mut self, key: (u64, u64)) -> Option<&F> {
        self.clock += 1;
        let c = self.clock;
        self.entries.get_mut(&key).map(|e| {
            e.2 = c;
            &e.0
        })
    }

    pub fn contains(&self, key: (u64, u64)) -> bool {
        self.entries.contains_key(&key)
    }

    /// The cached shifts (`Im >= 0`, the keys of [`FactorCache::key`]).
    pub fn shifts(&self) -> Vec<c64> {
        self.entries
            .keys()
            .map(|&(re, im)| c64::new(f64::from_bits(re), f64::from_bits(im)))
            .collect()
    }

    /// Before a factorization (`complex` or real): evict the least recently
    /// used entries until the size it is expected to take fits (the largest
    /// of its kind seen so far; a complex one about [`COMPLEX_TO_REAL`] times a
    /// real one)
    /// beside the factorizations under way, so the old ones are gone before
    /// the new one is allocated and the cache never holds more than its
    /// budget, nor more than the machine's ceiling leaves beside the rest
    /// of the process ([`crate::machine::MEMORY_CEILING`]; where even an
    /// empty cache would not leave it, the factorization goes ahead). Returns the bytes set aside (give them back to
    /// [`FactorCache::insert`] or [`FactorCache::release`]), or `None` when
    /// only the end of a factorization under way can make room. A budget
    /// smaller than that size is refused.
    pub fn make_room(&mut self, complex: bool) -> std::result::Result<Option<usize>, String> {
        let expected = self.expected()[usize::from(complex)];
        self.fits(expected)?;
        let limit = self.limit(0);
        self.evict_over(expected, limit);
        if self.reserved > 0 && self.held + self.reserved + expected > limit {
            return Ok(None);
        }
        self.reserved += expected;
        Ok(Some(expected))
    }

    /// Give back bytes set aside by [`FactorCache::make_room`] for a
    /// factorization that failed.
    pub fn release(&mut self, reservation: usize) {
        self.reserved = self.reserved.saturating_sub(reservation);
    }

    fn evict_oldest(&mut self) {
        let oldest = self
            .entries
            .iter()
            .min_by_key(|(_, e)| e.2)
            .map(|(k, _)| *k);
        if let Some((_, b, _)) = oldest.and_then(|k| self.entries.remove(&k)) {
            self.held -= b;
            self.evictions += 1;
        }
    }

    /// The budget error for a factorization of `bytes` that cannot fit even
    /// in an empty cache.
    fn fits(&self, bytes: usize) -> std::result::Result<(), String> {
        if bytes <= self.budget {
            return Ok(());
        }
        let mib = |b: usize| b as f64 / 1048576.0;
        Err(format!(
            "--memory-budget {:.0} MiB is smaller than one factorization of this system ({:.0} MiB): give at least {:.0} MiB (a few times that to keep the shifts' factorizations)",
            mib(self.budget),
            mib(bytes),
            mib(bytes)
        ))
    }

    /// Insert a factorization of `bytes` (`complex` or real) made in the
    /// room `reservation` set aside for it, evicting old entries while over
    /// budget; refused when it alone exceeds the budget.
    pub fn insert(
        &mut self,
        key: (u64, u64),
        f: F,
        bytes: usize,
        complex: bool,
        reservation: usize,
    ) -> std::result::Result<(), String> {
        self.release(reservation);
        let k = usize::from(complex);
        self.seen[k] = self.seen[k].max(bytes);
        self.replan();
        self.fits(bytes)?;
        let limit = self.limit(bytes);
        self.evict_over(bytes, limit);
        self.clock += 1;
        self.held += bytes;
        self.peak = self.peak.max(self.held);
        self.entries.insert(key, (f, bytes, self.clock));
        Ok(())
    }

    pub fn clear(&mut self) {
        self.entries.clear();
        self.held = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::synthetic::Synthetic;

    /// The three engines solve the shifted saddle point `[[Az^T + q Mz, G],
    /// [G^T, 0]]` of a synthetic flow, real and complex, plain and transposed,
    /// to the same solution with a small residual; the multifrontal one
    /// without falling back.
    #[test]
    fn engines_agree_on_a_saddle_point() {
        let b = Synthetic {
            nx: 30,
            ny: 20,
            concentration: false,
            ..Default::default()
        }
        .bundle();
        let g = b.g.clone().unwrap();
        let (nv, np) = (b.mz.nrows, g.ncols);
        let n = nv + np;
        let (azt, gt) = (b.az.transpose(), g.transpose());
        let base = [(0, 0, &azt), (0, nv, &g), (nv, 0, &gt)];
        let mass = [(0, 0, &b.mz)];
        let pats: Vec<ShiftedPattern> =
            [Ordering::Colamd, Ordering::AmdAta, Ordering::Multifrontal]
                .into_iter()
                .map(|o| ShiftedPattern::with_ordering("test", n, &base, &mass, o).unwrap())
                .collect();
        // the shifted matrix itself, for residuals
        let q = c64::new(-0.7, 2.5);
        let full = |q: c64, transpose: bool, x: &Mat<c64>| -> Mat<c64> {
            let mut y = Mat::<c64>::zeros(n, x.ncols());
            for (r0, c0, m, w) in base
                .iter()
                .map(|&(r, c, m)| (r, c, m, c64::new(1.0, 0.0)))
                .chain(mass.iter().map(|&(r, c, m)| (r, c, m, q)))
            {
                for j in 0..m.ncols {
                    let (ri, vi) = m.col(j);
                    for (&i, &v) in ri.iter().zip(vi) {
                        let (row, col) = if transpose {
                            (c0 + j, r0 + i)
                        } else {
                            (r0 + i, c0 + j)
                        };
                        for c in 0..x.ncols() {
                            let add = w * c64::new(v, 0.0) * x[(col, c)];
                            y[(row, c)] += add;
                        }
                    }
                }
            }
            y
        };
        let rhs = Mat::<c64>::from_fn(n, 2, |i, j| {
            c64::new((i % 5) as f64 - 2.0, (j + i % 3) as f64)
        });
        for transpose in [false, true] {
            let mut sols = Vec::new();
            for p in &pats {
                let lu = p.factor(q).unwrap();
                let mut x = rhs.clone();
                lu.solve_in_place(transpose, x.as_mut());
                let r = full(q, transpose, &x) - &rhs;
                assert!(
                    r.norm_l2() < 1e-9 * rhs.norm_l2(),
                    "residual {:.1e}",
                    r.norm_l2()
                );
                sols.push(x);
            }
            for other in &sols[1..] {
                let d = (&sols[0] - other).norm_l2() / sols[0].norm_l2();
                assert!(
                    d < 1e-9,
                    "engines differ by {d:.1e} (transpose {transpose})"
                );
            }
        }
        // (a marker-and-cell grid: plain minimum degree takes a pressure
        // first, on a zero pivot; the paired ordering factors it)
        assert_eq!(
            pats[2].engine(),
            "multifrontal LU on A + A^T (AMD, zero diagonals paired)"
        );
        assert_eq!(pats[2].multifrontal_failures(), Some(1));
        // a real shift through the same symbolic analysis
        let lu = pats[1].factor(-1.3f64).unwrap();
        let mut x = Mat::<f64>::from_fn(n, 1, |i, _| (i % 7) as f64);
        let x0 = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(x[(i, 0)], 0.0));
        lu.solve_in_place(true, x.as_mut());
        let xc = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(x[(i, 0)], 0.0));
        let r = full(c64::new(-1.3, 0.0), true, &xc) - &x0;
        assert!(
            r.norm_l2() < 1e-9 * x0.norm_l2(),
            "real residual {:.1e}",
            r.norm_l2()
        );
    }

    /// Where pivoting inside the fronts cannot work (`P + P^T / 2` for a
    /// cyclic permutation `P`: every diagonal entry zero, none to pair with),
    /// the multifrontal LU fails and the general LU takes over, with the
    /// same solution.
    #[test]
    fn multifrontal_falls_back_to_the_general_lu() {
        let n = 61;
        let rows: Vec<usize> = (0..n).map(|j| (j + 1) % n).chain(0..n).collect();
        let cols: Vec<usize> = (0..n).chain((0..n).map(|j| (j + 1) % n)).collect();
        let vals: Vec<f64> = (0..2 * n)
            .map(|j| {
                if j < n {
                    1.0 + j as f64 / n as f64
                } else {
                    0.5
                }
            })
            .collect();
        let p = Csc::from_triplets(n, n, &rows, &cols, &vals);
        assert!(multifrontal::Symbolic::new(&p, None)
            .unwrap()
            .factor(&p.vals)
            .is_err());
        let pat =
            ShiftedPattern::with_ordering("cycle", n, &[(0, 0, &p)], &[], Ordering::Multifrontal)
                .unwrap();
        let lu = pat.factor(0.0f64).unwrap();
        // (both orderings of the multifrontal LU failed)
        assert_eq!(pat.multifrontal_failures(), Some(2));
        assert_eq!(pat.engine(), "general LU (the multifrontal one failed)");
        let b = Mat::<f64>::from_fn(n, 1, |i, _| i as f64 - 7.0);
        for transpose in [false, true] {
            let mut x = b.clone();
            lu.solve_in_place(transpose, x.as_mut());
            let r = p.mul(transpose, x.as_ref()) - &b;
            assert!(
                r.norm_l2() < 1e-12 * b.norm_l2(),
                "transpose {transpose}: {:.1e}",
                r.norm_l2()
            );
        }
    }

    /// A planned budget follows the sizes seen: room for `count` real
    /// factorizations, a complex one counting its size, within the cap.
    #[test]
    fn planned_budget_follows_the_sizes_seen() {
        let mut c: FactorCache<()> = FactorCache::planned(4.0, 0, 1000, 50);
        assert_eq!(c.budget(), 200);
        assert_eq!(
            c.capacity(),
            Room {
                real: 4,
                complex: 1
            }
        );
        let r = c.make_room(false).unwrap().unwrap();
        c.insert((1, 0), (), 100, false, r).unwrap();
        // measured 100 bytes: the budget is 4 of them
        assert_eq!(c.budget(), 400);
        assert_eq!(
            c.room(),
            Room {
                real: 3,
                complex: 1
            }
        );
        let r = c.make_room(true).unwrap().unwrap();
        assert_eq!(r, 250);
        c.insert((2, 0), (), 250, true, r).unwrap();
        assert_eq!(
            c.room(),
            Room {
                real: 0,
                complex: 0
            }
        );
        // a third one evicts the oldest and stays within the budget
        let r = c.make_room(false).unwrap().unwrap();
        c.insert((3, 0), (), 100, false, r).unwrap();
        assert_eq!(c.evictions, 1);
        assert!(c.held <= c.budget());
        // the cap holds
        let c: FactorCache<()> = FactorCache::planned(100.0, 0, 1000, 50);
        assert_eq!(c.budget(), 1000);
        // and the floor
        let c: FactorCache<()> = FactorCache::planned(2.0, 600, 1000, 50);
        assert_eq!(c.budget(), 600);
    }

    /// The process's live allocations of the test below.
    static LIVE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

    fn live() -> Option<usize> {
        Some(LIVE.load(std::sync::atomic::Ordering::Relaxed))
    }

    /// Under the machine's ceiling the cache holds only what the rest of
    /// the process leaves, whatever its budget: it evicts (and counts
    /// those evictions as the memory's), plans with the smaller room, makes
    /// room for work set aside beside it and gives it back after.
    #[test]
    fn the_machine_ceiling_bounds_the_cache_beside_the_rest_of_the_process() {
        use std::sync::atomic::Ordering::Relaxed;
        // a budget of ten factorizations of 100 bytes; the ceiling leaves
        // 600 bytes, of which 200 are held outside the cache
        let mut c: FactorCache<()> = FactorCache::new(1000).with_machine(Some(600), live);
        let outside = 200;
        LIVE.store(outside, Relaxed);
        for k in 0..6u64 {
            let r = c.make_room(false).unwrap().unwrap();
            // the factorization allocates: the live count holds it now
            LIVE.store(outside + c.held + 100, Relaxed);
            c.insert((k, 0), (), 100, false, r).unwrap();
            LIVE.store(outside + c.held, Relaxed);
            assert!(c.held <= 400, "step {k}: {} bytes held", c.held);
        }
        assert_eq!(c.held, 400);
        assert_eq!((c.evictions, c.evictions_for_memory), (2, 2));
        assert_eq!(
            c.room(),
            Room {
                real: 0,
                complex: 0
            }
        );
        assert_eq!(c.capacity().real, 4);
        // the rest of the process grows: the cache plans with less
        LIVE.store(outside + 100 + c.held, Relaxed);
        assert_eq!(c.capacity().real, 3);
        LIVE.store(outside + c.held, Relaxed);
        // work beside it sets 150 bytes aside: two entries go at once
        c.set_aside(150);
        LIVE.store(outside + c.held, Relaxed);
        assert_eq!(c.held, 200);
        assert_eq!(c.evictions_for_memory, 4);
        // the work has allocated them and given the reservation back
        LIVE.store(outside + 150 + c.held, Relaxed);
        c.give_back(150);
        assert_eq!(c.room().real, 0);
        // and ended: room for two again
        LIVE.store(outside + c.held, Relaxed);
        assert_eq!(c.room().real, 2);
        // without a ceiling (or a count of live bytes) only the budget holds
        let mut c: FactorCache<()> = FactorCache::new(1000).with_machine(None, live);
        for k in 0..10u64 {
            let r = c.make_room(false).unwrap().unwrap();
            c.insert((k, 0), (), 100, false, r).unwrap();
        }
        assert_eq!((c.held, c.evictions), (1000, 0));
    }
}
