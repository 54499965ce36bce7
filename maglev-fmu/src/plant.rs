//! One instance of the plant FMU: the model behind the FMI calls, in safe Rust. The C
//! functions of `maglev-fmu-abi` check their pointers and call these methods.

use std::path::Path;

use maglev_sim::{
    dynamics::Load, plant::track::Contact, OpenLoopPlant, PlantOutputs, Scenario, SimError,
    EVENT_INDICATORS_PER_HEAD,
};
use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::model::{FmiVersion, Interface, Mode, Model};
use crate::variables::{edited_scenario, Causality, Role, Target, Type, Variables};
use crate::FmuError;

/// The file in an FMU's resources folder that holds its scenario.
pub const SCENARIO_FILE: &str = "scenario.json";

/// The plant FMU's model: a scenario's [`OpenLoopPlant`] with the values the importer set.
pub struct PlantFmu {
    /// The scenario as exported (reset goes back to it).
    original: Scenario,
    /// The scenario with the parameters applied.
    scenario: Scenario,
    variables: Variables,
    plant: OpenLoopPlant,
    interface: Interface,
    fmi: FmiVersion,
    mode: Mode,
    time: f64,
    x: Vec<f64>,
    /// States whose start value the importer set (the others start at the scenario's start).
    state_given: Vec<bool>,
    /// The voltages, then the thrust.
    inputs: Vec<f64>,
    parameters: Vec<f64>,
    /// Parameters of the scenario file set since the plant was built.
    scenario_changed: bool,
    /// The inertia of a load per kilogram (the first load event's, scaled by mass), about its
    /// mass centre \[m^2\].
    load_inertia_per_kg: Matrix3<f64>,
    /// Per value reference: its position among the outputs, if it is one (the row of the
    /// whole Jacobian after the derivatives).
    output_index: Vec<Option<usize>>,
    /// D of `OpenLoopPlant::load_force_distribution` at the load point, where the model has
    /// the load-force inputs; set with the load.
    load_force_map: Option<DMatrix<f64>>,
    cache: Cache,
}

/// What has been computed at the current time, state and inputs.
#[derive(Default)]
struct Cache {
    rates: Option<Vec<f64>>,
    outputs: Option<PlantOutputs>,
    jacobian: Option<DMatrix<f64>>,
}

/// An instance's state, for `getFMUstate` / `setFMUstate` and their serialised form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// `plant` or `closed-loop`: a state is restored only into its own kind of model.
    #[serde(default)]
    pub(crate) kind: String,
    pub(crate) time: f64,
    x: Vec<f64>,
    state_given: Vec<bool>,
    inputs: Vec<f64>,
    pub(crate) parameters: Vec<f64>,
    /// Per head: 0 free, 1 on the lower stop, 2 on the upper.
    contacts: Vec<u8>,
    pub(crate) mode: u8,
}

impl Snapshot {
    /// The state of a closed loop: its time, parameters and mode; the run is replayed to it.
    pub(crate) fn of_closed_loop(time: f64, parameters: Vec<f64>, mode: u8) -> Snapshot {
        Snapshot {
            kind: "closed-loop".into(),
            time,
            x: Vec::new(),
            state_given: Vec::new(),
            inputs: Vec::new(),
            parameters,
            contacts: Vec::new(),
            mode,
        }
    }

    /// The snapshot as bytes (JSON: readable, and stable across builds of the same model).
    pub fn to_bytes(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("a snapshot serialises")
    }

    /// A snapshot from [`Snapshot::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Snapshot, FmuError> {
        serde_json::from_slice(bytes)
            .map_err(|e| FmuError::error(format!("not a serialised state of this FMU: {e}")))
    }
}

pub(crate) const MODES: [Mode; 6] = [
    Mode::Instantiated,
    Mode::Initialization,
    Mode::Event,
    Mode::ContinuousTime,
    Mode::Step,
    Mode::Terminated,
];

fn contact_code(c: Contact) -> u8 {
    match c {
        Contact::None => 0,
        Contact::Lower => 1,
        Contact::Upper => 2,
    }
}

fn sim_error(e: SimError) -> FmuError {
    FmuError::discard(e.to_string())
}

