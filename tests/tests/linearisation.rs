//! The linearisation of the whole vehicle and the closed loop of all heads' sampled
//! controllers on it (`maglev_sim::linearise_scenario`, `design_closed_loop`), against
//! independent references: the per-head design's analytic linearisation (eqs. 3-4) and its
//! sampled loop for the rigid conveyor, whose heave is one head on a quarter of the mass; and
//! the response the nonlinear simulation gives to a small load step on the sprung conveyor.

use std::path::Path;

use maglev_geometry::Document;
use maglev_sim::{controller_design, design_closed_loop, linearise_scenario, run, Scenario};
use nalgebra::Complex;

mod common;
use common::fit_mode;

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name);
    Scenario::read(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The rigid conveyor heaving (every head's gap and coil alike): the whole vehicle's linearised
/// heave is the per-head design's plant, eqs. 3-4 on a quarter of the mass.
#[test]
fn the_rigid_vehicles_heave_is_the_per_head_design_plant() {
    let s = scenario("straight-ride.json");
    let d = controller_design(&s).unwrap();
    let (lin, _) = design_closed_loop(&s, &d).unwrap();
    let index = |name: &str| lin.states.iter().position(|n| n == name).unwrap();
    let (z, z_rate) = (index("z"), index("z'"));
    let thetas: Vec<usize> =
        (0..lin.states.len()).filter(|&i| lin.states[i].starts_with("current_linkage.")).collect();
    assert_eq!(thetas.len(), 4);
    // delta = -z (+ const), delta' = -z', theta on every coil: the heave direction of each.
    let direction = |k: usize| {
        let mut v = vec![0.0; lin.states.len()];
        match k {
            0 => v[z] = -1.0,
            1 => v[z_rate] = -1.0,
            _ => thetas.iter().for_each(|&i| v[i] = 1.0),
        }
        nalgebra::DVector::from_vec(v)
    };
    // Read back on the first head: delta from -z, delta' from -z', theta from coil 1.
    let read = |x: &nalgebra::DVector<f64>, k: usize| match k {
        0 => -x[z],
        1 => -x[z_rate],
        _ => x[thetas[0]],
    };
    let design_a = d.linearisation.a_matrix(true);
    for j in 0..3 {
        let column = &lin.a * direction(j);
        for i in 0..3 {
            let (ours, design) = (read(&column, i), design_a[(i, j)]);
            let scale = design_a.row(i).amax();
            assert!(
                (ours - design).abs() <= 1e-5 * scale,
                "A[{i}][{j}]: {ours} from the whole vehicle, {design} from the design"
            );
        }
        // Every coil sees the same: the heave stays a heave.
        for &t in &thetas {
            assert!(
                (column[t] - column[thetas[0]]).abs() <= 1e-8 * column[thetas[0]].abs().max(1.0)
            );
        }
    }
    // b: a volt on every coil.
    let mut u = nalgebra::DVector::zeros(4);
    u.fill(1.0);
    let column = &lin.b * u;
    let design_b = d.linearisation.b_vector(true);
    assert!((column[thetas[0]] - design_b[2]).abs() <= 1e-6 * design_b[2].abs());
    // The air gap of each head falls as z rises.
    for h in 0..4 {
        assert!((lin.c[(h, z)] + 1.0).abs() < 1e-6, "C[{h}][z] = {}", lin.c[(h, z)]);
    }
}

fn contains(eigenvalues: &[Complex<f64>], z: Complex<f64>, tolerance: f64) -> bool {
    eigenvalues.iter().any(|e| (e - z).norm() <= tolerance * z.norm().max(1e-3))
}

/// The whole rigid vehicle's closed loop holds the per-head sampled loop's eigenvalues (its
/// heave), and one neutral eigenvalue z = 1: four integrators on three vertical degrees of
/// freedom leave their warp combination (diagonal heads against each other) with nothing to
/// act on.
#[test]
fn the_rigid_vehicles_closed_loop_holds_the_per_head_loop_and_one_neutral_warp_mode() {
    let s = scenario("straight-ride.json");
    let d = controller_design(&s).unwrap();
    let (_, whole) = design_closed_loop(&s, &d).unwrap();
    let per_head = d.sampled_loop.as_ref().unwrap();
    for &z in &per_head.eigenvalues {
        assert!(contains(&whole.eigenvalues, z, 1e-5), "{z} of the per-head loop is missing");
    }
    let neutral = whole.eigenvalues.iter().filter(|z| (*z - Complex::new(1.0, 0.0)).norm() < 1e-9);
    assert_eq!(neutral.count(), 1, "{:?}", whole.eigenvalues);
    let others = whole.eigenvalues.iter().filter(|z| (*z - Complex::new(1.0, 0.0)).norm() >= 1e-9);
    assert!(others.map(|z| z.norm()).fold(0.0, f64::max) < 1.0);
    assert!(whole.coupling < 1e-3, "coupling {}", whole.coupling);
}

/// The sprung conveyor designed on each module's two-mass plant: its four alike modules heave
/// together as one head's module and carriage share do, so every eigenvalue of the per-head
/// sampled loop (built from the design's own two-mass model) is one of the whole vehicle's
/// loop (built from the tree engine, the magnets and the plant's voltage equations): an
/// independent check of the two-mass model and of the per-head loop's states.
#[test]
fn the_sprung_vehicles_closed_loop_holds_each_heads_two_mass_loop() {
    let s = scenario("sprung-straight-ride.json");
    let d = controller_design(&s).unwrap();
    assert!(d.suspension.is_some(), "designed on the two-mass plant");
    let (_, whole) = design_closed_loop(&s, &d).unwrap();
    let per_head = d.sampled_loop.as_ref().unwrap();
    assert_eq!(per_head.eigenvalues.len(), 9, "7 states and the suspension's 2");
    for &z in per_head.eigenvalues.iter().filter(|z| z.norm() > 1e-6) {
        assert!(contains(&whole.eigenvalues, z, 1e-4), "{z} of the per-head loop is missing");
    }
    assert!(whole.spectral_radius < 1.0);
}

/// A 1 kg load put on the sprung conveyor levitating at rest, without sensor noise: after the
/// fast modes have died out, the carriage's heave rings down at the slowest symmetric mode of
/// the whole closed loop, whose decay rate and frequency the linearisation predicts to 5 %.
#[test]
fn the_sprung_vehicles_slowest_mode_is_that_of_the_simulated_step() {
    let geometry = concat!(env!("CARGO_MANIFEST_DIR"), "/../geometry/sprung-conveyor.json");
    let table = concat!(env!("CARGO_MANIFEST_DIR"), "/../geometry/hybrid-magnet.json");
    let text = format!(
        r#"{{ "geometry": "{geometry}", "magnet": {{ "model": "hybrid", "table": "{table}" }},
             "controller": {{ "set_point": 0.0025, "gap_noise_rms": 0.0,
                              "current_noise_rms": 0.0 }},
             "guideway": {{ "entry_length": 10.0 }},
             "start": {{ "position": [-5.0, 2.5], "levitating": true }},
             "timeline": [ {{ "time": 0.2, "event": "load_on", "mass": 1.0, "position": [0, 0, 0],
                             "inertia": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]] }} ],
             "duration": 1.2, "output_rate": 5000 }}"#
    );
    let s = Scenario::from_document(&Document::parse("step.json".as_ref(), &text).unwrap())
        .unwrap_or_else(|e| panic!("{e}"));
    let d = controller_design(&s).unwrap();
    let (_, whole) = design_closed_loop(&s, &d).unwrap();
    // The slowest oscillating mode of the whole loop.
    let slowest = whole
        .s_plane()
        .into_iter()
        .filter(|p| p.im > 1.0 && p.re.is_finite())
        .max_by(|a, b| a.re.total_cmp(&b.re))
        .unwrap();
    let out = run(&s).unwrap();
    assert!(out.output.error().is_none() && out.output.violations.is_empty());
    let t = out.record.column("time").unwrap();
    let z = out.record.column("z").unwrap();
    // From 0.15 s after the step (the next mode, about twice as fast, down by e^-3 against it)
    // for 0.3 s.
    let y: Vec<f64> =
        t.iter().zip(&z).filter(|(&t, _)| (0.35..0.65).contains(&t)).map(|(_, z)| *z).collect();
    let (growth, frequency) = fit_mode(&y, 1.0 / 5000.0);
    let decay = -growth;
    let (predicted_decay, predicted_frequency) = (-slowest.re, slowest.im);
    assert!(
        (decay - predicted_decay).abs() < 0.05 * predicted_decay,
        "decay {decay} 1/s simulated, {predicted_decay} 1/s predicted"
    );
    assert!(
        (frequency - predicted_frequency).abs() < 0.05 * predicted_frequency,
        "frequency {frequency} rad/s simulated, {predicted_frequency} rad/s predicted"
    );
    assert!(whole.is_stable());
}

