//! The index-2 case: shifted solves as sparse saddle-point solves (seed paper,
//! eq. 2.20 and the matrix below it), using the block-triangular structure of
//! the coupled system:
//!
//! ```text
//!  [ Az^T + q Mz   -Rw^T          G ] [Λz]   [Yz]
//!  [ 0              Ac^T + q Mc   0 ] [Λc] = [Yc]
//!  [ G^T            0             0 ] [ *]   [ 0]
//! ```
//!
//! so `Λc` comes from the concentration block alone and `Λz` from the
//! Navier-Stokes saddle point `[[Az^T + q Mz, G], [G^T, 0]]` with the right-hand
//! side `Yz + Rw^T Λc`; the full coupled matrix is never factored. The filter
//! equation uses the transposed blocks, solved with the same factorizations.

use crate::algebra::factor::{Scalar, ShiftedPattern, SparseLu};
use crate::algebra::sparse::Csc;
use crate::error::{Error, Result};
use crate::operator::factors::Factors;
use crate::operator::{MemoryBudget, OpStats, Operator, Trans};
use faer::{c64, Mat, MatMut, MatRef};
use std::sync::Arc;
use std::time::Instant;

/// `y += alpha * op(a) * x` for real sparse `a` and real or complex `x`.
pub(crate) fn spmm_acc<T: Scalar>(
    a: &Csc,
    trans: bool,
    alpha: f64,
    x: MatRef<'_, T>,
    mut y: MatMut<'_, T>,
) {
    let al = T::from_f64(alpha);
    for c in 0..x.ncols() {
        for j in 0..a.ncols {
            let (ri, vi) = a.col(j);
            if trans {
                let mut s = T::from_f64(0.0);
                for (&i, &v) in ri.iter().zip(vi) {
                    s += T::from_f64(v) * x[(i, c)];
                }
                y[(j, c)] += al * s;
            } else {
                let xj = al * x[(j, c)];
                for (&i, &v) in ri.iter().zip(vi) {
                    y[(i, c)] += T::from_f64(v) * xj;
                }
            }
        }
    }
}

/// Factorizations for one shift.
pub(crate) struct BlockLu<T: Scalar> {
    ns: SparseLu<T>,
    c: Option<SparseLu<T>>,
}

impl<T: Scalar> BlockLu<T> {
    fn bytes(&self) -> usize {
        self.ns.bytes + self.c.as_ref().map_or(0, |c| c.bytes)
    }
}

pub(crate) enum ShiftFactor {
    Real(BlockLu<f64>),
    Complex(BlockLu<c64>),
}

/// Index-2 operator of a bundle with `G` (coupled when `nc > 0`).
pub struct SaddlePointOperator {
    nv: usize,
    np: usize,
    nc: usize,
    mz: Csc,
    az: Csc,
    g: Csc,
    mc: Option<Csc>,
    ac: Option<Csc>,
    rw: Option<Csc>,
    /// `[[Az^T, G], [G^T, 0]] + q [[Mz, 0], [0, 0]]`
    ns: ShiftedPattern,
    /// `Ac^T + q Mc`
    conc: Option<ShiftedPattern>,
    /// `[[Mz, G], [G^T, 0]]` and `Mc`, factored once.
    mass_ns: SparseLu<f64>,
    mass_c: Option<SparseLu<f64>>,
    factors: Factors<ShiftFactor>,
}

impl SaddlePointOperator {
    /// The operator of a bundle's blocks (`Mz`, `Az`, `G` and the coupled
    /// `Mc`, `Ac`, `Rw` where it has them), as [`SaddlePointOperator::new`];
    /// a bundle without `G` is refused (its operator is the state-space one).
    pub fn from_bundle(b: &crate::format::bundle::Bundle, budget: MemoryBudget) -> Result<Self> {
        let g = b.g.clone().ok_or_else(|| {
            Error::Input(
                "the bundle has no G: it is a state-space system, not an index-2 saddle point"
                    .into(),
            )
        })?;
        SaddlePointOperator::new(
            b.mz.clone(),
            b.az.clone(),
            g,
            b.mc.clone(),
            b.ac.clone(),
            b.rw.clone(),
            budget,
        )
    }

