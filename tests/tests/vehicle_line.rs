//! A line of vehicles on one guideway (`vehicles` in a scenario file, `maglev_sim::Line`):
//! a line of one is that vehicle's run value for value; vehicles on spans of their own are each
//! their own run; vehicles on one span load it as the sum of their loads (the spans are linear);
//! and a line's file is refused where its vehicles cannot run together.

use std::path::{Path, PathBuf};

use maglev_geometry::Document;
use maglev_sim::{LineScenario, RowSink, RunControl, Scenario, Simulation, StopReason, TimeSeries};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// A shipped scenario's JSON, with `edit` applied.
fn shipped(name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> serde_json::Value {
    let text = std::fs::read_to_string(root().join("scenarios").join(name)).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut value);
    value
}

/// A document of `value`, placed in `scenarios/` (its relative paths resolve there).
fn document(value: &serde_json::Value) -> Document {
    let file = root().join("scenarios/line-under-test.json");
    Document::parse(&file, &serde_json::to_string_pretty(value).unwrap()).unwrap()
}

fn single_run(value: &serde_json::Value) -> (TimeSeries, Vec<f64>) {
    let scenario = Scenario::from_document(&document(value)).unwrap();
    let mut sim = Simulation::new(&scenario).unwrap();
    let (columns, points) = sim.columns();
    let mut rows = TimeSeries::with_schema(columns.to_vec(), points.to_vec(), 0);
    let output = sim.run(&mut rows, &RunControl::new()).unwrap();
    assert_eq!(output.stop, StopReason::Completed, "{:?}", output.stop);
    (rows, sim.state().to_vec())
}

/// An empty table of each vehicle's columns, for the rows of a run of `line`.
fn empty_series(line: &maglev_sim::Line) -> Vec<TimeSeries> {
    let tables = line.vehicles().iter().map(|v| v.columns());
    tables
        .map(|(columns, points)| TimeSeries::with_schema(columns.to_vec(), points.to_vec(), 0))
        .collect()
}

/// Runs a line's file: every vehicle's rows, the line's output, the line's end state.
fn line_run(value: &serde_json::Value) -> (Vec<TimeSeries>, maglev_sim::LineOutput, Vec<f64>) {
    let line = LineScenario::from_document(&document(value)).unwrap();
    let mut run = maglev_sim::Line::new(&line).unwrap();
    let mut series = empty_series(&run);
    let mut sinks: Vec<&mut dyn RowSink> = series.iter_mut().map(|s| s as _).collect();
    let output = run.run(&mut sinks, &RunControl::new()).unwrap();
    let end = run.state().to_vec();
    (series, output, end)
}

fn assert_same_rows(a: &TimeSeries, b: &TimeSeries, what: &str) {
    assert_eq!(a.names(), b.names(), "{what}: columns");
    assert_eq!(a.len(), b.len(), "{what}: rows");
    for (i, (p, q)) in a.rows().zip(b.rows()).enumerate() {
        for (j, (x, y)) in p.iter().zip(q).enumerate() {
            assert!(
                x.to_bits() == y.to_bits(),
                "{what}: row {i}, column {}: {x} against {y}",
                a.names()[j]
            );
        }
    }
}

/// The flexible-guideway ride, shortened to its levitation, load and start of the drive.
fn flexible_ride() -> serde_json::Value {
    shipped("flexible-guideway.json", |v| {
        v["duration"] = 2.4.into();
        let events = v["timeline"].as_array_mut().unwrap();
        events.retain(|e| e["time"].as_f64().unwrap() < 2.4);
        // The load between two controller samples: a step boundary of its own.
        events[1]["time"] = 1.50025.into();
    })
}

#[test]
fn a_line_of_one_is_that_vehicles_run_value_for_value() {
    let single = flexible_ride();
    let mut line = single.clone();
    line["vehicles"] = serde_json::json!([{ "name": "only" }]);
    let (alone, alone_end) = single_run(&single);
    let (series, output, end) = line_run(&line);
    assert_eq!(output.stop, StopReason::Completed);
    assert_same_rows(&alone, &series[0], "the line of one against the run alone");
    assert_eq!(end, alone_end, "the end states");
    // The spans' peaks and the metrics are the run's (compared as printed: a span no head
    // reached has its peak at a time that is not a number).
    let scenario = Scenario::from_document(&document(&single)).unwrap();
    let recorded = maglev_sim::run(&scenario).unwrap();
    assert!(output.spans.iter().any(|s| s.deflection > 1e-5), "{:?}", output.spans);
    assert_eq!(format!("{:?}", output.spans), format!("{:?}", recorded.output.spans));
    let metrics = &output.vehicles[0].1.metrics;
    assert_eq!(format!("{metrics:?}"), format!("{:?}", recorded.output.metrics));
}

