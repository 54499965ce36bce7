//! Exact rational coefficients.
//!
//! Geometry numbers are converted from `f64` exactly (every finite double is a dyadic
//! rational), so the derivation makes no rounding error at all; rounding happens once, when
//! the generated code is emitted.

use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// An exact rational number.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Coef(BigRational);

impl Coef {
    /// Zero.
    pub fn zero() -> Coef {
        Coef(BigRational::zero())
    }

    /// One.
    pub fn one() -> Coef {
        Coef(BigRational::one())
    }

    /// An integer.
    pub fn int(n: i64) -> Coef {
        Coef(BigRational::from_integer(BigInt::from(n)))
    }

    /// The exact value of a finite `f64`. Returns `None` for NaN and infinities.
    pub fn from_f64(x: f64) -> Option<Coef> {
        BigRational::from_float(x).map(Coef)
    }

    /// The nearest `f64`.
    pub fn to_f64(&self) -> f64 {
        self.0.to_f64().unwrap_or(f64::NAN)
    }

    /// True if zero.
    pub fn is_zero(&self) -> bool {
        self.0.is_zero()
    }

    /// True if one.
    pub fn is_one(&self) -> bool {
        self.0.is_one()
    }

    /// True if negative.
    pub fn is_negative(&self) -> bool {
        self.0.is_negative()
    }

    /// Absolute value.
    pub fn abs(&self) -> Coef {
        Coef(self.0.abs())
    }

    /// Multiplies by a small integer.
    pub fn scale(&self, n: i64) -> Coef {
        Coef(&self.0 * BigInt::from(n))
    }
}

impl Add for &Coef {
    type Output = Coef;
    fn add(self, rhs: &Coef) -> Coef {
        Coef(&self.0 + &rhs.0)
    }
}

impl Sub for &Coef {
    type Output = Coef;
    fn sub(self, rhs: &Coef) -> Coef {
        Coef(&self.0 - &rhs.0)
    }
}

impl Mul for &Coef {
    type Output = Coef;
    fn mul(self, rhs: &Coef) -> Coef {
        Coef(&self.0 * &rhs.0)
    }
}

impl Neg for &Coef {
    type Output = Coef;
    fn neg(self) -> Coef {
        Coef(-&self.0)
    }
}

impl fmt::Debug for Coef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

impl fmt::Display for Coef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_integer() {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{}", self.to_f64())
        }
    }
}
