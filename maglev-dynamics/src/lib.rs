//! Equations of motion of a rigid maglev vehicle (paper eq. 2):
//!
//! ```text
//! M(Y) Ydd + k(Y, Yd) = g(Y, Yd)
//! ```
//!
//! with Y = \[x, y, z, alpha, beta, gamma\] (paper eq. 1; docs/formats.md). Three engines implement
//! the one interface [`VehicleDynamics`]:
//!
//! - [`Conveyor`]: straight-line Rust generated at build time by `codegen` from
//!   `geometry/conveyor.json` (the fast one);
//! - [`TapeDynamics`]: the same derivation, evaluated at run time for any geometry file;
//! - [`ReferenceDynamics`]: a hand-written nalgebra implementation, for tests and
//!   benchmarks.
//!
//! A geometry with bodies hung on the vehicle (a tree, 6 + n coordinates) has its own engine
//! with matrices of dynamic size, [`TreeDynamics`] (hand-written, recursive), outside the
//! 6-coordinate [`VehicleDynamics`] that the simulation runs.
//!
//! The ten inertial parameters ([`InertialParameters`]: m, h, I_O) are run-time inputs, so a
//! load change needs no regeneration; the geometry (point positions) is folded in as constants.
//!
//! ```
//! use maglev_dynamics::{
//!     Conveyor, InertialParameters, Load, Matrix3, State, Vector3, VehicleDynamics,
//! };
//!
//! let vehicle = Conveyor::new();
//! let empty = InertialParameters::vehicle(80.0, Matrix3::from_diagonal(&Vector3::new(13.91, 14.06, 26.49)));
//! let loaded = empty.with_load(&Load {
//!     mass: 25.0,
//!     position: Vector3::new(0.0, 0.0, 0.25),
//!     inertia: Matrix3::from_diagonal(&Vector3::new(0.552, 1.151, 1.443)),
//! });
//! // Each support magnet carries a quarter of the weight: the vehicle hovers (Ydd = 0).
//! let forces: Vec<Vector3<f64>> = vehicle
//!     .points()
//!     .iter()
//!     .map(|p| match p.kind {
//!         maglev_dynamics::PointKind::SupportMagnet => Vector3::new(0.0, 0.0, 105.0 * 9.81 / 4.0),
//!         _ => Vector3::zeros(),
//!     })
//!     .collect();
//! let ydd = vehicle.accelerations(&loaded, &State::default(), &forces, 9.81)?;
//! assert!(ydd.abs().max() < 1e-12);
//! # Ok::<(), maglev_dynamics::DynamicsError>(())
//! ```

#![warn(missing_docs)]
// `unsafe` only in `jit.rs` (calling the code Cranelift compiled), only with the `jit` feature.
#![cfg_attr(not(feature = "jit"), forbid(unsafe_code))]
#![cfg_attr(feature = "jit", deny(unsafe_code))]

pub use maglev_geometry::{Body, Geometry, Joint, JointKind, Point, PointKind};
pub use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};

mod batch;
mod body;
mod derivatives;
mod engine;
mod generated;
#[cfg(feature = "jit")]
mod jit;
mod multibody;
mod reference;
mod rotation;
mod selection;
mod state;
mod tape;
mod tree_solver;
mod trig;

pub use batch::{
    equations_by_lanes, Batch, EquationBatch, LaneEquations, LaneInputs, LaneKernel, LaneOutputs,
    LaneState, Lanes, BATCH_WIDTH, PARALLEL_FROM,
};
pub use body::{InertialParameters, Load};
pub use derivatives::{
    central_difference_partials, central_difference_point_jacobians, forward_dynamics_derivatives,
    EquationPartials, ForwardDynamicsDerivatives, PointJacobian,
};
pub use engine::{DynamicsEngine, EngineKind, MAX_DERIVED_COORDINATES};
pub use generated::{
    generated_engine, generated_tree_engine, Conveyor, SprungConveyor, GENERATED_GEOMETRIES,
};
pub use maglev_cas::CheckFailed;
pub use maglev_geometry::STANDARD_GRAVITY;
pub use multibody::{MultibodyDynamics, TreeDynamics, TreeEquations, TreeState};
pub use reference::ReferenceDynamics;
pub use rotation::{forward_axis, rotation};
pub use selection::PointSelection;
pub use state::{dynamics_json, tree_dynamics_json, LoadFormat, StateFile, StateFileFormat};
pub use tape::{CompileError, TapeDynamics, TreeTape};

