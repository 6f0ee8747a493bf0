//! The distributed back end: sparse LU factorizations and solves on MUMPS
//! (real `dmumps`, complex `zmumps`) over MPI, feature `mumps`.
//!
//! Rank 0 runs the algorithms and owns every matrix, right-hand side and
//! solution (MUMPS's centralized input and output); the other ranks call
//! [`start`], which returns [`Role::Worker`] after they have taken part in
//! every MUMPS call rank 0 made, until rank 0 calls [`finish`]. The MPI glue
//! is `mumps/shim.c` (compiled against the installed MUMPS headers); the
//! announcement of each collective call is one `MPI_Bcast`.
//!
//! One MUMPS instance holds one numeric factorization, so each cached shift
//! is an instance of its own. The fill-reducing ordering MUMPS computes at
//! the first analysis of a pattern is kept and given to the analyses of the
//! later shifts (`ICNTL(7) = 1`), so a pattern is ordered once; MUMPS's
//! remaining symbolic work (its tree and mapping) is redone per instance.
//! The memory a factorization holds is MUMPS's own figure, `INFOG(18)`: the
//! workspace allocated at factorization on the rank that holds the most.
//!
//! The MPI state is the process's (MPI_COMM_WORLD, initialized once): the
//! session here is process-wide for that reason, and every call on rank 0
//! goes through one lock, so MUMPS sees its calls in one order on all ranks
//! (threads factor and solve one at a time: MPI_THREAD_SERIALIZED).

use crate::algebra::scalar::Scalar;
use crate::algebra::sparse::Csc;
use faer::MatMut;
use std::marker::PhantomData;
use std::os::raw::{c_char, c_int};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

extern "C" {
    fn flq_mpi_init(rank: *mut c_int, size: *mut c_int) -> c_int;
    fn flq_mpi_finalize();
    fn flq_mpi_abort(code: c_int);
    fn flq_worker();
    fn flq_quit();
    fn flq_new(id: c_int, complex: c_int) -> c_int;
    fn flq_free(id: c_int);
    fn flq_get_control(id: c_int, icntl: *mut c_int, cntl: *mut f64);
    fn flq_job(
        id: c_int,
        job: c_int,
        icntl: *const c_int,
        cntl: *const f64,
        ooc: *const c_char,
    ) -> c_int;
    fn flq_set_matrix(
        id: c_int,
        n: c_int,
        nnz: i64,
        irn: *mut c_int,
        jcn: *mut c_int,
        a: *mut f64,
        perm_in: *mut c_int,
    );
    fn flq_set_rhs(id: c_int, rhs: *mut f64, nrhs: c_int, lrhs: c_int);
    fn flq_get_info(id: c_int, info: *mut c_int, infog: *mut c_int, rinfog: *mut f64);
    fn flq_get_sym_perm(id: c_int, n: c_int, out: *mut c_int) -> c_int;
    fn flq_version(id: c_int, out: *mut c_char, len: c_int);
    fn flq_int_size() -> c_int;
}

/// What this process is in the MPI run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Rank 0 of `ranks`: runs the algorithms.
    Host { ranks: usize },
    /// Another rank: it has served rank 0 until the end and must now exit.
    Worker,
}

/// Options of the back end, set by the host before its first factorization.
#[derive(Clone, Debug, Default)]
pub struct Config {
    /// Out-of-core factors in this directory (`ICNTL(22) = 1`).
    pub ooc_dir: Option<String>,
    /// The workspace relaxation `ICNTL(14)` (per cent) of the first attempt
    /// (MUMPS's default 20 where `None`); a factorization that runs out of
    /// workspace is retried with twice as much, up to [`WORKSPACE_RETRIES`]
    /// times.
    pub workspace_percent: Option<i32>,
    /// At most this many MB (10^6 bytes) of working memory per rank
    /// (`ICNTL(23)`; MUMPS's own estimate where `None`).
    pub memory_mb: Option<i32>,
    /// Further MUMPS controls `(i, value)`: `ICNTL(i) = value`, applied last
    /// (`FLOWLQR_MUMPS_ICNTL="7=5,14=40"`, see [`icntl_from_env`]).
    pub icntl: Vec<(usize, i32)>,
}

