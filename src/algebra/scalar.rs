//! The scalars of the factorizations, shared by the factor cache
//! ([`crate::factor`]) and the multifrontal LU ([`crate::multifrontal`]),
//! below both.

use faer::c64;

/// Scalars of the factorizations: `f64` for real shifts, `c64` for complex ones.
pub trait Scalar:
    faer::traits::ComplexField
    + Copy
    + Send
    + Sync
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Neg<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::AddAssign
    + 'static
{
    fn from_f64(x: f64) -> Self;
    /// Size in bytes of one value.
    const BYTES: usize;
    fn is_finite_val(self) -> bool;
    /// `|x|`.
    fn abs_val(self) -> f64;
}
impl Scalar for f64 {
    fn from_f64(x: f64) -> Self {
        x
    }
    const BYTES: usize = 8;
    fn is_finite_val(self) -> bool {
        self.is_finite()
    }
    fn abs_val(self) -> f64 {
        self.abs()
    }
}
impl Scalar for c64 {
    fn from_f64(x: f64) -> Self {
        c64::new(x, 0.0)
    }
    const BYTES: usize = 16;
    fn is_finite_val(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }
    fn abs_val(self) -> f64 {
        self.re.hypot(self.im)
    }
}

/// Whether every entry of `y` is finite.
pub fn all_finite<T: Scalar>(y: &faer::Mat<T>) -> bool {
    y.col_iter().all(|c| c.iter().all(|v| v.is_finite_val()))
}
