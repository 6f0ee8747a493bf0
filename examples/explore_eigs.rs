use faer::linalg::solvers::Solve;
use flowlqr::{dense, synthetic::Synthetic};
fn main() {
    for (sigma, wx, wy) in [
        (3.5, 0.2, 0.05),
        (4.0, 0.3, 0.05),
        (4.0, 0.4, 0.1),
        (4.5, 0.3, 0.1),
        (3.5, 0.3, 0.0),
    ] {
        let b = Synthetic {
            nx: 10,
            ny: 8,
            sigma,
            wind: (wx, wy),
            velocity_output: true,
            ..Default::default()
        }
        .bundle();
        let (m, a, gt) = dense::dense_system(&b);
        let th = dense::null_basis(&gt).unwrap();
        let f = (th.transpose() * &m * &th)
            .partial_piv_lu()
            .solve(th.transpose() * &a * &th);
        let ev = f.eigenvalues().unwrap();
        let mut v: Vec<_> = ev
            .iter()
            .filter(|z| z.re > 0.0 && z.im >= 0.0)
            .map(|z| format!("{:.3}{:+.3}i", z.re, z.im))
            .collect();
        v.sort();
        println!(
            "sigma {sigma} wind ({wx},{wy}): {} unstable: {:?}",
            v.len(),
            v
        );
    }
}
