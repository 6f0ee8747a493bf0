//! `solve controller`: the LQG compensator of a bundle and its reduction, in
//! the steps of the method: both Riccati equations on one operator (their
//! factorizations shared), keeping the low-rank factors; the LQG
//! characteristic values and the balanced truncation
//! ([`crate::controller::balanced`]); the verdict of plant + controller
//! ([`crate::controller::controlled`]).

use crate::analysis::spectrum::{self, Spectrum, SpectrumOptions};
use crate::controller::balanced::{self, Order, Plant, Reduced};
use crate::controller::controlled::ControlledPlant;
use crate::error::{Error, Result};
use crate::format::bundle::Bundle;
use crate::operator::closed_loop::ClosedLoop;
use crate::operator::{MemoryBudget, Operator, Trans};
use crate::riccati::newton::{Equation, Event, NewtonForm, NewtonOptions};
use crate::system::{self, Initial, Method, SolveOutcome, StartOptions, WithOperator};
use faer::Mat;
use std::time::Instant;

/// What `solve controller` takes.
#[derive(Clone, Debug)]
pub struct ControllerOptions {
    /// Tolerances, shifts and limits of both Riccati solves (Newton-ADI;
    /// `equation`, `lambda`, `keep_z` and `form` are set per equation).
    pub riccati: NewtonOptions,
    /// Output weight λ of the control equation (`λ C^T C`).
    pub lambda: f64,
    /// Process noise W through B in the filter equation (`W B B^T`); the
    /// measurement noise has unit weight.
    pub noise: f64,
    pub order: Order,
    pub initial: Initial,
    /// The spectra: the start of each solve, and the verdict of plant +
    /// controller.
    pub spectrum: SpectrumOptions,
    pub budget: Option<MemoryBudget>,
}

impl Default for ControllerOptions {
    fn default() -> Self {
        ControllerOptions {
            riccati: NewtonOptions::default(),
            lambda: 1.0,
            noise: 1.0,
            order: Order::Tolerance(DEFAULT_TOL),
            initial: Initial::Bernoulli,
            spectrum: SpectrumOptions::default(),
            budget: None,
        }
    }
}

/// The default truncation: the tail of the characteristic values below
/// this fraction of the first.
pub const DEFAULT_TOL: f64 = 1e-3;

/// What `solve controller` computed.
pub struct ControllerOutcome {
    pub control: SolveOutcome,
    pub filter: SolveOutcome,
    pub reduced: Reduced,
    /// The spectrum of plant + reduced controller (its verdict
    /// `closed_loop_stable`).
    pub closed_loop: Spectrum,
    pub operator: String,
    /// Seconds: setup, the control solve, the filter solve, the reduction,
    /// the closed-loop spectrum.
    pub seconds: [f64; 5],
}

/// The plant's products on the operator.
struct OpPlant<'a, O: Operator> {
    op: &'a O,
    b: Mat<f64>,
    ct: Mat<f64>,
}

impl<O: Operator> Plant for OpPlant<'_, O> {
    fn mul_a(&self, x: &Mat<f64>) -> Mat<f64> {
        self.op.mul_a(Trans::N, x.as_ref())
    }
    fn mul_m(&self, x: &Mat<f64>) -> Mat<f64> {
        self.op.mul_m(x.as_ref())
    }
    fn b(&self) -> &Mat<f64> {
        &self.b
    }
    fn ct(&self) -> &Mat<f64> {
        &self.ct
    }
}

/// The LQG controller of `b` (module docs).
pub fn design(
    b: &Bundle,
    opts: &ControllerOptions,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<ControllerOutcome> {
    let shifts = match &opts.riccati.shifts {
        crate::riccati::newton::ShiftSource::Penzl { l0, .. } => *l0,
        crate::riccati::newton::ShiftSource::Given(q) => q.len(),
        crate::riccati::newton::ShiftSource::Projection => 12,
    };
    let budget = opts
        .budget
        .unwrap_or_else(|| MemoryBudget::planned_for_newton(shifts, opts.spectrum.max_shifts));
    system::with_operator(b, budget, Design { b, opts, events })
}

struct Design<'a, 'e> {
    b: &'a Bundle,
    opts: &'a ControllerOptions,
    events: &'e mut dyn FnMut(Event<'_>),
}

