//! The search region of a bundle's open loop (the numerical range bound of
//! `analysis::region`) beside the rightmost eigenvalues the default spectrum
//! finds. Usage: cargo run --release --example region_check -- BUNDLE [K.mtx]
use flowlqr::bundle::Bundle;
use flowlqr::closed_loop::ClosedLoop;
use flowlqr::newton::Equation;
use flowlqr::operator::Operator;
use flowlqr::region::{search_region, RegionOptions};
use flowlqr::system::{gain_blocks, with_operator, WithOperator};
use flowlqr::MemoryBudget;

struct Work(faer::Mat<f64>, Option<faer::Mat<f64>>);
impl WithOperator for Work {
    type Output = ();
    fn run<O: Operator>(self, op: &mut O, _s: f64) -> flowlqr::Result<()> {
        let kt = self.1.map(|k| k.transpose().to_owned());
        let cl = ClosedLoop::new(op, Equation::Control.trans(), kt, self.0);
        let r = search_region(&cl, &RegionOptions::default())?;
        println!("{}", serde_json::to_string_pretty(&r).unwrap());
        println!("polygon {:?}", r.polygon());
        Ok(())
    }
}

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let path = std::env::args().nth(1).expect("bundle");
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let k = std::env::args().nth(2).map(|f| {
        flowlqr::mtx::read(std::path::Path::new(&f))
            .unwrap()
            .try_into_dense()
            .unwrap()
    });
    let bq = gain_blocks(&b, Equation::Control).0;
    with_operator(&b, MemoryBudget::planned(), Work(bq, k)).unwrap();
}
