//! A controller's directory: `Ak.mtx` (r x r), `Bk.mtx` (r x p), `Ck.mtx`
//! (m x r), dense Matrix Market, for `xk' = Ak xk + Bk y`, `u = Ck xk`.

use crate::error::{Error, Result};
use faer::Mat;
use std::path::Path;

/// The matrices of a controller read back.
#[derive(Clone, Debug)]
pub struct ControllerFiles {
    pub ak: Mat<f64>,
    pub bk: Mat<f64>,
    pub ck: Mat<f64>,
}

impl ControllerFiles {
    /// Read `dir/Ak.mtx`, `Bk.mtx`, `Ck.mtx` for a plant with `m` inputs and
    /// `p` outputs; sizes that do not fit are one line naming the file.
    pub fn load(dir: &Path, m: usize, p: usize) -> Result<ControllerFiles> {
        let read = |name: &str| -> Result<Mat<f64>> {
            let path = dir.join(name);
            crate::format::mtx::read(&path)?
                .try_into_dense()
                .map_err(|msg| Error::Matrix {
                    name: name.trim_end_matches(".mtx").into(),
                    path: path.clone(),
                    msg,
                })
        };
        let (ak, bk, ck) = (read("Ak.mtx")?, read("Bk.mtx")?, read("Ck.mtx")?);
        let r = ak.nrows();
        let bad = |name: &str, got: (usize, usize), want: (usize, usize)| {
            Error::Matrix {
            name: name.into(),
            path: dir.join(format!("{name}.mtx")),
            msg: format!(
                "is {} x {}, the controller needs {} x {} (order {r}, the bundle has {m} inputs and {p} outputs)",
                got.0, got.1, want.0, want.1
            ),
        }
        };
        if ak.ncols() != r {
            return Err(bad("Ak", (ak.nrows(), ak.ncols()), (r, r)));
        }
        if (bk.nrows(), bk.ncols()) != (r, p) {
            return Err(bad("Bk", (bk.nrows(), bk.ncols()), (r, p)));
        }
        if (ck.nrows(), ck.ncols()) != (m, r) {
            return Err(bad("Ck", (ck.nrows(), ck.ncols()), (m, r)));
        }
        Ok(ControllerFiles { ak, bk, ck })
    }
}
