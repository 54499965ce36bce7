//! Many states at once: the scalar type the generated code is generic over, and the batch
//! API that evaluates M, k and g (paper eq. 2) of many states of one vehicle.
//!
//! The generated engines emit their equations a second time, generic over a [`Lanes`] type
//! (`equations_lanes`), from the same CSE'd program in the same order. With `f64` that is the
//! scalar code; with [`Batch`] (two or four lanes of a `wide` vector, [`BATCH_WIDTH`]), every
//! operation works on that many states at once. IEEE addition, subtraction, multiplication
//! and negation are the same in every lane as in scalar code, nothing is reassociated, and sin
//! and cos are computed per lane with the kernel that the scalar code picks, so **every lane
//! equals the scalar result bit for bit** (tested in `tests/batch.rs`; a NaN may differ in
//! sign or payload).
//!
//! The batch API ([`VehicleDynamics::equations_batch`](crate::VehicleDynamics::equations_batch),
//! [`MultibodyDynamics::equations_batch`](crate::MultibodyDynamics::equations_batch),
//! [`DynamicsEngine::equations_batch`](crate::DynamicsEngine::equations_batch)) takes states
//! and gives results as flat row-major arrays, the layout of NumPy's (N, n) and (N, n, n)
//! arrays. Engines without lane code (tape, hand-written) evaluate one state at a time. A
//! batch of the generated engines of at least [`PARALLEL_FROM`] states is also split over the
//! threads of rayon's global pool (`RAYON_NUM_THREADS` sets how many), each thread a run of
//! whole lane groups into its own rows: the same bits on any number of threads.

use std::ops::{Add, Mul, Neg, Sub};

use nalgebra::{DMatrix, DVector, Vector3, Vector6};

use crate::{Equations, InertialParameters, State, TreeEquations, TreeState};

/// A number type of the generated code: `f64`, or several `f64` lanes computed at once.
///
/// Implementations must compute `+`, `-`, `*` and unary `-` lane by lane with IEEE
/// double-precision rounding, so that every lane equals the scalar result.
pub trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// Number of lanes.
    const WIDTH: usize;
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// Lane `i` is `lane(i)`.
    fn from_fn(lane: impl FnMut(usize) -> f64) -> Self;
    /// The value of lane `i`; panics if `i >= WIDTH`.
    fn lane(self, i: usize) -> f64;
    /// Whether |x| <= `bound` in every lane.
    fn all_at_most(self, bound: f64) -> bool;
}

impl Lanes for f64 {
    const WIDTH: usize = 1;
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn from_fn(mut lane: impl FnMut(usize) -> f64) -> f64 {
        lane(0)
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        assert_eq!(i, 0, "an f64 has one lane");
        self
    }
    #[inline(always)]
    fn all_at_most(self, bound: f64) -> bool {
        self.abs() <= bound
    }
}

/// The `wide` vector inside [`Batch`]: four lanes where the target has AVX (one register),
/// two on baseline x86_64 (one SSE2 register). Measured on baseline x86_64 (BENCHMARKS.md,
/// "Batches"), two lanes are faster than four in two registers: the lane code keeps more of
/// its values in the 16 registers.
#[cfg(target_feature = "avx")]
type Vector = wide::f64x4;
#[cfg(not(target_feature = "avx"))]
type Vector = wide::f64x2;

/// Lanes of [`Batch`]: 4 where the target has AVX, else 2.
pub const BATCH_WIDTH: usize = if cfg!(target_feature = "avx") { 4 } else { 2 };

/// The lane type of the batch API: [`BATCH_WIDTH`] `f64` lanes in a `wide` vector.
///
/// A type of our own rather than `wide`'s because `wide` negates as `0 - x`, which gives +0
/// for -(+0) where IEEE negation (and the scalar code) gives -0; `Batch` negates as `-0 - x`,
/// which is IEEE negation for every number.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Batch(Vector);

impl Batch {
    /// The lanes.
    pub fn to_array(self) -> [f64; BATCH_WIDTH] {
        self.0.to_array()
    }

    /// A batch of these lanes.
    pub fn new(lanes: [f64; BATCH_WIDTH]) -> Batch {
        Batch(Vector::new(lanes))
    }
}

impl Add for Batch {
    type Output = Batch;
    #[inline(always)]
    fn add(self, other: Batch) -> Batch {
        Batch(self.0 + other.0)
    }
}

