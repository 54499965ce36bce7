//! The FMU's variables: what each value reference is, its name, unit and role.
//!
//! Value references are the variables' positions in [`Variables::list`] (0-based); the model
//! description lists them in that order, so a variable's index there is its value reference
//! plus one.

use maglev_sim::{OpenLoopPlant, Scenario};

use crate::FmuError;

/// What a variable stands for in the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Component `i` of the continuous state x = \[Y, Yd, theta\].
    State(usize),
    /// The time derivative of component `i` of x.
    Derivative(usize),
    /// The voltage on coil `i` \[V\].
    Voltage(usize),
    /// The drive's total force along body axis 1 \[N\].
    Thrust,
    /// Component 0..3 of a force on the load point, in the vehicle's axes \[N\].
    LoadForce(usize),
    /// The air gap of head `i` \[m\].
    AirGap(usize),
    /// The lateral offset of head `i` \[m\].
    LateralOffset(usize),
    /// The coil current of head `i` \[A\].
    Current(usize),
    /// The forward speed \[m/s\].
    Speed,
    /// A coordinate of the vehicle's pose: x, y, z \[m\], alpha, beta, gamma \[rad\] (0..6).
    Pose(usize),
    /// Column `i` of the closed loop's recorded row.
    Column(usize),
    /// The independent variable, time \[s\] (FMI 3 lists it).
    Time,
    /// Event indicator `i` (FMI 3 makes them variables).
    EventIndicator(usize),
    /// A tunable parameter, `i` in [`Variables::parameters`].
    Parameter(usize),
}

/// FMI's causality of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set before initialisation, fixed after.
    Parameter,
    /// Set by the importer at any time.
    Input,
    /// Computed, for the importer.
    Output,
    /// Computed, for inspection (states and their derivatives).
    Local,
    /// The independent variable (time, in FMI 3).
    Independent,
}

/// The number type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    /// A real number (FMI 2 `Real`, FMI 3 `Float64`).
    Real,
    /// An integer (FMI 2 `Integer`, FMI 3 `Int64`): a parameter that is an integer in the
    /// scenario file.
    Integer,
}

/// One variable of the FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Its name (flat naming: `x`, `der(x)`, `voltage.front_left`, `/load/mass`).
    pub name: String,
    /// What it stands for.
    pub role: Role,
    /// Its causality.
    pub causality: Causality,
    /// Its number type.
    pub kind: Type,
    /// Its SI unit (empty for none).
    pub unit: &'static str,
    /// Its start value, if it has one.
    pub start: Option<f64>,
    /// A sentence for the model description.
    pub description: String,
}

/// A tunable parameter: where it goes when set.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// The load carried on the vehicle body: its mass \[kg\] (0: none).
    LoadMass,
    /// The load's mass centre in the vehicle's frame, component 0..3 \[m\].
    LoadPosition(usize),
    /// A number of the scenario file, at this JSON pointer.
    Scenario(String),
}

/// Every variable of an FMU of the plant, in value-reference order, with the parameters'
/// targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Variables {
    /// The variables; a value reference is an index.
    pub list: Vec<Variable>,
    /// The parameters' targets, indexed by [`Role::Parameter`].
    pub parameters: Vec<Target>,
    /// Number of components of x.
    pub states: usize,
    /// Number of heads.
    pub heads: usize,
}

const POSE: [(&str, &str); 6] = [
    ("position.x", "m"),
    ("position.y", "m"),
    ("position.z", "m"),
    ("attitude.alpha", "rad"),
    ("attitude.beta", "rad"),
    ("attitude.gamma", "rad"),
];

/// The layout of a plant's state: `coordinates` coordinates (and as many rates), then the
/// current linkages up to `vehicle`, then on flexible spans `modal` modal coordinates and
/// their rates: deflections \[m\] per unit sine on simply supported spans; on continuous
/// `girders`, whose modes are at unit modal mass, in m kg^(1/2), which the units here leave
/// unnamed.
#[derive(Debug, Clone, Copy)]
struct Layout {
    coordinates: usize,
    vehicle: usize,
    modal: usize,
    girders: bool,
}

