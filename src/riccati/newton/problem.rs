//! The Riccati problem as Newton sees it: the inputs checked once, the
//! projected constant term `Π~ √λ Cq` with its norm, and the projected
//! initial gain.

use super::{Equation, NewtonOptions};
use crate::algebra::sparse::{fro, norm2};
use crate::error::{Error, Result};
use crate::operator::{Operator, Trans};
use faer::Mat;

/// The checked inputs of one Newton run.
pub struct Problem<'a> {
    /// State dimension.
    pub n: usize,
    /// `T` (control: `A^T + q M`) or `N` (filter).
    pub trans: Trans,
    /// `Bq` (n x r): B for control, C^T for filter.
    pub bq: &'a Mat<f64>,
    /// `Π~ √λ Cq`: the projected constant term.
    pub pcq: Mat<f64>,
    /// `||λ Π~ Cq Cq^T Π~^T||_2`: the scale of normalized residuals.
    pub cnorm: f64,
}

impl<'a> Problem<'a> {
    /// Check `bq`, `cq` and `λ` and project the constant term.
    pub fn new<O: Operator>(
        op: &O,
        bq: &'a Mat<f64>,
        cq: &Mat<f64>,
        opts: &NewtonOptions,
    ) -> Result<Problem<'a>> {
        let trans = opts.equation.trans();
        if cq.ncols() == 0 || fro(cq.as_ref()) == 0.0 {
            return Err(Error::Input(match opts.equation {
                Equation::Control => "the bundle has no output matrix (Cz or Cc): the control Riccati equation has no constant term".into(),
                Equation::Filter => "the bundle has no input matrix: the filter Riccati equation has no constant term".into(),
            }));
        }
        if bq.ncols() == 0 && opts.equation == Equation::Control {
            return Err(Error::Input(
                "the bundle has no inputs (Bz has 0 columns): nothing to feed back; a bundle assembled from a mesh without physical groups control1, control2, ... on the inflow boundary has none (add such groups to the mesh and assemble again)".into(),
            ));
        }
        if bq.ncols() == 0 || fro(bq.as_ref()) == 0.0 {
            return Err(Error::Input(match opts.equation {
                Equation::Control => {
                    "the bundle has no (nonzero) input matrix B: nothing to feed back".into()
                }
                Equation::Filter => {
                    "the bundle has no (nonzero) output matrix C: the filter needs one".into()
                }
            }));
        }
        if !(opts.lambda > 0.0 && opts.lambda.is_finite()) {
            return Err(Error::Input(format!(
                "--lambda must be positive, got {}",
                opts.lambda
            )));
        }
        let pcq = op.project(cq.as_ref())? * opts.lambda.sqrt();
        let cnorm = norm2(pcq.as_ref()).powi(2);
        if !(cnorm > 1e-20 * opts.lambda * norm2(cq.as_ref()).powi(2)) {
            return Err(Error::Input(
                "the output matrix vanishes on the manifold G^T z = 0: nothing to control".into(),
            ));
        }
        Ok(Problem {
            n: op.n(),
            trans,
            bq,
            pcq,
            cnorm,
        })
    }

    /// The projected initial gain `Π~ K0^T` (n x r), checked for its size.
    pub fn initial_gain<O: Operator>(
        &self,
        op: &O,
        k0: Option<&Mat<f64>>,
    ) -> Result<Option<Mat<f64>>> {
        let Some(k0) = k0 else { return Ok(None) };
        if k0.nrows() != self.bq.ncols() || k0.ncols() != self.n {
            return Err(Error::Input(format!(
                "K0 is {} x {} but must be {} x {}",
                k0.nrows(),
                k0.ncols(),
                self.bq.ncols(),
                self.n
            )));
        }
        Ok(Some(op.project(k0.transpose())?))
    }
}
