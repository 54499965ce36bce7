//! The schema of the recorded time series: what each column holds, of which point, in which
//! unit. The CSV header, the summary and the figures all read it; nothing parses a column's
//! name back into its meaning (except [`Column::parse`], which reads a CSV file's header).

use std::fmt;

/// A recorded quantity. Vehicle-wide quantities have one column; per-point quantities have one
/// column per point ([`Quantity::per_point`]), named `QUANTITY.POINT`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Simulated time \[s\].
    Time,
    /// Inertial x of the body origin O \[m\] (Y\[0\], paper eq. 1).
    X,
    /// Inertial y of O \[m\] (Y\[1\]).
    Y,
    /// Inertial z of O \[m\] (Y\[2\], up).
    Z,
    /// Roll angle alpha about the inertial x axis \[rad\] (Y\[3\]).
    Alpha,
    /// Pitch angle beta \[rad\] (Y\[4\]).
    Beta,
    /// Yaw angle gamma \[rad\] (Y\[5\]).
    Gamma,
    /// Forward speed of O along body axis 1 \[m/s\].
    Speed,
    /// Forward acceleration of O along body axis 1 \[m/s^2\].
    Acceleration,
    /// Air gap delta of a support magnet: rail underside minus working-point height \[m\].
    AirGap,
    /// Lateral offset eps of a support magnet from its rail's centre, positive to the vehicle's
    /// left \[m\].
    LateralOffset,
    /// Current linkage theta = N i of a magnet's coil \[A\].
    CurrentLinkage,
    /// Coil voltage u held from this sample to the next (eq. 3) \[V\].
    Voltage,
    /// Levitation force F of a support magnet, > 0 toward the rail \[N\].
    LiftForce,
    /// Guidance force f_y of a support magnet along body axis 2 \[N\].
    GuidanceForce,
    /// Inertial x of a support magnet's working point \[m\].
    PointX,
    /// Inertial y of a support magnet's working point \[m\].
    PointY,
    /// Total propulsion force of the linear drive along body axis 1 \[N\].
    PropulsionForce,
    /// Inertial x of the mass centre (vehicle and load) \[m\].
    MassCentreX,
    /// Inertial y of the mass centre \[m\].
    MassCentreY,
    /// Distance of the mass centre from the bend's centre, the inertial z axis \[m\].
    MassCentreRadius,
    /// Arc length of O's projection along the guideway's centre line \[m\].
    TrackPosition,
    /// Level of a light barrier: 1 between two flux-concentrating pieces, else 0 \[-\].
    EncoderLevel,
    /// A light barrier's position estimate along its rail from the counted edges \[m\].
    EncoderArcLength,
    /// A light barrier's true position along its rail \[m\].
    BarrierArcLength,
    /// The vehicle's position along the centre line from the encoder alone \[m\].
    EncoderPosition,
    /// Inertial vertical acceleration of O, z'' (up), of a multibody geometry's vehicle body
    /// (the carriage) \[m/s^2\].
    VerticalAcceleration,
    /// Coordinate of a body's joint, per body with one: \[m\] for a prismatic joint, \[rad\]
    /// for a revolute one (whose columns the unit here does not describe).
    JointCoordinate,
    /// Rate of a body's joint coordinate: \[m/s\] (prismatic) or \[rad/s\] (revolute).
    JointRate,
}

impl Quantity {
    /// Every quantity, in the order of the CSV columns.
    pub const ALL: [Quantity; 29] = [
        Quantity::Time,
        Quantity::X,
        Quantity::Y,
        Quantity::Z,
        Quantity::Alpha,
        Quantity::Beta,
        Quantity::Gamma,
        Quantity::Speed,
        Quantity::Acceleration,
        Quantity::AirGap,
        Quantity::LateralOffset,
        Quantity::CurrentLinkage,
        Quantity::Voltage,
        Quantity::LiftForce,
        Quantity::GuidanceForce,
        Quantity::PointX,
        Quantity::PointY,
        Quantity::PropulsionForce,
        Quantity::MassCentreX,
        Quantity::MassCentreY,
        Quantity::MassCentreRadius,
        Quantity::TrackPosition,
        Quantity::EncoderLevel,
        Quantity::EncoderArcLength,
        Quantity::BarrierArcLength,
        Quantity::EncoderPosition,
        Quantity::VerticalAcceleration,
        Quantity::JointCoordinate,
        Quantity::JointRate,
    ];