/// Whether this build compiles a geometry's programs to machine code at run time
/// ([`DynamicsEngine::compiled`]; the `jit` feature, on by default).
pub const COMPILER_AVAILABLE: bool = cfg!(feature = "jit");
pub use tree_solver::TreeSolver;
pub use trig::{sin_cos, sin_cos_all, sin_cos_lanes};

/// Position and rates of the vehicle: Y (paper eq. 1) and Yd.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Y = \[x, y, z, alpha, beta, gamma\]: position of O in the inertial frame \[m\] and the
    /// Cardan angles \[rad\] of R = Rz(gamma) Ry(beta) Rx(alpha).
    pub coordinates: Vector6<f64>,
    /// Yd, the time derivative of Y \[m/s, rad/s\].
    pub rates: Vector6<f64>,
}

/// The three terms of eq. 2 at one state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Equations {
    /// M(Y), symmetric positive definite \[kg, kg m, kg m^2\].
    pub mass_matrix: Matrix6<f64>,
    /// k(Y, Yd), generalised gyroscopic forces \[N, N m\].
    pub gyroscopic: Vector6<f64>,
    /// g(Y, Yd), generalised applied forces: gravity at the mass centre plus
    /// J_p^T (R F_B) for every point force \[N, N m\].
    pub generalized_forces: Vector6<f64>,
}

/// Inertial position and velocity of one body point, p_I = r + R p (paper III.E, Fig. 8).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointKinematics {
    /// Inertial position \[m\].
    pub position: Vector3<f64>,
    /// Inertial velocity \[m/s\].
    pub velocity: Vector3<f64>,
}

/// `out[j] = all[points[j]]`, the default `selected_point_kinematics` of both engine traits.
/// Panics if the lengths differ or an index is out of range.
pub(crate) fn copy_selected(
    all: &[PointKinematics],
    points: &[usize],
    out: &mut [PointKinematics],
) {
    assert_eq!(points.len(), out.len(), "one output per selected point");
    let n = all.len();
    for (o, &p) in out.iter_mut().zip(points) {
        *o = *all
            .get(p)
            .unwrap_or_else(|| panic!("point index {p} out of range: the geometry has {n} points"));
    }
}

/// The callback of [`VehicleDynamics::stage`]: given the kinematics of the selected points
/// (in the selection's order), it writes the body-frame force on each point of the geometry
/// that it wants to change (the slice is the caller's `forces`, holding what it held before);
/// returning false stops the stage before M, k and g are computed.
pub type ApplyForces<'a> = dyn FnMut(&[PointKinematics], &mut [Vector3<f64>]) -> bool + 'a;

/// Why accelerations could not be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum DynamicsError {
    /// M(Y) is not positive definite (impossible inertial parameters).
    SingularMassMatrix,
    /// An input or result is NaN or infinite.
    NonFinite(&'static str),
}

impl std::fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DynamicsError::SingularMassMatrix => {
                write!(f, "mass matrix is not positive definite (check mass and inertia)")
            }
            DynamicsError::NonFinite(what) => write!(f, "{what} is not finite"),
        }
    }
}

impl std::error::Error for DynamicsError {}

/// The dynamics of one vehicle geometry: what every engine (generated, tape, hand-written)
/// provides. The simulation runs on any implementation.
///
/// An engine is `Send`, so that a simulation, a study's run or a Python call that releases the
/// interpreter's lock can take it to another thread; engines keep scratch space in cells, so
/// they are not `Sync` (one engine per thread).
pub trait VehicleDynamics: Send {
    /// Name of the geometry the engine was built for (`name` in the geometry file).
    fn name(&self) -> &str;

    /// The vehicle's points; `forces` arguments are indexed in this order.
    fn points(&self) -> &[Point];

