//! A free body (no forces, g0 = 0) integrated with the generated engine: kinetic energy, linear
//! momentum and the angular momentum about the moving mass centre are conserved, the mass
//! centre moves on a straight line, and the trajectory follows the hand-written reference
//! engine's. The body is loaded (h != 0, so the mass centre is not O) and has a full inertia
//! tensor, and it tumbles.
//!
//! The conserved quantities are computed from independent formulas: R from nalgebra's
//! `Rotation3::from_euler_angles` (checked here to be Rz Ry Rx) and omega_B from
//! docs/formats.md (checked against vee(R^T R')), never from an engine.

use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::{
    Equations, Geometry, InertialParameters, Load, Matrix3, State, Vector3, Vector6,
    VehicleDynamics,
};
use nalgebra::{Rotation3, SVector};

type X = SVector<f64, 12>;

fn geometry() -> Geometry {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/test-vehicle.json");
    Geometry::read(&path).unwrap()
}

/// Vehicle plus a load off O with its own full tensor.
fn parameters(geometry: &Geometry) -> InertialParameters {
    InertialParameters::of_geometry(geometry).with_load(&Load {
        mass: 25.0,
        position: Vector3::new(0.15, -0.08, 0.3),
        inertia: Matrix3::new(1.2, 0.15, -0.1, 0.15, 1.5, 0.05, -0.1, 0.05, 1.9),
    })
}

/// R = Rz(gamma) Ry(beta) Rx(alpha).
fn rotation(y: &Vector6<f64>) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(y[3], y[4], y[5]).matrix()
}

/// omega_B of docs/formats.md.
fn omega_b(y: &Vector6<f64>, yd: &Vector6<f64>) -> Vector3<f64> {
    let (sa, ca) = y[3].sin_cos();
    let (sb, cb) = y[4].sin_cos();
    Vector3::new(yd[3] - yd[5] * sb, yd[4] * ca + yd[5] * sa * cb, -yd[4] * sa + yd[5] * ca * cb)
}

fn split(x: &X) -> (Vector6<f64>, Vector6<f64>) {
    (x.fixed_rows::<6>(0).into_owned(), x.fixed_rows::<6>(6).into_owned())
}

/// The conserved quantities of a state, from the formulas above.
struct Invariants {
    /// T = 1/2 m |v_c|^2 + 1/2 omega_B . I_c omega_B (Koenig).
    energy: f64,
    /// m v_c, inertial.
    linear: Vector3<f64>,
    /// R I_c omega_B: angular momentum about the mass centre, inertial axes.
    angular: Vector3<f64>,
    /// Inertial position of the mass centre, r + R c.
    centre: Vector3<f64>,
}

fn invariants(p: &InertialParameters, x: &X) -> Invariants {
    let (y, yd) = split(x);
    let r = rotation(&y);
    let w = omega_b(&y, &yd);
    let c = p.first_moment / p.mass;
    let inertia_c =
        p.inertia - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * p.mass;
    let v_c = yd.fixed_rows::<3>(0) + r * w.cross(&c);
    Invariants {
        energy: 0.5 * p.mass * v_c.norm_squared() + 0.5 * w.dot(&(inertia_c * w)),
        linear: v_c * p.mass,
        angular: r * (inertia_c * w),
        centre: y.fixed_rows::<3>(0) + r * c,
    }
}

fn derivative(engine: &dyn VehicleDynamics, p: &InertialParameters, x: &X) -> X {
    let (y, yd) = split(x);
    let forces = vec![Vector3::zeros(); engine.points().len()];
    let ydd = engine
        .accelerations(p, &State { coordinates: y, rates: yd }, &forces, 0.0)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut out = X::zeros();
    out.fixed_rows_mut::<6>(0).copy_from(&yd);
    out.fixed_rows_mut::<6>(6).copy_from(&ydd);
    out
}

