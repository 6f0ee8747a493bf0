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
    // the pressures have no diagonal: the pairing ordering where the plain
    // one fails (3-D saddle points)
    let zero: Vec<bool> = (0..n).map(|j| j >= nv).collect();
    let sym = flowlqr::multifrontal::Symbolic::new(&a, None)
        .and_then(|s| s.factor(&a.vals).map(|_| s))
        .or_else(|_| flowlqr::multifrontal::Symbolic::new(&a, Some(&zero)))
        .unwrap();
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
    for nc in [1usize, 2, 3, 4, 10] {
        let rhs = Mat::<f64>::from_fn(n, nc, |i, j| ((i * (j + 1)) % 7) as f64 - 3.0);
        let (plain, trans) = (
            best(|| sym.solve_in_place(&num, false, rhs.clone().as_mut())),
            best(|| sym.solve_in_place(&num, true, rhs.clone().as_mut())),
        );
        println!(
            "{nc} columns: multifrontal {:.2} ms, transposed {:.2} ms (best of 15)",
            plain * 1e3,
            trans * 1e3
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
    for nc in [1usize, 2, 4, 8] {
        let rhs = Mat::<faer::c64>::from_fn(n, nc, |i, j| {
            faer::c64::new(((i * (j + 1)) % 7) as f64 - 3.0, (i % 5) as f64)
        });
        let (plain, trans) = (
            best(|| sym.solve_in_place(&numc, false, rhs.clone().as_mut())),
            best(|| sym.solve_in_place(&numc, true, rhs.clone().as_mut())),
        );
        // the same columns one solve each
        let single = best(|| {
            for c in 0..nc {
                let mut x = rhs.as_ref().subcols(c, 1).to_owned();
                sym.solve_in_place(&numc, false, x.as_mut());
            }
        });
        println!(
            "complex {nc} columns: {:.2} ms, transposed {:.2} ms, one solve per column {:.2} ms (best of 15)",
            plain * 1e3,
            trans * 1e3,
            single * 1e3
        );
    }
}

/// The shortest of 15 runs of `f`, in seconds.
fn best(mut f: impl FnMut()) -> f64 {
    (0..15)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}