impl Sub for Batch {
    type Output = Batch;
    #[inline(always)]
    fn sub(self, other: Batch) -> Batch {
        Batch(self.0 - other.0)
    }
}

impl Mul for Batch {
    type Output = Batch;
    #[inline(always)]
    fn mul(self, other: Batch) -> Batch {
        Batch(self.0 * other.0)
    }
}

impl Neg for Batch {
    type Output = Batch;
    #[inline(always)]
    fn neg(self) -> Batch {
        Batch(Vector::splat(-0.0) - self.0)
    }
}

impl Lanes for Batch {
    const WIDTH: usize = BATCH_WIDTH;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Batch(Vector::splat(x))
    }
    #[inline(always)]
    fn from_fn(lane: impl FnMut(usize) -> f64) -> Self {
        Batch::new(std::array::from_fn(lane))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn all_at_most(self, bound: f64) -> bool {
        use wide::CmpLe;
        self.0.abs().cmp_le(Vector::splat(bound)).move_mask() == (1 << BATCH_WIDTH) - 1
    }
}

/// Where the lane code (`equations_lanes`) reads its state: Y, Yd and the point forces of
/// `S::WIDTH` states, one per lane. [`LaneState`] holds them; the batch API reads them from
/// the rows of its arrays.
pub trait LaneInputs<S> {
    /// Coordinate `k` of Y \[m, rad\].
    fn coordinate(&self, k: usize) -> S;
    /// Rate `k` of Yd \[m/s, rad/s\].
    fn rate(&self, k: usize) -> S;
    /// Component `axis` of the force on point `point` \[N\], in the axes of its body.
    fn force(&self, point: usize, axis: usize) -> S;
}

/// Where the lane code (`equations_lanes`) writes M, k and g of `S::WIDTH` states.
/// [`LaneEquations`] holds them; the batch API writes them into the rows of its arrays.
pub trait LaneOutputs<S> {
    /// M(Y)\[i\]\[j\] \[kg, kg m, kg m^2\].
    fn set_mass_matrix(&mut self, i: usize, j: usize, value: S);
    /// k(Y, Yd)\[i\] \[N, N m\].
    fn set_gyroscopic(&mut self, i: usize, value: S);
    /// g(Y, Yd)\[i\] \[N, N m\].
    fn set_generalized_force(&mut self, i: usize, value: S);
}

/// Y, Yd and the point forces of `S::WIDTH` states of a vehicle with `N` coordinates, one
/// state per lane: the lane code's inputs held in memory.
#[derive(Debug, Clone)]
pub struct LaneState<S, const N: usize> {
    /// Y \[m, rad\].
    pub coordinates: [S; N],
    /// Yd \[m/s, rad/s\].
    pub rates: [S; N],
    /// The force on each point \[N\], in the axes of its body.
    pub forces: Vec<[S; 3]>,
}

impl<S: Copy, const N: usize> LaneInputs<S> for LaneState<S, N> {
    #[inline(always)]
    fn coordinate(&self, k: usize) -> S {
        self.coordinates[k]
    }
    #[inline(always)]
    fn rate(&self, k: usize) -> S {
        self.rates[k]
    }
    #[inline(always)]
    fn force(&self, point: usize, axis: usize) -> S {
        self.forces[point][axis]
    }
}

/// M, k and g (eq. 2) of `S::WIDTH` states, one per lane: the lane code's outputs held in
/// memory.
#[derive(Debug, Clone, Copy)]
pub struct LaneEquations<S, const N: usize> {
    /// M(Y) \[kg, kg m, kg m^2\], `mass_matrix[i][j]`.
    pub mass_matrix: [[S; N]; N],
    /// k(Y, Yd) \[N, N m\].
    pub gyroscopic: [S; N],
    /// g(Y, Yd) \[N, N m\].
    pub generalized_forces: [S; N],
}

impl<S: Lanes, const N: usize> LaneEquations<S, N> {
    /// All entries zero.
    pub fn zeros() -> Self {
        let zero = S::splat(0.0);
        LaneEquations {
            mass_matrix: [[zero; N]; N],
            gyroscopic: [zero; N],
            generalized_forces: [zero; N],
        }
    }
}

impl<S: Copy, const N: usize> LaneOutputs<S> for LaneEquations<S, N> {
    #[inline(always)]
    fn set_mass_matrix(&mut self, i: usize, j: usize, value: S) {
        self.mass_matrix[i][j] = value;
    }
    #[inline(always)]
    fn set_gyroscopic(&mut self, i: usize, value: S) {
        self.gyroscopic[i] = value;
    }
    #[inline(always)]
    fn set_generalized_force(&mut self, i: usize, value: S) {
        self.generalized_forces[i] = value;
    }
}

