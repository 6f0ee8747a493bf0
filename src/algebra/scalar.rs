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
    /// `|x|^2` (no square root: for comparisons over whole factors).
    fn abs2_val(self) -> f64;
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
    fn abs2_val(self) -> f64 {
        self * self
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
        // the square root of the square where it neither over- nor
        // underflows (libm's hypot costs several times more), else hypot
        let s = self.re * self.re + self.im * self.im;
        if s.is_normal() && s < 1e300 {
            s.sqrt()
        } else {
            self.re.hypot(self.im)
        }
    }
    fn abs2_val(self) -> f64 {
        self.re * self.re + self.im * self.im
    }
}

/// Whether every entry of `y` is finite.
pub fn all_finite<T: Scalar>(y: &faer::Mat<T>) -> bool {
    y.col_iter().all(|c| c.iter().all(|v| v.is_finite_val()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complex_magnitudes_are_right_from_tiny_to_huge() {
        let cases = [
            (3.0, 4.0, 5.0),
            (0.0, 0.0, 0.0),
            (-2.0, 0.0, 2.0),
            (1e200, 1e200, 1e200 * std::f64::consts::SQRT_2),
            (3e-200, 4e-200, 5e-200),
            (5e-324, 0.0, 5e-324),
        ];
        for (re, im, want) in cases {
            let z = c64::new(re, im);
            let got = z.abs_val();
            assert!(
                (got - want).abs() <= 1e-15 * want,
                "|{re} + {im}i| = {got}, want {want}"
            );
            let sq = z.abs2_val();
            if want > 1e-150 && want < 1e150 {
                assert!((sq - want * want).abs() <= 1e-15 * want * want);
            }
        }
        assert!(c64::new(f64::NAN, 1.0).abs_val().is_nan());
        assert_eq!(c64::new(f64::INFINITY, 1.0).abs_val(), f64::INFINITY);
        assert_eq!((-3.0f64).abs2_val(), 9.0);
    }
}
