//! Experiment: cost of a triangular solve pair with 1, 2, 4, 8 right-hand
//! sides, real and complex, on a bundle's saddle point (paper level: the
//! supernodal LU, or the multifrontal one that the solver uses with a
//! second argument `mf`). Usage: cargo run --release --example
//! solve_columns -- BUNDLE [mf]; each time is the fastest of `REPS` calls
//! (default 20), each call on a fresh copy of the same right-hand side
//! (solving in place again and again would iterate `x <- A^-1 x` towards
//! overflow or subnormal numbers). With `SERIES=N` only one-column complex
//! solves: the mean of `N` back to back and the fastest.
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
    let ordering = match std::env::args().nth(2).as_deref() {
        Some("mf") => Ordering::Multifrontal,
        _ => Ordering::AmdAta,
    };
    let pat = ShiftedPattern::with_ordering("s", n, &base, &mass, ordering).unwrap();
    let t = Instant::now();
    let lr = pat.factor(-1.0f64).unwrap();
    println!("n = {n}; real factor {:.2} s", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let lc = pat.factor(c64::new(0.0, -3.0)).unwrap();
    println!(
        "complex factor {:.2} s; bytes real {} complex {}",
        t.elapsed().as_secs_f64(),
        lr.bytes,
        lc.bytes
    );
    // SERIES=N: N one-column complex solves back to back, their mean
    // (what a Krylov run's solves see), beside the fastest of REPS
    if let Some(count) = std::env::var("SERIES")
        .ok()
        .and_then(|c| c.parse::<usize>().ok())
    {
        let z0 = complex_rhs(n, 1);
        let t = Instant::now();
        for _ in 0..count.max(1) {
            lc.solve_in_place(false, z0.clone().as_mut());
        }
        let mean = t.elapsed().as_secs_f64() / count.max(1) as f64;
        let fastest = per_solve(|| lc.solve_in_place(false, z0.clone().as_mut()));
        println!(
            "one complex column: mean of {count} {:.3} ms, fastest {:.3} ms",
            mean * 1e3,
            fastest * 1e3
        );
        return;
    }
    for k in [1usize, 2, 4, 8, 16] {
        let x0 = Mat::<f64>::from_fn(n, k, |i, j| ((i + j) % 7) as f64 - 3.0);
        let tr = per_solve(|| lr.solve_in_place(false, x0.clone().as_mut()));
        let z0 = complex_rhs(n, k);
        let tc = per_solve(|| lc.solve_in_place(false, z0.clone().as_mut()));
        println!(
            "{k:>2} columns: real {:.1} ms ({:.1} per column), complex {:.1} ms ({:.1} per column)",
            tr * 1e3,
            tr * 1e3 / k as f64,
            tc * 1e3,
            tc * 1e3 / k as f64
        );
    }
    // two solves at once, one per core (as the spectrum's two lanes run)
    for k in [1usize, 2, 4, 8] {
        let tc = per_solve(|| {
            std::thread::scope(|scope| {
                for _ in 0..2 {
                    scope.spawn(|| lc.solve_in_place(false, complex_rhs(n, k).as_mut()));
                }
            })
        });
        println!(
            "{k:>2} columns, two solves at once: complex {:.1} ms each ({:.1} per column)",
            tc * 1e3,
            tc * 1e3 / k as f64
        );
    }
}

/// Seconds per call of `solve`: the fastest of `REPS` calls (default 20;
/// the fastest is the least disturbed by whatever else the machine runs).
fn per_solve(mut solve: impl FnMut()) -> f64 {
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(20);
    (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            solve();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// A complex right-hand side of `k` columns.
fn complex_rhs(n: usize, k: usize) -> Mat<c64> {
    Mat::from_fn(n, k, |i, j| c64::new(((i + j) % 7) as f64 - 3.0, 1.0))
}