/// M, k and g of many states, row-major: state `i`'s M(Y) is
/// `mass_matrices[i * n * n..(i + 1) * n * n]`, row by row, its k and g `gyroscopic[i * n..(i + 1) * n]` and
/// `generalized_forces[i * n..(i + 1) * n]`, for `n` coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct EquationBatch {
    coordinate_count: usize,
    /// M(Y) of every state \[kg, kg m, kg m^2\].
    pub mass_matrices: Vec<f64>,
    /// k(Y, Yd) of every state \[N, N m\].
    pub gyroscopic: Vec<f64>,
    /// g(Y, Yd) of every state \[N, N m\].
    pub generalized_forces: Vec<f64>,
}

impl EquationBatch {
    /// Zeros for `count` states of `coordinate_count` coordinates.
    pub fn zeros(coordinate_count: usize, count: usize) -> EquationBatch {
        let n = coordinate_count;
        EquationBatch {
            coordinate_count: n,
            mass_matrices: vec![0.0; count * n * n],
            gyroscopic: vec![0.0; count * n],
            generalized_forces: vec![0.0; count * n],
        }
    }

    /// Number of coordinates of each state.
    pub fn coordinate_count(&self) -> usize {
        self.coordinate_count
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.gyroscopic.len() / self.coordinate_count.max(1)
    }

    /// Whether there are no states.
    pub fn is_empty(&self) -> bool {
        self.gyroscopic.is_empty()
    }

    /// M(Y) of state `i` \[kg, kg m, kg m^2\].
    pub fn mass_matrix(&self, i: usize) -> DMatrix<f64> {
        let n = self.coordinate_count;
        DMatrix::from_row_slice(n, n, &self.mass_matrices[i * n * n..(i + 1) * n * n])
    }

    /// k(Y, Yd) of state `i` \[N, N m\].
    pub fn gyroscopic(&self, i: usize) -> DVector<f64> {
        let n = self.coordinate_count;
        DVector::from_column_slice(&self.gyroscopic[i * n..(i + 1) * n])
    }

    /// g(Y, Yd) of state `i` \[N, N m\].
    pub fn generalized_forces(&self, i: usize) -> DVector<f64> {
        let n = self.coordinate_count;
        DVector::from_column_slice(&self.generalized_forces[i * n..(i + 1) * n])
    }
}

/// Panics unless the arrays of a batch fit `n` coordinates and `points` points.
fn check_batch(
    n: usize,
    points: usize,
    coordinates: &[f64],
    rates: &[f64],
    forces: Option<&[f64]>,
    out: &EquationBatch,
) -> usize {
    assert!(n > 0, "a vehicle has coordinates");
    let count = coordinates.len() / n;
    assert!(
        coordinates.len() == count * n
            && rates.len() == count * n
            && forces.is_none_or(|f| f.len() == count * points * 3)
            && out.coordinate_count == n
            && out.mass_matrices.len() == count * n * n
            && out.gyroscopic.len() == count * n
            && out.generalized_forces.len() == count * n,
        "a batch of {count} states of {n} coordinates and {points} points needs {} \
         coordinates and rates, {} force components and an EquationBatch of that size \
         (given {} coordinates, {} rates, {} force components, {} results of {} coordinates)",
        count * n,
        count * points * 3,
        coordinates.len(),
        rates.len(),
        forces.map_or(0, <[f64]>::len),
        out.len(),
        out.coordinate_count
    );
    count
}

/// State `i`'s forces as vectors: point `p`'s is `forces[(i * points + p) * 3..]`, zero
/// without forces.
fn forces_of(forces: Option<&[f64]>, i: usize, points: usize, into: &mut Vec<Vector3<f64>>) {
    into.clear();
    match forces {
        Some(forces) => into.extend(
            forces[i * points * 3..(i + 1) * points * 3]
                .chunks_exact(3)
                .map(Vector3::from_column_slice),
        ),
        None => into.resize(points, Vector3::zeros()),
    }
}

