//! Scenario files: everything a run needs, validated like geometry files (errors name the
//! file, the field and the reason). The format is documented at [`Scenario`].

use std::path::{Path, PathBuf};

use maglev_dynamics::{Geometry, Load, LoadFormat};
use maglev_geometry::{Document, Field, InputError, Num};

use maglev_plant::control::ControllerSettings;
use maglev_plant::track::Stops;
use maglev_plant::{drive::NormalForce, drive::SpeedController};
use maglev_plant::{
    magnet::default_table, magnet::CircuitParameters, magnet::CsvTableHeader,
    magnet::Electromagnet, magnet::MagnetErrors, magnet::MagnetModel, magnet::MagnetTable,
    magnet::OutOfRangePolicy, magnet::TableGrid, magnet::TableInfo,
};
use maglev_plant::{track::Guideway, track::GuidewayFormat};

/// Which dynamics engine runs the rigid body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Engine {
    /// Code generated at build time (only for the geometries it was generated from).
    Generated,
    /// The generator's program, interpreted (any geometry).
    Tape,
    /// The generator's program, compiled to machine code when the run starts (any geometry).
    Compiled,
    /// The hand-written implementation.
    Reference,
}

/// A magnet model chosen in the scenario.
#[derive(Debug, Clone)]
pub enum MagnetChoice {
    /// Hybrid magnet from a look-up table.
    Hybrid(MagnetTable),
    /// Analytic electromagnet (eqs. 5, 6).
    Electromagnet(Electromagnet),
}

impl MagnetChoice {
    /// The model, ready to evaluate.
    pub fn model(&self) -> Box<dyn MagnetModel> {
        match self {
            MagnetChoice::Hybrid(t) => Box::new(t.model()),
            MagnetChoice::Electromagnet(e) => Box::new(*e),
        }
    }

    /// The magnets' pole width a, the reach of their guidance \[m\].
    pub fn pole_width(&self) -> f64 {
        match self {
            MagnetChoice::Hybrid(t) => t.info().pole_width,
            MagnetChoice::Electromagnet(e) => e.pole_width,
        }
    }

    /// Short name for summaries.
    pub fn name(&self) -> &'static str {
        match self {
            MagnetChoice::Hybrid(_) => "hybrid (look-up table)",
            MagnetChoice::Electromagnet(_) => "electromagnet (eqs. 5, 6)",
        }
    }
}

/// What happens at an event.
#[derive(Debug, Clone, PartialEq)]
pub enum EventKind {
    /// Levitation controllers on (set-point filter starts at the measured gap).
    LevitationOn,
    /// Levitation controllers off (zero voltage).
    LevitationOff,
    /// A load is put on the vehicle.
    LoadOn(Load),
    /// The load is taken off.
    LoadOff,
    /// Constant propulsion force m a until the speed reaches `until_speed` (a > 0 speeds up,
    /// a < 0 brakes).
    Propel {
        /// Signed acceleration \[m/s^2\].
        acceleration: f64,
        /// Speed at which the force stops \[m/s\].
        until_speed: f64,
    },
    /// The speed controller takes over (its integrator starts at zero).
    SpeedControl(SpeedController),
    /// Propulsion off.
    PropulsionOff,
    /// New air-gap set point for every controller \[m\].
    SetPoint(f64),
}

impl EventKind {
    /// The event's name in a scenario file (`levitation_on`, `load_on`, `accelerate`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            EventKind::LevitationOn => "levitation_on",
            EventKind::LevitationOff => "levitation_off",
            EventKind::LoadOn(_) => "load_on",
            EventKind::LoadOff => "load_off",
            EventKind::Propel { acceleration, .. } if *acceleration >= 0.0 => "accelerate",
            EventKind::Propel { .. } => "decelerate",
            EventKind::SpeedControl(_) => "speed_control",
            EventKind::PropulsionOff => "propulsion_off",
            EventKind::SetPoint(_) => "set_point",
        }
    }
}

/// The most controller samples a run may take (`duration` times the sample rate): at 5 kHz,
/// about 55 hours of simulated time.
pub const MAX_SAMPLES: f64 = 1e9;

/// The most rows a scenario may ask for (`duration` times `output_rate`): `maglev run` streams
/// them to `timeseries.csv` (about 1 kB a row for the conveyor, so about 50 GB; at 1 kHz about
/// 14 hours). A run that keeps its rows in memory ([`run`](crate::run)) takes at most
/// [`MAX_ROWS_IN_MEMORY`](crate::MAX_ROWS_IN_MEMORY).
pub const MAX_ROWS: usize = 50_000_000;

/// The most numbers a run that keeps its rows in memory ([`run`](crate::run)) records (rows
/// times columns, 1.2 GB): a geometry of thousands of heads keeps fewer rows. A run that
/// streams its rows (`maglev run`) keeps none, and its figures keep a bounded number.
pub const MAX_VALUES: f64 = 1.5e8;

/// The output rates nearest to `asked` below and above it that divide `sample_rate` and have at
/// most three decimals where one does (for 5 kHz and 300 Hz: "250 Hz or 312.5 Hz", not
/// 294.11764705882354 Hz), as a message names them.
fn dividing_rates(sample_rate: f64, asked: f64) -> String {
    // Rates sample_rate / k for whole k: those around `asked`, preferring short ones.
    let k_near = (sample_rate / asked).clamp(1.0, 1e12);
    let is_whole = |r: f64| (r * 1e3 - (r * 1e3).round()).abs() < 1e-6 * r.max(1.0);
    let candidates = |range: &mut dyn Iterator<Item = f64>| -> Option<f64> {
        let mut first = None;
        for k in range.take(10_000) {
            let rate = sample_rate / k;
            if is_whole(rate) {
                return Some(rate);
            }
            first.get_or_insert(rate);
        }
        first
    };
    let below = candidates(&mut (k_near.ceil() as u64..).map(|k| k as f64));
    let above = candidates(&mut (1..=k_near.floor().max(1.0) as u64).rev().map(|k| k as f64));
    match (below, above) {
        (Some(b), Some(a)) if a != b => format!("{} Hz or {} Hz", Num(b), Num(a)),
        (Some(r), _) | (None, Some(r)) => format!("{} Hz", Num(r)),
        (None, None) => format!("{} Hz", Num(sample_rate)),
    }
}

