//! A run whose rows are streamed (`Simulation::run` into a sink, as `maglev run` does) is the
//! run kept in memory (`run`), also when it is run in pieces (`RunControl::until`): the same rows, violations and peaks, and the same files; its figures are
//! those of all the rows for a run of up to `EXACT_ROWS` rows; and what the writer keeps stays
//! bounded however long the run is (counted, not timed).

use std::path::{Path, PathBuf};

use maglev_geometry::Document;
use maglev_report::{RunWriter, StraightRideOptions, EXACT_ROWS};
use maglev_sim::{
    run, Column, RecordedPoint, RowSink, RunControl, RunError, Scenario, Simulation, StopReason,
    TimeSeries,
};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn shipped(name: &str) -> Scenario {
    Scenario::read(&root().join("scenarios").join(name)).unwrap()
}

/// The straight ride with `edit` applied to its JSON (paths stay relative to `scenarios/`).
fn straight_ride_with(edit: impl FnOnce(&mut serde_json::Value)) -> Scenario {
    try_straight_ride_with(edit).unwrap_or_else(|e| panic!("{e}"))
}

fn try_straight_ride_with(edit: impl FnOnce(&mut serde_json::Value)) -> Result<Scenario, String> {
    let path = root().join("scenarios/straight-ride.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut json);
    Scenario::from_document(&Document::parse(&path, &json.to_string()).unwrap())
        .map_err(|e| e.to_string())
}

fn tempdir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("maglev-streaming-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The files of a directory by name, with their bytes.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let path = e.unwrap().path();
            (
                path.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&path).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

fn same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb));
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between {} and {}", a.display(), b.display());
    }
}

#[test]
fn a_streamed_run_is_the_run_kept_in_memory() {
    for scenario in [shipped("straight-ride.json"), shipped("curve-ride.json")] {
        let kept = run(&scenario).unwrap();
        let mut streamed_rows = TimeSeries::default();
        let mut sim = Simulation::new(&scenario).unwrap();
        let streamed = sim.run(&mut streamed_rows, &RunControl::new()).unwrap();
        assert_eq!(streamed_rows, kept.record, "{}", scenario.file().display());
        assert_eq!(streamed.stop, StopReason::Completed);
        assert_eq!(streamed.violations, kept.output.violations);
        assert_eq!(streamed.peaks, kept.output.peaks);
        assert_eq!(streamed.state_events, kept.output.state_events);
        // A run that has completed does not go on.
        let mut more = TimeSeries::default();
        let again = sim.run(&mut more, &RunControl::new()).unwrap();
        assert!(more.is_empty() && again.stop == StopReason::Completed);
    }
}

/// A run paused at chosen times and resumed (what a co-simulation step does) records the rows
/// of the run in one go, bit for bit, with the same peaks and violations; each piece ends at
/// the sample nearest its time, once that sample has been taken.
#[test]
fn a_run_in_pieces_is_the_run_in_one_go() {
    let scenario = shipped("straight-ride.json");
    let whole = run(&scenario).unwrap();
    let mut sim = Simulation::new(&scenario).unwrap();
    let mut pieces = TimeSeries::default();
    // Pauses between rows, on a row, at an event (1.5 s, the load), and twice at one time.
    for at in [0.0123, 1.0, 1.5, 1.5, 2.00004, 3.3] {
        let out = sim.run(&mut pieces, &RunControl::new().until(at)).unwrap();
        // The k-th sample of the 5 kHz controller is at k T_s.
        let sample = (at * 5000.0).round() * (1.0 / 5000.0);
        assert_eq!(out.stop, StopReason::Paused { at: sample }, "until {at}");
        assert_eq!(sim.time(), sample);
        let last = pieces.last_row().unwrap()[0];
        assert!(last <= sample && last > sample - 1e-3, "until {at}: last row at {last}");
    }
    let end = sim.run(&mut pieces, &RunControl::new()).unwrap();
    assert_eq!(end.stop, StopReason::Completed);
    assert_eq!(pieces.len(), whole.record.len());
    assert!(pieces
        .rows()
        .zip(whole.record.rows())
        .all(|(a, b)| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())));
    assert_eq!(end.peaks, whole.output.peaks);
    assert_eq!(end.violations, whole.output.violations);
    assert_eq!(end.clamped_evaluations, whole.output.clamped_evaluations);
}

