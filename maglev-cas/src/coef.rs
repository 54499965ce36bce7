//! Exact rational coefficients.
//!
//! Geometry numbers are converted from `f64` exactly (every finite double is a dyadic
//! rational), so the derivation makes no rounding error at all; rounding happens once, when
//! the generated code is emitted.
//!
//! Almost every coefficient of a derivation is a small integer or a geometry number (53
//! significant bits over a power of two), so a coefficient is held as a reduced fraction of
//! two `i64` when it fits and as a `BigRational` only when it does not. Arithmetic on two
//! small fractions is done in `i128`, which cannot overflow; a result that does not fit in
//! `i64` again moves to the big representation. The representation is canonical (small
//! whenever possible, always reduced), so the derived equality and hash are those of the
//! numbers.

use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

use num_bigint::BigInt;
use num_rational::{BigRational, Ratio};
use num_traits::{Signed, ToPrimitive};

/// An exact rational number.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct Coef(Repr);

#[derive(Clone, PartialEq, Eq, Hash)]
enum Repr {
    /// num / den in lowest terms, den >= 1, num != i64::MIN (so that negation fits).
    Small { num: i64, den: i64 },
    /// A number that has no `Small` form.
    Big(BigRational),
}

fn gcd_u128(mut a: u128, mut b: u128) -> u128 {
    if a == 0 {
        return b;
    }
    if b == 0 {
        return a;
    }
    let shift = (a | b).trailing_zeros();
    // The coefficients of a geometry are binary fractions: when one side is a power of two,
    // the gcd is the common power of two (the loop below would take one pass per bit).
    if a.is_power_of_two() || b.is_power_of_two() {
        return 1 << shift;
    }
    a >>= a.trailing_zeros();
    loop {
        b >>= b.trailing_zeros();
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        b -= a;
        if b == 0 {
            return a << shift;
        }
    }
}

impl Coef {
    /// Zero.
    pub fn zero() -> Coef {
        Coef(Repr::Small { num: 0, den: 1 })
    }

    /// One.
    pub fn one() -> Coef {
        Coef(Repr::Small { num: 1, den: 1 })
    }

    /// An integer.
    pub fn int(n: i64) -> Coef {
        if n == i64::MIN {
            Coef::from_big(BigRational::from_integer(BigInt::from(n)))
        } else {
            Coef(Repr::Small { num: n, den: 1 })
        }
    }

    /// The exact value of a finite `f64`. Returns `None` for NaN and infinities.
    pub fn from_f64(x: f64) -> Option<Coef> {
        if !x.is_finite() {
            return None;
        }
        if x == 0.0 {
            return Some(Coef::zero());
        }
        let bits = x.to_bits();
        let biased = ((bits >> 52) & 0x7ff) as i32;
        let fraction = bits & ((1u64 << 52) - 1);
        // x = mantissa * 2^exponent.
        let (mantissa, exponent) =
            if biased == 0 { (fraction, -1074) } else { (fraction | (1u64 << 52), biased - 1075) };
        let sign = if x < 0.0 { -1 } else { 1 };
        let tz = mantissa.trailing_zeros() as i32;
        let (mantissa, exponent) = if exponent < 0 {
            let shift = tz.min(-exponent);
            (mantissa >> shift, exponent + shift)
        } else {
            (mantissa, exponent)
        };
        // mantissa < 2^53, so 2^exponent * mantissa fits when exponent <= 9, and a
        // denominator 2^-exponent fits when -exponent <= 62.
        if (0..=9).contains(&exponent) {
            return Some(Coef(Repr::Small { num: sign * ((mantissa as i64) << exponent), den: 1 }));
        }
        if (-62..0).contains(&exponent) {
            return Some(Coef(Repr::Small { num: sign * mantissa as i64, den: 1i64 << -exponent }));
        }
        BigRational::from_float(x).map(Coef::from_big)
    }

    /// The nearest `f64`.
    pub fn to_f64(&self) -> f64 {
        match &self.0 {
            Repr::Small { num, den } => Ratio::new_raw(*num, *den).to_f64(),
            Repr::Big(r) => r.to_f64(),
        }
        .unwrap_or(f64::NAN)
    }

    /// True if zero.
    pub fn is_zero(&self) -> bool {
        matches!(self.0, Repr::Small { num: 0, .. })
    }

    /// True if one.
    pub fn is_one(&self) -> bool {
        matches!(self.0, Repr::Small { num: 1, den: 1 })
    }

    /// True if negative.
    pub fn is_negative(&self) -> bool {
        match &self.0 {
            Repr::Small { num, .. } => *num < 0,
            Repr::Big(r) => r.is_negative(),
        }
    }

    /// Absolute value.
    pub fn abs(&self) -> Coef {
        match &self.0 {
            Repr::Small { num, den } => Coef(Repr::Small { num: num.abs(), den: *den }),
            Repr::Big(r) => Coef::from_big(r.abs()),
        }
    }

    /// Multiplies by a small integer.
    pub fn scale(&self, n: i64) -> Coef {
        self * &Coef::int(n)
    }

    fn to_big(&self) -> BigRational {
        match &self.0 {
            Repr::Small { num, den } => {
                BigRational::new_raw(BigInt::from(*num), BigInt::from(*den))
            }
            Repr::Big(r) => r.clone(),
        }
    }

    /// The canonical form of a (reduced) big rational.
    fn from_big(r: BigRational) -> Coef {
        match (r.numer().to_i64(), r.denom().to_i64()) {
            (Some(num), Some(den)) if num != i64::MIN => Coef(Repr::Small { num, den }),
            _ => Coef(Repr::Big(r)),
        }
    }

