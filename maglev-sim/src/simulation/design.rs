//! The controllers' design for a scenario: per head, on the whole mass's share or, where the
//! magnets sit on sprung modules, on each module's two-mass plant.

use maglev_geometry::{Num, PointKind};
use maglev_plant::{
    control::design, control::design_with_suspension, control::ControllerDesign,
    control::DesignSpec, control::PlantParameters, control::SampledLoopError, control::Suspension,
    magnet::MagnetModel,
};

use super::error::SetupError;
use crate::scenario::Scenario;

/// because the sampled loop is unstable are refused, naming the field `controller.poles`, the
/// eigenvalues outside the unit circle and the slower poles that would do. [`Simulation::new`](crate::Simulation::new) refuses
/// such a scenario in the same words before it simulates.
pub fn controller_design(scenario: &Scenario) -> Result<ControllerDesign, SetupError> {
    design_for(scenario, scenario.magnet.model().as_ref())
}

/// [`controller_design`] with the scenario's magnet model already built.
///
/// For a multibody geometry whose support magnets each sit on a module of its own, hung from
/// the vehicle by a vertical prismatic joint with a spring (all alike), every head's controller
/// is designed on the two-mass plant of its module and its share of the rest
/// ([`module_suspension`], [`maglev_plant::control::design_with_suspension`]): the requested poles are
/// assigned exactly there, and the carriage's bounce on the springs falls where the gains put
/// it. Any other multibody geometry is designed as a rigid vehicle on each head's share of the
/// whole mass. Either way `maglev design` checks the loop of all heads on the whole vehicle.
pub(crate) fn design_for(
    scenario: &Scenario,
    magnet: &dyn MagnetModel,
) -> Result<ControllerDesign, SetupError> {
    let heads =
        scenario.geometry.points().iter().filter(|p| p.kind == PointKind::SupportMagnet).count();
    let load = scenario.start.load.map_or(0.0, |l| l.mass);
    let plant = PlantParameters {
        mass: (total_mass(&scenario.geometry) + load) / heads as f64,
        gravity: scenario.gravity,
        normal_force_slope: scenario.normal_force.design_slope(),
        normal_force_gap: scenario.normal_force.reference_gap,
    };
    let spec = DesignSpec {
        set_point: scenario.controller.set_point,
        poles: scenario.controller.poles.clone(),
        integral_time: scenario.controller.integral_time,
    };
    // DesignError's message starts with "controller design: ".
    let suspension = module_suspension(&scenario.geometry, load);
    let designed = match &suspension {
        Some(s) => design_with_suspension(magnet, &plant, &spec, s),
        None => design(magnet, &plant, &spec),
    };
    let mut d = designed.map_err(SetupError::Design)?;
    // With a suspension the carriage's bounce is in each head's loop: say so.
    let plant_note = suspension.map_or_else(String::new, |s| {
        format!(
            "; each head's plant is its magnet's {} kg module on its spring-damper ({} N/m, {} N s/m) \
             under {} kg of the carriage, whose bounce is in this loop (more damping steadies it)",
            Num(s.module_mass),
            Num(s.stiffness),
            Num(s.damping),
            Num(s.carried_mass)
        )
    });
    match d.check_sampled_loop(&scenario.controller) {
        Ok(_) => Ok(d),
        Err(source @ SampledLoopError::Unstable { .. }) => Err(SetupError::SampledLoop {
            field: "controller.poles",
            source: Box::new(source),
            note: plant_note,
        }),
        Err(source) => Err(SetupError::SampledLoop {
            field: "controller.sample_frequency",
            source: Box::new(source),
            note: String::new(),
        }),
    }
}

/// The two-mass plant of every head of `geometry` with a load of `load` \[kg\] on the vehicle,
/// if every support magnet sits on a module of its own that hangs from the vehicle by a
/// prismatic joint along the vehicle's z axis with a spring, carries no other body, and all
/// modules are alike (mass, stiffness, damping), and every motor is on one of them (the
/// design puts the motor's normal force on the module): the module's mass, and the vehicle's
/// and the load's shares of the rest.
pub fn module_suspension(geometry: &maglev_geometry::Geometry, load: f64) -> Option<Suspension> {
    let magnets: Vec<usize> = (0..geometry.points().len())
        .filter(|&p| geometry.points()[p].kind == PointKind::SupportMagnet)
        .collect();
    let modules: Vec<usize> = magnets.iter().map(|&p| geometry.point_body(p)).collect();
    let distinct = modules.iter().collect::<std::collections::BTreeSet<_>>().len();
    if magnets.is_empty() || distinct != modules.len() || modules.contains(&0) {
        return None;
    }
    let motors_on_modules = (0..geometry.points().len())
        .filter(|&p| geometry.points()[p].kind == PointKind::Motor)
        .all(|p| modules.contains(&geometry.point_body(p)));
    if !motors_on_modules {
        return None;
    }
    let module = |b: usize| &geometry.bodies()[b - 1];
    let vertical = |axis: [f64; 3]| axis[2].abs() >= 1.0 - 1e-9;
    let carries_another = |b: usize| geometry.bodies().iter().any(|c| c.parent == b);
    let first = module(modules[0]);
    let alike = modules.iter().all(|&b| {
        let m = module(b);
        m.parent == 0
            && m.joint.kind == maglev_geometry::JointKind::Prismatic
            && vertical(m.joint.axis)
            && m.joint.stiffness > 0.0
            && !carries_another(b)
            && (m.mass, m.joint.stiffness, m.joint.damping)
                == (first.mass, first.joint.stiffness, first.joint.damping)
    });
    let heads = magnets.len() as f64;
    let carried = (total_mass(geometry) + load - heads * first.mass) / heads;
    (alike && carried > 0.0).then_some(Suspension {
        module_mass: first.mass,
        carried_mass: carried,
        stiffness: first.joint.stiffness,
        damping: first.joint.damping,
    })
}

/// The mass of a geometry's bodies, the vehicle's and every other's \[kg\] (the vehicle's
/// alone, exactly, for a geometry without bodies).
pub(crate) fn total_mass(geometry: &maglev_geometry::Geometry) -> f64 {
    geometry.bodies().iter().fold(geometry.mass(), |m, b| m + b.mass)
}