    /// Build from the blocks of a bundle; `budget` bounds the memory of cached
    /// factorizations (bytes). Checks that `G` has full column rank through the
    /// mass saddle point.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mz: Csc,
        az: Csc,
        g: Csc,
        mc: Option<Csc>,
        ac: Option<Csc>,
        rw: Option<Csc>,
        budget: MemoryBudget,
    ) -> Result<Self> {
        let (nv, np) = (g.nrows, g.ncols);
        let nc = mc.as_ref().map_or(0, |m| m.nrows);
        let gt = g.transpose();
        let azt = az.transpose();
        let ns = ShiftedPattern::new(
            "Navier-Stokes saddle point [[Az^T + q Mz, G], [G^T, 0]]",
            nv + np,
            &[(0, 0, &azt), (0, nv, &g), (nv, 0, &gt)],
            &[(0, 0, &mz)],
        )?;
        let conc = match (&mc, &ac) {
            (Some(mc), Some(ac)) => Some(ShiftedPattern::new(
                "concentration block Ac^T + q Mc",
                nc,
                &[(0, 0, &ac.transpose())],
                &[(0, 0, mc)],
            )?),
            _ => None,
        };
        let t = Instant::now();
        let mass_pat = ShiftedPattern::new(
            "mass saddle point [[Mz, G], [G^T, 0]]",
            nv + np,
            &[(0, 0, &mz), (0, nv, &g), (nv, 0, &gt)],
            &[],
        )?;
        let mass_ns = mass_pat.factor(0.0f64)?;
        let mass_c = match &mc {
            Some(mc) => Some(ShiftedPattern::new("Mc", nc, &[(0, 0, mc)], &[])?.factor(0.0f64)?),
            None => None,
        };
        // a shifted factorization has about the fill of the mass saddle
        // point (the same blocks but Mz for Az^T)
        let estimate = mass_ns.bytes + mass_c.as_ref().map_or(0, |c| c.bytes);
        let built = OpStats {
            factorizations_real: 1,
            factor_seconds: t.elapsed().as_secs_f64(),
            ..Default::default()
        };
        let op = SaddlePointOperator {
            nv,
            np,
            nc,
            mz,
            az,
            g,
            mc,
            ac,
            rw,
            ns,
            conc,
            mass_ns,
            mass_c,
            factors: Factors::new(budget, built, estimate),
        };
        op.check_rank()?;
        Ok(op)
    }

    /// `G` has full column rank iff `[[Mz, G], [G^T, 0]]` is nonsingular (Mz SPD).
    /// Solve with a pseudo-random right-hand side and check the residual.
    fn check_rank(&self) -> Result<()> {
        let (nv, np) = (self.nv, self.np);
        let mut s: u64 = 0x2545F4914F6CDD1D;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let b = Mat::from_fn(nv + np, 1, |_, _| rnd());
        let mut x = b.clone();
        self.mass_ns.solve_in_place(false, x.as_mut());
        let xv = x.as_ref().subrows(0, nv);
        let xp = x.as_ref().subrows(nv, np);
        let mut r = b.clone();
        {
            let mut rv = r.as_mut().subrows_mut(0, nv);
            self.mz.mul_acc(false, -1.0, xv, rv.as_mut());
            self.g.mul_acc(false, -1.0, xp, rv.as_mut());
        }
        self.g
            .mul_acc(true, -1.0, xv, r.as_mut().subrows_mut(nv, np));
        let (rn, bn, xn) = (
            crate::algebra::sparse::fro(r.as_ref()),
            crate::algebra::sparse::fro(b.as_ref()),
            crate::algebra::sparse::fro(x.as_ref()),
        );
        let scale = self.mz.max_abs().max(self.g.max_abs());
        if !xn.is_finite() || rn > 1e-8 * (bn + scale * xn) {
            return Err(Error::Input(format!(
                "G does not have full column rank: the saddle point [[Mz, G], [G^T, 0]] is singular (relative residual {:.1e})",
                rn / (bn + scale * xn)
            )));
        }
        Ok(())
    }

    fn factor<T: Scalar>(&self, q: T) -> Result<BlockLu<T>> {
        let ns = self.ns.factor(q)?;
        let c = match &self.conc {
            Some(p) => Some(p.factor(q)?),
            None => None,
        };
        Ok(BlockLu { ns, c })
    }

    /// Solve with the factorizations of one shift (see the module docs).
    fn apply<T: Scalar>(
        nv: usize,
        np: usize,
        nc: usize,
        rw: Option<&Csc>,
        f: &BlockLu<T>,
        trans: Trans,
        x: MatRef<'_, T>,
    ) -> Mat<T> {
        let k = x.ncols();
        let mut y = Mat::<T>::zeros(nv + nc, k);
        let mut big = Mat::<T>::zeros(nv + np, k);
        match trans {
            Trans::T => {
                if let Some(cf) = &f.c {
                    let mut yc = x.subrows(nv, nc).to_owned();
                    cf.solve_in_place(false, yc.as_mut());
                    big.as_mut().subrows_mut(0, nv).copy_from(x.subrows(0, nv));
                    if let Some(rw) = rw {
                        spmm_acc(rw, true, 1.0, yc.as_ref(), big.as_mut().subrows_mut(0, nv));
                    }
                    y.as_mut().subrows_mut(nv, nc).copy_from(&yc);
                } else {
                    big.as_mut().subrows_mut(0, nv).copy_from(x.subrows(0, nv));
                }
                f.ns.solve_in_place(false, big.as_mut());
                y.as_mut()
                    .subrows_mut(0, nv)
                    .copy_from(big.as_ref().subrows(0, nv));
            }
            Trans::N => {
                big.as_mut().subrows_mut(0, nv).copy_from(x.subrows(0, nv));
                f.ns.solve_in_place(true, big.as_mut());
                y.as_mut()
                    .subrows_mut(0, nv)
                    .copy_from(big.as_ref().subrows(0, nv));
                if let Some(cf) = &f.c {
                    let mut yc = x.subrows(nv, nc).to_owned();
                    if let Some(rw) = rw {
                        spmm_acc(rw, false, 1.0, big.as_ref().subrows(0, nv), yc.as_mut());
                    }
                    cf.solve_in_place(true, yc.as_mut());
                    y.as_mut().subrows_mut(nv, nc).copy_from(&yc);
                }
            }
        }
        y
    }

    /// The factorizations for `q`, made when not cached.
    fn ensure(&self, q: c64) -> Result<Arc<ShiftFactor>> {
        self.factors.get_or_factor(q, || self.factor_shift(q))
    }

    /// The factorizations for `q` (the upper one of a pair) and their size.
    fn factor_shift(&self, q: c64) -> Result<(ShiftFactor, usize)> {
        let f = if q.im == 0.0 {
            ShiftFactor::Real(self.factor(q.re)?)
        } else {
            ShiftFactor::Complex(self.factor(c64::new(q.re, q.im.abs()))?)
        };
        let bytes = match &f {
            ShiftFactor::Real(b) => b.bytes(),
            ShiftFactor::Complex(b) => b.bytes(),
        };
        Ok((f, bytes))
    }

    fn check_finite<T: Scalar>(&self, y: &Mat<T>, q: c64) -> Result<()> {
        if crate::algebra::factor::all_finite(y) {
            Ok(())
        } else {
            Err(Error::Numerical(format!(
                "the saddle-point solve at shift q = {}{:+}i gave non-finite values: the shifted matrix is singular",
                q.re, q.im
            )))
        }
    }
}