/// The number of columns a run of `geometry` records ([`LAYOUT`](crate::LAYOUT),
/// docs/formats.md): nine of the vehicle, eight per support magnet, five more, for light
/// barriers three each and one, for a tree one and two per joint coordinate, on a rigid
/// guideway (a flexible one adds one per support magnet: [`Scenario::recorded_columns`]).
pub fn recorded_columns(geometry: &Geometry) -> usize {
    crate::columns::RecordedCounts::of(geometry).width()
}

/// Why a support magnet of a multibody geometry could tilt beyond its magnet's range, if one
/// could: a head on a body hung (anywhere up its chain) on a revolute joint about an axis that
/// is not vertical turns with that joint, and the magnet model (air gap and lateral offset of
/// the working point) holds only while the pole face stays nearly parallel to the rail. Its
/// tilt range is the angle at which the gap across the pole face changes by the set point
/// (set point / pole width): one edge would touch the rail. The joint's static turn under the
/// head's share of the weight (whole vehicle and `load` \[kg\], over the heads, at its lever
/// arm about the joint's axis, over the joint's stiffness; without stiffness nothing holds
/// it) must stay within that range. The message names the body's field in the geometry file.
pub(crate) fn head_tilt_problem(
    geometry: &Geometry,
    pole_width: f64,
    set_point: f64,
    gravity: f64,
    load: f64,
) -> Option<String> {
    use maglev_geometry::{JointKind, PointKind};
    let heads: Vec<usize> = (0..geometry.points().len())
        .filter(|&i| geometry.points()[i].kind == PointKind::SupportMagnet)
        .collect();
    let mass = geometry.bodies().iter().fold(geometry.mass(), |m, b| m + b.mass) + load;
    let lift = mass * gravity / heads.len().max(1) as f64;
    let range = set_point / pole_width;
    // Body origins in the vehicle frame at zero joint coordinates (all frames parallel there).
    let mut origins: Vec<[f64; 3]> = vec![[0.0; 3]];
    for b in geometry.bodies() {
        let parent = origins[b.parent];
        origins.push(std::array::from_fn(|k| parent[k] + b.joint.position[k]));
    }
    for &h in &heads {
        let point = &geometry.points()[h];
        let mut body = geometry.point_body(h);
        let at: [f64; 3] = std::array::from_fn(|k| origins[body][k] + point.position[k]);
        while body != 0 {
            let b = &geometry.bodies()[body - 1];
            let a = b.joint.axis;
            let horizontal = (a[0] * a[0] + a[1] * a[1]).sqrt();
            if b.joint.kind == JointKind::Revolute && horizontal > 1e-9 {
                // The moment of the lift (along z) at the head about the joint's axis.
                let r: [f64; 3] = std::array::from_fn(|k| at[k] - origins[body][k]);
                let moment = lift * (a[0] * r[1] - a[1] * r[0]);
                let tilt = if b.joint.stiffness > 0.0 {
                    moment.abs() / b.joint.stiffness
                } else {
                    f64::INFINITY
                };
                if !(tilt <= range) {
                    let why = if b.joint.stiffness > 0.0 {
                        format!(
                            "turns by {} rad under the head's share of the weight ({} N at a lever \
                             arm of {} m, over a stiffness of {} N m/rad)",
                            Num(tilt),
                            Num(lift),
                            Num(moment.abs() / lift),
                            Num(b.joint.stiffness)
                        )
                    } else {
                        "has no stiffness, so nothing holds its angle".to_string()
                    };
                    return Some(format!(
                        "`bodies[{}].joint`: support magnet `{}` sits on body `{}`, whose \
                         revolute joint about the axis [{}, {}, {}] (not vertical) {why}: more \
                         than the magnet's tilt range of {} rad (the set point {} m over the pole \
                         width {} m, where one edge of the pole face would touch the rail); \
                         stiffen the joint or put the magnet on a body that cannot tilt",
                        body - 1,
                        point.name,
                        b.name,
                        Num(a[0]),
                        Num(a[1]),
                        Num(a[2]),
                        Num(range),
                        Num(set_point),
                        Num(pole_width)
                    ));
                }
            }
            body = b.parent;
        }
    }
    None
}

/// The most RK4 steps per controller sample.
pub const MAX_STEPS_PER_SAMPLE: usize = 1000;

/// A timeline event.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Time \[s\].
    pub time: f64,
    /// What happens.
    pub kind: EventKind,
}

/// Initial state.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    /// Horizontal position (x, y) of O \[m\].
    pub position: [f64; 2],
    /// Yaw gamma \[rad\].
    pub yaw: f64,
    /// Forward speed \[m/s\].
    pub speed: f64,
    /// True: levitating at the set point with the equilibrium current; false: at rest on the
    /// lower stops with the coils off.
    pub levitating: bool,
    /// Load on board at the start.
    pub load: Option<Load>,
}

