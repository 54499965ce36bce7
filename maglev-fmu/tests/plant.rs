//! The plant FMU's model, without the C layer: its exact directional derivatives against
//! central differences, its state events, snapshots, parameters, and the archive with its
//! model description (the FMPy tests in tests/python drive the same model through the
//! binary).

use std::io::Read;
use std::path::{Path, PathBuf};

use maglev_fmu::{
    export, ExportOptions, FmiVersion, Interface, Model, ModelKind, PlantFmu, Role, Severity,
};
use maglev_sim::Scenario;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn straight_ride() -> Scenario {
    Scenario::read(&root().join("scenarios/straight-ride.json")).unwrap()
}

fn started(interface: Interface) -> PlantFmu {
    started_on(straight_ride(), interface)
}

fn started_on(scenario: Scenario, interface: Interface) -> PlantFmu {
    let mut instance = PlantFmu::new(scenario, interface, FmiVersion::Two).unwrap();
    instance.setup_experiment(0.0).unwrap();
    instance.enter_initialization().unwrap();
    instance.exit_initialization().unwrap();
    instance
}

fn reference(instance: &PlantFmu, name: &str) -> u32 {
    instance.variables().reference(name).unwrap_or_else(|| panic!("no variable `{name}`"))
}

fn derivatives(instance: &mut PlantFmu, x: &[f64]) -> Vec<f64> {
    instance.set_continuous_states(x).unwrap();
    let mut dx = vec![0.0; x.len()];
    instance.derivatives(&mut dx).unwrap();
    dx
}

#[test]
fn directional_derivatives_are_the_differences_of_the_derivatives_and_outputs() {
    let mut instance = started(Interface::ModelExchange);
    instance.enter_continuous_time_mode().unwrap();
    let n = instance.state_count();
    let mut x0 = vec![0.0; n];
    instance.continuous_states(&mut x0).unwrap();
    // Just off the lower stops (free), moving, with currents: every block of the plant active.
    x0[2] += 2e-4;
    for (i, v) in x0[6..12].iter_mut().enumerate() {
        *v += 0.03 * (i as f64 - 2.5);
    }
    for v in &mut x0[12..] {
        *v += 40.0;
    }
    let largest = directional_derivatives_match_differences(&mut instance, &x0);
    println!("largest relative difference {largest:.1e}");
    let unknowns = unknowns(&instance);
    // By an input: x' is affine in the voltages and the thrust, so a difference of 1 V is
    // exact to rounding.
    instance.set_continuous_states(&x0).unwrap();
    for name in ["voltage.magnet_front_left", "thrust", "load_force.x", "load_force.z"] {
        let input = reference(&instance, name);
        let mut exact = vec![0.0; n];
        instance.directional_derivative(&unknowns[..n], &[input], &[1.0], &mut exact).unwrap();
        let u = instance.get_real(input).unwrap();
        instance.set_real(input, u + 1.0).unwrap();
        let above = derivatives(&mut instance, &x0);
        instance.set_real(input, u - 1.0).unwrap();
        let below = derivatives(&mut instance, &x0);
        instance.set_real(input, u).unwrap();
        for k in 0..n {
            let difference = (above[k] - below[k]) / 2.0;
            assert!(
                (exact[k] - difference).abs()
                    <= 1e-9 * above[k].abs().max(difference.abs()).max(1e-6),
                "d der({k}) / d {name}: {} exact, {difference}",
                exact[k]
            );
        }
        assert!(exact.iter().any(|v| *v != 0.0), "{name} moves nothing");
    }
}

