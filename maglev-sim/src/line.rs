//! A line of vehicles: one scenario file whose `vehicles` list several vehicles on one
//! guideway ([`LineScenario`]). Each vehicle is a scenario of its own, the file's fields with
//! its entry's on top; the guideway, the clock and the record are the line's.

use std::path::{Path, PathBuf};

use maglev_geometry::{Document, InputError, Num};
use serde_json::Value;

use crate::scenario::{EventFormat, MagnetFormat, Scenario, StartFormat};

/// One entry of a line's `vehicles`: its name and the fields it has of its own (every field
/// left out is the file's).
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct VehicleFormat {
    /// The vehicle's name: letters, digits, `_` and `-` (it names its results' directory and
    /// its messages).
    pub name: String,
    /// Its geometry file, relative to the scenario file.
    pub geometry: Option<String>,
    /// Its dynamics engine.
    pub engine: Option<crate::Engine>,
    /// Its magnet model.
    pub magnet: Option<MagnetFormat>,
    /// Its levitation controllers' settings (the sample frequency is the line's: every
    /// vehicle's must be the same).
    pub controller: Option<maglev_plant::control::ControllerSettings>,
    /// Its motors' normal force.
    pub normal_force: Option<maglev_plant::drive::NormalForce>,
    /// Its mechanical stops.
    pub stops: Option<maglev_plant::track::Stops>,
    /// Its reaction rails' flux-concentrating pieces.
    pub encoder: Option<maglev_plant::track::ReactionRailParams>,
    /// Where and how it starts.
    pub start: Option<StartFormat>,
    /// Its events, in time order.
    pub timeline: Option<Vec<EventFormat>>,
    /// Its sensor noise's seed.
    pub seed: Option<u64>,
}

/// The fields of a scenario file that are the whole line's, which a vehicle's entry may not
/// have: one guideway, one clock and one record for every vehicle.
const LINE_FIELDS: [&str; 8] = [
    "description",
    "guideway",
    "gravity",
    "duration",
    "output_rate",
    "integrator",
    "figures",
    "monitor",
];

/// The most vehicles a line may have: each is set up (its controllers designed, its magnet's
/// table held) before the run, and every step evaluates all of them.
pub const MAX_LINE_VEHICLES: usize = 1024;

/// One vehicle of a line: its name and its scenario (the file's fields with its own on top).
#[derive(Debug, Clone)]
pub struct LineVehicle {
    /// Its name in the file.
    pub name: String,
    /// Its scenario.
    pub scenario: Scenario,
}

/// A line of vehicles on one guideway, read from a scenario file with `vehicles`
/// (docs/formats.md, "A line of vehicles"). Every vehicle has passed every check of a scenario
/// of its own; the line's checks come on top: names that are unique and fit a directory, one
/// controller sample frequency, and vehicles that do not start on top of each other.
#[derive(Debug, Clone)]
pub struct LineScenario {
    file: PathBuf,
    vehicles: Vec<LineVehicle>,
}

/// True if the scenario file `doc` is a line of vehicles (it has `vehicles`).
pub fn is_line(doc: &Document) -> bool {
    doc.value().is_ok_and(|v| v.get("vehicles").is_some())
}

impl LineScenario {
    /// Reads and checks a line's scenario file.
    pub fn read(path: &Path) -> Result<LineScenario, InputError> {
        LineScenario::from_document(&Document::read(path)?)
    }

