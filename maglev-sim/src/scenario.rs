//! Scenario files: everything a run needs, validated like geometry files (errors name the
//! file, the field and the reason). The format is documented at [`Scenario`].

use std::path::{Path, PathBuf};

use maglev_dynamics::{Geometry, Load};
use maglev_geometry::{Document, InputError, Node};

use maglev_plant::ControllerSettings;
use maglev_plant::Guideway;
use maglev_plant::Stops;
use maglev_plant::{
    default_table, CircuitParameters, CsvTableHeader, Electromagnet, MagnetModel, MagnetTable,
    OutOfRangePolicy, TableGrid, TableInfo,
};
use maglev_plant::{NormalForce, SpeedController};

/// Which dynamics engine runs the rigid body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// Code generated at build time (only for the geometries it was generated from).
    Generated,
    /// The generator's program, interpreted (any geometry).
    Tape,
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

/// The most controller samples a run may take (`duration` times the sample rate): at 5 kHz,
/// about 55 hours of simulated time.
pub const MAX_SAMPLES: f64 = 1e9;

/// The most rows a run records (`duration` times `output_rate`); they are kept in memory until
/// the run ends (about 0.5 kB a row for the conveyor): at 1 kHz, about 33 minutes.
pub const MAX_ROWS: usize = 2_000_000;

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
/// ([`Scenario::read`]) whose errors name the file, the field and the reason.
///
/// ```text
/// {
///   "description": "free text",
///   "geometry": "../geometry/conveyor.json",        path, relative to the scenario file
///   "engine": "generated" | "tape" | "reference",   default: generated if built for the
///                                                    geometry, else tape
///   "magnet": { "model": "hybrid" [, "table": "file.json" | "file.csv"] }   default table:
///           (a CSV table may add "turns", "resistance", "pole_width", "out_of_range";
///            its coil comes from its `# turns = ..` lines otherwise)
///                                                    the default magnetic circuit
///           | { "model": "hybrid", "circuit": { CircuitParameters }, "grid": { TableGrid } }
///                                                    (table computed from the circuit at load)
///           | { "model": "electromagnet" [, "pole_width", "length", "turns", "resistance"] },
///   "controller": { ControllerSettings fields, all optional },   poles refused if the
///                                                    sampled loop is unstable (checked with the
///                                                    design, before a run)
///   "normal_force": { "law", "slope", "reference_gap" },
///   "stops": { "upper_gap", "lower_gap", "stiffness", "damping" },
///   "guideway": { Guideway fields },
///   "encoder": { "pitch", "piece_length", "start_offset" }   (reaction-rail pieces, m),
///   "start": { "position": [x, y], "yaw": rad, "speed": m/s,
///              "levitating": false (rest on the lower stops) | true (at the set point),
///              "load": { "mass", "position", "inertia" } },
///   "gravity": 9.81,
///   "timeline": [ { "time": s, "event": NAME, ...parameters }, ... ],
///   "duration": s, "output_rate": Hz, "seed": integer,
///   "figures": "straight_ride" (time series, paper Figs. 10-15; default) | "curve_ride"
///              (paths in the bend, Figs. 16-17, plus time series) | "none",
///   "monitor": { "amplifier_limit_time": 0.1 }   how long (s) a coil may stay at the
///                                                voltage limit before it is a violation,
///   "integrator": { "method": "rk4", "steps_per_sample": 1 }
///               | { "method": "dormand_prince", "relative_tolerance": 1e-10,
///                   "absolute_tolerance": 1e-13 }   (adaptive, for accuracy checks)
/// }
/// ```
///
/// Events: `levitation_on`, `levitation_off`, `load_on` (`mass`, `position`, optional
/// `inertia`), `load_off`, `accelerate` (`acceleration` m/s^2 > 0, `until_speed` m/s),
/// `decelerate` (`acceleration` > 0, `until_speed`, default 0), `speed_control` (`speed`,
/// optional `gain` N s/m, `integral_time` s, `force_limit` N), `propulsion_off`,
/// `set_point` (`air_gap` m).
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The scenario file.
    pub file: PathBuf,
    /// Free text.
    pub description: String,
    /// Path of the geometry file.
    pub geometry_file: PathBuf,
    /// The vehicle geometry.
    pub geometry: Geometry,
    /// Requested engine (`None`: generated if available, else tape).
    pub engine: Option<Engine>,
    /// Magnet model.
    pub magnet: MagnetChoice,
    /// Levitation controller settings (also the design's set point and poles).
    pub controller: ControllerSettings,
    /// Motor normal force.
    pub normal_force: NormalForce,
    /// Mechanical stops.
    pub stops: Stops,
    /// Guideway.
    pub guideway: Guideway,
    /// Flux-concentrating pieces of the reaction rails, read by the light barriers.
    pub encoder: maglev_plant::ReactionRailParams,
    /// Initial state.
    pub start: Start,
    /// g0 \[m/s^2\].
    pub gravity: f64,
    /// Events in time order.
    pub timeline: Vec<Event>,
    /// End time \[s\].
    pub duration: f64,
    /// Rows per second in the CSV \[Hz\].
    pub output_rate: f64,
    /// How long a coil's voltage may stay at the amplifier's limit while levitating before the
    /// run counts it as a violation (`monitor.amplifier_limit_time`, default 0.1 s) \[s\].
    pub amplifier_limit_time: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// How the continuous state is integrated between samples and events.
    pub integration: Integration,
    /// Which figures `maglev run` draws.
    pub figures: Figures,
}

