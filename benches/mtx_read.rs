//! Matrix Market reading speed: `cargo bench --bench mtx_read [-- SIZE_MB]`.
//!
//! Generates a `coordinate real general` file of at least SIZE_MB megabytes
//! (default 120) with a finite-element-like pattern and full 17-digit values,
//! then prints MB/s for this crate's reader and, for comparison, sprs's.
use std::io::Write;
use std::time::Instant;

fn main() {
    let mb: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(120.0);
    let dir = std::env::temp_dir().join(format!("flowlqr-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("big.mtx");
    // ~34 bytes per entry
    let nnz = (mb * 1e6 / 34.0) as usize;
    let n = nnz / 20;
    {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        writeln!(
            w,
            "%%MatrixMarket matrix coordinate real general\n% benchmark"
        )
        .unwrap();
        writeln!(w, "{n} {n} {}", (n * 20)).unwrap();
        let mut s: u64 = 12345;
        for j in 0..n {
            for k in 0..20 {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let i = (j + k * 37 + (s >> 60) as usize) % n;
                let v = ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
                    * 10f64.powi(((s >> 3) % 7) as i32 - 3);
                writeln!(w, "{} {} {:e}", i + 1, j + 1, v).unwrap();
            }
        }
    }
    let bytes = std::fs::metadata(&path).unwrap().len() as f64 / 1e6;
    println!("file: {:.1} MB, {} entries, n = {}", bytes, n * 20, n);
    let t = Instant::now();
    let a = flowlqr::mtx::read(&path).unwrap();
    let t_ours = t.elapsed().as_secs_f64();
    println!(
        "flowlqr::mtx::read  {:8.2} s  {:8.1} MB/s  (nnz after summing duplicates {})",
        t_ours,
        bytes / t_ours,
        a.nnz()
    );
    drop(a);
    let t = Instant::now();
    let b: sprs::TriMat<f64> = sprs::io::read_matrix_market(&path).unwrap();
    let csc: sprs::CsMat<f64> = b.to_csc();
    let t_sprs = t.elapsed().as_secs_f64();
    println!(
        "sprs::io (to CSC)   {:8.2} s  {:8.1} MB/s  (nnz {})",
        t_sprs,
        bytes / t_sprs,
        csc.nnz()
    );
    println!("ratio sprs / flowlqr time: {:.2}", t_sprs / t_ours);
    std::fs::remove_dir_all(&dir).ok();
}