    /// Evaluates M, k and g of eq. 2.
    ///
    /// `forces[i]` is the body-frame force on point `i` \[N\]; gravity `(0, 0, -g0)` acts at
    /// the mass centre c = h / m. Every entry of `out` is written (callers reuse one
    /// `Equations` across calls). Panics if `forces.len() != self.points().len()`.
    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut Equations,
    );

    /// Inertial position and velocity of every point (`out[i]` for point `i`).
    /// Panics if `out.len() != self.points().len()`.
    fn point_kinematics(&self, state: &State, out: &mut [PointKinematics]);

    /// Inertial position and velocity of chosen points: `out[j]` for point `points[j]`.
    /// `points` may be in any order and repeat points. Panics if
    /// `points.len() != out.len()` or an index is not below `self.points().len()`.
    ///
    /// This exists for speed: a caller that needs only some points (the simulation needs
    /// the support magnets at most integration stages) should not pay for the others.
    /// Each result equals the corresponding one of [`point_kinematics`] bit for bit.
    /// The default implementation computes every point with [`point_kinematics`] (into a
    /// temporary `Vec`) and copies the chosen ones, so it saves nothing. The generated
    /// engines override it: they compute the temporaries shared by several points, then
    /// only what each chosen point needs (once for a repeated point or points at the same
    /// body position). The hand-written engine computes the rotation once, then only the
    /// chosen points.
    ///
    /// [`point_kinematics`]: VehicleDynamics::point_kinematics
    fn selected_point_kinematics(
        &self,
        state: &State,
        points: &[usize],
        out: &mut [PointKinematics],
    ) {
        let mut all = vec![PointKinematics::default(); self.points().len()];
        self.point_kinematics(state, &mut all);
        copy_selected(&all, points, out);
    }

    /// The points `points` (any order, repeats allowed) prepared for [`stage`]: the
    /// kinematics of a stage are `out[j]` for point `points[j]`. Panics if an index is not
    /// below `self.points().len()`.
    ///
    /// The default implementation keeps the list ([`PointSelection::new`]). The generated
    /// engines override it to group the points by class of coincident points once
    /// ([`PointSelection::with_classes`]), so that their [`stage`] does no mapping per call.
    ///
    /// [`stage`]: VehicleDynamics::stage
    fn select_points(&self, points: &[usize]) -> PointSelection {
        PointSelection::new(points, self.points().len())
    }

    /// One evaluation of eq. 2 for an integration stage whose point forces depend on the
    /// kinematics of some points: computes the kinematics of the points of `selection` into
    /// `kinematics` (`kinematics[j]` for point `selection.points()[j]`, bit for bit what
    /// [`selected_point_kinematics`] gives), then calls `apply_forces(kinematics, forces)`,
    /// which fills `forces` (body-frame force on each point of the geometry, as for
    /// [`equations`]) from them, then computes M, k and g into `out`, bit for bit what
    /// [`equations`] gives with those forces.
    ///
    /// If `apply_forces` returns false (the caller found something that stops the
    /// evaluation), `stage` returns false at once: `out` is left as it was. Otherwise it
    /// returns true and every entry of `out` is written. Panics if
    /// `kinematics.len() != selection.len()`, `forces.len() != self.points().len()` or a
    /// selected index is out of range. `selection` should come from this engine's
    /// [`select_points`]; one made otherwise gives the same results, without the speed.
    ///
    /// This exists for speed: the simulation calls it at every integration stage. The
    /// default implementation is [`selected_point_kinematics`], the callback and
    /// [`equations`], so it saves nothing. The generated engines override it with one
    /// function that computes sin and cos of the angles once for both, and the kinematics of
    /// the selected classes of coincident points from the slots the selection recorded.
    ///
    /// [`selected_point_kinematics`]: VehicleDynamics::selected_point_kinematics
    /// [`equations`]: VehicleDynamics::equations
    /// [`select_points`]: VehicleDynamics::select_points
    // The arguments are those of the two calls it replaces plus the callback; a struct of
    // them would only be unpacked again.
    #[allow(clippy::too_many_arguments)]
    fn stage(
        &self,
        parameters: &InertialParameters,
        state: &State,
        selection: &PointSelection,
        kinematics: &mut [PointKinematics],
        forces: &mut [Vector3<f64>],
        apply_forces: &mut ApplyForces<'_>,
        g0: f64,
        out: &mut Equations,
    ) -> bool {
        self.selected_point_kinematics(state, selection.points(), kinematics);
        if !apply_forces(kinematics, forces) {
            return false;
        }
        self.equations(parameters, state, forces, g0, out);
        true
    }

    /// M, k and g with their partial derivatives by the coordinates, the rates and the point
    /// forces ([`EquationPartials`], sized by `EquationPartials::zeros(6, points)`), every
    /// entry written. Panics on a wrongly sized `out` or force list.
    ///
    /// The default implementation differences [`equations`](VehicleDynamics::equations)
    /// centrally ([`central_difference_partials`]); the generated and tape engines override it
    /// with the CAS's exact derivatives and say so in
    /// [`exact_partials`](VehicleDynamics::exact_partials).
    fn equation_partials(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut EquationPartials,
    ) {
        let tree_state = TreeState {
            coordinates: DVector::from_column_slice(state.coordinates.as_slice()),
            rates: DVector::from_column_slice(state.rates.as_slice()),
        };
        let equations = |s: &TreeState, f: &[Vector3<f64>], out: &mut TreeEquations| {
            let state = State {
                coordinates: Vector6::from_column_slice(s.coordinates.as_slice()),
                rates: Vector6::from_column_slice(s.rates.as_slice()),
            };
            let mut eq = Equations::default();
            self.equations(parameters, &state, f, g0, &mut eq);
            out.mass_matrix.copy_from(&eq.mass_matrix);
            out.gyroscopic.copy_from(&eq.gyroscopic);
            out.generalized_forces.copy_from(&eq.generalized_forces);
        };
        central_difference_partials(equations, &tree_state, forces, out);
    }

    /// The derivatives of every point's position and velocity by the coordinates and rates
    /// (`out[i]` for point `i`, each `PointJacobian::zeros(6)`), every entry written. Panics if
    /// `out.len() != self.points().len()`.
    ///
    /// The default differences [`point_kinematics`](VehicleDynamics::point_kinematics)
    /// centrally ([`central_difference_point_jacobians`]); the generated and tape engines
    /// override it with the CAS's exact derivatives (where
    /// [`exact_partials`](VehicleDynamics::exact_partials) is true).
    fn point_jacobians(&self, state: &State, out: &mut [PointJacobian]) {
        assert_eq!(out.len(), self.points().len(), "one Jacobian per point of the geometry");
        let tree_state = TreeState {
            coordinates: DVector::from_column_slice(state.coordinates.as_slice()),
            rates: DVector::from_column_slice(state.rates.as_slice()),
        };
        let kinematics = |s: &TreeState, out: &mut [PointKinematics]| {
            let state = State {
                coordinates: Vector6::from_column_slice(s.coordinates.as_slice()),
                rates: Vector6::from_column_slice(s.rates.as_slice()),
            };
            self.point_kinematics(&state, out);
        };
        central_difference_point_jacobians(kinematics, &tree_state, out);
    }

    /// True if [`equation_partials`](VehicleDynamics::equation_partials) and
    /// [`point_jacobians`](VehicleDynamics::point_jacobians) are exact (derived by the CAS),
    /// false if they difference the equations and kinematics (the defaults).
    fn exact_partials(&self) -> bool {
        false
    }

    /// M, k and g (eq. 2) of many states at once, as flat row-major arrays (NumPy's (N, 6)
    /// and (N, 6, 6)): state `i`'s Y is `coordinates[6 i..6 i + 6]`, its Yd `rates[6 i..]`, the
    /// force on its point `p` `forces[3 (i P + p)..]` for `P` points \[N\] (`None`: no point
    /// forces, gravity only, as for M(Y) and k(Y, Yd) alone), and its results are `out`'s
    /// `i`-th ([`EquationBatch`], sized by `EquationBatch::zeros(6, N)`). Each
    /// state's results equal [`equations`](Self::equations) of that state bit for bit.
    ///
    /// The default evaluates one state at a time; the generated engines evaluate
    /// [`Batch::WIDTH`](Lanes::WIDTH) states at once in SIMD lanes. Panics on wrongly sized
    /// arrays.
    fn equations_batch(
        &self,
        parameters: &InertialParameters,
        (coordinates, rates): (&[f64], &[f64]),
        forces: Option<&[f64]>,
        g0: f64,
        out: &mut EquationBatch,
    ) {
        let points = self.points().len();
        batch::rigid_one_by_one(points, coordinates, rates, forces, out, |state, forces, one| {
            self.equations(parameters, state, forces, g0, one)
        });
    }

    /// Ydd from eq. 2, M Ydd = g - k ([`Equations::accelerations`]) \[m/s^2, rad/s^2\].
    fn accelerations(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
    ) -> Result<Vector6<f64>, DynamicsError> {
        let mut eq = Equations::default();
        self.equations(parameters, state, forces, g0, &mut eq);
        eq.accelerations()
    }
}

