//! Which engine a run uses, and whether an engine given by the caller fits the scenario's
//! geometry: one choice and one check for rigid and tree vehicles alike
//! ([`DynamicsEngine`]).

use maglev_dynamics::{
    DynamicsEngine, EngineKind, InertialParameters, MultibodyDynamics, TreeSolver, TreeState,
    Vector3, GENERATED_GEOMETRIES, MAX_DERIVED_COORDINATES,
};
use maglev_geometry::Num;

use super::error::SetupError;
use crate::scenario::{Engine, Scenario};

/// The most coordinates of a tree that a run takes, on any engine: those the CAS derives
/// (255, the vehicle's six and 249 joints), which the tape and generated engines need. The
/// recursive engine has no such limit, but a chain's mass matrix is dense and its
/// factorisation costs n^3/3 operations an evaluation: 3.6e8 for a chain of the geometry
/// file's 1 024 bodies (0.4 s an evaluation when it ran, hours a simulated second), 5.5e6 at
/// this limit.
pub const MAX_SIMULATED_COORDINATES: usize = MAX_DERIVED_COORDINATES;

/// The dynamics engine a scenario asks for (its `engine` field), and its kind. By default the
/// code generated at build time where it was generated from exactly this geometry, else the
/// geometry's programs compiled to machine code now, else (a geometry too large to compile
/// quickly, or a build without the compiler) the tape engine; or the one the field names.
/// Rigid and tree geometries alike ([`DynamicsEngine`]).
pub fn engine_for(scenario: &Scenario) -> Result<(DynamicsEngine, EngineKind), SetupError> {
    let g = &scenario.geometry;
    if g.coordinate_count() > MAX_SIMULATED_COORDINATES {
        return Err(SetupError::TooManyCoordinates {
            file: scenario.file.clone(),
            geometry: g.name().to_string(),
            coordinates: g.coordinate_count(),
            limit: MAX_SIMULATED_COORDINATES,
        });
    }
    let tape = || DynamicsEngine::tape(g).map_err(SetupError::Derivation);
    let compiled = || {
        DynamicsEngine::compiled(g).map_err(|e| match e {
            maglev_dynamics::CompileError::Derivation(e) => SetupError::Derivation(e),
            maglev_dynamics::CompileError::Compiler(reason) => {
                SetupError::Compiler { file: scenario.file.clone(), reason }
            }
        })
    };
    Ok(match scenario.engine {
        Some(Engine::Generated) => match DynamicsEngine::generated(g) {
            Some(e) => (e, EngineKind::Generated),
            None => {
                return Err(SetupError::NotGenerated {
                    file: scenario.file.clone(),
                    available: GENERATED_GEOMETRIES.to_vec(),
                })
            }
        },
        None => match DynamicsEngine::generated(g) {
            Some(e) => (e, EngineKind::Generated),
            None if compiles_quickly(g) => match compiled() {
                Ok(e) => (e, EngineKind::Compiled),
                Err(SetupError::Compiler { .. }) => (tape()?, EngineKind::Tape),
                Err(e) => return Err(e),
            },
            None => (tape()?, EngineKind::Tape),
        },
        Some(Engine::Tape) => (tape()?, EngineKind::Tape),
        Some(Engine::Compiled) => (compiled()?, EngineKind::Compiled),
        Some(Engine::Reference) => (DynamicsEngine::reference(g), EngineKind::Reference),
    })
}

/// The most points of a geometry whose programs a run compiles by default: compilation time
/// grows with the program (BENCHMARKS.md, "Run-time compiled code"), and for a geometry of
/// thousands of points the tape engine starts at once and runs a short simulation sooner.
pub const MOST_COMPILED_POINTS: usize = 1024;

/// The most coordinates of a geometry whose programs a run compiles by default, for the same
/// reason: a 16-link chain (22 coordinates) compiles in a quarter of a second, and the
/// programs grow faster than the coordinates.
pub const MOST_COMPILED_COORDINATES: usize = 64;