impl WithOperator for Design<'_, '_> {
    type Output = ControllerOutcome;
    fn run<O: Operator>(self, op: &mut O, setup_seconds: f64) -> Result<ControllerOutcome> {
        let Design { b, opts, events } = self;
        let op: &O = op;
        let t = Instant::now();
        let control = solve_equation(op, b, opts, Equation::Control, events)?;
        let t_control = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let filter = solve_equation(op, b, opts, Equation::Filter, events)?;
        let t_filter = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let (bmat, ct) = system::gain_blocks(b, Equation::Control);
        let plant = OpPlant { op, b: bmat, ct };
        let factor = |o: &SolveOutcome, what: &str| {
            o.result.z.clone().ok_or_else(|| {
                Error::Numerical(format!("the {what} solve kept no low-rank factor"))
            })
        };
        let (zc, zf) = (factor(&control, "control")?, factor(&filter, "filter")?);
        let reduced = balanced::reduce(&plant, &zc, &zf, opts.order, opts.lambda, opts.noise)?;
        let t_reduce = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let closed_loop = closed_loop_spectrum(op, &plant.b, &plant.ct, &reduced, &opts.spectrum)?;
        Ok(ControllerOutcome {
            operator: op.describe(),
            control,
            filter,
            reduced,
            closed_loop,
            seconds: [
                setup_seconds,
                t_control,
                t_filter,
                t_reduce,
                t.elapsed().as_secs_f64(),
            ],
        })
    }
}

/// One Riccati equation by Newton-ADI keeping `Z` (Kleinman form: the last
/// step's ADI builds the whole solution factor).
fn solve_equation<O: Operator>(
    op: &O,
    b: &Bundle,
    opts: &ControllerOptions,
    equation: Equation,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<SolveOutcome> {
    let riccati = NewtonOptions {
        equation,
        lambda: match equation {
            Equation::Control => opts.lambda,
            Equation::Filter => opts.noise,
        },
        keep_z: true,
        form: NewtonForm::Kleinman,
        ..opts.riccati.clone()
    };
    let start = StartOptions {
        initial: opts.initial,
        method: Method::Newton,
        spectrum: opts.spectrum.clone(),
        no_spectra: false,
    };
    let k0 = (equation == Equation::Control)
        .then_some(b.k0.as_ref())
        .flatten();
    system::solve_on(op, b, k0, &riccati, &start, events)
}

/// The spectrum of plant + controller `(ak, bk, ck)` with the plant of `op`
/// (`bmat` its B, `ct` its C^T).
pub fn closed_loop_spectrum<O: Operator>(
    op: &O,
    bmat: &Mat<f64>,
    ct: &Mat<f64>,
    k: &Reduced,
    spectrum: &SpectrumOptions,
) -> Result<Spectrum> {
    controller_spectrum(op, bmat, ct, &k.ak, &k.bk, &k.ck, spectrum)
}

/// The same for a controller given by its matrices.
pub fn controller_spectrum<O: Operator>(
    op: &O,
    bmat: &Mat<f64>,
    ct: &Mat<f64>,
    ak: &Mat<f64>,
    bk: &Mat<f64>,
    ck: &Mat<f64>,
    spectrum: &SpectrumOptions,
) -> Result<Spectrum> {
    let cp = ControlledPlant::new(
        op,
        bmat.clone(),
        ct.clone(),
        ak.clone(),
        bk.clone(),
        ck.clone(),
    )?;
    let n = cp.n();
    let cl = ClosedLoop::new(&cp, Trans::N, None, Mat::zeros(n, 1));
    spectrum::rightmost(&cl, spectrum)
}

/// The spectrum of `b`'s plant with the controller `files` in the loop, and
/// the operator's counters (`solve spectrum --controller DIR`).
pub fn bundle_controller_spectrum(
    b: &Bundle,
    files: &crate::controller::files::ControllerFiles,
    opts: &SpectrumOptions,
    budget: MemoryBudget,
) -> Result<(Spectrum, crate::operator::OpStats)> {
    struct Work<'a> {
        b: &'a Bundle,
        files: &'a crate::controller::files::ControllerFiles,
        opts: &'a SpectrumOptions,
    }
    impl WithOperator for Work<'_> {
        type Output = (Spectrum, crate::operator::OpStats);
        fn run<O: Operator>(self, op: &mut O, _setup: f64) -> Result<Self::Output> {
            let (bmat, ct) = system::gain_blocks(self.b, Equation::Control);
            let f = self.files;
            let sp = controller_spectrum(op, &bmat, &ct, &f.ak, &f.bk, &f.ck, self.opts)?;
            Ok((sp, op.stats()))
        }
    }
    system::with_operator(b, budget, Work { b, files, opts })
}