#[test]
fn linearising_where_the_vehicle_does_not_levitate_is_refused() {
    let s = scenario("sprung-straight-ride.json");
    let e = linearise_scenario(&s, Some(0.5)).unwrap_err().to_string();
    assert!(e.contains("sprung-straight-ride.json") && e.contains("not levitating"), "{e}");
    assert!(e.contains("t = 0.5 s"), "{e}");
    let e = linearise_scenario(&s, Some(7.0)).unwrap_err().to_string();
    assert!(e.contains("outside"), "{e}");
    // Levitating at the end, unloaded: the linearisation of 24 states, 4 inputs, 4 outputs.
    let lin = linearise_scenario(&s, None).unwrap();
    assert_eq!((lin.a.nrows(), lin.b.ncols(), lin.c.nrows()), (24, 4, 4));
    assert!(lin.states.contains(&"joint.module_front_left".to_string()));
    assert!(lin.states.contains(&"joint_rate.module_rear_right".to_string()));
}

/// Without dampers the per-head design does not hold the sprung conveyor: the whole loop has
/// growing modes (the carriage on its springs, pumped by the controllers' delay), and the
/// nonlinear simulation of a small off-centre load grows at the rate they predict.
#[test]
fn an_undamped_suspension_is_predicted_unstable_and_its_simulation_grows() {
    let mut geometry: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json"),
        )
        .unwrap(),
    )
    .unwrap();
    // Undamped springs, and unlike (8000 to 9500 N/m) so that the heads are designed on a share
    // of the mass (alike, each head's two-mass loop would be refused at once, tested in
    // maglev-cli/tests/whole_vehicle.rs).
    for (i, body) in geometry["bodies"].as_array_mut().unwrap().iter_mut().enumerate() {
        body["joint"]["damping"] = serde_json::json!(0.0);
        body["joint"]["stiffness"] = serde_json::json!(8000.0 + 500.0 * i as f64);
    }
    let dir = std::env::temp_dir().join(format!("maglev-undamped-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let geometry_path = dir.join("undamped.json");
    std::fs::write(&geometry_path, geometry.to_string()).unwrap();
    let table = concat!(env!("CARGO_MANIFEST_DIR"), "/../geometry/hybrid-magnet.json");
    let text = format!(
        r#"{{ "geometry": "{}", "magnet": {{ "model": "hybrid", "table": "{table}" }},
             "controller": {{ "set_point": 0.0025, "gap_noise_rms": 0.0,
                              "current_noise_rms": 0.0 }},
             "guideway": {{ "entry_length": 10.0 }},
             "start": {{ "position": [-5.0, 2.5], "levitating": true }},
             "timeline": [ {{ "time": 0.2, "event": "load_on", "mass": 1.0,
                             "position": [0.1, 0.05, 0],
                             "inertia": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]] }} ],
             "duration": 12.0, "output_rate": 100 }}"#,
        geometry_path.display()
    );
    let s = Scenario::from_document(&Document::parse("undamped.json".as_ref(), &text).unwrap())
        .unwrap_or_else(|e| panic!("{e}"));
    let d = controller_design(&s).unwrap();
    assert!(d.sampled_loop.as_ref().unwrap().is_stable(), "each head's loop alone is stable");
    let (_, whole) = design_closed_loop(&s, &d).unwrap();
    assert!(!whole.is_stable(), "radius {}", whole.spectral_radius);
    let growth: Vec<f64> =
        whole.s_plane().iter().filter(|p| p.re > 0.0 && p.im > 0.0).map(|p| p.re).collect();
    assert!(!growth.is_empty());
    let fastest = growth.iter().copied().fold(0.0, f64::max);
    let out = run(&s).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let t = out.record.column("time").unwrap();
    let z = out.record.column("z").unwrap();
    // The heave's peak-to-peak over each second from 2 s on, and its growth rate.
    let swing = |from: f64| {
        let w: Vec<f64> = t
            .iter()
            .zip(&z)
            .filter(|(&t, _)| (from..from + 1.0).contains(&t))
            .map(|(_, z)| *z)
            .collect();
        w.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - w.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let rate = (swing(10.0) / swing(2.0)).ln() / 8.0;
    assert!(rate > 0.0, "the heave does not grow: {} m then {} m", swing(2.0), swing(10.0));
    // Several growing modes superpose in z: its growth lies within the predicted rates.
    let slowest = growth.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        rate > 0.7 * slowest && rate < 1.3 * fastest,
        "simulated growth {rate} 1/s, predicted {slowest} to {fastest} 1/s"
    );
}

