//! The record: which columns a row has ([`schema`]) and how each value is read
//! ([`Simulation::record_row`]).

use maglev_dynamics::Vector3;
use maglev_plant::track::Line;

use super::error::SimError;
use super::plant::Head;
use super::Simulation;
use crate::columns::{Column, Quantity, RecordedCounts, RecordedPoint};
use crate::scenario::Integration;

/// The columns of a run's record and the points they refer to: the heads, then the light
/// barriers, then for a multibody geometry the bodies with a joint coordinate; the columns in
/// the order of [`LAYOUT`](crate::LAYOUT), and what each holds: its quantity and the index of
/// its point within its group ([`RecordedCounts::sources`]).
pub(super) fn schema(
    heads: &[Head],
    barriers: &[usize],
    geometry: &maglev_geometry::Geometry,
    point_positions: &[[f64; 3]],
    flexible_rails: bool,
    lateral_rails: bool,
) -> (Vec<(Quantity, usize)>, Vec<Column>, Vec<RecordedPoint>) {
    let at = |point: usize, name: &str| RecordedPoint {
        name: name.to_string(),
        body_position: point_positions[point],
    };
    let mut points: Vec<RecordedPoint> = heads.iter().map(|h| at(h.point, &h.name)).collect();
    points.extend(barriers.iter().map(|&b| at(b, &geometry.points()[b].name)));
    points.extend(
        geometry
            .bodies()
            .iter()
            .filter(|b| b.joint.kind.has_coordinate())
            .map(|b| RecordedPoint { name: b.name.clone(), body_position: b.joint.position }),
    );
    let counts = RecordedCounts::of(geometry)
        .with_flexible_rails(flexible_rails)
        .with_lateral_rails(lateral_rails);
    (counts.sources(), counts.columns(), points)
}

impl Simulation {
    /// The vehicle's position along the guideway's centre line from the encoder alone: the
    /// homed start position plus the mean distance the light barriers counted, each mapped
    /// from its rail's arc length to the centre line's \[m\]. NaN without light barriers.
    pub fn encoder_position(&self) -> f64 {
        let Some(encoder) = &self.encoder else { return f64::NAN };
        self.encoder_position_from(
            (0..encoder.barriers().len()).map(|k| encoder.estimate(k).position),
        )
    }

    /// [`Simulation::encoder_position`] from each light barrier's position estimate on its
    /// rail, in barrier order \[m\].
    fn encoder_position_from(&self, rail_positions: impl Iterator<Item = f64>) -> f64 {
        let Some(encoder) = &self.encoder else { return f64::NAN };
        let g = &self.plant.model.guideway;
        let n = encoder.barriers().len() as f64;
        let moved: f64 = encoder
            .barriers()
            .iter()
            .zip(rail_positions)
            .map(|(b, s)| g.convert_arc_length(s, Line::Rail(b.rail), Line::Centre))
            .sum::<f64>()
            / n;
        self.encoder_home.0 + moved - self.encoder_home.1
    }

    /// The value of `quantity` (of the `k`-th point of its group, for a per-point quantity) at
    /// the current time and state, once the plant has been observed there: how every
    /// column of [`LAYOUT`](crate::LAYOUT) is read.
    #[inline]
    fn value(&self, quantity: Quantity, k: usize) -> f64 {
        use Quantity::*;
        let (obs, x, nc) = (&self.plant.work.observation, &self.x, self.plant.model.coordinates);
        let encoder = || self.encoder.as_ref().expect("encoder columns only with light barriers");
        match quantity {
            Time => self.time,
            X => x[0],
            Y => x[1],
            Z => x[2],
            Alpha => x[3],
            Beta => x[4],
            Gamma => x[5],
            Speed => obs.speed,
            Acceleration => obs.acceleration,
            AirGap => obs.air_gap[k],
            LateralOffset => obs.lateral_offset[k],
            CurrentLinkage => x[self.plant.theta() + k],
            Voltage => self.plant.held.voltages[k],
            LiftForce => obs.lift_force[k],
            GuidanceForce => obs.guidance_force[k],
            PointX => obs.points[self.plant.model.heads[k].point].x,
            PointY => obs.points[self.plant.model.heads[k].point].y,
            PropulsionForce => obs.propulsion_force,
            MassCentreX => obs.mass_centre.x,
            MassCentreY => obs.mass_centre.y,
            MassCentreRadius => obs.mass_centre.xy().norm(),
            TrackPosition => {
                self.plant.model.guideway.centre_line_arc_length(&Vector3::new(x[0], x[1], x[2]))
            }
            EncoderLevel => f64::from(encoder().readings()[k].level.bit()),
            EncoderArcLength => encoder().estimate(k).position,
            BarrierArcLength => encoder().readings()[k].arc_length,
            EncoderPosition => self.encoder_position(),
            VerticalAcceleration => obs.vertical_acceleration,
            JointCoordinate => x[6 + k],
            JointRate => x[nc + 6 + k],
            RailDeflection => obs.rail_deflection[k],
            RailLateralDeflection => obs.rail_lateral_deflection[k],
        }
    }

    /// The values of every column ([`Simulation::columns`]) at the current time and state,
    /// as a row recorded now would hold them: after a run paused at a sample, that sample's
    /// row (the closed-loop FMU's outputs).
    pub fn current_row(&mut self) -> Result<&[f64], SimError> {
        self.record_row()?;
        Ok(&self.row_buffer)
    }

    /// The row of the current time and state (its columns are [`schema`]'s), into
    /// `row_buffer` (kept between rows).
    pub(super) fn record_row(&mut self) -> Result<(), SimError> {
        self.plant.observe_buffered(self.time, &self.x)?;
        if matches!(self.integration, Integration::Rk4 { .. }) {
            self.workspace.provide_first_stage(&self.plant.work.observe_dx);
        }
        let mut r = std::mem::take(&mut self.row_buffer);
        r.clear();
        r.extend(self.row_sources.iter().map(|&(q, k)| self.value(q, k)));
        // The state is finite (checked after every step), but a quantity derived from a far
        // too large one can overflow (the mass centre's radius of a vehicle 1e300 m away): the
        // run stops rather than write a number that is not one.
        if let Some(i) = r.iter().position(|v| !v.is_finite()) {
            self.row_buffer = r;
            return Err(SimError::new(
                self.time,
                format!(
                    "column {} of the record is beyond the range of 64-bit floats (an input far \
                     out of range?)",
                    i + 1
                ),
            ));
        }
        self.row_buffer = r;
        Ok(())
    }
}
