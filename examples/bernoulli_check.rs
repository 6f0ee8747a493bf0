//! The Bernoulli K0 of a bundle against the identities it must satisfy:
//! `cargo run --release --example bernoulli_check -- BUNDLE`.
use faer::Mat;
use flowlqr::closed_loop::ClosedLoop;
use flowlqr::operator::{Operator, Trans};
use flowlqr::system::{gain_blocks, with_operator, WithOperator};

struct Check(Mat<f64>);

impl WithOperator for Check {
    type Output = ();
    fn run<O: Operator>(self, op: &mut O, _s: f64) -> flowlqr::Result<()> {
        let bq = self.0;
        let n = op.n();
        let mut cl = ClosedLoop::new(op, Trans::T, None, bq.clone());
        let opts = flowlqr::spectrum::SpectrumOptions {
            keep_vectors: true,
            ..Default::default()
        };
        let sp = flowlqr::spectrum::rightmost(&mut cl, &opts)?;
        let un = sp.unstable();
        println!("unstable: {}", sp.describe_unstable());
        for e in &un {
            let v = e.vector.as_ref().unwrap();
            let (re, im) = (
                Mat::from_fn(n, 1, |i, _| v[(i, 0)].re),
                Mat::from_fn(n, 1, |i, _| v[(i, 0)].im),
            );
            // T v - λ M v with T = A^T
            let (ar, ai) = (
                op.mul_a(Trans::T, re.as_ref()),
                op.mul_a(Trans::T, im.as_ref()),
            );
            let (mr, mi) = (op.mul_m(re.as_ref()), op.mul_m(im.as_ref()));
            let rr = &ar - e.re * &mr + e.im * &mi;
            let ri = &ai - e.re * &mi - e.im * &mr;
            let pr = op.project(rr.as_ref())?;
            let pi = op.project(ri.as_ref())?;
            println!(
                "eigvec residual projected {:.2e}, unprojected {:.2e}, |Av| {:.2e}",
                (pr.norm_l2().powi(2) + pi.norm_l2().powi(2)).sqrt(),
                (rr.norm_l2().powi(2) + ri.norm_l2().powi(2)).sqrt(),
                ar.norm_l2()
            );
            // on the manifold?
            let sr = op.project(re.as_ref())?;
            println!(
                "||v|| {:.3e}  M-projection defect of M v: {:.2e}",
                re.norm_l2(),
                (&sr - &op.mul_m(op.solve_m(sr.as_ref())?.as_ref())).norm_l2()
            );
        }
        let init = flowlqr::bernoulli::initial_feedback(op, &un, &bq)?;
        let k0t = init.k0.transpose().to_owned();
        let pk = op.project(k0t.as_ref())?;
        println!(
            "||K0|| {:.3e}, ||K0^T - Π~ K0^T|| {:.3e}",
            k0t.norm_l2(),
            (&k0t - &pk).norm_l2()
        );
        // the homogeneous Riccati identity on X0: A^T X0 M + M X0 A - K0^T K0 = 0, tested on random x, y:
        // y^T (A^T X0 M + M X0 A) x with X0 M x = ? needs X0; skip: check the closed loop's eigenvalues
        let cl2 = ClosedLoop::new(op, Trans::T, Some(k0t.clone()), bq.clone());
        let sp2 =
            flowlqr::spectrum::rightmost(&cl2, &flowlqr::spectrum::SpectrumOptions::default())?;
        println!(
            "closed loop K0: verdict {}, rightmost {:?}",
            sp2.verdict_word(),
            sp2.eigenvalues
                .iter()
                .take(4)
                .map(|e| (e.re, e.im))
                .collect::<Vec<_>>()
        );
        Ok(())
    }
}

fn main() -> flowlqr::Result<()> {
    let dir = std::env::args().nth(1).expect("BUNDLE");
    let b = flowlqr::bundle::Bundle::load(std::path::Path::new(&dir))?;
    let (bq, _) = gain_blocks(&b, flowlqr::newton::Equation::Control);
    with_operator(&b, flowlqr::MemoryBudget::Bytes(1 << 30), Check(bq))
}
