//! Measurement for `scripts/bench_distributed.sh`: the Navier-Stokes saddle
//! point `[[Az^T + q Mz, G], [G^T, 0]]` of a bundle at a real shift
//! (q = -1) and a complex one (q = -1 + 10i), factored and solved once by
//! MUMPS over MPI or by the multifrontal LU (what `solve` uses by default).
//!
//! Usage (feature mumps):
//!   mpirun -n R target/release/examples/mumps_lu BUNDLE mumps     # factor + solves
//!   mpirun -n R target/release/examples/mumps_lu BUNDLE analysis  # MUMPS's estimates only
//!   target/release/examples/mumps_lu BUNDLE mf                    # the multifrontal LU
//! One line per shift: `engine ranks kind analysis_s numeric_s solve1_s solve16_s
//! per_rank_MB all_ranks_MB`, sizes in MB of 10^6 bytes (MUMPS's unit).
use faer::{c64, Mat};
use flowlqr::bundle::Bundle;
use flowlqr::factor::{select_engine, LuEngine, Scalar, ShiftedPattern};
use flowlqr::sparse::{block_triplets, Csc};
use std::time::Instant;

fn main() {
    let role = flowlqr::mumps::start().expect("MPI");
    let ranks = match role {
        flowlqr::mumps::Role::Worker => return,
        flowlqr::mumps::Role::Host { ranks } => ranks,
    };
    flowlqr::mumps::configure(flowlqr::mumps::Config {
        icntl: flowlqr::mumps::icntl_from_env().unwrap(),
        ..Default::default()
    });
    let path = std::env::args().nth(1).expect("bundle");
    let mode = std::env::args().nth(2).unwrap_or_else(|| "mumps".into());
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let g = b.g.clone().expect("a bundle with G");
    let (nv, np) = (b.mz.nrows, g.ncols);
    let n = nv + np;
    let (azt, gt) = (b.az.transpose(), g.transpose());
    let base = [(0, 0, &azt), (0, nv, &g), (nv, 0, &gt)];
    let mass = [(0, 0, &b.mz)];
    println!("n = {n}, ranks = {ranks}");
    match mode.as_str() {
        "analysis" => {
            // the union pattern with the values at q = -1
            let (mut r, mut c, mut v) = block_triplets(&base);
            let (rm, cm, vm) = block_triplets(&mass);
            r.extend(rm);
            c.extend(cm);
            v.extend(vm.iter().map(|x| -x));
            let a = Csc::from_triplets(n, n, &r, &c, &v);
            for (kind, est) in [
                ("real", flowlqr::mumps::analysis_estimate(&a, &a.vals)),
                (
                    "complex",
                    flowlqr::mumps::analysis_estimate(
                        &a,
                        &a.vals.iter().map(|&x| c64::new(x, 0.0)).collect::<Vec<_>>(),
                    ),
                ),
            ] {
                let (per_rank, all, entries) = est.unwrap();
                println!(
                    "estimate {ranks} {kind} per_rank_MB {:.1} all_ranks_MB {:.1} factor_entries {entries:.3e}",
                    per_rank as f64 / 1e6,
                    all as f64 / 1e6
                );
            }
        }
        "mumps" | "mf" => {
            select_engine(if mode == "mumps" {
                LuEngine::Mumps
            } else {
                LuEngine::Multifrontal
            })
            .unwrap();
            let pat = ShiftedPattern::new("saddle point", n, &base, &mass).unwrap();
            measure(&pat, -1.0f64, "real", ranks, &mode);
            measure(&pat, c64::new(-1.0, 10.0), "complex", ranks, &mode);
        }
        m => panic!("unknown mode {m}: mumps, analysis or mf"),
    }
    flowlqr::mumps::finish();
}

fn measure<T: Scalar>(pat: &ShiftedPattern, q: T, kind: &str, ranks: usize, mode: &str) {
    let n = pat.n();
    let t = Instant::now();
    let lu = pat.factor(q).unwrap();
    let total = t.elapsed().as_secs_f64();
    let rhs =
        |k: usize| Mat::<T>::from_fn(n, k, |i, j| T::from_f64(((i + 3 * j) % 7) as f64 - 3.0));
    let (mut x1, mut x16) = (rhs(1), rhs(16));
    let t = Instant::now();
    lu.solve_in_place(false, x1.as_mut());
    let s1 = t.elapsed().as_secs_f64();
    let t = Instant::now();
    lu.solve_in_place(false, x16.as_mut());
    let s16 = t.elapsed().as_secs_f64();
    println!(
        "{mode} {ranks} {kind} factor_s {total:.3} solve1_s {s1:.4} solve16_s {s16:.4} per_rank_MB {:.1} [{}]",
        lu.bytes as f64 / 1e6,
        pat.engine()
    );
}
