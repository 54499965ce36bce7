//! The batch API (`equations_batch`) against one state at a time (`equations`), bit for bit,
//! for every engine: the generated engines evaluate two or four states at once in SIMD lanes
//! (`equations_lanes` with `maglev_dynamics::Batch`), the others one by one.
//!
//! The states mix small attitudes (the short sin/cos kernel for a whole group of lanes) with
//! large ones (up to 3 rad, past pi/4: the reduced kernel lane by lane), and the batches have
//! lengths that are not a multiple of the lane width (a partial last group).

mod common;

use std::path::Path;

use common::trees::SplitMix;
use maglev_dynamics::{
    Batch, DynamicsEngine, EquationBatch, Equations, Geometry, InertialParameters, LaneEquations,
    LaneState, Lanes, State, TreeEquations, TreeState, Vector3, Vector6, VehicleDynamics,
};

#[path = "common/generated.rs"]
mod generated;

use generated::{generated_engines, shipped};

/// `count` states of `n` coordinates and their forces on `points` points, flat: every third
/// state has small angles (below 0.1 rad), the others up to 3 rad; positions to 2 m.
fn random_batch(rng: &mut SplitMix, n: usize, points: usize, count: usize) -> Batched {
    let mut coordinates = Vec::with_capacity(count * n);
    for i in 0..count {
        let angle = if i % 3 == 0 { 0.1 } else { 3.0 };
        coordinates.extend((0..n).map(|k| rng.next() * if k < 3 { 2.0 } else { angle }));
    }
    Batched {
        coordinates,
        rates: (0..count * n).map(|_| rng.next() * 1.5).collect(),
        forces: (0..count * points * 3).map(|_| rng.next() * 200.0).collect(),
    }
}

struct Batched {
    coordinates: Vec<f64>,
    rates: Vec<f64>,
    forces: Vec<f64>,
}

/// M, k and g of state `i` of `batch` from the engine's `equations`, as rows of bits.
fn one_state(
    engine: &DynamicsEngine,
    parameters: &InertialParameters,
    batch: &Batched,
    i: usize,
) -> Vec<u64> {
    let (n, points) = (engine.coordinate_count(), engine.points().len());
    let coordinates = &batch.coordinates[i * n..(i + 1) * n];
    let rates = &batch.rates[i * n..(i + 1) * n];
    let forces: Vec<Vector3<f64>> = batch.forces[i * points * 3..(i + 1) * points * 3]
        .chunks_exact(3)
        .map(Vector3::from_column_slice)
        .collect();
    let (mass_matrix, gyroscopic, generalized) = match engine {
        DynamicsEngine::Rigid(e) => {
            let state = State {
                coordinates: Vector6::from_column_slice(coordinates),
                rates: Vector6::from_column_slice(rates),
            };
            let mut out = Equations::default();
            e.equations(parameters, &state, &forces, 9.81, &mut out);
            (
                out.mass_matrix.transpose().as_slice().to_vec(),
                out.gyroscopic.as_slice().to_vec(),
                out.generalized_forces.as_slice().to_vec(),
            )
        }
        DynamicsEngine::Tree(e) => {
            let state = TreeState {
                coordinates: coordinates.to_vec().into(),
                rates: rates.to_vec().into(),
            };
            let mut out = TreeEquations::zeros(n);
            e.equations(parameters, &state, &forces, 9.81, &mut out);
            (
                out.mass_matrix.transpose().as_slice().to_vec(),
                out.gyroscopic.as_slice().to_vec(),
                out.generalized_forces.as_slice().to_vec(),
            )
        }
    };
    bits([mass_matrix, gyroscopic, generalized].concat())
}

fn bits(values: Vec<f64>) -> Vec<u64> {
    values.into_iter().map(f64::to_bits).collect()
}

/// State `i`'s results in `out`, as rows of bits.
fn of_batch(out: &EquationBatch, i: usize) -> Vec<u64> {
    let n = out.coordinate_count();
    bits(
        [
            &out.mass_matrices[i * n * n..(i + 1) * n * n],
            &out.gyroscopic[i * n..(i + 1) * n],
            &out.generalized_forces[i * n..(i + 1) * n],
        ]
        .concat(),
    )
}

/// `engine.equations_batch` over batches of 1 to 11 states, and of one large enough to be
/// split over threads, equals `equations` state by state.
fn assert_batch_is_one_by_one(geometry: &Geometry, engine: &DynamicsEngine, seed: u64) {
    let mut rng = SplitMix(seed);
    let (n, points) = (engine.coordinate_count(), engine.points().len());
    let parameters = InertialParameters::of_geometry(geometry);
    for count in [1, 2, 3, 4, 5, 11, maglev_dynamics::PARALLEL_FROM + 3] {
        let mut batch = random_batch(&mut rng, n, points, count);
        for with_forces in [true, false] {
            let mut out = EquationBatch::zeros(n, count);
            let states = (batch.coordinates.as_slice(), batch.rates.as_slice());
            let forces = with_forces.then_some(batch.forces.as_slice());
            engine.equations_batch(&parameters, states, forces, 9.81, &mut out);
            assert_eq!(out.len(), count);
            if !with_forces {
                // No point forces: as zero forces, state by state.
                batch.forces.fill(0.0);
            }
            for i in 0..count {
                assert_eq!(
                    of_batch(&out, i),
                    one_state(engine, &parameters, &batch, i),
                    "{} ({}): state {i} of a batch of {count}, forces: {with_forces}",
                    geometry.name(),
                    engine.name()
                );
            }
        }
    }
}