/// A validated scenario: everything a run needs, read from a scenario file
/// ([`Scenario::read`]) or a JSON value ([`Scenario::from_value`]) whose errors name the file,
/// the line and column, the field and the reason. A `Scenario` that exists has passed every
/// check: its fields are read through methods, and a changed scenario is made by
/// [`Scenario::edited`] (the JSON edited and checked again) or [`Scenario::with_geometry`]. The file as written is [`ScenarioFormat`]; docs/formats.md documents every field,
/// event and default, and docs/schemas/scenario.schema.json is its JSON Schema.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The scenario file.
    pub(crate) file: PathBuf,
    /// Free text.
    pub(crate) description: String,
    /// Path of the geometry file.
    pub(crate) geometry_file: PathBuf,
    /// The vehicle geometry.
    pub(crate) geometry: Geometry,
    /// Requested engine (`None`: generated if available, else tape).
    pub(crate) engine: Option<Engine>,
    /// Magnet model (the design's).
    pub(crate) magnet: MagnetChoice,
    /// How the plant's magnets differ from that model (`magnet.force_scale`,
    /// `flux_linkage_scale`, `resistance_scale`): model errors the design does not know.
    pub(crate) magnet_errors: MagnetErrors,
    /// Levitation controller settings (also the design's set point and poles).
    pub(crate) controller: ControllerSettings,
    /// Motor normal force.
    pub(crate) normal_force: NormalForce,
    /// Mechanical stops.
    pub(crate) stops: Stops,
    /// Guideway.
    pub(crate) guideway: Guideway,
    /// The flexible spans under its rails (`guideway.spans`), if any: rigid rails without.
    pub(crate) spans: Option<maglev_plant::track::FlexibleRails>,
    /// The rails' irregularity, vertical and lateral (`guideway.irregularity`), if any: ideal rails without.
    pub(crate) irregularity: Option<maglev_plant::track::IrregularRails>,
    /// Flux-concentrating pieces of the reaction rails, read by the light barriers.
    pub(crate) encoder: maglev_plant::track::ReactionRailParams,
    /// Initial state.
    pub(crate) start: Start,
    /// g0 \[m/s^2\].
    pub(crate) gravity: f64,
    /// Events in time order.
    pub(crate) timeline: Vec<Event>,
    /// End time \[s\].
    pub(crate) duration: f64,
    /// Rows per second in the CSV \[Hz\].
    pub(crate) output_rate: f64,
    /// How long a coil's voltage may stay at the amplifier's limit while levitating before the
    /// run counts it as a violation (`monitor.amplifier_limit_time`, default 0.1 s) \[s\].
    pub(crate) amplifier_limit_time: f64,
    /// Beyond these bounds the state has diverged and the run stops (`monitor.max_speed`,
    /// `monitor.max_angular_rate`, `monitor.max_tilt`).
    pub(crate) divergence: DivergenceLimits,
    /// Seed of the sensor noise.
    pub(crate) seed: u64,
    /// How the continuous state is integrated between samples and events.
    pub(crate) integration: Integration,
    /// Which figures `maglev run` draws.
    pub(crate) figures: Figures,
    /// The scenario as written (its JSON), for [`Scenario::edited`].
    pub(crate) source: serde_json::Value,
    /// True if the geometry was given ([`Scenario::with_geometry`]), not read from the file
    /// the scenario names.
    pub(crate) geometry_given: bool,
}

/// The bounds beyond which a run's state has diverged (scenario fields `monitor.max_speed`,
/// `monitor.max_angular_rate`, `monitor.max_tilt`). After every integration step the
/// simulation checks, in this order: every component of the state (Y, Yd, the coils' current
/// linkages, the speed controller's integral) is finite; the speed of O, |(x', y', z')|, is
/// at most [`DivergenceLimits::speed`]; the rate of the angles, |(alpha', beta', gamma')|, at
/// most [`DivergenceLimits::angular_rate`]; roll and pitch, |alpha| and |beta|, at most
/// [`DivergenceLimits::tilt`]. Every evaluation of the plant also checks that the rates it
/// computed are finite. The first check that fails stops the run (`SimError::violation` is a
/// [`ViolationKind::Diverged`](crate::ViolationKind::Diverged)), so no row with a value that is not a number is recorded.
///
/// The defaults are far beyond anything the vehicle does (the paper's ride reaches 1 m/s, its
/// angles stay below 1e-3 rad) and far below where the numbers overflow, so that a numerical
/// blow-up (an integration step too long for stiff stops, say) is caught while its values are
/// still meaningful. No bound on the position: the vehicle gets far only by moving, which is
/// physical (`off_guideway`, `lateral_offset`), and a numerical blow-up shows in the rates
/// first; its height is held by the checks that already stop a run (an air gap that is not
/// positive, a magnet beyond its model's range) and by the stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits {
    /// Largest speed of O in the inertial frame \[m/s\] (default 100).
    pub speed: f64,
    /// Largest norm of the angles' rates (alpha', beta', gamma') \[rad/s\] (default 100).
    pub angular_rate: f64,
    /// Largest roll |alpha| and pitch |beta| \[rad\] (default 0.5: the Cardan angles are
    /// singular at |beta| = pi/2, where M(Y) loses rank, and a head 0.5 m from O touches its
    /// rail at about 0.01 rad).
    pub tilt: f64,
}

impl Default for DivergenceLimits {
    fn default() -> DivergenceLimits {
        DivergenceLimits { speed: 100.0, angular_rate: 100.0, tilt: 0.5 }
    }
}

/// The figure set of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Figures {
    /// No figures.
    None,
    /// Time series of the straight ride (paper Figs. 10-15).
    StraightRide,
    /// Paths through the bend (Figs. 16, 17), yaw and lateral offsets, and the time series.
    CurveRide,
}

/// The integration method of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integration {
    /// Classical RK4 with `steps_per_sample` equal steps per controller sample (default 1).
    Rk4 {
        /// Steps per controller sample.
        steps_per_sample: usize,
    },
    /// Adaptive Dormand-Prince 5(4) with error control (slower; for accuracy checks).
    DormandPrince(crate::integrator::Tolerance),
}

/// A scenario file as written ([`Scenario`] lists the fields); [`Scenario::from_document`]
/// checks its values and reads the files it names.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ScenarioFormat {
    /// Free text.
    pub description: Option<String>,
    /// Path of the geometry file, relative to the scenario file (required, but in a line of
    /// vehicles it may be every vehicle's own instead).
    pub geometry: Option<String>,
    /// Dynamics engine (default: generated if built for the geometry, else tape).
    pub engine: Option<Engine>,
    /// Magnet model (default: the hybrid magnet of the default table).
    pub magnet: Option<MagnetFormat>,
    /// Levitation controller settings, all optional.
    pub controller: Option<ControllerSettings>,
    /// Motor normal force.
    pub normal_force: Option<NormalForce>,
    /// Mechanical stops.
    pub stops: Option<Stops>,
    /// Guideway.
    pub guideway: Option<GuidewayFormat>,
    /// Flux-concentrating pieces of the reaction rails \[m\].
    pub encoder: Option<maglev_plant::track::ReactionRailParams>,
    /// Initial state (default: at rest on the lower stops at the origin).
    pub start: Option<StartFormat>,
    /// g0 \[m/s^2\] (default 9.81).
    pub gravity: Option<f64>,
    /// Events in time order.
    #[serde(default)]
    pub timeline: Vec<EventFormat>,
    /// End time \[s\].
    pub duration: f64,
    /// Rows per second in the CSV \[Hz\] (default 1000); must divide the controller's rate.
    pub output_rate: Option<f64>,
    /// Seed of the sensor noise (default 1).
    pub seed: Option<u64>,
    /// Integration method (default RK4, one step per controller sample).
    pub integrator: Option<IntegratorFormat>,
    /// Which figures `maglev run` draws (default `straight_ride`).
    pub figures: Option<Figures>,
    /// Limits of the run's monitor.
    pub monitor: Option<MonitorFormat>,
    /// A line of vehicles on this guideway ([`LineScenario`](crate::LineScenario)): each one's
    /// name and the fields it has of its own; the others are the file's.
    pub vehicles: Option<Vec<crate::line::VehicleFormat>>,
}