/// Compares an exact linearisation with central differences of the plant, row by row relative
/// to each row's largest entry; returns the largest relative difference.
fn compare_with_differences(
    name: &str,
    exact: &maglev_sim::Linearisation,
    differences: &maglev_sim::Linearisation,
) -> f64 {
    let mut largest = 0.0f64;
    for (ours, theirs, what) in [
        (&exact.a, &differences.a, "A"),
        (&exact.b, &differences.b, "B"),
        (&exact.c, &differences.c, "C"),
    ] {
        assert_eq!(ours.shape(), theirs.shape(), "{name}: {what}");
        for i in 0..ours.nrows() {
            let scale = theirs.row(i).amax().max(ours.row(i).amax()).max(1e-9);
            for j in 0..ours.ncols() {
                let error = (ours[(i, j)] - theirs[(i, j)]).abs() / scale;
                largest = largest.max(error);
                assert!(
                    error < 1e-5,
                    "{name}: {what}[{i}][{j}] (row {}): {} exact, {} by differences",
                    exact.states.get(i).map_or("?", |s| s.as_str()),
                    ours[(i, j)],
                    theirs[(i, j)]
                );
            }
        }
    }
    largest
}

/// The plant's exact Jacobian (the CAS's derivatives of the mechanics chained with the
/// magnets', the guideway's, the stops' and the drive's) against central differences of the
/// whole plant, every entry of A, B and C: at the straight ride's levitation point, on the
/// sprung conveyor (once more with 25 kg off centre), and in the curve ride's bend, where the
/// electromagnet, the lateral offsets and the turning rail normal come in.
#[test]
fn the_exact_plant_jacobian_matches_central_differences_of_the_plant() {
    for (name, load) in [
        ("straight-ride.json", None),
        ("sprung-straight-ride.json", None),
        ("sprung-straight-ride.json", Some(25.0)),
    ] {
        let mut s = maglev_sim::levitating_at_rest(&scenario(name));
        if let Some(mass) = load {
            s = s
                .edited(|json| {
                    json["start"]["load"] = serde_json::json!({
                        "mass": mass,
                        "position": [0.1, -0.05, -0.1],
                        "inertia": [[0.2, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.2]]
                    })
                })
                .unwrap();
        }
        let d = controller_design(&s).unwrap();
        let mut sim = maglev_sim::Simulation::new(&s).unwrap();
        let heads = sim.plant().heads().len();
        sim.hold_voltages(&vec![d.operating_point.voltage; heads]);
        let exact = sim.linearisation().unwrap();
        let differences = sim.linearisation_by_differences().unwrap();
        let largest = compare_with_differences(name, &exact, &differences);
        println!("{name}: largest relative difference {largest:.1e}");
        // Open loop, the levitation is unstable: a positive real pole, the same in both.
        let unstable = |l: &maglev_sim::Linearisation| {
            l.eigenvalues
                .iter()
                .filter(|e| e.im == 0.0 && e.re > 1.0)
                .map(|e| e.re)
                .fold(0.0, f64::max)
        };
        let (ours, theirs) = (unstable(&exact), unstable(&differences));
        assert!(ours > 1.0, "{name}: no unstable levitation pole in {:?}", exact.eigenvalues);
        assert!(
            (ours - theirs).abs() <= 1e-6 * ours,
            "{name}: {ours} exact, {theirs} by differences"
        );
    }
    // In the bend, moving (the curve ride at 12 s; on the entry straight the lateral offsets are
    // near zero, where the electromagnet's G(|eps|) has a kink that differences straddle),
    // and on the straight ride during its
    // acceleration (speed control on).
    for (name, at) in [("curve-ride.json", 12.0), ("straight-ride.json", 1.2)] {
        let s = scenario(name);
        let exact = maglev_sim::linearise_scenario(&s, Some(at)).unwrap();
        let differences = maglev_sim::linearise_scenario_by_differences(&s, Some(at)).unwrap();
        assert_eq!(exact.operating_point, differences.operating_point, "{name}");
        let largest = compare_with_differences(name, &exact, &differences);
        println!("{name} at {at} s: largest relative difference {largest:.1e}");
    }
}