/// A run paused and resumed into `maglev run`'s writer (begun once, by the first call) writes
/// the files of the run in one go, byte for byte, figures and summary included.
#[test]
fn a_run_in_pieces_into_the_writer_writes_the_files_of_the_run_in_one_go() {
    let scenario = shipped("straight-ride.json");
    let (whole, pieces) = (tempdir("whole"), tempdir("pieces"));
    let mut sim = Simulation::new(&scenario).unwrap();
    let mut writer = RunWriter::new(&whole, &scenario).unwrap();
    let out = sim.run(&mut writer, &RunControl::new()).unwrap();
    writer.finish(&out).unwrap();
    let mut sim = Simulation::new(&scenario).unwrap();
    let mut writer = RunWriter::new(&pieces, &scenario).unwrap();
    for at in [1.0, 2.5] {
        let out = sim.run(&mut writer, &RunControl::new().until(at)).unwrap();
        assert!(matches!(out.stop, StopReason::Paused { .. }), "{:?}", out.stop);
    }
    let out = sim.run(&mut writer, &RunControl::new()).unwrap();
    assert_eq!(out.stop, StopReason::Completed);
    writer.finish(&out).unwrap();
    same_files(&whole, &pieces);
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&pieces);
}

/// A sink that fails stops the run at that row: the error is the sink's, not a panic.
#[test]
fn a_failing_sink_stops_the_run_with_its_error() {
    struct Full(usize);
    impl RowSink for Full {
        fn begin(&mut self, _: &[Column], _: &[RecordedPoint]) -> std::io::Result<()> {
            Ok(())
        }
        fn push(&mut self, _: &[f64]) -> std::io::Result<()> {
            self.0 += 1;
            if self.0 > 10 {
                return Err(std::io::Error::other("disk full"));
            }
            Ok(())
        }
    }
    let mut sim = Simulation::new(&shipped("straight-ride.json")).unwrap();
    let mut sink = Full(0);
    let e = sim.run(&mut sink, &RunControl::new()).unwrap_err();
    assert!(matches!(&e, RunError::Sink(io) if io.to_string() == "disk full"), "{e}");
    assert_eq!(sink.0, 11);
    // The eleventh row, at 1 kHz, is that of 10 ms: the run went no further.
    assert!((sim.time() - 0.01).abs() < 1e-12, "stopped at {}", sim.time());
}

#[test]
fn the_shipped_rides_figures_are_drawn_from_every_row() {
    for (name, stem) in [("straight-ride.json", "straight"), ("curve-ride.json", "curve")] {
        let scenario = shipped(name);
        let out = run(&scenario).unwrap();
        assert!(out.record.len() <= EXACT_ROWS);
        let dir = tempdir(stem);
        let written = maglev_report::write_run(&dir, &scenario, &out).unwrap();
        // The figures drawn from the whole record, as before the rows were streamed.
        let all = tempdir(&format!("{stem}-all-rows"));
        let mut expected = match scenario.figures() {
            maglev_sim::Figures::CurveRide => {
                let lines = maglev_report::guideway_polylines(scenario.guideway(), 0.02);
                let options = maglev_report::CurveRideOptions {
                    closeups: maglev_report::default_closeups(scenario.guideway()),
                    png: true,
                };
                let mut f =
                    maglev_report::curve_ride_figures_with(&out.record, &lines, &all, &options)
                        .unwrap();
                f.extend(maglev_report::magnet_figures(&out.record, &all, true).unwrap());
                f
            }
            _ => {
                let options = StraightRideOptions { png: true, ..Default::default() };
                maglev_report::straight_ride_figures_with(&out.record, &all, &options).unwrap()
            }
        };
        assert!(expected.len() >= 16, "{expected:?}");
        for figure in expected.drain(..) {
            let file = figure.file_name().unwrap();
            assert!(written.iter().any(|w| w.file_name() == Some(file)), "{file:?} not written");
            let ours = std::fs::read(dir.join(file)).unwrap();
            assert!(ours == std::fs::read(&figure).unwrap(), "{stem}: {file:?} differs");
        }
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_dir_all(&all);
    }
}

