//! Experiment: faer's sparse LU with its COLAMD ordering against the
//! low-level supernodal LU with AMD orderings of the symmetric pattern A + A^T
//! and of the pattern of A^T A, on
//! the Navier-Stokes saddle point [[Az^T + q Mz, G], [G^T, 0]] of a bundle.
//! Usage: cargo run --release --example lu_ordering -- BUNDLE
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::factor::PartialPivLuParams;
use faer::linalg::solvers::SolveCore;
use faer::perm::PermRef;
use faer::sparse::linalg::lu::supernodal;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::linalg::{amd, qr, SymbolicSupernodalParams};
use faer::{Conj, Mat, Par, Spec};
use flowlqr::bundle::Bundle;
use flowlqr::sparse::Csc;
use std::time::Instant;

fn rss() -> f64 {
    flowlqr::report::rss_bytes().unwrap_or(0) as f64 / 1048576.0
}

fn main() {
    faer::set_global_parallelism(Par::Seq); // as `solve` runs by default
    let path = std::env::args().nth(1).expect("bundle");
    // optional second argument: only one variant (colamd, amd, ata), so that
    // the memory growth of each is measured in a fresh process
    let only = std::env::args().nth(2);
    let run = |v: &str| only.as_deref().is_none_or(|o| o == v);
    let b = Bundle::load(std::path::Path::new(&path)).unwrap();
    let (nv, np) = (b.mz.nrows, b.g.as_ref().unwrap().ncols);
    let g = b.g.clone().unwrap();
    let gt = g.transpose();
    let a = b.az.transpose().add_scaled(1.0, &b.mz, -1.0);
    let k = Csc::from_blocks(nv + np, nv + np, &[(0, 0, &a), (0, nv, &g), (nv, 0, &gt)]);
    let n = k.nrows;
    let kt = k.transpose();
    let rhs = Mat::<f64>::from_fn(n, 1, |i, _| (i % 7) as f64 - 3.0);
    println!("n = {n}, nnz = {}", k.nnz());

    // (a) faer's default
    if run("colamd") {
        let r0 = rss();
        let t = Instant::now();
        let sym = SymbolicLu::try_new(k.symbolic()).unwrap();
        let ts = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let lu = Lu::try_new_with_symbolic(sym, k.faer_view(&k.vals)).unwrap();
        let tn = t.elapsed().as_secs_f64();
        let mut x = rhs.clone();
        let t = Instant::now();
        lu.solve_in_place_with_conj(Conj::No, x.as_mut());
        let tsol = t.elapsed().as_secs_f64();
        let res = k.mul(false, x.as_ref()) - &rhs;
        println!("COLAMD: symbolic {ts:.2} s numeric {tn:.2} s solve {tsol:.3} s, memory +{:.0} MiB, residual {:.1e}", rss() - r0, res.norm_l2());
        drop(lu);
    }

    // (b) AMD of the symmetric pattern A + A^T
    if run("amd") {
        let t = Instant::now();
        let (fwd, inv) = amd_order(&k);
        println!("AMD order of A + A^T: {:.2} s", t.elapsed().as_secs_f64());
        supernodal_run("AMD(A+A^T)", &k, &kt, &fwd, &inv, &rhs);
    }
    if !run("ata") {
        return;
    }

    // (c) AMD of the pattern of A^T A, whose Cholesky structure is the one
    // faer's supernodal LU takes (COLAMD approximates exactly this ordering)
    let t = Instant::now();
    let ata = ata_pattern(&k);
    let (fwd, inv) = amd_order(&ata);
    println!(
        "AMD order of A^T A (nnz {}): {:.2} s",
        ata.nnz(),
        t.elapsed().as_secs_f64()
    );
    supernodal_run("AMD(A^T A)", &k, &kt, &fwd, &inv, &rhs);
}

