//! A K file against the dense reference gain of a small bundle (λ = 1):
//! `cargo run --release --example dense_check -- BUNDLE K.mtx`.
use faer::Mat;

fn main() -> flowlqr::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let b = flowlqr::bundle::Bundle::load(std::path::Path::new(&args[1]))?;
    let k = flowlqr::mtx::read(std::path::Path::new(&args[2]))?.into_dense();
    let (m, a, gt) = flowlqr::dense::dense_system(&b);
    let s = b.sizes();
    let n = s.n();
    let bq = Mat::from_fn(n, s.m, |i, j| if i < s.nv { b.bz[(i, j)] } else { 0.0 });
    let cq = Mat::from_fn(n, s.p, |i, j| {
        let cz =
            b.cz.as_ref()
                .map_or(0.0, |c| if i < s.nv { c[(j, i)] } else { 0.0 });
        let cc =
            b.cc.as_ref()
                .map_or(0.0, |c| if i >= s.nv { c[(j, i - s.nv)] } else { 0.0 });
        cz + cc
    });
    let kref = flowlqr::dense::reference_gain(&m, &a, &gt, &bq, &cq, 1.0)?;
    println!(
        "||K - Kref|| / ||Kref|| = {:.3e}  (||Kref|| = {:.3e})",
        (&k - &kref).norm_l2() / kref.norm_l2(),
        kref.norm_l2()
    );
    Ok(())
}