/// The instance `fmi2Instantiate` makes: the FMU's resources at the URI `resource_location`
/// (`file:///...`, percent-encoded; FMI 3 gives a path, which is taken as it is), checked
/// against the model description's `guid` (FMI 3's instantiation token); the plant or the
/// closed loop, as the export wrote in `resources/maglev-fmu.json`.
pub fn instantiate(
    resource_location: &str,
    guid: &str,
    interface: Interface,
) -> Result<Box<dyn Model>, FmuError> {
    let resources = if resource_location.starts_with("file:") {
        resource_folder(resource_location)?
    } else {
        std::path::PathBuf::from(resource_location)
    };
    let path = resources.join(crate::MODEL_FILE);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| FmuError::error(format!("{}: {e}", path.display())))?;
    let model: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| FmuError::error(format!("{}: {e}", path.display())))?;
    let own = model["guid"].as_str().unwrap_or("");
    if own != guid {
        return Err(FmuError::error(format!(
            "the GUID `{guid}` is not this FMU's `{own}` (the model description of another \
             export?)"
        )));
    }
    let fmi = match model["fmi"].as_str() {
        Some("3.0") => FmiVersion::Three,
        _ => FmiVersion::Two,
    };
    match (model["model"].as_str(), interface) {
        (Some("plant"), _) => Ok(Box::new(PlantFmu::from_resources(&resources, interface, fmi)?)),
        (Some("closed-loop"), Interface::CoSimulation) => {
            Ok(Box::new(crate::ClosedLoopFmu::from_resources(&resources, fmi)?))
        }
        (Some("closed-loop"), Interface::ModelExchange) => Err(FmuError::error(
            "the closed-loop FMU is Co-Simulation only: its controllers are sampled",
        )),
        (other, _) => Err(FmuError::error(format!("{}: unknown model {other:?}", path.display()))),
    }
}

/// The folder of a resource location URI: `file:///a/b`, `file:/a/b` or
/// `file://localhost/a/b`, percent-encoded.
pub fn resource_folder(uri: &str) -> Result<std::path::PathBuf, FmuError> {
    let rest = uri
        .strip_prefix("file://localhost")
        .or_else(|| uri.strip_prefix("file://"))
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| FmuError::error(format!("resource location `{uri}` is not a file URI")))?;
    let bytes = rest.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(high), Some(low)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                decoded.push((high * 16 + low) as u8);
                i += 3;
                continue;
            }
        }
        decoded.push(bytes[i]);
        i += 1;
    }
    let path = String::from_utf8(decoded)
        .map_err(|_| FmuError::error(format!("resource location `{uri}` is not UTF-8")))?;
    Ok(std::path::PathBuf::from(path))
}

impl PlantFmu {
    /// The instance of the FMU whose resources folder is `resources` (its scenario file with
    /// the geometry and table it names).
    pub fn from_resources(
        resources: &Path,
        interface: Interface,
        fmi: FmiVersion,
    ) -> Result<PlantFmu, FmuError> {
        let file = resources.join(SCENARIO_FILE);
        let scenario = Scenario::read(&file).map_err(|e| FmuError::error(e.to_string()))?;
        PlantFmu::new(scenario, interface, fmi)
    }

    /// The instance of the plant of `scenario`, with the variables of version `fmi` of the
    /// standard.
    pub fn new(
        scenario: Scenario,
        interface: Interface,
        fmi: FmiVersion,
    ) -> Result<PlantFmu, FmuError> {
        let plant = OpenLoopPlant::new(&scenario).map_err(|e| FmuError::error(e.to_string()))?;
        let mut variables = Variables::of_plant(&scenario, &plant);
        if fmi == FmiVersion::Three {
            let names: Vec<String> = plant
                .head_names()
                .iter()
                .flat_map(|h| [format!("{h}.lower_stop"), format!("{h}.upper_stop")])
                .collect();
            variables.add_fmi3_variables(&names);
        }
        let parameters = variables
            .parameters
            .iter()
            .enumerate()
            .map(|(i, _)| {
                let r = variables.reference_of(Role::Parameter(i)).expect("every parameter");
                variables.list[r as usize].start.unwrap_or(0.0)
            })
            .collect();
        let mut inputs: Vec<f64> = plant.start_voltages().to_vec();
        inputs.push(0.0);
        let load_force = variables.reference_of(Role::LoadForce(0)).is_some();
        if load_force {
            inputs.extend([0.0; 3]);
        }
        // At the load point's start (O) until the parameters are applied.
        let load_force_map =
            load_force.then(|| plant.load_force_distribution(&Vector3::zeros())).flatten();
        let load_inertia_per_kg = first_load_inertia(&scenario);
        let mut outputs = 0;
        let output_index = variables
            .list
            .iter()
            .map(|v| {
                (v.causality == Causality::Output).then(|| {
                    outputs += 1;
                    outputs - 1
                })
            })
            .collect();
        Ok(PlantFmu {
            x: plant.start_state().to_vec(),
            state_given: vec![false; variables.states],
            inputs,
            parameters,
            scenario_changed: false,
            load_inertia_per_kg,
            output_index,
            load_force_map,
            original: scenario.clone(),
            scenario,
            variables,
            plant,
            interface,
            fmi,
            mode: Mode::Instantiated,
            time: 0.0,
            cache: Cache::default(),
        })
    }