/// The figure set of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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

const FIELDS: &[&str] = &[
    "description",
    "geometry",
    "engine",
    "magnet",
    "controller",
    "normal_force",
    "stops",
    "guideway",
    "encoder",
    "start",
    "gravity",
    "timeline",
    "duration",
    "output_rate",
    "seed",
    "integrator",
    "figures",
    "monitor",
];

/// The coil, pole width and policy of a CSV table: from the grid file's `# key = value` lines,
/// each overridden by the scenario's `magnet` field of that name. The coil's turns and
/// resistance must come from one of them: taking the default design's in silence would simulate
/// another magnet.
fn csv_table_info(
    magnet: &Node<'_>,
    table: &Node<'_>,
    path: &Path,
) -> Result<TableInfo, InputError> {
    let text = std::fs::read_to_string(path).map_err(|e| InputError {
        file: path.to_path_buf(),
        field: String::new(),
        reason: format!("cannot read file: {e}"),
    })?;
    let header = CsvTableHeader::parse(path, &text)?;
    let given = |key: &str| magnet.get_opt(key)?.map(|n| n.f64()).transpose();
    let defaults = TableInfo::default();
    let out_of_range = match magnet.get_opt("out_of_range")? {
        Some(n) => {
            let name = n.str()?;
            OutOfRangePolicy::from_name(name)
                .ok_or_else(|| n.error(format!("expected clamp or error, found {name:?}")))?
        }
        None => header.out_of_range.unwrap_or(defaults.out_of_range),
    };
    let (Some(turns), Some(resistance)) =
        (given("turns")?.or(header.turns), given("resistance")?.or(header.resistance))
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
        pole_width: given("pole_width")?.or(header.pole_width).unwrap_or(defaults.pole_width),
        out_of_range,
    })
}

/// Reads a load object `{ mass, position, inertia? }`.
pub fn read_load(node: &Node<'_>) -> Result<Load, InputError> {
    node.only(&["mass", "position", "inertia"])?;
    maglev_dynamics::load_fields(node)
}

fn relative(base: &Path, file: &str) -> PathBuf {
    let p = Path::new(file);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.parent().unwrap_or(Path::new(".")).join(p)
    }
}