/// Two conveyors levitating at rest, one over the first span and one over the fourth, each with
/// a load of its own at a time of its own.
fn apart() -> serde_json::Value {
    shipped("flexible-guideway.json", |v| {
        v["duration"] = 1.0.into();
        v["start"] = serde_json::json!({ "position": [-9.0, 2.5], "levitating": true });
        let load = v["timeline"][1].clone();
        let mut early = load.clone();
        early["time"] = 0.3.into();
        let mut late = load;
        late["time"] = 0.6.into();
        v["timeline"] = serde_json::json!([early]);
        v["vehicles"] = serde_json::json!([
            { "name": "first" },
            { "name": "fourth", "start": { "position": [-3.0, 2.5], "levitating": true },
              "timeline": [late] }
        ]);
    })
}

#[test]
fn vehicles_on_spans_of_their_own_are_each_their_own_run() {
    let mut rigid = apart();
    rigid["guideway"].as_object_mut().unwrap().remove("spans");
    for line in [apart(), rigid] {
        each_is_its_own_run(&line);
    }
}

/// The scenario of the `k`-th vehicle of `line` alone: the file's fields with its own on top,
/// and its sensor noise (the file's seed plus k).
fn alone(line: &serde_json::Value, k: usize) -> serde_json::Value {
    let mut alone = line.clone();
    alone.as_object_mut().unwrap().remove("vehicles");
    let entry = &line["vehicles"][k];
    for (key, value) in entry.as_object().unwrap().iter().filter(|(k, _)| *k != "name") {
        alone[key] = value.clone();
    }
    alone["seed"] = (line["seed"].as_u64().unwrap() + k as u64).into();
    alone
}

fn each_is_its_own_run(line: &serde_json::Value) {
    let line = line.clone();
    let flexible = line["guideway"].get("spans").is_some();
    let (series, output, _) = line_run(&line);
    assert_eq!(output.stop, StopReason::Completed);
    for k in 0..series.len() {
        let (rows, _) = single_run(&alone(&line, k));
        assert_same_rows(&rows, &series[k], &format!("vehicle {k} against its run alone"));
    }
    if !flexible {
        assert!(output.spans.is_empty());
        return;
    }
    // Each span's peak is the one of the vehicle over it.
    let peak = |name: &str| output.spans.iter().find(|s| s.name == name).unwrap().deflection;
    assert!(peak("inner.1") > 1e-6 && peak("inner.4") > 1e-6, "{:?}", output.spans);
    assert_eq!(peak("inner.2"), 0.0);
}