/// On flexible spans (`scenarios/flexible-guideway.json`, a span on from its start, the spans
/// sagging and ringing): the spans' modes are states named and measured as the
/// linearisation's, every directional derivative, by the spans' states too, is the difference
/// of the derivatives and outputs, and the model structure found at the start lists every
/// dependency there.
#[test]
fn on_flexible_spans_the_modes_are_states_and_their_derivatives_exact() {
    let scenario = Scenario::read(&root().join("scenarios/flexible-guideway.json")).unwrap();
    let mut instance = started_on(scenario, Interface::ModelExchange);
    instance.enter_continuous_time_mode().unwrap();
    let n = instance.state_count();
    assert_eq!(n, 16 + 2 * 48);
    let list = instance.variables().list.clone();
    let state = |i: usize| list.iter().find(|v| v.role == Role::State(i)).unwrap();
    assert_eq!((state(16).name.as_str(), state(16).unit), ("span_mode.inner.1.1", "m"));
    assert_eq!(
        (state(n - 1).name.as_str(), state(n - 1).unit),
        ("span_mode_rate.outer.6.4", "m/s")
    );
    // The model structure, as the export writes it: from states about the start.
    let declared: std::collections::HashMap<u32, Vec<u32>> =
        instance.dependencies().into_iter().collect();
    let mut x0 = vec![0.0; n];
    instance.continuous_states(&mut x0).unwrap();
    // A span on (its heads over other spans than at the start), free of the stops, moving,
    // with currents, the spans deflected and moving.
    x0[0] += 2.0;
    x0[2] += 2e-4;
    x0[6] += 0.4;
    for v in &mut x0[12..16] {
        *v += 40.0;
    }
    for (j, v) in x0[16..].iter_mut().enumerate() {
        *v += 1e-5 * (0.3 + j as f64).sin();
    }
    let largest = directional_derivatives_match_differences(&mut instance, &x0);
    println!("flexible guideway: largest relative difference {largest:.1e}");
    // The model structure lists every dependency the Jacobian has here, a span away from the
    // start.
    let unknowns = unknowns(&instance);
    instance.set_continuous_states(&x0).unwrap();
    for j in 0..n {
        let known = list.iter().position(|v| v.role == Role::State(j)).unwrap() as u32;
        let mut exact = vec![0.0; unknowns.len()];
        instance.directional_derivative(&unknowns, &[known], &[1.0], &mut exact).unwrap();
        for (k, e) in exact.iter().enumerate() {
            let listed = declared.get(&unknowns[k]).is_some_and(|d| d.contains(&known));
            assert!(
                *e == 0.0 || listed,
                "{} depends on {} ({e}) but the model structure does not say so",
                list[unknowns[k] as usize].name,
                list[known as usize].name
            );
        }
    }
}

/// The value references of every derivative and output.
fn unknowns(instance: &PlantFmu) -> Vec<u32> {
    let list = &instance.variables().list;
    (0..list.len() as u32)
        .filter(|&r| {
            matches!(
                list[r as usize].role,
                Role::Derivative(_)
                    | Role::AirGap(_)
                    | Role::LateralOffset(_)
                    | Role::Current(_)
                    | Role::Speed
                    | Role::Pose(_)
            )
        })
        .collect()
}

/// Every derivative's and output's directional derivative by every state at `x0` against
/// central differences (within 1e-5 relative); the largest relative difference.
fn directional_derivatives_match_differences(instance: &mut PlantFmu, x0: &[f64]) -> f64 {
    let n = x0.len();
    let list = instance.variables().list.clone();
    let unknowns = unknowns(instance);
    instance.set_continuous_states(x0).unwrap();
    instance.new_discrete_states().unwrap_err(); // not in event mode: refused
    let values = |instance: &mut PlantFmu, x: &[f64]| -> Vec<f64> {
        instance.set_continuous_states(x).unwrap();
        unknowns.iter().map(|&r| instance.get_real(r).unwrap()).collect()
    };
    let mut largest = 0.0f64;
    for j in 0..n {
        let known = list.iter().position(|v| v.role == Role::State(j)).unwrap() as u32;
        instance.set_continuous_states(x0).unwrap();
        let mut exact = vec![0.0; unknowns.len()];
        instance.directional_derivative(&unknowns, &[known], &[1.0], &mut exact).unwrap();
        let h = if j < 3 { 1e-7 } else { 1e-6 * x0[j].abs().max(1.0) };
        let (mut up, mut down) = (x0.to_vec(), x0.to_vec());
        up[j] += h;
        down[j] -= h;
        let (above, below) = (values(instance, &up), values(instance, &down));
        for (k, e) in exact.iter().enumerate() {
            let difference = (above[k] - below[k]) / (2.0 * h);
            let error = (e - difference).abs() / difference.abs().max(1.0);
            largest = largest.max(error);
            assert!(
                error < 1e-5,
                "d {} / d {}: {e} exact, {difference} by differences",
                list[unknowns[k] as usize].name,
                list[known as usize].name
            );
        }
    }
    largest
}