/// The controls of `FLOWLQR_MUMPS_ICNTL` (`i=value` pairs separated by
/// commas, `1 <= i <= 60`), for experiments with MUMPS's own options (its
/// ordering `ICNTL(7)`, the analysis `ICNTL(28)`, ...). Those that steer
/// MUMPS's input and output (`ICNTL(5)`, `(18)`, `(20)`, `(21)`) and its
/// printing (`(1)`-`(4)`) are refused.
pub fn icntl_from_env() -> Result<Vec<(usize, i32)>, String> {
    let Ok(s) = std::env::var("FLOWLQR_MUMPS_ICNTL") else {
        return Ok(Vec::new());
    };
    s.split(',')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            let bad = || format!("FLOWLQR_MUMPS_ICNTL: cannot read '{p}' (i=value, 1 <= i <= 60)");
            let (i, v) = p.split_once('=').ok_or_else(bad)?;
            let i: usize = i.trim().parse().map_err(|_| bad())?;
            let v: i32 = v.trim().parse().map_err(|_| bad())?;
            if !(1..=60).contains(&i) {
                return Err(bad());
            }
            if matches!(i, 1..=5 | 18 | 20 | 21) {
                return Err(format!(
                    "FLOWLQR_MUMPS_ICNTL: ICNTL({i}) is set by flowlqr (input, output and printing)"
                ));
            }
            Ok((i, v))
        })
        .collect()
}

/// How often a factorization whose workspace was too small is retried
/// (each time with twice `ICNTL(14)`), as MUMPS's guide recommends.
pub const WORKSPACE_RETRIES: usize = 4;

struct Session {
    ranks: usize,
    config: Mutex<Config>,
    /// The lock of every MUMPS call, with the instance numbers in use.
    calls: Mutex<Ids>,
    version: OnceLock<String>,
}

#[derive(Default)]
struct Ids {
    next: c_int,
    free: Vec<c_int>,
}

impl Ids {
    fn take(&mut self) -> c_int {
        self.free.pop().unwrap_or_else(|| {
            self.next += 1;
            self.next - 1
        })
    }
}

static SESSION: OnceLock<Session> = OnceLock::new();
static FINISHED: AtomicBool = AtomicBool::new(false);

/// Initialize MPI (once per process). On rank 0, returns `Host`; on every
/// other rank, serves rank 0's MUMPS calls until it finishes, finalizes MPI
/// and returns `Worker` (the caller then exits with 0).
pub fn start() -> Result<Role, String> {
    if let Some(s) = SESSION.get() {
        return Ok(Role::Host { ranks: s.ranks });
    }
    // SAFETY: plain C calls; the shim checks whether MPI is initialized.
    unsafe {
        if flq_int_size() != std::mem::size_of::<c_int>() as c_int {
            return Err(
                "this MUMPS was built with 64-bit integers (MUMPS_INT); build flowlqr against a 32-bit-integer MUMPS"
                    .into(),
            );
        }
        let (mut rank, mut size) = (0, 0);
        let provided = flq_mpi_init(&mut rank, &mut size);
        if provided < 0 {
            return Err("MPI_Init_thread failed".into());
        }
        // MPI_THREAD_SERIALIZED is 2 in both Open MPI and MPICH
        if provided < 2 && size > 1 {
            flq_mpi_finalize();
            return Err(format!(
                "this MPI provides thread level {provided}; the MUMPS back end needs MPI_THREAD_SERIALIZED"
            ));
        }
        if rank != 0 {
            flq_worker();
            flq_mpi_finalize();
            return Ok(Role::Worker);
        }
        let _ = SESSION.set(Session {
            ranks: size.max(1) as usize,
            config: Mutex::new(Config::default()),
            calls: Mutex::new(Ids::default()),
            version: OnceLock::new(),
        });
        Ok(Role::Host {
            ranks: size.max(1) as usize,
        })
    }
}

/// Rank 0: release the other ranks and finalize MPI (idempotent; nothing
/// when the back end was not started). Factorizations dropped after it are
/// not freed in MUMPS (the process is ending).
pub fn finish() {
    if let Some(s) = SESSION.get() {
        let _g = s.calls.lock().unwrap_or_else(|e| e.into_inner());
        if !FINISHED.swap(true, Ordering::SeqCst) {
            // SAFETY: rank 0, all ranks wait in flq_worker's broadcast.
            unsafe {
                flq_quit();
                flq_mpi_finalize();
            }
        }
    }
}

