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
    /// Downward deflection of the rail under a support magnet's working point, on a flexible
    /// guideway (modal superposition of the span the head is over, 0 between spans) \[m\].
    RailDeflection,
    /// Sideways deflection of the rail under a support magnet's working point, toward the
    /// vehicle's left, on spans that bend sideways \[m\].
    RailLateralDeflection,
}

impl Quantity {
    /// Every quantity, in the order of the CSV columns.
    pub const ALL: [Quantity; 31] = [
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
        Quantity::RailDeflection,
        Quantity::RailLateralDeflection,
    ];

    /// The name in the CSV header (before the `.POINT` of a per-point quantity).
    pub fn name(self) -> &'static str {
        self.info().0
    }

    /// What it is, in words, for axis labels and tables (`air gap`, `current linkage`).
    pub fn label(self) -> &'static str {
        self.info().1
    }

    /// The SI unit (`-` for a pure number).
    pub fn unit(self) -> &'static str {
        self.info().2
    }

    /// Name, label and unit: the one place a quantity is described.
    fn info(self) -> (&'static str, &'static str, &'static str) {
        use Quantity::*;
        match self {
            Time => ("time", "time", "s"),
            X => ("x", "x", "m"),
            Y => ("y", "y", "m"),
            Z => ("z", "z", "m"),
            Alpha => ("alpha", "alpha", "rad"),
            Beta => ("beta", "beta", "rad"),
            Gamma => ("gamma", "gamma", "rad"),
            Speed => ("speed", "speed", "m/s"),
            Acceleration => ("acceleration", "acceleration", "m/s^2"),
            AirGap => ("air_gap", "air gap", "m"),
            LateralOffset => ("lateral_offset", "lateral offset", "m"),
            CurrentLinkage => ("current_linkage", "current linkage", "A"),
            Voltage => ("voltage", "voltage", "V"),
            LiftForce => ("lift_force", "lift force", "N"),
            GuidanceForce => ("guidance_force", "guidance force", "N"),
            PointX => ("point_x", "working point x", "m"),
            PointY => ("point_y", "working point y", "m"),
            PropulsionForce => ("propulsion_force", "propulsion force", "N"),
            MassCentreX => ("cm_x", "mass centre x", "m"),
            MassCentreY => ("cm_y", "mass centre y", "m"),
            MassCentreRadius => ("cm_radius", "mass centre radius", "m"),
            TrackPosition => ("track_position", "track position", "m"),
            EncoderLevel => ("encoder", "light barrier level", "-"),
            EncoderArcLength => ("encoder_arc_length", "encoder arc length", "m"),
            BarrierArcLength => ("barrier_arc_length", "barrier arc length", "m"),
            EncoderPosition => ("encoder_position", "encoder position", "m"),
            VerticalAcceleration => ("vertical_acceleration", "vertical acceleration", "m/s^2"),
            JointCoordinate => ("joint", "joint coordinate", "m"),
            JointRate => ("joint_rate", "joint rate", "m/s"),
            RailDeflection => ("rail_deflection", "rail deflection", "m"),
            RailLateralDeflection => ("rail_lateral_deflection", "rail lateral deflection", "m"),
        }
    }

    /// True if the quantity has one column per point (support magnet, light barrier or body
    /// with a joint coordinate).
    pub fn per_point(self) -> bool {
        LAYOUT.iter().any(|(of, quantities)| of.per_point() && quantities.contains(&self))
    }

    /// The quantity called `name` in a CSV header.
    pub fn from_name(name: &str) -> Option<Quantity> {
        Quantity::ALL.into_iter().find(|q| q.name() == name)
    }
}

/// Whose columns a group of [`LAYOUT`] holds: one column per quantity of the vehicle, or one
/// per quantity and point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnsOf {
    /// The vehicle: once.
    Vehicle,
    /// Every support magnet, in geometry order.
    Heads,
    /// Every light barrier, in geometry order.
    Barriers,
    /// The encoder: once, if the geometry has light barriers.
    Encoder,
    /// A tree of bodies: once, if the geometry has bodies.
    Tree,
    /// Every body with a joint coordinate, in geometry order.
    Joints,
    /// Every support magnet again, if the guideway is flexible.
    HeadsOnSpans,
    /// Every support magnet again, if the guideway's spans bend sideways.
    HeadsOnLateralSpans,
}

impl ColumnsOf {
    /// True for a group with one column per point.
    pub fn per_point(self) -> bool {
        matches!(
            self,
            ColumnsOf::Heads
                | ColumnsOf::Barriers
                | ColumnsOf::Joints
                | ColumnsOf::HeadsOnSpans
                | ColumnsOf::HeadsOnLateralSpans
        )
    }
}

/// How many of each a run records columns for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RecordedCounts {
    /// Support magnets.
    pub heads: usize,
    /// Light barriers.
    pub barriers: usize,
    /// Bodies with a joint coordinate.
    pub joints: usize,
    /// True if the geometry has bodies besides the vehicle (the tree's columns are recorded
    /// even if every joint is fixed).
    pub multibody: bool,
    /// True if the guideway's rails are flexible (the rail deflection under every head is
    /// recorded).
    pub flexible_rails: bool,
    /// True if the spans bend sideways too (the rail's sideways deflection under every head is
    /// recorded).
    pub lateral_rails: bool,
}

