//! The linearisation of the whole vehicle (every body, every magnet's voltage equation) at an
//! operating point, and the closed loop of all heads' sampled controllers on it.
//!
//! The plant x' = f(x, u) is the simulation's own ([`Plant`]): x = \[Y, Yd, theta\] (the
//! speed controller's integral left out; on flexible spans their modal coordinates and rates
//! after them), u the coil voltages, y the air gaps. A, B and C are
//! the plant's exact Jacobian ([`PlantJacobian`](crate::PlantJacobian)): the chain rule through
//! the point kinematics and the equations of motion differentiated by the CAS (the simulation's
//! own engine: generated code where there is some, else the tape), the guideway's geometry, the
//! magnet model's first and second derivatives (eq. 3 solved for theta'), the stops and the
//! drive, with no step size. [`Simulation::linearisation_by_differences`] differences the plant
//! centrally instead, the check of the exact one (tests/tests/linearisation.rs), which also
//! checks the eigenvalues against a rigid vehicle's analytic heave and against the simulated
//! response.
//!
//! The closed loop ([`ClosedLoop`]) is the per-head sampled loop of
//! [`SampledLoop`](maglev_plant::control::SampledLoop) written for every head at once: the whole
//! plant's zero-order hold at the controllers' sample rate, and per head the previous measured
//! gap, the DT1 velocity estimate, the integral and the voltage applied one sample late. It is
//! taken on the vertical subsystem (z, alpha, beta, the joint coordinates, their rates, the
//! current linkages and the spans' vertical modes): on a straight guideway at zero lateral offset the lift does not depend on
//! x, y and gamma to first order, and the guidance modes they carry are undamped by design
//! (the paper's Fig. 17), so they are left out and [`ClosedLoop::coupling`] says how large
//! the neglected coupling is.

use maglev_dynamics::{DMatrix, DVector};
use maglev_plant::{
    control::ControllerDesign, control::ControllerSettings, drive::Propulsion, track::Contact,
    track::FlexibleRails,
};
use nalgebra::Complex;

use std::path::PathBuf;

use crate::scenario::Scenario;
use crate::simulation::{
    Discard, Plant, PlantJacobian, RunControl, SetupError, SimError, Simulation,
};

/// Why there is no linearisation (or closed loop).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LinearisationError {
    /// The time asked for is outside the scenario.
    #[error(
        "{file}: `--at` {} s is outside the scenario's 0 to {} s",
        maglev_geometry::Seconds(*at),
        maglev_geometry::Seconds(*duration)
    )]
    OutOfRange {
        /// The scenario file.
        file: PathBuf,
        /// The time asked for \[s\].
        at: f64,
        /// The scenario's duration \[s\].
        duration: f64,
    },
    /// The scenario could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The run to the operating point failed.
    #[error("{file}: {source}")]
    Run {
        /// The scenario file.
        file: PathBuf,
        /// Why the run stopped.
        #[source]
        source: SimError,
    },
    /// At the time asked for a controller is off or a stop is touched.
    #[error(
        "{file}: the vehicle is not levitating at t = {} s ({why}); linearise at a time when \
         every head's controller is on and no stop is touched (`--at`)",
        maglev_geometry::Seconds(*time)
    )]
    NotLevitating {
        /// The scenario file.
        file: PathBuf,
        /// The operating point's time \[s\].
        time: f64,
        /// Which head, and why.
        why: String,
    },
    /// The plant, the tape engine or the eigenvalue solver failed at the operating point.
    #[error("{reason}")]
    Failed {
        /// What failed.
        reason: String,
    },
    /// Each head's sampled loop is stable, but the loop of all heads on the whole vehicle is
    /// not ([`check_whole_loop`]).
    #[error(
        "{file}: field `controller.poles`: the closed loop of all heads on the whole vehicle is \
         unstable although each head's sampled loop is stable: {eigenvalues}; the per-head \
         design on a share of the mass does not hold for this vehicle (slower poles, or a \
         stiffer or better damped suspension)"
    )]
    UnstableWholeLoop {
        /// The scenario file.
        file: PathBuf,
        /// The eigenvalues outside the unit circle, with |z| and ln z / T_s.
        eigenvalues: String,
    },
    /// The loop of all heads is stable on rigid rails but not on the scenario's flexible spans
    /// ([`check_whole_loop`]): the vehicle-guideway interaction destabilises it.
    #[error(
        "{file}: field `guideway.spans`: the closed loop of all heads, stable on rigid rails \
         (largest |z| = {rigid_radius:.5}), is unstable on the flexible spans: {eigenvalues}; \
         the spans' modes couple into the levitation loop (stiffer, heavier or better damped \
         spans, or other `controller.poles`)"
    )]
    UnstableOnSpans {
        /// The scenario file.
        file: PathBuf,
        /// The eigenvalues outside the unit circle, with |z| and ln z / T_s.
        eigenvalues: String,
        /// The largest |z| of the loop on rigid rails that is not neutral.
        rigid_radius: f64,
    },
    /// One of the above, for the scenario file named.
    #[error("{file}: {source}")]
    In {
        /// The scenario file.
        file: PathBuf,
        /// What went wrong.
        #[source]
        source: Box<LinearisationError>,
    },
}

