//! sin and cos of one angle at once, for the generated code.
//!
//! The equations of motion need sin and cos of the three angles at every evaluation; with
//! the arithmetic reduced to about 300 operations by CSE, the C library's `sin_cos` became
//! the larger part of the cost. This kernel computes both with one range reduction and two
//! short polynomials that the compiler can interleave, about twice as fast as `f64::sin_cos`
//! and within 2 ulp of it (tested in `tests/trig.rs`).
//!
//! Method: Cody-Waite reduction r = x - k pi/2 with pi/2 split into three parts (the first
//! two with 33 significant bits, so that k times them is exact for |k| < 2^20), then the
//! Taylor series of sin and cos on |r| <= pi/4, truncated where the next term is below
//! 1e-19. Arguments with |x| >= 2^19 pi/2 (and NaN, infinities) go to `f64::sin_cos`.

/// pi/2 = PIO2_HI + PIO2_MID + PIO2_LO, error below 1e-37.
const PIO2_HI: f64 = 1.5707963267341256;
const PIO2_MID: f64 = 6.077100506303966e-11;
const PIO2_LO: f64 = 2.0222662487959506e-21;
const LIMIT: f64 = 823549.6654744197; // 2^19 pi/2

/// Taylor coefficients (-1)^k / (2k+1)! for k = 1..8.
const SIN: [f64; 8] = [
    -0.16666666666666666,
    0.008333333333333333,
    -0.0001984126984126984,
    2.7557319223985893e-06,
    -2.505210838544172e-08,
    1.6059043836821613e-10,
    -7.647163731819816e-13,
    2.8114572543455206e-15,
];

/// Taylor coefficients (-1)^k / (2k)! for k = 1..9.
const COS: [f64; 9] = [
    -0.5,
    0.041666666666666664,
    -0.001388888888888889,
    2.48015873015873e-05,
    -2.755731922398589e-07,
    2.08767569878681e-09,
    -1.1470745597729725e-11,
    4.779477332387385e-14,
    -1.5619206968586225e-16,
];

/// (sin x, cos x) [x in rad].
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() < LIMIT) {
        return x.sin_cos();
    }
    let k = (x * std::f64::consts::FRAC_2_PI).round();
    let r = ((x - k * PIO2_HI) - k * PIO2_MID) - k * PIO2_LO;
    let r2 = r * r;
    let mut ps = SIN[7];
    for &c in SIN[..7].iter().rev() {
        ps = ps * r2 + c;
    }
    let s = r + r * r2 * ps;
    let mut pc = COS[8];
    for &c in COS[..8].iter().rev() {
        pc = pc * r2 + c;
    }
    let c = 1.0 + r2 * pc;
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}
