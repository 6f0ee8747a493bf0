//! Experiment: the fill-reducing orderings of `flowlqr::factor` on the
//! Navier-Stokes saddle point [[Az^T + q Mz, G], [G^T, 0]] of a bundle:
//! faer's LU with COLAMD, and faer's supernodal LU with AMD orderings of the
//! pattern of A^T A (the general LU of `solve` from 20 000 unknowns) and of A + A^T,
//! and the multifrontal LU on `A + A^T` (what `solve` uses).
//! Usage: cargo run --release --example lu_ordering -- BUNDLE [colamd|ata|amd|mf|mf-amd|mf-nd]
//! (`mf` chooses between AMD and METIS by the smaller factor; `mf-amd`, `mf-nd` force one)
//! (one variant per process measures its memory growth cleanly).
//! `REPEAT=N` factors N times more into the storage the first one leaves
//! (what a run's later factorizations of the pattern cost: no fresh pages);
//! with `COMPLEX=1` those factor the complex shift `q + 3i`.
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::factor::{Ordering, ShiftedPattern};
use std::time::Instant;

fn rss() -> f64 {
    flowlqr::report::rss_bytes().unwrap_or(0) as f64 / 1048576.0
}

fn main() {
    let threads: usize = std::env::var("THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(1);
    faer::set_global_parallelism(if threads > 1 {
        faer::Par::rayon(threads)
    } else {
        faer::Par::Seq
    }); // Seq as `solve` runs by default
    let repeat: usize = std::env::var("REPEAT")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(0);
    // COMPLEX=1: the repeats factor the complex shift q + 3i instead
    let complex = std::env::var("COMPLEX").is_ok_and(|c| c == "1");
    let path = std::env::args().nth(1).expect("bundle");
    let only = std::env::args().nth(2);
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let g = b.g.clone().expect("a bundle with G");
    let (nv, np) = (b.mz.nrows, g.ncols);
    let n = nv + np;
    let (azt, gt) = (b.az.transpose(), g.transpose());
    let base = [(0, 0, &azt), (0, nv, &g), (nv, 0, &gt)];
    let mass = [(0, 0, &b.mz)];
    let q = -1.0;
    let rhs = Mat::<f64>::from_fn(n, 1, |i, _| (i % 7) as f64 - 3.0);
    println!("n = {n}");
    for (name, ordering) in [
        ("colamd", Ordering::Colamd),
        ("ata", Ordering::AmdAta),
        ("amd", Ordering::AmdSym),
        ("mf", Ordering::Multifrontal),
        ("mf-amd", Ordering::MultifrontalAmd),
        ("mf-nd", Ordering::MultifrontalNd),
    ] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let t = Instant::now();
        let pat = ShiftedPattern::with_ordering(name, n, &base, &mass, ordering).unwrap();
        let engine_before = pat.engine();
        let ts = t.elapsed().as_secs_f64();
        let r0 = rss();
        let t = Instant::now();
        let lu = pat.factor(q).unwrap();
        let tn = t.elapsed().as_secs_f64();
        let grown = rss() - r0;
        // again, into the storage the first one leaves (what a run's later
        // factorizations of this pattern see)
        let again: Vec<String> = (0..repeat)
            .map(|_| {
                let t = Instant::now();
                match complex {
                    true => drop(pat.factor(faer::c64::new(q, 3.0)).unwrap()),
                    false => drop(pat.factor(q).unwrap()),
                }
                format!("{:.2}", t.elapsed().as_secs_f64())
            })
            .collect();
        let mut x = rhs.clone();
        let t = Instant::now();
        lu.solve_in_place(false, x.as_mut());
        let tsol = t.elapsed().as_secs_f64();
        println!(
            "{name:>6} ({ordering:?}, {}): ordering + symbolic {ts:.2} s, numeric {tn:.2} s, \
             solve {tsol:.3} s, memory +{grown:.0} MiB, |x| {:.6e} [{engine_before}]{}",
            pat.engine(),
            x.norm_l2(),
            if again.is_empty() {
                String::new()
            } else {
                format!("; again {} s", again.join(", "))
            }
        );
    }
}