    /// The name in the CSV header (before the `.POINT` of a per-point quantity).
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Time => "time",
            Quantity::X => "x",
            Quantity::Y => "y",
            Quantity::Z => "z",
            Quantity::Alpha => "alpha",
            Quantity::Beta => "beta",
            Quantity::Gamma => "gamma",
            Quantity::Speed => "speed",
            Quantity::Acceleration => "acceleration",
            Quantity::AirGap => "air_gap",
            Quantity::LateralOffset => "lateral_offset",
            Quantity::CurrentLinkage => "current_linkage",
            Quantity::Voltage => "voltage",
            Quantity::LiftForce => "lift_force",
            Quantity::GuidanceForce => "guidance_force",
            Quantity::PointX => "point_x",
            Quantity::PointY => "point_y",
            Quantity::PropulsionForce => "propulsion_force",
            Quantity::MassCentreX => "cm_x",
            Quantity::MassCentreY => "cm_y",
            Quantity::MassCentreRadius => "cm_radius",
            Quantity::TrackPosition => "track_position",
            Quantity::EncoderLevel => "encoder",
            Quantity::EncoderArcLength => "encoder_arc_length",
            Quantity::BarrierArcLength => "barrier_arc_length",
            Quantity::EncoderPosition => "encoder_position",
            Quantity::VerticalAcceleration => "vertical_acceleration",
            Quantity::JointCoordinate => "joint",
            Quantity::JointRate => "joint_rate",
        }
    }

    /// What it is, in words, for axis labels and tables (`air gap`, `current linkage`).
    pub fn label(self) -> &'static str {
        match self {
            Quantity::Time => "time",
            Quantity::X => "x",
            Quantity::Y => "y",
            Quantity::Z => "z",
            Quantity::Alpha => "alpha",
            Quantity::Beta => "beta",
            Quantity::Gamma => "gamma",
            Quantity::Speed => "speed",
            Quantity::Acceleration => "acceleration",
            Quantity::AirGap => "air gap",
            Quantity::LateralOffset => "lateral offset",
            Quantity::CurrentLinkage => "current linkage",
            Quantity::Voltage => "voltage",
            Quantity::LiftForce => "lift force",
            Quantity::GuidanceForce => "guidance force",
            Quantity::PointX => "working point x",
            Quantity::PointY => "working point y",
            Quantity::PropulsionForce => "propulsion force",
            Quantity::MassCentreX => "mass centre x",
            Quantity::MassCentreY => "mass centre y",
            Quantity::MassCentreRadius => "mass centre radius",
            Quantity::TrackPosition => "track position",
            Quantity::EncoderLevel => "light barrier level",
            Quantity::EncoderArcLength => "encoder arc length",
            Quantity::BarrierArcLength => "barrier arc length",
            Quantity::EncoderPosition => "encoder position",
            Quantity::VerticalAcceleration => "vertical acceleration",
            Quantity::JointCoordinate => "joint coordinate",
            Quantity::JointRate => "joint rate",
        }
    }

    /// The SI unit (`-` for a pure number).
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Time => "s",
            Quantity::Alpha | Quantity::Beta | Quantity::Gamma => "rad",
            Quantity::Speed => "m/s",
            Quantity::Acceleration | Quantity::VerticalAcceleration => "m/s^2",
            Quantity::JointRate => "m/s",
            Quantity::CurrentLinkage => "A",
            Quantity::Voltage => "V",
            Quantity::LiftForce | Quantity::GuidanceForce | Quantity::PropulsionForce => "N",
            Quantity::EncoderLevel => "-",
            _ => "m",
        }
    }

    /// True if the quantity has one column per point (support magnet or light barrier).
    pub fn per_point(self) -> bool {
        matches!(
            self,
            Quantity::AirGap
                | Quantity::LateralOffset
                | Quantity::CurrentLinkage
                | Quantity::Voltage
                | Quantity::LiftForce
                | Quantity::GuidanceForce
                | Quantity::PointX
                | Quantity::PointY
                | Quantity::EncoderLevel
                | Quantity::EncoderArcLength
                | Quantity::BarrierArcLength
                | Quantity::JointCoordinate
                | Quantity::JointRate
        )
    }

    /// The quantity called `name` in a CSV header.
    pub fn from_name(name: &str) -> Option<Quantity> {
        Quantity::ALL.into_iter().find(|q| q.name() == name)
    }
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A point of the vehicle that per-point columns refer to (for the joint columns of a multibody
/// geometry, a body with a joint coordinate: its name, and its joint's position in the parent's
/// frame).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedPoint {
    /// Its name in the geometry file.
    pub name: String,
    /// Its body-frame position \[m\] (body axis 1 forward, 2 to the left, 3 up); NaN when not
    /// known (a time series read back from a CSV file).
    pub body_position: [f64; 3],
}