impl Layout {
    /// The unit of state component `i`: a joint is prismatic or revolute, so only the six of
    /// the vehicle are known here.
    fn state_unit(self, i: usize) -> &'static str {
        let c = self.coordinates;
        match i {
            _ if i < 3 => "m",
            _ if i < 6 => "rad",
            _ if i < c => "",
            _ if i < c + 3 => "m/s",
            _ if i < c + 6 => "rad/s",
            _ if i < 2 * c => "",
            _ if i < self.vehicle => "A",
            _ if self.girders => "",
            _ if i < self.vehicle + self.modal => "m",
            _ => "m/s",
        }
    }

    /// The unit of the time derivative of state component `i`.
    fn derivative_unit(self, i: usize) -> &'static str {
        match self.state_unit(i) {
            "m" => "m/s",
            "m/s" => "m/s2",
            "rad" => "rad/s",
            "rad/s" => "rad/s2",
            "A" => "A/s",
            _ => "",
        }
    }
}

impl Variables {
    /// The variables of the plant FMU of `scenario`, whose plant is `plant`.
    pub fn of_plant(scenario: &Scenario, plant: &OpenLoopPlant) -> Variables {
        let names = plant.state_names();
        let heads = plant.head_names();
        let vehicle = plant.vehicle_states();
        let layout = Layout {
            coordinates: plant.coordinate_count(),
            vehicle,
            modal: (plant.state_dimension() - vehicle) / 2,
            girders: plant.plant().spans().is_some_and(|s| s.is_continuous()),
        };
        let mut list = Vec::new();
        let mut push = |name: String, role, causality, unit, start, description: String| {
            list.push(Variable {
                name,
                role,
                causality,
                kind: Type::Real,
                unit,
                start,
                description,
            })
        };
        for (i, name) in names.iter().enumerate() {
            push(
                name.clone(),
                Role::State(i),
                Causality::Local,
                layout.state_unit(i),
                Some(plant.start_state()[i]),
                format!("state {name}"),
            );
        }
        for (i, name) in names.iter().enumerate() {
            push(
                format!("der({name})"),
                Role::Derivative(i),
                Causality::Local,
                layout.derivative_unit(i),
                None,
                format!("time derivative of {name}"),
            );
        }
        for (i, head) in heads.iter().enumerate() {
            push(
                format!("voltage.{head}"),
                Role::Voltage(i),
                Causality::Input,
                "V",
                Some(plant.start_voltages()[i]),
                format!("voltage on the coil of support magnet {head}"),
            );
        }
        push(
            "thrust".into(),
            Role::Thrust,
            Causality::Input,
            "N",
            Some(0.0),
            "the drive's total force along body axis 1, shared by the motors".into(),
        );
        // A force on the load where the vehicle body's heads and motors can carry it.
        if plant.load_force_distribution(&nalgebra::Vector3::zeros()).is_some() {
            for (i, axis) in ["x", "y", "z"].iter().enumerate() {
                push(
                    format!("load_force.{axis}"),
                    Role::LoadForce(i),
                    Causality::Input,
                    "N",
                    Some(0.0),
                    format!(
                        "component {} of a force on the load point (load.x/y/z), in the \
                         vehicle's axes",
                        i + 1
                    ),
                );
            }
        }
        for (i, head) in heads.iter().enumerate() {
            push(
                format!("air_gap.{head}"),
                Role::AirGap(i),
                Causality::Output,
                "m",
                None,
                format!("air gap of {head} as its gap sensor sees it"),
            );
        }
        for (i, head) in heads.iter().enumerate() {
            push(
                format!("lateral_offset.{head}"),
                Role::LateralOffset(i),
                Causality::Output,
                "m",
                None,
                format!("lateral offset of {head} from its rail's centre"),
            );
        }
        for (i, head) in heads.iter().enumerate() {
            push(
                format!("current.{head}"),
                Role::Current(i),
                Causality::Output,
                "A",
                None,
                format!("coil current of {head}"),
            );
        }
        push(
            "speed".into(),
            Role::Speed,
            Causality::Output,
            "m/s",
            None,
            "forward speed of O along body axis 1".into(),
        );
        for (i, (name, unit)) in POSE.iter().enumerate() {
            push(
                name.to_string(),
                Role::Pose(i),
                Causality::Output,
                unit,
                None,
                format!("the vehicle's {}", &name[name.find('.').unwrap() + 1..]),
            );
        }
        let mut parameters = vec![
            Target::LoadMass,
            Target::LoadPosition(0),
            Target::LoadPosition(1),
            Target::LoadPosition(2),
        ];
        for (i, (name, description)) in [
            ("load.mass", "mass of a load on the vehicle body (0: none)"),
            ("load.x", "the load's mass centre in the vehicle's frame, axis 1"),
            ("load.y", "the load's mass centre in the vehicle's frame, axis 2"),
            ("load.z", "the load's mass centre in the vehicle's frame, axis 3"),
        ]
        .iter()
        .enumerate()
        {
            let unit = if i == 0 { "kg" } else { "m" };
            push(
                name.to_string(),
                Role::Parameter(i),
                Causality::Parameter,
                unit,
                Some(0.0),
                description.to_string(),
            );
        }
        let mut numbers = Vec::new();
        let json = scenario.to_value();
        scenario_numbers(json, &mut String::new(), false, &mut numbers);
        // The model errors of a table magnet, which a study sweeps, also where the file leaves
        // them at their default (a perfect model, 1).
        if json["magnet"]["model"] == "hybrid" {
            for key in ["force_scale", "flux_linkage_scale", "resistance_scale"] {
                if json["magnet"].get(key).is_none() {
                    numbers.push((format!("/magnet/{key}"), 1.0, false));
                }
            }
        }
        for (pointer, value, integer) in numbers {
            let i = parameters.len();
            parameters.push(Target::Scenario(pointer.clone()));
            list.push(Variable {
                description: format!("the scenario's `{pointer}`"),
                name: pointer,
                role: Role::Parameter(i),
                causality: Causality::Parameter,
                kind: if integer { Type::Integer } else { Type::Real },
                unit: "",
                start: Some(value),
            });
        }
        Variables { list, parameters, states: names.len(), heads: heads.len() }
    }