    /// num / den (den > 0) from an exact `i128` result, reduced.
    fn from_i128(num: i128, den: i128) -> Coef {
        debug_assert!(den > 0);
        let g = gcd_u128(num.unsigned_abs(), den as u128) as i128;
        let (num, den) = if g > 1 { (num / g, den / g) } else { (num, den) };
        match (i64::try_from(num), i64::try_from(den)) {
            (Ok(n), Ok(d)) if n != i64::MIN => Coef(Repr::Small { num: n, den: d }),
            _ => Coef(Repr::Big(BigRational::new_raw(BigInt::from(num), BigInt::from(den)))),
        }
    }

    fn add_impl(&self, rhs: &Coef, negate_rhs: bool) -> Coef {
        match (&self.0, &rhs.0) {
            (Repr::Small { num: a, den: b }, Repr::Small { num: c, den: d }) => {
                let (a, b, c, d) = (*a as i128, *b as i128, *c as i128, *d as i128);
                let c = if negate_rhs { -c } else { c };
                if b == d {
                    if b == 1 {
                        return Coef::from_i128(a + c, 1);
                    }
                    return Coef::from_i128(a + c, b);
                }
                // |a d|, |c b| < 2^126, so neither the sum nor b d overflows.
                Coef::from_i128(a * d + c * b, b * d)
            }
            _ => {
                let (x, y) = (self.to_big(), rhs.to_big());
                Coef::from_big(if negate_rhs { x - y } else { x + y })
            }
        }
    }
}

impl Add for &Coef {
    type Output = Coef;
    fn add(self, rhs: &Coef) -> Coef {
        self.add_impl(rhs, false)
    }
}

impl Sub for &Coef {
    type Output = Coef;
    fn sub(self, rhs: &Coef) -> Coef {
        self.add_impl(rhs, true)
    }
}

impl Mul for &Coef {
    type Output = Coef;
    fn mul(self, rhs: &Coef) -> Coef {
        match (&self.0, &rhs.0) {
            (Repr::Small { num: a, den: b }, Repr::Small { num: c, den: d }) => {
                if *b == 1 && *d == 1 {
                    return Coef::from_i128(*a as i128 * *c as i128, 1);
                }
                Coef::from_i128(*a as i128 * *c as i128, *b as i128 * *d as i128)
            }
            _ => Coef::from_big(self.to_big() * rhs.to_big()),
        }
    }
}

impl Neg for &Coef {
    type Output = Coef;
    fn neg(self) -> Coef {
        match &self.0 {
            Repr::Small { num, den } => Coef(Repr::Small { num: -num, den: *den }),
            Repr::Big(r) => Coef::from_big(-r),
        }
    }
}

impl PartialOrd for Coef {
    fn partial_cmp(&self, other: &Coef) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Coef {
    fn cmp(&self, other: &Coef) -> Ordering {
        match (&self.0, &other.0) {
            (Repr::Small { num: a, den: b }, Repr::Small { num: c, den: d }) => {
                (*a as i128 * *d as i128).cmp(&(*c as i128 * *b as i128))
            }
            _ => self.to_big().cmp(&other.to_big()),
        }
    }
}

impl fmt::Debug for Coef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.0 {
            Repr::Small { num, den: 1 } => write!(f, "{num}"),
            Repr::Small { num, den } => write!(f, "{num}/{den}"),
            Repr::Big(r) => write!(f, "{r}"),
        }
    }
}

impl fmt::Display for Coef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.0 {
            Repr::Small { num, den: 1 } => write!(f, "{num}"),
            Repr::Big(r) if r.is_integer() => write!(f, "{r}"),
            _ => write!(f, "{}", self.to_f64()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn big(c: &Coef) -> BigRational {
        c.to_big()
    }

    #[test]
    fn the_binary_gcd_is_euclids() {
        use num_integer::Integer;
        let values: [u128; 10] = [
            0,
            1,
            2,
            3,
            12,
            1 << 52,
            3 << 40,
            (1 << 53) - 1,
            0x1234_5678_9abc_def0 << 20,
            1 << 126,
        ];
        for a in values {
            for b in values {
                assert_eq!(gcd_u128(a, b), a.gcd(&b), "gcd({a}, {b})");
            }
        }
    }

    #[test]
    fn small_and_big_arithmetic_agree() {
        let values = [
            0.0,
            1.0,
            -1.0,
            0.5,
            -0.08,
            0.55,
            3.0,
            1e-300,
            12345.678,
            -2.5e17,
            9.3e18,
            1e30,
            f64::MIN_POSITIVE,
            4.9e-324,
            0.1,
        ];
        let coefs: Vec<Coef> = values
            .iter()
            .map(|&x| Coef::from_f64(x).unwrap())
            .chain([Coef::int(i64::MAX), Coef::int(i64::MIN), Coef::int(-7)])
            .collect();
        for (x, c) in values.iter().zip(&coefs) {
            assert_eq!(big(c), BigRational::from_float(*x).unwrap());
            assert_eq!(c.to_f64(), *x);
        }
        for a in &coefs {
            for b in &coefs {
                let (x, y) = (big(a), big(b));
                let sum = a + b;
                assert_eq!(big(&sum), &x + &y);
                assert_eq!(sum, Coef::from_big(&x + &y), "canonical sum");
                assert_eq!(big(&(a - b)), &x - &y);
                let product = a * b;
                assert_eq!(big(&product), &x * &y);
                assert_eq!(product, Coef::from_big(&x * &y), "canonical product");
                assert_eq!(a.cmp(b), x.cmp(&y));
                assert_eq!(product.to_f64(), (&x * &y).to_f64().unwrap());
            }
            assert_eq!(big(&-a), -big(a));
            assert_eq!(big(&a.abs()), big(a).abs());
            assert_eq!(big(&a.scale(3)), big(a) * BigRational::from_integer(BigInt::from(3)));
        }
    }
}
