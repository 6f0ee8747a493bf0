//! The closed-loop operator `op(A - Bq K) + q M` of a Newton step, solved by
//! Sherman-Morrison-Woodbury on top of the operator's factorization of
//! `op(A) + q M`, so one factorization per shift serves every Newton step
//! (seed paper, Sect. 2.4, "following the algebra in \[5\]").
//!
//! For the control equation `op(A - B K) = A^T - K^T B^T`; for the filter
//! equation `A - L C` with `L = K^T`, `Bq = C^T`. Both are `op(A) - U V^T` with
//! `U = K^T` and `V = Bq`:
//!
//! ```text
//! (F - U V^T)^-1 y = F^-1 y + F^-1 U (I - V^T F^-1 U)^-1 V^T F^-1 y
//! ```
//!
//! where `F^-1` is the constrained solve, so the result stays on the manifold.

use crate::error::{Error, Result};
use crate::operator::{to_complex, Operator, Trans};
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::{c64, Mat, MatRef};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// The Woodbury correction of one shift: `F^-1 U` and the LU of the
/// capacitance matrix `I - V^T F^-1 U`.
type Woodbury<T> = Arc<(Mat<T>, PartialPivLu<T>)>;

/// `op(A) - K^T Bq^T` with cached Woodbury corrections per shift; solves take
/// `&self`, so threads may share it (as they share the operator).
pub struct ClosedLoop<'a, O: Operator> {
    pub op: &'a O,
    pub trans: Trans,
    /// `K^T` (n x r); `None` is the open loop.
    kt: Option<Mat<f64>>,
    /// `Bq` (n x r).
    bq: Mat<f64>,
    bq_c: Mat<c64>,
    real: Mutex<HashMap<u64, Woodbury<f64>>>,
    complex: Mutex<HashMap<(u64, u64), Woodbury<c64>>>,
}

impl<'a, O: Operator> ClosedLoop<'a, O> {
    pub fn new(op: &'a O, trans: Trans, kt: Option<Mat<f64>>, bq: Mat<f64>) -> Self {
        let bq_c = to_complex(bq.as_ref());
        ClosedLoop {
            op,
            trans,
            kt,
            bq,
            bq_c,
            real: Mutex::new(HashMap::new()),
            complex: Mutex::new(HashMap::new()),
        }
    }

    pub fn n(&self) -> usize {
        self.op.n()
    }

    pub fn kt(&self) -> Option<&Mat<f64>> {
        self.kt.as_ref()
    }

    /// `Bq` (n x r).
    pub fn bq(&self) -> &Mat<f64> {
        &self.bq
    }

    /// `op(A - Bq K) x`.
    pub fn mul_a(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let mut y = self.op.mul_a(self.trans, x);
        if let Some(kt) = &self.kt {
            let bx = self.bq.transpose() * x;
            y -= kt * &bx;
        }
        y
    }

    /// `op(A - Bq K)^T x` (the transposed closed loop: `op(A)^T x - Bq K x`).
    pub fn mul_a_t(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let mut y = self.op.mul_a(self.trans.flip(), x);
        if let Some(kt) = &self.kt {
            let kx = kt.transpose() * x;
            y -= &self.bq * &kx;
        }
        y
    }

    fn singular(q: c64) -> Error {
        Error::Numerical(format!(
            "Sherman-Morrison-Woodbury capacitance matrix is singular at shift {}{:+}i: the closed-loop matrix is singular",
            q.re, q.im
        ))
    }

    /// Solve `[[op(A - Bq K) + q M, G~], [G~^T, 0]] [y; *] = [x; 0]`, real shift.
    pub fn solve_real(&self, q: f64, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let v0 = self.op.solve_real(q, self.trans, x)?;
        let Some(kt) = &self.kt else { return Ok(v0) };
        let w = woodbury(&self.real, q.to_bits(), self.bq.as_ref(), || {
            self.op.solve_real(q, self.trans, kt.as_ref())
        })?;
        let (vu, lu) = &*w;
        let c = lu.solve(self.bq.transpose() * &v0);
        if c.col_iter().any(|col| col.iter().any(|v| !v.is_finite())) {
            return Err(Self::singular(c64::new(q, 0.0)));
        }
        Ok(v0 + vu * &c)
    }

    /// The same for a complex shift.
    pub fn solve_complex(&self, q: c64, x: MatRef<'_, c64>) -> Result<Mat<c64>> {
        let v0 = self.op.solve_complex(q, self.trans, x)?;
        let Some(kt) = &self.kt else { return Ok(v0) };
        let key = (q.re.to_bits(), q.im.to_bits());
        let w = woodbury(&self.complex, key, self.bq_c.as_ref(), || {
            self.op
                .solve_complex(q, self.trans, to_complex(kt.as_ref()).as_ref())
        })?;
        let (vu, lu) = &*w;
        let c = lu.solve(self.bq_c.transpose() * &v0);
        if c.col_iter()
            .any(|col| col.iter().any(|v| !(v.re.is_finite() && v.im.is_finite())))
        {
            return Err(Self::singular(q));
        }
        Ok(v0 + vu * &c)
    }
}

/// The Woodbury correction of a shift from `cache`, or made from `F^-1 U`
/// (`solve_u`) and `V = bq` and cached: `(F^-1 U, lu(I - V^T F^-1 U))`.
/// Two threads may make it at once; both get a correct one.
fn woodbury<K: std::hash::Hash + Eq, T: faer::traits::ComplexField>(
    cache: &Mutex<HashMap<K, Woodbury<T>>>,
    key: K,
    bq: MatRef<'_, T>,
    solve_u: impl FnOnce() -> Result<Mat<T>>,
) -> Result<Woodbury<T>> {
    if let Some(w) = lock(cache).get(&key) {
        return Ok(w.clone());
    }
    let vu = solve_u()?;
    let r = vu.ncols();
    let cap = Mat::<T>::identity(r, r) - bq.transpose() * &vu;
    let lu = cap.partial_piv_lu();
    let w = Arc::new((vu, lu));
    lock(cache).insert(key, w.clone());
    Ok(w)
}

/// A lock on a cache that a panicking thread left behind is still a cache.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}
