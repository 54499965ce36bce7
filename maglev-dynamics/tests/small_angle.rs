//! The paper's small-angle option (sin a = a, cos a = 1 for a in {alpha, beta}, section
//! III.A) against the exact model: the difference is of second order in alpha and beta (no
//! first-order error), the option leaves gamma exact, and the small-angle code evaluates no
//! sin or cos of alpha or beta.

use codegen::generate;
use codegen::EmitOptions;
use maglev_cas::programs;
use maglev_cas::Symbol;
use maglev_cas::{Instruction, Program};
use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{
    Equations, Geometry, InertialParameters, Load, Matrix3, PointKinematics, State, Vector3,
    Vector6, VehicleDynamics,
};

/// The test vehicle (full inertia tensor, eight points), exact and with the option.
fn geometries() -> (Geometry, Geometry) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/test-vehicle.json");
    let exact = Geometry::read(&path).unwrap();
    assert!(!exact.options().small_angle);
    let small =
        exact.edited(|json| json["options"] = serde_json::json!({ "small_angle": true })).unwrap();
    assert!(small.options().small_angle);
    (exact, small)
}

/// Loaded vehicle: the mass centre is off O (h != 0) and the tensor is full.
fn parameters(geometry: &Geometry) -> InertialParameters {
    InertialParameters::of_geometry(geometry).with_load(&Load {
        mass: 25.0,
        position: Vector3::new(0.12, -0.07, 0.25),
        inertia: Matrix3::new(1.0, 0.1, -0.05, 0.1, 1.3, 0.02, -0.05, 0.02, 1.6),
    })
}

fn forces(n: usize) -> Vec<Vector3<f64>> {
    (0..n)
        .map(|i| Vector3::new(20.0 - 3.0 * i as f64, 5.0 + i as f64, 150.0 + 10.0 * i as f64))
        .collect()
}

/// A state with (alpha, beta) = eps (a0, b0); the other coordinates and all rates arbitrary.
fn state(eps: f64, direction: (f64, f64)) -> State {
    State {
        coordinates: Vector6::new(0.3, 2.4, -0.05, eps * direction.0, eps * direction.1, 0.8),
        rates: Vector6::new(1.2, -0.4, 0.3, 0.9, -1.1, 0.5),
    }
}

/// Everything an engine computes at a state, flattened per quantity.
struct Outputs {
    mass_matrix: Vec<f64>,
    gyroscopic: Vec<f64>,
    generalized_forces: Vec<f64>,
    positions: Vec<f64>,
    velocities: Vec<f64>,
}

const NAMES: [&str; 5] = ["M", "k", "g", "positions", "velocities"];

impl Outputs {
    fn of(engine: &dyn VehicleDynamics, p: &InertialParameters, s: &State) -> Outputs {
        let n = engine.points().len();
        let mut eq = Equations::default();
        engine.equations(p, s, &forces(n), 9.81, &mut eq);
        let mut kin = vec![PointKinematics::default(); n];
        engine.point_kinematics(s, &mut kin);
        Outputs {
            mass_matrix: eq.mass_matrix.iter().copied().collect(),
            gyroscopic: eq.gyroscopic.iter().copied().collect(),
            generalized_forces: eq.generalized_forces.iter().copied().collect(),
            positions: kin.iter().flat_map(|k| k.position.iter().copied()).collect(),
            velocities: kin.iter().flat_map(|k| k.velocity.iter().copied()).collect(),
        }
    }

    fn parts(&self) -> [&[f64]; 5] {
        [
            &self.mass_matrix,
            &self.gyroscopic,
            &self.generalized_forces,
            &self.positions,
            &self.velocities,
        ]
    }

    /// Largest absolute difference per quantity, and the largest |entry| of `self`.
    fn difference(&self, other: &Outputs) -> [(f64, f64); 5] {
        let (a, b) = (self.parts(), other.parts());
        std::array::from_fn(|q| {
            let d = a[q].iter().zip(b[q]).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            let scale = a[q].iter().map(|x| x.abs()).fold(0.0, f64::max);
            (d, scale)
        })
    }
}

