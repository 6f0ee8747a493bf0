//! From a bundle to the operator and the thin blocks of Newton-ADI: builds
//! `B = blkdiag(Bz, Bc)`, `C^T = [Cz, Cc]^T` (eq. 2.12) and picks the operator
//! implementation: index-2 saddle point when the bundle has `G`, state space
//! otherwise.

use crate::analysis::region::{self, SearchRegion};
use crate::analysis::spectrum::{self, Spectrum, SpectrumOptions};
use crate::error::{Error, Result};
use crate::format::bundle::Bundle;
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::saddle::SaddlePointOperator;
use crate::operator::statespace::StateSpaceOperator;
use crate::operator::{MemoryBudget, OpStats, Operator, Trans};
use crate::riccati::bernoulli::{self, Moved};
use crate::riccati::newton::{self, Equation, Event, NewtonOptions, NewtonResult, PenzlMemo};
use faer::Mat;
use serde::Serialize;
use std::time::Instant;

/// `B = blkdiag(Bz, Bc)` (n x (m + mc)).
pub fn input_matrix(b: &Bundle) -> Mat<f64> {
    let s = b.sizes();
    let mut out = Mat::zeros(s.n(), s.inputs());
    out.as_mut().submatrix_mut(0, 0, s.nv, s.m).copy_from(&b.bz);
    if let Some(bc) = &b.bc {
        out.as_mut()
            .submatrix_mut(s.nv, s.m, s.nc, s.mc)
            .copy_from(bc);
    }
    out
}

/// `C^T = [Cz, Cc]^T` (n x p).
pub fn output_matrix_t(b: &Bundle) -> Mat<f64> {
    let s = b.sizes();
    let mut out = Mat::zeros(s.n(), s.p);
    if let Some(cz) = &b.cz {
        out.as_mut()
            .submatrix_mut(0, 0, s.nv, s.p)
            .copy_from(cz.transpose());
    }
    if let Some(cc) = &b.cc {
        out.as_mut()
            .submatrix_mut(s.nv, 0, s.nc, s.p)
            .copy_from(cc.transpose());
    }
    out
}

/// How the initial gain is found when none is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Initial {
    /// Partial stabilization by the Bernoulli equation when the open loop is
    /// unstable ([`bernoulli`]); zero when it is stable.
    Bernoulli,
    /// Zero; an unstable open loop is refused.
    Zero,
}

impl Method {
    /// The choice of `--method auto`, for the command line and library
    /// callers alike: RADI (faster to the same gain on the benchmarks of
    /// docs/benchmarks.md, and it needs no stabilizing start), unless the
    /// caller asks for Newton-ADI: `newton_only_given` (a K0 was given, or
    /// one of the options only Newton-ADI has), or `k0_only_start` (spectra
    /// are off and a bundle's K0 is the only start of a possibly unstable
    /// flow, which RADI cannot use).
    pub fn auto(newton_only_given: bool, k0_only_start: bool) -> Method {
        if newton_only_given || k0_only_start {
            Method::Newton
        } else {
            Method::Radi
        }
    }

    /// `Newton-ADI` or `RADI`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Newton => "Newton-ADI",
            Method::Radi => "RADI",
        }
    }
}

/// Which algorithm solves the Riccati equation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Newton-ADI (seed paper, Algorithm 1).
    #[default]
    Newton,
    /// RADI ([`crate::riccati::radi`]): from zero or the Bernoulli feedback
    /// only (it needs the `X0` behind a `K0`).
    Radi,
}

/// How a run starts, which algorithm it uses and what it checks besides,
/// the method already chosen (its default, Newton-ADI, is the paper's
/// algorithm; [`SolveOptions`] is the entry with `solve`'s defaults, which
/// resolves `--method auto` into one of these with
/// [`SolveOptions::start_for`]).
#[derive(Clone, Debug)]
pub struct StartOptions {
    pub initial: Initial,
    pub method: Method,
    /// The spectra of the open loop (when no K0 is given), of the closed loop
    /// with K0 and with the final K.
    pub spectrum: SpectrumOptions,
    /// Skip every spectrum (and with it the Bernoulli start).
    pub no_spectra: bool,
}

impl Default for StartOptions {
    fn default() -> Self {
        StartOptions {
            initial: Initial::Bernoulli,
            method: Method::Newton,
            spectrum: SpectrumOptions::default(),
            no_spectra: false,
        }
    }
}

/// Where the initial gain came from and what it did.
#[derive(Clone, Debug, Serialize)]
pub struct InitialInfo {
    /// `given` (bundle or file), `bernoulli`, `radi` (a RADI run from zero:
    /// the open loop could not be certified, the Bernoulli feedback did not
    /// stabilize, or Newton-ADI from it did not converge), or `zero`.
    pub source: String,
    /// The unstable eigenvalues the Bernoulli gain mirrored, and where to.
    pub moved: Vec<Moved>,
    /// Why this start was taken, when it was not the first choice.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    pub seconds: f64,
}

