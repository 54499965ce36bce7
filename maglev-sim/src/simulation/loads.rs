//! What acts on the vehicle at one state: the magnets through their voltage equations
//! (eq. 3), the stops and the motors (eq. 4 and propulsion); and on a flexible guideway what
//! the heads do to the spans.

use maglev_dynamics::{PointKinematics, Vector3};
use maglev_plant::{
    drive::NormalForce, magnet::MagnetInput, magnet::MagnetModel, magnet::PlantMagnetOutput,
    track::Contact, track::FlexibleRails, track::Guideway, track::IrregularRails,
    track::RailLocation, track::Stops,
};

use super::error::SimError;
use super::plant::{beyond_bounds, Head, Motor, Observation, RailOffset, RailSurface};
use crate::scenario::DivergenceLimits;

/// What acts on the body at one state, given the kinematics of the plant's stage points:
/// the magnets (through their voltage equations, paper eq. 3, which give theta'), the stops
/// and the motors (eq. 4 and propulsion). Borrowed from the plant for one evaluation, so that
/// the engine's `stage` can call it between the kinematics and the equations.
pub(super) struct Loads<'a> {
    pub(super) t: f64,
    pub(super) x: &'a [f64],
    /// Index of the first current linkage in `x`.
    pub(super) theta: usize,
    /// Number of coordinates of Y.
    pub(super) coordinates: usize,
    pub(super) magnet: &'a dyn MagnetModel,
    pub(super) heads: &'a [Head],
    pub(super) motors: &'a [Motor],
    pub(super) guideway: &'a Guideway,
    pub(super) stops: &'a Stops,
    pub(super) normal_force: &'a NormalForce,
    pub(super) voltages: &'a [f64],
    pub(super) contacts: &'a [Contact],
    /// Total propulsion force \[N\].
    pub(super) propulsion: f64,
    /// Forces from outside at head and motor points, in their body axes \[N\].
    pub(super) point_forces: &'a [(usize, Vector3<f64>)],
    pub(super) magnet_inputs: &'a mut [MagnetInput],
    pub(super) magnet_outputs: &'a mut [PlantMagnetOutput],
    pub(super) head_rates: &'a mut [(f64, f64)],
    pub(super) clamped_evaluations: &'a mut u64,
    /// theta' per head \[A/s\] (out).
    pub(super) theta_rates: &'a mut [f64],
    /// Beyond these the state being evaluated has diverged.
    pub(super) divergence_limits: &'a DivergenceLimits,
    /// The flexible spans under the rails, if any.
    pub(super) spans: Option<&'a FlexibleRails>,
    /// The rails' vertical irregularity, if any.
    pub(super) irregularity: Option<&'a IrregularRails>,
    /// The spans' modal coordinates, then their rates (empty on rigid rails).
    pub(super) span_state: &'a [f64],
    /// Their rates, q' then q'' (out; empty on rigid rails).
    pub(super) span_rates: &'a mut [f64],
    /// The heads' modal forces \[N\] (a buffer).
    pub(super) modal_forces: &'a mut [f64],
    /// Where each head is on the spans, and the rail's deflection over it \[m\] (a buffer).
    pub(super) head_offsets: &'a mut [RailOffset],
    /// The normal forces of the motors at each head's point, downward on the rail there \[N\]
    /// (a buffer, one per head).
    pub(super) rail_loads: &'a mut [f64],
    /// False for a vehicle of a line, whose spans' rates the line writes from every vehicle's
    /// modal forces.
    pub(super) span_accelerations: bool,
    /// Each head's place on its rail and the rail's offset there, if the plant found them at
    /// this very state already (`Workspace::sampled_rails`).
    pub(super) sampled_rails: Option<&'a [(RailLocation, RailOffset)]>,
}