impl Equations {
    /// Solves M Ydd = g - k for Ydd: by block elimination of the m E block with the 3x3
    /// adjugate when M has that block (every rigid body in these coordinates), else by Cholesky
    /// factorisation of the symmetric 6x6 M. Inlined: the simulation waits for it at every
    /// integration stage, and the result then stays in registers.
    #[inline]
    pub fn accelerations(&self) -> Result<Vector6<f64>, DynamicsError> {
        let rhs = self.generalized_forces - self.gyroscopic;
        let ydd = block_solve(&self.mass_matrix, &rhs)
            .or_else(|| cholesky_solve(&self.mass_matrix, &rhs))
            .ok_or(DynamicsError::SingularMassMatrix)?;
        // NaN or infinity anywhere in M, k or g reaches the solution (or fails the
        // factorisation), so checking the result is enough.
        // The sum is finite only if every entry is (short of an overflow of the sum itself,
        // which the entry-wise check below then settles).
        if ydd.sum().is_finite() || ydd.iter().all(|x| x.is_finite()) {
            Ok(ydd)
        } else if self.mass_matrix.iter().all(|x| x.is_finite()) {
            Err(DynamicsError::NonFinite("generalised force"))
        } else {
            Err(DynamicsError::NonFinite("mass matrix"))
        }
    }
}

