//! A property of sharded studies: whatever sequence of kills, resumes and merges an engineer
//! (or a batch scheduler) puts a study through, it ends either in a refusal or in results
//! identical, byte for byte, to the same study run at once; never in results that lost,
//! repeated or mixed a run.
//!
//! A kill is simulated as the operating system leaves it: the runs finished are in the
//! journal, the results files were never written, and the journal's last row may be cut off
//! in the middle (the process died while writing it).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use maglev_study::{merge, run_study, Options, Shard, Study};
use proptest::prelude::*;

const SHARDS: u64 = 2;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// A folder of its own for each use, under the target directory.
fn fresh_dir(name: &str) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("maglev-kills-{}-{name}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A study of the straight ride shortened to its lift-off and load step (2 s), 2 masses x 3
/// offsets, its base scenario beside it with absolute paths.
fn write_study(dir: &Path) -> Study {
    let mut ride: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("scenarios/straight-ride.json")).unwrap(),
    )
    .unwrap();
    let absolute = |p: &str| root().join("scenarios").join(p).display().to_string();
    ride["geometry"] = absolute(ride["geometry"].as_str().unwrap()).into();
    ride["magnet"]["table"] = absolute(ride["magnet"]["table"].as_str().unwrap()).into();
    ride["duration"] = 2.0.into();
    ride["timeline"] = serde_json::json!([ride["timeline"][0], ride["timeline"][1]]);
    std::fs::write(dir.join("ride.json"), ride.to_string()).unwrap();
    let file = dir.join("study.json");
    std::fs::write(
        &file,
        r#"{ "scenario": "ride.json",
             "parameters": [ { "path": "/timeline/1/mass", "values": [10, 60] },
                             { "path": "/timeline/1/position/0", "range": [-0.3, 0.3], "steps": 3 } ],
             "limits": { "min_gap_margin": 0.0005 } }"#,
    )
    .unwrap();
    Study::read(&file).unwrap()
}

/// Runs `shard` into `out` until `runs` runs of this call have finished (all, with `None`).
fn run(
    study: &Study,
    out: &Path,
    shard: u64,
    runs: Option<u64>,
    resume: bool,
) -> Result<(), maglev_study::StudyError> {
    let options = Options {
        out: out.to_path_buf(),
        jobs: 1,
        shard: Shard { index: shard, count: SHARDS },
        resume,
        keep_series: false,
    };
    let stop = AtomicBool::new(runs == Some(0));
    let finished = AtomicU64::new(0);
    run_study(study, &options, &stop, &|_, _| {
        if runs.is_some_and(|n| finished.fetch_add(1, Ordering::Relaxed) + 1 >= n) {
            stop.store(true, Ordering::Relaxed);
        }
    })
    .map(|_| ())
}

/// What a kill -9 leaves: no results files, and the journal's last `cut` bytes gone.
fn kill(out: &Path, cut: usize) {
    for name in ["results.csv", "results.parquet"] {
        let _ = std::fs::remove_file(out.join(name));
    }
    let journal = out.join("journal.csv");
    if let Ok(text) = std::fs::read(&journal) {
        let header = text.iter().position(|&b| b == b'\n').map_or(0, |n| n + 1);
        let keep = text.len().saturating_sub(cut).max(header);
        std::fs::write(&journal, &text[..keep]).unwrap();
    }
}

#[derive(Debug, Clone)]
enum Step {
    /// Run a shard (resuming or not) until it has done some runs, then kill it.
    Killed { shard: u64, runs: u64, resume: bool, cut: usize },
    /// Run a shard to its end (resuming or not).
    Finished { shard: u64, resume: bool },
    /// Merge the shards so far into the merged folder.
    Merge { partial: bool },
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        (0..SHARDS, 0..3u64, any::<bool>(), 0..120usize)
            .prop_map(|(shard, runs, resume, cut)| Step::Killed { shard, runs, resume, cut }),
        (0..SHARDS, any::<bool>()).prop_map(|(shard, resume)| Step::Finished { shard, resume }),
        any::<bool>().prop_map(|partial| Step::Merge { partial }),
    ]
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn kills_resumes_and_merges_end_in_a_refusal_or_the_studys_own_results(
        steps in proptest::collection::vec(step(), 1..7)
    ) {
        let dir = fresh_dir("case");
        let study = write_study(&dir);
        let once = dir.join("once");
        let options = Options {
            out: once.clone(),
            jobs: 2,
            shard: Shard::ALL,
            resume: false,
            keep_series: false,
        };
        run_study(&study, &options, &AtomicBool::new(false), &|_, _| {}).unwrap();
        let shard_dir = |k: u64| dir.join(format!("shard-{k}"));
        let shards: Vec<PathBuf> = (0..SHARDS).map(shard_dir).collect();
        let merged = dir.join("merged");
        let mut merged_whole = false;
        for step in &steps {
            // Each step may be refused (a folder already holding a study and no --resume, a
            // merge of shards not finished); none may panic or leave wrong results.
            match *step {
                Step::Killed { shard, runs, resume, cut } => {
                    if run(&study, &shard_dir(shard), shard, Some(runs), resume).is_ok() {
                        kill(&shard_dir(shard), cut);
                    }
                }
                Step::Finished { shard, resume } => {
                    let _ = run(&study, &shard_dir(shard), shard, None, resume);
                }
                Step::Merge { partial } => {
                    let present: Vec<PathBuf> =
                        shards.iter().filter(|d| d.join("study.json").exists()).cloned().collect();
                    if merge(&present, &merged, partial).is_ok() && !partial {
                        merged_whole = true;
                    }
                }
            }
            // A merge that was not partial holds the whole study, byte for byte.
            if merged_whole {
                for name in ["results.csv", "results.parquet"] {
                    prop_assert!(read(&once.join(name)) == read(&merged.join(name)), "{name}");
                }
            }
        }
        // Then each shard resumed to its end and merged: the study run at once.
        for k in 0..SHARDS {
            let resume = shard_dir(k).join("study.json").exists();
            let result = run(&study, &shard_dir(k), k, None, resume);
            prop_assert!(result.is_ok(), "shard {k}: {:?}", result.err());
        }
        let result = merge(&shards, &merged, false);
        prop_assert!(result.is_ok(), "merge: {:?}", result.err());
        for name in ["results.csv", "results.parquet", "study.json"] {
            prop_assert!(read(&once.join(name)) == read(&merged.join(name)), "{name} differs");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