/// `magnet` of a scenario file, chosen by `model`.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
// Read once per file; boxing the circuit would only complicate its schema.
#[allow(clippy::large_enum_variant)]
pub enum MagnetFormat {
    /// A hybrid magnet from a table: a table file (JSON or CSV), or one computed from the
    /// magnetic circuit and grid given here, or the default table.
    Hybrid {
        /// Table file, relative to the scenario file.
        table: Option<String>,
        /// Magnetic-circuit parameters to compute the table from.
        circuit: Option<CircuitParameters>,
        /// Grid of the computed table.
        grid: Option<TableGrid>,
        /// Coil turns of a CSV table (overrides its `# turns` line).
        turns: Option<f64>,
        /// Coil resistance of a CSV table \[Ohm\].
        resistance: Option<f64>,
        /// Pole width of a CSV table \[m\].
        pole_width: Option<f64>,
        /// Out-of-range policy of a CSV table.
        out_of_range: Option<OutOfRangePolicy>,
        /// Model error: factor on the forces the plant's magnets make (default 1).
        force_scale: Option<f64>,
        /// Model error: factor on their flux linkage (default 1).
        flux_linkage_scale: Option<f64>,
        /// Model error: factor on their coil resistance (default 1).
        resistance_scale: Option<f64>,
    },
    /// The analytic electromagnet (eqs. 5, 6); every field defaults to the default design's.
    Electromagnet {
        /// Pole width a \[m\].
        pole_width: Option<f64>,
        /// Pole length l \[m\].
        length: Option<f64>,
        /// Turns N.
        turns: Option<f64>,
        /// Coil resistance R \[Ohm\].
        resistance: Option<f64>,
        /// Model error: factor on the forces the plant's magnets make (default 1).
        force_scale: Option<f64>,
        /// Model error: factor on their flux linkage (default 1).
        flux_linkage_scale: Option<f64>,
        /// Model error: factor on their coil resistance (default 1).
        resistance_scale: Option<f64>,
    },
}

/// `start` of a scenario file.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct StartFormat {
    /// Horizontal position (x, y) of O \[m\].
    pub position: [f64; 2],
    /// Yaw gamma \[rad\] (default 0).
    pub yaw: Option<f64>,
    /// Forward speed \[m/s\] (default 0).
    pub speed: Option<f64>,
    /// Levitating at the set point (true) or at rest on the lower stops (false, the default).
    pub levitating: Option<bool>,
    /// Load on board at the start.
    pub load: Option<LoadFormat>,
}

/// One event of a scenario's `timeline`, named by `event`.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(tag = "event", rename_all = "snake_case", deny_unknown_fields)]
pub enum EventFormat {
    /// Levitation controllers on.
    LevitationOn {
        /// \[s\]
        time: f64,
    },
    /// Levitation controllers off.
    LevitationOff {
        /// \[s\]
        time: f64,
    },
    /// A load is put on the vehicle.
    LoadOn {
        /// \[s\]
        time: f64,
        /// \[kg\]
        mass: f64,
        /// Mass centre in body axes \[m\].
        position: [f64; 3],
        /// Inertia about the load's mass centre \[kg m^2\] (default: a point mass).
        inertia: Option<[[f64; 3]; 3]>,
    },
    /// The load is taken off.
    LoadOff {
        /// \[s\]
        time: f64,
    },
    /// Constant propulsion force m a until the speed reaches `until_speed`.
    Accelerate {
        /// \[s\]
        time: f64,
        /// \[m/s^2\], > 0.
        acceleration: f64,
        /// \[m/s\]
        until_speed: f64,
    },
    /// Constant braking force m a until the speed falls to `until_speed`.
    Decelerate {
        /// \[s\]
        time: f64,
        /// \[m/s^2\], > 0.
        acceleration: f64,
        /// \[m/s\] (default 0).
        until_speed: Option<f64>,
    },
    /// The PI speed controller takes over.
    SpeedControl {
        /// \[s\]
        time: f64,
        /// Set speed \[m/s\].
        speed: f64,
        /// \[N s/m\] (default 400).
        gain: Option<f64>,
        /// \[s\] (default 0.5).
        integral_time: Option<f64>,
        /// \[N\] (default 200).
        force_limit: Option<f64>,
    },
    /// Propulsion off.
    PropulsionOff {
        /// \[s\]
        time: f64,
    },
    /// New air-gap set point for every controller.
    SetPoint {
        /// \[s\]
        time: f64,
        /// \[m\], between the stops.
        air_gap: f64,
    },
}

impl EventFormat {
    fn time(&self) -> f64 {
        match *self {
            EventFormat::LevitationOn { time }
            | EventFormat::LevitationOff { time }
            | EventFormat::LoadOn { time, .. }
            | EventFormat::LoadOff { time }
            | EventFormat::Accelerate { time, .. }
            | EventFormat::Decelerate { time, .. }
            | EventFormat::SpeedControl { time, .. }
            | EventFormat::PropulsionOff { time }
            | EventFormat::SetPoint { time, .. } => time,
        }
    }