/// Classical fixed-step Runge-Kutta of order 4; returns the state after every step.
fn rk4(
    engine: &dyn VehicleDynamics,
    p: &InertialParameters,
    x0: X,
    dt: f64,
    steps: usize,
) -> Vec<X> {
    let mut x = x0;
    let mut out = vec![x0];
    for _ in 0..steps {
        let k1 = derivative(engine, p, &x);
        let k2 = derivative(engine, p, &(x + k1 * (dt / 2.0)));
        let k3 = derivative(engine, p, &(x + k2 * (dt / 2.0)));
        let k4 = derivative(engine, p, &(x + k3 * dt));
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
        out.push(x);
    }
    out
}

/// A tumbling start: all three angle rates large, the mass centre drifting.
fn initial_state() -> X {
    let mut x = X::zeros();
    x.fixed_rows_mut::<6>(0).copy_from(&Vector6::new(0.2, -0.1, 0.05, 0.3, -0.2, 0.4));
    x.fixed_rows_mut::<6>(6).copy_from(&Vector6::new(0.4, -0.3, 0.2, 1.5, -0.8, 2.0));
    x
}

const DURATION: f64 = 4.0;

/// Largest drift of each invariant along a trajectory, relative to its size at the start:
/// (energy, linear momentum, angular momentum, mass centre off its straight line \[m\]).
fn drifts(p: &InertialParameters, trajectory: &[X], dt: f64) -> [f64; 4] {
    let start = invariants(p, &trajectory[0]);
    let mut d = [0.0f64; 4];
    for (n, x) in trajectory.iter().enumerate() {
        let now = invariants(p, x);
        let line = start.centre + start.linear / p.mass * (n as f64 * dt);
        d[0] = d[0].max((now.energy - start.energy).abs() / start.energy);
        d[1] = d[1].max((now.linear - start.linear).norm() / start.linear.norm());
        d[2] = d[2].max((now.angular - start.angular).norm() / start.angular.norm());
        d[3] = d[3].max((now.centre - line).norm());
    }
    d
}

#[test]
fn nalgebra_euler_angles_are_rz_ry_rx_and_omega_b_matches_the_rotation_rate() {
    let elementary = |axis: usize, q: f64| {
        let (s, c) = q.sin_cos();
        match axis {
            0 => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
            1 => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
            _ => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
        }
    };
    for (a, b, g) in [(0.3, -0.2, 0.4), (-1.2, 1.1, 2.9), (2.0, -0.7, -3.0), (0.0, 0.0, 0.0)] {
        let y = Vector6::new(0.0, 0.0, 0.0, a, b, g);
        let product = elementary(2, g) * elementary(1, b) * elementary(0, a);
        assert!((rotation(&y) - product).abs().max() < 1e-15, "angles ({a}, {b}, {g})");
        // omega_B = vee(R^T R') along some rates, by central differences.
        let yd = Vector6::new(0.0, 0.0, 0.0, 1.5, -0.8, 2.0);
        let h = 1e-6;
        let r_dot = (rotation(&(y + yd * h)) - rotation(&(y - yd * h))) / (2.0 * h);
        let skew = rotation(&y).transpose() * r_dot;
        let vee = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
        assert!((vee - omega_b(&y, &yd)).norm() < 1e-8, "omega_B at ({a}, {b}, {g})");
    }
}