impl RecordedCounts {
    /// The counts of `geometry` on a rigid guideway.
    pub fn of(geometry: &maglev_geometry::Geometry) -> RecordedCounts {
        use maglev_geometry::PointKind;
        let count = |kind| geometry.points().iter().filter(|p| p.kind == kind).count();
        RecordedCounts {
            heads: count(PointKind::SupportMagnet),
            barriers: count(PointKind::LightBarrier),
            joints: geometry.coordinate_count() - 6,
            multibody: geometry.is_multibody(),
            flexible_rails: false,
            lateral_rails: false,
        }
    }

    /// The same counts on a guideway whose rails are flexible if `flexible_rails`.
    pub fn with_flexible_rails(self, flexible_rails: bool) -> RecordedCounts {
        RecordedCounts { flexible_rails, ..self }
    }

    /// The same counts on a guideway whose spans bend sideways if `lateral_rails`.
    pub fn with_lateral_rails(self, lateral_rails: bool) -> RecordedCounts {
        RecordedCounts { lateral_rails, ..self }
    }

    /// How many times a group of `of` is recorded.
    pub fn of_group(&self, of: ColumnsOf) -> usize {
        match of {
            ColumnsOf::Vehicle => 1,
            ColumnsOf::Heads => self.heads,
            ColumnsOf::Barriers => self.barriers,
            ColumnsOf::Encoder => usize::from(self.barriers > 0),
            ColumnsOf::Tree => usize::from(self.multibody),
            ColumnsOf::Joints => self.joints,
            ColumnsOf::HeadsOnSpans => usize::from(self.flexible_rails) * self.heads,
            ColumnsOf::HeadsOnLateralSpans => usize::from(self.lateral_rails) * self.heads,
        }
    }

    /// The index among the recorded points of the first point of a group of `of`: the heads
    /// (also those of the rail deflection), then the light barriers, then the bodies with a
    /// joint coordinate.
    pub fn first_point(&self, of: ColumnsOf) -> usize {
        match of {
            ColumnsOf::Barriers => self.heads,
            ColumnsOf::Joints => self.heads + self.barriers,
            _ => 0,
        }
    }

    /// The number of columns a run records ([`LAYOUT`]).
    pub fn width(&self) -> usize {
        LAYOUT.iter().map(|(of, quantities)| self.of_group(*of) * quantities.len()).sum()
    }

    /// What every column of a run holds, in order ([`LAYOUT`]): its quantity and the index of
    /// its point within its group (0 for a quantity of the vehicle). A group of per-point
    /// quantities has its quantities for the first point, then for the next, and so on.
    pub fn sources(&self) -> Vec<(Quantity, usize)> {
        let mut sources = Vec::with_capacity(self.width());
        for &(of, quantities) in LAYOUT {
            for k in 0..self.of_group(of) {
                sources.extend(quantities.iter().map(|&q| (q, k)));
            }
        }
        sources
    }

    /// The columns a run records, in order ([`RecordedCounts::sources`]).
    pub fn columns(&self) -> Vec<Column> {
        let point = |q: Quantity| LAYOUT.iter().find(|(_, qs)| qs.contains(&q)).map(|g| g.0);
        self.sources()
            .into_iter()
            .map(|(quantity, k)| match point(quantity) {
                Some(of) if of.per_point() => {
                    Column::Point { quantity, point: self.first_point(of) + k }
                }
                _ => Column::Vehicle(quantity),
            })
            .collect()
    }
}

/// The layout of a row, the one place the order of the columns is written: the recorded
/// columns ([`RecordedCounts::columns`]), their number ([`RecordedCounts::width`]), the
/// values of a row (`Simulation`'s recording reads each quantity in this order) and the
/// documentation's table of docs/formats.md (tested) all follow it. Adding a column is adding
/// its [`Quantity`] here, with its name and unit, and saying how its value is read.
pub const LAYOUT: &[(ColumnsOf, &[Quantity])] = {
    use Quantity::*;
    &[
        (ColumnsOf::Vehicle, &[Time, X, Y, Z, Alpha, Beta, Gamma, Speed, Acceleration]),
        (ColumnsOf::Heads, &[AirGap, LateralOffset, CurrentLinkage, Voltage, LiftForce]),
        (ColumnsOf::Heads, &[GuidanceForce, PointX, PointY]),
        (
            ColumnsOf::Vehicle,
            &[PropulsionForce, MassCentreX, MassCentreY, MassCentreRadius, TrackPosition],
        ),
        (ColumnsOf::Barriers, &[EncoderLevel]),
        (ColumnsOf::Barriers, &[EncoderArcLength, BarrierArcLength]),
        (ColumnsOf::Encoder, &[EncoderPosition]),
        (ColumnsOf::Tree, &[VerticalAcceleration]),
        (ColumnsOf::Joints, &[JointCoordinate]),
        (ColumnsOf::Joints, &[JointRate]),
        (ColumnsOf::HeadsOnSpans, &[RailDeflection]),
        (ColumnsOf::HeadsOnLateralSpans, &[RailLateralDeflection]),
    ]
};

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

    /// `Quantity::ALL` lists every quantity once, in the layout's order.
    #[test]
    fn the_layout_holds_every_quantity_once_in_the_order_of_all() {
        let laid_out: Vec<Quantity> =
            LAYOUT.iter().flat_map(|(_, quantities)| quantities.iter().copied()).collect();
        assert_eq!(laid_out, Quantity::ALL);
    }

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