#[test]
fn a_voltage_step_lifts_the_vehicle_through_two_state_events_per_head() {
    let mut instance = started(Interface::CoSimulation);
    let heads: Vec<u32> = instance
        .variables()
        .list
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.role, Role::Voltage(_)))
        .map(|(r, _)| r as u32)
        .collect();
    for &h in &heads {
        instance.set_real(h, 100.0).unwrap();
    }
    let gap = reference(&instance, "air_gap.magnet_front_left");
    let mut indicators = vec![0.0; instance.event_indicator_count()];
    instance.event_indicators(&mut indicators).unwrap();
    assert!(indicators.iter().all(|z| *z > 0.0), "{indicators:?}");
    assert!(instance.get_real(gap).unwrap() > 3.9e-3);
    let mut t = 0.0;
    for _ in 0..150 {
        instance.do_step(t, 2e-3).unwrap();
        t += 2e-3;
    }
    // On the upper stops (1.5 mm), pressed into them.
    let final_gap = instance.get_real(gap).unwrap();
    assert!(final_gap > 1.0e-3 && final_gap < 1.5e-3, "{final_gap}");
    instance.event_indicators(&mut indicators).unwrap();
    assert!(indicators.iter().all(|z| *z > 0.0), "{indicators:?}");
}

#[test]
fn a_snapshot_survives_its_bytes_and_replays_the_same_steps() {
    let mut instance = started(Interface::CoSimulation);
    let voltage = reference(&instance, "voltage.magnet_front_left");
    instance.set_real(voltage, 20.0).unwrap();
    let z = reference(&instance, "z");
    let mut t = 0.0;
    for _ in 0..20 {
        instance.do_step(t, 2e-3).unwrap();
        t += 2e-3;
    }
    let saved = instance.snapshot().unwrap();
    let bytes = saved.to_bytes();
    let run = |instance: &mut PlantFmu| -> Vec<u64> {
        (0..30)
            .map(|k| {
                instance.do_step(t + k as f64 * 2e-3, 2e-3).unwrap();
                instance.get_real(z).unwrap().to_bits()
            })
            .collect()
    };
    let first = run(&mut instance);
    instance.restore(&maglev_fmu::Snapshot::from_bytes(&bytes).unwrap()).unwrap();
    assert_eq!(run(&mut instance), first);
    assert!(maglev_fmu::Snapshot::from_bytes(b"{\"time\": 1}").is_err());
}

#[test]
fn scenario_parameters_rebuild_the_plant_and_bad_ones_name_their_field() {
    // A stronger magnet model: at rest on the stops it takes weight off them.
    let mut stock = started(Interface::ModelExchange);
    let mut instance =
        PlantFmu::new(straight_ride(), Interface::ModelExchange, FmiVersion::Two).unwrap();
    instance.enter_initialization().unwrap();
    let scale = reference(&instance, "/magnet/force_scale");
    instance.set_real(scale, 1.5).unwrap();
    instance.exit_initialization().unwrap();
    let gap = reference(&instance, "air_gap.magnet_front_left");
    assert!(instance.get_real(gap).unwrap() < stock.get_real(gap).unwrap());
    // A number the scenario's checks refuse.
    let mut instance =
        PlantFmu::new(straight_ride(), Interface::ModelExchange, FmiVersion::Two).unwrap();
    instance.enter_initialization().unwrap();
    let entry = reference(&instance, "/guideway/entry_length");
    instance.set_real(entry, -3.0).unwrap();
    let e = instance.exit_initialization().unwrap_err();
    assert_eq!(e.severity, Severity::Error);
    assert!(e.message.contains("entry_length"), "{}", e.message);
    // The load's own parameter.
    let mut instance =
        PlantFmu::new(straight_ride(), Interface::ModelExchange, FmiVersion::Two).unwrap();
    instance.enter_initialization().unwrap();
    instance.set_real(reference(&instance, "load.mass"), -1.0).unwrap();
    let e = instance.exit_initialization().unwrap_err();
    assert!(e.message.contains("load.mass"), "{}", e.message);
    // Parameters are fixed once initialised; an output is never set.
    let mut instance = started(Interface::ModelExchange);
    assert!(instance.set_real(reference(&instance, "load.mass"), 3.0).is_err());
    assert!(instance.set_real(gap, 3.0).is_err());
    assert!(instance
        .set_real(reference(&instance, "voltage.magnet_front_left"), f64::NAN)
        .is_err());
    assert!(instance.get_real(10_000).is_err());
}

