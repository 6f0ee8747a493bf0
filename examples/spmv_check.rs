//! Experiment: the products with a bundle's `Mz` and `Az` on several columns
//! (`Csc::mul`, faer's sparse-dense products) against a plain loop over the
//! columns (about what `Csc::mul_acc` was before commit db84e22, 2026-12-17, which also
//! copied each column first: 1.7-1.9 ms on the reactor's `Mz` x 3 columns).
//! Usage: spmv_check BUNDLE [columns]
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::sparse::Csc;
use std::time::Instant;

/// `A x`, one column after the other, scattering each column of `A`.
fn plain_loop(a: &Csc, x: &Mat<f64>) -> Mat<f64> {
    let mut y = Mat::zeros(a.nrows, x.ncols());
    let mut ys = vec![0.0; a.nrows];
    for c in 0..x.ncols() {
        ys.fill(0.0);
        for j in 0..a.ncols {
            let xj = x[(j, c)];
            let (ri, vi) = a.col(j);
            for (&i, &v) in ri.iter().zip(vi) {
                ys[i] += v * xj;
            }
        }
        for (i, &v) in ys.iter().enumerate() {
            y[(i, c)] = v;
        }
    }
    y
}

/// Milliseconds per call of `f`, over 20 calls, and its last result.
fn time(mut f: impl FnMut() -> Mat<f64>) -> (f64, Mat<f64>) {
    let t = Instant::now();
    let mut y = f();
    for _ in 1..20 {
        y = f();
    }
    (t.elapsed().as_secs_f64() / 20.0 * 1e3, y)
}

fn main() {
    let path = std::env::args().nth(1).expect("bundle");
    let k: usize = std::env::args().nth(2).map_or(3, |s| s.parse().unwrap());
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let x = Mat::<f64>::from_fn(b.mz.ncols, k, |i, j| ((i * (j + 1)) % 7) as f64 - 3.0);
    for (name, m) in [("Mz", &b.mz), ("Az", &b.az)] {
        let (fast, y) = time(|| m.mul(false, x.as_ref()));
        let (fast_t, _) = time(|| m.mul(true, x.as_ref()));
        let (slow, z) = time(|| plain_loop(m, &x));
        println!(
            "{name} (nnz {}) times {k} columns: Csc::mul {fast:.3} ms, transposed {fast_t:.3} ms, plain loop {slow:.3} ms ({:.1}x); difference {:.1e}",
            m.nnz(),
            slow / fast,
            (&y - &z).norm_l2() / z.norm_l2()
        );
    }
}