#[test]
fn small_angle_error_is_second_order_in_alpha_and_beta() {
    let (exact_geometry, small_geometry) = geometries();
    let exact = TapeDynamics::new(&exact_geometry).unwrap();
    let small = TapeDynamics::new(&small_geometry).unwrap();
    let reference = ReferenceDynamics::new(&exact_geometry);
    let p = parameters(&exact_geometry);
    let epsilons = [1e-2, 5e-3, 2.5e-3];
    for direction in [(1.3, -0.7), (1.0, 0.0), (0.0, 1.0)] {
        // errors[q][i]: largest difference of quantity q at epsilons[i].
        let mut errors = [[0.0f64; 3]; 5];
        for (i, &eps) in epsilons.iter().enumerate() {
            let s = state(eps, direction);
            let exact_out = Outputs::of(&exact, &p, &s);
            // The exact tape engine is the exact model (to rounding): the hand-written
            // reference agrees with it.
            for (q, (d, scale)) in
                exact_out.difference(&Outputs::of(&reference, &p, &s)).iter().enumerate()
            {
                assert!(
                    *d <= 1e-12 * scale.max(1.0),
                    "exact tape vs reference, {}: {d:e}",
                    NAMES[q]
                );
            }
            for (q, (d, _)) in exact_out.difference(&Outputs::of(&small, &p, &s)).iter().enumerate()
            {
                errors[q][i] = *d;
            }
        }
        for q in 0..5 {
            let e = errors[q];
            let per_eps2: Vec<f64> =
                e.iter().zip(&epsilons).map(|(e, eps)| e / (eps * eps)).collect();
            let ratios = [e[0] / e[1], e[1] / e[2]];
            eprintln!(
                "direction {direction:?}, {:>10}: errors {:.3e} {:.3e} {:.3e}, ratios {:.3} {:.3}, \
                 error/eps^2 {:.4} {:.4} {:.4}",
                NAMES[q], e[0], e[1], e[2], ratios[0], ratios[1], per_eps2[0], per_eps2[1], per_eps2[2]
            );
            // The option does something (a vanishing difference would make the test vacuous).
            assert!(per_eps2[2] > 1e-3, "{}: no difference at all ({e:?})", NAMES[q]);
            // Halving eps divides the error by 4: second order. A first-order term would give
            // ratios near 2, a third-order one near 8.
            for r in ratios {
                assert!((3.6..=4.4).contains(&r), "{}: ratio {r} (errors {e:?})", NAMES[q]);
            }
            // error / eps^2 converges (bounded, nearly constant).
            let (lo, hi) =
                per_eps2.iter().fold((f64::MAX, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
            assert!(hi <= 1.1 * lo, "{}: error/eps^2 {per_eps2:?} not converging", NAMES[q]);
        }
    }
}

#[test]
fn small_angle_is_exact_at_zero_alpha_and_beta_for_any_gamma() {
    let (exact_geometry, small_geometry) = geometries();
    let exact = TapeDynamics::new(&exact_geometry).unwrap();
    let small = TapeDynamics::new(&small_geometry).unwrap();
    let p = parameters(&exact_geometry);
    for gamma in [-2.5, 0.0, 0.8, 3.0] {
        let mut s = state(0.0, (0.0, 0.0));
        s.coordinates[5] = gamma;
        let d = Outputs::of(&exact, &p, &s).difference(&Outputs::of(&small, &p, &s));
        for (q, (d, scale)) in d.iter().enumerate() {
            assert!(*d <= 1e-12 * scale.max(1.0), "gamma {gamma}, {}: {d:e}", NAMES[q]);
        }
    }
}

fn trig_angles(program: &Program) -> Vec<u8> {
    let mut angles: Vec<u8> = program
        .instructions
        .iter()
        .filter_map(|ins| match ins {
            Instruction::Input(Symbol::Sin(q) | Symbol::Cos(q)) => Some(*q),
            _ => None,
        })
        .collect();
    angles.sort();
    angles.dedup();
    angles
}

fn uses(program: &Program, s: Symbol) -> bool {
    program.instructions.contains(&Instruction::Input(s))
}

#[test]
fn small_angle_code_has_no_sin_or_cos_of_alpha_and_beta() {
    let (exact_geometry, small_geometry) = geometries();
    let (_, exact) = programs(&exact_geometry).unwrap();
    let (_, small) = programs(&small_geometry).unwrap();
    for (what, e, s) in [
        ("equations", &exact.equations, &small.equations),
        ("kinematics", &exact.kinematics, &small.kinematics),
    ] {
        assert_eq!(trig_angles(e), [3, 4, 5], "exact {what} uses sin/cos of all three angles");
        assert_eq!(trig_angles(s), [5], "small-angle {what}: sin/cos only of gamma");
        assert_eq!(e.counts().trig, 6, "exact {what}");
        assert_eq!(s.counts().trig, 2, "small-angle {what}");
        // alpha and beta themselves replace their sines.
        assert!(uses(s, Symbol::Coordinate(3)) && uses(s, Symbol::Coordinate(4)), "{what}");
        assert!(!uses(e, Symbol::Coordinate(3)) && !uses(e, Symbol::Coordinate(4)), "{what}");
        eprintln!(
            "{what}: exact {} operations, {} sin/cos; small-angle {} operations, {} sin/cos",
            e.counts().operations(),
            e.counts().trig,
            s.counts().operations(),
            s.counts().trig
        );
    }

    // And the emitted Rust: only gamma's sin_cos.
    let options = EmitOptions { type_name: "Small".into(), ..EmitOptions::default() };
    let code = generate(&small_geometry, &options).unwrap().code;
    assert!(code.contains("pub const SMALL_ANGLE: bool = true;"));
    for name in ["sin_alpha", "cos_alpha", "sin_beta", "cos_beta"] {
        assert!(!code.contains(name), "small-angle code contains {name}");
    }
    // Every sin/cos comes from one `sin_cos_all` call per function, whose only argument is
    // gamma's coordinate.
    let calls = code.matches("sin_cos_all(").count();
    assert_eq!(
        calls, 6,
        "one sin_cos_all in equations, point_kinematics, selected_point_kinematics, stage, \
         equation_partials and point_jacobians"
    );
    assert_eq!(code.matches(".sin()").count() + code.matches(".cos()").count(), 0);
    let compact: String =
        code.chars().filter(|c| !c.is_whitespace()).collect::<String>().replace(",]", "]");
    let gamma_only = "sin_cos_all([state.coordinates[5usize]])";
    assert_eq!(compact.matches(gamma_only).count(), 6, "sin/cos of other angles in {code}");
    let exact_code = generate(&exact_geometry, &options).unwrap().code;
    for name in ["sin_alpha", "cos_alpha", "sin_beta", "cos_beta"] {
        assert!(exact_code.contains(name), "exact code lacks {name}");
    }
}