    /// The event with its values checked; `at` is where it is in its file.
    fn check(&self, at: &Field<'_>) -> Result<Event, InputError> {
        let time = at.child("time").non_negative(self.time())?;
        let kind = match self {
            EventFormat::LevitationOn { .. } => EventKind::LevitationOn,
            EventFormat::LevitationOff { .. } => EventKind::LevitationOff,
            EventFormat::LoadOn { mass, position, inertia, .. } => {
                let load = LoadFormat { mass: *mass, position: *position, inertia: *inertia };
                EventKind::LoadOn(load.check(at)?)
            }
            EventFormat::LoadOff { .. } => EventKind::LoadOff,
            EventFormat::Accelerate { acceleration, until_speed, .. } => EventKind::Propel {
                acceleration: at.child("acceleration").positive(*acceleration)?,
                until_speed: at.child("until_speed").non_negative(*until_speed)?,
            },
            EventFormat::Decelerate { acceleration, until_speed, .. } => EventKind::Propel {
                acceleration: -at.child("acceleration").positive(*acceleration)?,
                until_speed: until_speed.unwrap_or(0.0),
            },
            EventFormat::SpeedControl { speed, gain, integral_time, force_limit, .. } => {
                EventKind::SpeedControl(SpeedController {
                    speed: *speed,
                    gain: at.positive_opt("gain", *gain)?.unwrap_or(400.0),
                    integral_time: at.positive_opt("integral_time", *integral_time)?.unwrap_or(0.5),
                    force_limit: at.positive_opt("force_limit", *force_limit)?.unwrap_or(200.0),
                })
            }
            EventFormat::PropulsionOff { .. } => EventKind::PropulsionOff,
            EventFormat::SetPoint { air_gap, .. } => {
                EventKind::SetPoint(at.child("air_gap").positive(*air_gap)?)
            }
        };
        Ok(Event { time, kind })
    }
}

/// `integrator` of a scenario file.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct IntegratorFormat {
    /// The method (default `rk4`).
    pub method: Option<IntegratorMethod>,
    /// RK4 steps per controller sample, 1 to [`MAX_STEPS_PER_SAMPLE`] (default 1).
    pub steps_per_sample: Option<u64>,
    /// Relative tolerance of `dormand_prince` (default 1e-10).
    pub relative_tolerance: Option<f64>,
    /// Absolute tolerance of `dormand_prince` (default 1e-13).
    pub absolute_tolerance: Option<f64>,
}

/// The integration methods a scenario can name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum IntegratorMethod {
    /// Classical RK4 with a fixed number of steps per controller sample.
    Rk4,
    /// Adaptive Dormand-Prince 5(4).
    DormandPrince,
}

impl IntegratorFormat {
    fn check(&self, at: &Field<'_>) -> Result<Integration, InputError> {
        let method = self.method.unwrap_or(IntegratorMethod::Rk4);
        let misplaced = match method {
            IntegratorMethod::Rk4 => [
                ("relative_tolerance", self.relative_tolerance.is_some()),
                ("absolute_tolerance", self.absolute_tolerance.is_some()),
            ],
            IntegratorMethod::DormandPrince => {
                [("steps_per_sample", self.steps_per_sample.is_some()), ("", false)]
            }
        };
        if let Some((key, _)) = misplaced.iter().find(|(_, given)| *given) {
            return Err(at.child(key).error(format!(
                "not a setting of the {} integrator",
                if method == IntegratorMethod::Rk4 { "rk4" } else { "dormand_prince" }
            )));
        }
        Ok(match method {
            IntegratorMethod::Rk4 => {
                let steps = self.steps_per_sample.unwrap_or(1);
                if !(1..=MAX_STEPS_PER_SAMPLE as u64).contains(&steps) {
                    return Err(at.child("steps_per_sample").error(format!(
                        "must be from 1 to {MAX_STEPS_PER_SAMPLE}, found {steps}"
                    )));
                }
                Integration::Rk4 { steps_per_sample: steps as usize }
            }
            IntegratorMethod::DormandPrince => {
                Integration::DormandPrince(crate::integrator::Tolerance {
                    relative: at
                        .positive_opt("relative_tolerance", self.relative_tolerance)?
                        .unwrap_or(1e-10),
                    absolute: at
                        .positive_opt("absolute_tolerance", self.absolute_tolerance)?
                        .unwrap_or(1e-13),
                    ..Default::default()
                })
            }
        })
    }
}

/// `monitor` of a scenario file.
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct MonitorFormat {
    /// How long a coil may stay at the voltage limit before it is a violation \[s\] (default
    /// 0.1 s).
    pub amplifier_limit_time: Option<f64>,
    /// Beyond this speed of O the state has diverged \[m/s\] (default 100).
    pub max_speed: Option<f64>,
    /// Beyond this rate of an angle the state has diverged \[rad/s\] (default 100).
    pub max_angular_rate: Option<f64>,
    /// Beyond this roll or pitch the state has diverged \[rad\] (default 0.5).
    pub max_tilt: Option<f64>,
}

/// The coil, pole width and policy of a CSV table: from the grid file's `# key = value` lines,
/// each overridden by the scenario's `magnet` field of that name. The coil's turns and
/// resistance must come from one of them: taking the default design's in silence would simulate
/// another magnet.
fn csv_table_info(
    given: [Option<f64>; 3],
    out_of_range: Option<OutOfRangePolicy>,
    magnet: &Field<'_>,
    path: &Path,
) -> Result<TableInfo, InputError> {
    let table = magnet.child("table");
    let text = maglev_geometry::read_text(path)?;
    let header = CsvTableHeader::parse(path, &text)?;
    let [turns, resistance, pole_width] = given;
    // The scenario's own values are errors of the scenario (the file's, of the file).
    magnet.positive_opt("turns", turns)?;
    resistance.map(|r| magnet.child("resistance").non_negative(r)).transpose()?;
    magnet.positive_opt("pole_width", pole_width)?;
    let defaults = TableInfo::default();
    let (Some(turns), Some(resistance)) =
        (turns.or(header.turns), resistance.or(header.resistance))
    else {
        return Err(table.error(format!(
            "the CSV grid {} does not give its coil's turns and resistance: add the lines \
             `# turns = N` and `# resistance = R` to it (`maglev magnet-table --out FILE.csv` \
             writes them) or give `magnet.turns` and `magnet.resistance`",
            path.display()
        )));
    };
    Ok(TableInfo {
        description: format!("CSV grid {}", path.display()),
        turns,
        resistance,
        pole_width: pole_width.or(header.pole_width).unwrap_or(defaults.pole_width),
        out_of_range: out_of_range.or(header.out_of_range).unwrap_or(defaults.out_of_range),
    })
}

