//! Setting a scenario up: the engine's points sorted into heads, motors and light barriers,
//! the plant with its buffers, the controllers designed and seeded, the encoder homed, the
//! record's columns and the violation monitor.

use maglev_dynamics::{
    DynamicsEngine, EngineKind, Equations, InertialParameters, PointKinematics, TreeEquations,
    TreeSolver, TreeState, Vector3,
};
use maglev_geometry::PointKind;
use maglev_plant::{
    control::LevitationController, drive::Propulsion, magnet::MagnetInput,
    magnet::PlantMagnetOutput, track::ChannelKind, track::Contact, track::Encoder,
    track::LightBarrier, track::Line, track::Rail, track::ReactionRail,
};

use super::comfort_watch::ComfortWatch;
use super::design::{design_for, total_mass};
use super::error::SetupError;
use super::plant::{
    Dynamics, Head, HeldState, Motor, Observation, Plant, PlantModel, RailOffset, SpanStates,
    TreeBuffers, Workspace,
};
use super::record::schema;
use super::run::{samples_and_every, Progress};
use super::span_peaks::SpanWatch;
use super::start::initial_state;
use super::Simulation;
use crate::integrator::Rk4Workspace;
use crate::scenario::Scenario;
use crate::summary::RunObserver;

impl Simulation {
    /// Builds the plant, the controllers and the initial state of `scenario` on `engine`
    /// (already checked against the geometry), which reports itself as `engine_kind`.
    pub(super) fn setup(
        scenario: &Scenario,
        engine: DynamicsEngine,
        engine_kind: EngineKind,
    ) -> Result<Simulation, SetupError> {
        // Building a table magnet computes its spline coefficients: once for design and run.
        let magnet = scenario.magnet.model();
        let design = design_for(scenario, magnet.as_ref())?;
        // The plant's magnets carry the scenario's model errors; the design above does not.
        let magnet: Box<dyn maglev_plant::magnet::MagnetModel> = if scenario.magnet_errors.is_none()
        {
            magnet
        } else {
            Box::new(maglev_plant::magnet::ScaledMagnet::new(magnet, scenario.magnet_errors))
        };
        let g = &scenario.geometry;
        // Where every point is in the vehicle's frame with every joint coordinate zero (a
        // point on another body has its position in that body's frame in the geometry): which
        // rail a head or light barrier runs under, and the recorded points' body positions.
        let point_positions: Vec<[f64; 3]> = match &engine {
            DynamicsEngine::Rigid(_) => g.points().iter().map(|p| p.position).collect(),
            DynamicsEngine::Tree(engine) => {
                let mut k = vec![PointKinematics::default(); g.points().len()];
                engine.point_kinematics(&TreeState::zeros(g.coordinate_count()), &mut k);
                k.iter().map(|k| k.position.into()).collect()
            }
        };
        let rail_of =
            |i: usize| if point_positions[i][1] >= 0.0 { Rail::Outer } else { Rail::Inner };
        let mut heads: Vec<Head> = g
            .points()
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::SupportMagnet)
            .map(|(i, p)| Head {
                name: p.name.clone(),
                point: i,
                rail: rail_of(i),
                vehicle_position: point_positions[i],
                slot: 0,
            })
            .collect();
        let mut motors: Vec<Motor> = g
            .points()
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::Motor)
            .map(|(i, _)| Motor { point: i, rail: rail_of(i), slot: 0, head: None })
            .collect();
        // The stage points: every head, and every motor not at a head's body and body position
        // (the conveyor's motors sit at its magnets).
        let mut stage_points: Vec<usize> = Vec::new();
        let mut slot_of = |point: usize| {
            let at = (g.point_body(point), g.points()[point].position);
            match stage_points.iter().position(|&q| (g.point_body(q), g.points()[q].position) == at)
            {
                Some(slot) => slot,
                None => {
                    stage_points.push(point);
                    stage_points.len() - 1
                }
            }
        };
        for h in &mut heads {
            h.slot = slot_of(h.point);
        }
        for m in &mut motors {
            m.slot = slot_of(m.point);
            m.head = heads.iter().position(|h| h.slot == m.slot && h.rail == m.rail);
        }
        let coordinates = g.coordinate_count();
        let dynamics = match engine {
            DynamicsEngine::Rigid(engine) => {
                Dynamics::Rigid { selection: engine.select_points(&stage_points), engine }
            }
            DynamicsEngine::Tree(engine) => Dynamics::Tree { engine },
        };
        let joint_names: Vec<String> = g
            .bodies()
            .iter()
            .filter(|b| b.joint.kind.has_coordinate())
            .map(|b| b.name.clone())
            .collect();
        let base_parameters = InertialParameters::of_geometry(g);
        let parameters = match &scenario.start.load {
            Some(l) => base_parameters.with_load(l),
            None => base_parameters,
        };
        let n = heads.len();
        let mut controllers = Vec::with_capacity(n);
        for i in 0..n {
            let seed = scenario.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(i as u64);
            controllers.push(
                LevitationController::new(&design, &scenario.controller, seed)
                    .map_err(SetupError::Controller)?,
            );
        }
        let points = g.points().len();
        let model = PlantModel {
            dynamics,
            coordinates,
            joint_names,
            body_mass: total_mass(g) - g.mass(),
            magnet,
            heads,
            motors,
            normal_force: scenario.normal_force,
            stops: scenario.stops,
            guideway: scenario.guideway,
            gravity: scenario.gravity,
            stage_points,
            divergence_limits: scenario.divergence,
            spans: scenario
                .spans
                .clone()
                .map(|rails| SpanStates { rails, first: 2 * coordinates + n + 1 }),
            irregularity: scenario.irregularity.clone(),
            shares_spans: false,
        };
        let held = HeldState {
            parameters,
            voltages: vec![0.0; n],
            contacts: vec![Contact::None; n],
            propulsion: Propulsion::Off,
            point_forces: Vec::new(),
        };
        let work = Workspace {
            forces: vec![Vector3::zeros(); points],
            kinematics: vec![PointKinematics::default(); points],
            stage_kinematics: vec![PointKinematics::default(); model.stage_points.len()],
            head_gaps: Vec::with_capacity(n),
            magnet_inputs: vec![MagnetInput::default(); n],
            magnet_outputs: vec![PlantMagnetOutput::default(); n],
            head_rates: vec![(0.0, 0.0); n],
            sampled_kinematics: vec![PointKinematics::default(); points],
            gaps_state: Vec::with_capacity(2 * coordinates),
            gaps_valid: false,
            gaps_span_coordinates: Vec::new(),
            gaps_span_state: Vec::new(),
            sampled_rails: Vec::new(),
            observation: Observation::default(),
            observe_dx: Vec::new(),
            equations: Equations::default(),
            tree: TreeBuffers {
                state: TreeState::zeros(coordinates),
                equations: TreeEquations::zeros(coordinates),
                solver: Box::new(TreeSolver::of_geometry(g)),
            },
            jacobian: None,
            modal_forces: vec![0.0; model.spans.as_ref().map_or(0, SpanStates::count)],
            head_offsets: vec![RailOffset::default(); n],
            rail_loads: vec![0.0; n],
        };
        let mut plant = Plant { model, held, work, clamped_evaluations: 0 };
        let x = initial_state(scenario, &mut plant, &design, &mut controllers)?;
        let sample_period = 1.0 / scenario.controller.sample_frequency;
        let barrier_points: Vec<usize> = g
            .points()
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::LightBarrier)
            .map(|(i, _)| i)
            .collect();
        let encoder = if barrier_points.is_empty() {
            None
        } else {
            let rail = ReactionRail::new(&scenario.guideway, scenario.encoder)
                .map_err(SetupError::Encoder)?;
            let barriers = barrier_points
                .iter()
                .map(|&i| LightBarrier { name: g.points()[i].name.clone(), rail: rail_of(i) })
                .collect();
            let channels = (0..barrier_points.len()).map(ChannelKind::Single).collect();
            plant.update_gaps(&x);
            let positions: Vec<Vector3<f64>> =
                barrier_points.iter().map(|&i| plant.work.sampled_kinematics[i].position).collect();
            Some(Encoder::new(rail, barriers, channels, &positions).map_err(SetupError::Encoder)?)
        };
        let nb = barrier_points.len();
        let origin = Vector3::new(x[0], x[1], x[2]);
        let encoder_home = match &encoder {
            None => (0.0, 0.0),
            Some(e) => {
                let gw = &scenario.guideway;
                let mean = e
                    .barriers()
                    .iter()
                    .zip(e.readings())
                    .map(|(b, r)| {
                        gw.convert_arc_length(r.arc_length, Line::Rail(b.rail), Line::Centre)
                    })
                    .sum::<f64>()
                    / nb as f64;
                (gw.centre_line_arc_length(&origin), mean)
            }
        };
        let head_names: Vec<String> = plant.model.heads.iter().map(|h| h.name.clone()).collect();
        let (row_sources, columns, points) = schema(
            &plant.model.heads,
            &barrier_points,
            g,
            &point_positions,
            plant.spans().is_some(),
            plant.spans().is_some_and(|r| r.bends_sideways()),
        );
        let observer = RunObserver::new(scenario, &columns, &points, &head_names);
        let (samples, every) = samples_and_every(scenario, sample_period);
        let plant_spans = plant.spans().map(SpanWatch::new);
        Ok(Simulation {
            plant,
            controllers,
            design,
            x,
            time: 0.0,
            base_parameters,
            sample_period,
            integration: scenario.integration,
            workspace: Rk4Workspace::default(),
            x0: Vec::new(),
            state_events: 0,
            engine_kind,
            encoder,
            barrier_points,
            barrier_positions: vec![Vector3::zeros(); nb],
            barrier_velocities: vec![Vector3::zeros(); nb],
            row_buffer: Vec::new(),
            encoder_home,
            row_sources,
            timeline: scenario.timeline.clone(),
            samples,
            every,
            progress: Progress::new(n),
            columns,
            points,
            head_names,
            observer,
            span_watch: plant_spans,
            comfort_watch: ComfortWatch::new(1.0 / (every as f64 * sample_period)),
            scenario_file: scenario.file.clone(),
        })
    }
}