/// End every rank at once (a failure on rank 0 that leaves no clean way out,
/// e.g. a panic).
pub fn abort(code: i32) {
    if SESSION.get().is_some() && !FINISHED.load(Ordering::SeqCst) {
        // SAFETY: MPI is initialized.
        unsafe { flq_mpi_abort(code) }
    }
}

/// The number of ranks, where the back end runs.
pub fn ranks() -> Option<usize> {
    SESSION.get().map(|s| s.ranks)
}

/// Set the options of the back end (rank 0).
pub fn configure(config: Config) {
    if let Some(s) = SESSION.get() {
        *s.config.lock().unwrap_or_else(|e| e.into_inner()) = config;
    }
}

/// The engine line of the report: MUMPS's version and the ranks.
pub fn describe() -> String {
    match SESSION.get() {
        Some(s) => {
            let v = s.version.get().map(|v| format!(" {v}")).unwrap_or_default();
            let r = s.ranks;
            format!(
                "MUMPS{v} over MPI ({r} rank{})",
                if r == 1 { "" } else { "s" }
            )
        }
        None => "MUMPS (not started)".into(),
    }
}

fn session() -> Result<&'static Session, String> {
    SESSION.get().ok_or_else(|| {
        "the MUMPS back end is not started (solve starts it for --lu mumps)".to_string()
    })
}

/// The pattern of a matrix in MUMPS's coordinate form (1-based), and the
/// ordering found at its first analysis.
pub struct Pattern {
    n: usize,
    coords: Arc<(Vec<c_int>, Vec<c_int>)>,
    perm: OnceLock<Vec<c_int>>,
}

/// MUMPS's `INFOG` / `INFO` after a call, and what they say.
struct Status {
    info: [c_int; 80],
    infog: [c_int; 80],
    rinfog: [f64; 40],
}

impl Status {
    fn of(id: c_int) -> Status {
        let mut s = Status {
            info: [0; 80],
            infog: [0; 80],
            rinfog: [0.0; 40],
        };
        // SAFETY: the arrays have the sizes the shim copies.
        unsafe {
            flq_get_info(
                id,
                s.info.as_mut_ptr(),
                s.infog.as_mut_ptr(),
                s.rinfog.as_mut_ptr(),
            )
        };
        s
    }

    /// MB (10^6 bytes) as MUMPS gives sizes: `v` MB, or `-v` million MB.
    fn megabytes(v: c_int) -> f64 {
        if v < 0 {
            -(v as f64) * 1e6
        } else {
            v as f64
        }
    }

    /// A one-line description of a failed call (`INFOG(1) < 0`), with what
    /// to change.
    /// `entry`: bytes of one matrix entry (8 real, 16 complex), MUMPS's
    /// unit of workspace sizes.
    fn error(&self, step: &str, entry: usize) -> String {
        let (code, info2) = (self.infog[0], self.infog[1]);
        // a size in entries: INFO(2), or -INFO(2) millions of them
        let size = |v: c_int| {
            let entries = if v < 0 { -(v as f64) * 1e6 } else { v as f64 };
            format!("{:.1} MB", entries * entry as f64 / 1e6)
        };
        let what = match code {
            -5 | -13 => format!(
                "not enough memory: MUMPS could not allocate {} (give the run more memory, more ranks, or --mumps-ooc DIR)",
                size(info2)
            ),
            -6 | -10 => "the matrix is singular (structurally or numerically): a shift on an eigenvalue, or a bundle whose G lacks full column rank".into(),
            -19 => format!(
                "the working memory per rank allowed (--mumps-memory) is too small: MUMPS needs {} more on a rank (allow more, use more ranks, or --mumps-ooc DIR)",
                size(info2)
            ),
            -7 => "MUMPS could not allocate an integer array (give the run more memory)".into(),
            -8 | -9 | -14 | -15 | -17 | -20 => format!(
                "MUMPS's workspace was too small (INFOG(1) = {code}, INFOG(2) = {info2}) after {WORKSPACE_RETRIES} retries with twice the relaxation each; give --mumps-workspace more per cent"
            ),
            -11 | -12 => "internal workspace for the solve too small".into(),
            -16 => format!("N is out of range (INFOG(2) = {info2})"),
            -22 => "an array given to MUMPS was not associated (a bug: please report it)".into(),
            -39..=-36 => format!("no factors kept in this MUMPS instance (INFOG(1) = {code})"),
            -90 | -91 => "out-of-core: a file of the factors could not be opened or written in --mumps-ooc DIR".into(),
            _ if (-60..=-40).contains(&code) => format!("MUMPS error {code} (INFOG(2) = {info2}) in its ordering or analysis (see the MUMPS users' guide, section 'Error diagnostics')"),
            _ => format!("MUMPS error {code} (INFOG(2) = {info2}; see the MUMPS users' guide, section 'Error diagnostics')"),
        };
        format!("MUMPS {step}: {what}")
    }