/// A sink that passes the rows on to a [`RunWriter`] and counts what the writer holds.
struct Counting<'a> {
    writer: RunWriter<'a>,
    most_held: usize,
}

impl RowSink for Counting<'_> {
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> std::io::Result<()> {
        self.writer.begin(columns, points)
    }

    fn push(&mut self, row: &[f64]) -> std::io::Result<()> {
        self.writer.push(row)?;
        self.most_held = self.most_held.max(self.writer.figure_rows());
        Ok(())
    }
}

/// A ride of more rows than are kept whole: streamed, it gives the files of the same run kept
/// in memory, byte for byte (thinned figures included), and the writer never holds more rows
/// than a bound set by the columns alone, far fewer than the run has.
#[test]
fn a_long_streamed_run_writes_the_files_of_the_run_in_memory_and_holds_a_bounded_number_of_rows() {
    let scenario = straight_ride_with(|s| s["duration"] = serde_json::json!(60.0));
    let kept = run(&scenario).unwrap();
    let rows = kept.record.len();
    assert_eq!(rows, 60_001);
    let in_memory = tempdir("long-in-memory");
    maglev_report::write_run(&in_memory, &scenario, &kept).unwrap();
    let streamed = tempdir("long-streamed");
    let mut sink = Counting { writer: RunWriter::new(&streamed, &scenario).unwrap(), most_held: 0 };
    let out = Simulation::new(&scenario).unwrap().run(&mut sink, &RunControl::new()).unwrap();
    assert_eq!(sink.writer.rows(), rows as u64);
    assert_eq!(out.air_gaps.end_time, Some(60.0));
    let (held, bound) = (sink.writer.figure_rows(), sink.writer.max_figure_rows());
    sink.writer.finish(&out).unwrap();
    same_files(&in_memory, &streamed);
    // Every row went to the CSV; the rows held for the figures stayed below a bound that the
    // number of columns sets (maglev-report's figure_record tests feed a million rows).
    let csv = std::fs::read_to_string(streamed.join("timeseries.csv")).unwrap();
    assert_eq!(csv.lines().count(), rows + 1);
    assert!(sink.most_held > 0 && sink.most_held <= bound, "{} > {bound}", sink.most_held);
    assert!(held < rows, "{held} rows held at the end");
    let _ = std::fs::remove_dir_all(&in_memory);
    let _ = std::fs::remove_dir_all(&streamed);
}

/// A run kept in memory has a limit of its own, checked before it starts; a scenario may ask
/// for more rows, which `Simulation::run` into a sink (and `maglev run`) writes without
/// keeping them.
#[test]
fn a_run_in_memory_refuses_more_rows_than_it_may_keep() {
    // 2.1 M rows: more than a run keeps in memory, fewer recorded numbers than a scenario may
    // ask for (rows times 59 columns below 1.5e8).
    let long = straight_ride_with(|s| s["duration"] = serde_json::json!(2100.0));
    let e = run(&long).unwrap_err();
    assert!(matches!(e, RunError::TooManyRows { rows: 2_100_001, .. }), "{e}");
    let e = e.to_string();
    assert!(e.contains("straight-ride.json") && e.contains("`duration`"), "{e}");
    assert!(e.contains(&maglev_sim::MAX_ROWS_IN_MEMORY.to_string()), "{e}");
    assert!(e.contains("RowSink"), "{e}");
    // A scenario's own limit is the rows streamed.
    let e = try_straight_ride_with(|s| s["duration"] = serde_json::json!(60_000.0)).unwrap_err();
    assert!(e.contains("`duration`") && e.contains("50000000"), "{e}");
    // An hour at 1 kHz, 3.6 M rows of 59 columns (2.1e8 numbers): a scenario that streams
    // (it was refused for the numbers a run in memory would keep), and too many to keep.
    let hour = straight_ride_with(|s| {
        s["duration"] = serde_json::json!(3600.0);
        s["output_rate"] = serde_json::json!(1000.0);
    });
    let e = run(&hour).unwrap_err();
    assert!(matches!(e, RunError::TooManyRows { rows: 3_600_001, columns: 59, .. }), "{e}");
    assert!(e.to_string().contains("1.5e8 numbers"), "{e}");
}
