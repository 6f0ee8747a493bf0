//! Experiment: RADI (Penzl shifts of the open loop, cycled) against
//! Newton-ADI on a stable bundle: time, steps, and the difference of the
//! gains. Usage: cargo run --release --example radi_vs_newton -- BUNDLE [TOL]
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::closed_loop::ClosedLoop;
use flowlqr::newton::{Equation, NewtonOptions};
use flowlqr::operator::Operator;
use flowlqr::radi::{radi, RadiOptions, RadiResult};
use flowlqr::shifts::penzl;
use flowlqr::system::{gain_blocks, solve_bundle, with_operator, WithOperator};
use std::time::Instant;

struct Run(Mat<f64>, Mat<f64>, f64);

impl WithOperator for Run {
    type Output = (RadiResult, f64);
    fn run<O: Operator>(self, op: &mut O, _: f64) -> flowlqr::Result<(RadiResult, f64)> {
        let t = Instant::now();
        let r0 = op.project(self.1.as_ref())?;
        let shifts = {
            let mut cl = ClosedLoop::new(op, Equation::Control.trans(), None, self.0.clone());
            penzl(&mut cl, 50, 25, 20)?.0
        };
        let opts = RadiOptions {
            tol: self.2,
            max_steps: 3000,
            shifts: Default::default(),
            prior: Vec::new(),
            avoid: Vec::new(),
        };
        let r = radi(
            op,
            Equation::Control.trans(),
            &self.0,
            r0,
            None,
            &shifts,
            &opts,
            &mut |_| {},
        )?;
        Ok((r, t.elapsed().as_secs_f64()))
    }
}

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let path = std::env::args().nth(1).expect("bundle");
    let tol: f64 = std::env::args()
        .nth(2)
        .map_or(1e-10, |s| s.parse().unwrap());
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let (bq, cq) = gain_blocks(&b, Equation::Control);
    let (r, t_radi) =
        with_operator(&b, flowlqr::MemoryBudget::Bytes(8 << 30), Run(bq, cq, tol)).unwrap();
    let last = r.steps.last().unwrap();
    println!(
        "RADI: {} ({}), {} steps, rank {}, normalized residual {:.2e}, {t_radi:.2} s",
        if r.converged {
            "converged"
        } else {
            "not converged"
        },
        r.why,
        last.step,
        last.rank,
        last.residual
    );
    let t = Instant::now();
    let opts = NewtonOptions {
        residual_tol: Some(tol),
        ..Default::default()
    };
    let out = solve_bundle(
        &b,
        None,
        &opts,
        flowlqr::MemoryBudget::Bytes(8 << 30),
        &mut |_| {},
    )
    .unwrap();
    let t_newton = t.elapsed().as_secs_f64();
    let k = r.kt.transpose().to_owned();
    let diff = (&k - &out.result.k).norm_l2() / out.result.k.norm_l2();
    println!(
        "Newton-ADI: {} steps, residual {:.2e}, {t_newton:.2} s; relative difference of K {diff:.2e}; RADI / Newton time {:.2}",
        out.result.steps.len(),
        out.result.steps.last().unwrap().residual,
        t_radi / t_newton
    );
}