impl Loads<'_> {
    /// Writes the force slots of heads and motors (every other slot zero), adds the forces
    /// from outside, and writes theta'; on flexible spans also the spans' rates, the heads'
    /// pull on the rails (lift and stop force, downward on the rail) spread over the modes of
    /// the span each head is on.
    pub(super) fn apply(
        &mut self,
        kinematics: &[PointKinematics],
        forces: &mut [Vector3<f64>],
        mut obs: Option<&mut Observation>,
    ) -> Result<(), SimError> {
        // Every slot afresh: a force from outside that was at a point and is gone leaves no
        // trace (36 stores for the conveyor's 12 points).
        forces.fill(Vector3::zeros());
        let n = self.heads.len();
        // Every per-head slice cut to n once, so that the loops index without bounds checks.
        let surface = RailSurface {
            spans: self.spans,
            irregularity: self.irregularity,
            guideway: self.guideway,
            span_state: self.span_state,
        };
        let (inputs, rates) = (&mut self.magnet_inputs[..n], &mut self.head_rates[..n]);
        let thetas = &self.x[self.theta..self.theta + n];
        // Gaps, offsets and their rates at every head, then all magnets in one call.
        for i in 0..n {
            let head = &self.heads[i];
            let k = &kinematics[head.slot];
            let located;
            let (location, offset) = match self.sampled_rails {
                Some(found) => (&found[i].0, Some(found[i].1)),
                None => {
                    located = self.guideway.locate(head.rail, &k.position);
                    (&located, surface.offset(&located, k))
                }
            };
            let (mut gap, mut gap_rate) = (location.air_gap, -k.velocity.z);
            let mut lateral_offset = location.lateral_offset();
            let mut lateral_rate = k.velocity.dot(&location.location.foot.normal);
            if let Some(offset) = offset {
                self.head_offsets[i] = offset;
                gap -= offset.drop;
                gap_rate -= offset.drop_rate;
                lateral_offset -= offset.shift;
                lateral_rate -= offset.shift_rate;
            }
            if !(gap > 0.0) {
                return Err(self.first_failure(kinematics));
            }
            inputs[i] = MagnetInput { current_linkage: thetas[i], air_gap: gap, lateral_offset };
            rates[i] = (gap_rate, lateral_rate);
        }
        if self.magnet.evaluate_for_plant(inputs, self.magnet_outputs).is_err() {
            return Err(self.first_failure(kinematics));
        }
        // The motors before the magnets' forces: a motor at a head loads the span there with
        // its normal force, which the head's pull on the rail then carries.
        self.modal_forces.fill(0.0);
        self.rail_loads.fill(0.0);
        let share =
            if self.motors.is_empty() { 0.0 } else { self.propulsion / self.motors.len() as f64 };
        for motor in self.motors {
            let k = &kinematics[motor.slot];
            let mut gap = self.guideway.air_gap(&k.position);
            // The reaction rail is on the support rail's girder: it sags with it, and the
            // motor's normal force pulls it down as a magnet's lift does.
            let mut on_span = None;
            // A motor at a head's point under its rail (the conveyor's) shares its offset; on
            // rigid, ideal rails there is none to look for.
            let offset = if self.spans.is_none() && self.irregularity.is_none() {
                None
            } else {
                match motor.head {
                    Some(i) => Some(self.head_offsets[i]),
                    None => surface.offset(&self.guideway.locate(motor.rail, &k.position), k),
                }
            };
            if let Some(offset) = offset {
                gap -= offset.drop;
                on_span = offset.at;
            }
            let normal_force = self.normal_force.force(gap);
            if let (Some(spans), Some(at)) = (self.spans, &on_span) {
                match motor.head {
                    // Spread over the modes with its head's pull, in one pass.
                    Some(i) => self.rail_loads[i] += normal_force,
                    None => spans.add_force(at, normal_force, self.modal_forces),
                }
            }
            forces[motor.point] = Vector3::new(share, 0.0, normal_force);
        }
        let (turns, resistance) = (self.magnet.turns(), self.magnet.resistance());
        let outputs = &self.magnet_outputs[..n];
        let (voltages, contacts) = (&self.voltages[..n], &self.contacts[..n]);
        let theta_rates = &mut self.theta_rates[..n];
        for i in 0..n {
            let (head, input, m) = (&self.heads[i], &inputs[i], &outputs[i]);
            let (gap_rate, eps_rate) = rates[i];
            if m.clamped {
                *self.clamped_evaluations += 1;
            }
            if !(m.dflux_dcurrent_linkage > 0.0) {
                return Err(self.first_failure(kinematics));
            }
            // Voltage equation (paper eq. 3) solved for theta'.
            let (mut lift, mut guidance) = (m.lift_force, m.guidance_force);
            let over_gap = self.irregularity.is_some()
                && (self.head_offsets[i].off_iron != 0.0
                    || self.head_offsets[i].off_iron_rate != 0.0);
            if over_gap {
                // A magnet over a joint's gap is the whole magnet with the part f of its poles
                // missing: psi = (1 - f) psi_0, so d psi/dt = (1 - f) (d psi_0/dt) - psi_0 f'.
                let RailOffset { off_iron, off_iron_rate, .. } = self.head_offsets[i];
                let Ok(whole) = self.magnet.evaluate(*input) else {
                    return Err(self.first_failure(kinematics));
                };
                let iron = 1.0 - off_iron;
                let motion = m.dflux_dair_gap * gap_rate + m.dflux_dlateral_offset * eps_rate;
                theta_rates[i] =
                    (voltages[i] - resistance * input.current_linkage / turns - iron * motion
                        + whole.flux_linkage * off_iron_rate)
                        / (iron * m.dflux_dcurrent_linkage);
                lift *= iron;
                guidance *= iron;
            } else {
                theta_rates[i] = (voltages[i]
                    - resistance * input.current_linkage / turns
                    - m.dflux_dair_gap * gap_rate
                    - m.dflux_dlateral_offset * eps_rate)
                    / m.dflux_dcurrent_linkage;
            }
            let stop = self.stops.force(contacts[i], input.air_gap, gap_rate);
            forces[head.point] = Vector3::new(0.0, guidance, lift + stop);
            if let (Some(spans), Some(at)) = (self.spans, &self.head_offsets[i].at) {
                spans.add_force(at, lift + stop + self.rail_loads[i], self.modal_forces);
                // The guidance force pulls the vehicle toward the rail and the rail as much
                // toward the vehicle (along body axis 2, the rail's normal at small yaw).
                spans.add_lateral_force(at, -guidance, self.modal_forces);
            }
            if let Some(o) = obs.as_deref_mut() {
                o.air_gap[i] = input.air_gap;
                o.lateral_offset[i] = input.lateral_offset;
                o.lift_force[i] = lift;
                o.guidance_force[i] = guidance;
                o.stop_force[i] = stop;
                o.rail_deflection[i] =
                    if self.spans.is_some() { self.head_offsets[i].deflection } else { 0.0 };
                o.rail_lateral_deflection[i] = if self.spans.is_some() {
                    self.head_offsets[i].lateral_deflection
                } else {
                    0.0
                };
            }
        }
        // Added to the slots written afresh above.
        for (point, force) in self.point_forces {
            forces[*point] += force;
        }
        if let Some(spans) = self.spans.filter(|_| self.span_accelerations) {
            let m = spans.modal_coordinates();
            let (q, q_rate) = self.span_state.split_at(m);
            let (rates, accelerations) = self.span_rates.split_at_mut(m);
            rates.copy_from_slice(q_rate);
            spans.accelerations(q, q_rate, self.modal_forces, accelerations);
        }
        Ok(())
    }

    /// The rails as this evaluation sees them ([`RailSurface`]).
    fn surface(&self) -> RailSurface<'_> {
        RailSurface {
            spans: self.spans,
            irregularity: self.irregularity,
            guideway: self.guideway,
            span_state: self.span_state,
        }
    }

    /// The error of an evaluation that failed, as a head-by-head evaluation finds it: for
    /// each head in order its air gap, its magnet, its dpsi/dtheta. (The fast path checks all
    /// gaps, then evaluates all magnets, then checks all dpsi/dtheta; when several heads fail
    /// at once this names the same head and cause as the order of the equations would.)
    ///
    /// A state beyond the bounds of [`DivergenceLimits`] (an integration stage of a step that
    /// blows up) has diverged, whatever its heads do.
    #[cold]
    fn first_failure(&self, kinematics: &[PointKinematics]) -> SimError {
        let t = self.t;
        if let Some(e) = beyond_bounds(t, self.x, self.coordinates, self.divergence_limits) {
            return e;
        }
        for (i, head) in self.heads.iter().enumerate() {
            let k = &kinematics[head.slot];
            let location = self.guideway.locate(head.rail, &k.position);
            let (mut gap, mut lateral_offset) = (location.air_gap, location.lateral_offset());
            if let Some(offset) = self.surface().offset(&location, k) {
                gap -= offset.drop;
                lateral_offset -= offset.shift;
            }
            if gap.is_nan() {
                // Only a state (or an engine's kinematics) that is not a number gives one.
                return SimError::diverged(
                    t,
                    format!("the air gap of support magnet `{}` is not a number", head.name),
                    Some(&head.name),
                    gap,
                    f64::MAX,
                );
            }
            if !(gap > 0.0) {
                return SimError::new(
                    t,
                    format!("support magnet `{}` touches the rail (air gap {gap:e} m)", head.name),
                );
            }
            let input = MagnetInput {
                current_linkage: self.x[self.theta + i],
                air_gap: gap,
                lateral_offset,
            };
            let mut output = [PlantMagnetOutput::default()];
            if let Err((_, e)) = self.magnet.evaluate_for_plant(&[input], &mut output) {
                return SimError::new(
                    t,
                    format!("support magnet `{}` left its model's valid range: {e}", head.name),
                );
            }
            if !(output[0].dflux_dcurrent_linkage > 0.0) {
                return SimError::new(
                    t,
                    format!(
                        "support magnet `{}`: dpsi/dtheta = {} is not positive (singular voltage \
                         equation)",
                        head.name, output[0].dflux_dcurrent_linkage
                    ),
                );
            }
        }
        SimError::new(t, "a support magnet failed without a reason")
    }
}
