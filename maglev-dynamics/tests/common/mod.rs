//! Checks shared by the tests of every engine (reference, generated, tape): the external
//! reference data and engine-independent finite-difference identities. Everything takes
//! `&dyn VehicleDynamics` so each engine is held to the same standard.

// Each test binary includes this module and uses only part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use maglev_dynamics::{dynamics_json, tree_dynamics_json, MultibodyDynamics, StateFile};

/// Includes a fixture the build script generated into `$OUT_DIR` (`$file`) in a module of its
/// own (every generated file names the dynamics crate `dynamics`) and re-exports its type.
#[allow(unused_macros)] // not every test binary includes a fixture
macro_rules! fixture {
    ($module:ident, $file:literal, $ty:ident) => {
        // Each test uses only part of a fixture's API.
        #[allow(dead_code)]
        mod $module {
            include!(concat!(env!("OUT_DIR"), "/", $file));
        }
        pub use $module::$ty;
    };
}
#[allow(unused_imports)]
pub(crate) use fixture;

/// Tree geometries shared with the build script.
#[path = "../../fixtures/trees.rs"]
pub mod trees;
use maglev_dynamics::{
    EquationPartials, Equations, Geometry, InertialParameters, Matrix3, PointJacobian,
    PointKinematics, State, Vector3, Vector6, VehicleDynamics,
};
use serde_json::Value;

/// Relative tolerance of the reference data (tests/reference-data/README.md).
pub const REFERENCE_TOLERANCE: f64 = 1e-9;

/// The directory of the workspace's external reference data.
pub fn reference_data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/reference-data")
}

