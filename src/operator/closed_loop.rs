//! The closed-loop operator `op(A - Bq K) + q M` of a Newton step, solved by
//! Sherman-Morrison-Woodbury on top of the operator's factorization of
//! `op(A) + q M`, so one factorization per shift serves every Newton step
//! (seed paper, Sect. 2.4, "following the algebra in [5]").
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
//! It is applied from the other side: with `W = F^-T V` (the transposed
//! solve, the same factorization) and `S = I - W^T U`,
//!
//! ```text
//! (F - U V^T)^-1 y = F^-1 (y + U S^-1 W^T y),
//! ```
//!
//! so a solve costs one solve with the columns of `y`, and `W` depends on the
//! shift alone: kept in a [`SharedW`] that outlives the feedback (Newton-ADI
//! passes one through all its steps), it costs `m` solves per shift for the
//! whole run instead of per shift and Newton step.

use crate::error::{Error, Result};
use crate::operator::{to_complex, Operator, Trans};
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::{c64, Mat, MatRef};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// The Woodbury correction of one shift for one feedback: `W = F^-T V` and
/// the LU of the capacitance matrix `S = I - W^T U`.
type Woodbury<T> = Arc<(Arc<Mat<T>>, PartialPivLu<T>)>;

/// `W = F^-T Bq` per shift (real and complex), shared by the closed loops
/// of one operator, equation and `Bq` (they do not depend on the feedback).
#[derive(Clone, Default)]
pub struct SharedW {
    real: Arc<Mutex<HashMap<u64, Arc<Mat<f64>>>>>,
    complex: Arc<Mutex<HashMap<(u64, u64), Arc<Mat<c64>>>>>,
}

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
    shared: SharedW,
}

impl<'a, O: Operator> ClosedLoop<'a, O> {
    pub fn new(op: &'a O, trans: Trans, kt: Option<Mat<f64>>, bq: Mat<f64>) -> Self {
        Self::with_shared(op, trans, kt, bq, SharedW::default())
    }

    /// The same with the `W` of earlier closed loops of this operator,
    /// equation and `bq` (see [`SharedW`]).
    pub fn with_shared(
        op: &'a O,
        trans: Trans,
        kt: Option<Mat<f64>>,
        bq: Mat<f64>,
        shared: SharedW,
    ) -> Self {
        let bq_c = to_complex(bq.as_ref());
        ClosedLoop {
            op,
            trans,
            kt,
            bq,
            bq_c,
            real: Mutex::new(HashMap::new()),
            complex: Mutex::new(HashMap::new()),
            shared,
        }
    }

    pub fn n(&self) -> usize {
        self.op.n()
    }

    pub fn kt(&self) -> Option<&Mat<f64>> {
        self.kt.as_ref()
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

    fn singular(q: c64) -> Error {
        Error::Numerical(format!(
            "Sherman-Morrison-Woodbury capacitance matrix is singular at shift {}{:+}i: the closed-loop matrix is singular",
            q.re, q.im
        ))
    }

    /// Solve `[[op(A - Bq K) + q M, G~], [G~^T, 0]] [y; *] = [x; 0]`, real shift.
    pub fn solve_real(&self, q: f64, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let Some(kt) = &self.kt else {
            return self.op.solve_real(q, self.trans, x);
        };
        let w = woodbury(&self.real, &self.shared.real, q.to_bits(), kt, || {
            self.op.solve_real(q, self.trans.flip(), self.bq.as_ref())
        })?;
        let (wq, lu) = &*w;
        let c = lu.solve(wq.transpose() * x);
        if c.col_iter().any(|col| col.iter().any(|v| !v.is_finite())) {
            return Err(Self::singular(c64::new(q, 0.0)));
        }
        let y = x.to_owned() + kt * &c;
        self.op.solve_real(q, self.trans, y.as_ref())
    }

    /// The same for a complex shift.
    pub fn solve_complex(&self, q: c64, x: MatRef<'_, c64>) -> Result<Mat<c64>> {
        let Some(kt) = &self.kt else {
            return self.op.solve_complex(q, self.trans, x);
        };
        let key = (q.re.to_bits(), q.im.to_bits());
        let ktc = to_complex(kt.as_ref());
        let w = woodbury(&self.complex, &self.shared.complex, key, &ktc, || {
            self.op
                .solve_complex(q, self.trans.flip(), self.bq_c.as_ref())
        })?;
        let (wq, lu) = &*w;
        let c = lu.solve(wq.transpose() * x);
        if c.col_iter()
            .any(|col| col.iter().any(|v| !(v.re.is_finite() && v.im.is_finite())))
        {
            return Err(Self::singular(q));
        }
        let y = x.to_owned() + &ktc * &c;
        self.op.solve_complex(q, self.trans, y.as_ref())
    }
}

/// The Woodbury correction of a shift for the feedback `u = K^T` from
/// `cache`, or made from `W` (from `shared`, else `solve_w()`, then kept
/// there) and cached: `(W, lu(I - W^T U))`. Two threads may make it at
/// once; both get a correct one.
fn woodbury<K: std::hash::Hash + Eq + Copy, T: faer::traits::ComplexField>(
    cache: &Mutex<HashMap<K, Woodbury<T>>>,
    shared: &Mutex<HashMap<K, Arc<Mat<T>>>>,
    key: K,
    u: &Mat<T>,
    solve_w: impl FnOnce() -> Result<Mat<T>>,
) -> Result<Woodbury<T>> {
    if let Some(w) = lock(cache).get(&key) {
        return Ok(w.clone());
    }
    let known = lock(shared).get(&key).cloned();
    let wq = match known {
        Some(w) => w,
        None => {
            let w = Arc::new(solve_w()?);
            lock(shared).insert(key, w.clone());
            w
        }
    };
    let r = u.ncols();
    let cap = Mat::<T>::identity(r, r) - wq.transpose() * u;
    let lu = cap.partial_piv_lu();
    let w = Arc::new((wq, lu));
    lock(cache).insert(key, w.clone());
    Ok(w)
}

/// A lock on a cache that a panicking thread left behind is still a cache.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}
