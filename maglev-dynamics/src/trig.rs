//! sin and cos of the attitude angles, for the generated code.
//!
//! The equations of motion need sin and cos of the three angles at every evaluation; with
//! the arithmetic reduced to about 300 operations by CSE, the C library's `sin_cos` became
//! a large part of the cost. These kernels compute both with short polynomials that the
//! compiler can interleave, without a call in the common case, and stay within 2 ulp of
//! `f64::sin_cos` (1 ulp in tests, `tests/trig.rs`).
//!
//! [`sin_cos_all`] takes all the angles of one evaluation at once: when every one is at
//! most 1/8 rad (roll, pitch and yaw of a levitating vehicle on a straight guideway), one
//! test selects the short Taylor kernel for all of them; otherwise each angle goes through
//! [`sin_cos`], whose tests are well predicted while the angles change slowly (a turning
//! vehicle's yaw). [`sin_cos`]:
//!
//! - |x| <= 1/8: the Taylor series to x^9 and x^10 (the first omitted terms are below
//!   2^-55 relative), evaluated in two halves to shorten the dependency chain.
//! - |x| <= pi/4: the Taylor series to x^17 and x^18 (the first omitted terms are below
//!   1e-19), the cosine as 1 - x^2/2 + ... with the rounding error of 1 - x^2/2 added back.
//! - otherwise, Cody-Waite reduction r + r_tail = x - k pi/2 with pi/2 split into three
//!   parts (the first two with 33 significant bits, so that k times them is exact for
//!   |k| < 2^20) and k rounded to the nearest integer by adding and subtracting 1.5 * 2^52
//!   (no call to `round`, which is a library call on baseline x86-64); the rounding error of
//!   the subtraction is kept as a tail and corrects the polynomials to first order; the
//!   quadrant k mod 4 is applied with bit masks.
//!
//! Arguments with |x| >= 2^19 pi/2 (and NaN, infinities) go to `f64::sin_cos`.

use crate::Lanes;

/// pi/2 = PIO2_HI + PIO2_MID + PIO2_LO, error below 1e-37.
const PIO2_HI: f64 = 1.5707963267341256;
const PIO2_MID: f64 = 6.077100506303966e-11;
const PIO2_LO: f64 = 2.0222662487959506e-21;
const LIMIT: f64 = 823549.6654744197; // 2^19 pi/2
/// 1.5 * 2^52: adding and subtracting it rounds a double below 2^51 to an integer.
const SHIFT: f64 = 6755399441055744.0;

/// Taylor coefficients of sin: S_k = (-1)^k / (2k+1)! (sin r = r + r^3 (S1 + r^2 S2 + ...)).
/// Truncated after r^17: on |r| <= pi/4 the first omitted term is below 1e-19.
const S1: f64 = -1.0 / 6.0;
const S2: f64 = 1.0 / 120.0;
const S3: f64 = -1.0 / 5040.0;
const S4: f64 = 1.0 / 362880.0;
const S5: f64 = -1.0 / 39916800.0;
const S6: f64 = 1.0 / 6227020800.0;
const S7: f64 = -1.0 / 1307674368000.0;
const S8: f64 = 1.0 / 355687428096000.0;

/// Taylor coefficients of cos: C_k = (-1)^(k+1) / (2k+2)!
/// (cos r = 1 - r^2/2 + r^4 (C1 + r^2 C2 + ...)), truncated after r^18.
const C1: f64 = 1.0 / 24.0;
const C2: f64 = -1.0 / 720.0;
const C3: f64 = 1.0 / 40320.0;
const C4: f64 = -1.0 / 3628800.0;
const C5: f64 = 1.0 / 479001600.0;
const C6: f64 = -1.0 / 87178291200.0;
const C7: f64 = 1.0 / 20922789888000.0;
const C8: f64 = -1.0 / 6402373705728000.0;

/// The two polynomials: sin r = r + r^3 (S1 + z S2 + ... + z^7 S8), cos r = 1 - z/2 +
/// z^2 (C1 + ... + z^7 C8) with z = r^2; returns z, r^3, the S2.. part and the C1.. part.
#[inline(always)]
fn polynomials(r: f64) -> (f64, f64, f64, f64) {
    let z = r * r;
    let w = z * z;
    let ps = S2 + z * (S3 + z * S4) + z * w * (S5 + z * (S6 + z * (S7 + z * S8)));
    let pc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * (C6 + z * (C7 + z * C8))));
    (z, z * r, ps, pc)
}

/// sin and cos of r for |r| <= pi/4.
#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    let (z, v, ps, pc) = polynomials(r);
    let s = r + v * (S1 + z * ps);
    // 1 - z/2 rounded, plus its rounding error.
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let c = one_minus + (((1.0 - one_minus) - hz) + z * pc);
    (s, c)
}