#[test]
fn the_generated_engines_batches_equal_their_single_states_bit_for_bit() {
    for (seed, (geometry, engine)) in generated_engines().into_iter().enumerate() {
        assert_batch_is_one_by_one(&geometry, &engine, 40 + seed as u64);
    }
}

#[test]
fn the_tape_and_hand_written_engines_batch_one_state_at_a_time() {
    for (seed, (geometry, _)) in generated_engines().into_iter().enumerate() {
        let tape = DynamicsEngine::tape(&geometry).unwrap();
        assert_batch_is_one_by_one(&geometry, &tape, 60 + seed as u64);
        let reference = DynamicsEngine::reference(&geometry);
        assert_batch_is_one_by_one(&geometry, &reference, 80 + seed as u64);
    }
}

#[test]
fn the_lane_code_on_f64_is_the_scalar_code() {
    // `equations_lanes` is generic: with f64 it must be the scalar `equations`, and each lane
    // of a Batch the same as f64 on that lane's state.
    let geometry = shipped("geometry/conveyor.json");
    let parameters = InertialParameters::of_geometry(&geometry);
    let conveyor = maglev_dynamics::Conveyor::new();
    let points = conveyor.points().len();
    let mut rng = SplitMix(7);
    for _ in 0..16 {
        let width = Batch::WIDTH;
        let batch = random_batch(&mut rng, 6, points, width);
        let lane_state: LaneState<Batch, 6> = LaneState {
            coordinates: std::array::from_fn(|k| {
                Batch::from_fn(|lane| batch.coordinates[lane * 6 + k])
            }),
            rates: std::array::from_fn(|k| Batch::from_fn(|lane| batch.rates[lane * 6 + k])),
            forces: (0..points)
                .map(|p| {
                    std::array::from_fn(|a| {
                        Batch::from_fn(|lane| batch.forces[(lane * points + p) * 3 + a])
                    })
                })
                .collect(),
        };
        let mut lanes = LaneEquations::<Batch, 6>::zeros();
        maglev_dynamics::Conveyor::equations_lanes(&parameters, &lane_state, 9.81, &mut lanes);
        for lane in 0..width {
            let state: LaneState<f64, 6> = LaneState {
                coordinates: std::array::from_fn(|k| batch.coordinates[lane * 6 + k]),
                rates: std::array::from_fn(|k| batch.rates[lane * 6 + k]),
                forces: lane_state.forces.iter().map(|f| f.map(|x| x.lane(lane))).collect(),
            };
            let mut scalar = LaneEquations::<f64, 6>::zeros();
            maglev_dynamics::Conveyor::equations_lanes(&parameters, &state, 9.81, &mut scalar);
            let forces = &state.forces;
            let mut reference = Equations::default();
            let vectors: Vec<Vector3<f64>> = forces.iter().map(|f| Vector3::from(*f)).collect();
            conveyor.equations(
                &parameters,
                &State {
                    coordinates: Vector6::from(state.coordinates),
                    rates: Vector6::from(state.rates),
                },
                &vectors,
                9.81,
                &mut reference,
            );
            for r in 0..6 {
                assert_eq!(scalar.gyroscopic[r].to_bits(), reference.gyroscopic[r].to_bits());
                assert_eq!(
                    scalar.generalized_forces[r].to_bits(),
                    reference.generalized_forces[r].to_bits()
                );
                assert_eq!(
                    lanes.generalized_forces[r].lane(lane).to_bits(),
                    reference.generalized_forces[r].to_bits()
                );
                for c in 0..6 {
                    assert_eq!(
                        scalar.mass_matrix[r][c].to_bits(),
                        reference.mass_matrix[(r, c)].to_bits()
                    );
                    assert_eq!(
                        lanes.mass_matrix[r][c].lane(lane).to_bits(),
                        reference.mass_matrix[(r, c)].to_bits()
                    );
                }
            }
        }
    }
}

#[test]
fn the_shipped_engines_have_lane_code() {
    // The comparisons above would pass as well if the generated engines fell back to one
    // state at a time; the generated files must have their own `equations_batch`.
    for file in ["conveyor.rs", "sprung-conveyor.rs", "random-tree-0.rs"] {
        let code = std::fs::read_to_string(Path::new(env!("OUT_DIR")).join(file)).unwrap();
        assert!(code.contains("fn equations_batch("), "{file}");
        assert!(code.contains("dynamics::equations_by_lanes"), "{file}");
        assert!(code.contains("dynamics::sin_cos_lanes"), "{file}");
    }
}

#[test]
#[should_panic(expected = "a batch of 2 states of 6 coordinates and 12 points needs 12")]
fn a_wrongly_sized_batch_says_what_it_needs() {
    let conveyor = maglev_dynamics::Conveyor::new();
    let geometry = shipped("geometry/conveyor.json");
    let mut out = EquationBatch::zeros(6, 2);
    let forces = vec![0.0; 2 * 12 * 3];
    conveyor.equations_batch(
        &InertialParameters::of_geometry(&geometry),
        (&[0.0; 12], &[0.0; 11]),
        Some(&forces),
        9.81,
        &mut out,
    );
}