/// Whether the default engine compiles `geometry`'s programs rather than interpreting them.
fn compiles_quickly(geometry: &maglev_dynamics::Geometry) -> bool {
    maglev_dynamics::COMPILER_AVAILABLE
        && geometry.points().len() <= MOST_COMPILED_POINTS
        && geometry.coordinate_count() <= MOST_COMPILED_COORDINATES
}

/// Why a run of `scenario` ran on `kind`, in words for the terminal and `summary.json`: a
/// fallback to the tape engine is never silent.
pub fn engine_reason(scenario: &Scenario, kind: EngineKind) -> String {
    let geometry = scenario.geometry.name();
    match (kind, scenario.engine) {
        (EngineKind::Generated, _) => {
            format!("code generated for the geometry `{geometry}` is built into this program")
        }
        (EngineKind::Tape, Some(Engine::Tape))
        | (EngineKind::Compiled, Some(Engine::Compiled))
        | (EngineKind::Reference, Some(Engine::Reference)) => {
            "the scenario's `engine` asks for it".to_string()
        }
        (EngineKind::Compiled, _) => format!(
            "no code was generated into this program for the geometry `{geometry}` (it has code \
             for {}); its equations were derived and compiled to machine code when the run \
             started",
            GENERATED_GEOMETRIES.map(|g| format!("`{g}`")).join(" and ")
        ),
        (EngineKind::Tape, _) if !maglev_dynamics::COMPILER_AVAILABLE => format!(
            "no code was generated into this program for the geometry `{geometry}`, and it was \
             built without the compiler (the `jit` feature); the tape engine derives the same \
             equations at run time and interprets them, more slowly"
        ),
        (EngineKind::Tape, _) if !compiles_quickly(&scenario.geometry) => format!(
            "no code was generated into this program for the geometry `{geometry}`, and with \
             {} points and {} coordinates (a run compiles at most {MOST_COMPILED_POINTS} points \
             and {MOST_COMPILED_COORDINATES} coordinates by default, for the compile time) it \
             is interpreted: the tape engine derives the same equations at run time, more \
             slowly; `\"engine\": \"compiled\"` compiles it anyway",
            scenario.geometry.points().len(),
            scenario.geometry.coordinate_count()
        ),
        (EngineKind::Tape, _) => format!(
            "no code was generated into this program for the geometry `{geometry}`, and its \
             equations could not be compiled to machine code (`\"engine\": \"compiled\"` says \
             why); the tape engine interprets them, more slowly"
        ),
        (EngineKind::Reference, _) => "the hand-written engine".to_string(),
        (EngineKind::Custom, _) => "an engine the caller supplied".to_string(),
    }
}

/// Checks that an engine was built for a scenario's geometry: the same points (names, kinds
/// and positions, in the same order, so that forces and kinematics are indexed alike), and for
/// a tree engine each point on the same body, the same number of coordinates and a mass
/// matrix that couples only the coordinates the geometry's tree couples. Mass and inertia are
/// run-time inputs (taken from the scenario's geometry) and are not compared. A geometry
/// without bodies may run on a tree engine of 6 coordinates; a geometry with bodies needs a
/// tree engine. The error names the scenario's geometry file, the engine and the first
/// difference.
pub fn check_engine(scenario: &Scenario, engine: &DynamicsEngine) -> Result<(), SetupError> {
    let mismatch = |reason: String| SetupError::EngineMismatch { reason };
    match engine {
        DynamicsEngine::Rigid(e) => {
            if scenario.geometry.is_multibody() {
                return Err(mismatch(format!(
                    "the dynamics engine `{}` is a single rigid body, but the geometry `{}` of {} \
                     has bodies besides the vehicle; use a tree engine \
                     (`DynamicsEngine::Tree`)",
                    e.name(),
                    scenario.geometry.name(),
                    scenario.geometry_file.display()
                )));
            }
            check_points(scenario, e.name(), e.points()).map_err(mismatch)
        }
        DynamicsEngine::Tree(e) => check_tree_engine(scenario, e.as_ref()).map_err(mismatch),
    }
}

