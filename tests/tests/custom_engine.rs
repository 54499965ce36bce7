//! Runs on a caller-supplied dynamics engine (`Simulation::with_engine`):
//! the same results as the scenario's own engine, refusal of an engine built for other points,
//! and a vehicle with six support magnets and six motors through the run, the summary and
//! the figures.

use std::path::{Path, PathBuf};

use maglev_dynamics::Conveyor;
use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{Geometry, VehicleDynamics};
use maglev_report::{summary, write_run, SETTLING_BAND};
use maglev_sim::Scenario;
use maglev_sim::{
    check_engine, run, DynamicsEngine, EngineKind, RecordedRun, RunControl, Simulation, TimeSeries,
};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn straight_ride() -> Scenario {
    Scenario::read(&root().join("scenarios/straight-ride.json")).unwrap()
}

/// The example's six-head carrier and its lift-off scenario.
fn six_heads() -> Scenario {
    Scenario::read(&root().join("examples/custom-vehicle/scenario.json")).unwrap()
}

const SIX: [&str; 6] = [
    "magnet_front_left",
    "magnet_front_right",
    "magnet_middle_left",
    "magnet_middle_right",
    "magnet_rear_left",
    "magnet_rear_right",
];

fn tempdir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("maglev-custom-engine-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_supplied_engine_gives_the_same_run_as_the_scenarios_own() {
    let scenario = straight_ride();
    let own = run(&scenario).unwrap();
    assert_eq!(own.output.engine.name(), "generated");
    let calls = std::cell::Cell::new(0);
    let count = |_: f64| calls.set(calls.get() + 1);
    let mut sim =
        Simulation::with_engine(&scenario, DynamicsEngine::rigid(Conveyor::new())).unwrap();
    let mut record = TimeSeries::default();
    let output = sim.run(&mut record, &RunControl::new().progress(&count)).unwrap();
    let supplied = RecordedRun { record, output };
    assert!(calls.get() > 0);
    assert_eq!(supplied.output.engine, EngineKind::Custom);
    assert!(own.output.error().is_none() && supplied.output.error().is_none());
    assert_eq!(own.record.names(), supplied.record.names());
    // The same code on the same inputs: bit for bit.
    assert_eq!(own.record, supplied.record);
    assert_eq!(own.output.peaks, supplied.output.peaks);
    assert_eq!(own.output.state_events, supplied.output.state_events);
}