/// The batch API of a rigid vehicle one state at a time: what engines without lane code do.
pub(crate) fn rigid_one_by_one(
    points: usize,
    coordinates: &[f64],
    rates: &[f64],
    forces: Option<&[f64]>,
    out: &mut EquationBatch,
    mut equations: impl FnMut(&State, &[Vector3<f64>], &mut Equations),
) {
    let count = check_batch(6, points, coordinates, rates, forces, out);
    let mut point_forces = Vec::with_capacity(points);
    let mut one = Equations::default();
    for i in 0..count {
        let state = State {
            coordinates: Vector6::from_column_slice(&coordinates[i * 6..(i + 1) * 6]),
            rates: Vector6::from_column_slice(&rates[i * 6..(i + 1) * 6]),
        };
        forces_of(forces, i, points, &mut point_forces);
        equations(&state, &point_forces, &mut one);
        // nalgebra stores by columns, the batch by rows (an engine's M may be symmetric only
        // to rounding).
        out.mass_matrices[i * 36..(i + 1) * 36]
            .copy_from_slice(one.mass_matrix.transpose().as_slice());
        out.gyroscopic[i * 6..(i + 1) * 6].copy_from_slice(one.gyroscopic.as_slice());
        out.generalized_forces[i * 6..(i + 1) * 6]
            .copy_from_slice(one.generalized_forces.as_slice());
    }
}

/// The batch API of a tree one state at a time: what engines without lane code do.
pub(crate) fn tree_one_by_one(
    n: usize,
    points: usize,
    coordinates: &[f64],
    rates: &[f64],
    forces: Option<&[f64]>,
    out: &mut EquationBatch,
    mut equations: impl FnMut(&TreeState, &[Vector3<f64>], &mut TreeEquations),
) {
    let count = check_batch(n, points, coordinates, rates, forces, out);
    let mut point_forces = Vec::with_capacity(points);
    let mut state = TreeState::zeros(n);
    let mut one = TreeEquations::zeros(n);
    for i in 0..count {
        state.coordinates.copy_from_slice(&coordinates[i * n..(i + 1) * n]);
        state.rates.copy_from_slice(&rates[i * n..(i + 1) * n]);
        forces_of(forces, i, points, &mut point_forces);
        equations(&state, &point_forces, &mut one);
        // nalgebra stores by columns, the batch by rows (an engine's M may be symmetric only
        // to rounding).
        let rows = &mut out.mass_matrices[i * n * n..(i + 1) * n * n];
        for (r, row) in rows.chunks_exact_mut(n).enumerate() {
            for (c, entry) in row.iter_mut().enumerate() {
                *entry = one.mass_matrix[(r, c)];
            }
        }
        out.gyroscopic[i * n..(i + 1) * n].copy_from_slice(one.gyroscopic.as_slice());
        out.generalized_forces[i * n..(i + 1) * n]
            .copy_from_slice(one.generalized_forces.as_slice());
    }
}

/// Y and Yd of one group of [`BATCH_WIDTH`] states, read from the rows of the batch's arrays
/// where the lane code uses them (no copy into lanes first), without point forces.
struct StateRows<'a, const N: usize> {
    coordinates: [&'a [f64; N]; BATCH_WIDTH],
    rates: [&'a [f64; N]; BATCH_WIDTH],
}

impl<const N: usize> LaneInputs<Batch> for StateRows<'_, N> {
    #[inline(always)]
    fn coordinate(&self, k: usize) -> Batch {
        Batch::new(self.coordinates.map(|row| row[k]))
    }
    #[inline(always)]
    fn rate(&self, k: usize) -> Batch {
        Batch::new(self.rates.map(|row| row[k]))
    }
    #[inline(always)]
    fn force(&self, _point: usize, _axis: usize) -> Batch {
        Batch::splat(0.0)
    }
}

/// [`StateRows`] with the rows of the point forces.
struct StateAndForceRows<'a, const N: usize> {
    states: StateRows<'a, N>,
    forces: [&'a [f64]; BATCH_WIDTH],
}

impl<const N: usize> LaneInputs<Batch> for StateAndForceRows<'_, N> {
    #[inline(always)]
    fn coordinate(&self, k: usize) -> Batch {
        self.states.coordinate(k)
    }
    #[inline(always)]
    fn rate(&self, k: usize) -> Batch {
        self.states.rate(k)
    }
    #[inline(always)]
    fn force(&self, point: usize, axis: usize) -> Batch {
        Batch::new(self.forces.map(|row| row[point * 3 + axis]))
    }
}

