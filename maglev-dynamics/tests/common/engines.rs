//! Engines and random inputs shared by the tests that compare an engine's calls with each
//! other (`selected_kinematics.rs`, `stage.rs`).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use maglev_dynamics::Conveyor;
use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{Geometry, State, Vector6, VehicleDynamics};

/// A geometry file of `geometry/`.
pub fn geometry(file: &str) -> Geometry {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry").join(file);
    Geometry::read(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Every engine for both shipped geometries, with the geometry.
pub fn engines() -> Vec<(&'static str, Box<dyn VehicleDynamics>, Geometry)> {
    let conveyor = geometry("conveyor.json");
    let test_vehicle = geometry("test-vehicle.json");
    assert!(Conveyor::was_generated_from(&conveyor));
    assert!(TestVehicle::was_generated_from(&test_vehicle));
    vec![
        ("generated conveyor", Box::new(Conveyor::new()), conveyor.clone()),
        ("generated test vehicle", Box::new(TestVehicle::new()), test_vehicle.clone()),
        ("tape conveyor", Box::new(TapeDynamics::new(&conveyor).unwrap()), conveyor.clone()),
        (
            "tape test vehicle",
            Box::new(TapeDynamics::new(&test_vehicle).unwrap()),
            test_vehicle.clone(),
        ),
        ("hand-written conveyor", Box::new(ReferenceDynamics::new(&conveyor)), conveyor),
        (
            "hand-written test vehicle",
            Box::new(ReferenceDynamics::new(&test_vehicle)),
            test_vehicle,
        ),
    ]
}

/// splitmix64: deterministic test inputs.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    pub fn signed(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// A state with small angles (the trig kernel's short path) or large ones (its general
/// path).
pub fn random_state(rng: &mut Rng, small_angles: bool) -> State {
    let angle = if small_angles { 0.12 } else { 4.0 };
    State {
        coordinates: Vector6::from_fn(|i, _| rng.signed() * if i < 3 { 5.0 } else { angle }),
        rates: Vector6::from_fn(|_, _| rng.signed() * 3.0),
    }
}

/// The panic message of `f`, or `None` if it returns.
pub fn panic_message(f: impl FnOnce()) -> Option<String> {
    let payload = catch_unwind(AssertUnwindSafe(f)).err()?;
    Some(
        payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default(),
    )
}

/// `geometry/test-vehicle.json`, the vehicle of the reference data: `build.rs` generates it
/// into `$OUT_DIR` for the tests only (a fixture, not public API), through the public API as
/// any other crate's generated engine.
#[allow(dead_code)] // each test uses a different part of it
mod test_vehicle {
    include!(concat!(env!("OUT_DIR"), "/test-vehicle.rs"));
}
use test_vehicle::TestVehicle;
