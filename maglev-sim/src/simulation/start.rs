//! Where a run starts: at rest on the lower stops or levitating at the set point, and for a
//! tree the joints' static equilibrium there.

use maglev_dynamics::DVector;
use maglev_geometry::Num;
use maglev_plant::{
    control::ControllerDesign, control::LevitationController, magnet::MagnetInput, track::Contact,
};

use super::error::{SetupError, SimError};
use super::plant::{rail_offset, Dynamics, Plant};
use crate::scenario::Scenario;

/// point with the operating-point current (controllers switched on at t = 0).
pub(super) fn initial_state(
    scenario: &Scenario,
    plant: &mut Plant,
    design: &ControllerDesign,
    controllers: &mut [LevitationController],
) -> Result<Vec<f64>, SetupError> {
    let n = plant.model.heads.len();
    let nc = plant.model.coordinates;
    let theta = plant.theta();
    let mut x = vec![0.0; plant.dimension()];
    let s = &scenario.start;
    x[0] = s.position[0];
    x[1] = s.position[1];
    x[5] = s.yaw;
    x[nc] = s.speed * s.yaw.cos();
    x[nc + 1] = s.speed * s.yaw.sin();
    heads_over_their_rails(scenario, plant)?;
    let mean_z: f64 = plant
        .model
        .heads
        .iter()
        .map(|h| scenario.geometry.points()[h.point].position[2])
        .sum::<f64>()
        / n as f64;
    let rail = scenario.guideway.params().rail_height;
    let gap = if s.levitating {
        scenario.controller.set_point
    } else {
        // Resting on the lower stops: the stops carry what the magnets (coils off) and motors
        // do not, shared equally by the heads.
        let lower = scenario.stops.lower_gap;
        let magnet = plant
            .model
            .magnet
            .evaluate(MagnetInput { current_linkage: 0.0, air_gap: lower, lateral_offset: 0.0 })
            .map_err(|e| SetupError::Start { reason: format!("magnet at the lower stop: {e}") })?;
        let per_head = (plant.held.parameters.mass + plant.model.body_mass) * scenario.gravity
            / n as f64
            - magnet.lift_force
            - plant.model.normal_force.force(lower) * plant.model.motors.len() as f64 / n as f64;
        if per_head <= 0.0 {
            return Err(SetupError::Start {
                reason: format!(
                    "the vehicle cannot rest on its lower stops: with the coils off the magnets \
                     already lift {:.1} N per head",
                    magnet.lift_force
                ),
            });
        }
        lower + per_head / scenario.stops.stiffness
    };
    x[2] = rail - mean_z - gap;
    if s.levitating {
        for i in 0..n {
            x[theta + i] = design.operating_point.current_linkage;
        }
        for c in controllers.iter_mut() {
            c.switch_on(0.0, gap);
        }
    } else {
        plant.held.contacts = vec![Contact::Lower; n];
    }
    if plant.model.spans.is_some() || plant.model.irregularity.is_some() {
        rails_at_rest(scenario, plant, &mut x, gap);
    }
    // A tree with bodies settles into its joints (a geometry without bodies starts where the
    // single-body path starts it, also on a tree engine).
    if scenario.geometry.is_multibody() && matches!(plant.model.dynamics, Dynamics::Tree { .. }) {
        settle_joints(scenario, plant, &mut x, gap)?;
    }
    Ok(x)
}

/// Puts flexible spans at their static deflection under the vehicle at the start, and the
/// vehicle as much lower as the rails over its heads are on the mean (sagging, and where the
/// rails are irregular, lower or higher than their ideal line). On spans each motor pulls its
/// reaction rail (on the support rail's girder) down with its normal force at the start's air
/// gap `gap`, each head its rail with an equal share of the weight the motors do not carry, the
/// spans' modes at q = Q / (M omega^2), at rest. A vehicle whose heads stand at different
/// heights starts with their gaps apart by as much; the controllers' integral settles it.
fn rails_at_rest(scenario: &Scenario, plant: &mut Plant, x: &mut [f64], gap: f64) {
    let n = plant.model.heads.len();
    plant.work.gaps_valid = false;
    plant.update_gaps(x);
    let guideway = &plant.model.guideway;
    let position = |point: usize| plant.work.sampled_kinematics[point].position;
    if let Some(spans) = &plant.model.spans {
        let (rails, first, m) = (&spans.rails, spans.first, spans.count());
        let weight = (plant.held.parameters.mass + plant.model.body_mass) * scenario.gravity;
        let motor_force = plant.model.normal_force.force(gap);
        let per_head = (weight - motor_force * plant.model.motors.len() as f64) / n as f64;
        let mut forces = vec![0.0; m];
        let heads = plant.model.heads.iter().map(|h| (h.rail, h.point, per_head));
        // The motors' normal force pulls their reaction rails, on the same girders, down too.
        let motors = plant.model.motors.iter().map(|m| (m.rail, m.point, motor_force));
        for (rail, point, force) in heads.chain(motors) {
            let s = guideway.locate(rail, &position(point)).arc_length();
            if let Some(at) = rails.locate(rail, s) {
                rails.add_force(&at, force, &mut forces);
            }
        }
        let (q, rest) = x[first..].split_at_mut(m);
        rails.static_coordinates(&forces, q);
        rest[..m].fill(0.0);
    }
    let mean = mean_head_drop(plant, x);
    x[2] -= mean;
    plant.work.gaps_valid = false;
}

