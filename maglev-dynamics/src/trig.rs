//! sin and cos of one angle at once, for the generated code.
//!
//! The equations of motion need sin and cos of the three angles at every evaluation; with
//! the arithmetic reduced to about 300 operations by CSE, the C library's `sin_cos` became
//! a large part of the cost. This kernel computes both with one range reduction and two
//! short polynomials that the compiler can interleave, without a call, and stays within
//! 2 ulp of `f64::sin_cos` (tested in `tests/trig.rs`).
//!
//! Method (after fdlibm's `__kernel_sin`/`__kernel_cos`):
//!
//! - |x| <= pi/4 (every attitude angle of a levitating vehicle): no reduction at all.
//! - otherwise, Cody-Waite reduction r + r_tail = x - k pi/2 with pi/2 split into three
//!   parts (the first two with 33 significant bits, so that k times them is exact for
//!   |k| < 2^20) and k rounded to the nearest integer by adding and subtracting 1.5 * 2^52
//!   (no call to `round`, which is a library call on baseline x86-64); the rounding error of
//!   the subtraction is kept as a tail and corrects the result to first order.
//! - the minimax polynomials of fdlibm on |r| <= pi/4 (degree 13 for sin, 14 for cos,
//!   error below 2^-58 relative), evaluated in two halves to shorten the dependency chain,
//!   and the cosine as 1 - r^2/2 + ... with the rounding error of 1 - r^2/2 added back.
//!
//! Arguments with |x| >= 2^19 pi/2 (and NaN, infinities) go to `f64::sin_cos`.

/// pi/2 = PIO2_HI + PIO2_MID + PIO2_LO, error below 1e-37.
const PIO2_HI: f64 = 1.5707963267341256;
const PIO2_MID: f64 = 6.077100506303966e-11;
const PIO2_LO: f64 = 2.0222662487959506e-21;
const LIMIT: f64 = 823549.6654744197; // 2^19 pi/2
/// 1.5 * 2^52: adding and subtracting it rounds a double below 2^51 to an integer.
const SHIFT: f64 = 6755399441055744.0;

/// fdlibm's `__kernel_sin` coefficients (sin r = r + r^3 (S1 + r^2 S2 + ...)).
const S1: f64 = -1.66666666666666324348e-01;
const S2: f64 = 8.33333333332248946124e-03;
const S3: f64 = -1.98412698298579493134e-04;
const S4: f64 = 2.75573137070700676789e-06;
const S5: f64 = -2.50507602534068634195e-08;
const S6: f64 = 1.58969099521155010221e-10;

/// fdlibm's `__kernel_cos` coefficients (cos r = 1 - r^2/2 + r^4 (C1 + r^2 C2 + ...)).
const C1: f64 = 4.16666666666666019037e-02;
const C2: f64 = -1.38888888888741095749e-03;
const C3: f64 = 2.48015872894767294178e-05;
const C4: f64 = -2.75573143513906633035e-07;
const C5: f64 = 2.08757232129817482790e-09;
const C6: f64 = -1.13596475577881948265e-11;

/// The two polynomials: sin r = r + r^3 (S1 + z S2 + ... + z^5 S6), cos r = 1 - z/2 +
/// z^2 (C1 + ... + z^5 C6) with z = r^2; returns z, r^3, the S2.. part and the C1.. part.
#[inline(always)]
fn polynomials(r: f64) -> (f64, f64, f64, f64) {
    let z = r * r;
    let w = z * z;
    let ps = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let pc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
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

/// (sin x, cos x) [x in rad].
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let ax = x.abs();
    if ax <= std::f64::consts::FRAC_PI_4 {
        return kernel(x);
    }
    if !(ax < LIMIT) {
        return x.sin_cos();
    }
    let shifted = x * std::f64::consts::FRAC_2_PI + SHIFT;
    let k = shifted - SHIFT;
    // The last mantissa bits of `shifted` hold k + 2^51, so these are k mod 4.
    let quadrant = shifted.to_bits() & 3;
    let exact = x - k * PIO2_HI;
    let mid = k * PIO2_MID;
    let r = exact - mid;
    let tail = ((exact - r) - mid) - k * PIO2_LO;
    let (s, c) = kernel_with_tail(r, tail);
    match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}