    /// The scenario's largest integration step \[s\] (a co-simulation step is cut into
    /// steps of at most this).
    pub fn max_step(&self) -> f64 {
        self.plant.max_step()
    }

    fn invalidate(&mut self) {
        self.cache = Cache::default();
    }

    /// What the values set before initialisation ends make of the model: the plant built
    /// again if a number of the scenario changed, the load, the states not set at the start,
    /// the inputs, the stops' contacts as the state presses them. Done when initialisation
    /// ends, and before a value is computed in initialisation mode (an importer reads the
    /// initial unknowns there).
    fn apply_parameters(&mut self) -> Result<(), FmuError> {
        if self.scenario_changed {
            let edited = edited_scenario(&self.original, &self.variables, &self.parameters)?;
            let plant = OpenLoopPlant::new(&edited).map_err(|e| FmuError::error(e.to_string()))?;
            if plant.state_dimension() != self.variables.states {
                return Err(FmuError::error(
                    "the parameters changed the number of states; export the FMU again",
                ));
            }
            self.plant = plant;
            self.scenario = edited;
            self.scenario_changed = false;
        }
        self.apply_load()?;
        for (i, given) in self.state_given.iter().enumerate() {
            if !given {
                self.x[i] = self.plant.start_state()[i];
            }
        }
        self.apply_inputs();
        self.plant.settle_contacts(&self.x);
        self.invalidate();
        Ok(())
    }

    /// Puts the load of the `load.*` parameters on the vehicle body.
    fn apply_load(&mut self) -> Result<(), FmuError> {
        let load_mass = self.parameter(Target::LoadMass);
        if !(load_mass >= 0.0) || !load_mass.is_finite() {
            return Err(FmuError::error(format!(
                "parameter `load.mass`: must be >= 0 kg and finite, found {load_mass}"
            )));
        }
        let position = Vector3::from_fn(|i, _| self.parameter(Target::LoadPosition(i)));
        if position.iter().any(|p| !p.is_finite()) {
            return Err(FmuError::error("parameters `load.x/y/z`: must be finite"));
        }
        let load =
            Load { mass: load_mass, position, inertia: self.load_inertia_per_kg * load_mass };
        self.plant.set_load((load_mass > 0.0).then_some(&load));
        // The load force's spread over the points, for this load point (fixed once initialised).
        if self.variables.reference_of(Role::LoadForce(0)).is_some() {
            self.load_force_map = self.plant.load_force_distribution(&position);
        }
        Ok(())
    }

    /// In initialisation mode, the values set so far applied before anything is computed.
    fn ready(&mut self) -> Result<(), FmuError> {
        if self.mode == Mode::Initialization {
            self.apply_parameters()?;
        }
        Ok(())
    }

    fn parameter(&self, target: Target) -> f64 {
        let i = self.variables.parameters.iter().position(|t| *t == target).expect("a parameter");
        self.parameters[i]
    }

    fn apply_inputs(&mut self) {
        let heads = self.variables.heads;
        self.plant.set_voltages(&self.inputs[..heads]);
        self.plant.set_thrust(self.inputs[heads]);
        if let (Some(force), Some(d)) =
            (self.inputs.get(heads + 1..heads + 4), &self.load_force_map)
        {
            self.plant.spread_load_force(d, &Vector3::from_column_slice(force));
        }
    }

    fn set_value(&mut self, reference: u32, value: f64) -> Result<(), FmuError> {
        if self.mode == Mode::Terminated {
            return Err(FmuError::error("no value may be set once terminated"));
        }
        let variable = self.variables.get(reference)?.clone();
        let before_start = matches!(self.mode, Mode::Instantiated | Mode::Initialization);
        if !value.is_finite() {
            return Err(FmuError::error(format!("`{}`: {value} is not finite", variable.name)));
        }
        match variable.role {
            Role::Parameter(i) if before_start => {
                if self.parameters[i] != value {
                    self.parameters[i] = value;
                    if matches!(self.variables.parameters[i], Target::Scenario(_)) {
                        self.scenario_changed = true;
                    }
                }
            }
            Role::State(i) if before_start => {
                self.x[i] = value;
                self.state_given[i] = true;
            }
            Role::Voltage(i) => self.inputs[i] = value,
            Role::Thrust => self.inputs[self.variables.heads] = value,
            Role::LoadForce(i) => self.inputs[self.variables.heads + 1 + i] = value,
            _ => {
                return Err(FmuError::error(format!(
                    "`{}` cannot be set in {:?} mode",
                    variable.name, self.mode
                )))
            }
        }
        if !before_start {
            self.apply_inputs();
        }
        self.invalidate();
        Ok(())
    }