fn read_event(node: &Node<'_>) -> Result<Event, InputError> {
    let time = node.get("time")?.non_negative()?;
    let name_node = node.get("event")?;
    let name = name_node.str()?;
    let allow = |extra: &[&str]| {
        let mut all = vec!["time", "event"];
        all.extend_from_slice(extra);
        node.only(&all)
    };
    let kind = match name {
        "levitation_on" => {
            allow(&[])?;
            EventKind::LevitationOn
        }
        "levitation_off" => {
            allow(&[])?;
            EventKind::LevitationOff
        }
        "load_on" => {
            allow(&["mass", "position", "inertia"])?;
            EventKind::LoadOn(maglev_dynamics::load_fields(node)?)
        }
        "load_off" => {
            allow(&[])?;
            EventKind::LoadOff
        }
        "accelerate" | "decelerate" => {
            allow(&["acceleration", "until_speed"])?;
            let a = node.get("acceleration")?.positive()?;
            let until_speed = match node.get_opt("until_speed")? {
                Some(n) => n.f64()?,
                None if name == "decelerate" => 0.0,
                None => return Err(node.get("until_speed").unwrap_err()),
            };
            let acceleration = if name == "accelerate" { a } else { -a };
            EventKind::Propel { acceleration, until_speed }
        }
        "speed_control" => {
            allow(&["speed", "gain", "integral_time", "force_limit"])?;
            let opt = |k: &str, d: f64| -> Result<f64, InputError> {
                node.get_opt(k)?.map_or(Ok(d), |n| n.positive())
            };
            EventKind::SpeedControl(SpeedController {
                speed: node.get("speed")?.f64()?,
                gain: opt("gain", 400.0)?,
                integral_time: opt("integral_time", 0.5)?,
                force_limit: opt("force_limit", 200.0)?,
            })
        }
        "propulsion_off" => {
            allow(&[])?;
            EventKind::PropulsionOff
        }
        "set_point" => {
            allow(&["air_gap"])?;
            EventKind::SetPoint(node.get("air_gap")?.positive()?)
        }
        other => {
            return Err(name_node.error(format!(
                "unknown event `{other}` (known: levitation_on, levitation_off, load_on, \
                 load_off, accelerate, decelerate, speed_control, propulsion_off, set_point)"
            )))
        }
    };
    Ok(Event { time, kind })
}

impl Scenario {
    /// Reads and validates a scenario file and the files it names.
    pub fn read(path: &Path) -> Result<Scenario, InputError> {
        let doc = Document::read(path)?;
        Scenario::from_document(&doc)
    }