/// The pattern of `A^T A` (values 1).
fn ata_pattern(a: &Csc) -> Csc {
    let at = a.transpose(); // column r of at = row r of a
    let n = a.ncols;
    let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
    for r in 0..at.ncols {
        let (ri, _) = at.col(r);
        for &j in ri {
            cols[j].extend_from_slice(ri);
        }
    }
    let (mut rr, mut cc, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    for (j, c) in cols.iter_mut().enumerate() {
        c.sort_unstable();
        c.dedup();
        for &i in c.iter() {
            rr.push(i);
            cc.push(j);
            vv.push(1.0);
        }
    }
    Csc::from_triplets(n, n, &rr, &cc, &vv)
}

fn amd_order(a: &Csc) -> (Vec<usize>, Vec<usize>) {
    let n = a.nrows;
    let (mut fwd, mut inv) = (vec![0usize; n], vec![0usize; n]);
    let mut mem = MemBuffer::new(amd::order_maybe_unsorted_scratch::<usize>(n, a.nnz()));
    amd::order_maybe_unsorted(
        &mut fwd,
        &mut inv,
        a.symbolic(),
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .unwrap();
    (fwd, inv)
}

/// faer's low-level supernodal LU with the column permutation `fwd`.
fn supernodal_run(name: &str, k: &Csc, kt: &Csc, fwd: &[usize], inv: &[usize], rhs: &Mat<f64>) {
    let n = k.nrows;
    let r0 = rss();
    let t = Instant::now();
    let nnz = k.nnz();
    let req = StackReq::any_of(&[
        qr::col_etree_scratch::<usize>(n, n),
        qr::postorder_scratch::<usize>(n),
        qr::column_counts_aat_scratch::<usize>(n, n),
        supernodal::factorize_supernodal_symbolic_lu_scratch::<usize>(n, n),
    ]);
    let _ = nnz;
    let mut mem = MemBuffer::new(req);
    let stack = MemStack::new(&mut mem);
    let perm = PermRef::new_checked(fwd, inv, n);
    let mut etree = vec![0usize; n];
    let et = qr::col_etree(k.symbolic(), Some(perm), &mut etree, stack);
    let mut post = vec![0usize; n];
    qr::postorder(&mut post, et, stack);
    let mut counts = vec![0usize; n];
    let mut min_col = vec![0usize; n];
    let et = qr::col_etree(k.symbolic(), Some(perm), &mut etree, stack);
    qr::column_counts_ata(
        &mut counts,
        &mut min_col,
        kt.symbolic(),
        Some(perm),
        et,
        &post,
        stack,
    );
    let et = qr::col_etree(k.symbolic(), Some(perm), &mut etree, stack);
    let symb = supernodal::factorize_supernodal_symbolic_lu::<usize>(
        k.symbolic(),
        Some(perm),
        &min_col,
        et,
        &counts,
        stack,
        SymbolicSupernodalParams::default(),
    )
    .unwrap();
    let ts = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let params: Spec<PartialPivLuParams, f64> = Default::default();
    let mut mem = MemBuffer::new(supernodal::factorize_supernodal_numeric_lu_scratch::<
        usize,
        f64,
    >(&symb, params));
    let stack = MemStack::new(&mut mem);
    let (mut rp, mut rpi) = (vec![0usize; n], vec![0usize; n]);
    let mut lu = supernodal::SupernodalLu::<usize, f64>::new();
    supernodal::factorize_supernodal_numeric_lu(
        &mut rp,
        &mut rpi,
        &mut lu,
        k.faer_view(&k.vals),
        kt.faer_view(&kt.vals),
        perm,
        &symb,
        Par::Seq,
        stack,
        params,
    )
    .unwrap();
    let tn = t.elapsed().as_secs_f64();
    let mut x = rhs.clone();
    let mut work = x.clone();
    let t = Instant::now();
    lu.solve_in_place_with_conj(
        PermRef::new_checked(&rp, &rpi, n),
        perm,
        Conj::No,
        x.as_mut(),
        Par::Seq,
        work.as_mut(),
    );
    let tsol = t.elapsed().as_secs_f64();
    let res = k.mul(false, x.as_ref()) - rhs;
    println!("{name}: symbolic {ts:.2} s numeric {tn:.2} s solve {tsol:.3} s, memory +{:.0} MiB, residual {:.1e}", rss() - r0, res.norm_l2());
}