impl MagnetFormat {
    /// The model errors the plant applies to the magnets (the design does not know them).
    fn errors(&self, at: &Field<'_>) -> Result<MagnetErrors, InputError> {
        let (MagnetFormat::Hybrid { force_scale, flux_linkage_scale, resistance_scale, .. }
        | MagnetFormat::Electromagnet {
            force_scale, flux_linkage_scale, resistance_scale, ..
        }) = self;
        let defaults = MagnetErrors::default();
        Ok(MagnetErrors {
            force_scale: at
                .positive_opt("force_scale", *force_scale)?
                .unwrap_or(defaults.force_scale),
            flux_linkage_scale: at
                .positive_opt("flux_linkage_scale", *flux_linkage_scale)?
                .unwrap_or(defaults.flux_linkage_scale),
            resistance_scale: match resistance_scale {
                Some(r) => at.child("resistance_scale").non_negative(*r)?,
                None => defaults.resistance_scale,
            },
        })
    }

    /// The magnet this describes; `file` anchors relative table paths, `at` is where it is.
    fn check(&self, file: &Path, at: &Field<'_>) -> Result<MagnetChoice, InputError> {
        let (table, circuit, grid, turns, resistance, pole_width, out_of_range) = match self {
            MagnetFormat::Hybrid {
                table,
                circuit,
                grid,
                turns,
                resistance,
                pole_width,
                out_of_range,
                ..
            } => (table, circuit, grid, turns, resistance, pole_width, out_of_range),
            MagnetFormat::Electromagnet { pole_width, length, turns, resistance, .. } => {
                let d = Electromagnet::default();
                let magnet = Electromagnet {
                    pole_width: pole_width.unwrap_or(d.pole_width),
                    length: length.unwrap_or(d.length),
                    turns: turns.unwrap_or(d.turns),
                    resistance: resistance.unwrap_or(d.resistance),
                };
                magnet.check(at)?;
                return Ok(MagnetChoice::Electromagnet(magnet));
            }
        };
        let is_csv = table.as_deref().is_some_and(|t| t.ends_with(".csv"));
        let csv_fields = [
            ("turns", turns.is_some()),
            ("resistance", resistance.is_some()),
            ("pole_width", pole_width.is_some()),
            ("out_of_range", out_of_range.is_some()),
        ];
        if let Some((key, _)) = csv_fields.iter().find(|(_, given)| *given && !is_csv) {
            return Err(at
                .child(key)
                .error("only for a CSV table (a JSON table and the circuit carry their own)"));
        }
        if table.is_some() && (circuit.is_some() || grid.is_some()) {
            return Err(at.error("give either a table file or circuit/grid, not both"));
        }
        let table = match table {
            Some(name) if name.is_empty() => {
                return Err(at.child("table").error("must name a file, found an empty string"))
            }
            Some(name) => {
                let path = maglev_geometry::relative_to(file, name);
                if is_csv {
                    let given = [*turns, *resistance, *pole_width];
                    let field = at.child("table");
                    let info =
                        field.named_file(&path, csv_table_info(given, *out_of_range, at, &path))?;
                    MagnetTable::read_csv(&path, info)?
                } else {
                    at.child("table").named_file(&path, MagnetTable::read(&path))?
                }
            }
            None if circuit.is_some() || grid.is_some() => {
                let circuit = circuit.unwrap_or_default();
                circuit.check(&at.child("circuit"))?;
                let grid = grid.unwrap_or_default();
                grid.check(&at.child("grid"))?;
                MagnetTable::from_circuit(&circuit, &grid, OutOfRangePolicy::Clamp)
                    .map_err(|e| at.error(format!("magnet table: {e}")))?
            }
            None => default_table(),
        };
        Ok(MagnetChoice::Hybrid(table))
    }
}

impl Scenario {
    /// Reads and validates a scenario file and the files it names.
    pub fn read(path: &Path) -> Result<Scenario, InputError> {
        let doc = Document::read(path)?;
        Scenario::from_document(&doc)
    }

    /// Checks a scenario given as JSON, as if read from `file` (relative paths are resolved
    /// against it; errors name it and the field).
    pub fn from_value(file: &Path, value: &serde_json::Value) -> Result<Scenario, InputError> {
        Scenario::from_document(&Document::parse(file, &value.to_string())?)
    }

    /// This scenario with its JSON changed by `edit` and checked again, as a file of that
    /// content would be (the tables read again from the files it names; the geometry too,
    /// unless it was given by [`Scenario::with_geometry`] and the edit left `geometry` as it
    /// was).
    pub fn edited(
        &self,
        edit: impl FnOnce(&mut serde_json::Value),
    ) -> Result<Scenario, InputError> {
        let mut value = self.source.clone();
        edit(&mut value);
        let doc = Document::parse(&self.file, &value.to_string())?;
        let keep = self.geometry_given && value["geometry"] == self.source["geometry"];
        Scenario::checked(&doc, keep.then(|| self.geometry.clone()))
    }

    /// This scenario on `geometry` instead of the one its file names, checked again (the
    /// checks of heads and joints against the scenario's magnets and loads included).
    pub fn with_geometry(&self, geometry: Geometry) -> Result<Scenario, InputError> {
        let doc = Document::parse(&self.file, &self.source.to_string())?;
        Scenario::checked(&doc, Some(geometry))
    }

    /// The scenario as written, as JSON.
    pub fn to_value(&self) -> &serde_json::Value {
        &self.source
    }

    /// The scenario file.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Free text.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Path of the geometry file.
    pub fn geometry_file(&self) -> &Path {
        &self.geometry_file
    }

    /// The vehicle geometry.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// Requested engine (`None`: generated if available, else tape).
    pub fn engine(&self) -> Option<Engine> {
        self.engine
    }

    /// Magnet model (the design's).
    pub fn magnet(&self) -> &MagnetChoice {
        &self.magnet
    }

    /// How the plant's magnets differ from that model (`magnet.force_scale`,
    /// `flux_linkage_scale`, `resistance_scale`): model errors the design does not know.
    pub fn magnet_errors(&self) -> MagnetErrors {
        self.magnet_errors
    }

