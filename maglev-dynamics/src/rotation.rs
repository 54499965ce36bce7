//! The attitude of the body: R(Y) of the Cardan angles, with the project's sine and cosine.

use nalgebra::{Matrix3, Vector3, Vector6};

use crate::trig::{sin_cos, sin_cos_all};

/// R = Rz(gamma) Ry(beta) Rx(alpha) of the coordinates Y (paper eq. 1): body components to
/// inertial ones, v_I = R v_B. Uses [`sin_cos_all`] (no library call), so it agrees to the bit
/// with what generated engines compute.
#[inline]
pub fn rotation(coordinates: &Vector6<f64>) -> Matrix3<f64> {
    let y = coordinates;
    let [(sa, ca), (sb, cb), (sg, cg)] = sin_cos_all([y[3], y[4], y[5]]);
    Matrix3::new(
        cg * cb,
        cg * sb * sa - sg * ca,
        cg * sb * ca + sg * sa,
        sg * cb,
        sg * sb * sa + cg * ca,
        sg * sb * ca - cg * sa,
        -sb,
        cb * sa,
        cb * ca,
    )
}

/// Body axis 1 (forward) in inertial components: the first column of [`rotation`], from beta
/// and gamma alone.
#[inline]
pub fn forward_axis(coordinates: &Vector6<f64>) -> Vector3<f64> {
    let (sb, cb) = sin_cos(coordinates[4]);
    let (sg, cg) = sin_cos(coordinates[5]);
    Vector3::new(cg * cb, sg * cb, -sb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn rotation_is_nalgebras_z_y_x_sequence_and_forward_is_its_first_column() {
        for k in 0..200 {
            let t = k as f64;
            let y = Vector6::new(
                0.0,
                0.0,
                0.0,
                0.7 * (t * 0.37).sin(),
                0.4 * (t * 0.91).cos(),
                0.05 * t - 3.0,
            );
            // nalgebra's roll-pitch-yaw is Rz(yaw) Ry(pitch) Rx(roll).
            let expected = Rotation3::from_euler_angles(y[3], y[4], y[5]).into_inner();
            let r = rotation(&y);
            assert!((r - expected).abs().max() < 4e-16, "{y}: {r} vs {expected}");
            assert!((forward_axis(&y) - r.column(0)).abs().max() < 4e-16);
        }
    }
}
