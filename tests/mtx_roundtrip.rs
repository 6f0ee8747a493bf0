//! Matrix Market writing reads back bit for bit; gzip is read transparently.
use faer::Mat;
use flowlqr::mtx::{self, MtxData};
use flowlqr::sparse::Csc;
use std::io::Write;

fn tmpdir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("flowlqr-test-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn awkward(k: usize) -> f64 {
    let v = [
        0.1,
        -1.0 / 3.0,
        5e-324,
        1.7976931348623157e308,
        -2.2250738585072014e-308,
        123456789.123456789,
        1e-17,
        -0.0,
        2.0f64.sqrt(),
    ];
    v[k % v.len()] / (1.0 + k as f64 * 1e-9)
}

#[test]
fn sparse_and_dense_round_trip_bit_for_bit() {
    let d = tmpdir("rt");
    let (mut r, mut c, mut v) = (vec![], vec![], vec![]);
    for k in 0..200 {
        r.push((k * 7) % 50);
        c.push((k * 13) % 40);
        v.push(awkward(k));
    }
    let a = Csc::from_triplets(50, 40, &r, &c, &v);
    mtx::write_sparse(&d.join("a.mtx"), &a, "test\nsecond comment line").unwrap();
    let b = mtx::read(&d.join("a.mtx")).unwrap().into_sparse();
    assert_eq!(a.colptr, b.colptr);
    assert_eq!(a.rowidx, b.rowidx);
    assert!(a
        .vals
        .iter()
        .zip(&b.vals)
        .all(|(x, y)| x.to_bits() == y.to_bits()));

    let m = Mat::from_fn(17, 3, |i, j| awkward(i * 3 + j));
    mtx::write_dense(&d.join("m.mtx"), m.as_ref(), "").unwrap();
    match mtx::read(&d.join("m.mtx")).unwrap() {
        MtxData::Dense(x) => {
            for j in 0..3 {
                for i in 0..17 {
                    assert_eq!(x[(i, j)].to_bits(), m[(i, j)].to_bits());
                }
            }
        }
        _ => panic!("array file must read as dense"),
    }
    // no temporary files are left behind
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn gzip_files_are_read() {
    let d = tmpdir("gz");
    let text = "%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1.5\n2 1 -2\n";
    let f = std::fs::File::create(d.join("a.mtx.gz")).unwrap();
    let mut e = flate2::write::GzEncoder::new(f, flate2::Compression::default());
    e.write_all(text.as_bytes()).unwrap();
    e.finish().unwrap();
    let a = mtx::read(&d.join("a.mtx.gz")).unwrap().into_sparse();
    assert_eq!((a.get(0, 0), a.get(1, 0)), (1.5, -2.0));
    std::fs::remove_dir_all(&d).ok();
}