/// The plant's exact Jacobian where the linearisation does not go: the vehicles at rest on
/// their lower stops before lift-off (every head in contact, the stops' stiffness and damping in
/// the derivative), on the rigid conveyor and on the sprung one, whose magnets sit on the
/// modules' prismatic joints.
#[test]
fn the_exact_plant_jacobian_matches_differences_on_the_stops() {
    for name in ["straight-ride.json", "sprung-straight-ride.json"] {
        let s = scenario(name);
        let mut sim = maglev_sim::Simulation::new(&s).unwrap();
        assert!(
            sim.plant().held().contacts.iter().all(|c| *c != maglev_plant::track::Contact::None),
            "{name}: the run starts on the stops"
        );
        let exact = sim.plant_jacobian().unwrap();
        let differences = sim.plant_jacobian_by_differences().unwrap();
        let as_linearisation = |j: maglev_sim::PlantJacobian| maglev_sim::Linearisation {
            time: 0.0,
            states: Vec::new(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            operating_point: Vec::new(),
            operating_voltages: Vec::new(),
            a: j.a,
            b: j.b,
            c: j.c,
            eigenvalues: Vec::new(),
            method: "",
        };
        let largest = compare_with_differences(
            &format!("{name} on the stops"),
            &as_linearisation(exact),
            &as_linearisation(differences),
        );
        println!("{name} on the stops: largest relative difference {largest:.1e}");
    }
}

/// A run on the hand-written engine (`"engine": "reference"`), which has no derivative
/// programs, is linearised with the tape engine's exact derivatives of the same geometry, and
/// says so; its A, B and C are the generated engine's to rounding.
#[test]
fn a_run_on_the_hand_written_engine_is_linearised_with_the_tape_engines_derivatives() {
    let s = scenario("straight-ride.json");
    let reference = s.edited(|json| json["engine"] = serde_json::json!("reference")).unwrap();
    let (ours, theirs) = (
        linearise_scenario(&reference, Some(1.2)).unwrap(),
        linearise_scenario(&s, Some(1.2)).unwrap(),
    );
    assert!(ours.method.contains("tape engine"), "{}", ours.method);
    assert_eq!(theirs.method, "exact");
    let largest = compare_with_differences("reference against generated", &ours, &theirs);
    assert!(largest < 1e-8, "{largest:e}");
}

/// The plant's derivatives beside A, B and C (those an FMU's directional derivatives read): x'
/// by the drive's total force, the accelerations by a force on any point, and the lateral
/// offsets, the gaps' rates and the forward speed by x, against
/// central differences: in the curve ride's bend (the rails' normals turning, the offsets away
/// from zero), during the straight ride's acceleration (the motors pushing), and moving over
/// flexible spans and over an irregular profile (where a gap's rate changes with the head's
/// place along the rail: not C A).
#[test]
fn the_thrust_lateral_offset_and_speed_derivatives_match_differences() {
    let irregular = scenario("straight-ride.json")
        .edited(|json| {
            json["guideway"]["irregularity"] = serde_json::json!({
                "roughness": 1e-8, "cutoff": 0.8, "roll_off": 0.02, "seed": 3,
                "lateral": { "roughness": 1e-8, "cutoff": 0.8, "roll_off": 0.02 }
            })
        })
        .unwrap();
    for (name, s, at) in [
        ("curve-ride.json", scenario("curve-ride.json"), 12.0),
        ("straight-ride.json", scenario("straight-ride.json"), 2.5),
        ("flexible-guideway.json", scenario("flexible-guideway.json"), 2.5),
        ("straight ride, irregular", irregular, 2.5),
    ] {
        let mut sim = maglev_sim::Simulation::new(&s).unwrap();
        let control = maglev_sim::RunControl::new().until(at);
        let output = sim.run(&mut maglev_sim::Discard, &control).unwrap();
        assert!(matches!(output.stop, maglev_sim::StopReason::Paused { .. }), "{name}");
        let exact = sim.plant_jacobian().unwrap();
        let differences = sim.plant_jacobian_by_differences().unwrap();
        // Moving over the spans, a gap's rate by a modal coordinate is -phi' s' (the head
        // runs along the mode's shape), which C A (the rates' part alone) leaves out.
        if name.starts_with("flexible") {
            let moving = (&exact.gap_rates - &exact.c * &exact.a).amax();
            assert!(moving > 0.1 * exact.gap_rates.amax(), "{name}: {moving:e}");
        }
        for (ours, theirs, what) in [
            (&exact.thrust, &differences.thrust, "thrust"),
            (&exact.lateral_offsets, &differences.lateral_offsets, "lateral offsets"),
            (&exact.gap_rates, &differences.gap_rates, "gap rates"),
            (&exact.speed, &differences.speed, "speed"),
            (
                &exact.accelerations_by_point_forces,
                &differences.accelerations_by_point_forces,
                "accelerations by point forces",
            ),
        ] {
            assert_eq!(ours.shape(), theirs.shape(), "{name}: {what}");
            assert!(ours.amax() > 0.0, "{name}: {what} all zero");
            let scale = theirs.amax();
            for (k, (o, d)) in ours.iter().zip(theirs.iter()).enumerate() {
                assert!(
                    (o - d).abs() <= 1e-6 * scale,
                    "{name} at {at} s: {what}, entry {k} (column-major): {o} exact, {d} by \
                     differences"
                );
            }
        }
    }
}

/// The plant's exact Jacobian on flexible spans (the spans' modes in x, their deflection in
/// every gap and lateral offset, the heads' and motors' pull as the spans' modal forces)
/// against central differences of the plant: the flexible guideway's ride braking with the
/// load on; the same spans as continuous girders that bend sideways too; and spans under the
/// curve ride's bend, where the heads' arc length runs at R / rho of their speed.
#[test]
fn the_exact_plant_jacobian_on_flexible_spans_matches_central_differences() {
    let spans = |json: &mut serde_json::Value, continuous: bool| {
        let spans = &mut json["guideway"]["spans"];
        if continuous {
            spans["support"] = serde_json::json!("continuous");
            spans["lateral_bending_stiffness"] = serde_json::json!(6.0e5);
        }
    };
    let flexible = scenario("flexible-guideway.json");
    let girders = flexible.edited(|json| spans(json, true)).unwrap();
    let bend = scenario("curve-ride.json")
        .edited(|json| {
            json["guideway"]["spans"] = serde_json::json!({
                "start": -1.0, "length": 1.5, "count": 10, "mass_per_length": 25.0,
                "bending_stiffness": 1.83e6, "damping_ratio": 0.02, "modes": 3,
                "lateral_bending_stiffness": 6.0e5
            })
        })
        .unwrap();
    for (name, s, at) in [
        ("flexible-guideway.json", &flexible, 3.2),
        ("continuous girders bending sideways", &girders, 2.5),
        ("curve ride, spans in the bend", &bend, 12.0),
    ] {
        let exact = maglev_sim::linearise_scenario(s, Some(at)).unwrap();
        assert_eq!(exact.method, "exact", "{name}");
        let modal = exact.states.iter().filter(|s| s.contains("mode")).count();
        assert!(modal >= 2 * 4, "{name}: the spans' modes are states: {:?}", exact.states);
        let differences = maglev_sim::linearise_scenario_by_differences(s, Some(at)).unwrap();
        assert_eq!(exact.operating_point, differences.operating_point, "{name}");
        let largest = compare_with_differences(name, &exact, &differences);
        // The coupling on its own scale: the vehicle's rows by the spans' states, the spans'
        // rows by the vehicle's (each row's part against its own largest entry, not against
        // the spans' omega² or the vehicle's own terms, which would hide it).
        let vehicle = exact.states.iter().position(|s| s.contains("mode")).unwrap();
        let n = exact.states.len();
        let mut coupling = 0.0f64;
        for (rows, columns) in [(0..vehicle, vehicle..n), (vehicle..n, 0..vehicle)] {
            for i in rows {
                let (ours, theirs) = (exact.a.row(i), differences.a.row(i));
                let scale = columns.clone().map(|j| theirs[j].abs()).fold(0.0, f64::max);
                for j in columns.clone().filter(|_| scale > 0.0) {
                    let error = (ours[j] - theirs[j]).abs() / scale;
                    coupling = coupling.max(error);
                    assert!(
                        error < 1e-5,
                        "{name}: A[{}][{}]: {} exact, {} by differences ({error:.1e} of the \
                         coupling's scale)",
                        exact.states[i],
                        exact.states[j],
                        ours[j],
                        theirs[j]
                    );
                }
            }
        }
        println!(
            "{name} at {at} s: largest relative difference {largest:.1e}, of the coupling's \
             scale {coupling:.1e}"
        );
    }
}

/// The plant's exact Jacobian on irregular rails (a drawn vertical and lateral profile: each
/// gap plus the height z(s) and each lateral offset less the shift y(s) under the moving head,
/// their rates z' s' and y' s') against central differences: the straight ride accelerating,
/// the curve ride (its electromagnets) coasting toward the bend, and the flexible guideway's
/// spans under an irregular rail. (In the bend the arc length's gradient is the spans' test's;
/// the curve ride does not reach the bend on these rails: its guidance, undamped by design,
/// grows into the stops first.)
#[test]
fn the_exact_plant_jacobian_on_irregular_rails_matches_central_differences() {
    let profile = serde_json::json!({
        "roughness": 1e-8, "cutoff": 0.8, "roll_off": 0.02, "seed": 3,
        "lateral": { "roughness": 1e-8, "cutoff": 0.8, "roll_off": 0.02 }
    });
    let irregular = |name: &str| {
        scenario(name).edited(|json| json["guideway"]["irregularity"] = profile.clone()).unwrap()
    };
    for (name, at) in
        [("straight-ride.json", 2.5), ("curve-ride.json", 4.0), ("flexible-guideway.json", 3.2)]
    {
        let s = irregular(name);
        let exact = maglev_sim::linearise_scenario(&s, Some(at)).unwrap();
        assert_eq!(exact.method, "exact", "{name}");
        let differences = maglev_sim::linearise_scenario_by_differences(&s, Some(at)).unwrap();
        assert_eq!(exact.operating_point, differences.operating_point, "{name}");
        let largest = compare_with_differences(name, &exact, &differences);
        println!("{name}, irregular, at {at} s: largest relative difference {largest:.1e}");
    }
}
