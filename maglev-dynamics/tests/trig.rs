//! The generated code's sin/cos kernel against the standard library.
use maglev_dynamics::trig::sin_cos;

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