    /// Checks a line's scenario file: errors name the file, the field (`vehicles[2].start`,
    /// or a field of the file's that one vehicle finds wanting, with the vehicle named) and
    /// the reason.
    pub fn from_document(doc: &Document) -> Result<LineScenario, InputError> {
        let top = doc.top();
        let value = doc.value()?;
        let Some(entries) = value.get("vehicles") else {
            return Err(top.error("missing field `vehicles` (a line lists its vehicles)"));
        };
        let Some(entries) = entries.as_array() else {
            return Err(top.child("vehicles").error("expected a list of vehicles"));
        };
        if entries.is_empty() {
            return Err(top.child("vehicles").error("a line has at least one vehicle"));
        }
        if entries.len() > MAX_LINE_VEHICLES {
            return Err(top.child("vehicles").error(format!(
                "{} vehicles: a line takes at most {MAX_LINE_VEHICLES} (each is a simulation of \
                 its own, set up before the run)",
                entries.len()
            )));
        }
        for (i, entry) in entries.iter().enumerate() {
            let field = top.child("vehicles").item(i);
            let Some(entry) = entry.as_object() else {
                return Err(field.error("expected an object: a vehicle's name and its own fields"));
            };
            if let Some(key) = entry.keys().find(|k| LINE_FIELDS.contains(&k.as_str())) {
                return Err(field.child(key).error(
                    "is the whole line's (one guideway, clock and record for every vehicle): \
                     set it at the top of the file",
                ));
            }
            // A vehicle's field left out is the file's; a `null` would mean neither.
            if let Some((key, _)) = entry.iter().find(|(_, v)| v.is_null()) {
                return Err(field.child(key).error(
                    "is null: leave the field out to take the file's, or give the vehicle's own",
                ));
            }
        }
        // Types, unknown fields, the entries' structure.
        let format: crate::ScenarioFormat = doc.deserialize()?;
        let formats = format.vehicles.unwrap_or_default();
        let mut shared = value.as_object().cloned().unwrap_or_default();
        shared.remove("vehicles");
        let mut vehicles: Vec<LineVehicle> = Vec::with_capacity(formats.len());
        for (i, (vehicle, entry)) in formats.iter().zip(entries).enumerate() {
            let field = top.child("vehicles").item(i);
            let name = &vehicle.name;
            if name.is_empty()
                || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(field.child("name").error(format!(
                    "`{name}` is not a vehicle name: use letters, digits, `_` and `-` (it names \
                     the vehicle's results directory)"
                )));
            }
            if let Some(j) = vehicles.iter().position(|v| &v.name == name) {
                return Err(field
                    .child("name")
                    .error(format!("`{name}` is the name of vehicles[{j}] too")));
            }
            let mut merged = shared.clone();
            let own = entry.as_object().expect("checked above");
            for (key, value) in own.iter().filter(|(k, _)| k.as_str() != "name") {
                merged.insert(key.clone(), value.clone());
            }
            // Every vehicle its own sensor noise: the file's seed plus its place in the line,
            // unless it has a seed of its own.
            if !own.contains_key("seed") {
                merged.insert(
                    "seed".into(),
                    (format.seed.unwrap_or(1).wrapping_add(i as u64)).into(),
                );
            }
            let text = serde_json::to_string_pretty(&Value::Object(merged))
                .map_err(|e| field.error(format!("cannot be written out: {e}")))?;
            let scenario = Document::parse(doc.file(), &text)
                .and_then(|d| Scenario::from_document(&d))
                .map_err(|e| placed(doc, e, i, name, own))?;
            vehicles.push(LineVehicle { name: name.clone(), scenario });
        }
        let first = &vehicles[0].scenario;
        for (i, v) in vehicles.iter().enumerate().skip(1) {
            let (f0, f) =
                (first.controller().sample_frequency, v.scenario.controller().sample_frequency);
            if f != f0 {
                return Err(top.child("vehicles").item(i).child("controller").error(format!(
                    "samples at {} Hz, `{}` at {} Hz: the vehicles of a line share one clock",
                    Num(f),
                    vehicles[0].name,
                    Num(f0)
                )));
            }
        }
        refuse_overlapping_starts(doc, &vehicles)?;
        Ok(LineScenario { file: doc.file().to_path_buf(), vehicles })
    }

    /// The scenario file.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The vehicles, in the file's order.
    pub fn vehicles(&self) -> &[LineVehicle] {
        &self.vehicles
    }
}

/// An error of vehicle `i`'s scenario (the file's fields with `own` on top) placed in the
/// line's file: a field of the vehicle's own under `vehicles[i]`, one of the file's with the
/// vehicle named. An error of another file (a geometry's) stays as it is.
fn placed(
    doc: &Document,
    e: InputError,
    i: usize,
    name: &str,
    own: &serde_json::Map<String, Value>,
) -> InputError {
    if e.file != doc.file() {
        return e;
    }
    let head = e.field.split(['.', '[']).next().unwrap_or("");
    if own.contains_key(head) {
        let field = format!("vehicles[{i}].{}", e.field);
        doc.error(&field, e.reason)
    } else {
        doc.error(&e.field, format!("{} (vehicle `{name}`)", e.reason))
    }
}

/// Refuses vehicles whose extents along the guideway at the start overlap (each its points'
/// arc lengths on the centre line, the points placed by the start's position and yaw, and the
/// origin O among them): they would start on top of each other. The run checks the same at
/// every recorded row, and stops where two vehicles run into each other.
fn refuse_overlapping_starts(doc: &Document, vehicles: &[LineVehicle]) -> Result<(), InputError> {
    let extent = |v: &LineVehicle| {
        let s = &v.scenario;
        let ([x, y], yaw) = (s.start().position, s.start().yaw);
        let (sin, cos) = yaw.sin_cos();
        let along = |p: [f64; 3]| {
            let at = maglev_dynamics::Vector3::new(
                x + cos * p[0] - sin * p[1],
                y + sin * p[0] + cos * p[1],
                0.0,
            );
            s.guideway().centre_line_arc_length(&at)
        };
        let points = s.geometry().points().iter().map(|p| along(p.position));
        points.fold((along([0.0; 3]), along([0.0; 3])), |(lo, hi), a| (lo.min(a), hi.max(a)))
    };
    let extents: Vec<(f64, f64)> = vehicles.iter().map(extent).collect();
    for (j, &(rear, front)) in extents.iter().enumerate() {
        for (i, &(other_rear, other_front)) in extents.iter().enumerate().take(j) {
            if rear < other_front && other_rear < front {
                return Err(doc.error(
                    &format!("vehicles[{j}].start.position"),
                    format!(
                        "vehicle `{}` starts on top of vehicle `{}`: along the guideway it takes \
                         {} m to {} m, `{}` {} m to {} m",
                        vehicles[j].name,
                        vehicles[i].name,
                        Num(rear),
                        Num(front),
                        vehicles[i].name,
                        Num(other_rear),
                        Num(other_front)
                    ),
                ));
            }
        }
    }
    Ok(())
}
