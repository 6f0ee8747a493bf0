//! The ordinary (generalized) state-space case `M x' = A x + B u` with
//! invertible `M` and no constraint: bundles without `G`, and tests.

use crate::algebra::factor::{ShiftedPattern, SparseLu};
use crate::algebra::sparse::Csc;
use crate::error::{Error, Result};
use crate::operator::factors::Factors;
use crate::operator::{MemoryBudget, OpStats, Operator, Trans};
use faer::{c64, Mat, MatRef};
use std::sync::Arc;
use std::time::Instant;

enum Factor {
    Real(SparseLu<f64>),
    Complex(SparseLu<c64>),
}

/// State-space operator with sparse `M` (symmetric, invertible) and `A`.
pub struct StateSpaceOperator {
    m: Csc,
    a: Csc,
    /// `A^T + q M`
    pat: ShiftedPattern,
    m_lu: SparseLu<f64>,
    factors: Factors<Factor>,
}

impl StateSpaceOperator {
    pub fn new(m: Csc, a: Csc, budget: MemoryBudget) -> Result<Self> {
        let n = m.nrows;
        let pat = ShiftedPattern::new("A^T + q M", n, &[(0, 0, &a.transpose())], &[(0, 0, &m)])?;
        let m_lu = ShiftedPattern::new("M", n, &[(0, 0, &m)], &[])?.factor(0.0f64)?;
        // A^T + q M has at least the fill of M
        let estimate = m_lu.bytes;
        Ok(StateSpaceOperator {
            m,
            a,
            pat,
            m_lu,
            factors: Factors::new(
                budget,
                OpStats {
                    factorizations_real: 1,
                    ..Default::default()
                },
                estimate,
            ),
        })
    }

    /// From the blocks of a bundle without `G`: `M = blkdiag(Mz, Mc)`,
    /// `A = [[Az, 0], [-Rw, Ac]]` (eq. 2.12).
    pub fn from_blocks(
        mz: &Csc,
        az: &Csc,
        mc: Option<&Csc>,
        ac: Option<&Csc>,
        rw: Option<&Csc>,
        budget: MemoryBudget,
    ) -> Result<Self> {
        let nv = mz.nrows;
        let nc = mc.map_or(0, |m| m.nrows);
        let n = nv + nc;
        let mut mb = vec![(0, 0, mz)];
        let mut ab = vec![(0, 0, az)];
        if let (Some(mc), Some(ac)) = (mc, ac) {
            mb.push((nv, nv, mc));
            ab.push((nv, nv, ac));
        }
        let mrw;
        if let Some(rw) = rw {
            mrw = rw.scaled(-1.0);
            ab.push((nv, 0, &mrw));
        }
        Self::new(
            Csc::from_blocks(n, n, &mb),
            Csc::from_blocks(n, n, &ab),
            budget,
        )
    }

    /// The factorization for `q`, made when not cached.
    fn ensure(&self, q: c64) -> Result<Arc<Factor>> {
        self.factors.get_or_factor(q, || self.factor_shift(q))
    }

    /// The factorization for `q` (the upper one of a pair) and its size.
    fn factor_shift(&self, q: c64) -> Result<(Factor, usize)> {
        Ok(if q.im == 0.0 {
            let f = self.pat.factor(q.re)?;
            let b = f.bytes;
            (Factor::Real(f), b)
        } else {
            let f = self.pat.factor(c64::new(q.re, q.im.abs()))?;
            let b = f.bytes;
            (Factor::Complex(f), b)
        })
    }
}

fn finite<T: crate::algebra::factor::Scalar>(y: &Mat<T>, what: &str) -> Result<()> {
    if crate::algebra::factor::all_finite(y) {
        Ok(())
    } else {
        Err(Error::Numerical(format!(
            "{what}: solve gave non-finite values (singular matrix)"
        )))
    }
}

impl Operator for StateSpaceOperator {
    fn sparse_pencil(&self) -> Option<crate::operator::SparsePencil> {
        Some(crate::operator::SparsePencil {
            a: self.a.clone(),
            m: self.m.clone(),
            g: None,
        })
    }

    fn factorizations(&self) -> Option<&dyn crate::operator::FactorizationCache> {
        Some(&self.factors)
    }

    fn n(&self) -> usize {
        self.m.nrows
    }
    fn constrained(&self) -> bool {
        false
    }
    fn mul_a(&self, trans: Trans, x: MatRef<'_, f64>) -> Mat<f64> {
        self.a.mul(trans == Trans::T, x)
    }
    fn mass_norm_bound(&self) -> f64 {
        self.m.norm2_bound()
    }
    fn mul_m(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        self.m.mul(false, x)
    }
    fn solve_m(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let t = Instant::now();
        let mut y = x.to_owned();
        self.m_lu.solve_in_place(false, y.as_mut());
        self.factors
            .count_mass_solves(x.ncols(), t.elapsed().as_secs_f64());
        finite(&y, "M")?;
        Ok(y)
    }
    fn project(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        Ok(x.to_owned())
    }
    fn solve_real(&self, q: f64, trans: Trans, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        let f = self.ensure(c64::new(q, 0.0))?;
        let t = Instant::now();
        let mut y = x.to_owned();
        match &*f {
            Factor::Real(f) => f.solve_in_place(trans == Trans::N, y.as_mut()),
            _ => unreachable!(),
        }
        self.factors
            .count_solves(x.ncols(), t.elapsed().as_secs_f64());
        finite(&y, "A^T + q M")?;
        Ok(y)
    }
    fn solve_complex_upper(&self, q: c64, trans: Trans, x: MatRef<'_, c64>) -> Result<Mat<c64>> {
        let f = self.ensure(q)?;
        let t = Instant::now();
        let mut y = x.to_owned();
        match &*f {
            Factor::Complex(f) => f.solve_in_place(trans == Trans::N, y.as_mut()),
            _ => unreachable!("complex shift has a complex factorization"),
        }
        self.factors
            .count_solves(x.ncols(), t.elapsed().as_secs_f64());
        finite(&y, "A^T + q M")?;
        Ok(y)
    }
    fn stats(&self) -> OpStats {
        self.factors.stats()
    }
    fn describe(&self) -> String {
        format!(
            "state space: n = {}, A^T + q M nnz {} ({})",
            self.m.nrows,
            self.pat.nnz(),
            self.pat.engine()
        )
    }
}