    /// Validates a parsed scenario; relative paths are resolved against the document's file.
    pub fn from_document(doc: &Document) -> Result<Scenario, InputError> {
        let top = doc.top();
        top.only(FIELDS)?;
        let file = doc.file().to_path_buf();
        let description = match top.get_opt("description")? {
            Some(n) => n.str()?.to_string(),
            None => String::new(),
        };
        let geometry_file = relative(&file, top.get("geometry")?.str()?);
        let geometry = Geometry::read(&geometry_file)?;
        let engine = match top.get_opt("engine")? {
            None => None,
            Some(n) => Some(match n.str()? {
                "generated" => Engine::Generated,
                "tape" => Engine::Tape,
                "reference" => Engine::Reference,
                other => {
                    return Err(n.error(format!(
                        "unknown engine `{other}` (expected generated, tape or reference)"
                    )))
                }
            }),
        };
        let magnet = match top.get_opt("magnet")? {
            None => MagnetChoice::Hybrid(default_table()),
            Some(m) => match m.get("model")?.str()? {
                "hybrid" => {
                    m.only(&[
                        "model",
                        "table",
                        "circuit",
                        "grid",
                        "turns",
                        "resistance",
                        "pole_width",
                        "out_of_range",
                    ])?;
                    let is_csv = m
                        .get_opt("table")?
                        .is_some_and(|t| t.str().is_ok_and(|p| p.ends_with(".csv")));
                    for key in ["turns", "resistance", "pole_width", "out_of_range"] {
                        if m.has(key) && !is_csv {
                            return Err(m.get(key)?.error(
                                "only for a CSV table (a JSON table and the circuit carry their own)",
                            ));
                        }
                    }
                    if m.has("table") && (m.has("circuit") || m.has("grid")) {
                        return Err(m.error("give either a table file or circuit/grid, not both"));
                    }
                    match m.get_opt("table")? {
                        None if m.has("circuit") || m.has("grid") => {
                            let circuit = match m.get_opt("circuit")? {
                                Some(c) => CircuitParameters::from_node(&c)?,
                                None => CircuitParameters::default(),
                            };
                            let grid = match m.get_opt("grid")? {
                                Some(g) => TableGrid::from_node(&g)?,
                                None => TableGrid::default(),
                            };
                            let table =
                                MagnetTable::from_circuit(&circuit, &grid, OutOfRangePolicy::Clamp)
                                    .map_err(|e| m.error(format!("magnet table: {e}")))?;
                            MagnetChoice::Hybrid(table)
                        }
                        None => MagnetChoice::Hybrid(default_table()),
                        Some(t) => {
                            let path = relative(&file, t.str()?);
                            let table = if is_csv {
                                MagnetTable::read_csv(&path, csv_table_info(&m, &t, &path)?)?
                            } else {
                                MagnetTable::read(&path)?
                            };
                            MagnetChoice::Hybrid(table)
                        }
                    }
                }
                "electromagnet" => {
                    let mut params = serde_json::Map::new();
                    for (k, v) in m.entries()? {
                        if k != "model" {
                            params.insert(k, v.value().clone());
                        }
                    }
                    let sub =
                        Document::parse(&file, &serde_json::Value::Object(params).to_string())?;
                    let e = Electromagnet::from_node(&sub.top()).map_err(|mut e| {
                        e.field = format!("magnet.{}", e.field);
                        e
                    })?;
                    MagnetChoice::Electromagnet(e)
                }
                other => {
                    return Err(m.get("model")?.error(format!(
                        "unknown magnet model `{other}` (expected hybrid or electromagnet)"
                    )))
                }
            },
        };
        let controller = match top.get_opt("controller")? {
            None => ControllerSettings::default(),
            Some(n) => ControllerSettings::from_node(&n)?,
        };
        let normal_force = match top.get_opt("normal_force")? {
            None => NormalForce::default(),
            Some(n) => NormalForce::from_node(&n)?,
        };
        let stops = match top.get_opt("stops")? {
            None => Stops::default(),
            Some(n) => Stops::from_node(&n)?,
        };
        if !(stops.upper_gap < controller.set_point && controller.set_point < stops.lower_gap) {
            return Err(doc.error(
                "controller.set_point",
                format!(
                    "set point {} m must lie between the stops ({} m and {} m)",
                    controller.set_point, stops.upper_gap, stops.lower_gap
                ),
            ));
        }
        let guideway = match top.get_opt("guideway")? {
            None => Guideway::new(Default::default()).expect("default guideway is valid"),
            Some(n) => Guideway::from_node(&n)?,
        };
        let encoder = match top.get_opt("encoder")? {
            None => maglev_plant::ReactionRailParams::default(),
            Some(n) => maglev_plant::ReactionRailParams::from_node(&n)?,
        };
        let start = match top.get_opt("start")? {
            None => {
                Start { position: [0.0, 0.0], yaw: 0.0, speed: 0.0, levitating: false, load: None }
            }
            Some(n) => {
                n.only(&["position", "yaw", "speed", "levitating", "load"])?;
                Start {
                    position: n.get("position")?.array::<2>()?,
                    yaw: n.get_opt("yaw")?.map_or(Ok(0.0), |v| v.f64())?,
                    speed: n.get_opt("speed")?.map_or(Ok(0.0), |v| v.f64())?,
                    levitating: n.get_opt("levitating")?.map_or(Ok(false), |v| v.bool())?,
                    load: n.get_opt("load")?.map(|l| read_load(&l)).transpose()?,
                }
            }
        };
        let gravity = top.get_opt("gravity")?.map_or(Ok(9.81), |n| n.positive())?;
        let duration = top.get("duration")?.positive()?;
        let samples = duration * controller.sample_frequency;
        if !(samples <= MAX_SAMPLES) {
            return Err(doc.error(
                "duration",
                format!(
                    "{duration} s at the controller's {} Hz is {samples:.3e} samples, more than \
                     the limit of {MAX_SAMPLES:.0e}",
                    controller.sample_frequency
                ),
            ));
        }
        let output_rate = top.get_opt("output_rate")?.map_or(Ok(1000.0), |n| n.positive())?;
        let rows = duration * output_rate;
        if !(rows <= MAX_ROWS as f64) {
            return Err(doc.error(
                "duration",
                format!(
                    "{duration} s at an output rate of {output_rate} Hz is {rows:.3e} rows, more \
                     than the {MAX_ROWS} a run keeps in memory; lower `output_rate`"
                ),
            ));
        }
        // Rows are taken at controller samples: a rate between them would be rounded in silence.
        let samples_per_row = controller.sample_frequency / output_rate;
        let whole = samples_per_row.round();
        if whole < 1.0 || (samples_per_row - whole).abs() > 1e-9 * samples_per_row {
            let nearest = controller.sample_frequency / whole.max(1.0);
            return Err(doc.error(
                "output_rate",
                format!(
                    "{output_rate} Hz does not divide the controller's sample rate of {} Hz \
                     (rows are written at controller samples); {nearest} Hz would",
                    controller.sample_frequency
                ),
            ));
        }
        let seed = top.get_opt("seed")?.map_or(Ok(1), |n| n.usize())? as u64;
        let amplifier_limit_time = match top.get_opt("monitor")? {
            None => 0.1,
            Some(m) => {
                m.only(&["amplifier_limit_time"])?;
                m.get_opt("amplifier_limit_time")?.map_or(Ok(0.1), |n| n.non_negative())?
            }
        };
        let mut integration = Integration::Rk4 { steps_per_sample: 1 };
        if let Some(n) = top.get_opt("integrator")? {
            let method = n.get_opt("method")?.map_or(Ok("rk4"), |m| m.str())?;
            match method {
                "rk4" => {
                    n.only(&["method", "steps_per_sample"])?;
                    if let Some(s) = n.get_opt("steps_per_sample")? {
                        let steps_per_sample = s.usize()?;
                        if !(1..=MAX_STEPS_PER_SAMPLE).contains(&steps_per_sample) {
                            return Err(s.error(format!(
                                "must be from 1 to {MAX_STEPS_PER_SAMPLE}, found {steps_per_sample}"
                            )));
                        }
                        integration = Integration::Rk4 { steps_per_sample };
                    }
                }
                "dormand_prince" => {
                    n.only(&["method", "relative_tolerance", "absolute_tolerance"])?;
                    let mut tol = crate::integrator::Tolerance {
                        relative: 1e-10,
                        absolute: 1e-13,
                        ..Default::default()
                    };
                    if let Some(r) = n.get_opt("relative_tolerance")? {
                        tol.relative = r.positive()?;
                    }
                    if let Some(a) = n.get_opt("absolute_tolerance")? {
                        tol.absolute = a.positive()?;
                    }
                    integration = Integration::DormandPrince(tol);
                }
                other => {
                    return Err(n.get("method")?.error(format!(
                        "unknown integrator `{other}` (expected rk4 or dormand_prince)"
                    )))
                }
            }
        }
        let figures = match top.get_opt("figures")? {
            None => Figures::StraightRide,
            Some(n) => match n.str()? {
                "straight_ride" => Figures::StraightRide,
                "curve_ride" => Figures::CurveRide,
                "none" => Figures::None,
                other => {
                    return Err(n.error(format!(
                        "unknown figure set `{other}` (expected straight_ride, curve_ride or none)"
                    )))
                }
            },
        };
        let mut timeline = Vec::new();
        if let Some(t) = top.get_opt("timeline")? {
            let mut last = 0.0;
            for e in t.elements()? {
                let ev = read_event(&e)?;
                if ev.time < last {
                    return Err(e.get("time")?.error(format!(
                        "events must be in time order ({} s comes after {} s)",
                        ev.time, last
                    )));
                }
                if ev.time > duration {
                    return Err(e.get("time")?.error(format!(
                        "event at {} s is after the end of the run ({duration} s)",
                        ev.time
                    )));
                }
                if let EventKind::SetPoint(gap) = ev.kind {
                    if !(stops.upper_gap < gap && gap < stops.lower_gap) {
                        return Err(e.get("air_gap")?.error(format!(
                            "set point {gap} m must lie between the stops ({} m and {} m)",
                            stops.upper_gap, stops.lower_gap
                        )));
                    }
                }
                last = ev.time;
                timeline.push(ev);
            }
        }
        let magnets =
            geometry.points.iter().filter(|p| p.kind == maglev_geometry::PointKind::SupportMagnet);
        if magnets.count() == 0 {
            return Err(doc.error("geometry", "the geometry has no support_magnet points"));
        }
        Ok(Scenario {
            file,
            description,
            geometry_file,
            geometry,
            engine,
            magnet,
            controller,
            normal_force,
            stops,
            guideway,
            encoder,
            start,
            gravity,
            timeline,
            duration,
            output_rate,
            amplifier_limit_time,
            seed,
            integration,
            figures,
        })
    }
}