#[test]
fn vehicles_on_one_span_load_it_as_the_sum_of_their_loads() {
    // Two conveyors at rest on 4 m spans, 2.2 m apart on the first; the spans are linear, so
    // once the vehicles have settled their modes are the sum of what each alone gives them.
    // Not exactly: four heads that each hold their gap on rails that are not plane (they sag)
    // share a vehicle's weight as the rails' shape has them, and under two vehicles the shape
    // is not the one under each alone (0.2 % of the sag here).
    let line = shipped("flexible-guideway.json", |v| {
        v["duration"] = 1.5.into();
        v["guideway"]["spans"]["length"] = 4.0.into();
        v["guideway"]["spans"]["count"] = 3.into();
        v["start"] = serde_json::json!({ "position": [-9.2, 2.5], "levitating": true });
        v["timeline"] = serde_json::json!([]);
        v["vehicles"] = serde_json::json!([
            { "name": "rear" },
            { "name": "front", "start": { "position": [-7.0, 2.5], "levitating": true } }
        ]);
    });
    let (series, output, end) = line_run(&line);
    assert_eq!(output.stop, StopReason::Completed, "{:?}", output.stop);
    // At the start each vehicle sits as much lower as the other sags the rails under its
    // heads: their mean air gap is the set point (the heads' apart by the span's shape).
    for (k, s) in series.iter().enumerate() {
        let gaps: Vec<f64> =
            s.magnets().iter().map(|m| s.column(&format!("air_gap.{m}")).unwrap()[0]).collect();
        let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
        assert!((mean - 0.0025).abs() < 1e-12, "vehicle {k}: mean air gap {mean} at the start");
        let spread = gaps.iter().fold(0.0f64, |a, g| a.max((g - mean).abs()));
        assert!(spread > 1e-7, "vehicle {k}: the heads stand on a sagging span ({spread})");
    }
    let mut sum: Vec<f64> = Vec::new();
    let mut own_lengths = Vec::new();
    for start in [[-9.2, 2.5], [-7.0, 2.5]] {
        let mut alone = line.clone();
        alone.as_object_mut().unwrap().remove("vehicles");
        alone["start"]["position"] = serde_json::json!(start);
        let scenario = Scenario::from_document(&document(&alone)).unwrap();
        let mut sim = Simulation::new(&scenario).unwrap();
        sim.run(&mut maglev_sim::Discard, &RunControl::new()).unwrap();
        let m = sim.plant().span_count();
        let state = sim.state();
        own_lengths.push(state.len() - 2 * m);
        let q = &state[state.len() - 2 * m..state.len() - m];
        if sum.is_empty() {
            sum = q.to_vec();
        } else {
            sum.iter_mut().zip(q).for_each(|(s, v)| *s += v);
        }
    }
    let m = sum.len();
    let span_first = own_lengths.iter().sum::<usize>();
    let q_line = &end[span_first..span_first + m];
    let scale = sum.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(scale > 1e-7, "the spans sag: {scale}");
    for (i, (found, expected)) in q_line.iter().zip(&sum).enumerate() {
        assert!(
            (found - expected).abs() < 1e-2 * scale,
            "mode {i}: the line's {found:e} against the sum {expected:e}"
        );
    }
}