/// The outputs of one group of [`BATCH_WIDTH`] states, written into the rows of the batch's
/// arrays as the lane code computes them.
struct BatchOutputs<'a, const N: usize> {
    mass_matrix: [&'a mut [[f64; N]; N]; BATCH_WIDTH],
    gyroscopic: [&'a mut [f64; N]; BATCH_WIDTH],
    generalized_forces: [&'a mut [f64; N]; BATCH_WIDTH],
}

impl<const N: usize> LaneOutputs<Batch> for BatchOutputs<'_, N> {
    #[inline(always)]
    fn set_mass_matrix(&mut self, i: usize, j: usize, value: Batch) {
        for (row, x) in self.mass_matrix.iter_mut().zip(value.to_array()) {
            row[i][j] = x;
        }
    }
    #[inline(always)]
    fn set_gyroscopic(&mut self, i: usize, value: Batch) {
        for (row, x) in self.gyroscopic.iter_mut().zip(value.to_array()) {
            row[i] = x;
        }
    }
    #[inline(always)]
    fn set_generalized_force(&mut self, i: usize, value: Batch) {
        for (row, x) in self.generalized_forces.iter_mut().zip(value.to_array()) {
            row[i] = x;
        }
    }
}

/// Splits `values` (whole rows of `len` numbers) into its first [`BATCH_WIDTH`] rows, each an
/// array; where it has fewer, the missing rows are rows of `spare`.
fn rows_mut<'a, const M: usize>(
    values: &'a mut [f64],
    spare: &'a mut [[f64; M]; BATCH_WIDTH],
) -> [&'a mut [f64; M]; BATCH_WIDTH] {
    let mut rows = values.chunks_exact_mut(M).map(|row| row.try_into().expect("a whole row"));
    let mut spare = spare.iter_mut();
    std::array::from_fn(|_| rows.next().unwrap_or_else(|| spare.next().expect("a spare row")))
}

/// Lane code that the batch API runs: the generated engines implement it with their
/// `equations_lanes` (generic over where the lanes come from, so that a batch without point
/// forces is compiled without them).
pub trait LaneKernel<const N: usize> {
    /// M, k and g of [`Batch::WIDTH`](Lanes::WIDTH) states: `equations_lanes` of the
    /// generated code.
    fn lane_equations(
        &self,
        parameters: &InertialParameters,
        state: &impl LaneInputs<Batch>,
        g0: f64,
        out: &mut impl LaneOutputs<Batch>,
    );
}

/// The fewest states of a batch that [`equations_by_lanes`] splits over the threads of
/// rayon's pool: below, starting the threads costs more than they save.
pub const PARALLEL_FROM: usize = 2048;

/// The batch API on lane code: `kernel` (a generated engine) evaluates
/// [`Batch::WIDTH`](Lanes::WIDTH) states at once, reading them from the rows of the arrays and
/// writing its results into the rows of `out`. A last, partial group repeats its last state
/// in the unused lanes, whose results go to spare rows and are dropped. A batch of at least
/// [`PARALLEL_FROM`] states is split into one run of whole groups per thread of rayon's pool,
/// each writing its own rows of `out` (every state is computed alone, so the results are the
/// same bits however the batch is split). Called by the generated code's `equations_batch`;
/// the arguments are those of
/// [`VehicleDynamics::equations_batch`](crate::VehicleDynamics::equations_batch).
pub fn equations_by_lanes<const N: usize>(
    kernel: &(impl LaneKernel<N> + Sync),
    parameters: &InertialParameters,
    (coordinates, rates): (&[f64], &[f64]),
    forces: Option<&[f64]>,
    points: usize,
    g0: f64,
    out: &mut EquationBatch,
) {
    use rayon::prelude::*;
    let count = check_batch(N, points, coordinates, rates, forces, out);
    let threads = rayon::current_num_threads();
    let rows = EquationRows {
        mass_matrices: &mut out.mass_matrices,
        gyroscopic: &mut out.gyroscopic,
        generalized_forces: &mut out.generalized_forces,
    };
    if count < PARALLEL_FROM || threads < 2 {
        return lanes_into(kernel, parameters, (coordinates, rates), forces, points, g0, rows);
    }
    let per = count.div_ceil(threads).next_multiple_of(BATCH_WIDTH);
    let stride = points * 3;
    rows.mass_matrices
        .par_chunks_mut(per * N * N)
        .zip(rows.gyroscopic.par_chunks_mut(per * N))
        .zip(rows.generalized_forces.par_chunks_mut(per * N))
        .enumerate()
        .for_each(|(chunk, ((mass_matrices, gyroscopic), generalized_forces))| {
            let states = chunk * per..chunk * per + gyroscopic.len() / N;
            fn part<'v>(
                values: &'v [f64],
                states: &std::ops::Range<usize>,
                width: usize,
            ) -> &'v [f64] {
                &values[states.start * width..states.end * width]
            }
            lanes_into(
                kernel,
                parameters,
                (part(coordinates, &states, N), part(rates, &states, N)),
                forces.map(|f| part(f, &states, stride)),
                points,
                g0,
                EquationRows { mass_matrices, gyroscopic, generalized_forces },
            );
        });
}

