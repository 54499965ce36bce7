//! The generated code's sin/cos kernel against the standard library.
use maglev_dynamics::{sin_cos, sin_cos_all};

fn ulps(a: f64, b: f64) -> f64 {
    // Distance in units of the last place of the larger magnitude (at least of 2^-53, so
    // that values near zero are judged absolutely).
    (a - b).abs() / (f64::EPSILON * b.abs().max(a.abs()).max(0.5) / 2.0)
}

#[test]
fn kernel_matches_std_within_two_ulp() {
    let mut worst: f64 = 0.0;
    let mut x = -20.0;
    while x < 20.0 {
        let (s, c) = sin_cos(x);
        let (s0, c0) = x.sin_cos();
        worst = worst.max(ulps(s, s0)).max(ulps(c, c0));
        x += 1.234567e-4;
    }
    for &x in &[0.0, -0.0, 1e-300, 1e-8, std::f64::consts::FRAC_PI_4, 1.0e5 + 0.3, -7.5e5, 8.2e5] {
        let (s, c) = sin_cos(x);
        let (s0, c0) = x.sin_cos();
        worst = worst.max(ulps(s, s0)).max(ulps(c, c0));
    }
    assert!(worst <= 2.0, "worst error {worst} ulp");
}

#[test]
fn kernel_falls_back_for_huge_and_non_finite_arguments() {
    assert_eq!(sin_cos(1e10), 1e10f64.sin_cos());
    let (s, c) = sin_cos(f64::NAN);
    assert!(s.is_nan() && c.is_nan());
    let (s, c) = sin_cos(f64::INFINITY);
    assert!(s.is_nan() && c.is_nan());
}

/// Distance in units of the last place of `b` itself (no absolute floor near zero).
fn relative_ulps(a: f64, b: f64) -> f64 {
    if a == b {
        return 0.0;
    }
    let m = b.abs();
    (a - b).abs() / (f64::from_bits(m.to_bits() + 1) - m)
}

#[test]
fn kernel_matches_std_on_random_arguments_of_every_range() {
    // A xorshift generator: deterministic, no dependency.
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for (lo, hi) in [(0.0, 0.125), (0.1, 0.8), (0.7, 4.0), (4.0, 100.0), (100.0, 1e4), (1e4, 8.2e5)]
    {
        let mut worst: f64 = 0.0;
        for _ in 0..200_000 {
            let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
            let x = if next() & 1 == 1 { -(lo + (hi - lo) * u) } else { lo + (hi - lo) * u };
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max(relative_ulps(s, s0)).max(relative_ulps(c, c0));
        }
        assert!(worst <= 2.0, "worst error {worst} ulp on [{lo}, {hi}]");
    }
}

#[test]
fn all_angles_at_once_match_std() {
    let cases: [[f64; 3]; 7] = [
        [0.01, -0.02, 0.05],
        [0.125, -0.125, 0.0],
        [0.01, -0.02, 1.3],
        [-0.0, std::f64::consts::FRAC_PI_4, -3.0],
        [2.0, -7.0, 1e5],
        [0.3, -0.2, 1e6],
        [f64::NAN, 0.1, -0.1],
    ];
    for angles in cases {
        for (x, (s, c)) in angles.iter().zip(sin_cos_all(angles)) {
            let (s0, c0) = x.sin_cos();
            if x.is_nan() {
                assert!(s.is_nan() && c.is_nan());
                continue;
            }
            assert!(relative_ulps(s, s0) <= 2.0 && relative_ulps(c, c0) <= 2.0, "{x}");
        }
    }
    // Random angles, the yaw often large: the general path for all three.
    let mut state: u64 = 12345;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..100_000 {
        let angles = [next() * 0.2, next() * 0.2, next() * 10.0];
        for (x, (s, c)) in angles.iter().zip(sin_cos_all(angles)) {
            let (s0, c0) = x.sin_cos();
            assert!(relative_ulps(s, s0) <= 2.0 && relative_ulps(c, c0) <= 2.0, "{x}");
        }
    }
    assert_eq!(sin_cos_all([0.5]), [sin_cos(0.5)]);
    assert_eq!(sin_cos_all::<0>([]), []);
}
