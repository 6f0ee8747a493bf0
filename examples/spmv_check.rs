//! Experiment: the products with the mass and system matrices of a bundle,
//! several columns at once. Usage: spmv_check BUNDLE [columns]
use faer::Mat;
use flowlqr::bundle::Bundle;
use std::time::Instant;

fn main() {
    let path = std::env::args().nth(1).expect("bundle");
    let k: usize = std::env::args().nth(2).map_or(3, |s| s.parse().unwrap());
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let n = b.mz.nrows;
    let x = Mat::<f64>::from_fn(n, k, |i, j| ((i * (j + 1)) % 7) as f64 - 3.0);
    let mzt = b.mz.transpose();
    for (name, m, trans) in [
        ("Mz scatter", &b.mz, false),
        ("Mz^T gather", &mzt, true),
        ("Az scatter", &b.az, false),
        ("Az gather", &b.az, true),
    ] {
        let t = Instant::now();
        let mut y = Mat::zeros(n, k);
        for _ in 0..20 {
            y = m.mul(trans, x.as_ref());
        }
        println!(
            "{name}: {:.3} ms per product of {k} columns (nnz {}), |y| {:.3e}",
            t.elapsed().as_secs_f64() / 20.0 * 1e3,
            m.nnz(),
            y.norm_l2()
        );
    }
    for (name, m, trans) in [("faer Mz", &b.mz, false), ("faer Mz^T", &b.mz, true)] {
        let t = Instant::now();
        let mut y = Mat::zeros(n, k);
        let v = m.faer_view(&m.vals);
        for _ in 0..20 {
            if trans {
                faer::sparse::linalg::matmul::dense_sparse_matmul(
                    y.as_mut().transpose_mut(),
                    faer::Accum::Replace,
                    x.as_ref().transpose(),
                    v,
                    1.0,
                    faer::Par::Seq,
                );
            } else {
                faer::sparse::linalg::matmul::sparse_dense_matmul(
                    y.as_mut(),
                    faer::Accum::Replace,
                    v,
                    x.as_ref(),
                    1.0,
                    faer::Par::Seq,
                );
            }
        }
        println!(
            "{name}: {:.3} ms per product of {k} columns, |y| {:.3e}",
            t.elapsed().as_secs_f64() / 20.0 * 1e3,
            y.norm_l2()
        );
    }
}