impl InitialInfo {
    /// The start in words, for the console line of a run: `zero`, `the
    /// given K0`, `the Bernoulli feedback (open loop unstable: 0.1446 ±
    /// 4.39i mirrored to -0.1446 ± 4.39i)`, `a RADI feedback (why)`.
    pub fn describe(&self) -> String {
        let moved = self
            .moved
            .iter()
            .map(|m| format!("{} to {}", short(m.from), short(m.to)))
            .collect::<Vec<_>>()
            .join(", ");
        match self.source.as_str() {
            "given" => "the given K0".into(),
            "bernoulli" => format!("the Bernoulli feedback (open loop unstable, mirrored {moved})"),
            "radi" => format!(
                "the feedback of a RADI run ({})",
                self.reason.as_deref().unwrap_or("no better start")
            ),
            _ => match &self.reason {
                Some(r) => format!("zero ({r})"),
                None => "zero".into(),
            },
        }
    }
}

/// `a ± bi` with four significant digits (a pair by its upper member).
fn short(z: [f64; 2]) -> String {
    let sig = |x: f64| {
        if x == 0.0 {
            "0".to_string()
        } else if (1e-3..1e4).contains(&x.abs()) {
            let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
            let t = format!("{x:.digits$}");
            let t = if t.contains('.') {
                t.trim_end_matches('0').trim_end_matches('.')
            } else {
                &t
            };
            t.to_string()
        } else {
            format!("{x:.3e}")
        }
    };
    if z[1] != 0.0 {
        format!("{} ± {}i", sig(z[0]), sig(z[1].abs()))
    } else {
        sig(z[0])
    }
}

/// Why a run from zero is not the answer, for the note that announces the
/// next start.
fn failure_of(run: &Result<(NewtonResult, OpStats)>, verdict: Option<bool>) -> String {
    match run {
        Err(e) => e.to_string(),
        Ok((r, _)) if !r.converged => r.why.clone(),
        Ok(_) if verdict == Some(false) => "its closed loop is unstable".into(),
        Ok(_) => "its closed loop could not be certified stable".into(),
    }
}

/// The spectra of a run (each `None` when not computed).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Spectra {
    pub open_loop: Option<Spectrum>,
    pub initial: Option<Spectrum>,
    #[serde(rename = "final")]
    pub final_: Option<Spectrum>,
    /// The closed loop with the final gain, three-valued
    /// ([`Spectrum::verdict`]): `Some(true)` certified stable, `Some(false)`
    /// an unstable eigenvalue found, `None` not certified (gaps remain in the
    /// search region) or not checked (then `final_` is `None`).
    pub closed_loop_stable: Option<bool>,
    /// Seconds in spectra (factorizations included).
    pub seconds: f64,
    /// Operator counters of the spectra alone.
    pub stats: OpStats,
}

impl Spectra {
    /// The final closed loop's verdict in words: `stable`, `unstable`,
    /// `uncertified`, or `not checked` (no final spectrum).
    pub fn verdict_word(&self) -> &'static str {
        match &self.final_ {
            None => "not checked",
            Some(_) => spectrum::verdict_word(self.closed_loop_stable),
        }
    }
}

/// What a solve returns besides the Newton result.
pub struct SolveOutcome {
    /// The method that produced `result` (a RADI run for a start excepted).
    pub method: Method,
    pub result: NewtonResult,
    pub stats: OpStats,
    pub operator: String,
    pub setup_seconds: f64,
    pub initial: InitialInfo,
    pub spectra: Spectra,
    /// Wall time of this λ alone: its Newton run and spectra, a Bernoulli
    /// restart where it needed one (the operator's setup and the start's
    /// spectra, shared by every λ, are in `setup_seconds` and
    /// `spectra.seconds`).
    pub seconds: f64,
}

/// Everything a solve of a bundle takes besides the bundle, with the
/// defaults of `solve BUNDLE --out DIR`: the method `--method auto` chooses
/// (RADI unless a K0 is given), λ = 1, the memory budget planned for the
/// method, the Bernoulli start where a start from zero fails, the spectra
/// on. Set the fields (or start from [`SolveOptions::default`] with `..`);
/// [`solve`] runs it.
#[derive(Clone, Debug)]
pub struct SolveOptions {
    /// The equation, tolerances, shifts and limits (`lambda` is replaced by
    /// each of [`SolveOptions::lambdas`]).
    pub riccati: NewtonOptions,
    /// `None`: [`Method::auto`] (Newton-ADI when [`SolveOptions::k0`] is
    /// given, or when the spectra are off and the bundle's K0 is the only
    /// start; RADI otherwise).
    pub method: Option<Method>,
    pub initial: Initial,
    pub spectrum: SpectrumOptions,
    /// Skip every spectrum (and with it the Bernoulli start).
    pub no_spectra: bool,
    /// The output weights, solved in turn in one call (factorizations and
    /// shifts shared).
    pub lambdas: Vec<f64>,
    /// `None`: [`MemoryBudget::planned`] for RADI,
    /// [`MemoryBudget::planned_for_newton`] for Newton-ADI.
    pub budget: Option<MemoryBudget>,
    /// A feedback to start Newton-ADI from (`(m + mc) x n`, or `p x n` for
    /// the filter); it makes the method Newton-ADI under `method: None`.
    pub k0: Option<Mat<f64>>,
    /// Use the bundle's `K0.mtx` for Newton-ADI on the control equation when
    /// `k0` is not given (`solve` does, unless `--no-k0`).
    pub bundle_k0: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            riccati: NewtonOptions::default(),
            method: None,
            initial: Initial::Bernoulli,
            spectrum: SpectrumOptions::default(),
            no_spectra: false,
            lambdas: vec![1.0],
            budget: None,
            k0: None,
            bundle_k0: true,
        }
    }
}

