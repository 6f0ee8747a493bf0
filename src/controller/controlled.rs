//! The plant in closed loop with a dynamic output-feedback controller,
//! `xk' = Ak xk + Bk y`, `u = Ck xk`, `y = C x`, as an [`Operator`] on the
//! state `[x; xk]` of dimension `n + r`:
//!
//! ```text
//!   [ M 0 ] [x ]'   [ A      B Ck ] [x ]
//!   [ 0 I ] [xk]  = [ Bk C   Ak   ] [xk],    G~^T x = 0,
//! ```
//!
//! so the spectrum machinery (shift-invert Arnoldi, its discs and verdict)
//! runs on it unchanged. A shifted solve eliminates the controller block
//! (`r x r`, dense) and is one solve with the plant's factorization and a
//! Sherman-Morrison-Woodbury correction of rank `min(m, p)`: for
//! `op = N`,
//!
//! ```text
//!   xk = S^-1 (g - Bk C x),  S = Ak + q I,
//!   (A + q M - B H C) x = f - B Ck S^-1 g,  H = Ck S^-1 Bk,
//! ```
//!
//! and for `op = T` the same with `A^T`, `C^T`, `B^T`, `Ak^T` and `H = Bk^T
//! S^-T Ck^T`. The plant's factorization of `op(A) + q M` (cached as for
//! every other solve) is the only sparse work.

use crate::algebra::scalar::Scalar;
use crate::error::{Error, Result};
use crate::operator::{to_complex, FactorizationCache, OpStats, Operator, Trans};
use faer::linalg::solvers::Solve;
use faer::{c64, Mat, MatRef};

/// Plant + controller (module docs).
pub struct ControlledPlant<'a, O: Operator> {
    pub op: &'a O,
    /// `B` (n x m), `C^T` (n x p).
    b: Mat<f64>,
    ct: Mat<f64>,
    ak: Mat<f64>,
    bk: Mat<f64>,
    ck: Mat<f64>,
}

impl<'a, O: Operator> ControlledPlant<'a, O> {
    /// `b`: the plant's `B` (n x m), `ct`: `C^T` (n x p); `ak` r x r, `bk`
    /// r x p, `ck` m x r.
    pub fn new(
        op: &'a O,
        b: Mat<f64>,
        ct: Mat<f64>,
        ak: Mat<f64>,
        bk: Mat<f64>,
        ck: Mat<f64>,
    ) -> Result<Self> {
        let (n, m, p, r) = (op.n(), b.ncols(), ct.ncols(), ak.nrows());
        if b.nrows() != n
            || ct.nrows() != n
            || ak.ncols() != r
            || bk.nrows() != r
            || bk.ncols() != p
            || ck.nrows() != m
            || ck.ncols() != r
        {
            return Err(Error::Input(format!(
                "controller: Ak {}x{}, Bk {}x{}, Ck {}x{} do not fit the plant (n = {n}, m = {m} inputs, p = {p} outputs)",
                ak.nrows(),
                ak.ncols(),
                bk.nrows(),
                bk.ncols(),
                ck.nrows(),
                ck.ncols()
            )));
        }
        Ok(ControlledPlant {
            op,
            b,
            ct,
            ak,
            bk,
            ck,
        })
    }

    /// The controller's order `r`.
    pub fn order(&self) -> usize {
        self.ak.nrows()
    }