impl LinearisationError {
    pub(crate) fn failed(reason: impl Into<String>) -> LinearisationError {
        LinearisationError::Failed { reason: reason.into() }
    }

    pub(crate) fn in_file(self, scenario: &Scenario) -> LinearisationError {
        LinearisationError::In { file: scenario.file.clone(), source: Box::new(self) }
    }
}

/// The linearised vehicle at an operating point: x' = A x + B u, y = C x, in deviations from
/// the operating point.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearisation {
    /// Simulated time of the operating point \[s\].
    pub time: f64,
    /// State names: the coordinates (`x`, ..., `gamma`, `joint.NAME`), their rates (`x'`, ...),
    /// the current linkages (`current_linkage.NAME`); units m, rad, m/s, rad/s, A.
    pub states: Vec<String>,
    /// Input names, `voltage.NAME` \[V\].
    pub inputs: Vec<String>,
    /// Output names, `air_gap.NAME` \[m\].
    pub outputs: Vec<String>,
    /// The state at the operating point (SI units of [`Self::states`]).
    pub operating_point: Vec<f64>,
    /// The voltages held at the operating point \[V\].
    pub operating_voltages: Vec<f64>,
    /// A = df/dx (n x n).
    pub a: DMatrix<f64>,
    /// B = df/du (n x heads) \[per V\].
    pub b: DMatrix<f64>,
    /// C = d(air gaps)/dx (heads x n).
    pub c: DMatrix<f64>,
    /// Eigenvalues of A \[1/s\], by decreasing real part, then increasing imaginary part.
    pub eigenvalues: Vec<Complex<f64>>,
    /// How A, B and C were computed: `exact` (the plant's exact Jacobian on an engine with the
    /// CAS's derivatives), `exact, mechanics by differences` (on the hand-written engine, which
    /// differences its equations and kinematics) or `central differences`.
    pub method: &'static str,
}

/// Why a linearisation was refused.
fn not_levitating(scenario: &Scenario, time: f64, why: String) -> LinearisationError {
    LinearisationError::NotLevitating { file: scenario.file.clone(), time, why }
}

/// The scenario simulated to `at` (default: its end) and linearised there ([`Linearisation`]).
/// Refused (an error naming the scenario and the reason) if at that time a head's controller
/// is off or a stop is in contact, or if `at` is outside the scenario.
pub fn linearise_scenario(
    scenario: &Scenario,
    at: Option<f64>,
) -> Result<Linearisation, LinearisationError> {
    linearise_scenario_with(scenario, at, false)
}

/// As [`linearise_scenario`], every entry by central differences of the plant
/// ([`Simulation::linearisation_by_differences`]): the check of the exact one.
pub fn linearise_scenario_by_differences(
    scenario: &Scenario,
    at: Option<f64>,
) -> Result<Linearisation, LinearisationError> {
    linearise_scenario_with(scenario, at, true)
}

fn linearise_scenario_with(
    scenario: &Scenario,
    at: Option<f64>,
    by_differences: bool,
) -> Result<Linearisation, LinearisationError> {
    let mut sim = operating_simulation(scenario, at)?;
    if by_differences || sim.plant.rails_have_joints() {
        linearise_by_differences(scenario, &mut sim)
    } else {
        linearise_exactly(scenario, &mut sim)
    }
}

/// The scenario simulated to `at` (default: its end), checked to be levitating there: the
/// operating point of [`linearise_scenario`] and of the linear models
/// ([`crate::linear_model`]).
pub(crate) fn operating_simulation(
    scenario: &Scenario,
    at: Option<f64>,
) -> Result<Simulation, LinearisationError> {
    let at = at.unwrap_or(scenario.duration);
    if !(0.0..=scenario.duration).contains(&at) {
        return Err(LinearisationError::OutOfRange {
            file: scenario.file.clone(),
            at,
            duration: scenario.duration,
        });
    }
    let mut sim = Simulation::new(scenario)?;
    let output = sim
        .run(&mut Discard, &RunControl::new().until(at))
        .map_err(|e| LinearisationError::failed(e.to_string()))?;
    if let crate::StopReason::Failed(source) = output.stop {
        return Err(LinearisationError::Run { file: scenario.file.clone(), source });
    }
    // At the end the run records its last row without a sample: take it.
    sim.take_sample();
    if let Some(i) = sim.controllers.iter().position(|c| !c.is_on()) {
        let head = &sim.plant().heads()[i].name;
        return Err(not_levitating(scenario, at, format!("the controller of `{head}` is off")));
    }
    if let Some(i) = sim.plant().held.contacts.iter().position(|c| *c != Contact::None) {
        let head = &sim.plant().heads()[i].name;
        return Err(not_levitating(scenario, at, format!("`{head}` touches a stop")));
    }
    Ok(sim)
}