    /// Levitation controller settings (also the design's set point and poles).
    pub fn controller(&self) -> &ControllerSettings {
        &self.controller
    }

    /// Motor normal force.
    pub fn normal_force(&self) -> &NormalForce {
        &self.normal_force
    }

    /// Mechanical stops.
    pub fn stops(&self) -> &Stops {
        &self.stops
    }

    /// Guideway.
    pub fn guideway(&self) -> &Guideway {
        &self.guideway
    }

    /// The flexible spans under the guideway's rails (`guideway.spans`), if any.
    pub fn spans(&self) -> Option<&maglev_plant::track::FlexibleRails> {
        self.spans.as_ref()
    }

    /// The rails' irregularity, vertical and lateral (`guideway.irregularity`), if any.
    pub fn irregularity(&self) -> Option<&maglev_plant::track::IrregularRails> {
        self.irregularity.as_ref()
    }

    /// The number of columns a run of this scenario records: [`recorded_columns`] of its
    /// geometry, and on flexible rails one more per support magnet (the rail deflection).
    pub fn recorded_columns(&self) -> usize {
        crate::columns::RecordedCounts::of(&self.geometry)
            .with_flexible_rails(self.spans.is_some())
            .with_lateral_rails(self.spans.as_ref().is_some_and(|r| r.bends_sideways()))
            .width()
    }

    /// Flux-concentrating pieces of the reaction rails, read by the light barriers.
    pub fn encoder(&self) -> &maglev_plant::track::ReactionRailParams {
        &self.encoder
    }

    /// Initial state.
    pub fn start(&self) -> &Start {
        &self.start
    }

    /// g0 \[m/s^2\].
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// Events in time order.
    pub fn timeline(&self) -> &[Event] {
        &self.timeline
    }

    /// End time \[s\].
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Rows per second in the CSV \[Hz\].
    pub fn output_rate(&self) -> f64 {
        self.output_rate
    }

    /// How long a coil's voltage may stay at the amplifier's limit while levitating before the
    /// run counts it as a violation (`monitor.amplifier_limit_time`, default 0.1 s) \[s\].
    pub fn amplifier_limit_time(&self) -> f64 {
        self.amplifier_limit_time
    }

    /// Beyond these bounds the state has diverged and the run stops (`monitor.max_speed`,
    /// `monitor.max_angular_rate`, `monitor.max_tilt`).
    pub fn divergence(&self) -> DivergenceLimits {
        self.divergence
    }

    /// Seed of the sensor noise.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// How the continuous state is integrated between samples and events.
    pub fn integration(&self) -> Integration {
        self.integration
    }

    /// Which figures `maglev run` draws.
    pub fn figures(&self) -> Figures {
        self.figures
    }

    /// Validates a parsed scenario; relative paths are resolved against the document's file.
    pub fn from_document(doc: &Document) -> Result<Scenario, InputError> {
        Scenario::checked(doc, None)
    }

