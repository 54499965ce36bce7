//! The exact derivatives from your own code: the sprung conveyor's forward dynamics and its
//! derivatives at a state, and the whole plant's Jacobian A, B, C at the straight ride's
//! levitation point, checked here against central differences.
//!
//!     cargo run --release -p maglev-sim --example jacobian

use maglev_dynamics::{forward_dynamics_derivatives, DynamicsEngine, EquationPartials};
use maglev_dynamics::{InertialParameters, Vector3};
use maglev_sim::{controller_design, levitating_at_rest, Scenario, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");

    // Ydd and dYdd/dY, dYdd/dYd, M^-1 of the sprung conveyor (generated code, exact).
    let geometry = maglev_dynamics::Geometry::read(&root.join("geometry/sprung-conveyor.json"))?;
    let engine = DynamicsEngine::generated(&geometry).expect("built into maglev-dynamics");
    let (n, points) = (engine.coordinate_count(), engine.points().len());
    let mut coordinates = vec![0.0; n];
    coordinates[3] = 0.01; // alpha [rad]
    let rates = vec![0.1; n];
    let forces = vec![Vector3::new(0.0, 0.0, 200.0); points];
    let mut partials = EquationPartials::zeros(n, points);
    let parameters = InertialParameters::of_geometry(&geometry);
    engine.equation_partials(&parameters, (&coordinates, &rates), &forces, 9.81, &mut partials);
    let derivatives = forward_dynamics_derivatives(&partials)?;
    println!(
        "sprung conveyor ({} engine, exact: {}): Ydd[2] = {:.4} m/s^2, dYdd[2]/dalpha = {:.4}",
        engine.name(),
        engine.exact_partials(),
        derivatives.accelerations[2],
        derivatives.by_coordinates[(2, 3)]
    );

    // The straight ride's plant at its operating point.
    let scenario = levitating_at_rest(&Scenario::read(&root.join("scenarios/straight-ride.json"))?);
    let design = controller_design(&scenario)?;
    let mut sim = Simulation::new(&scenario)?;
    let heads = sim.plant().heads().len();
    sim.hold_voltages(&vec![design.operating_point.voltage; heads]);
    let exact = sim.plant_jacobian()?;
    let differences = sim.plant_jacobian_by_differences()?;
    let largest = (&exact.a - &differences.a).amax() / differences.a.amax();
    println!(
        "plant: A {}x{}, B {}x{}, C {}x{}; exact and central differences differ by {largest:.1e} \
         of A's largest entry",
        exact.a.nrows(),
        exact.a.ncols(),
        exact.b.nrows(),
        exact.b.ncols(),
        exact.c.nrows(),
        exact.c.ncols()
    );
    Ok(())
}