/// The plant's exact Jacobian at `sim`'s state, with how it was computed
/// ([`Linearisation::method`]): on the run's engine, or where that has no derivative programs,
/// on the tape engine's.
pub(crate) fn exact_jacobian(
    scenario: &Scenario,
    sim: &mut Simulation,
) -> Result<(PlantJacobian, &'static str), LinearisationError> {
    let failed = |e: SimError| LinearisationError::failed(format!("the plant's Jacobian: {e}"));
    if !sim.exact_mechanics() {
        if let Ok(tape) = maglev_dynamics::DynamicsEngine::tape(&scenario.geometry) {
            let t = sim.time;
            let jacobian = sim.plant.jacobian(t, &sim.x, Some(&tape)).map_err(failed)?;
            return Ok((
                jacobian,
                "exact (the tape engine's derivatives; the run's engine has none)",
            ));
        }
    }
    let method = if sim.exact_mechanics() { "exact" } else { "exact, mechanics by differences" };
    Ok((sim.plant_jacobian().map_err(failed)?, method))
}

/// The exact linearisation of `sim` ([`Simulation::linearisation`]), naming the scenario in
/// an error.
///
/// Where the run's engine has no derivative programs (`"engine": "reference"`) but the CAS
/// derives the geometry, the tape engine's exact partials stand in for its differences.
fn linearise_exactly(
    scenario: &Scenario,
    sim: &mut Simulation,
) -> Result<Linearisation, LinearisationError> {
    if sim.plant.rails_have_joints() {
        return linearise_by_differences(scenario, sim);
    }
    if !sim.exact_mechanics() {
        if let Ok(tape) = maglev_dynamics::DynamicsEngine::tape(&scenario.geometry) {
            return sim.linearisation_with(&tape).map_err(|e| e.in_file(scenario));
        }
    }
    sim.linearisation().map_err(|e| e.in_file(scenario))
}

/// The linearisation of `sim` by central differences, naming the scenario in an error: the
/// check of the exact one, and on rails with joints (which the exact Jacobian does not
/// differentiate yet) the linearisation itself.
fn linearise_by_differences(
    scenario: &Scenario,
    sim: &mut Simulation,
) -> Result<Linearisation, LinearisationError> {
    sim.linearisation_by_differences().map_err(|e| e.in_file(scenario))
}

/// Relative step of the central differences (of each component's magnitude plus its typical
/// size): truncation errors of about 1e-8 and rounding errors of about 1e-12, relative.
const STEP: f64 = 1e-4;

impl Simulation {
    /// The linearisation at the current time and state with the voltages held now
    /// ([`Linearisation`]): A, B and C the plant's exact Jacobian (module documentation), on
    /// the simulation's own engine. An engine without exact partials (the hand-written one, for
    /// a tree larger than the CAS derives) differences its equations and kinematics centrally
    /// (`MultibodyDynamics::exact_partials` says which).
    pub fn linearisation(&mut self) -> Result<Linearisation, LinearisationError> {
        let PlantJacobian { a, b, c, .. } = self
            .plant_jacobian()
            .map_err(|e| LinearisationError::failed(format!("the plant's Jacobian: {e}")))?;
        let method =
            if self.exact_mechanics() { "exact" } else { "exact, mechanics by differences" };
        self.linearisation_from((a, b, c), method)
    }

    /// As [`Simulation::linearisation`], with the partials and point Jacobians of `mechanics`,
    /// an engine of the scenario's geometry (the tape engine where the run's engine has no
    /// exact ones). Refused if `mechanics` has other coordinates or points than the plant.
    pub fn linearisation_with(
        &mut self,
        mechanics: &maglev_dynamics::DynamicsEngine,
    ) -> Result<Linearisation, LinearisationError> {
        let (nc, points) = (self.plant.coordinate_count(), self.plant.work_points());
        if mechanics.coordinate_count() != nc || mechanics.points().len() != points {
            return Err(LinearisationError::failed(format!(
                "the engine `{}` ({} coordinates, {} points) is not of the simulated vehicle ({nc} \
                 coordinates, {points} points)",
                mechanics.name(),
                mechanics.coordinate_count(),
                mechanics.points().len()
            )));
        }
        let t = self.time;
        let PlantJacobian { a, b, c, .. } = self
            .plant
            .jacobian(t, &self.x, Some(mechanics))
            .map_err(|e| LinearisationError::failed(format!("the plant's Jacobian: {e}")))?;
        let method = if mechanics.exact_partials() {
            "exact (the tape engine's derivatives; the run's engine has none)"
        } else {
            "exact, mechanics by differences"
        };
        self.linearisation_from((a, b, c), method)
    }

