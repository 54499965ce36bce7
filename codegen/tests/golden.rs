//! Golden file: the code generated for `geometry/conveyor.json` is checked in as
//! `tests/golden/conveyor.rs`, so that any change of the derivation, the CSE or the emitter
//! shows up in review as a diff of the generated code.
//!
//! After an intended change: `UPDATE_GOLDEN=1 cargo test -p maglev-codegen --test golden`.

use std::path::{Path, PathBuf};

use codegen::generate;
use codegen::EmitOptions;
use maglev_geometry::Geometry;

const UPDATE: &str = "UPDATE_GOLDEN=1 cargo test -p maglev-codegen --test golden";

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn golden_path() -> PathBuf {
    workspace().join("tests/golden/conveyor.rs")
}

/// Exactly what `maglev-dynamics/build.rs` generates for the conveyor.
fn generate_conveyor() -> String {
    let geometry = Geometry::read(&workspace().join("geometry/conveyor.json")).unwrap();
    let options = EmitOptions {
        type_name: "Conveyor".into(),
        dynamics_crate: "crate".into(),
        ..EmitOptions::default()
    };
    generate(&geometry, &options).unwrap_or_else(|e| panic!("{e}")).code
}

/// The first line where `a` and `b` differ (1-based), with both versions of it.
fn first_difference(a: &str, b: &str) -> Option<(usize, String, String)> {
    let (mut la, mut lb) = (a.lines(), b.lines());
    for n in 1.. {
        match (la.next(), lb.next()) {
            (None, None) => return (a != b).then(|| (n, "<end>".into(), "<end>".into())),
            (x, y) if x == y => continue,
            (x, y) => {
                return Some((
                    n,
                    x.unwrap_or("<end of file>").to_string(),
                    y.unwrap_or("<end of file>").to_string(),
                ))
            }
        }
    }
    unreachable!()
}

#[test]
fn generated_conveyor_matches_golden_file() {
    let code = generate_conveyor();
    let path = golden_path();
    if std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &code).unwrap();
        eprintln!("wrote {} ({} bytes)", path.display(), code.len());
        return;
    }
    let golden = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!("cannot read golden file {}: {e}\nto create it, run: {UPDATE}", path.display())
    });
    if golden != code {
        let (line, want, got) = first_difference(&golden, &code).unwrap();
        panic!(
            "generated code for geometry/conveyor.json differs from {} \
             (golden {} bytes, generated {} bytes); first difference at line {line}:\n\
             golden:    {want}\ngenerated: {got}\n\
             If the change is intended, update the golden file with:\n    {UPDATE}\n\
             and review the diff before committing it.",
            path.display(),
            golden.len(),
            code.len(),
        );
    }
}

#[test]
fn generation_is_deterministic() {
    // Every run builds fresh hash maps with fresh random seeds, so iteration-order
    // dependence in the derivation or CSE would show up here.
    let first = generate_conveyor();
    for _ in 0..2 {
        let again = generate_conveyor();
        if let Some((line, a, b)) = first_difference(&first, &again) {
            panic!("two generations differ at line {line}:\n  {a}\n  {b}");
        }
        assert_eq!(first, again);
    }
}

#[test]
fn difference_report_finds_the_first_differing_line() {
    assert_eq!(first_difference("a\nb\n", "a\nb\n"), None);
    assert_eq!(first_difference("a\nb\nc", "a\nx\nc"), Some((2, "b".into(), "x".into())));
    assert_eq!(first_difference("a\nb", "a"), Some((2, "b".into(), "<end of file>".into())));
    // Same lines, different line endings.
    assert!(first_difference("a\n", "a").is_some());
}