/// The smallest Hadamard ratio det(S) / (s00 s11 s22) of the Schur complement at which
/// [`block_solve`] uses the adjugate (below it, cancellation in the cofactors could cost more
/// digits than cond(S) alone; a rigid body's S is close to diagonal, with a ratio near 1).
const ADJUGATE_MIN_HADAMARD_RATIO: f64 = 1e-3;

/// Solves M x = b when M = [\[m E, A\], \[A^T, B\]] (the translational block is m times the
/// identity, as for every rigid body whose first three coordinates are the inertial position
/// of a body point): x_r = S^-1 (b_r - A^T b_t / m) with the Schur complement
/// S = B - A^T A / m, then x_t = (b_t - A x_r) / m. A 3x3 solve instead of a 6x6 one.
///
/// The 3x3 system is solved with the adjugate, S^-1 = adj(S) / det(S), rather than by Cholesky
/// factorisation: the simulation waits for this solve at every integration stage, and the
/// adjugate's divisions (1/m and 1/det) depend on M only, so they are done while the forces
/// are still being computed, whereas the factorisation's triangular solves put divisions
/// between the forces and the accelerations. The adjugate is not backward stable: its
/// cofactors cancel when S is far from diagonal and ill-conditioned. It is used only when the
/// Hadamard ratio det(S) / (s00 s11 s22) (1 for a diagonal S; 1.000000 for the conveyor, with
/// or without the load) is at least [`ADJUGATE_MIN_HADAMARD_RATIO`]; there its error stays
/// within a small multiple of cond(S) times the rounding unit
/// (`tests::the_solve_agrees_with_the_general_cholesky_solve`).
/// Positive definiteness is checked by Sylvester's criterion on quantities the adjugate needs
/// anyway. `None` (the caller then factorises the whole M) if M has another structure, if S is
/// not positive definite, or if its Hadamard ratio is below the bound.
#[inline]
fn block_solve(m: &Matrix6<f64>, b: &Vector6<f64>) -> Option<Vector6<f64>> {
    let mass = m[(0, 0)];
    let identity_block = m[(1, 1)] == mass
        && m[(2, 2)] == mass
        && m[(0, 1)] == 0.0
        && m[(0, 2)] == 0.0
        && m[(1, 2)] == 0.0
        && m[(1, 0)] == 0.0
        && m[(2, 0)] == 0.0
        && m[(2, 1)] == 0.0;
    if !(identity_block && mass > 0.0) {
        return None;
    }
    // Scaled by m, S' = m S = m B - A^T A and r' = m b_r - A^T b_t, so that no division by m
    // comes before the solve: x_r = S^-1 (b_r - A^T b_t / m) = S'^-1 r'.
    let a = |i: usize, j: usize| m[(i, 3 + j)];
    let mut schur = [[0.0f64; 3]; 3];
    let mut rhs = [0.0f64; 3];
    for i in 0..3 {
        for j in i..3 {
            let ata = a(0, i) * a(0, j) + a(1, i) * a(1, j) + a(2, i) * a(2, j);
            schur[i][j] = mass * m[(3 + i, 3 + j)] - ata;
        }
        rhs[i] = mass * b[3 + i] - (a(0, i) * b[0] + a(1, i) * b[1] + a(2, i) * b[2]);
    }
    let inv_mass = 1.0 / mass;
    let [[s00, s01, s02], [_, s11, s12], [_, _, s22]] = schur;
    // The cofactors of the symmetric S' (adj(S') is symmetric too).
    let c00 = s11 * s22 - s12 * s12;
    let c01 = s02 * s12 - s01 * s22;
    let c02 = s01 * s12 - s02 * s11;
    let c11 = s00 * s22 - s02 * s02;
    let c12 = s01 * s02 - s00 * s12;
    let c22 = s00 * s11 - s01 * s01;
    let det = s00 * c00 + s01 * c01 + s02 * c02;
    // Sylvester: S' (and S) is positive definite iff its leading principal minors s00, c22 and
    // det are. Then s11, s22 > 0, and the Hadamard ratio is in (0, 1].
    if !(s00 > 0.0 && c22 > 0.0 && det > 0.0) {
        return None;
    }
    if !(det >= ADJUGATE_MIN_HADAMARD_RATIO * (s00 * s11 * s22)) {
        return None;
    }
    let inv_det = 1.0 / det;
    let [r0, r1, r2] = rhs;
    let x3 = (c00 * r0 + c01 * r1 + c02 * r2) * inv_det;
    let x4 = (c01 * r0 + c11 * r1 + c12 * r2) * inv_det;
    let x5 = (c02 * r0 + c12 * r1 + c22 * r2) * inv_det;
    let mut x = Vector6::zeros();
    x[3] = x3;
    x[4] = x4;
    x[5] = x5;
    for i in 0..3 {
        x[i] = (b[i] - (a(i, 0) * x3 + a(i, 1) * x4 + a(i, 2) * x5)) * inv_mass;
    }
    Some(x)
}