    /// True if the run's engine gives exact partials (the CAS's: generated or tape).
    pub(crate) fn exact_mechanics(&self) -> bool {
        match (self.plant.engine(), self.plant.tree_engine()) {
            (Some(e), _) => e.exact_partials(),
            (_, Some(e)) => e.exact_partials(),
            (None, None) => false,
        }
    }

    /// The plant's exact Jacobian at the current time and state with the voltages held now
    /// ([`PlantJacobian`]; module documentation): A, B and C without the eigenvalues.
    pub fn plant_jacobian(&mut self) -> Result<PlantJacobian, SimError> {
        let t = self.time;
        self.plant.jacobian(t, &self.x, None)
    }

    /// As [`Simulation::linearisation`], every entry by central differences of the plant (the
    /// check of the symbolic derivatives).
    pub fn linearisation_by_differences(&mut self) -> Result<Linearisation, LinearisationError> {
        let PlantJacobian { a, b, c, .. } = self.plant_jacobian_by_differences()?;
        self.linearisation_from((a, b, c), "central differences")
    }

    /// As [`Simulation::plant_jacobian`], by central differences of the plant.
    pub fn plant_jacobian_by_differences(&mut self) -> Result<PlantJacobian, LinearisationError> {
        let plant = &mut self.plant;
        let nc = plant.coordinate_count();
        let heads = plant.heads().len();
        let kept = plant.linearised_states();
        let n = kept.len();
        let x0: Vec<f64> = self.x.clone();
        let u0 = plant.held.voltages.clone();
        let t = self.time;
        // Step sizes: relative to each component, with a floor of its typical size (1 mm, 1 mrad,
        // 1 mm/s, 1 rad/s... for Y and Yd and a span's modal coordinates and rates; 1 A for a
        // current linkage), but the position's absolute: the plant depends on it only through
        // the guideway, on the scale of the air gap and the lateral offset, not of the distance
        // from the origin.
        let current_linkages = 2 * nc..2 * nc + heads;
        let step = |i: usize, v: f64| match i {
            0..3 => STEP * 1e-3,
            _ => STEP * (v.abs() + if current_linkages.contains(&i) { 1.0 } else { 1e-3 }),
        };
        let mut dx = vec![0.0; x0.len()];
        // x' at (x, u).
        let mut f =
            |plant: &mut Plant, x: &[f64], u: &[f64]| -> Result<DVector<f64>, LinearisationError> {
                plant.held.voltages.copy_from_slice(u);
                plant.forget_sampled_state();
                plant
                    .derivative_at(t, x, &mut dx)
                    .map_err(|e| LinearisationError::failed(e.to_string()))?;
                Ok(DVector::from_iterator(n, kept.iter().map(|&i| dx[i])))
            };
        let mut a = DMatrix::zeros(n, n);
        let mut c = DMatrix::zeros(heads, n);
        let mut lateral_offsets = DMatrix::zeros(heads, n);
        let mut gap_rates = DMatrix::zeros(heads, n);
        let mut speed = DMatrix::zeros(1, n);
        let observe = |plant: &mut Plant, x: &[f64]| {
            plant.forget_sampled_state();
            plant.observe(t, x).map_err(|e| LinearisationError::failed(e.to_string()))
        };
        let rates = |plant: &mut Plant, x: &[f64]| -> Vec<f64> {
            plant.forget_sampled_state();
            plant.gaps(x).iter().map(|&(_, rate)| rate).collect()
        };
        for (j, &component) in kept.iter().enumerate() {
            let h = step(component, x0[component]);
            let (mut plus, mut minus) = (x0.clone(), x0.clone());
            plus[component] += h;
            minus[component] -= h;
            a.set_column(j, &((f(plant, &plus, &u0)? - f(plant, &minus, &u0)?) / (2.0 * h)));
            let (above, below) = (observe(plant, &plus)?, observe(plant, &minus)?);
            let (faster, slower) = (rates(plant, &plus), rates(plant, &minus));
            for i in 0..heads {
                c[(i, j)] = (above.air_gap[i] - below.air_gap[i]) / (2.0 * h);
                lateral_offsets[(i, j)] =
                    (above.lateral_offset[i] - below.lateral_offset[i]) / (2.0 * h);
                gap_rates[(i, j)] = (faster[i] - slower[i]) / (2.0 * h);
            }
            speed[(0, j)] = (above.speed - below.speed) / (2.0 * h);
        }
        // x' is affine in the drive's total force: a difference with the force given.
        let propulsion = plant.held.propulsion;
        let mut by_thrust = |plant: &mut Plant, force: f64| {
            let until_speed = if force >= 0.0 { f64::INFINITY } else { f64::NEG_INFINITY };
            plant.held.propulsion = Propulsion::ConstantForce { force, until_speed };
            f(plant, &x0, &u0)
        };
        let thrust_step = 1.0;
        let thrust = (by_thrust(plant, thrust_step)? - by_thrust(plant, -thrust_step)?)
            / (2.0 * thrust_step);
        plant.held.propulsion = propulsion;
        let mut b = DMatrix::zeros(n, heads);
        for j in 0..heads {
            let h = STEP * (u0[j].abs() + 1.0);
            let (mut plus, mut minus) = (u0.clone(), u0.clone());
            plus[j] += h;
            minus[j] -= h;
            b.set_column(j, &((f(plant, &x0, &plus)? - f(plant, &x0, &minus)?) / (2.0 * h)));
        }
        plant.held.voltages.copy_from_slice(&u0);
        plant.forget_sampled_state();
        let thrust = DMatrix::from_column_slice(n, 1, thrust.as_slice());
        // x' is affine in the point forces too: a difference of one newton per column.
        let points = plant.work_points();
        let mut accelerations_by_point_forces = DMatrix::zeros(nc, 3 * points);
        let extra = plant.held.point_forces.clone();
        for column in 0..3 * points {
            let mut push = |sign: f64| {
                let mut forces = extra.clone();
                let mut force = maglev_dynamics::Vector3::zeros();
                force[column % 3] = sign;
                forces.push((column / 3, force));
                plant.held.point_forces = forces;
                f(plant, &x0, &u0)
            };
            let difference = (push(1.0)? - push(-1.0)?) / 2.0;
            accelerations_by_point_forces.set_column(column, &difference.rows(nc, nc).into_owned());
        }
        plant.held.point_forces = extra;
        Ok(PlantJacobian {
            a,
            b,
            c,
            thrust,
            lateral_offsets,
            gap_rates,
            speed,
            accelerations_by_point_forces,
        })
    }