/// One column of a time series: a quantity, and for a per-point quantity the index of its
/// point among the series' [`RecordedPoint`]s. A column that is neither (a CSV file of
/// someone else's) keeps its header text.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// A vehicle-wide quantity.
    Vehicle(Quantity),
    /// A per-point quantity of point `point`.
    Point {
        /// What the column holds.
        quantity: Quantity,
        /// Index into the series' points.
        point: usize,
    },
    /// A column this schema does not know, by its header text.
    Other(String),
}

impl Column {
    /// The quantity, if the schema knows the column.
    pub fn quantity(&self) -> Option<Quantity> {
        match self {
            Column::Vehicle(q) | Column::Point { quantity: q, .. } => Some(*q),
            Column::Other(_) => None,
        }
    }

    /// The header text: `QUANTITY` or `QUANTITY.POINT`.
    pub fn name(&self, points: &[RecordedPoint]) -> String {
        match self {
            Column::Vehicle(q) => q.name().to_string(),
            Column::Point { quantity, point } => {
                format!("{}.{}", quantity.name(), points[*point].name)
            }
            Column::Other(text) => text.clone(),
        }
    }

    /// Reads a CSV header cell, adding a point named there to `points` when it is new (with an
    /// unknown body position).
    pub fn parse(header: &str, points: &mut Vec<RecordedPoint>) -> Column {
        let (quantity, point) = match header.split_once('.') {
            Some((q, p)) => (Quantity::from_name(q), Some(p)),
            None => (Quantity::from_name(header), None),
        };
        match (quantity, point) {
            (Some(q), None) if !q.per_point() => Column::Vehicle(q),
            (Some(q), Some(name)) if q.per_point() => {
                let point = points.iter().position(|p| p.name == name).unwrap_or_else(|| {
                    points.push(RecordedPoint {
                        name: name.to_string(),
                        body_position: [f64::NAN; 3],
                    });
                    points.len() - 1
                });
                Column::Point { quantity: q, point }
            }
            _ => Column::Other(header.to_string()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_quantity_reads_back_from_its_name() {
        for q in Quantity::ALL {
            assert_eq!(Quantity::from_name(q.name()), Some(q));
        }
        let mut points = Vec::new();
        let gap = Column::parse("air_gap.magnet_front_left", &mut points);
        assert_eq!(gap, Column::Point { quantity: Quantity::AirGap, point: 0 });
        assert_eq!(gap.name(&points), "air_gap.magnet_front_left");
        assert_eq!(
            Column::parse("lift_force.magnet_front_left", &mut points).quantity(),
            Some(Quantity::LiftForce)
        );
        assert_eq!(points.len(), 1, "the same point is not added twice");
        assert_eq!(Column::parse("time", &mut points), Column::Vehicle(Quantity::Time));
        // A vehicle quantity with a point, or a per-point one without, is not the schema's.
        assert_eq!(Column::parse("time.x", &mut points), Column::Other("time.x".into()));
        assert_eq!(Column::parse("air_gap", &mut points), Column::Other("air_gap".into()));
    }
}