/// [`check_engine`] of a tree engine.
fn check_tree_engine(scenario: &Scenario, engine: &dyn MultibodyDynamics) -> Result<(), String> {
    check_points(scenario, engine.name(), engine.points())?;
    let g = &scenario.geometry;
    let what = format!(
        "the dynamics engine `{}` does not fit the geometry `{}` of {}",
        engine.name(),
        g.name(),
        scenario.geometry_file.display()
    );
    if engine.coordinate_count() != g.coordinate_count() {
        return Err(format!(
            "{what}: the geometry has {} coordinates, the engine {}",
            g.coordinate_count(),
            engine.coordinate_count()
        ));
    }
    let bodies = engine.point_bodies();
    for (i, p) in g.points().iter().enumerate() {
        if bodies.get(i).copied() != Some(g.point_body(i)) {
            return Err(format!(
                "{what}: point `{}` is on body {} in the geometry but on body {:?} in the engine",
                p.name,
                g.point_body(i),
                bodies.get(i)
            ));
        }
    }
    // The plant's solver reads only the entries of M between a coordinate and its ancestors
    // in the geometry's tree: an engine of another tree would have others.
    let n = g.coordinate_count();
    let solver = TreeSolver::of_geometry(g);
    let mut state = TreeState::zeros(n);
    for i in 0..n {
        state.coordinates[i] = 0.05 * (1.0 + i as f64).sin();
        state.rates[i] = 0.1 * (2.0 + i as f64).cos();
    }
    let parameters = InertialParameters::of_geometry(g);
    let forces = vec![Vector3::zeros(); g.points().len()];
    let m = engine.evaluate(&parameters, &state, &forces, scenario.gravity).mass_matrix;
    let largest = m.amax();
    for k in 0..n {
        for i in 0..k {
            if !solver.is_ancestor(i, k) && !(m[(i, k)].abs() <= 1e-12 * largest) {
                return Err(format!(
                    "{what}: its mass matrix couples coordinates {i} and {k} ({}), which the \
                     geometry's tree does not (neither is an ancestor of the other)",
                    Num(m[(i, k)])
                ));
            }
        }
    }
    Ok(())
}

/// The points of an engine called `name` against the scenario geometry's (see
/// [`check_engine`]).
fn check_points(
    scenario: &Scenario,
    name: &str,
    actual: &[maglev_dynamics::Point],
) -> Result<(), String> {
    let expected = scenario.geometry.points();
    let what = || {
        format!(
            "the dynamics engine `{}` does not fit the geometry `{}` of {}",
            name,
            scenario.geometry.name(),
            scenario.geometry_file.display()
        )
    };
    for (i, (e, a)) in expected.iter().zip(actual).enumerate() {
        if e.name != a.name {
            return Err(format!(
                "{}: point {i} is `{}` in the geometry but `{}` in the engine",
                what(),
                e.name,
                a.name
            ));
        }
        if e.kind != a.kind {
            return Err(format!(
                "{}: point `{}` is a {:?} in the geometry but a {:?} in the engine",
                what(),
                e.name,
                e.kind,
                a.kind
            ));
        }
        if e.position != a.position {
            return Err(format!(
                "{}: point `{}` is at {:?} in the geometry but at {:?} in the engine",
                what(),
                e.name,
                e.position,
                a.position
            ));
        }
    }
    if expected.len() != actual.len() {
        let extra = |longer: &[maglev_dynamics::Point]| {
            longer[expected.len().min(actual.len())..]
                .iter()
                .map(|p| format!("`{}`", p.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        return Err(if expected.len() > actual.len() {
            format!(
                "{}: the geometry has {} points, the engine {}; the engine lacks {}",
                what(),
                expected.len(),
                actual.len(),
                extra(expected)
            )
        } else {
            format!(
                "{}: the geometry has {} points, the engine {}; the geometry lacks {}",
                what(),
                expected.len(),
                actual.len(),
                extra(actual)
            )
        });
    }
    Ok(())
}