fn refusal(value: &serde_json::Value) -> String {
    match LineScenario::from_document(&document(value)) {
        Ok(_) => panic!("accepted: {} {}", value["vehicles"], value["stops"]),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_line_whose_vehicles_cannot_run_together_is_refused_by_field() {
    let base = apart();
    let with = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = base.clone();
        edit(&mut v);
        refusal(&v)
    };
    let e = with(&|v| v["vehicles"][1]["start"]["position"] = serde_json::json!([-8.2, 2.5]));
    assert!(
        e.contains("field `vehicles[1].start.position`")
            && e.contains("starts on top of vehicle `first`"),
        "{e}"
    );
    let e = with(&|v| v["vehicles"][1]["name"] = "first".into());
    assert!(e.contains("vehicles[1].name") && e.contains("vehicles[0] too"), "{e}");
    let e = with(&|v| v["vehicles"][1]["name"] = "a/b".into());
    assert!(e.contains("vehicles[1].name") && e.contains("not a vehicle name"), "{e}");
    let e = with(&|v| v["vehicles"][0]["duration"] = 2.0.into());
    assert!(e.contains("vehicles[0].duration") && e.contains("whole line's"), "{e}");
    let e = with(&|v| v["vehicles"][0]["strat"] = serde_json::json!({}));
    assert!(e.contains("vehicles[0].strat") && e.contains("did you mean `start`"), "{e}");
    let e = with(&|v| v["vehicles"][0]["magnet"] = serde_json::Value::Null);
    assert!(e.contains("vehicles[0].magnet") && e.contains("is null"), "{e}");
    for not_a_list in [serde_json::json!({}), serde_json::Value::Null, serde_json::json!(1)] {
        let e = with(&|v| v["vehicles"] = not_a_list.clone());
        assert!(e.contains("field `vehicles`") && e.contains("a list of vehicles"), "{e}");
    }
    let e = with(&|v| {
        v["vehicles"][1]["controller"] = serde_json::json!({ "sample_frequency": 4000.0 })
    });
    assert!(e.contains("vehicles[1].controller") && e.contains("one clock"), "{e}");
    // A vehicle's own field, wrong, is placed under its entry.
    let e = with(&|v| {
        v["vehicles"][1]["start"]["load"] = serde_json::json!({
            "mass": -1.0, "position": [0.0, 0.0, 0.25],
            "inertia": [[0.5, 0.0, 0.0], [0.0, 1.1, 0.0], [0.0, 0.0, 1.4]]
        })
    });
    assert!(e.contains("field `vehicles[1].start.load.mass`"), "{e}");
    // The file's field that one vehicle finds wanting names the vehicle: the upper stop above
    // the second vehicle's own set point.
    let e = with(&|v| {
        v["stops"] = serde_json::json!({ "upper_gap": 0.0022 });
        v["vehicles"][1]["controller"] = serde_json::json!({ "set_point": 0.0021 });
    });
    assert!(e.contains("vehicles[1].controller.set_point"), "{e}");
    let e = with(&|v| {
        v["vehicles"] = (0..=maglev_sim::MAX_LINE_VEHICLES)
            .map(|k| serde_json::json!({ "name": format!("v{k}") }))
            .collect::<Vec<_>>()
            .into()
    });
    assert!(e.contains("field `vehicles`") && e.contains("at most 1024"), "{e}");
    let e = with(&|v| v["vehicles"] = serde_json::json!([{ "name": "a" }, 3]));
    assert!(e.contains("field `vehicles[1]`") && e.contains("expected an object"), "{e}");
    let e = with(&|v| v["vehicles"] = serde_json::json!([{ "seed": 3 }]));
    assert!(e.contains("vehicles[0]") && e.contains("name"), "{e}");
    let e = with(&|v| v["vehicles"] = serde_json::json!([]));
    assert!(e.contains("field `vehicles`") && e.contains("at least one"), "{e}");
    // A line is not a scenario of one vehicle.
    let e = Scenario::from_document(&document(&base)).unwrap_err().to_string();
    assert!(e.contains("field `vehicles`") && e.contains("line of vehicles"), "{e}");
}

#[test]
fn a_vehicle_that_fails_stops_the_line_and_is_named() {
    // The line's monitor takes 2 m/s; the second vehicle drives on to 5 m/s.
    let line = shipped("flexible-guideway.json", |v| {
        v["duration"] = 1.0.into();
        v["monitor"] = serde_json::json!({ "max_speed": 2.0 });
        v["start"] = serde_json::json!({ "position": [-9.0, 2.5], "levitating": true });
        v["timeline"] = serde_json::json!([]);
        v["vehicles"] = serde_json::json!([
            { "name": "steady" },
            { "name": "fast", "start": { "position": [-3.0, 2.5], "levitating": true },
              "timeline": [
                  { "time": 0.1, "event": "accelerate", "acceleration": 10.0, "until_speed": 5.0 }
              ] }
        ]);
    });
    let (series, output, _) = line_run(&line);
    let StopReason::Failed(e) = &output.stop else { panic!("{:?}", output.stop) };
    assert!(
        e.cause.starts_with("vehicle `fast`: the state diverged") && e.cause.contains("speed"),
        "{e}"
    );
    // 2 m/s is reached 0.2 s after the drive starts.
    assert!((e.time - 0.3).abs() < 0.01, "{e}");
    let diverged = |k: usize| {
        output.vehicles[k]
            .1
            .violations
            .iter()
            .any(|v| v.kind == maglev_sim::ViolationKind::Diverged)
    };
    assert!(diverged(1) && !diverged(0));
    // Both vehicles kept their rows up to then.
    for s in &series {
        let time = s.column("time").unwrap();
        assert!(*time.last().unwrap() < e.time && *time.last().unwrap() > e.time - 0.01);
    }
}

#[test]
fn a_line_paused_and_run_on_has_the_rows_of_one_run() {
    let value = apart();
    let (whole, _, whole_end) = line_run(&value);
    let line = LineScenario::from_document(&document(&value)).unwrap();
    let mut run = maglev_sim::Line::new(&line).unwrap();
    let mut series = empty_series(&run);
    let mut sinks: Vec<&mut dyn RowSink> = series.iter_mut().map(|s| s as _).collect();
    let paused = run.run(&mut sinks, &RunControl::new().until(0.45)).unwrap();
    assert!(matches!(paused.stop, StopReason::Paused { at } if (at - 0.45).abs() < 1e-9));
    let done = run.run(&mut sinks, &RunControl::new()).unwrap();
    assert_eq!(done.stop, StopReason::Completed);
    for (k, (a, b)) in whole.iter().zip(&series).enumerate() {
        assert_same_rows(a, b, &format!("vehicle {k}, paused at 0.45 s and run on"));
    }
    assert_eq!(run.state(), &whole_end[..]);
}

#[test]
fn a_line_interrupted_keeps_a_row_of_every_vehicle() {
    let line = LineScenario::from_document(&document(&apart())).unwrap();
    let mut run = maglev_sim::Line::new(&line).unwrap();
    let mut series = empty_series(&run);
    let mut sinks: Vec<&mut dyn RowSink> = series.iter_mut().map(|s| s as _).collect();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let pause = run.run(&mut sinks, &RunControl::new().until(0.2)).unwrap();
    assert!(matches!(pause.stop, StopReason::Paused { .. }));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let out = run.run(&mut sinks, &RunControl::new().interrupt_on(&stop)).unwrap();
    let StopReason::Interrupted { at } = out.stop else { panic!("{:?}", out.stop) };
    assert!((at - 0.2002).abs() < 1e-9, "at the next sample: {at}");
    for s in &series {
        let time = s.column("time").unwrap();
        // Rows at 1 kHz up to the pause, then the last one at the interrupted sample.
        assert_eq!(time.len(), 202);
        assert!((time[time.len() - 1] - at).abs() < 1e-12);
    }
    for (_, o) in &out.vehicles {
        assert_eq!(o.status(), maglev_sim::RunStatus::Interrupted);
    }
}

#[test]
fn vehicles_with_events_between_samples_differ_from_their_runs_alone_by_the_steps_alone() {
    // Each vehicle's load between two samples splits the other's steps too: not the same
    // values as alone, but the same ride to the integration's accuracy.
    let mut line = apart();
    line["timeline"][0]["time"] = 0.30013.into();
    line["vehicles"][1]["timeline"][0]["time"] = 0.60029.into();
    let (series, output, _) = line_run(&line);
    assert_eq!(output.stop, StopReason::Completed);
    for k in 0..series.len() {
        let (rows, _) = single_run(&alone(&line, k));
        let mut largest = 0.0f64;
        for magnet in rows.magnets() {
            let name = format!("air_gap.{magnet}");
            let (a, b) = (rows.column(&name).unwrap(), series[k].column(&name).unwrap());
            largest = a.iter().zip(&b).fold(largest, |m, (p, q)| m.max((p - q).abs()));
        }
        assert!(largest > 0.0, "vehicle {k}: the other's event splits its steps");
        assert!(largest < 1e-9, "vehicle {k}: air gaps {largest:e} m apart");
    }
}

/// A vehicle that drives into the one ahead at rest stops the line at the first recorded row
/// where their extents along the guideway overlap: where the recorded positions put the
/// rear one's foremost point past the front one's rearmost (both on the entry straight, yaw
/// about 0), and no sooner. The one behind is named as the one that failed, and both keep their
/// rows up to the stop.
#[test]
fn a_vehicle_that_runs_into_the_one_ahead_stops_the_line() {
    let line = shipped("straight-ride.json", |v| {
        v["duration"] = 3.0.into();
        v["output_rate"] = 5000.0.into();
        v["figures"] = "none".into();
        v["start"] = serde_json::json!({ "position": [-6.0, 2.5], "levitating": true });
        v["timeline"] = serde_json::json!([]);
        v["vehicles"] = serde_json::json!([
            { "name": "behind", "start": { "position": [-9.0, 2.5], "levitating": true },
              "timeline": [
                  { "time": 0.1, "event": "accelerate", "acceleration": 2.0, "until_speed": 2.0 }
              ] },
            { "name": "ahead" }
        ]);
    });
    let (series, output, _) = line_run(&line);
    let StopReason::Failed(e) = &output.stop else { panic!("{:?}", output.stop) };
    assert!(e.cause.starts_with("vehicle `behind` ran into vehicle `ahead`"), "{e}");
    let scenario = LineScenario::from_document(&document(&line)).unwrap();
    let geometry = scenario.vehicles()[0].scenario.geometry();
    let xs = geometry.points().iter().map(|p| p.position[0]);
    let (rearmost, foremost) = xs.fold((0.0f64, 0.0f64), |(lo, hi), x| (lo.min(x), hi.max(x)));
    let (behind, ahead) = (&series[0], &series[1]);
    let (time, x_behind, x_ahead) =
        (behind.column("time").unwrap(), behind.column("x").unwrap(), ahead.column("x").unwrap());
    // Every row but the last: apart; the last, at the stop: overlapping.
    let last = time.len() - 1;
    assert_eq!(time[last], e.time);
    let overlap = |k: usize| x_behind[k] + foremost - (x_ahead[k] + rearmost);
    assert!(
        overlap(last) > 0.0 && overlap(last - 1) < 0.0,
        "{} {}",
        overlap(last),
        overlap(last - 1)
    );
    assert_eq!(output.vehicles[0].1.status(), maglev_sim::RunStatus::Stopped);
    assert_eq!(ahead.len(), behind.len());
}