fn description_of(dir: &Path) -> String {
    let binary = dir.join("libmaglev_fmu_abi.so");
    std::fs::write(&binary, b"not a real binary: the archive only carries it").unwrap();
    let out = dir.join("plant.fmu");
    let options = ExportOptions { fmi: FmiVersion::Two, model: ModelKind::Plant, binary };
    let made = export(&root().join("scenarios/straight-ride.json"), &options, &out).unwrap();
    assert_eq!(made.states, 16);
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    let names: Vec<String> = archive.file_names().map(|n| n.unwrap().into_owned()).collect();
    for name in [
        "modelDescription.xml",
        "binaries/linux64/maglev.so",
        "resources/scenario.json",
        "resources/geometry.json",
        "resources/magnet-table.json",
        "resources/maglev-fmu.json",
    ] {
        assert!(names.iter().any(|n| n == name), "{name} not in {names:?}");
    }
    let mut text = String::new();
    archive.by_name("modelDescription.xml").unwrap().read_to_string(&mut text).unwrap();
    assert!(text.contains(&made.guid));
    text
}

#[test]
fn the_archive_holds_a_consistent_model_description() {
    let dir = tempfile::tempdir().unwrap();
    let text = description_of(dir.path());
    let doc = roxmltree::Document::parse(&text).unwrap();
    let variables: Vec<roxmltree::Node> =
        doc.descendants().filter(|n| n.has_tag_name("ScalarVariable")).collect();
    // Value references are the positions; names are unique.
    let mut names = std::collections::HashSet::new();
    for (i, v) in variables.iter().enumerate() {
        assert_eq!(v.attribute("valueReference"), Some(i.to_string().as_str()));
        assert!(names.insert(v.attribute("name").unwrap()), "{:?}", v.attribute("name"));
    }
    let variable = |index: &str| variables[index.parse::<usize>().unwrap() - 1];
    // Every derivative names its state, which is a continuous local; each is listed once
    // in <Derivatives> in the order of the states.
    let structure = doc.descendants().find(|n| n.has_tag_name("ModelStructure")).unwrap();
    let section = |tag: &str| -> Vec<roxmltree::Node> {
        structure
            .children()
            .find(|n| n.has_tag_name(tag))
            .unwrap()
            .children()
            .filter(|n| n.has_tag_name("Unknown"))
            .collect()
    };
    let derivatives = section("Derivatives");
    assert_eq!(derivatives.len(), 16);
    // The states: what the derivatives are derivatives of.
    let states: std::collections::HashSet<&str> =
        doc.descendants().filter_map(|n| n.attribute("derivative")).collect();
    for unknown in &derivatives {
        let derivative = variable(unknown.attribute("index").unwrap());
        let real = derivative.children().find(|n| n.has_tag_name("Real")).unwrap();
        let state = variable(real.attribute("derivative").unwrap());
        assert_eq!(
            derivative.attribute("name").unwrap(),
            format!("der({})", state.attribute("name").unwrap())
        );
        assert_eq!(state.attribute("variability"), Some("continuous"));
        // Dependencies are states and inputs only.
        for d in unknown.attribute("dependencies").unwrap().split_whitespace() {
            let on = variable(d);
            assert!(
                on.attribute("causality") == Some("input") || states.contains(d),
                "{} depends on {}",
                derivative.attribute("name").unwrap(),
                on.attribute("name").unwrap()
            );
        }
    }
    // Outputs are exactly the variables of causality output.
    let outputs: Vec<&str> = section("Outputs")
        .iter()
        .map(|u| variable(u.attribute("index").unwrap()).attribute("name").unwrap())
        .collect();
    let declared: Vec<&str> = variables
        .iter()
        .filter(|v| v.attribute("causality") == Some("output"))
        .map(|v| v.attribute("name").unwrap())
        .collect();
    assert_eq!(outputs, declared);
    // Initial unknowns ascend (the standard requires their order).
    let initial: Vec<usize> = section("InitialUnknowns")
        .iter()
        .map(|u| u.attribute("index").unwrap().parse().unwrap())
        .collect();
    assert!(initial.windows(2).all(|w| w[0] < w[1]));
    // The same model gives the same archive's description (and GUID).
    let again = tempfile::tempdir().unwrap();
    assert_eq!(description_of(again.path()), text);
}