    fn rates(&mut self) -> Result<&[f64], FmuError> {
        if self.cache.rates.is_none() {
            let mut dx = vec![0.0; self.x.len()];
            self.plant.derivative(self.time, &self.x, &mut dx).map_err(sim_error)?;
            self.cache.rates = Some(dx);
        }
        Ok(self.cache.rates.as_deref().expect("just computed"))
    }

    fn outputs(&mut self) -> Result<&PlantOutputs, FmuError> {
        if self.cache.outputs.is_none() {
            let outputs = self.plant.outputs(self.time, &self.x).map_err(sim_error)?;
            self.cache.outputs = Some(outputs);
        }
        Ok(self.cache.outputs.as_ref().expect("just computed"))
    }

    fn check_length(&self, found: usize, what: &str) -> Result<(), FmuError> {
        let n =
            if what == "event indicators" { self.event_indicator_count() } else { self.x.len() };
        if found == n {
            Ok(())
        } else {
            Err(FmuError::error(format!("{n} {what} in this model, the call gave {found}")))
        }
    }

    /// The number of outputs in the Jacobian's rows after the derivatives.
    fn output_roles(&self) -> Vec<Role> {
        self.variables
            .list
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .map(|v| v.role)
            .collect()
    }

    /// The whole Jacobian at the current point: rows the derivatives then the outputs (in
    /// value-reference order), columns the states then the inputs (voltages, thrust).
    fn jacobian(&mut self) -> Result<&DMatrix<f64>, FmuError> {
        if self.cache.jacobian.is_none() {
            let j = self.plant.jacobian(self.time, &self.x).map_err(sim_error)?;
            let (n, heads) = (self.x.len(), self.variables.heads);
            let outputs = self.output_roles();
            let turns = self.plant.turns();
            let theta = 2 * self.plant.coordinate_count();
            let inputs = self.inputs.len();
            let mut whole = DMatrix::zeros(n + outputs.len(), n + inputs);
            whole.view_mut((0, 0), (n, n)).copy_from(&j.a);
            whole.view_mut((0, n), (n, heads)).copy_from(&j.b);
            whole.view_mut((0, n + heads), (n, 1)).copy_from(&j.thrust);
            if inputs > heads + 1 {
                // The accelerations by the load force: by the point forces it is spread over.
                let nc = self.plant.coordinate_count();
                let points = self.plant.load_force_points();
                // The inputs exist only where the points carry a force (Variables::of_plant).
                let d = self.load_force_map.as_ref().expect("set with the load");
                let columns: Vec<usize> =
                    points.iter().flat_map(|p| [3 * p, 3 * p + 1, 3 * p + 2]).collect();
                let by_point_forces = j.accelerations_by_point_forces.select_columns(&columns);
                whole.view_mut((nc, n + heads + 1), (nc, 3)).copy_from(&(by_point_forces * d));
            }
            for (k, role) in outputs.iter().enumerate() {
                let mut row = whole.view_mut((n + k, 0), (1, n));
                match *role {
                    Role::AirGap(i) => row.copy_from(&j.c.row(i)),
                    Role::LateralOffset(i) => row.copy_from(&j.lateral_offsets.row(i)),
                    Role::Current(i) => row[theta + i] = 1.0 / turns,
                    Role::Speed => row.copy_from(&j.speed),
                    Role::Pose(i) => row[i] = 1.0,
                    _ => unreachable!("outputs only"),
                }
            }
            self.cache.jacobian = Some(whole);
        }
        Ok(self.cache.jacobian.as_ref().expect("just computed"))
    }

    /// The row of the whole Jacobian of an unknown (a derivative or an output), if it is one.
    fn unknown_row(&self, reference: u32) -> Option<usize> {
        let role = self.variables.list.get(reference as usize)?.role;
        let n = self.x.len();
        match role {
            Role::Derivative(i) => Some(i),
            _ => self.output_index[reference as usize].map(|k| n + k),
        }
    }

    /// The column of the whole Jacobian of a known (a state or an input), if it is one.
    fn known_column(&self, reference: u32) -> Option<usize> {
        let n = self.x.len();
        match self.variables.list.get(reference as usize)?.role {
            Role::State(i) => Some(i),
            Role::Voltage(i) => Some(n + i),
            Role::Thrust => Some(n + self.variables.heads),
            Role::LoadForce(i) => Some(n + self.variables.heads + 1 + i),
            _ => None,
        }
    }