    fn workspace_too_small(&self) -> bool {
        matches!(self.infog[0], -8 | -9 | -14 | -15 | -17 | -20)
    }
}

/// One MUMPS instance on all ranks, holding one factorization; freed by
/// [`Ids::release`] under the lock (never by a Drop that would take the lock
/// again).
struct Instance {
    id: c_int,
}

impl Ids {
    /// Free the instance on all ranks (the caller holds the lock).
    fn release(&mut self, inst: &Instance) {
        if !FINISHED.load(Ordering::SeqCst) {
            // SAFETY: the instance exists on all ranks; under the lock.
            unsafe { flq_free(inst.id) };
            self.free.push(inst.id);
        }
    }
}

impl<T: Scalar> Drop for Lu<T> {
    fn drop(&mut self) {
        if let Ok(s) = session() {
            s.calls
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .release(&self.inst);
        }
    }
}

/// A numeric factorization on MUMPS.
pub struct Lu<T: Scalar> {
    inst: Instance,
    n: usize,
    /// The memory MUMPS holds for it (bytes, the rank with the most:
    /// `INFOG(18)`).
    pub bytes: usize,
    /// The same summed over all ranks (`INFOG(19)`).
    pub bytes_all_ranks: usize,
    /// Seconds of MUMPS's analysis and of its numeric factorization.
    pub seconds: (f64, f64),
    /// The matrix's values and coordinates, kept while the factors live
    /// (MUMPS keeps pointers to them).
    _vals: Vec<T>,
    _coords: Arc<(Vec<c_int>, Vec<c_int>)>,
    _t: PhantomData<T>,
}

/// The controls every call gets: no MUMPS printing (errors come back as
/// one-line messages), centralized matrix and dense centralized RHS.
fn controls(id: c_int, config: &Config) -> ([c_int; 60], [f64; 15]) {
    let mut icntl = [0; 60];
    let mut cntl = [0.0; 15];
    // SAFETY: the arrays have the sizes the shim copies.
    unsafe { flq_get_control(id, icntl.as_mut_ptr(), cntl.as_mut_ptr()) };
    icntl[0] = -1; // error messages
    icntl[1] = -1; // diagnostics
    icntl[2] = -1; // global information
    icntl[3] = 0; // verbosity
    icntl[17] = 0; // ICNTL(18): centralized matrix on the host
    icntl[19] = 0; // ICNTL(20): dense RHS
    icntl[20] = 0; // ICNTL(21): centralized solution
                   // ICNTL(6) = 0: no maximum-transversal column permutation. The saddle
                   // points' pattern is symmetric and their zero diagonals are left to
                   // MUMPS's delayed pivoting; the permutation MUMPS's automatic choice
                   // applies made the 3-D factors larger and worse spread over ranks (DFG
                   // 3-D coarse, n = 70 009: 818 against 848 MB on one rank, 149 against
                   // 198 MB per rank on 8, measured 2026-12-20)
    icntl[5] = 0;
    if let Some(p) = config.workspace_percent {
        icntl[13] = p;
    }
    if let Some(mb) = config.memory_mb {
        icntl[22] = mb;
    }
    if config.ooc_dir.is_some() {
        icntl[21] = 1; // ICNTL(22): out-of-core
    }
    for &(i, v) in &config.icntl {
        icntl[i - 1] = v;
    }
    (icntl, cntl)
}

fn ooc_c(config: &Config) -> Vec<c_char> {
    let mut v: Vec<c_char> = config
        .ooc_dir
        .as_deref()
        .unwrap_or("")
        .bytes()
        .take(255)
        .map(|b| b as c_char)
        .collect();
    v.push(0);
    v
}