#[test]
fn free_tumbling_body_conserves_energy_and_momenta_and_follows_the_reference() {
    let geometry = geometry();
    let engine = TestVehicle::new();
    assert!(TestVehicle::was_generated_from(&geometry));
    let reference = ReferenceDynamics::new(&geometry);
    let p = parameters(&geometry);
    assert!(p.first_moment.norm() > 1.0, "the load moves the mass centre off O");
    assert!(p.inertia[(0, 1)] != 0.0 && p.inertia[(0, 2)] != 0.0 && p.inertia[(1, 2)] != 0.0);

    let dt = 1e-3;
    let steps = (DURATION / dt).round() as usize;
    let trajectory = rk4(&engine, &p, initial_state(), dt, steps);

    // Away from gimbal lock (beta = +-90 deg) throughout, and really tumbling.
    let beta_max = trajectory.iter().map(|x| x[4].abs()).fold(0.0, f64::max);
    let alpha_span = trajectory.iter().map(|x| x[3]).fold(f64::MIN, f64::max)
        - trajectory.iter().map(|x| x[3]).fold(f64::MAX, f64::min);
    let gamma_span = trajectory.iter().map(|x| x[5]).fold(f64::MIN, f64::max)
        - trajectory.iter().map(|x| x[5]).fold(f64::MAX, f64::min);
    eprintln!(
        "max |beta| {:.1} deg, alpha spans {:.1} deg, gamma spans {:.1} deg",
        beta_max.to_degrees(),
        alpha_span.to_degrees(),
        gamma_span.to_degrees()
    );
    assert!(beta_max.to_degrees() < 75.0, "too close to gimbal lock: {beta_max}");
    assert!(alpha_span > 1.0 && gamma_span > 3.0, "the body does not tumble");

    // T = 1/2 Yd^T M Yd with the engine's M is the independent kinetic energy.
    let mut eq = Equations::default();
    for x in trajectory.iter().step_by(97) {
        let (y, yd) = split(x);
        let forces = vec![Vector3::zeros(); geometry.points().len()];
        engine.equations(&p, &State { coordinates: y, rates: yd }, &forces, 0.0, &mut eq);
        let t_m = 0.5 * yd.dot(&(eq.mass_matrix * yd));
        let t = invariants(&p, x).energy;
        assert!((t_m - t).abs() <= 1e-12 * t, "1/2 Yd^T M Yd = {t_m}, T = {t}");
        assert!(eq.gyroscopic.norm() > 1.0, "tumbling has gyroscopic forces");
    }

    let d = drifts(&p, &trajectory, dt);
    eprintln!(
        "dt {dt}: relative drift of T {:.2e}, of m v_c {:.2e}, of L_c {:.2e}; \
         mass centre off its line by {:.2e} m",
        d[0], d[1], d[2], d[3]
    );
    assert!(d[0] < 1e-11, "energy drifts by {:e}", d[0]);
    assert!(d[1] < 1e-11, "linear momentum drifts by {:e}", d[1]);
    assert!(d[2] < 1e-10, "angular momentum drifts by {:e}", d[2]);
    assert!(d[3] < 1e-11, "mass centre leaves its straight line by {:e} m", d[3]);

    // The drift is the integrator's: with twice the step it grows by about 2^4 (a wrong
    // model would drift at any step).
    let coarse = rk4(&engine, &p, initial_state(), 2.0 * dt, steps / 2);
    let dc = drifts(&p, &coarse, 2.0 * dt);
    eprintln!("dt {}: relative drift of T {:.2e}, of L_c {:.2e}", 2.0 * dt, dc[0], dc[2]);
    for (what, fine, coarse) in [("energy", d[0], dc[0]), ("angular momentum", d[2], dc[2])] {
        let ratio = coarse / fine;
        eprintln!("{what}: drift ratio for doubled step {ratio:.1}");
        assert!((8.0..=64.0).contains(&ratio), "{what}: drift ratio {ratio} for doubled step");
    }

    // The hand-written engine, same integrator: the same trajectory up to rounding.
    let reference_trajectory = rk4(&reference, &p, initial_state(), dt, steps);
    let mut worst = (0.0f64, 0.0f64);
    for (a, b) in trajectory.iter().zip(&reference_trajectory) {
        let (da, db) = (split(&(a - b)).0.abs().max(), split(&(a - b)).1.abs().max());
        worst = (worst.0.max(da), worst.1.max(db));
    }
    eprintln!(
        "generated vs reference: largest difference of Y {:.2e}, of Yd {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "trajectories part: {worst:?}");
}

/// `geometry/test-vehicle.json`, the vehicle of the reference data: `build.rs` generates it
/// into `$OUT_DIR` for the tests only (a fixture, not public API), through the public API as
/// any other crate's generated engine.
#[allow(dead_code)] // each test uses a different part of it
mod test_vehicle {
    include!(concat!(env!("OUT_DIR"), "/test-vehicle.rs"));
}
use test_vehicle::TestVehicle;