/// Solves M x = b for symmetric positive-definite 6x6 M by nalgebra's Cholesky factorisation
/// M = L L^T (it reads the lower triangle); `None` if M is not positive definite (or has NaN
/// on the diagonal of the factorisation). The general fallback of [`block_solve`].
fn cholesky_solve(m: &Matrix6<f64>, b: &Vector6<f64>) -> Option<Vector6<f64>> {
    nalgebra::Cholesky::new(*m).map(|l| l.solve(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    /// Deterministic numbers in [-1, 1) (xorshift64).
    fn numbers(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// A rigid body's M = [[m E, A], [A^T, B]] with a random coupling A and a Schur
    /// complement S = Q diag(eigenvalues) Q^T (random orthogonal Q, random scale).
    fn block_matrix(next: &mut impl FnMut() -> f64, eigenvalues: [f64; 3]) -> Matrix6<f64> {
        let mass = 50.0 + 100.0 * next().abs();
        let a = Matrix3::from_fn(|_, _| 5.0 * next());
        let q = Matrix3::from_fn(|_, _| next()).qr().q();
        let d = Matrix3::from_diagonal(&Vector3::from(eigenvalues));
        let s = q * d * q.transpose() * (1.0 + next().abs());
        let b = s + a.transpose() * a / mass;
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * mass));
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&a);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&a.transpose());
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&b);
        // Exactly symmetric, as the generated M is.
        for i in 0..6 {
            for j in 0..i {
                m[(i, j)] = m[(j, i)];
            }
        }
        m
    }

    #[test]
    fn the_solve_agrees_with_the_general_cholesky_solve() {
        // What `Equations::accelerations` does: the block solve, else the 6x6 factorisation.
        let solve = |m: &Matrix6<f64>, b: &Vector6<f64>| {
            block_solve(m, b).or_else(|| cholesky_solve(m, b)).expect("positive definite")
        };
        let mut next = numbers(12345);
        for condition in [1.0f64, 10.0, 1e2, 1e3, 1e4, 1e6, 1e9] {
            // Two spectra: evenly spread, and two equal eigenvalues far below the third (where
            // the adjugate's cofactors cancel most).
            for eigenvalues in [[1.0, condition.sqrt(), condition], [1.0, 1.0, condition]] {
                let mut by_adjugate = 0;
                for _ in 0..200 {
                    let m = block_matrix(&mut next, eigenvalues);
                    let b = Vector6::from_fn(|_, _| 100.0 * next());
                    by_adjugate += block_solve(&m, &b).is_some() as usize;
                    let x = solve(&m, &b);
                    let general = cholesky_solve(&m, &b).expect("positive definite");
                    // Both within a small multiple of cond(S) times the rounding unit of the
                    // exact solution (the largest multiple seen here is about 5; without the
                    // Hadamard bound the adjugate reaches thousands).
                    let scale = general.abs().max();
                    let multiple = (x - general).abs().max() / (condition * f64::EPSILON * scale);
                    assert!(multiple <= 100.0, "{eigenvalues:?}: {x} vs {general}");
                }
                // Well-conditioned S (a rigid body's) always take the adjugate: for cond <= 10
                // the Hadamard ratio is at least cond / (trace / 3)^3 > 0.15.
                if condition <= 10.0 {
                    assert_eq!(by_adjugate, 200, "{eigenvalues:?}");
                }
            }
        }
    }

    #[test]
    fn a_mass_matrix_without_the_translational_block_is_solved_by_cholesky() {
        // A general symmetric positive-definite M (B B^T + 6 E, no m E block): the block solve
        // declines and the result is nalgebra's LU solution, to rounding.
        let mut next = numbers(777);
        for _ in 0..100 {
            let b = Matrix6::from_fn(|_, _| next());
            let m = b * b.transpose() + Matrix6::identity() * 6.0;
            let g = Vector6::from_fn(|_, _| 10.0 * next());
            assert!(block_solve(&m, &g).is_none());
            let equations =
                Equations { mass_matrix: m, gyroscopic: Vector6::zeros(), generalized_forces: g };
            let x = equations.accelerations().unwrap();
            let lu = m.lu().solve(&g).unwrap();
            assert!((x - lu).abs().max() <= 1e-13 * lu.abs().max(), "{x} vs {lu}");
            assert!((m * x - g).abs().max() <= 1e-12 * g.abs().max());
        }
        // Indefinite, and NaN in M: no factorisation, and the errors say why.
        let mut m = Matrix6::identity();
        m[(4, 4)] = -1.0;
        let equations = Equations {
            mass_matrix: m,
            gyroscopic: Vector6::zeros(),
            generalized_forces: Vector6::repeat(1.0),
        };
        assert_eq!(equations.accelerations(), Err(DynamicsError::SingularMassMatrix));
        m[(4, 4)] = f64::NAN;
        let equations = Equations { mass_matrix: m, ..equations };
        assert!(equations.accelerations().is_err());
    }

    #[test]
    fn block_solve_rejects_a_schur_complement_that_is_not_positive_definite() {
        let mass = 2.0;
        let with_schur = |diagonal: [f64; 3]| {
            let mut m = Matrix6::zeros();
            for i in 0..3 {
                m[(i, i)] = mass;
                m[(3 + i, 3 + i)] = diagonal[i];
            }
            m
        };
        let b = Vector6::repeat(1.0);
        // det(S) > 0 in both: diag(1, -1, -1) fails only the second leading minor, diag(-1,
        // -1, 1) only the first.
        for diagonal in [[1.0, -1.0, -1.0], [-1.0, -1.0, 1.0]] {
            let m = with_schur(diagonal);
            assert!(block_solve(&m, &b).is_none(), "{diagonal:?}");
            assert!(cholesky_solve(&m, &b).is_none());
            let equations =
                Equations { mass_matrix: m, gyroscopic: Vector6::zeros(), generalized_forces: b };
            assert_eq!(equations.accelerations(), Err(DynamicsError::SingularMassMatrix));
        }
        // The same with S positive definite is solved, by the block path.
        let m = with_schur([1.0, 2.0, 3.0]);
        let x = block_solve(&m, &b).unwrap();
        assert!((m * x - b).abs().max() < 1e-15);
    }
}