impl Pattern {
    /// The pattern of `a` (its values are not used).
    pub fn new(a: &Csc) -> Result<Pattern, String> {
        session()?;
        if a.nrows > c_int::MAX as usize {
            return Err(format!(
                "n = {} is too large for MUMPS's 32-bit integers",
                a.nrows
            ));
        }
        let (mut irn, mut jcn) = (Vec::with_capacity(a.nnz()), Vec::with_capacity(a.nnz()));
        for j in 0..a.ncols {
            for &i in a.col(j).0 {
                irn.push(i as c_int + 1);
                jcn.push(j as c_int + 1);
            }
        }
        Ok(Pattern {
            n: a.nrows,
            coords: Arc::new((irn, jcn)),
            perm: OnceLock::new(),
        })
    }

    /// Analysis (with the pattern's ordering where it has one) and numeric
    /// factorization of the matrix with these values (in the pattern's
    /// column-major order).
    pub fn factor<T: Scalar>(&self, vals: &[T]) -> Result<Lu<T>, String> {
        let s = session()?;
        let config = s.config.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let mut ids = s.calls.lock().unwrap_or_else(|e| e.into_inner());
        if FINISHED.load(Ordering::SeqCst) {
            return Err("the MUMPS back end has finished".into());
        }
        let complex = T::BYTES == 16;
        let id = ids.take();
        // SAFETY: rank 0 under the lock; the other ranks follow the broadcast.
        let code = unsafe { flq_new(id, complex as c_int) };
        let inst = Instance { id };
        let failed = |ids: &mut Ids, step: &str| {
            let e = Status::of(id).error(step, T::BYTES);
            ids.release(&inst);
            Err(e)
        };
        if code < 0 {
            return failed(&mut ids, "initialization");
        }
        if s.version.get().is_none() {
            let mut buf = [0 as c_char; 40];
            // SAFETY: buf has the length given.
            unsafe { flq_version(id, buf.as_mut_ptr(), buf.len() as c_int) };
            let v: String = buf
                .iter()
                .take_while(|&&c| c != 0)
                .map(|&c| c as u8 as char)
                .collect();
            let _ = s.version.set(v.trim().to_string());
        }
        let mut vals = vals.to_vec();
        let coords = self.coords.clone();
        let (mut icntl, cntl) = controls(id, &config);
        let ooc = ooc_c(&config);
        let mut perm = self.perm.get().cloned();
        if perm.is_some() {
            icntl[6] = 1; // ICNTL(7): the ordering given in PERM_IN
        }
        // SAFETY: the arrays outlive the instance (kept in the Lu); MUMPS
        // only reads them.
        unsafe {
            flq_set_matrix(
                id,
                self.n as c_int,
                coords.0.len() as i64,
                coords.0.as_ptr() as *mut c_int,
                coords.1.as_ptr() as *mut c_int,
                vals.as_mut_ptr() as *mut f64,
                perm.as_mut()
                    .map_or(std::ptr::null_mut(), |p| p.as_mut_ptr()),
            );
        }
        let t = std::time::Instant::now();
        // SAFETY: as above.
        if unsafe { flq_job(id, 1, icntl.as_ptr(), cntl.as_ptr(), ooc.as_ptr()) } < 0 {
            return failed(&mut ids, "analysis");
        }
        let analysis = t.elapsed().as_secs_f64();
        if self.perm.get().is_none() {
            let mut p = vec![0 as c_int; self.n];
            // SAFETY: p has n entries.
            if unsafe { flq_get_sym_perm(id, self.n as c_int, p.as_mut_ptr()) } == 0 {
                // MUMPS's SYM_PERM(i) is the position of unknown i; PERM_IN
                // takes the same form
                let _ = self.perm.set(p);
            }
        }
        let t = std::time::Instant::now();
        let mut tries = 0;
        loop {
            // SAFETY: as above.
            let code = unsafe { flq_job(id, 2, icntl.as_ptr(), cntl.as_ptr(), ooc.as_ptr()) };
            if code >= 0 {
                break;
            }
            if Status::of(id).workspace_too_small() && tries < WORKSPACE_RETRIES {
                tries += 1;
                icntl[13] = (icntl[13].max(5)) * 2;
                continue;
            }
            return failed(&mut ids, "factorization");
        }
        let numeric = t.elapsed().as_secs_f64();
        let st = Status::of(id);
        let mb = |v: c_int| (Status::megabytes(v) * 1e6) as usize;
        drop(ids);
        Ok(Lu {
            inst,
            n: self.n,
            bytes: mb(st.infog[17]),
            bytes_all_ranks: mb(st.infog[18]),
            seconds: (analysis, numeric),
            _vals: vals,
            _coords: coords,
            _t: PhantomData,
        })
    }
}