    fn parts<'m, T>(&self, x: MatRef<'m, T>) -> (MatRef<'m, T>, MatRef<'m, T>) {
        let n = self.op.n();
        (x.subrows(0, n), x.subrows(n, self.order()))
    }

    /// The shifted solve in `T` arithmetic; `plant` solves with `op(A) + q M`.
    fn solve_with<T: Scalar>(
        &self,
        q: T,
        trans: Trans,
        x: MatRef<'_, T>,
        plant: &dyn Fn(MatRef<'_, T>) -> Result<Mat<T>>,
        lift: &dyn Fn(&Mat<f64>) -> Mat<T>,
    ) -> Result<Mat<T>> {
        let (n, r) = (self.op.n(), self.order());
        let (f, g) = self.parts(x);
        // the blocks of op(Acl): [[op(A), U Hc], [Hr V^T, op(Ak)]] with
        // N: U = B, V = C^T, Hc = Ck, Hr = Bk;  T: U = C^T, V = B, Hc = Bk^T, Hr = Ck^T
        let (u, v, hc, hr, akop) = match trans {
            Trans::N => (
                &self.b,
                &self.ct,
                self.ck.clone(),
                self.bk.clone(),
                self.ak.clone(),
            ),
            Trans::T => (
                &self.ct,
                &self.b,
                self.bk.transpose().to_owned(),
                self.ck.transpose().to_owned(),
                self.ak.transpose().to_owned(),
            ),
        };
        let (u, v, hc, hr) = (lift(u), lift(v), lift(&hc), lift(&hr));
        let s = lift(&akop) + Mat::<T>::identity(r, r) * faer::Scale(q);
        let s_lu = s.partial_piv_lu();
        let sg = s_lu.solve(g);
        let sh = s_lu.solve(&hr);
        // f' = f - U Hc S^-1 g; the plant's update U (Hc S^-1 Hr) V^T
        let fp = f.to_owned() - &u * (&hc * &sg);
        let h = &hc * &sh;
        let fu = plant(u.as_ref())?;
        let y0 = plant(fp.as_ref())?;
        // (F - U H V^T)^-1 f' = y0 + F^-1 U (I - H V^T F^-1 U)^-1 H V^T y0
        let k = u.ncols();
        let cap = Mat::<T>::identity(k, k) - &h * (v.transpose() * &fu);
        let corr = cap.partial_piv_lu().solve(&h * (v.transpose() * &y0));
        let xs = &y0 + &fu * &corr;
        let xk = &sg - &sh * (v.transpose() * &xs);
        let mut out = Mat::<T>::zeros(n + r, x.ncols());
        out.as_mut().subrows_mut(0, n).copy_from(&xs);
        out.as_mut().subrows_mut(n, r).copy_from(&xk);
        if !crate::algebra::scalar::all_finite(&out) {
            return Err(Error::Numerical(
                "plant + controller: the shifted closed-loop matrix is singular at this shift"
                    .into(),
            ));
        }
        Ok(out)
    }
}

impl<O: Operator> Operator for ControlledPlant<'_, O> {
    fn n(&self) -> usize {
        self.op.n() + self.order()
    }

    fn constrained(&self) -> bool {
        self.op.constrained()
    }

    fn mul_a(&self, trans: Trans, x: MatRef<'_, f64>) -> Mat<f64> {
        let (n, r) = (self.op.n(), self.order());
        let (xp, xk) = self.parts(x);
        let mut y = Mat::zeros(n + r, x.ncols());
        match trans {
            Trans::N => {
                let top = self.op.mul_a(Trans::N, xp) + &self.b * (&self.ck * xk);
                let bot = &self.bk * (self.ct.transpose() * xp) + &self.ak * xk;
                y.as_mut().subrows_mut(0, n).copy_from(&top);
                y.as_mut().subrows_mut(n, r).copy_from(&bot);
            }
            Trans::T => {
                let top = self.op.mul_a(Trans::T, xp) + &self.ct * (self.bk.transpose() * xk);
                let bot =
                    self.ck.transpose() * (self.b.transpose() * xp) + self.ak.transpose() * xk;
                y.as_mut().subrows_mut(0, n).copy_from(&top);
                y.as_mut().subrows_mut(n, r).copy_from(&bot);
            }
        }
        y
    }

    fn mul_m(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let (n, r) = (self.op.n(), self.order());
        let (xp, xk) = self.parts(x);
        let mut y = Mat::zeros(n + r, x.ncols());
        y.as_mut().subrows_mut(0, n).copy_from(self.op.mul_m(xp));
        y.as_mut().subrows_mut(n, r).copy_from(xk);
        y
    }

    fn mass_norm_bound(&self) -> f64 {
        self.op.mass_norm_bound().max(1.0)
    }

    fn solve_m(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let (n, r) = (self.op.n(), self.order());
        let (xp, xk) = self.parts(x);
        let mut y = Mat::zeros(n + r, x.ncols());
        y.as_mut().subrows_mut(0, n).copy_from(self.op.solve_m(xp)?);
        y.as_mut().subrows_mut(n, r).copy_from(xk);
        Ok(y)
    }

    fn solve_real(&self, q: f64, trans: Trans, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        self.solve_with(
            q,
            trans,
            x,
            &|rhs| self.op.solve_real(q, trans, rhs),
            &|a: &Mat<f64>| a.clone(),
        )
    }

    fn solve_complex_upper(&self, q: c64, trans: Trans, x: MatRef<'_, c64>) -> Result<Mat<c64>> {
        self.solve_with(
            q,
            trans,
            x,
            &|rhs| self.op.solve_complex(q, trans, rhs),
            &|a: &Mat<f64>| to_complex(a.as_ref()),
        )
    }

    fn stats(&self) -> OpStats {
        self.op.stats()
    }

    fn describe(&self) -> String {
        format!(
            "{} with a controller of order {}",
            self.op.describe(),
            self.order()
        )
    }

    fn factorizations(&self) -> Option<&dyn FactorizationCache> {
        self.op.factorizations()
    }
}
