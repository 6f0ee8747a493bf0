//! Experiment: the multifrontal symmetric-pattern LU against faer's LU on a
//! bundle's Navier-Stokes saddle point. Usage: mf_check BUNDLE [q]
use faer::Mat;
use flowlqr::bundle::Bundle;
use flowlqr::sparse::Csc;
use std::time::Instant;

fn main() {
    let path = std::env::args().nth(1).expect("bundle");
    let q: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(-1.0);
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let g = b.g.clone().expect("G");
    let (nv, np) = (b.mz.nrows, g.ncols);
    let n = nv + np;
    let (azt, gt) = (b.az.transpose(), g.transpose());
    let a = Csc::from_blocks(
        n,
        n,
        &[
            (0, 0, &azt.add_scaled(1.0, &b.mz, q)),
            (0, nv, &g),
            (nv, 0, &gt),
        ],
    );
    let t = Instant::now();
    let sym = flowlqr::multifrontal::Symbolic::new(&a, None).unwrap();
    println!(
        "symbolic {:.3} s, factor values {} ({:.0} MiB real)",
        t.elapsed().as_secs_f64(),
        sym.factor_len(),
        sym.factor_bytes(8) as f64 / 1048576.0
    );
    let t = Instant::now();
    let num = sym.factor(&a.vals).unwrap();
    println!("numeric {:.3} s", t.elapsed().as_secs_f64());
    let be = num.backward_error(&sym, &a, &a.vals);
    println!("backward error {be:.2e}");
    let rhs = Mat::<f64>::from_fn(n, 3, |i, j| ((i * (j + 1)) % 7) as f64 - 3.0);
    for tr in [false, true] {
        let mut x = rhs.clone();
        let t = Instant::now();
        sym.solve_in_place(&num, tr, x.as_mut());
        let ts = t.elapsed().as_secs_f64();
        let ax = a.mul(tr, x.as_ref());
        println!(
            "transpose {tr}: solve 3 cols {ts:.4} s, residual {:.2e} (|x| {:.3e})",
            (&ax - &rhs).norm_l2() / rhs.norm_l2(),
            x.norm_l2()
        );
    }
    for nc in [1usize, 3, 10] {
        let rhs = Mat::<f64>::from_fn(n, nc, |i, j| ((i * (j + 1)) % 7) as f64 - 3.0);
        let t = Instant::now();
        for _ in 0..5 {
            let mut x = rhs.clone();
            sym.solve_in_place(&num, false, x.as_mut());
        }
        let ts = t.elapsed().as_secs_f64() / 5.0;
        let lu = flowlqr::factor::ShiftedPattern::with_ordering(
            "x",
            n,
            &[(0, 0, &a)],
            &[],
            if n >= 20_000 {
                flowlqr::factor::Ordering::AmdAta
            } else {
                flowlqr::factor::Ordering::Colamd
            },
        )
        .unwrap()
        .factor(0.0f64)
        .unwrap();
        let t = Instant::now();
        for _ in 0..5 {
            let mut x = rhs.clone();
            lu.solve_in_place(false, x.as_mut());
        }
        let tf = t.elapsed().as_secs_f64() / 5.0;
        println!(
            "{nc} columns: multifrontal {:.2} ms, faer general LU {:.2} ms",
            ts * 1e3,
            tf * 1e3
        );
    }
    // a complex shift: `q M + 3i M` on the velocity block's diagonal
    let mut av: Vec<faer::c64> = a.vals.iter().map(|&v| faer::c64::new(v, 0.0)).collect();
    for j in 0..nv {
        let k = a.colptr[j] + a.col(j).0.binary_search(&j).expect("a diagonal entry");
        av[k].im = 3.0 * b.mz.get(j, j);
    }
    let numc = sym.factor(&av).unwrap();
    println!(
        "complex backward error {:.2e}",
        numc.backward_error(&sym, &a, &av)
    );
}
