//! The dynamics generated at build time from `vehicle.json` against the tape engine, which
//! evaluates the same derivation at run time from the same file.

use custom_vehicle::{geometry, Carrier, GEOMETRY_FILE};
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{
    Equations, Geometry, InertialParameters, Load, Matrix3, PointKind, PointKinematics, State,
    Vector3, Vector6, VehicleDynamics,
};

/// A small deterministic generator of numbers in [-1, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// `a` equals `b` to 1e-10 relative, entry by entry; an entry that is zero up to rounding in
/// a larger sum may differ by 1e-10 of 1e-6 of the largest entry of the quantity.
fn assert_close(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len());
    let largest = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        let tolerance = 1e-10 * x.abs().max(y.abs()).max(1e-6 * largest);
        assert!((x - y).abs() <= tolerance, "{what}[{k}]: generated {x:e}, tape {y:e}");
    }
}

fn from_file() -> Geometry {
    Geometry::read(std::path::Path::new(GEOMETRY_FILE)).unwrap()
}

#[test]
fn generated_code_is_for_the_six_head_geometry() {
    let g = from_file();
    assert!(Carrier::was_generated_from(&g));
    assert_eq!(geometry(), g);
    assert_eq!(Carrier::GEOMETRY_NAME, "six-head-carrier");
    assert_eq!(Carrier::new().points(), g.points());
    let count = |kind| g.points().iter().filter(|p| p.kind == kind).count();
    assert_eq!(count(PointKind::SupportMagnet), 6);
    assert_eq!(count(PointKind::Motor), 6);
    assert_eq!(count(PointKind::LightBarrier), 4);
}

#[test]
fn generated_dynamics_agree_with_the_tape_engine_at_random_states() {
    let g = from_file();
    let generated = Carrier::new();
    let tape = TapeDynamics::new(&g).unwrap();
    let vehicle = InertialParameters::of_geometry(&g);
    let n = g.points().len();
    let mut rng = Lcg(2024);
    for _ in 0..200 {
        let state = State {
            coordinates: Vector6::from_fn(|i, _| rng.next() * if i < 3 { 5.0 } else { 1.5 }),
            rates: Vector6::from_fn(|_, _| rng.next() * 2.0),
        };
        let load = Load {
            mass: 50.0 * (rng.next() + 1.0),
            position: Vector3::from_fn(|_, _| rng.next() * 0.5),
            inertia: Matrix3::from_diagonal(&Vector3::from_fn(|_, _| 1.0 + rng.next())),
        };
        let parameters = vehicle.with_load(&load);
        let forces: Vec<Vector3<f64>> =
            (0..n).map(|_| Vector3::from_fn(|_, _| rng.next() * 400.0)).collect();
        let g0 = 9.81 + rng.next();
        let (mut a, mut b) = (Equations::default(), Equations::default());
        generated.equations(&parameters, &state, &forces, g0, &mut a);
        tape.equations(&parameters, &state, &forces, g0, &mut b);
        assert_close("M", a.mass_matrix.as_slice(), b.mass_matrix.as_slice());
        assert_close("k", a.gyroscopic.as_slice(), b.gyroscopic.as_slice());
        assert_close("g", a.generalized_forces.as_slice(), b.generalized_forces.as_slice());
        let mut ka = vec![PointKinematics::default(); n];
        let mut kb = vec![PointKinematics::default(); n];
        generated.point_kinematics(&state, &mut ka);
        tape.point_kinematics(&state, &mut kb);
        for (p, (x, y)) in g.points().iter().zip(ka.iter().zip(&kb)) {
            assert_close(&p.name, x.position.as_slice(), y.position.as_slice());
            assert_close(&p.name, x.velocity.as_slice(), y.velocity.as_slice());
        }
    }
}