impl Operator for SaddlePointOperator {
    fn factorizations(&self) -> Option<&dyn crate::operator::FactorizationCache> {
        Some(&self.factors)
    }

    /// `A = [[Az, 0], [-Rw, Ac]]`, `M = blkdiag(Mz, Mc)`, `G~ = [G; 0]`
    /// (eq. 2.12).
    fn sparse_pencil(&self) -> Option<crate::operator::SparsePencil> {
        let (nv, nc) = (self.nv, self.nc);
        let n = nv + nc;
        let mrw = self.rw.as_ref().map(|rw| rw.scaled(-1.0));
        let mut a = vec![(0, 0, &self.az)];
        let mut m = vec![(0, 0, &self.mz)];
        if let (Some(mc), Some(ac)) = (&self.mc, &self.ac) {
            a.push((nv, nv, ac));
            m.push((nv, nv, mc));
        }
        if let Some(mrw) = &mrw {
            a.push((nv, 0, mrw));
        }
        Some(crate::operator::SparsePencil {
            a: Csc::from_blocks(n, n, &a),
            m: Csc::from_blocks(n, n, &m),
            g: Some(Csc::from_blocks(n, self.np, &[(0, 0, &self.g)])),
        })
    }

    fn n(&self) -> usize {
        self.nv + self.nc
    }

