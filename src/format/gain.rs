//! Gain files: a feedback `K` (or a filter gain's transpose `L^T`) as the
//! commands read it from `--k`, `--k0` and `--controller`: dense or sparse
//! Matrix Market, `rows x n` as `solve` writes it, or `n x rows` (then
//! transposed), with sizes checked against the bundle before the entries
//! are read.

use crate::error::{Error, Result};
use crate::format::mtx;
use faer::Mat;
use std::path::Path;

/// The gain `name` in `f` as a `rows x n` matrix (an `n x rows` file is
/// transposed). Errors name the file and the matrix: not Matrix Market,
/// larger than the bundle could need (refused from the size line), or of
/// another size.
pub fn read(f: &Path, name: &str, rows: usize, n: usize) -> Result<Mat<f64>> {
    let limits = mtx::Limits {
        max_rows: n,
        max_cols: n,
    };
    let k = mtx::read_within(f, limits, &format!("the bundle has n = {n} states"))
        .map_err(|e| e.for_matrix(name))?
        .try_into_dense()
        .map_err(|msg| Error::Matrix {
            name: name.into(),
            path: f.to_path_buf(),
            msg,
        })?;
    let k = if k.nrows() == n && k.ncols() == rows && rows != n {
        k.transpose().to_owned()
    } else {
        k
    };
    if k.nrows() != rows || k.ncols() != n {
        return Err(Error::Matrix {
            name: name.into(),
            path: f.to_path_buf(),
            msg: format!(
                "is {} x {} but must be {rows} x {n} (rows: gains, columns: [z; c])",
                k.nrows(),
                k.ncols()
            ),
        });
    }
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::ScratchDir;

    #[test]
    fn a_gain_reads_either_way_round_and_a_wrong_size_names_the_file() {
        let d = ScratchDir::new("gain-read");
        let k = Mat::from_fn(2, 5, |i, j| (1 + i * 5 + j) as f64);
        let (rows, cols) = (d.join("k.mtx"), d.join("kt.mtx"));
        mtx::write_dense(&rows, k.as_ref(), "K").unwrap();
        mtx::write_dense(&cols, k.transpose(), "K^T").unwrap();
        assert_eq!(read(&rows, "K", 2, 5).unwrap(), k);
        assert_eq!(read(&cols, "K", 2, 5).unwrap(), k);
        let err = read(&rows, "K0", 3, 5).unwrap_err().to_string();
        assert!(err.contains("K0") && err.contains("k.mtx"), "{err}");
        assert!(err.contains("2 x 5 but must be 3 x 5"), "{err}");
        // a size line beyond the bundle is refused before any entry is read
        let big = d.join("big.mtx");
        std::fs::write(
            &big,
            "%%MatrixMarket matrix array real general\n2 99999999\n",
        )
        .unwrap();
        let err = read(&big, "K", 2, 5).unwrap_err().to_string();
        assert!(err.contains("n = 5"), "{err}");
    }
}