impl SolveOptions {
    /// The method of a solve of `b` ([`SolveOptions::method`]).
    pub fn method_for(&self, b: &Bundle) -> Method {
        self.method.unwrap_or_else(|| {
            Method::auto(
                self.k0.is_some(),
                self.no_spectra && self.bundle_k0 && b.k0.is_some(),
            )
        })
    }

    /// The memory budget of a solve of `b` ([`SolveOptions::budget`]).
    pub fn budget_for(&self, b: &Bundle) -> MemoryBudget {
        if let Some(budget) = self.budget {
            return budget;
        }
        match self.method_for(b) {
            Method::Radi => MemoryBudget::planned(),
            Method::Newton => {
                let shifts = match &self.riccati.shifts {
                    newton::ShiftSource::Penzl { l0, .. } => *l0,
                    newton::ShiftSource::Given(q) => q.len(),
                    // projection shifts: plan for as many as Penzl's default
                    newton::ShiftSource::Projection => match NewtonOptions::default().shifts {
                        newton::ShiftSource::Penzl { l0, .. } => l0,
                        _ => 0,
                    },
                };
                MemoryBudget::planned_for_newton(shifts, self.spectrum.max_shifts)
            }
        }
    }

    /// The start of Newton-ADI on `b`: the given K0, else the bundle's (on
    /// the control equation, with `bundle_k0`); none for RADI, which needs
    /// the `X0` behind a `K0`.
    pub fn k0_for<'a>(&'a self, b: &'a Bundle) -> Option<&'a Mat<f64>> {
        if self.method_for(b) == Method::Radi {
            return None;
        }
        self.k0.as_ref().or_else(|| {
            (self.bundle_k0 && self.riccati.equation == Equation::Control)
                .then_some(b.k0.as_ref())
                .flatten()
        })
    }

    /// The start, method and checks of a solve of `b`.
    pub fn start_for(&self, b: &Bundle) -> StartOptions {
        StartOptions {
            initial: self.initial,
            method: self.method_for(b),
            spectrum: self.spectrum.clone(),
            no_spectra: self.no_spectra,
        }
    }
}

