//! From a bundle to the operator and the thin blocks of Newton-ADI: builds
//! `B = blkdiag(Bz, Bc)`, `C^T = [Cz, Cc]^T` (eq. 2.12) and picks the operator
//! implementation: index-2 saddle point when the bundle has `G`, state space
//! otherwise.

use crate::format::bundle::Bundle;
use crate::error::Result;
use crate::riccati::newton::{self, Equation, Event, NewtonOptions, NewtonResult};
use crate::operator::{OpStats, Operator};
use crate::operator::saddle::SaddlePointOperator;
use crate::operator::statespace::StateSpaceOperator;
use faer::Mat;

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

/// What a solve returns besides the Newton result.
pub struct SolveOutcome {
    pub result: NewtonResult,
    pub stats: OpStats,
    pub operator: String,
    pub setup_seconds: f64,
}

/// Run Newton-ADI on a bundle for each `λ` in `lambdas`, with one operator:
/// its factorizations (which do not depend on λ) are reused across the list.
/// `on_lambda(λ)` is called before each solve. Counters in each outcome are
/// those of that solve alone.
pub fn solve_bundle_many(
    b: &Bundle,
    k0: Option<&Mat<f64>>,
    opts: &NewtonOptions,
    lambdas: &[f64],
    budget: usize,
    on_lambda: &mut dyn FnMut(f64),
    events: &mut dyn FnMut(Event<'_>),
) -> Result<Vec<SolveOutcome>> {
    let bmat = input_matrix(b);
    let ct = output_matrix_t(b);
    let (bq, cq) = match opts.equation {
        Equation::Control => (bmat, ct),
        Equation::Filter => (ct, bmat),
    };
    let t = std::time::Instant::now();
    let run = Run {
        bq: &bq,
        cq: &cq,
        k0,
        opts,
        lambdas,
    };
    match &b.g {
        Some(g) => {
            let mut op = SaddlePointOperator::new(
                b.mz.clone(),
                b.az.clone(),
                g.clone(),
                b.mc.clone(),
                b.ac.clone(),
                b.rw.clone(),
                budget,
            )?;
            run.all(&mut op, t.elapsed().as_secs_f64(), on_lambda, events)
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
            run.all(&mut op, t.elapsed().as_secs_f64(), on_lambda, events)
        }
    }
}

/// Run Newton-ADI on a bundle for one `λ` (`opts.lambda`). `k0` is the
/// initial gain in rows (K0 for control, L0^T for filter); `budget` bounds
/// cached factorizations (bytes).
pub fn solve_bundle(
    b: &Bundle,
    k0: Option<&Mat<f64>>,
    opts: &NewtonOptions,
    budget: usize,
    events: &mut dyn FnMut(Event<'_>),
) -> Result<SolveOutcome> {
    let mut outs = solve_bundle_many(b, k0, opts, &[opts.lambda], budget, &mut |_| {}, events)?;
    Ok(outs.remove(0))
}

/// The λ loop, generic over the operator.
struct Run<'a> {
    bq: &'a Mat<f64>,
    cq: &'a Mat<f64>,
    k0: Option<&'a Mat<f64>>,
    opts: &'a NewtonOptions,
    lambdas: &'a [f64],
}

impl Run<'_> {
    fn all<O: Operator>(
        &self,
        op: &mut O,
        mut setup_seconds: f64,
        on_lambda: &mut dyn FnMut(f64),
        events: &mut dyn FnMut(Event<'_>),
    ) -> Result<Vec<SolveOutcome>> {
        let mut outs = Vec::with_capacity(self.lambdas.len());
        for &lambda in self.lambdas {
            on_lambda(lambda);
            let opts = NewtonOptions {
                lambda,
                ..self.opts.clone()
            };
            let before = op.stats();
            let result = newton::solve(op, self.bq, self.cq, self.k0, &opts, events)?;
            outs.push(SolveOutcome {
                result,
                stats: op.stats().since(&before),
                operator: op.describe(),
                setup_seconds,
            });
            setup_seconds = 0.0;
        }
        Ok(outs)
    }
}