#[test]
fn resource_locations_are_read_as_file_uris() {
    use maglev_fmu::resource_folder;
    assert_eq!(
        resource_folder("file:///tmp/a%20b/resources").unwrap(),
        Path::new("/tmp/a b/resources")
    );
    assert_eq!(resource_folder("file:/tmp/x").unwrap(), Path::new("/tmp/x"));
    assert_eq!(resource_folder("file://localhost/tmp/x").unwrap(), Path::new("/tmp/x"));
    assert!(resource_folder("http://example.com/x").is_err());
    let e = maglev_fmu::instantiate("file:///nowhere/at/all", "{guid}", Interface::ModelExchange)
        .err()
        .unwrap();
    assert!(e.message.contains("/nowhere/at/all"), "{}", e.message);
}

/// The event indicators say exactly when the stops' contacts switch: at states about the lower
/// and the upper stop, pressing in and pulling away, free and in contact, an indicator is at
/// or below zero if and only if `update_contacts` changes that head's contact.
#[test]
fn event_indicators_cross_zero_exactly_where_a_contact_switches() {
    use maglev_sim::plant::track::Contact;
    let mut plant = maglev_sim::OpenLoopPlant::new(&straight_ride()).unwrap();
    let nc = plant.coordinate_count();
    let start = plant.start_state().to_vec();
    let heads = plant.head_names().len();
    let mut indicators = vec![0.0; 2 * heads];
    let (mut checked, mut switched) = (0, 0);
    // z up: a larger z is a smaller gap. From about the lower stop (the start presses it) up
    // to about the upper one (2.5 mm higher).
    for dz in [-2e-5, -2e-6, 0.0, 2e-6, 2e-5, 2.45e-3, 2.5e-3, 2.52e-3, 2.6e-3] {
        for rate in [-0.05, -1e-3, 0.0, 1e-3, 0.05] {
            for contact in [Contact::None, Contact::Lower, Contact::Upper] {
                let mut x = start.clone();
                x[2] += dz;
                x[nc + 2] = rate;
                plant.set_contacts(&vec![contact; heads]);
                plant.event_indicators(&x, &mut indicators);
                plant.update_contacts(&x);
                for (h, now) in plant.contacts().iter().enumerate() {
                    let fires = indicators[2 * h] <= 0.0 || indicators[2 * h + 1] <= 0.0;
                    assert_eq!(
                        fires,
                        *now != contact,
                        "head {h}, dz {dz}, rate {rate}, from {contact:?} to {now:?}: {:?}",
                        &indicators[2 * h..2 * h + 2]
                    );
                    checked += 1;
                    switched += usize::from(*now != contact);
                }
            }
        }
    }
    assert!(switched > 10 && switched < checked - 10, "{switched} of {checked} switched");
}