    /// The variables of the closed-loop FMU of `scenario`: every column of the run's record
    /// (but time) as an output, every number of the scenario file (the timeline's too) as a
    /// parameter.
    pub fn of_closed_loop(
        scenario: &Scenario,
        columns: &[String],
        units: &[&'static str],
    ) -> Variables {
        let mut list = Vec::new();
        for (i, (name, unit)) in columns.iter().zip(units).enumerate().skip(1) {
            list.push(Variable {
                name: name.clone(),
                role: Role::Column(i),
                causality: Causality::Output,
                kind: Type::Real,
                unit,
                start: None,
                description: format!("the run's column `{name}` at the last communication point"),
            });
        }
        let mut numbers = Vec::new();
        scenario_numbers(scenario.to_value(), &mut String::new(), true, &mut numbers);
        let mut parameters = Vec::new();
        for (pointer, value, integer) in numbers {
            let i = parameters.len();
            parameters.push(Target::Scenario(pointer.clone()));
            list.push(Variable {
                description: format!("the scenario's `{pointer}`"),
                name: pointer,
                role: Role::Parameter(i),
                causality: Causality::Parameter,
                kind: if integer { Type::Integer } else { Type::Real },
                unit: "",
                start: Some(value),
            });
        }
        Variables { list, parameters, states: 0, heads: 0 }
    }

    /// Appends what FMI 3 has as variables and FMI 2 has not: the time and the event
    /// indicators (named `event_indicator.NAME`).
    pub fn add_fmi3_variables(&mut self, event_indicators: &[String]) {
        self.list.push(Variable {
            name: "time".into(),
            role: Role::Time,
            causality: Causality::Independent,
            kind: Type::Real,
            unit: "s",
            start: None,
            description: "time".into(),
        });
        for (i, name) in event_indicators.iter().enumerate() {
            self.list.push(Variable {
                name: format!("event_indicator.{name}"),
                role: Role::EventIndicator(i),
                causality: Causality::Local,
                kind: Type::Real,
                unit: "",
                start: None,
                description: format!("event indicator {name}: positive while the contact holds"),
            });
        }
    }

    /// The variable of value reference `reference`, or the error that there is none.
    pub(crate) fn get(&self, reference: u32) -> Result<&Variable, FmuError> {
        self.list
            .get(reference as usize)
            .ok_or_else(|| FmuError::error(format!("no variable has value reference {reference}")))
    }

    /// As [`Variables::get`], and the error that it is not of number type `kind` (a get or set
    /// of the wrong type).
    pub(crate) fn typed(&self, reference: u32, kind: Type) -> Result<&Variable, FmuError> {
        let variable = self.get(reference)?;
        if variable.kind == kind {
            Ok(variable)
        } else {
            let what = match kind {
                Type::Real => "a real",
                Type::Integer => "an integer",
            };
            Err(FmuError::error(format!("`{}` is not {what} variable", variable.name)))
        }
    }

    /// The value reference of the variable named `name`.
    pub fn reference(&self, name: &str) -> Option<u32> {
        self.list.iter().position(|v| v.name == name).map(|i| i as u32)
    }

    /// The value reference of the variable of `role`.
    pub fn reference_of(&self, role: Role) -> Option<u32> {
        self.list.iter().position(|v| v.role == role).map(|i| i as u32)
    }
}

/// Every number of a scenario's JSON, by JSON pointer, with whether it is an integer; the
/// timeline's events only `with_timeline` (the plant has none).
fn scenario_numbers(
    value: &serde_json::Value,
    pointer: &mut String,
    with_timeline: bool,
    out: &mut Vec<(String, f64, bool)>,
) {
    let escape = |key: &str| key.replace('~', "~0").replace('/', "~1");
    match value {
        serde_json::Value::Number(n) => {
            // An integer parameter where FMI 2's 32-bit Integer holds it; else a real one.
            let integer = n.as_i64().is_some_and(|i| i32::try_from(i).is_ok());
            out.push((pointer.clone(), n.as_f64().unwrap_or(0.0), integer));
        }
        serde_json::Value::Object(map) => {
            for (key, v) in map {
                if pointer.is_empty() && key == "timeline" && !with_timeline {
                    continue;
                }
                let len = pointer.len();
                pointer.push('/');
                pointer.push_str(&escape(key));
                scenario_numbers(v, pointer, with_timeline, out);
                pointer.truncate(len);
            }
        }
        serde_json::Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                let len = pointer.len();
                pointer.push_str(&format!("/{i}"));
                scenario_numbers(v, pointer, with_timeline, out);
                pointer.truncate(len);
            }
        }
        _ => {}
    }
}