/// The rows of an [`EquationBatch`] that one call of the lane code fills.
struct EquationRows<'a> {
    mass_matrices: &'a mut [f64],
    gyroscopic: &'a mut [f64],
    generalized_forces: &'a mut [f64],
}

/// [`equations_by_lanes`] on one thread, for the states of `coordinates` into `out`.
fn lanes_into<const N: usize>(
    kernel: &impl LaneKernel<N>,
    parameters: &InertialParameters,
    (coordinates, rates): (&[f64], &[f64]),
    forces: Option<&[f64]>,
    points: usize,
    g0: f64,
    out: EquationRows<'_>,
) {
    let count = coordinates.len() / N;
    // On the heap: for a large tree the spare matrices would be megabytes of stack.
    let mut spare_matrices: Box<[[[f64; N]; N]]> = vec![[[0.0; N]; N]; BATCH_WIDTH].into();
    let mut spare_gyroscopic = [[0.0; N]; BATCH_WIDTH];
    let mut spare_generalized = [[0.0; N]; BATCH_WIDTH];
    let stride = points * 3;
    // Rows of N, so that a state's M is an N x N array and its stores need no bounds checks.
    let (mass_matrices, _) = out.mass_matrices.as_chunks_mut::<N>();
    let groups = mass_matrices
        .chunks_mut(BATCH_WIDTH * N)
        .zip(out.gyroscopic.chunks_mut(BATCH_WIDTH * N))
        .zip(out.generalized_forces.chunks_mut(BATCH_WIDTH * N));
    for (group, ((matrices, gyroscopic), generalized)) in groups.enumerate() {
        let first = group * BATCH_WIDTH;
        let state = |lane: usize| (first + lane).min(count - 1);
        let row = |lane: usize| state(lane) * N..(state(lane) + 1) * N;
        let states: StateRows<N> = StateRows {
            coordinates: std::array::from_fn(|lane| {
                coordinates[row(lane)].try_into().expect("a whole row")
            }),
            rates: std::array::from_fn(|lane| rates[row(lane)].try_into().expect("a whole row")),
        };
        let mut matrices = matrices.chunks_exact_mut(N).map(|m| m.try_into().expect("N rows"));
        let mut spare = spare_matrices.iter_mut();
        let mut outputs = BatchOutputs {
            mass_matrix: std::array::from_fn(|_| {
                matrices.next().unwrap_or_else(|| spare.next().expect("a spare matrix"))
            }),
            gyroscopic: rows_mut(gyroscopic, &mut spare_gyroscopic),
            generalized_forces: rows_mut(generalized, &mut spare_generalized),
        };
        match forces {
            Some(forces) => {
                let inputs = StateAndForceRows {
                    states,
                    forces: std::array::from_fn(|lane| &forces[state(lane) * stride..][..stride]),
                };
                kernel.lane_equations(parameters, &inputs, g0, &mut outputs);
            }
            None => kernel.lane_equations(parameters, &states, g0, &mut outputs),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batch_arithmetic_is_ieee_lane_by_lane() {
        let x = Batch::from_fn(|lane| [0.0, -2.25, 1.5, -0.0][lane % 4]);
        let y = Batch::from_fn(|lane| [3.0, 0.1, -0.0, 7.0][lane % 4]);
        for lane in 0..BATCH_WIDTH {
            let (a, b) = (x.lane(lane), y.lane(lane));
            // -(+0) is -0 (wide's own negation gives +0).
            assert_eq!((-x).lane(lane).to_bits(), (-a).to_bits(), "lane {lane}");
            assert_eq!((x + y).lane(lane).to_bits(), (a + b).to_bits());
            assert_eq!((x - y).lane(lane).to_bits(), (a - b).to_bits());
            assert_eq!((x * y).lane(lane).to_bits(), (a * b).to_bits());
        }
        assert!(x.all_at_most(2.25) && !x.all_at_most(2.0));
    }
}