    /// The [`Linearisation`] of the plant at the current state with matrices A, B and C
    /// computed by `method` ([`Linearisation::method`]).
    pub(crate) fn linearisation_from(
        &mut self,
        (a, b, c): (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>),
        method: &'static str,
    ) -> Result<Linearisation, LinearisationError> {
        let plant = &self.plant;
        let kept = plant.linearised_states();
        let states: Vec<String> = kept.iter().map(|&i| plant.state_name(i)).collect();
        let heads_named: Vec<String> = plant.heads().iter().map(|h| h.name.clone()).collect();
        let (x0, u0, t) = (self.x.clone(), plant.held.voltages.clone(), self.time);
        let mut eigenvalues = eigenvalues(&a).ok_or_else(|| {
            LinearisationError::failed("the eigenvalues of the linearisation were not found")
        })?;
        eigenvalues.sort_by(|x, y| y.re.total_cmp(&x.re).then(x.im.total_cmp(&y.im)));
        Ok(Linearisation {
            time: t,
            states,
            inputs: heads_named.iter().map(|h| format!("voltage.{h}")).collect(),
            outputs: heads_named.iter().map(|h| format!("air_gap.{h}")).collect(),
            operating_point: kept.iter().map(|&i| x0[i]).collect(),
            operating_voltages: u0,
            a,
            b,
            c,
            eigenvalues,
            method,
        })
    }
}

/// A scenario's vehicle levitating at its set point with its start load and no event, the
/// operating point of [`closed_loop`] for `maglev design`: the scenario with `start.levitating`
/// and an empty timeline.
pub fn levitating_at_rest(scenario: &Scenario) -> Scenario {
    let mut s = scenario.clone();
    s.start.levitating = true;
    s.start.speed = 0.0;
    s.timeline.clear();
    // The JSON says the same, so that an edit of this scenario keeps it.
    let source = &mut s.source;
    if !source["start"].is_object() {
        // The default start: at the origin.
        source["start"] = serde_json::json!({ "position": [0.0, 0.0] });
    }
    source["start"]["levitating"] = serde_json::json!(true);
    source["start"]["speed"] = serde_json::json!(0.0);
    source["timeline"] = serde_json::json!([]);
    s
}