/// `scenario` with the values of its file's parameters written in (by their JSON pointers),
/// checked again as a file of that content would be.
pub(crate) fn edited_scenario(
    scenario: &Scenario,
    variables: &Variables,
    parameters: &[f64],
) -> Result<Scenario, FmuError> {
    let edits: Vec<(&str, f64, bool)> = variables
        .list
        .iter()
        .filter_map(|v| match v.role {
            Role::Parameter(i) => match &variables.parameters[i] {
                Target::Scenario(pointer) => {
                    Some((pointer.as_str(), parameters[i], v.kind == Type::Integer))
                }
                _ => None,
            },
            _ => None,
        })
        .collect();
    scenario
        .edited(|json| {
            for (pointer, value, integer) in &edits {
                set_pointer(json, pointer, *value, *integer);
            }
        })
        .map_err(|e| FmuError::error(e.to_string()))
}

/// Writes `value` at `pointer` in `json`, creating the last key in its object if missing; an
/// integer parameter as an integer.
fn set_pointer(json: &mut serde_json::Value, pointer: &str, value: f64, integer: bool) {
    let number =
        if integer { serde_json::json!(value.round() as i64) } else { serde_json::json!(value) };
    if let Some(slot) = json.pointer_mut(pointer) {
        *slot = number;
        return;
    }
    if let Some((parent, key)) = pointer.rsplit_once('/') {
        if let Some(serde_json::Value::Object(map)) = json.pointer_mut(parent) {
            map.insert(key.replace("~1", "/").replace("~0", "~"), number);
        }
    }
}