    fn constrained(&self) -> bool {
        true
    }

    fn mul_a(&self, trans: Trans, x: MatRef<'_, f64>) -> Mat<f64> {
        let (nv, nc) = (self.nv, self.nc);
        let mut y = Mat::zeros(nv + nc, x.ncols());
        let t = trans == Trans::T;
        // A = [[Az, 0], [-Rw, Ac]]
        self.az
            .mul_acc(t, 1.0, x.subrows(0, nv), y.as_mut().subrows_mut(0, nv));
        if let Some(ac) = &self.ac {
            ac.mul_acc(t, 1.0, x.subrows(nv, nc), y.as_mut().subrows_mut(nv, nc));
        }
        if let Some(rw) = &self.rw {
            if t {
                rw.mul_acc(true, -1.0, x.subrows(nv, nc), y.as_mut().subrows_mut(0, nv));
            } else {
                rw.mul_acc(
                    false,
                    -1.0,
                    x.subrows(0, nv),
                    y.as_mut().subrows_mut(nv, nc),
                );
            }
        }
        y
    }

    fn mass_norm_bound(&self) -> f64 {
        let mc = self.mc.as_ref().map_or(0.0, |m| m.norm2_bound());
        self.mz.norm2_bound().max(mc)
    }

    fn mul_m(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let (nv, nc) = (self.nv, self.nc);
        let mut y = Mat::zeros(nv + nc, x.ncols());
        self.mz
            .mul_acc(false, 1.0, x.subrows(0, nv), y.as_mut().subrows_mut(0, nv));
        if let Some(mc) = &self.mc {
            mc.mul_acc(
                false,
                1.0,
                x.subrows(nv, nc),
                y.as_mut().subrows_mut(nv, nc),
            );
        }
        y
    }

    fn solve_m(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let t = Instant::now();
        let (nv, np, nc) = (self.nv, self.np, self.nc);
        let mut big = Mat::zeros(nv + np, x.ncols());
        big.as_mut().subrows_mut(0, nv).copy_from(x.subrows(0, nv));
        self.mass_ns.solve_in_place(false, big.as_mut());
        let mut y = Mat::zeros(nv + nc, x.ncols());
        y.as_mut()
            .subrows_mut(0, nv)
            .copy_from(big.as_ref().subrows(0, nv));
        if let Some(mcf) = &self.mass_c {
            let mut yc = x.subrows(nv, nc).to_owned();
            mcf.solve_in_place(false, yc.as_mut());
            y.as_mut().subrows_mut(nv, nc).copy_from(&yc);
        }
        self.factors
            .count_mass_solves(x.ncols(), t.elapsed().as_secs_f64());
        Ok(y)
    }