/// Solve the Riccati equation of `b` for each λ of `opts.lambdas`, as
/// `solve` does: one outcome per λ, progress as [`Event`]s (an
/// [`Event::Lambda`] before each λ).
///
/// ```
/// use flowlqr::{bundle::Bundle, system::{solve, Method, SolveOptions}};
/// # fn main() -> flowlqr::Result<()> {
/// let b = Bundle::load("matrices/reactor-tiny".as_ref())?;
/// let opts = SolveOptions::default();
/// assert_eq!(opts.method_for(&b), Method::Radi); // `--method auto`
/// let outs = solve(&b, &opts, &mut |_event| {})?; // one per λ
/// let k = &outs[0].result.k; // what `solve BUNDLE --out DIR` writes as K.mtx
/// assert_eq!((k.nrows(), k.ncols()), (2, b.sizes().n()));
/// assert_eq!(outs[0].spectra.closed_loop_stable, Some(true));
/// # Ok(())
/// # }
/// ```
pub fn solve(
    b: &Bundle,
    opts: &SolveOptions,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<Vec<SolveOutcome>> {
    let events = std::cell::RefCell::new(events);
    solve_bundle_many(
        b,
        opts.k0_for(b),
        &opts.riccati,
        &opts.start_for(b),
        &opts.lambdas,
        opts.budget_for(b),
        &mut |l| (events.borrow_mut())(Event::Lambda(l)),
        &mut |e| (events.borrow_mut())(e),
    )
}

/// Run Newton-ADI on a bundle for each `λ` in `lambdas`, with one operator:
/// its factorizations (which do not depend on λ) are reused across the list.
/// `on_lambda(λ)` is called before each solve. Counters in each outcome are
/// those of that solve alone.
#[allow(clippy::too_many_arguments)]
pub fn solve_bundle_many(
    b: &Bundle,
    k0: Option<&Mat<f64>>,
    opts: &NewtonOptions,
    start: &StartOptions,
    lambdas: &[f64],
    budget: MemoryBudget,
    on_lambda: &mut dyn FnMut(f64),
    events: &mut dyn FnMut(Event<'_>),
) -> Result<Vec<SolveOutcome>> {
    let (bq, cq) = gain_blocks(b, opts.equation);
    let run = Run {
        bq: &bq,
        cq: &cq,
        k0,
        opts,
        start,
        lambdas,
        open_region: std::sync::OnceLock::new(),
        region_stop: std::sync::atomic::AtomicBool::new(false),
        region_hurry: std::sync::atomic::AtomicBool::new(false),
    };
    with_operator(
        b,
        budget,
        RunAll {
            run,
            on_lambda,
            events,
        },
    )
}

/// Solve one equation of `b` (`opts.equation`, weight `opts.lambda`) on an
/// operator already built, as [`solve_bundle_many`] does for one λ: `solve
/// controller` solves the control and the filter equation on one operator,
/// so that the shifted factorizations serve both (the filter's solves are
/// the transposed ones).
pub fn solve_on<O: Operator>(
    op: &O,
    b: &Bundle,
    k0: Option<&Mat<f64>>,
    opts: &NewtonOptions,
    start: &StartOptions,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<SolveOutcome> {
    let (bq, cq) = gain_blocks(b, opts.equation);
    let lambdas = [opts.lambda];
    let run = Run {
        bq: &bq,
        cq: &cq,
        k0,
        opts,
        start,
        lambdas: &lambdas,
        open_region: std::sync::OnceLock::new(),
        region_stop: std::sync::atomic::AtomicBool::new(false),
        region_hurry: std::sync::atomic::AtomicBool::new(false),
    };
    let mut outs = run.all(op, 0.0, &mut |_| {}, events)?;
    Ok(outs.remove(0))
}

/// `(Bq, Cq)` of an equation: `(B, C^T)` for control, `(C^T, B)` for the
/// filter (eq. 2.12).
pub fn gain_blocks(b: &Bundle, equation: Equation) -> (Mat<f64>, Mat<f64>) {
    let (bmat, ct) = (input_matrix(b), output_matrix_t(b));
    match equation {
        Equation::Control => (bmat, ct),
        Equation::Filter => (ct, bmat),
    }
}

/// Work on the operator of a bundle, generic over its implementation.
pub trait WithOperator {
    type Output;
    /// `setup_seconds`: the time it took to build `op`.
    fn run<O: Operator>(self, op: &mut O, setup_seconds: f64) -> Result<Self::Output>;
}

/// Build the operator of `b`, the index-2 saddle point when it has `G` and
/// the state-space one otherwise, and hand it to `work`. `budget` bounds the
/// cached shift factorizations at every moment: room is made before a
/// factorization (from the sizes seen so far), and a budget smaller than one
/// factorization is refused with the sizes. The rest of the process (the
/// working set: bundle, patterns, mass factorization, low-rank factors) is
/// reported beside it.
pub fn with_operator<W: WithOperator>(
    b: &Bundle,
    budget: MemoryBudget,
    work: W,
) -> Result<W::Output> {
    let t = Instant::now();

    match &b.g {
        Some(_) => {
            let mut op = SaddlePointOperator::from_bundle(b, budget)?;
            work.run(&mut op, t.elapsed().as_secs_f64())
        }
        None => {
            let mut op = StateSpaceOperator::from_blocks(
                &b.mz,
                &b.az,
                b.mc.as_ref(),
                b.ac.as_ref(),
                b.rw.as_ref(),
                budget,
            )?;
            work.run(&mut op, t.elapsed().as_secs_f64())
        }
    }
}

/// The λ loop with its progress callbacks.
struct RunAll<'a, 'f> {
    run: Run<'a>,
    on_lambda: &'f mut dyn FnMut(f64),
    events: &'f mut dyn FnMut(Event<'_>),
}

impl WithOperator for RunAll<'_, '_> {
    type Output = Vec<SolveOutcome>;
    fn run<O: Operator>(self, op: &mut O, setup_seconds: f64) -> Result<Vec<SolveOutcome>> {
        self.run.all(op, setup_seconds, self.on_lambda, self.events)
    }
}

/// Run Newton-ADI on a bundle for one `λ` (`opts.lambda`). `k0` is the
/// initial gain in rows (K0 for control, L0^T for filter); `budget` bounds
/// cached factorizations (bytes).
pub fn solve_bundle(
    b: &Bundle,
    k0: Option<&Mat<f64>>,
    opts: &NewtonOptions,
    budget: MemoryBudget,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<SolveOutcome> {
    let mut outs = solve_bundle_many(
        b,
        k0,
        opts,
        &StartOptions::default(),
        &[opts.lambda],
        budget,
        &mut |_| {},
        events,
    )?;
    Ok(outs.remove(0))
}

/// The rightmost eigenvalues of a bundle's closed loop with the gain `k`
/// (rows: K for control, `L^T` for the filter; `None`: the open loop), on the
/// operator Newton would use. Returns the spectrum and the operator's counters.
pub fn bundle_spectrum(
    b: &Bundle,
    k: Option<&Mat<f64>>,
    equation: Equation,
    opts: &SpectrumOptions,
    budget: MemoryBudget,
) -> Result<(Spectrum, OpStats)> {
    struct Work<'a> {
        trans: Trans,
        k: Option<&'a Mat<f64>>,
        bq: Mat<f64>,
        opts: &'a SpectrumOptions,
    }
    impl WithOperator for Work<'_> {
        type Output = (Spectrum, OpStats);
        fn run<O: Operator>(self, op: &mut O, _setup: f64) -> Result<(Spectrum, OpStats)> {
            let kt = self.k.map(|k| k.transpose().to_owned());
            let cl = ClosedLoop::new(op, self.trans, kt, self.bq);
            let sp = spectrum::rightmost(&cl, self.opts)?;
            Ok((sp, op.stats()))
        }
    }
    let work = Work {
        trans: equation.trans(),
        k,
        bq: gain_blocks(b, equation).0,
        opts,
    };
    with_operator(b, budget, work)
}

/// The shifts to keep off for the unstable eigenvalues `λ` the open loop's
/// spectrum found: `-λ` and `-conj(λ)`
/// ([`NewtonOptions::avoid_shifts`]).
fn avoid_of(open: Option<&Spectrum>) -> Vec<faer::c64> {
    open.map_or_else(Vec::new, |sp| {
        sp.unstable()
            .iter()
            .flat_map(|e| [-e.value(), -e.value().conj()])
            .collect()
    })
}

/// The λ loop, generic over the operator.
struct Run<'a> {
    bq: &'a Mat<f64>,
    cq: &'a Mat<f64>,
    k0: Option<&'a Mat<f64>>,
    opts: &'a NewtonOptions,
    start: &'a StartOptions,
    lambdas: &'a [f64],
    /// The open loop's search region, once computed (an error as its
    /// message), possibly by the thread [`Run::all`] starts beside the
    /// Riccati iteration.
    open_region: std::sync::OnceLock<std::result::Result<SearchRegion, String>>,
    /// Set when the run ends: that thread gives up.
    region_stop: std::sync::atomic::AtomicBool,
    /// Set when the final check needs the region: that thread stops
    /// tightening it.
    region_hurry: std::sync::atomic::AtomicBool,
}