    /// Ok if every unknown is a derivative or an output and every known a state or an input;
    /// else the error naming the first that is not.
    fn check_unknowns_and_knowns(&self, unknowns: &[u32], knowns: &[u32]) -> Result<(), FmuError> {
        let name = |r: u32| {
            self.variables.list.get(r as usize).map_or(format!("#{r}"), |v| v.name.clone())
        };
        if let Some(&r) = unknowns.iter().find(|&&r| self.unknown_row(r).is_none()) {
            return Err(FmuError::error(format!(
                "the derivative of `{}`: not a state derivative or an output",
                name(r)
            )));
        }
        if let Some(&r) = knowns.iter().find(|&&r| self.known_column(r).is_none()) {
            return Err(FmuError::error(format!(
                "a derivative by `{}`: not a state or an input",
                name(r)
            )));
        }
        Ok(())
    }

    /// The mode and contacts of a snapshot of this model, or why it is not one.
    fn parse_snapshot(&self, snapshot: &Snapshot) -> Result<(Mode, Vec<Contact>), FmuError> {
        let fits = snapshot.kind == self.kind()
            && snapshot.x.len() == self.x.len()
            && snapshot.inputs.len() == self.inputs.len()
            && snapshot.parameters.len() == self.parameters.len()
            && snapshot.contacts.len() == self.variables.heads
            && snapshot.state_given.len() == self.x.len();
        let mode = MODES.get(snapshot.mode as usize).copied();
        let contacts: Option<Vec<Contact>> = snapshot
            .contacts
            .iter()
            .map(|c| match c {
                0 => Some(Contact::None),
                1 => Some(Contact::Lower),
                2 => Some(Contact::Upper),
                _ => None,
            })
            .collect();
        let (Some(mode), Some(contacts), true) = (mode, contacts, fits) else {
            return Err(FmuError::error("the state is not of this FMU"));
        };
        let scenario_parameters_differ = self
            .variables
            .parameters
            .iter()
            .zip(self.parameters.iter().zip(&snapshot.parameters))
            .any(|(t, (a, b))| matches!(t, Target::Scenario(_)) && a != b);
        if scenario_parameters_differ {
            return Err(FmuError::error(
                "the state was saved with other scenario parameters than this instance's",
            ));
        }
        Ok((mode, contacts))
    }

    /// The structure of the Jacobian: for each derivative and output, the value references
    /// of the states and inputs it depends on, from the exact Jacobian's entries that are not
    /// zero at the start state and at three states about it (Y' = Yd exactly), a row that
    /// depends on one coordinate (or rate) at those states taken to depend on all of them.
    pub fn dependencies(&mut self) -> Vec<(u32, Vec<u32>)> {
        let nc = self.plant.coordinate_count();
        // On flexible spans: the spans' states after the vehicle's, q then qd.
        let (n, vehicle) = (self.x.len(), self.plant.vehicle_states());
        let modal = (n - vehicle) / 2;
        let start = self.x.clone();
        let mut pattern: Option<DMatrix<bool>> = None;
        for k in 0..4 {
            let mut x = start.clone();
            for (i, v) in x.iter_mut().enumerate().skip(3) {
                // Small, different for each component, so that no entry vanishes by symmetry.
                *v += 1e-4 * (k as f64) * (1.0 + 0.37 * i as f64).sin();
            }
            self.x.copy_from_slice(&x);
            self.invalidate();
            if let Ok(j) = self.jacobian() {
                let nonzero = j.map(|v| v != 0.0);
                pattern = Some(match pattern {
                    None => nonzero,
                    Some(p) => p.zip_map(&nonzero, |a, b| a || b),
                });
            }
        }
        self.x.copy_from_slice(&start);
        self.invalidate();
        let knowns: Vec<u32> = (0..self.variables.list.len() as u32)
            .filter(|&r| self.known_column(r).is_some())
            .collect();
        let mut result = Vec::new();
        for r in 0..self.variables.list.len() as u32 {
            let Some(row) = self.unknown_row(r) else { continue };
            let role = self.variables.list[r as usize].role;
            let depends: Vec<u32> = match role {
                Role::Derivative(i) if i < nc => {
                    self.variables.reference_of(Role::State(nc + i)).into_iter().collect()
                }
                // q' = qd.
                Role::Derivative(i) if (vehicle..vehicle + modal).contains(&i) => {
                    self.variables.reference_of(Role::State(i + modal)).into_iter().collect()
                }
                _ => {
                    // Whether the row depends on column c at some sampled state; and on the
                    // coordinates, or the rates, as a group: the guideway's bend, another
                    // contact or pose can bring in a coordinate or rate that is idle at the
                    // states sampled, so a row that has one has them all. On flexible spans
                    // a head moves from span to span: a row that reads the coordinates reads
                    // every span's states, and the spans' accelerations read every state.
                    let at = |c: usize| pattern.as_ref().is_none_or(|p| p[(row, c)]);
                    let span_row = matches!(role, Role::Derivative(i) if i >= vehicle + modal);
                    let coordinates = span_row || (0..nc).any(at);
                    let rates = span_row || (nc..2 * nc).any(at);
                    knowns
                        .iter()
                        .copied()
                        .filter(|&k| match self.known_column(k).expect("a known") {
                            c if c < nc => coordinates,
                            c if c < 2 * nc => rates,
                            c if c < vehicle => span_row || at(c),
                            c if c < n => span_row || coordinates || at(c),
                            c => at(c),
                        })
                        .collect()
                }
            };
            result.push((r, depends));
        }
        result
    }