/// How far the rails over the heads are below their ideal lines at the state `x`, on the mean
/// over the heads, the vehicle at rest \[m\] (the spans' deflection less the irregularity's
/// height, [`RailOffset::drop`](super::plant::RailOffset)).
pub(super) fn mean_head_drop(plant: &mut Plant, x: &[f64]) -> f64 {
    plant.update_gaps(x);
    let guideway = &plant.model.guideway;
    let position = |point: usize| plant.work.sampled_kinematics[point].position;
    let spans = plant.model.spans.as_ref();
    let span_state = spans.map_or(&[][..], |s| &x[s.first..]);
    let at_rest = maglev_dynamics::Vector3::zeros();
    plant
        .model
        .heads
        .iter()
        .map(|h| {
            let p = position(h.point);
            let location = guideway.locate(h.rail, &p);
            let rails = spans.map(|s| &s.rails);
            let irregularity = plant.model.irregularity.as_ref();
            rail_offset(rails, irregularity, guideway, &location, &p, &at_rest, span_state).drop
        })
        .sum::<f64>()
        / plant.model.heads.len() as f64
}

/// The static equilibrium of a tree at the start: the height of O and the joint coordinates
/// at which the generalised forces of z and of every joint coordinate (gravity, the heads' and
/// motors' forces at the start's currents and contacts, the joints' springs) vanish, by
/// Newton's method with a forward-difference Jacobian from a first guess with the heads' mean
/// air gap at `gap` (that of the rigid vehicle's start). `x` gets the result.
fn settle_joints(
    scenario: &Scenario,
    plant: &mut Plant,
    x: &mut [f64],
    gap: f64,
) -> Result<(), SetupError> {
    let nc = plant.model.coordinates;
    let unknowns = nc - 5;
    // The unknowns are z (x[2]) and the joint coordinates x[6..nc].
    let index = |u: usize| if u == 0 { 2 } else { 5 + u };
    let mut dx = vec![0.0; x.len()];
    // The first guess of z: the heads' mean gap at z = 0, less the one asked for.
    x[2] = 0.0;
    plant.work.gaps_valid = false;
    let heads = plant.model.heads.len() as f64;
    x[2] = plant.gaps(x).iter().map(|g| g.0).sum::<f64>() / heads - gap;
    let failed = |e: SimError| SetupError::Start {
        reason: format!(
            "{}: the start: the bodies of geometry `{}` find no static equilibrium near the \
             heads' mean air gap of {} m: {}",
            scenario.file.display(),
            scenario.geometry.name(),
            Num(gap),
            e.cause
        ),
    };
    let mut residual = |plant: &mut Plant, x: &[f64]| -> Result<DVector<f64>, SimError> {
        plant.work.gaps_valid = false;
        plant.evaluate(0.0, x, &mut dx, None)?;
        // settle_joints is called for trees only: their equations are the workspace's.
        let equations = &plant.work.tree.equations;
        let net = &equations.generalized_forces - &equations.gyroscopic;
        Ok(DVector::from_iterator(
            unknowns,
            std::iter::once(net[2]).chain(net.iter().skip(6).copied()),
        ))
    };
    const ITERATIONS: usize = 50;
    const STEP: f64 = 1e-7;
    for _ in 0..ITERATIONS {
        let r = residual(plant, x).map_err(failed)?;
        let mut jacobian = maglev_dynamics::DMatrix::zeros(unknowns, unknowns);
        for u in 0..unknowns {
            let saved = x[index(u)];
            x[index(u)] = saved + STEP;
            let shifted = residual(plant, x).map_err(failed)?;
            x[index(u)] = saved;
            jacobian.set_column(u, &((shifted - &r) / STEP));
        }
        let Some(update) = jacobian.lu().solve(&r) else {
            return Err(failed(SimError::new(0.0, "the equilibrium's Jacobian is singular")));
        };
        for u in 0..unknowns {
            x[index(u)] -= update[u];
        }
        if update.amax() < 1e-13 {
            plant.work.gaps_valid = false;
            return Ok(());
        }
    }
    Err(failed(SimError::new(
        0.0,
        format!("Newton's method did not converge in {ITERATIONS} steps"),
    )))
}

/// Refuses a start that does not put every support magnet over its rail, within the magnet's
/// guidance range (its pole width) of the rail's centre line: a vehicle that starts beside its
/// rails (a `start.position` of 1e300, say) has no physics to simulate, and every quantity
/// measured from the rail would be out of range from the first row. Before the guideway's start
/// or past its end the rails run on as straights: a start there is simulated and reported as an
/// `off_guideway` violation.
fn heads_over_their_rails(scenario: &Scenario, plant: &Plant) -> Result<(), SetupError> {
    let s = &scenario.start;
    let (cos, sin) = (s.yaw.cos(), s.yaw.sin());
    let guidance = scenario.magnet().pole_width();
    for head in &plant.model.heads {
        let [bx, by, _] = head.vehicle_position;
        let world = maglev_dynamics::Vector3::new(
            s.position[0] + cos * bx - sin * by,
            s.position[1] + sin * bx + cos * by,
            0.0,
        );
        let location = plant.model.guideway.locate(head.rail, &world);
        // The horizontal distance to the rail's centre line (|lateral offset| but where the
        // nearest point is a joint; and infinite, not 0, for a position beyond the floats).
        let distance = location.location.distance;
        if !(distance <= guidance) {
            let place = if distance.is_finite() {
                // Shortest form, not rounded: at the limit, 0.020000000000000018 is not 0.02.
                format!(
                    "{} m beside its rail (the magnet guides within {} m)",
                    Num(distance),
                    Num(guidance)
                )
            } else {
                "farther from its rail than a 64-bit float holds".to_string()
            };
            return Err(SetupError::Start {
                reason: format!(
                    "field `start`: the vehicle does not start over its rails: at `start.position` \
                     [{}, {}] and `start.yaw` {} the magnet `{}` is {place}",
                    Num(s.position[0]),
                    Num(s.position[1]),
                    Num(s.yaw),
                    head.name
                ),
            });
        }
    }
    Ok(())
}
