//! A `Scenario` that exists has passed every check: a library user changes one only through
//! `Scenario::edited` (its JSON edited and checked again), `Scenario::from_value` or
//! `Scenario::with_geometry`, and a change that a file would not pass is refused the same way.

use std::path::Path;

use maglev_sim::Scenario;

fn straight_ride() -> Scenario {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    Scenario::read(&file).unwrap()
}

#[test]
fn an_edit_that_a_file_would_not_pass_is_refused_naming_the_field() {
    let s = straight_ride();
    let e = s.edited(|json| json["duration"] = (-1.0).into()).unwrap_err();
    assert_eq!(e.field, "duration", "{e}");
    assert!(e.to_string().contains("straight-ride.json"), "{e}");
    let e = s.edited(|json| json["controller"]["set_point"] = "2.5 mm".into()).unwrap_err();
    assert_eq!(e.field, "controller.set_point", "{e}");
    // The scenario itself is unchanged.
    assert_eq!(s.duration(), 5.0);
}

#[test]
fn an_edit_changes_what_it_says_and_nothing_else() {
    let s = straight_ride();
    let t = s.edited(|json| json["seed"] = 7.into()).unwrap();
    assert_eq!((s.seed(), t.seed()), (1, 7));
    assert_eq!(t.to_value()["seed"], 7);
    assert_eq!(t.duration(), s.duration());
    assert_eq!(t.timeline(), s.timeline());
    assert_eq!(t.geometry(), s.geometry());
    assert_eq!(t.file(), s.file());
    // The same JSON as a value, from the same place: the same scenario.
    let u = Scenario::from_value(s.file(), s.to_value()).unwrap();
    assert_eq!(u.timeline(), s.timeline());
    assert_eq!(u.geometry_file(), s.geometry_file());
}

#[test]
fn a_geometry_given_in_place_of_the_files_is_checked_with_the_scenario() {
    let s = straight_ride();
    let mass = |m: f64| s.geometry().edited(|json| json["vehicle"]["mass"] = m.into()).unwrap();
    let heavier = mass(s.geometry().mass() + 10.0);
    let t = s.with_geometry(heavier.clone()).unwrap();
    assert_eq!(t.geometry(), &heavier);
    assert_eq!(t.timeline(), s.timeline());
    // An edit of another field keeps the geometry given; an edit of `geometry` reads the file.
    let u = t.edited(|json| json["seed"] = 3.into()).unwrap();
    assert_eq!((u.geometry(), u.seed()), (&heavier, 3));
    let v = t.edited(|json| json["geometry"] = "../geometry/./conveyor.json".into()).unwrap();
    assert_eq!(v.geometry(), s.geometry());
    // A vehicle so heavy that no operating point carries it is the scenario's problem as a
    // file would be: refused when the simulation is set up, naming the design.
    let t = s.with_geometry(mass(1.0e4)).unwrap();
    let e = maglev_sim::Simulation::new(&t).err().expect("refused").to_string();
    assert!(e.contains("controller design"), "{e}");
}

/// A chain of `links` bodies, each a revolute joint on the last, hung on the conveyor.
fn chain_geometry(links: usize) -> serde_json::Value {
    let conveyor = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    let mut geometry: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&conveyor).unwrap()).unwrap();
    let inertia = serde_json::json!([[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]]);
    let bodies: Vec<serde_json::Value> = (0..links)
        .map(|i| {
            let parent = if i == 0 { "vehicle".to_string() } else { format!("link_{}", i - 1) };
            serde_json::json!({
                "name": format!("link_{i}"), "parent": parent, "mass": 0.01,
                "center_of_mass": [0.0, 0.0, 0.0], "inertia": inertia,
                "joint": { "type": "revolute", "axis": [0.0, 0.0, 1.0], "position": [0.0, 0.0, 0.01],
                           "stiffness": 1.0, "damping": 0.1 }
            })
        })
        .collect();
    geometry["name"] = "long-chain".into();
    geometry["bodies"] = bodies.into();
    geometry
}

/// A tree of more coordinates than a run takes is refused on every engine, naming the limit
/// and why (the CAS's limit; the recursive engine's cost), not as a failed self-check; a chain
/// of the most bodies a geometry file may have (1 024) is refused at once.
#[test]
fn a_tree_beyond_the_limit_of_a_run_is_refused_on_every_engine_naming_the_limit() {
    let limit = maglev_sim::MAX_SIMULATED_COORDINATES;
    assert_eq!(limit, maglev_sim::dynamics::MAX_DERIVED_COORDINATES);
    // The smallest refused, and the most bodies a geometry file may have.
    for links in [limit - 5, 1024] {
        let g = maglev_sim::dynamics::Geometry::from_value(
            Path::new("chain.json"),
            &chain_geometry(links),
        )
        .unwrap();
        assert_eq!(g.coordinate_count(), links + 6);
        for engine in ["tape", "reference"] {
            let s = Scenario::read(
                &Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json"),
            )
            .unwrap()
            .edited(|v| v["engine"] = engine.into())
            .unwrap()
            .with_geometry(g.clone())
            .unwrap();
            let e = maglev_sim::Simulation::new(&s).err().expect("refused");
            assert!(matches!(e, maglev_sim::SetupError::TooManyCoordinates { .. }), "{e}");
            let e = e.to_string();
            assert!(
                e.contains(&format!("{} coordinates", links + 6))
                    && e.contains(&format!("at most {limit}"))
                    && e.contains("--engine reference"),
                "{e}"
            );
            assert!(!e.contains("self-check"), "{e}");
        }
    }
}

/// Scenarios that would run without a word but make no sense are refused naming the field: a
/// run shorter than one controller sample, an acceleration "until" a negative speed, a vehicle
/// without motors told to move. (A load of no mass keeps its inertia: a study that sweeps the
/// load's mass from 0 means no load by it.)
#[test]
fn scenarios_that_would_run_without_a_word_but_make_no_sense_are_refused() {
    let s = straight_ride();
    let refused = |edit: &dyn Fn(&mut serde_json::Value)| s.edited(edit).unwrap_err();
    let e = refused(&|json| json["duration"] = 1e-5.into());
    assert_eq!(e.field, "duration", "{e}");
    assert!(e.to_string().contains("shorter than one sample"), "{e}");
    let e = refused(&|json| json["timeline"][2]["until_speed"] = (-1.0).into());
    assert_eq!(e.field, "timeline[2].until_speed", "{e}");
    // The conveyor with its motors made sensors cannot accelerate.
    let no_motors = s
        .geometry()
        .edited(|json| {
            for p in json["points"].as_array_mut().unwrap() {
                if p["kind"] == "motor" {
                    p["kind"] = "sensor".into();
                }
            }
        })
        .unwrap();
    let e = s.with_geometry(no_motors).unwrap_err();
    assert_eq!(e.field, "timeline[2]", "{e}");
    assert!(e.to_string().contains("no motor points"), "{e}");
}