/// The linearisation of a scenario's vehicle levitating at rest at its set point with its start
/// load ([`levitating_at_rest`]: the design's operating point, every coil at the design's
/// current linkage and voltage), and the closed loop of the scenario's controller design on it
/// ([`closed_loop`]). What `maglev design` reports as the whole vehicle's closed loop.
pub fn design_closed_loop(
    scenario: &Scenario,
    design: &ControllerDesign,
) -> Result<(Linearisation, ClosedLoop), LinearisationError> {
    let at_rest = levitating_at_rest(scenario);
    let mut sim = Simulation::new(&at_rest)?;
    let voltages = vec![design.operating_point.voltage; sim.plant().heads().len()];
    sim.hold_voltages(&voltages);
    let lin = linearise_exactly(scenario, &mut sim)?;
    let whole = closed_loop(&lin, design, &scenario.controller).map_err(|e| e.in_file(scenario))?;
    Ok((lin, whole))
}

/// The sampled closed loop of every head's controller on the whole vehicle (module
/// documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    /// Sample period T_s \[s\].
    pub sample_period: f64,
    /// State names: the plant's vertical subsystem, then per head `previous_gap.NAME`,
    /// `velocity_estimate.NAME`, `integral.NAME`, `applied_voltage.NAME`.
    pub states: Vec<String>,
    /// The transition matrix F of xi_k+1 = F xi_k.
    pub transition_matrix: DMatrix<f64>,
    /// Eigenvalues z of F, by decreasing |z|, then increasing imaginary part.
    pub eigenvalues: Vec<Complex<f64>>,
    /// Largest |z|: the loop is stable if it is below 1.
    pub spectral_radius: f64,
    /// The largest entry of A coupling the left-out states (x, y, gamma and their rates) into
    /// the vertical subsystem, relative to the largest entry of A in the rows of that
    /// subsystem (0 when they decouple exactly).
    pub coupling: f64,
}

impl ClosedLoop {
    /// ln z / T_s of every eigenvalue \[rad/s\] (real part -inf for z = 0).
    pub fn s_plane(&self) -> Vec<Complex<f64>> {
        self.eigenvalues
            .iter()
            .map(|z| {
                if z.norm() <= 1e-12 {
                    Complex::new(f64::NEG_INFINITY, 0.0)
                } else {
                    Complex::new(z.norm().ln(), z.im.atan2(z.re)) / self.sample_period
                }
            })
            .collect()
    }

    /// True if every eigenvalue is inside the unit circle.
    pub fn is_stable(&self) -> bool {
        self.spectral_radius < 1.0
    }

    /// The eigenvalues at z = 1 (to 1e-9): modes the loop neither damps nor excites, the
    /// integrators of more heads than the vehicle has vertical degrees of freedom, whose
    /// combinations the vehicle cannot tell apart.
    pub fn neutral_count(&self) -> usize {
        self.eigenvalues.iter().filter(|z| is_neutral(z)).count()
    }

    /// The largest |z| of the eigenvalues that are not neutral ([`ClosedLoop::neutral_count`]).
    pub fn radius_without_neutral(&self) -> f64 {
        self.eigenvalues.iter().filter(|z| !is_neutral(z)).map(|z| z.norm()).fold(0.0, f64::max)
    }
}

/// How close to z = 1 an eigenvalue is neutral ([`ClosedLoop::neutral_count`]).
const NEUTRAL: f64 = 1e-9;

/// True if `z` is neutral ([`ClosedLoop::neutral_count`]).
pub fn is_neutral(z: &Complex<f64>) -> bool {
    (z - Complex::new(1.0, 0.0)).norm() < NEUTRAL
}

/// The whole vehicle's check of a controller design, what `maglev design` reports: the closed
/// loop of every head's sampled controller on the vehicle levitating at rest
/// ([`design_closed_loop`]), and what is worth a warning.
#[derive(Debug, Clone)]
pub struct WholeLoopCheck {
    /// The linearisation and the closed loop on it; `None` where they could not be computed
    /// (the first warning says why).
    pub closed_loop: Option<(Linearisation, ClosedLoop)>,
    /// What the check could not settle or found weak, in a person's words, one a line.
    pub warnings: Vec<String>,
}

/// A complex number as `re±imj` (`re` if real), with `digits` decimals.
fn pair(z: Complex<f64>, digits: usize) -> String {
    if z.im == 0.0 {
        format!("{:.*}", digits, z.re)
    } else {
        format!("{:.*}±{:.*}j", digits, z.re, digits, z.im.abs())
    }
}