/// sin and cos of r + tail for |r| <= pi/4 (|tail| below an ulp of r), to first order in
/// the tail.
#[inline(always)]
fn kernel_with_tail(r: f64, tail: f64) -> (f64, f64) {
    let (z, v, ps, pc) = polynomials(r);
    let s = r - ((z * (0.5 * tail - v * ps) - tail) - v * S1);
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let c = one_minus + (((1.0 - one_minus) - hz) + (z * pc - r * tail));
    (s, c)
}

/// sin and cos of r for |r| <= 1/8: the Taylor series to r^9 and r^10, in every lane of `r`
/// (the same operations in the same order for `f64` and for lanes, so every lane equals the
/// scalar result).
#[inline(always)]
fn small_kernel<S: Lanes>(r: S) -> (S, S) {
    let t3 = S::splat(-1.0 / 6.0);
    let t5 = S::splat(1.0 / 120.0);
    let t7 = S::splat(-1.0 / 5040.0);
    let t9 = S::splat(1.0 / 362880.0);
    let t4 = S::splat(1.0 / 24.0);
    let t6 = S::splat(-1.0 / 720.0);
    let t8 = S::splat(1.0 / 40320.0);
    let t10 = S::splat(-1.0 / 3628800.0);
    let z = r * r;
    let w = z * z;
    let s = r + (r * z) * ((t3 + z * t5) + w * (t7 + z * t9));
    // z/2 - z^2 (...) is far below 1, so 1 minus it is rounded once.
    let c = S::splat(1.0) - (S::splat(0.5) * z - w * ((t4 + z * t6) + w * (t8 + z * t10)));
    (s, c)
}

/// Whether [`sin_cos_all`] may take the short kernel for `x` (|x| <= 1/8).
#[inline(always)]
pub(crate) fn is_small(x: f64) -> bool {
    x.abs() <= SMALL
}

/// The short kernel of [`sin_cos_all`], for |x| <= 1/8 ([`is_small`]).
#[inline(always)]
pub(crate) fn small_sin_cos(x: f64) -> (f64, f64) {
    small_kernel(x)
}

/// Largest |x| for [`small_kernel`].
const SMALL: f64 = 0.125;

/// (sin x, cos x) for each angle x of `angles` (in rad), in order: the short kernel for all
/// when all are at most 1/8, else [`sin_cos`] for each.
#[inline(always)]
pub fn sin_cos_all<const N: usize>(angles: [f64; N]) -> [(f64, f64); N] {
    sin_cos_lanes(angles)
}

/// [`sin_cos_all`] in every lane: the short kernel for all lanes of all angles when all are at
/// most 1/8, else [`sin_cos`] lane by lane. Either way each lane gets the kernel that
/// [`sin_cos_all`] picks for its angles, so every lane equals the scalar result bit for bit.
#[inline(always)]
pub fn sin_cos_lanes<S: Lanes, const N: usize>(angles: [S; N]) -> [(S, S); N] {
    if angles.iter().all(|x| x.all_at_most(SMALL)) {
        angles.map(small_kernel)
    } else {
        angles.map(|x| {
            const MOST_LANES: usize = 8;
            assert!(S::WIDTH <= MOST_LANES, "at most {MOST_LANES} lanes");
            let mut cos = [0.0; MOST_LANES];
            let sin = S::from_fn(|lane| {
                let (s, c) = sin_cos(x.lane(lane));
                cos[lane] = c;
                s
            });
            (sin, S::from_fn(|lane| cos[lane]))
        })
    }
}

/// (sin x, cos x) \[x in rad\].
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let ax = x.abs();
    if ax <= SMALL {
        small_kernel(x)
    } else if ax <= std::f64::consts::FRAC_PI_4 {
        kernel(x)
    } else if ax < LIMIT {
        reduced(x)
    } else {
        x.sin_cos()
    }
}

/// (sin x, cos x) for |x| < 2^19 pi/2, by the reduction and the Taylor polynomials.
#[inline(always)]
fn reduced(x: f64) -> (f64, f64) {
    let shifted = x * std::f64::consts::FRAC_2_PI + SHIFT;
    let k = shifted - SHIFT;
    // The last mantissa bits of `shifted` hold k + 2^51, so these are k mod 4.
    let quadrant = shifted.to_bits();
    let exact = x - k * PIO2_HI;
    let mid = k * PIO2_MID;
    let r = exact - mid;
    let tail = ((exact - r) - mid) - k * PIO2_LO;
    let (s, c) = kernel_with_tail(r, tail);
    // By quadrant 0, 1, 2, 3: (s, c), (c, -s), (-s, -c), (-c, s); selected with bit masks.
    let odd = (quadrant & 1).wrapping_neg();
    let (s, c) = (s.to_bits(), c.to_bits());
    let sin = (s & !odd) | (c & odd);
    let cos = (c & !odd) | (s & odd);
    let sin = f64::from_bits(sin ^ ((quadrant & 2) << 62));
    let cos = f64::from_bits(cos ^ ((quadrant.wrapping_add(1) & 2) << 62));
    (sin, cos)
}