/// The geometry the reference cases were computed for.
pub fn reference_geometry() -> Geometry {
    let path = reference_data_dir().join("test-vehicle.json");
    Geometry::read(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// One case of `test-vehicle-cases.json`.
pub struct ReferenceCase {
    /// The state, parsed as `maglev dynamics` parses a state file.
    pub input: StateFile,
    /// The expected output of `maglev dynamics` at that state.
    pub expected: Value,
}

/// All cases of `test-vehicle-cases.json`, parsed against `geometry`'s points.
pub fn reference_cases(geometry: &Geometry) -> Vec<ReferenceCase> {
    let path = reference_data_dir().join("test-vehicle-cases.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let file: Value = serde_json::from_str(&text).expect("reference cases are JSON");
    assert_eq!(file["geometry"], "test-vehicle.json", "cases belong to test-vehicle.json");
    let cases = file["cases"].as_array().expect("`cases` is an array");
    cases
        .iter()
        .enumerate()
        .map(|(i, case)| {
            let state_text = serde_json::to_string(&case["state"]).unwrap();
            let name = PathBuf::from(format!("{}#case{i}", path.display()));
            let input = StateFile::parse(&name, &state_text, geometry.points())
                .unwrap_or_else(|e| panic!("{e}"));
            ReferenceCase { input, expected: case["expected"].clone() }
        })
        .collect()
}

/// Compares `engine` (built for the reference geometry) with every output of every reference
/// case and returns one line per disagreement; empty means the engine agrees.
///
/// Each output (the mass matrix, k, g, and each point's position and velocity) is compared
/// entry by entry with tolerance `REFERENCE_TOLERANCE * max(1, largest |expected entry|)`.
/// Missing, extra or misshapen outputs are disagreements too.
pub fn reference_mismatches(engine: &dyn VehicleDynamics) -> Vec<String> {
    let geometry = reference_geometry();
    let names: Vec<&str> = engine.points().iter().map(|p| p.name.as_str()).collect();
    let expected_names: Vec<&str> = geometry.points().iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, expected_names, "engine must have the reference geometry's points");
    let vehicle = InertialParameters::of_geometry(&geometry);
    let mut mismatches = Vec::new();
    for (i, case) in reference_cases(&geometry).iter().enumerate() {
        let actual = dynamics_json(engine, vehicle, &case.input);
        compare_outputs(&format!("case {i}"), &actual, &case.expected, &mut mismatches);
    }
    mismatches
}

/// Panics with every disagreement between `engine` and the reference data.
pub fn assert_matches_reference_data(engine: &dyn VehicleDynamics) {
    let mismatches = reference_mismatches(engine);
    assert!(
        mismatches.is_empty(),
        "engine `{}` disagrees with the reference data in {} places:\n{}",
        engine.name(),
        mismatches.len(),
        mismatches.join("\n")
    );
}

pub fn compare_outputs(case: &str, actual: &Value, expected: &Value, out: &mut Vec<String>) {
    let (Some(actual), Some(expected)) = (actual.as_object(), expected.as_object()) else {
        out.push(format!("{case}: output is not a JSON object"));
        return;
    };
    for key in actual.keys().filter(|k| !expected.contains_key(*k)) {
        out.push(format!("{case}: unexpected output `{key}`"));
    }
    for (key, want) in expected {
        let Some(got) = actual.get(key) else {
            out.push(format!("{case}: output `{key}` missing"));
            continue;
        };
        if key == "points" {
            compare_points(case, got, want, out);
        } else {
            compare_numbers(&format!("{case}: {key}"), got, want, out);
        }
    }
}

fn compare_points(case: &str, actual: &Value, expected: &Value, out: &mut Vec<String>) {
    let (Some(actual), Some(expected)) = (actual.as_object(), expected.as_object()) else {
        out.push(format!("{case}: points is not a JSON object"));
        return;
    };
    for name in actual.keys().filter(|k| !expected.contains_key(*k)) {
        out.push(format!("{case}: unexpected point `{name}`"));
    }
    for (name, want) in expected {
        let Some(got) = actual.get(name) else {
            out.push(format!("{case}: point `{name}` missing"));
            continue;
        };
        for quantity in ["position", "velocity"] {
            compare_numbers(
                &format!("{case}: {name}.{quantity}"),
                &got[quantity],
                &want[quantity],
                out,
            );
        }
    }
}

/// Compares two (nested) arrays of numbers of the same shape.
fn compare_numbers(what: &str, actual: &Value, expected: &Value, out: &mut Vec<String>) {
    let mut got = Vec::new();
    let mut want = Vec::new();
    if !flatten(actual, &mut got) || !flatten(expected, &mut want) {
        out.push(format!("{what}: not an array of numbers"));
        return;
    }
    if got.len() != want.len() || shape(actual) != shape(expected) {
        out.push(format!("{what}: shape {:?}, expected {:?}", shape(actual), shape(expected)));
        return;
    }
    let scale = want.iter().fold(1.0f64, |s, x| s.max(x.abs()));
    let tolerance = REFERENCE_TOLERANCE * scale;
    for (j, (g, w)) in got.iter().zip(&want).enumerate() {
        let difference = g - w;
        if difference.is_nan() || difference.abs() > tolerance {
            out.push(format!(
                "{what}[{j}]: {g:e}, expected {w:e} (off by {difference:.3e}, tolerance {tolerance:.3e})"
            ));
        }
    }
}

fn flatten(value: &Value, out: &mut Vec<f64>) -> bool {
    match value {
        Value::Number(n) => n.as_f64().map(|x| out.push(x)).is_some(),
        Value::Array(items) => items.iter().all(|v| flatten(v, out)),
        _ => false,
    }
}

fn shape(value: &Value) -> Vec<usize> {
    match value {
        Value::Array(items) => {
            let mut s = vec![items.len()];
            if let Some(first) = items.first() {
                s.extend(shape(first));
            }
            s
        }
        _ => Vec::new(),
    }
}

// ---------------------------------------------------------------------------------------------
// Engine-independent identities, checked by finite differences. The kinematics used here come
// from nalgebra's Euler-angle rotation and the formula for omega_B in docs/formats.md, not from
// any engine, so they are independent of the reference data and of the engine under test.

/// R = Rz(gamma) Ry(beta) Rx(alpha) from nalgebra (roll-pitch-yaw, applied in that order).
pub fn rotation(y: &Vector6<f64>) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_euler_angles(y[3], y[4], y[5]).matrix()
}

/// omega_B of docs/formats.md.
pub fn body_angular_velocity(y: &Vector6<f64>, yd: &Vector6<f64>) -> Vector3<f64> {
    let (sa, ca) = y[3].sin_cos();
    let (sb, cb) = y[4].sin_cos();
    Vector3::new(yd[3] - yd[5] * sb, yd[4] * ca + yd[5] * sa * cb, -yd[4] * sa + yd[5] * ca * cb)
}

/// T = 1/2 m |v|^2 + v . R (omega x h) + 1/2 omega . I_O omega.
pub fn kinetic_energy(parameters: &InertialParameters, y: &Vector6<f64>, yd: &Vector6<f64>) -> f64 {
    let v = yd.fixed_rows::<3>(0).into_owned();
    let omega = body_angular_velocity(y, yd);
    let m = parameters.mass;
    0.5 * m * v.norm_squared()
        + v.dot(&(rotation(y) * omega.cross(&parameters.first_moment)))
        + 0.5 * omega.dot(&(parameters.inertia * omega))
}

/// Potential energy of gravity, V = m g0 (z of the mass centre).
pub fn potential_energy(parameters: &InertialParameters, y: &Vector6<f64>, g0: f64) -> f64 {
    g0 * (parameters.mass * y[2] + (rotation(y) * parameters.first_moment)[2])
}

/// The states of the reference cases with their (loaded) inertial parameters, forces and g0:
/// a spread of small and large angles, loads and rates to run identities on.
pub fn sample_states() -> Vec<(InertialParameters, StateFile)> {
    let geometry = reference_geometry();
    let vehicle = InertialParameters::of_geometry(&geometry);
    reference_cases(&geometry)
        .into_iter()
        .map(|case| {
            let parameters = match &case.input.load {
                Some(load) => vehicle.with_load(load),
                None => vehicle,
            };
            (parameters, case.input)
        })
        .collect()
}

fn kinematics(engine: &dyn VehicleDynamics, state: &State) -> Vec<PointKinematics> {
    let mut out = vec![PointKinematics::default(); engine.points().len()];
    engine.point_kinematics(state, &mut out);
    out
}

fn equations(
    engine: &dyn VehicleDynamics,
    parameters: &InertialParameters,
    state: &State,
    forces: &[Vector3<f64>],
    g0: f64,
) -> Equations {
    let mut eq = Equations::default();
    engine.equations(parameters, state, forces, g0, &mut eq);
    eq
}

fn assert_close(what: &str, actual: f64, expected: f64, tolerance: f64) {
    assert!(
        (actual - expected).abs() <= tolerance,
        "{what}: {actual:e}, expected {expected:e} (difference {:.3e}, tolerance {tolerance:.3e})",
        actual - expected
    );
}

/// Point positions are r + R p (R from nalgebra), and point velocities equal the central
/// difference of the engine's positions along the state's rates.
pub fn check_point_kinematics_by_differences(engine: &dyn VehicleDynamics) {
    const STEP: f64 = 1e-5;
    for (i, (_, input)) in sample_states().iter().enumerate() {
        let state = input.state;
        let y = state.coordinates;
        let kin = kinematics(engine, &state);
        let shifted = |sign: f64| State { coordinates: y + state.rates * (sign * STEP), ..state };
        let ahead = kinematics(engine, &shifted(1.0));
        let behind = kinematics(engine, &shifted(-1.0));
        let r = rotation(&y);
        for (j, point) in engine.points().iter().enumerate() {
            let position = y.fixed_rows::<3>(0) + r * Vector3::from(point.position);
            let difference = (ahead[j].position - behind[j].position) / (2.0 * STEP);
            for c in 0..3 {
                let what = format!("state {i}, {}", point.name);
                assert_close(
                    &format!("{what} position[{c}]"),
                    kin[j].position[c],
                    position[c],
                    1e-12,
                );
                assert_close(
                    &format!("{what} velocity[{c}]"),
                    kin[j].velocity[c],
                    difference[c],
                    1e-8,
                );
            }
        }
    }
}

/// M is the Hessian of T with respect to the rates. T is quadratic in Yd, so the second
/// difference with a unit step is exact up to rounding; it is taken around the state's rates so
/// that a wrong M cannot hide behind zero rates.
pub fn check_mass_matrix_is_hessian_of_kinetic_energy(engine: &dyn VehicleDynamics) {
    for (i, (parameters, input)) in sample_states().iter().enumerate() {
        let state = input.state;
        let (y, yd) = (state.coordinates, state.rates);
        let mm = equations(engine, parameters, &state, &input.forces, input.g0).mass_matrix;
        let t = |d: Vector6<f64>| kinetic_energy(parameters, &y, &(yd + d));
        let unit = |k: usize| Vector6::ith(k, 1.0);
        let scale = mm.abs().max().max(1.0);
        for a in 0..6 {
            for b in 0..6 {
                let (ea, eb) = (unit(a), unit(b));
                let hessian = (t(ea + eb) - t(ea - eb) - t(eb - ea) + t(-ea - eb)) / 4.0;
                assert_close(
                    &format!("state {i}, M[{a}][{b}]"),
                    mm[(a, b)],
                    hessian,
                    1e-11 * scale,
                );
            }
        }
        // And T = 1/2 Yd^T M Yd at the state itself.
        let energy = 0.5 * yd.dot(&(mm * yd));
        assert_close(&format!("state {i}, T"), energy, t(Vector6::zeros()), 1e-11 * scale);
    }
}

/// k and g satisfy Lagrange's equations: with p = dT/dYd = M Yd,
/// k = (dp/dY) Yd - dT/dY and g = -dV/dY + sum_i J_i^T R F_i, where J_i is the Jacobian of
/// point i's position. Derivatives are central differences of T, V and the positions.
pub fn check_lagrange_equations_by_differences(engine: &dyn VehicleDynamics) {
    const STEP: f64 = 1e-5;
    for (i, (parameters, input)) in sample_states().iter().enumerate() {
        let state = input.state;
        let (y, yd) = (state.coordinates, state.rates);
        let eq = equations(engine, parameters, &state, &input.forces, input.g0);
        let unit = |k: usize| Vector6::ith(k, STEP);
        // T is quadratic in Yd, so a unit step gives dT/dYd without truncation error and keeps
        // rounding small enough to difference p once more in time.
        let momentum = |y: &Vector6<f64>| {
            let t = |d: Vector6<f64>| kinetic_energy(parameters, y, &(yd + d));
            Vector6::from_fn(|k, _| (t(Vector6::ith(k, 1.0)) - t(-Vector6::ith(k, 1.0))) / 2.0)
        };
        let dp_dt = (momentum(&(y + yd * STEP)) - momentum(&(y - yd * STEP))) / (2.0 * STEP);
        let t = |d: Vector6<f64>| kinetic_energy(parameters, &(y + d), &yd);
        let dt_dy = Vector6::from_fn(|k, _| (t(unit(k)) - t(-unit(k))) / (2.0 * STEP));
        let k_expected = dp_dt - dt_dy;

        let v = |d: Vector6<f64>| potential_energy(parameters, &(y + d), input.g0);
        let mut g_expected = Vector6::from_fn(|k, _| -(v(unit(k)) - v(-unit(k))) / (2.0 * STEP));
        let r = rotation(&y);
        for (point, force) in engine.points().iter().zip(&input.forces) {
            let p = Vector3::from(point.position);
            let position = |d: Vector6<f64>| (y + d).fixed_rows::<3>(0) + rotation(&(y + d)) * p;
            for k in 0..6 {
                let column = (position(unit(k)) - position(-unit(k))) / (2.0 * STEP);
                g_expected[k] += column.dot(&(r * force));
            }
        }

        let k_scale = k_expected.abs().max().max(1.0);
        let g_scale = g_expected.abs().max().max(1.0);
        for a in 0..6 {
            assert_close(
                &format!("state {i}, k[{a}]"),
                eq.gyroscopic[a],
                k_expected[a],
                1e-6 * k_scale,
            );
            assert_close(
                &format!("state {i}, g[{a}]"),
                eq.generalized_forces[a],
                g_expected[a],
                1e-6 * g_scale,
            );
        }
    }
}

/// omega_B of docs/formats.md agrees with the angular velocity of nalgebra's rotation matrix,
/// vee(R^T dR/dt), by central differences. Guards the formula the other identities rely on.
pub fn check_angular_velocity_formula() {
    const STEP: f64 = 1e-6;
    for (i, (_, input)) in sample_states().iter().enumerate() {
        let (y, yd) = (input.state.coordinates, input.state.rates);
        let r_dot = (rotation(&(y + yd * STEP)) - rotation(&(y - yd * STEP))) / (2.0 * STEP);
        let skew = rotation(&y).transpose() * r_dot;
        let vee = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
        let omega = body_angular_velocity(&y, &yd);
        for c in 0..3 {
            assert_close(&format!("state {i}, omega[{c}]"), omega[c], vee[c], 1e-8);
        }
    }
}

/// Every case of `cases_file` (reference data for a tree) through `tree_dynamics_json` with
/// `engine`; one line per disagreement.
pub fn tree_mismatches(
    engine: &dyn MultibodyDynamics,
    geometry: &Geometry,
    cases_file: &str,
    geometry_file: &str,
) -> Vec<String> {
    let path = reference_data_dir().join(cases_file);
    let file: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(file["geometry"], geometry_file);
    let cases = file["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 12);
    let vehicle = InertialParameters::of_geometry(geometry);
    let mut out = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        let name = PathBuf::from(format!("{}#case{i}", path.display()));
        let input = read_case_state(&name, &case["state"], geometry);
        let actual = tree_dynamics_json(engine, vehicle, &input);
        compare_outputs(&format!("case {i}"), &actual, &case["expected"], &mut out);
    }
    out
}

/// A case's state as `maglev dynamics` reads it (the state reader's checks included).
pub fn read_case_state(name: &Path, state: &Value, geometry: &Geometry) -> StateFile {
    StateFile::parse_for(name, &state.to_string(), geometry)
        .unwrap_or_else(|e| panic!("{}: {e}", name.display()))
}

/// `geometry` with the number at JSON Pointer `pointer` of its file changed by `change`,
/// checked again (`Geometry::edited`).
#[allow(dead_code)]
pub fn tweaked(geometry: &Geometry, pointer: &str, change: impl Fn(f64) -> f64) -> Geometry {
    geometry
        .edited(|json| {
            let value = json.pointer_mut(pointer).unwrap_or_else(|| panic!("no {pointer}"));
            *value = change(value.as_f64().expect("a number")).into();
        })
        .unwrap()
}

/// The bits of numbers, for comparisons that must be exact.
pub fn bits(values: impl IntoIterator<Item = f64>) -> Vec<u64> {
    values.into_iter().map(f64::to_bits).collect()
}

/// Every point's position and velocity, as bits.
pub fn kinematics_bits(k: &[PointKinematics]) -> Vec<u64> {
    bits(
        k.iter()
            .flat_map(|p| p.position.iter().chain(p.velocity.iter()).copied().collect::<Vec<_>>()),
    )
}

/// Every value and partial of an `EquationPartials`, as bits.
pub fn partials_bits(p: &EquationPartials) -> Vec<u64> {
    let mut v = bits(p.equations.mass_matrix.iter().copied());
    v.extend(bits(p.equations.gyroscopic.iter().copied()));
    v.extend(bits(p.equations.generalized_forces.iter().copied()));
    for m in &p.mass_matrix_by_coordinates {
        v.extend(bits(m.iter().copied()));
    }
    for m in [
        &p.gyroscopic_by_coordinates,
        &p.gyroscopic_by_rates,
        &p.generalized_forces_by_coordinates,
        &p.generalized_forces_by_rates,
        &p.generalized_forces_by_forces,
    ] {
        v.extend(bits(m.iter().copied()));
    }
    v
}

/// Every entry of the point Jacobians, as bits.
pub fn jacobian_bits(j: &[PointJacobian]) -> Vec<u64> {
    bits(j.iter().flat_map(|j| {
        j.position_by_coordinates
            .iter()
            .chain(j.velocity_by_coordinates.iter())
            .chain(j.velocity_by_rates.iter())
            .copied()
            .collect::<Vec<_>>()
    }))
}
