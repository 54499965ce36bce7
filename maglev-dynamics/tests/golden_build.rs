//! The code that `build.rs` generated and this crate compiled as `Conveyor` is the checked-in
//! golden file `tests/golden/conveyor.rs` (which `maglev-codegen`'s golden test regenerates).

const BUILT: &str = include_str!(concat!(env!("OUT_DIR"), "/conveyor.rs"));

#[test]
fn built_conveyor_is_the_golden_file() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/conveyor.rs");
    let golden =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        BUILT == golden,
        "the Conveyor code built by maglev-dynamics/build.rs differs from {}; \
         update it with: UPDATE_GOLDEN=1 cargo test -p maglev-codegen --test golden",
        path.display()
    );
}
