//! What several of the pipeline's tests share.

/// Fits a damped oscillation y_k ~ C r^k cos(w k dt + phi) + const by linear prediction on its
/// differences: d_k+2 = c1 d_k+1 + c2 d_k in least squares, r^2 = -c2, 2 r cos(w dt) = c1.
/// Returns (growth rate, angular frequency) \[1/s, rad/s\].
pub fn fit_mode(y: &[f64], dt: f64) -> (f64, f64) {
    let d: Vec<f64> = y.windows(2).map(|w| w[1] - w[0]).collect();
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..d.len() - 2 {
        let (a, b, t) = (d[k + 1], d[k], d[k + 2]);
        s11 += a * a;
        s12 += a * b;
        s22 += b * b;
        r1 += a * t;
        r2 += b * t;
    }
    let det = s11 * s22 - s12 * s12;
    let c1 = (r1 * s22 - r2 * s12) / det;
    let c2 = (s11 * r2 - s12 * r1) / det;
    let r = (-c2).sqrt();
    ((r.ln()) / dt, (c1 / (2.0 * r)).acos() / dt)
}