    fn solve_real(&self, q: f64, trans: Trans, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let f = self.ensure(c64::new(q, 0.0))?;
        let t = Instant::now();
        let (nv, np, nc) = (self.nv, self.np, self.nc);
        let y = match &*f {
            ShiftFactor::Real(f) => Self::apply(nv, np, nc, self.rw.as_ref(), f, trans, x),
            _ => unreachable!("real shift has a real factorization"),
        };
        self.factors
            .count_solves(x.ncols(), t.elapsed().as_secs_f64());
        self.check_finite(&y, c64::new(q, 0.0))?;
        Ok(y)
    }

    fn solve_complex_upper(&self, q: c64, trans: Trans, x: MatRef<'_, c64>) -> Result<Mat<c64>> {
        let f = self.ensure(q)?;
        let t = Instant::now();
        let (nv, np, nc) = (self.nv, self.np, self.nc);
        let y = match &*f {
            ShiftFactor::Complex(f) => Self::apply(nv, np, nc, self.rw.as_ref(), f, trans, x),
            _ => unreachable!("complex shift has a complex factorization"),
        };
        self.factors
            .count_solves(x.ncols(), t.elapsed().as_secs_f64());
        self.check_finite(&y, q)?;
        Ok(y)
    }

    fn stats(&self) -> OpStats {
        self.factors.stats()
    }

    fn describe(&self) -> String {
        format!(
            "index-2 saddle point: nv = {}, np = {}, nc = {}; NS block {} x {} (nnz {}, {}){}",
            self.nv,
            self.np,
            self.nc,
            self.nv + self.np,
            self.nv + self.np,
            self.ns.nnz(),
            self.ns.engine(),
            match &self.conc {
                Some(c) => format!(
                    ", concentration block {} x {} (nnz {}, {}) factored separately",
                    self.nc,
                    self.nc,
                    c.nnz(),
                    c.engine()
                ),
                None => String::new(),
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::synthetic::Synthetic;

    /// The operator of a coupled bundle is the one of its blocks, coupling
    /// included; a bundle without `G` is refused with a line that says so.
    #[test]
    fn from_bundle_takes_every_block_and_refuses_a_bundle_without_g() {
        let mut b = Synthetic::default().bundle();
        assert!(b.rw.is_some() && b.mc.is_some());
        let budget = MemoryBudget::Bytes(1 << 26);
        let op = SaddlePointOperator::from_bundle(&b, budget).unwrap();
        let by_hand = SaddlePointOperator::new(
            b.mz.clone(),
            b.az.clone(),
            b.g.clone().unwrap(),
            b.mc.clone(),
            b.ac.clone(),
            b.rw.clone(),
            budget,
        )
        .unwrap();
        let n = op.n();
        assert_eq!(n, b.sizes().n());
        let x = Mat::from_fn(n, 2, |i, j| ((i * 3 + j * 5) % 7) as f64 - 3.0);
        let (y, z) = (
            op.mul_a(Trans::N, x.as_ref()),
            by_hand.mul_a(Trans::N, x.as_ref()),
        );
        assert!((&y - &z).norm_l2() <= 1e-14 * z.norm_l2());
        // the coupling -Rw acts: the concentration rows see the velocity
        let mut xv = x.clone();
        xv.as_mut()
            .subrows_mut(b.sizes().nv, n - b.sizes().nv)
            .fill(0.0);
        let yc = op.mul_a(Trans::N, xv.as_ref());
        assert!(
            yc.as_ref()
                .subrows(b.sizes().nv, n - b.sizes().nv)
                .norm_l2()
                > 0.0
        );
        b.g = None;
        let e = SaddlePointOperator::from_bundle(&b, budget).err().unwrap();
        assert!(e.to_string().contains("no G"), "{e}");
    }
}