/// Checks `design` on the whole vehicle of `scenario` ([`WholeLoopCheck`]): refused
/// ([`LinearisationError::UnstableWholeLoop`]) if an eigenvalue of the closed loop that is not
/// neutral lies on or outside the unit circle (on flexible rails whose loop is stable on rigid
/// ones, [`LinearisationError::UnstableOnSpans`]), or ([`LinearisationError::Setup`]) if the vehicle
/// cannot be set up levitating at rest, as `maglev run` refuses it; a warning if the loop could
/// not be computed otherwise, or
/// if it decays at less than half the design's slowest promised pole (for a two-mass design
/// its six poles, the carriage's bounce included).
pub fn check_whole_loop(
    scenario: &Scenario,
    design: &ControllerDesign,
) -> Result<WholeLoopCheck, LinearisationError> {
    let (lin, whole) = match design_closed_loop(scenario, design) {
        Ok(found) => found,
        // A vehicle that cannot be set up levitating at rest (a tree without a static
        // equilibrium, say) is refused, as a run of it is.
        Err(e @ LinearisationError::Setup(_)) => return Err(e),
        Err(e) => {
            return Ok(WholeLoopCheck {
                closed_loop: None,
                warnings: vec![format!("the whole vehicle's closed loop was not computed: {e}")],
            })
        }
    };
    let unstable: Vec<String> = whole
        .eigenvalues
        .iter()
        .zip(whole.s_plane())
        .filter(|(z, _)| z.norm() >= 1.0 && !is_neutral(z) && z.im >= 0.0)
        .map(|(z, s)| format!("z = {} (|z| = {:.5}, s = {})", pair(*z, 5), z.norm(), pair(s, 1)))
        .collect();
    if !unstable.is_empty() && scenario.spans.is_some() {
        let mut rigid = scenario.clone();
        rigid.spans = None;
        if let Ok((_, on_rigid)) = design_closed_loop(&rigid, design) {
            if on_rigid.radius_without_neutral() < 1.0 {
                return Err(LinearisationError::UnstableOnSpans {
                    file: scenario.file.clone(),
                    eigenvalues: unstable.join(", "),
                    rigid_radius: on_rigid.radius_without_neutral(),
                });
            }
        }
    }
    if !unstable.is_empty() {
        return Err(LinearisationError::UnstableWholeLoop {
            file: scenario.file.clone(),
            eigenvalues: unstable.join(", "),
        });
    }
    let mut warnings = Vec::new();
    let decay = -whole.radius_without_neutral().ln() / whole.sample_period;
    let promised = if design.suspension.is_some() {
        &design.closed_loop_poles
    } else {
        &design.requested_poles
    };
    let slowest = promised.iter().map(|p| p.re.abs()).fold(f64::INFINITY, f64::min);
    if decay < 0.5 * slowest {
        warnings.push(format!(
            "field `controller.poles`: the closed loop of all heads on the whole vehicle decays \
             at {decay:.1} rad/s, less than half the design's slowest pole ({slowest:.1} rad/s): \
             the per-head design does not see the vehicle's slowest mode"
        ));
    }
    Ok(WholeLoopCheck { closed_loop: Some((lin, whole)), warnings })
}

/// Eigenvalues of a real square matrix: [`maglev_plant::control::try_eigenvalues`], and where its QR
/// iteration (to machine precision) does not converge, as happens on the identical heads of an
/// undamped suspension (eigenvalues repeated four times), the real Schur form to a tolerance of
/// 1000 machine epsilons with as many iterations again (bounded).
pub(crate) fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if let Some(e) = maglev_plant::control::try_eigenvalues(m) {
        return Some(e);
    }
    let n = m.nrows().max(1);
    let schur = nalgebra::Schur::try_new(m.clone(), 1e3 * f64::EPSILON, 200 * n)?;
    let e: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    e.iter().all(|z| z.re.is_finite() && z.im.is_finite()).then_some(e)
}

/// What the whole vehicle's closed loop ([`closed_loop`]) and the sampled loop of a linear
/// model leave out of the linearisation of a vehicle on the spans `spans` (none on rigid
/// rails), in words: x, y and gamma (with their rates), and the spans' sideways modes where
/// the rails bend sideways.
pub fn left_out_states(spans: Option<&FlexibleRails>) -> &'static str {
    if spans.is_some_and(FlexibleRails::bends_sideways) {
        "x, y, gamma and the spans' sideways modes"
    } else {
        "x, y and gamma"
    }
}