impl<T: Scalar> Lu<T> {
    /// Solve `F x = b` or `F^T x = b` (plain transpose) for all columns of
    /// `rhs` at once. A failed solve leaves NaN in `rhs` (which the callers'
    /// finiteness checks turn into an error naming the shift) and says why
    /// on stderr.
    pub fn solve_in_place(&self, transpose: bool, mut rhs: MatMut<'_, T>) {
        let (n, k) = (self.n, rhs.ncols());
        if k == 0 {
            return;
        }
        let mut buf: Vec<T> = Vec::with_capacity(n * k);
        for c in 0..k {
            buf.extend(rhs.as_ref().col(c).iter().copied());
        }
        let fail = |rhs: &mut MatMut<'_, T>, why: String| {
            eprintln!("error: {why}");
            let nan = T::from_f64(f64::NAN);
            for c in 0..k {
                for i in 0..n {
                    rhs[(i, c)] = nan;
                }
            }
        };
        let s = match session() {
            Ok(s) => s,
            Err(e) => return fail(&mut rhs, e),
        };
        let config = s.config.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let ids = s.calls.lock().unwrap_or_else(|e| e.into_inner());
        if FINISHED.load(Ordering::SeqCst) {
            return fail(&mut rhs, "the MUMPS back end has finished".into());
        }
        let id = self.inst.id;
        let (mut icntl, cntl) = controls(id, &config);
        icntl[8] = if transpose { 0 } else { 1 }; // ICNTL(9)
        let ooc = ooc_c(&config);
        // SAFETY: buf is n x k column-major; under the lock.
        let code = unsafe {
            flq_set_rhs(id, buf.as_mut_ptr() as *mut f64, k as c_int, n as c_int);
            flq_job(id, 3, icntl.as_ptr(), cntl.as_ptr(), ooc.as_ptr())
        };
        if code < 0 {
            let e = Status::of(id).error("solve", T::BYTES);
            drop(ids);
            return fail(&mut rhs, e);
        }
        drop(ids);
        for c in 0..k {
            for i in 0..n {
                rhs[(i, c)] = buf[c * n + i];
            }
        }
    }
}

/// MUMPS's estimates after an analysis of `a`'s pattern with these values
/// on the ranks of this run (no factorization): the factor memory per rank
/// (max, `INFOG(16)`, in-core) and summed (`INFOG(17)`), in bytes, and the
/// entries of the factors (`INFOG(20)`). For the cluster estimates of
/// `scripts/bench_distributed.sh`.
pub fn analysis_estimate<T: Scalar>(a: &Csc, vals: &[T]) -> Result<(usize, usize, f64), String> {
    let s = session()?;
    let p = Pattern::new(a)?;
    let config = s.config.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let mut ids = s.calls.lock().unwrap_or_else(|e| e.into_inner());
    let id = ids.take();
    // SAFETY: as in Pattern::factor.
    let code = unsafe { flq_new(id, (T::BYTES == 16) as c_int) };
    let inst = Instance { id };
    if code < 0 {
        let e = Status::of(id).error("initialization", T::BYTES);
        ids.release(&inst);
        return Err(e);
    }
    let mut vals = vals.to_vec();
    let (icntl, cntl) = controls(id, &config);
    let ooc = ooc_c(&config);
    // SAFETY: the arrays live until the end of this function.
    let code = unsafe {
        flq_set_matrix(
            id,
            p.n as c_int,
            p.coords.0.len() as i64,
            p.coords.0.as_ptr() as *mut c_int,
            p.coords.1.as_ptr() as *mut c_int,
            vals.as_mut_ptr() as *mut f64,
            std::ptr::null_mut(),
        );
        flq_job(id, 1, icntl.as_ptr(), cntl.as_ptr(), ooc.as_ptr())
    };
    let st = Status::of(id);
    ids.release(&inst);
    drop(ids);
    if code < 0 {
        return Err(st.error("analysis", T::BYTES));
    }
    let mb = |v: c_int| (Status::megabytes(v) * 1e6) as usize;
    let entries = if st.infog[19] < 0 {
        -(st.infog[19] as f64) * 1e6
    } else {
        st.infog[19] as f64
    };
    Ok((mb(st.infog[15]), mb(st.infog[16]), entries))
}