/// A force on the load: pressed down onto its lower stops by 400 N, the resting vehicle
/// sinks by that force over the four stops' stiffness (the magnets' own force changes by a
/// fraction of a per cent over those micrometres); pushed forward 0.25 m above O, it pitches:
/// the front and rear heads' gaps move apart, their mean stays.
#[test]
fn a_force_on_the_load_presses_the_stops_and_pitches_the_vehicle() {
    let run = |parameters: &[(&str, f64)], inputs: &[(&str, f64)]| -> Vec<f64> {
        let mut fmu =
            PlantFmu::new(straight_ride(), Interface::CoSimulation, FmiVersion::Two).unwrap();
        fmu.setup_experiment(0.0).unwrap();
        fmu.enter_initialization().unwrap();
        for (name, value) in parameters {
            fmu.set_real(reference(&fmu, name), *value).unwrap();
        }
        fmu.exit_initialization().unwrap();
        for (name, value) in inputs {
            fmu.set_real(reference(&fmu, name), *value).unwrap();
        }
        let mut t = 0.0;
        for _ in 0..50 {
            fmu.do_step(t, 1e-3).unwrap();
            t += 1e-3;
        }
        ["air_gap.magnet_front_left", "air_gap.magnet_rear_left"]
            .iter()
            .map(|g| fmu.get_real(reference(&fmu, g)).unwrap())
            .collect()
    };
    let stock = run(&[], &[]);
    let pressed = run(&[], &[("load_force.z", -400.0)]);
    let stiffness = 2e7;
    let expected = 400.0 / (4.0 * stiffness);
    for (p, s) in pressed.iter().zip(&stock) {
        let sunk = p - s;
        assert!((sunk - expected).abs() < 0.02 * expected, "sank {sunk} m, expected {expected}");
    }
    let pushed = run(&[("load.z", 0.25)], &[("load_force.x", 400.0)]);
    let (front, rear) = (pushed[0] - stock[0], pushed[1] - stock[1]);
    assert!(front.abs() > 1e-7 && front * rear < 0.0, "front {front}, rear {rear}");
    assert!((front + rear).abs() < 0.05 * (front - rear).abs(), "front {front}, rear {rear}");
}

/// The plant FMU takes an irregular profile and flexible spans, but refuses rail joints before
/// it writes anything, naming the file and the field; a measured profile file goes into the
/// archive's resources with the geometry, so the FMU needs nothing outside itself.
#[test]
fn the_plant_fmu_refuses_rail_joints_naming_the_field() {
    let dir = std::env::temp_dir().join(format!("maglev-fmu-joints-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let binary = dir.join("libmaglev_fmu_abi.so");
    std::fs::write(&binary, b"not a real binary: the archive only carries it").unwrap();
    let options = ExportOptions { fmi: FmiVersion::Two, model: ModelKind::Plant, binary };
    let text = std::fs::read_to_string(root().join("scenarios/flexible-guideway.json")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["geometry"] = root().join("geometry/conveyor.json").to_string_lossy().into();
    json["magnet"]["table"] = root().join("geometry/hybrid-magnet.json").to_string_lossy().into();
    let mut export_with = |irregularity: serde_json::Value| {
        json["guideway"]["irregularity"] = irregularity;
        let file = dir.join("rails.json");
        std::fs::write(&file, json.to_string()).unwrap();
        let out = dir.join("plant.fmu");
        let _ = std::fs::remove_file(&out);
        (export(&file, &options, &out), out)
    };
    let profile = serde_json::json!({ "roughness": 1e-8, "cutoff": 0.8, "roll_off": 0.02 });
    let (made, out) = export_with(profile);
    assert_eq!(made.unwrap().states, 16 + 2 * 48);
    assert!(out.is_file());
    // A measured profile, named relative to the scenario, carried into resources/.
    let csv = "arc_length,height\n0,0\n4,0.00001\n8,-0.00001\n20,0\n";
    std::fs::write(dir.join("rails.csv"), csv).unwrap();
    let (made, out) = export_with(serde_json::json!({ "profile": "rails.csv" }));
    made.unwrap();
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    let mut carried = String::new();
    archive.by_name("resources/rail-profile.csv").unwrap().read_to_string(&mut carried).unwrap();
    assert_eq!(carried, csv);
    let mut scenario = String::new();
    archive.by_name("resources/scenario.json").unwrap().read_to_string(&mut scenario).unwrap();
    assert!(scenario.contains("\"rail-profile.csv\""), "{scenario}");
    let joints = serde_json::json!({ "joints": { "spacing": 0.25, "height_rms": 1e-5 } });
    let (refused, out) = export_with(joints);
    let Err(e) = refused else { panic!("rail joints exported") };
    let e = e.to_string();
    assert!(e.contains("rails.json") && e.contains("guideway.irregularity.joints"), "{e}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