#[test]
fn an_engine_for_other_points_is_refused_with_the_difference() {
    let scenario = six_heads();
    let error = |engine: Box<dyn VehicleDynamics>| match Simulation::with_engine(&scenario, engine)
    {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    // The conveyor: its front magnets are 0.2 m further back.
    let e = error(Box::new(Conveyor::new()));
    for part in
        ["conveyor", "six-head-carrier", "vehicle.json", "magnet_front_left", "[0.5, 0.5, -0.08]"]
    {
        assert!(e.contains(part), "`{part}` not in: {e}");
    }
    let edited = |edit: &dyn Fn(&mut serde_json::Value)| scenario.geometry().edited(edit).unwrap();
    let points = |json: &mut serde_json::Value| json["points"].as_array_mut().unwrap().clone();
    let g = edited(&|json| json["points"].as_array_mut().unwrap().swap(2, 4));
    let e = error(Box::new(TapeDynamics::new(&g).unwrap()));
    assert!(
        e.contains("point 2 is `magnet_middle_left` in the geometry but `magnet_rear_left`"),
        "{e}"
    );
    let g: Geometry = edited(&|json| {
        let x = json["points"][3]["position"][0].as_f64().unwrap();
        json["points"][3]["position"][0] = (x + 0.01).into();
    });
    let e = error(Box::new(TapeDynamics::new(&g).unwrap()));
    assert!(
        e.contains("magnet_middle_right") && e.contains("position") || e.contains("at ["),
        "{e}"
    );
    let g = edited(&|json| json["points"][7]["kind"] = "sensor".into());
    let e = error(Box::new(ReferenceDynamics::new(&g)));
    assert!(e.contains("motor_front_right") && e.contains("Sensor"), "{e}");
    let g = edited(&|json| json["points"].as_array_mut().unwrap().truncate(14));
    let e = error(Box::new(ReferenceDynamics::new(&g)));
    assert!(e.contains("16 points, the engine 14") && e.contains("barrier_rear_right"), "{e}");
    let g = edited(&|json| {
        let mut all = points(json);
        all.push(serde_json::json!({ "name": "sensor_extra", "kind": "sensor", "position": [0.0, 0.0, 0.0] }));
        json["points"] = all.into();
    });
    let e = error(Box::new(ReferenceDynamics::new(&g)));
    assert!(e.contains("geometry lacks `sensor_extra`"), "{e}");
    // Mass and inertia are run-time inputs: a heavier copy of the geometry is accepted.
    let g = edited(&|json| {
        let mass = json["vehicle"]["mass"].as_f64().unwrap();
        json["vehicle"]["mass"] = (2.0 * mass).into();
    });
    check_engine(&scenario, &DynamicsEngine::rigid(TapeDynamics::new(&g).unwrap())).unwrap();
    assert!(Simulation::with_engine(
        &scenario,
        DynamicsEngine::rigid(TapeDynamics::new(&g).unwrap())
    )
    .is_ok());
}

#[test]
fn six_support_magnets_run_and_every_one_is_recorded_summarised_and_plotted() {
    let scenario = six_heads();
    let engine = TapeDynamics::new(scenario.geometry()).unwrap();
    let out = Simulation::with_engine(&scenario, DynamicsEngine::rigid(engine))
        .unwrap()
        .run_in_memory()
        .unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    assert_eq!(out.output.heads, SIX);
    assert_eq!(out.output.peaks.len(), 6);
    let record = &out.record;
    assert_eq!(record.magnets(), SIX);
    for name in SIX {
        for q in ["air_gap", "lateral_offset", "current_linkage", "voltage", "lift_force"] {
            assert!(record.names().contains(&format!("{q}.{name}")), "{q}.{name}");
        }
        let gap = record.column(&format!("air_gap.{name}")).unwrap();
        let last = *gap.last().unwrap();
        assert!((last - 2.5e-3).abs() < SETTLING_BAND, "{name}: final gap {last}");
        assert!(out.output.peaks.iter().all(|p| p.peak_current > 0.0));
    }
    // Each head carries its share: the lift forces at the end add up to the weight.
    let weight = (scenario.geometry().mass() + 30.0) * scenario.gravity();
    let lift: f64 = SIX
        .iter()
        .map(|n| *record.column(&format!("lift_force.{n}")).unwrap().last().unwrap())
        .sum();
    let motors: f64 = 6.0 * scenario.normal_force().force(2.5e-3);
    assert!((lift + motors - weight).abs() < 0.01 * weight, "lift {lift} + {motors} vs {weight}");

    let s = summary(&scenario, &out.output);
    let magnets = s["magnets"].as_object().unwrap();
    assert_eq!(magnets.keys().collect::<Vec<_>>(), SIX);
    assert_eq!(s["engine"], "custom");

    let dir = tempdir("six");
    let written = write_run(&dir, &scenario, &out).unwrap();
    let air_gaps = dir.join("air_gaps.svg");
    assert!(written.contains(&air_gaps));
    let svg = std::fs::read_to_string(&air_gaps).unwrap();
    for title in ["front left", "middle left", "middle right", "rear right"] {
        assert!(svg.contains(&format!(">\n{title}\n<")), "no panel `{title}`");
    }
    // One series (a polyline of more than two points) per panel, one panel per magnet.
    assert_eq!(series_lines(&svg), 6, "one air-gap panel per magnet");
    for file in ["current_linkage.svg", "voltage.svg", "lift_force.svg"] {
        let svg = std::fs::read_to_string(dir.join(file)).unwrap();
        assert_eq!(series_lines(&svg), 6, "{file}");
    }
    // The curve-ride figures of the same record (paths, lateral offsets of all six).
    let lines = maglev_report::guideway_polylines(scenario.guideway(), 0.05);
    let files = maglev_report::curve_ride_figures(record, &lines, &dir.join("curve")).unwrap();
    let lateral = files.iter().find(|p| p.ends_with("lateral_offsets.svg")).unwrap();
    let svg = std::fs::read_to_string(lateral).unwrap();
    assert_eq!(series_lines(&svg), 6);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The polylines of an SVG with more than two points: the series (tick marks and legend
/// samples have two).
fn series_lines(svg: &str) -> usize {
    svg.lines()
        .filter(|l| l.starts_with("<polyline"))
        .filter_map(|l| l.split("points=\"").nth(1)?.split('"').next())
        .filter(|p| p.split_whitespace().count() > 2)
        .count()
}