impl Run<'_> {
    fn spectrum_of<O: Operator>(
        &self,
        op: &O,
        k: Option<&Mat<f64>>,
        keep_vectors: bool,
    ) -> Result<Spectrum> {
        // the open loop's region is the one the final check widens
        let known = match k {
            None if self.needs_open_region() => Some(self.open_region(op)?),
            _ => None,
        };
        self.spectrum_in(op, k, keep_vectors, known)
    }

    /// The open loop's search region ([`region::search_region`]), computed
    /// once; a caller that comes while the thread of [`Run::all`] computes
    /// it waits for it.
    fn open_region<O: Operator>(&self, op: &O) -> Result<SearchRegion> {
        let r = self.open_region.get_or_init(|| {
            let cl = ClosedLoop::new(op, self.opts.equation.trans(), None, self.bq.clone());
            region::search_region_until(
                &cl,
                &self.start.spectrum.region,
                &self.region_stop,
                &self.region_hurry,
            )
            .map_err(|e| e.to_string())
        });
        r.clone().map_err(Error::Numerical)
    }

    /// Whether a run will ask for the open loop's search region: the
    /// spectra are on and the user gave no `--omega-max`.
    fn needs_open_region(&self) -> bool {
        !self.start.no_spectra && self.start.spectrum.omega_max.is_none()
    }

    /// [`Run::spectrum_of`] within a known search region.
    fn spectrum_in<O: Operator>(
        &self,
        op: &O,
        k: Option<&Mat<f64>>,
        keep_vectors: bool,
        known_region: Option<SearchRegion>,
    ) -> Result<Spectrum> {
        // Newton's closed loop `T = (Â - Bq K)^T` for the gain `k` (rows)
        let cl = ClosedLoop::new(
            op,
            self.opts.equation.trans(),
            k.map(|k| k.transpose().to_owned()),
            self.bq.clone(),
        );
        let opts = SpectrumOptions {
            keep_vectors,
            known_region,
            ..self.start.spectrum.clone()
        };
        spectrum::rightmost(&cl, &opts)
    }

    /// The search region of the closed loop of a Riccati solution: the open
    /// loop's region (computed once) widened by [`region::riccati_margin`]
    /// from the low-rank residual the method kept. `None` (the closed loop's
    /// own numerical range then) where the residual is unknown (a run that
    /// stopped before its first step) or the margin is not finite.
    fn riccati_region<O: Operator>(
        &self,
        op: &O,
        result: &NewtonResult,
    ) -> Result<Option<SearchRegion>> {
        if !self.needs_open_region() {
            return Ok(None);
        }
        let Some(residual) = &result.residual else {
            return Ok(None);
        };
        let eps = region::riccati_margin(op, self.bq.as_ref(), residual)?;
        if !eps.is_finite() {
            return Ok(None);
        }
        // the iteration is done: what the region's thread proved so far
        self.region_hurry
            .store(true, std::sync::atomic::Ordering::Relaxed);
        let open = self.open_region(op)?;
        Ok(Some(open.widened(eps, "open loop + Riccati margin")))
    }

    /// The initial gain: the given one (refused unless its closed loop is
    /// stable); with `Initial::Zero`, zero after the open loop's spectrum
    /// shows it stable (else a refusal naming the unstable eigenvalues); with
    /// `Initial::Bernoulli`, zero *optimistically* (the third value): the open
    /// loop's spectrum is computed only when the run from zero fails or ends
    /// unstable, so a stable flow pays only for the final closed-loop check.
    fn initial_gain<O: Operator>(
        &self,
        op: &O,
        spectra: &mut Spectra,
    ) -> Result<(Option<Mat<f64>>, InitialInfo, bool)> {
        let t = Instant::now();
        let info = |source: &str| InitialInfo {
            source: source.into(),
            moved: vec![],
            reason: None,
            seconds: t.elapsed().as_secs_f64(),
        };
        if self.start.no_spectra {
            let source = if self.k0.is_some() { "given" } else { "zero" };
            return Ok((self.k0.cloned(), info(source), false));
        }
        if let Some(k0) = self.k0 {
            let sp = self.spectrum_of(op, Some(k0), false)?;
            if sp.verdict == Some(false) {
                return Err(Error::Input(format!(
                    "the initial feedback K0 does not stabilize: the closed loop keeps the eigenvalues {} in the right half plane",
                    sp.describe_unstable()
                )));
            }
            spectra.initial = Some(sp);
            return Ok((Some(k0.clone()), info("given"), false));
        }
        if self.start.initial == Initial::Bernoulli {
            return Ok((None, info("zero"), true));
        }
        let open = self.spectrum_of(op, None, false)?;
        if open.verdict == Some(false) {
            return Err(Error::Input(format!(
                "the open loop is unstable, eigenvalues {} in the right half plane, and --initial zero was asked for: give a stabilizing K0 (--k0) or use --initial bernoulli",
                open.describe_unstable()
            )));
        }
        let mut i = info("zero");
        if open.verdict.is_none() {
            i.reason = Some(format!(
                "--initial zero on an open loop that could not be certified stable (not covered: {})",
                open.describe_gaps()
            ));
        }
        spectra.open_loop = Some(open);
        Ok((None, i, false))
    }

    /// The open loop's spectrum and, when it is not certified stable, an
    /// initial feedback: the Bernoulli gain of the unstable eigenvalues found
    /// (checked by the spectrum of its closed loop), or, where no unstable
    /// eigenvalue was found but gaps remain, or the Bernoulli gain leaves an
    /// unstable eigenvalue, the gain of a RADI run from zero (Newton-ADI
    /// only: RADI from zero needs no stabilizing start). `None`: the open loop
    /// is certified stable, or nothing better than zero exists.
    fn bernoulli_start<O: Operator>(
        &self,
        op: &O,
        lambda: f64,
        spectra: &mut Spectra,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<Option<(Mat<f64>, InitialInfo)>> {
        let t = Instant::now();
        let open = self.spectrum_of(op, None, true)?;
        if open.verdict == Some(true) {
            spectra.open_loop = Some(strip(open));
            return Ok(None);
        }
        let reason = if open.none_unstable_found() {
            format!(
                "the open loop's check found no unstable eigenvalue but could not see all of its search region (not covered: {})",
                open.describe_gaps()
            )
        } else {
            let init = bernoulli::initial_feedback(op, &open.unstable(), self.bq)?;
            let sp = self.spectrum_of(op, Some(&init.k0), false)?;
            if sp.verdict != Some(false) {
                spectra.open_loop = Some(strip(open));
                spectra.initial = Some(sp);
                let info = InitialInfo {
                    source: "bernoulli".into(),
                    moved: init.moved,
                    reason: None,
                    seconds: t.elapsed().as_secs_f64(),
                };
                return Ok(Some((init.k0, info)));
            }
            format!(
                "the Bernoulli feedback leaves the eigenvalues {} unstable (open loop: {})",
                sp.describe_unstable(),
                open.describe_unstable()
            )
        };
        spectra.open_loop = Some(strip(open));
        if self.start.method == Method::Radi {
            return Err(Error::Numerical(reason));
        }
        let k = self.radi_start(
            op,
            lambda,
            None,
            spectra.open_loop.as_ref(),
            &reason,
            events,
        )?;
        let sp = self.spectrum_of(op, Some(&k), false)?;
        spectra.initial = Some(sp);
        let info = InitialInfo {
            source: "radi".into(),
            moved: vec![],
            reason: Some(reason),
            seconds: t.elapsed().as_secs_f64(),
        };
        Ok(Some((k, info)))
    }

    /// The gain of a RADI run from `k0` (zero when `None`), Newton's options
    /// for λ (RADI converges to the stabilizing solution without a
    /// stabilizing start).
    #[allow(clippy::too_many_arguments)]
    fn radi_start<O: Operator>(
        &self,
        op: &O,
        lambda: f64,
        k0: Option<&Mat<f64>>,
        open: Option<&Spectrum>,
        reason: &str,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<Mat<f64>> {
        let opts = NewtonOptions {
            lambda,
            avoid_shifts: avoid_of(open),
            ..self.opts.clone()
        };
        let r = crate::riccati::radi::solve(op, self.bq, self.cq, k0, &[], &opts, events)?;
        if !r.converged {
            return Err(Error::Numerical(format!(
                "{reason}; a RADI run from zero for an initial feedback did not converge either ({})",
                r.why
            )));
        }
        Ok(r.k)
    }

    /// Newton-ADI from a Bernoulli feedback `k0` that did not converge (not
    /// when it only ran out of the Newton steps it was given): the gain of a
    /// RADI run from the same feedback (RADI does not need the Newton-ADI
    /// steps to converge) and the start the report names; `None` otherwise.
    #[allow(clippy::too_many_arguments)]
    fn rescue_from_bernoulli<O: Operator>(
        &self,
        op: &O,
        lambda: f64,
        run: &Result<(NewtonResult, OpStats)>,
        k0: Option<&Mat<f64>>,
        initial: &InitialInfo,
        open: Option<&Spectrum>,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<Option<(Mat<f64>, InitialInfo)>> {
        if self.start.method != Method::Newton || initial.source != "bernoulli" {
            return Ok(None);
        }
        let why = match run {
            Ok((r, _)) if !r.converged && r.steps.len() < self.opts.max_newton => r.why.clone(),
            Err(Error::Numerical(m)) => m.clone(),
            _ => return Ok(None),
        };
        let t = Instant::now();
        let reason = format!("Newton-ADI from the Bernoulli feedback did not converge ({why})");
        let k = self.radi_start(op, lambda, k0, open, &reason, events)?;
        let info = InitialInfo {
            source: "radi".into(),
            moved: initial.moved.clone(),
            reason: Some(reason),
            seconds: initial.seconds + t.elapsed().as_secs_f64(),
        };
        Ok(Some((k, info)))
    }

    /// The Riccati equation for one λ by the chosen method.
    fn solve_one<O: Operator>(
        &self,
        op: &O,
        k0: Option<&Mat<f64>>,
        opts: &NewtonOptions,
        radi_shifts: &mut Vec<faer::c64>,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<NewtonResult> {
        Ok(match self.start.method {
            Method::Newton => newton::solve(op, self.bq, self.cq, k0, opts, events)?,
            Method::Radi => {
                let r = crate::riccati::radi::solve(
                    op,
                    self.bq,
                    self.cq,
                    k0,
                    radi_shifts,
                    opts,
                    events,
                )?;
                for q in &r.radi_shifts_used {
                    if !radi_shifts.contains(q) {
                        radi_shifts.push(*q);
                    }
                }
                r
            }
        })
    }

    /// Newton for one λ from `k0`, then the spectrum of the final closed loop.
    fn newton_and_check<O: Operator>(
        &self,
        op: &O,
        k0: Option<&Mat<f64>>,
        lambda: f64,
        spectra: &mut Spectra,
        radi_shifts: &mut Vec<faer::c64>,
        penzl_memo: &PenzlMemo,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<(NewtonResult, OpStats)> {
        let opts = NewtonOptions {
            lambda,
            penzl_memo: penzl_memo.clone(),
            avoid_shifts: avoid_of(spectra.open_loop.as_ref()),
            ..self.opts.clone()
        };
        let before = op.stats();
        let result = self.solve_one(op, k0, &opts, radi_shifts, events)?;
        let stats = op.stats().since(&before);
        if !self.start.no_spectra {
            let (t, before) = (Instant::now(), op.stats());
            let known = self.riccati_region(op, &result)?;
            let sp = self.spectrum_in(op, Some(&result.k), false, known)?;
            spectra.closed_loop_stable = sp.verdict;
            spectra.final_ = Some(sp);
            spectra.seconds += t.elapsed().as_secs_f64();
            spectra.stats = spectra.stats.plus(&op.stats().since(&before));
        }
        Ok((result, stats))
    }

    /// Every λ in turn ([`Run::each_lambda`]); the open loop's search region,
    /// which depends on neither the gain nor λ, is computed beside them on a
    /// second thread (the iteration keeps about one core busy), ready for
    /// the final check; with one lane ([`SpectrumOptions::lanes`]) it waits
    /// for the check.
    fn all<O: Operator>(
        &self,
        op: &O,
        setup_seconds: f64,
        on_lambda: &mut dyn FnMut(f64),
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<Vec<SolveOutcome>> {
        use std::sync::atomic::Ordering;
        if !self.needs_open_region() || self.start.spectrum.lanes < 2 {
            return self.each_lambda(op, setup_seconds, on_lambda, events);
        }
        std::thread::scope(|s| {
            s.spawn(|| {
                let _beside = crate::machine::Beside::start();
                let _ = self.open_region(op);
            });
            let out = self.each_lambda(op, setup_seconds, on_lambda, events);
            self.region_stop.store(true, Ordering::Relaxed);
            out
        })
    }

    /// Every λ in turn, each from what the λ before left ([`Carry`]).
    fn each_lambda<O: Operator>(
        &self,
        op: &O,
        mut setup_seconds: f64,
        on_lambda: &mut dyn FnMut(f64),
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<Vec<SolveOutcome>> {
        let mut carry = self.first_start(op)?;
        let mut outs = Vec::with_capacity(self.lambdas.len());
        for &lambda in self.lambdas {
            let t_lambda = Instant::now();
            on_lambda(lambda);
            let (result, stats, spectra) = self.one_lambda(op, lambda, &mut carry, events)?;
            outs.push(SolveOutcome {
                method: self.start.method,
                result,
                stats,
                operator: op.describe(),
                setup_seconds,
                initial: carry.initial.clone(),
                spectra,
                seconds: t_lambda.elapsed().as_secs_f64(),
            });
            setup_seconds = 0.0;
        }
        Ok(outs)
    }

    /// The start of the first λ ([`Self::initial_gain`]), with the time and
    /// the counts of the spectra it took.
    fn first_start<O: Operator>(&self, op: &O) -> Result<Carry> {
        let t = Instant::now();
        let before = op.stats();
        let mut start_spectra = Spectra::default();
        let (k0, initial, optimistic) = self.initial_gain(op, &mut start_spectra)?;
        start_spectra.seconds = t.elapsed().as_secs_f64();
        start_spectra.stats = op.stats().since(&before);
        Ok(Carry {
            k0,
            initial,
            optimistic,
            start_spectra,
            radi_shifts: Vec::new(),
            penzl_memo: PenzlMemo::enabled(),
        })
    }

    /// One λ: the run from the current start; from zero, when that fails,
    /// again from the Bernoulli feedback of the open loop (which every later
    /// λ then starts from); for Newton from a Bernoulli start whose run
    /// failed, again from a better one ([`Self::rescue_from_bernoulli`]).
    fn one_lambda<O: Operator>(
        &self,
        op: &O,
        lambda: f64,
        carry: &mut Carry,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<(NewtonResult, OpStats, Spectra)> {
        let mut spectra = carry.start_spectra.clone();
        let mut run = self.newton_and_check(
            op,
            carry.k0.as_ref(),
            lambda,
            &mut spectra,
            &mut carry.radi_shifts,
            &carry.penzl_memo,
            events,
        );
        if carry.optimistic && self.failed_from_zero(&run, spectra.closed_loop_stable) {
            carry.optimistic = false;
            // the shifts of a run that failed are no guide for the next one
            carry.radi_shifts.clear();
            events(Event::Note(&format!(
                "{} from zero failed: {}; the open loop's spectrum decides the start",
                self.start.method.name(),
                failure_of(&run, spectra.closed_loop_stable)
            )));
            let (t, before) = (Instant::now(), op.stats());
            let started = self.bernoulli_start(op, lambda, &mut carry.start_spectra, events)?;
            let start_spectra = &mut carry.start_spectra;
            start_spectra.seconds += t.elapsed().as_secs_f64();
            start_spectra.stats = start_spectra.stats.plus(&op.stats().since(&before));
            match started {
                Some((kb, info)) => {
                    run = self.restart(op, lambda, kb, info, carry, &mut spectra, events)
                }
                None => spectra.open_loop = carry.start_spectra.open_loop.clone(),
            }
        }
        if let Some((k, info)) = self.rescue_from_bernoulli(
            op,
            lambda,
            &run,
            carry.k0.as_ref(),
            &carry.initial,
            carry.start_spectra.open_loop.as_ref(),
            events,
        )? {
            run = self.restart(op, lambda, k, info, carry, &mut spectra, events);
            spectra.initial = None;
        }
        let (result, stats) = run?;
        Ok((result, stats, spectra))
    }

    /// Whether a run from zero failed: an unstable open loop shows as a
    /// refusal of the shift computation, a diverged ADI, an unstable end,
    /// or (Newton-ADI, whose limit is the stabilizing solution only from a
    /// stabilizing start) an end that could not be certified.
    fn failed_from_zero(
        &self,
        run: &Result<(NewtonResult, OpStats)>,
        verdict: Option<bool>,
    ) -> bool {
        let uncertain = self.start.method == Method::Newton;
        match run {
            Err(Error::Input(m)) => m.contains("the open loop is unstable"),
            Err(_) => uncertain,
            Ok((r, _)) => {
                !r.converged || verdict == Some(false) || (uncertain && verdict.is_none())
            }
        }
    }

    /// The run of `lambda` again from the feedback `k` (described by
    /// `info`), which becomes the start of the later λ too.
    #[allow(clippy::too_many_arguments)]
    fn restart<O: Operator>(
        &self,
        op: &O,
        lambda: f64,
        k: Mat<f64>,
        info: InitialInfo,
        carry: &mut Carry,
        spectra: &mut Spectra,
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<(NewtonResult, OpStats)> {
        events(Event::Note(&format!("starting from {}", info.describe())));
        carry.k0 = Some(k);
        carry.initial = info;
        *spectra = carry.start_spectra.clone();
        self.newton_and_check(
            op,
            carry.k0.as_ref(),
            lambda,
            spectra,
            &mut carry.radi_shifts,
            &carry.penzl_memo,
            events,
        )
    }
}

/// What one λ leaves for the next: the start (`k0`, described by
/// `initial`; `optimistic` while it is zero and has not failed yet), the
/// spectra it took, RADI's factorized shifts (candidates for reuse) and
/// Penzl's shifts of the open loop (for every λ that starts there).
struct Carry {
    k0: Option<Mat<f64>>,
    initial: InitialInfo,
    optimistic: bool,
    start_spectra: Spectra,
    radi_shifts: Vec<faer::c64>,
    penzl_memo: PenzlMemo,
}

/// The spectrum without its eigenvectors (for the report).
fn strip(mut s: Spectrum) -> Spectrum {
    for e in &mut s.eigenvalues {
        e.vector = None;
    }
    s
}
