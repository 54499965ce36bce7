//! The build script's fixtures generated with exact partials and lane code, and every geometry
//! with its generated engine: for the tests that hold the other engines to the generated code
//! (derivatives, batches, compiled code). Included by those tests with
//! `#[path = "common/generated.rs"] mod generated;` rather than from `common/mod.rs`, so that
//! the test binaries that need none of the fixtures do not compile them.

use std::path::Path;

use maglev_dynamics::{DynamicsEngine, Geometry};

use crate::common::fixture;

fixture!(two_body, "two-body.rs", TwoBody);
fixture!(test_vehicle, "test-vehicle.rs", TestVehicle);
fixture!(random_tree_0, "random-tree-0.rs", RandomTree0);
fixture!(random_tree_1, "random-tree-1.rs", RandomTree1);
fixture!(random_tree_2, "random-tree-2.rs", RandomTree2);

fn read(path: &Path) -> Geometry {
    Geometry::read(path).unwrap_or_else(|e| panic!("{e}"))
}

/// A geometry file of the repository, by its path from the workspace root.
pub fn shipped(file: &str) -> Geometry {
    read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(file))
}

/// A geometry the build script wrote (`random-tree-0`, `chain-16`, ...).
pub fn fixture(name: &str) -> Geometry {
    read(&Path::new(env!("OUT_DIR")).join(format!("{name}.json")))
}

/// Every geometry with its generated engine: both conveyors, the reference-data vehicles and
/// three random trees.
pub fn generated_engines() -> Vec<(Geometry, DynamicsEngine)> {
    vec![
        (shipped("geometry/conveyor.json"), maglev_dynamics::Conveyor::new().into()),
        (shipped("geometry/test-vehicle.json"), TestVehicle::new().into()),
        (shipped("geometry/sprung-conveyor.json"), maglev_dynamics::SprungConveyor::new().into()),
        (shipped("tests/reference-data/two-body.json"), TwoBody::new().into()),
        (fixture("random-tree-0"), RandomTree0::new().into()),
        (fixture("random-tree-1"), RandomTree1::new().into()),
        (fixture("random-tree-2"), RandomTree2::new().into()),
    ]
}
