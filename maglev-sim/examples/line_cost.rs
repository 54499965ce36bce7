//! The cost of a line of vehicles against its length (BENCHMARKS.md): `line_cost [N...]` runs
//! lines of N conveyors (default 1, 2, 4, 8, 16), each riding the paper's straight ride 2.5 m
//! behind the one ahead, over 20 spans of 2 m with 4 modes each, and the rigid-guideway straight
//! ride itself; it prints each run's best wall time of three and the cost per vehicle against
//! the rigid ride. `line_cost --once N` runs one line once (for `valgrind --tool=callgrind`).

use std::path::Path;

use maglev_geometry::Document;
use maglev_sim::{Discard, Line, LineScenario, RowSink, RunControl, Scenario, StopReason};

/// The straight ride's file, with `edit` applied, as a document in `scenarios/`.
fn straight_ride(edit: impl FnOnce(&mut serde_json::Value)) -> Document {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let text = std::fs::read_to_string(dir.join("straight-ride.json")).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut value);
    Document::parse(&dir.join("line-cost.json"), &value.to_string()).unwrap()
}

/// A line of `n` conveyors over 20 flexible spans (IPE 160 girders, 2 m, 4 modes).
fn line(n: usize) -> LineScenario {
    let doc = straight_ride(|v| {
        v["guideway"]["entry_length"] = 45.0.into();
        v["guideway"]["spans"] = serde_json::json!({
            "start": 1.0, "length": 2.0, "count": 20, "mass_per_length": 25.0,
            "bending_stiffness": 1.83e6, "damping_ratio": 0.02, "modes": 4
        });
        v["figures"] = "none".into();
        let vehicles: Vec<serde_json::Value> = (0..n)
            .map(|k| {
                serde_json::json!({
                    "name": format!("v{k}"),
                    "start": { "position": [-6.0 - 2.5 * k as f64, 2.5] }
                })
            })
            .collect();
        v["vehicles"] = vehicles.into();
    });
    LineScenario::from_document(&doc).unwrap()
}

fn run_line(line: &LineScenario) {
    let mut run = Line::new(line).unwrap();
    let mut sinks: Vec<Discard> = vec![Discard; line.vehicles().len()];
    let mut sinks: Vec<&mut dyn RowSink> = sinks.iter_mut().map(|s| s as _).collect();
    let out = run.run(&mut sinks, &RunControl::new()).unwrap();
    assert_eq!(out.stop, StopReason::Completed, "{:?}", out.stop);
}

/// The best wall time of three runs of `f` \[s\].
fn best_of_three(f: impl Fn()) -> f64 {
    (0..3)
        .map(|_| {
            let t = std::time::Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--once") {
        let n = args.get(1).map_or(1, |s| s.parse().unwrap());
        run_line(&line(n));
        return;
    }
    let counts: Vec<usize> = if args.is_empty() {
        vec![1, 2, 4, 8, 16]
    } else {
        args.iter().map(|s| s.parse().unwrap()).collect()
    };
    let rigid = Scenario::from_document(&straight_ride(|v| v["figures"] = "none".into())).unwrap();
    let rigid_time = best_of_three(|| {
        let out = maglev_sim::Simulation::new(&rigid)
            .unwrap()
            .run(&mut Discard, &RunControl::new())
            .unwrap();
        assert_eq!(out.stop, StopReason::Completed);
    });
    println!("rigid straight ride: {:.1} ms", rigid_time * 1e3);
    println!("vehicles  line [ms]  per vehicle [ms]  per vehicle / rigid ride");
    for n in counts {
        let scenario = line(n);
        let time = best_of_three(|| run_line(&scenario));
        let per = time / n as f64;
        println!("{n:8}  {:9.1}  {:16.1}  {:24.2}", time * 1e3, per * 1e3, per / rigid_time);
    }
}