    /// [`Scenario::from_document`], on `geometry` if given instead of the file's.
    fn checked(doc: &Document, geometry: Option<Geometry>) -> Result<Scenario, InputError> {
        doc.refuse_arrays_for_objects(include_str!("../../docs/schemas/scenario.schema.json"))?;
        let format: ScenarioFormat = doc.deserialize()?;
        let top = doc.top();
        let file = doc.file().to_path_buf();
        if format.vehicles.is_some() {
            return Err(top.child("vehicles").error(
                "this file is a line of vehicles: `maglev run` runs it (maglev_sim::Line); a \
                 study, a linearisation, a design or an FMU takes a scenario of one vehicle",
            ));
        }
        let Some(geometry_name) = &format.geometry else {
            return Err(top.child("geometry").error("missing required field"));
        };
        // An empty path would name the scenario's own directory.
        if geometry_name.is_empty() {
            return Err(top.child("geometry").error("must name a file, found an empty string"));
        }
        let geometry_file = maglev_geometry::relative_to(&file, geometry_name);
        let geometry_given = geometry.is_some();
        let geometry = match geometry {
            Some(g) => g,
            None => {
                top.child("geometry").named_file(&geometry_file, Geometry::read(&geometry_file))?
            }
        };
        let (magnet, magnet_errors) = match &format.magnet {
            None => (MagnetChoice::Hybrid(default_table()), MagnetErrors::default()),
            Some(m) => (m.check(&file, &top.child("magnet"))?, m.errors(&top.child("magnet"))?),
        };
        let controller = format.controller.unwrap_or_default();
        controller.check(&top.child("controller"))?;
        let normal_force = format.normal_force.unwrap_or_default();
        normal_force.check(&top.child("normal_force"))?;
        let stops = format.stops.unwrap_or_default();
        stops.check(&top.child("stops"))?;
        if !(stops.upper_gap < controller.set_point && controller.set_point < stops.lower_gap) {
            return Err(top.child("controller").child("set_point").error(format!(
                "set point {} m must lie between the stops ({} m and {} m)",
                Num(controller.set_point),
                Num(stops.upper_gap),
                Num(stops.lower_gap)
            )));
        }
        // The zero-power loop moves the set point within its band: a band beyond a stop
        // would drive the heads onto it.
        let zero_power = &controller.zero_power;
        if zero_power.enabled {
            let band = top.child("controller").child("zero_power");
            for (key, gap) in [
                ("min_set_point", zero_power.min_set_point),
                ("max_set_point", zero_power.max_set_point),
            ] {
                if !(stops.upper_gap <= gap && gap <= stops.lower_gap) {
                    return Err(band.child(key).error(format!(
                        "{} m must lie between the stops ({} m and {} m)",
                        Num(gap),
                        Num(stops.upper_gap),
                        Num(stops.lower_gap)
                    )));
                }
            }
        }
        let guideway_format = format.guideway.unwrap_or_default();
        let guideway = guideway_format.check(&top.child("guideway"))?;
        let spans = guideway_format.check_spans(&top.child("guideway"))?;
        let irregularity = guideway_format.check_irregularity(&top.child("guideway"), &guideway)?;
        let encoder = format.encoder.unwrap_or_default();
        encoder.check(&top.child("encoder"))?;
        // The pieces on the rails: a pitch far too small for the guideway's length is refused
        // here, where the field can be named (the simulation lays them out only for a geometry
        // with light barriers).
        if geometry.points().iter().any(|p| p.kind == maglev_geometry::PointKind::LightBarrier) {
            maglev_plant::track::ReactionRail::new(&guideway, encoder)
                .map_err(|e| top.child("encoder").child(e.field).error(e.reason))?;
        }
        let start = match &format.start {
            None => {
                Start { position: [0.0, 0.0], yaw: 0.0, speed: 0.0, levitating: false, load: None }
            }
            Some(s) => Start {
                position: s.position,
                yaw: s.yaw.unwrap_or(0.0),
                speed: s.speed.unwrap_or(0.0),
                levitating: s.levitating.unwrap_or(false),
                load: s
                    .load
                    .as_ref()
                    .map(|l| l.check(&top.child("start").child("load")))
                    .transpose()?,
            },
        };
        let gravity = top.positive_opt("gravity", format.gravity)?.unwrap_or(9.81);
        let duration = top.child("duration").positive(format.duration)?;
        let samples = duration * controller.sample_frequency;
        if samples < 0.5 {
            return Err(top.child("duration").error(format!(
                "{} s is shorter than one sample of the controller ({} s at {} Hz): the run \
                 would record its start alone",
                Num(duration),
                Num(1.0 / controller.sample_frequency),
                Num(controller.sample_frequency)
            )));
        }
        if !(samples <= MAX_SAMPLES) {
            return Err(top.child("duration").error(format!(
                "{} s at the controller's {} Hz is {:.3} samples, more than the limit of \
                 {MAX_SAMPLES:.0e}",
                Num(duration),
                Num(controller.sample_frequency),
                Num(samples)
            )));
        }
        let output_rate = top.positive_opt("output_rate", format.output_rate)?.unwrap_or(1000.0);
        let rows = duration * output_rate;
        if !(rows <= MAX_ROWS as f64) {
            return Err(top.child("duration").error(format!(
                "{} s at an output rate of {} Hz is {} rows, more than the limit of {MAX_ROWS} \
                 (about 1 kB each in timeseries.csv); lower `output_rate`",
                Num(duration),
                Num(output_rate),
                Num(rows)
            )));
        }
        // Rows are taken at controller samples: a rate between them would be rounded in silence.
        let samples_per_row = controller.sample_frequency / output_rate;
        let whole = samples_per_row.round();
        if whole < 1.0 || (samples_per_row - whole).abs() > 1e-9 * samples_per_row {
            return Err(top.child("output_rate").error(format!(
                "{} Hz does not divide the controller's sample rate of {} Hz (rows are written at \
                 controller samples); {} would",
                Num(output_rate),
                Num(controller.sample_frequency),
                dividing_rates(controller.sample_frequency, output_rate)
            )));
        }
        let monitor = top.child("monitor");
        let limits = format.monitor.unwrap_or_default();
        let amplifier_limit_time = match limits.amplifier_limit_time {
            Some(t) => monitor.child("amplifier_limit_time").non_negative(t)?,
            None => 0.1,
        };
        let mut divergence = DivergenceLimits::default();
        for (field, given, bound) in [
            ("max_speed", limits.max_speed, &mut divergence.speed),
            ("max_angular_rate", limits.max_angular_rate, &mut divergence.angular_rate),
            ("max_tilt", limits.max_tilt, &mut divergence.tilt),
        ] {
            if let Some(value) = given {
                *bound = monitor.child(field).positive(value)?;
            }
        }
        let integration = match &format.integrator {
            None => Integration::Rk4 { steps_per_sample: 1 },
            Some(i) => i.check(&top.child("integrator"))?,
        };
        let mut timeline = Vec::with_capacity(format.timeline.len());
        let mut last = 0.0;
        for (i, e) in format.timeline.iter().enumerate() {
            let at = top.child("timeline").item(i);
            let event = e.check(&at)?;
            if event.time < last {
                return Err(at.child("time").error(format!(
                    "events must be in time order ({} s comes after {} s)",
                    Num(event.time),
                    Num(last)
                )));
            }
            if event.time > duration {
                return Err(at.child("time").error(format!(
                    "event at {} s is after the end of the run ({} s)",
                    Num(event.time),
                    Num(duration)
                )));
            }
            if let EventKind::SetPoint(gap) = event.kind {
                if !(stops.upper_gap < gap && gap < stops.lower_gap) {
                    return Err(at.child("air_gap").error(format!(
                        "set point {} m must lie between the stops ({} m and {} m)",
                        Num(gap),
                        Num(stops.upper_gap),
                        Num(stops.lower_gap)
                    )));
                }
            }
            let propels =
                matches!(event.kind, EventKind::Propel { .. } | EventKind::SpeedControl(_));
            let has_motors =
                geometry.points().iter().any(|p| p.kind == maglev_geometry::PointKind::Motor);
            if propels && !has_motors {
                return Err(at.error(format!(
                    "the geometry `{}` has no motor points (kind `motor`): nothing can propel \
                     the vehicle",
                    geometry.name()
                )));
            }
            last = event.time;
            timeline.push(event);
        }
        let magnets = geometry
            .points()
            .iter()
            .filter(|p| p.kind == maglev_geometry::PointKind::SupportMagnet);
        if magnets.count() == 0 {
            return Err(top.child("geometry").error("the geometry has no support_magnet points"));
        }
        let load = start.load.map_or(0.0, |l| l.mass);
        if let Some(reason) =
            head_tilt_problem(&geometry, magnet.pole_width(), controller.set_point, gravity, load)
        {
            return Err(top
                .child("geometry")
                .error(format!("{}: {reason}", geometry_file.display())));
        }
        Ok(Scenario {
            file,
            description: format.description.unwrap_or_default(),
            geometry_file,
            geometry,
            engine: format.engine,
            magnet,
            magnet_errors,
            controller,
            normal_force,
            stops,
            guideway,
            spans,
            irregularity,
            encoder,
            start,
            gravity,
            timeline,
            duration,
            output_rate,
            amplifier_limit_time,
            divergence,
            seed: format.seed.unwrap_or(1),
            integration,
            figures: format.figures.unwrap_or(Figures::StraightRide),
            source: doc.value()?,
            geometry_given,
        })
    }
}
