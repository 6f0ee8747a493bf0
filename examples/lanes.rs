//! Experiment: two threads at once on the paper-level saddle point: a
//! factorization beside solves, two factorizations, two solve streams.
//! Usage: cargo run --release --example lanes -- BUNDLE
use faer::{c64, Mat};
use flowlqr::bundle::Bundle;
use flowlqr::factor::{Ordering, ShiftedPattern};
use std::time::Instant;

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let path = std::env::args().nth(1).expect("bundle");
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let g = b.g.clone().expect("a bundle with G");
    let (nv, np) = (b.mz.nrows, g.ncols);
    let n = nv + np;
    let (azt, gt) = (b.az.transpose(), g.transpose());
    let base = [(0, 0, &azt), (0, nv, &g), (nv, 0, &gt)];
    let mass = [(0, 0, &b.mz)];
    if std::env::args().nth(2).as_deref() == Some("operator") {
        return through_operator(&b);
    }
    let pat = ShiftedPattern::with_ordering("s", n, &base, &mass, Ordering::AmdAta).unwrap();
    let t = Instant::now();
    let l1 = pat.factor(c64::new(0.0, -3.0)).unwrap();
    println!("complex factor alone {:.2} s", t.elapsed().as_secs_f64());
    let solves = |lu: &flowlqr::factor::SparseLu<c64>, k: usize| {
        let mut z = Mat::<c64>::from_fn(n, 1, |i, _| c64::new((i % 7) as f64 - 3.0, 1.0));
        let t = Instant::now();
        for _ in 0..k {
            lu.solve_in_place(false, z.as_mut());
            let s = z.norm_l2();
            z *= faer::Scale(c64::new(1.0 / s, 0.0));
        }
        t.elapsed().as_secs_f64() / k as f64
    };
    println!("solve alone {:.1} ms", 1e3 * solves(&l1, 20));
    std::thread::scope(|s| {
        let h = s.spawn(|| {
            let t = Instant::now();
            let f = pat.factor(c64::new(0.0, -6.0)).unwrap();
            (t.elapsed().as_secs_f64(), f)
        });
        let ms = solves(&l1, 20);
        let (tf, _f) = h.join().unwrap();
        println!(
            "factor beside solves {tf:.2} s, solves beside it {:.1} ms",
            1e3 * ms
        );
    });
    std::thread::scope(|s| {
        let h = s.spawn(|| {
            let t = Instant::now();
            let f = pat.factor(c64::new(0.0, -9.0)).unwrap();
            (t.elapsed().as_secs_f64(), f)
        });
        let t = Instant::now();
        let _f = pat.factor(c64::new(0.0, -12.0)).unwrap();
        let ta = t.elapsed().as_secs_f64();
        let (tb, _g) = h.join().unwrap();
        println!("two factorizations at once {ta:.2} s and {tb:.2} s");
    });
    let l2 = pat.factor(c64::new(0.0, -4.0)).unwrap();
    std::thread::scope(|s| {
        let h = s.spawn(|| solves(&l2, 20));
        let a = solves(&l1, 20);
        println!(
            "two solve streams {:.1} and {:.1} ms",
            1e3 * a,
            1e3 * h.join().unwrap()
        );
    });
}

/// The same through the operator (cache, Woodbury-free solves): a
/// factorization on one thread beside solves on the other.
#[allow(dead_code)]
pub fn through_operator(b: &Bundle) {
    use flowlqr::operator::{Operator, Trans};
    struct W;
    impl flowlqr::system::WithOperator for W {
        type Output = ();
        fn run<O: Operator>(self, op: &mut O, _: f64) -> flowlqr::error::Result<()> {
            let op = &*op;
            let n = op.n();
            let x = Mat::<c64>::from_fn(n, 1, |i, _| c64::new((i % 7) as f64 - 3.0, 1.0));
            let t = Instant::now();
            op.solve_complex(c64::new(0.0, -3.0), Trans::T, x.as_ref())?;
            println!(
                "operator: first complex solve (factor) {:.2} s",
                t.elapsed().as_secs_f64()
            );
            std::thread::scope(|s| {
                let h = s.spawn(|| {
                    let t = Instant::now();
                    op.solve_complex(c64::new(0.0, -6.0), Trans::T, x.as_ref())
                        .unwrap();
                    t.elapsed().as_secs_f64()
                });
                let t = Instant::now();
                for _ in 0..20 {
                    op.solve_complex(c64::new(0.0, -3.0), Trans::T, x.as_ref())
                        .unwrap();
                }
                let ms = t.elapsed().as_secs_f64() * 50.0;
                println!(
                    "operator: factor beside solves {:.2} s, solves {ms:.1} ms",
                    h.join().unwrap()
                );
            });
            Ok(())
        }
    }
    flowlqr::system::with_operator(b, flowlqr::MemoryBudget::Bytes(usize::MAX / 4), W).unwrap();
}