/// The closed loop of `design`'s controllers (run with `settings`: sample rate, T_d) on every
/// head of `lin` at once (module documentation).
pub fn closed_loop(
    lin: &Linearisation,
    design: &ControllerDesign,
    settings: &ControllerSettings,
) -> Result<ClosedLoop, LinearisationError> {
    let heads = lin.inputs.len();
    let n_all = lin.states.len();
    // The lateral states, with the spans' sideways modes where the rails bend sideways.
    let left_out = ["x", "y", "gamma", "x'", "y'", "gamma'"];
    let lateral = |name: &str| left_out.contains(&name) || name.starts_with("lateral_");
    let kept: Vec<usize> = (0..n_all).filter(|&i| !lateral(&lin.states[i])).collect();
    let dropped: Vec<usize> = (0..n_all).filter(|i| !kept.contains(i)).collect();
    let n = kept.len();
    let a = DMatrix::from_fn(n, n, |i, j| lin.a[(kept[i], kept[j])]);
    let b = DMatrix::from_fn(n, heads, |i, j| lin.b[(kept[i], j)]);
    let c = DMatrix::from_fn(heads, n, |i, j| lin.c[(i, kept[j])]);
    let scale = kept
        .iter()
        .flat_map(|&i| (0..n_all).map(move |j| (i, j)))
        .fold(0.0f64, |m, (i, j)| m.max(lin.a[(i, j)].abs()));
    let coupling = kept
        .iter()
        .flat_map(|&i| dropped.iter().map(move |&j| (i, j)))
        .fold(0.0f64, |m, (i, j)| m.max(lin.a[(i, j)].abs()))
        / scale.max(f64::MIN_POSITIVE);
    let ts = 1.0 / settings.sample_frequency;
    // The controller sees its sensor's gain times the gap (a model error a study may vary; its
    // offset is a constant, which the deviations do not see).
    let sensed = settings.gap_sensor_gain;
    // The zero-order hold of the whole plant, one input at a time (Phi is the same for all).
    let mut phi = DMatrix::zeros(n, n);
    let mut gamma = DMatrix::zeros(n, heads);
    for j in 0..heads {
        let (p, g) = maglev_plant::control::zero_order_hold(&a, &b.column(j).clone_owned(), ts)
            .map_err(|e| LinearisationError::failed(e.to_string()))?;
        phi = p;
        gamma.set_column(j, &g);
    }
    // The controller's constants, as LevitationController::new and SampledLoop compute them.
    let va = (-ts / settings.derivative_time).exp();
    let vc = (1.0 - va) / ts;
    let gains = &design.gains;
    let [k1, k2, k3] = gains.k_s;
    let ti = gains.integral_time;
    let size = n + 4 * heads;
    let mut f = DMatrix::zeros(size, size);
    f.view_mut((0, 0), (n, n)).copy_from(&phi);
    let theta_of = |h: usize| {
        let name = format!("current_linkage.{}", lin.outputs[h].trim_start_matches("air_gap."));
        kept.iter().position(|&k| lin.states[k] == name)
    };
    let mut states: Vec<String> = kept.iter().map(|&i| lin.states[i].clone()).collect();
    for h in 0..heads {
        let head = lin.outputs[h].trim_start_matches("air_gap.");
        let (previous, velocity, integral, voltage) =
            (n + 4 * h, n + 4 * h + 1, n + 4 * h + 2, n + 4 * h + 3);
        for q in ["previous_gap", "velocity_estimate", "integral", "applied_voltage"] {
            states.push(format!("{q}.{head}"));
        }
        // x_k+1 gets this head's applied voltage.
        for i in 0..n {
            f[(i, voltage)] = gamma[(i, h)];
        }
        // p_k+1 = delta_k = C x_k.
        for j in 0..n {
            f[(previous, j)] = sensed * c[(h, j)];
        }
        // v_k = a v_k-1 + c (delta_k - p_k).
        f[(velocity, velocity)] = va;
        f[(velocity, previous)] = -vc;
        for j in 0..n {
            f[(velocity, j)] = vc * sensed * c[(h, j)];
        }
        // x_I,k+1 = x_I,k - T_s delta_k / T_i.
        f[(integral, integral)] = 1.0;
        for j in 0..n {
            f[(integral, j)] = -ts / ti * sensed * c[(h, j)];
        }
        // d_k+1 = u_k = -k1 delta_k - k2 v_k - k3 theta_k + k_r x_I,k.
        for j in 0..n {
            f[(voltage, j)] = -(k1 + k2 * vc) * sensed * c[(h, j)];
        }
        f[(voltage, previous)] = k2 * vc;
        f[(voltage, velocity)] = -k2 * va;
        f[(voltage, integral)] = gains.k_r;
        let theta = theta_of(h).ok_or_else(|| {
            LinearisationError::failed("the linearisation has no current linkage state")
        })?;
        f[(voltage, theta)] -= k3;
    }
    if f.iter().any(|v| !v.is_finite()) {
        return Err(LinearisationError::failed(
            "the closed loop's transition matrix is not finite",
        ));
    }
    let mut eigenvalues = eigenvalues(&f).ok_or_else(|| {
        LinearisationError::failed("the closed loop's eigenvalues were not found")
    })?;
    eigenvalues.sort_by(|x, y| y.norm().total_cmp(&x.norm()).then(x.im.total_cmp(&y.im)));
    let spectral_radius = eigenvalues.iter().map(|z| z.norm()).fold(0.0, f64::max);
    Ok(ClosedLoop {
        sample_period: ts,
        states,
        transition_matrix: f,
        eigenvalues,
        spectral_radius,
        coupling,
    })
}