    /// The scenario the instance runs (with the parameters applied once initialised).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
}

impl Model for PlantFmu {
    fn kind(&self) -> &'static str {
        "plant"
    }

    /// The variables.
    fn variables(&self) -> &Variables {
        &self.variables
    }

    /// The mode of the standard's state machine.
    fn mode(&self) -> Mode {
        self.mode
    }

    /// The interface this instance serves.
    fn interface(&self) -> Interface {
        self.interface
    }

    /// The time \[s\].
    fn time(&self) -> f64 {
        self.time
    }

    /// Number of continuous states.
    fn state_count(&self) -> usize {
        self.variables.states
    }

    /// Number of event indicators.
    fn event_indicator_count(&self) -> usize {
        EVENT_INDICATORS_PER_HEAD * self.variables.heads
    }

    /// The start time of the experiment \[s\].
    fn setup_experiment(&mut self, start_time: f64) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Instantiated], "setupExperiment")?;
        if !start_time.is_finite() {
            return Err(FmuError::error(format!("the start time {start_time} is not finite")));
        }
        self.time = start_time;
        Ok(())
    }

    /// Enters initialisation mode.
    fn enter_initialization(&mut self) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Instantiated], "enterInitializationMode")?;
        self.mode = Mode::Initialization;
        Ok(())
    }

    /// Leaves initialisation mode: the parameters take effect (the plant built again if a
    /// number of the scenario changed), the states not set start at the scenario's start,
    /// the stops' contacts follow from the state. Then event mode (Model Exchange) or step
    /// mode (Co-Simulation).
    fn exit_initialization(&mut self) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Initialization], "exitInitializationMode")?;
        self.apply_parameters()?;
        self.mode = match self.interface {
            Interface::ModelExchange => Mode::Event,
            Interface::CoSimulation => Mode::Step,
        };
        Ok(())
    }

    /// Ends the simulation.
    fn terminate(&mut self) -> Result<(), FmuError> {
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// Back to the state just after instantiation.
    fn reset(&mut self) -> Result<(), FmuError> {
        let fresh = PlantFmu::new(self.original.clone(), self.interface, self.fmi)?;
        *self = fresh;
        Ok(())
    }

    /// Sets a real variable: a parameter or a state's start value before initialisation
    /// ends, an input at any time.
    fn set_real(&mut self, reference: u32, value: f64) -> Result<(), FmuError> {
        self.variables.typed(reference, Type::Real)?;
        self.set_value(reference, value)
    }

    /// Sets an integer variable (an integer parameter of the scenario).
    fn set_integer(&mut self, reference: u32, value: i64) -> Result<(), FmuError> {
        self.variables.typed(reference, Type::Integer)?;
        self.set_value(reference, value as f64)
    }

    /// Reads an integer variable.
    fn get_integer(&mut self, reference: u32) -> Result<i64, FmuError> {
        let variable = self.variables.typed(reference, Type::Integer)?;
        let Role::Parameter(i) = variable.role else { unreachable!("integers are parameters") };
        Ok(self.parameters[i] as i64)
    }

    /// Reads a real variable at the current time, state and inputs.
    fn get_real(&mut self, reference: u32) -> Result<f64, FmuError> {
        self.ready()?;
        let variable = self.variables.typed(reference, Type::Real)?;
        Ok(match variable.role {
            Role::State(i) => self.x[i],
            Role::Derivative(i) => self.rates()?[i],
            Role::Voltage(i) => self.inputs[i],
            Role::Thrust => self.inputs[self.variables.heads],
            Role::LoadForce(i) => self.inputs[self.variables.heads + 1 + i],
            Role::AirGap(i) => self.outputs()?.air_gaps[i],
            Role::LateralOffset(i) => self.outputs()?.lateral_offsets[i],
            Role::Current(i) => self.outputs()?.currents[i],
            Role::Speed => self.outputs()?.speed,
            Role::Pose(i) => self.x[i],
            Role::Parameter(i) => self.parameters[i],
            Role::Time => self.time,
            Role::EventIndicator(i) => {
                let mut z = vec![0.0; self.event_indicator_count()];
                self.plant.event_indicators(&self.x, &mut z);
                z[i]
            }
            Role::Column(_) => unreachable!("the plant has no record columns"),
        })
    }

    /// Sets the time (Model Exchange) \[s\].
    fn set_time(&mut self, time: f64) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Event, Mode::ContinuousTime], "setTime")?;
        if !time.is_finite() {
            return Err(FmuError::error(format!("the time {time} is not finite")));
        }
        self.time = time;
        self.invalidate();
        Ok(())
    }

    /// Sets the continuous states (Model Exchange).
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), FmuError> {
        crate::model::require(
            self.mode,
            &[Mode::Event, Mode::ContinuousTime],
            "setContinuousStates",
        )?;
        self.check_length(x.len(), "continuous states")?;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let name = &self.variables.list[i].name;
            return Err(FmuError::discard(format!("state `{name}` is {} (not finite)", x[i])));
        }
        self.x.copy_from_slice(x);
        self.invalidate();
        Ok(())
    }

    /// The continuous states.
    fn continuous_states(&self, out: &mut [f64]) -> Result<(), FmuError> {
        self.check_length(out.len(), "continuous states")?;
        out.copy_from_slice(&self.x);
        Ok(())
    }

    /// The states' nominal sizes: 1 mm and 1 mrad for Y, 1 mm/s and 1 mrad/s for Yd (the
    /// scale of the air gap), 100 A for a current linkage, and on flexible spans 10 µm for a
    /// modal coordinate and 1 mm/s for its rate (a conveyor's simply supported span sags some
    /// tens of µm; a continuous girder's coordinates, at unit modal mass, run some times more).
    fn nominals(&self, out: &mut [f64]) -> Result<(), FmuError> {
        self.check_length(out.len(), "continuous states")?;
        let theta = 2 * self.plant.coordinate_count();
        let vehicle = self.plant.vehicle_states();
        let modal = (out.len() - vehicle) / 2;
        for (i, o) in out.iter_mut().enumerate() {
            *o = match i {
                _ if i < theta => 1e-3,
                _ if i < vehicle => 100.0,
                _ if i < vehicle + modal => 1e-5,
                _ => 1e-3,
            };
        }
        Ok(())
    }

    /// The derivatives of the continuous states.
    fn derivatives(&mut self, out: &mut [f64]) -> Result<(), FmuError> {
        self.check_length(out.len(), "continuous states")?;
        out.copy_from_slice(self.rates()?);
        Ok(())
    }

    /// The event indicators (module `OpenLoopPlant::event_indicators`).
    fn event_indicators(&mut self, out: &mut [f64]) -> Result<(), FmuError> {
        self.check_length(out.len(), "event indicators")?;
        self.plant.event_indicators(&self.x, out);
        Ok(())
    }

    /// Enters event mode (Model Exchange).
    fn enter_event_mode(&mut self) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::ContinuousTime, Mode::Event], "enterEventMode")?;
        self.mode = Mode::Event;
        Ok(())
    }

    /// Enters continuous-time mode (Model Exchange).
    fn enter_continuous_time_mode(&mut self) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Event], "enterContinuousTimeMode")?;
        self.mode = Mode::ContinuousTime;
        Ok(())
    }

    /// The discrete states at an event: the stops reached or left. True if one changed
    /// (the importer asks again until nothing does).
    fn new_discrete_states(&mut self) -> Result<bool, FmuError> {
        crate::model::require(self.mode, &[Mode::Event], "newDiscreteStates")?;
        let changed = self.plant.update_contacts(&self.x);
        self.invalidate();
        Ok(changed)
    }

    /// Co-Simulation: integrates from `time` over `step` with the inputs held.
    fn do_step(&mut self, time: f64, step: f64) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Step], "doStep")?;
        if !(step > 0.0) || !step.is_finite() {
            return Err(FmuError::error(format!("the step size must be positive, found {step}")));
        }
        if (time - self.time).abs() > 1e-9 * self.time.abs().max(1.0) {
            return Err(FmuError::error(format!(
                "doStep from t = {time} s, but the FMU is at t = {} s",
                self.time
            )));
        }
        let before = self.x.clone();
        let contacts = self.plant.contacts().to_vec();
        let result = self.plant.advance(self.time, &mut self.x, time + step);
        self.invalidate();
        match result {
            Ok(()) => {
                self.time = time + step;
                Ok(())
            }
            // Discarded: the instance stays at the start of the step (time, state, contacts).
            Err(e) => {
                self.x = before;
                self.plant.set_contacts(&contacts);
                Err(FmuError::discard(e.to_string()))
            }
        }
    }

    /// dv_unknown = J dv_known: the directional derivative of derivatives and outputs by
    /// states and inputs, exact (the plant's Jacobian from the CAS's derivatives).
    fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), FmuError> {
        if seed.len() != knowns.len() || out.len() != unknowns.len() {
            return Err(FmuError::error("directional derivative: lengths do not match"));
        }
        self.ready()?;
        self.check_unknowns_and_knowns(unknowns, knowns)?;
        self.jacobian()?;
        let j = self.cache.jacobian.as_ref().expect("just computed");
        // Checked above: every unknown has a row and every known a column.
        let row = |r: u32| self.unknown_row(r).unwrap_or(0);
        let column = |r: u32| self.known_column(r).unwrap_or(0);
        for (o, &u) in out.iter_mut().zip(unknowns) {
            let i = row(u);
            *o = knowns.iter().zip(seed).map(|(&k, s)| j[(i, column(k))] * s).sum();
        }
        Ok(())
    }

    /// Jᵀ applied to `seed` (one value per unknown), one value per known.
    fn adjoint_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), FmuError> {
        if seed.len() != unknowns.len() || out.len() != knowns.len() {
            return Err(FmuError::error("adjoint derivative: lengths do not match"));
        }
        self.ready()?;
        self.check_unknowns_and_knowns(unknowns, knowns)?;
        self.jacobian()?;
        let j = self.cache.jacobian.as_ref().expect("just computed");
        let row = |r: u32| self.unknown_row(r).unwrap_or(0);
        let column = |r: u32| self.known_column(r).unwrap_or(0);
        for (o, &k) in out.iter_mut().zip(knowns) {
            let c = column(k);
            *o = unknowns.iter().zip(seed).map(|(&u, s)| j[(row(u), c)] * s).sum();
        }
        Ok(())
    }

    /// The instance's state now.
    fn snapshot(&self) -> Result<Snapshot, FmuError> {
        Ok(Snapshot {
            kind: self.kind().to_string(),
            time: self.time,
            x: self.x.clone(),
            state_given: self.state_given.clone(),
            inputs: self.inputs.clone(),
            parameters: self.parameters.clone(),
            contacts: self.plant.contacts().iter().map(|&c| contact_code(c)).collect(),
            mode: MODES.iter().position(|m| *m == self.mode).unwrap_or(0) as u8,
        })
    }

    /// Goes back to a state from [`Model::snapshot`] (of an instance of the same FMU).
    fn check_snapshot(&self, snapshot: &Snapshot) -> Result<(), FmuError> {
        self.parse_snapshot(snapshot).map(|_| ())
    }

    fn restore(&mut self, snapshot: &Snapshot) -> Result<(), FmuError> {
        let (mode, contacts) = self.parse_snapshot(snapshot)?;
        self.time = snapshot.time;
        self.x.clone_from(&snapshot.x);
        self.state_given.clone_from(&snapshot.state_given);
        self.inputs.clone_from(&snapshot.inputs);
        self.parameters.clone_from(&snapshot.parameters);
        // A state of the other interface's instance continues in this one's mode.
        self.mode = match (mode, self.interface) {
            (Mode::Event | Mode::ContinuousTime, Interface::CoSimulation) => Mode::Step,
            (Mode::Step, Interface::ModelExchange) => Mode::Event,
            (mode, _) => mode,
        };
        self.apply_load()?;
        self.apply_inputs();
        self.plant.set_contacts(&contacts);
        self.invalidate();
        Ok(())
    }
}

/// The inertia per kilogram of the scenario's first load (about its mass centre), for a load
/// given by mass alone: a load of the same shape and density as the scenario's.
fn first_load_inertia(scenario: &Scenario) -> Matrix3<f64> {
    let first = scenario.to_value()["timeline"]
        .as_array()
        .and_then(|events| events.iter().find(|e| e["event"] == "load_on"));
    let Some(event) = first else { return Matrix3::zeros() };
    let mass = event["mass"].as_f64().unwrap_or(0.0);
    let rows = event["inertia"].as_array();
    match rows {
        Some(rows) if mass > 0.0 && rows.len() == 3 => Matrix3::from_fn(|i, j| {
            rows[i].as_array().and_then(|r| r.get(j)).and_then(|v| v.as_f64()).unwrap_or(0.0) / mass
        }),
        _ => Matrix3::zeros(),
    }
}
