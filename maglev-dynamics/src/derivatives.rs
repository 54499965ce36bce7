//! Derivatives of the equations of motion: the partials of M, k and g of eq. 2 with respect to
//! the state and the point forces ([`EquationPartials`]), and from them the derivatives of the
//! forward dynamics Ydd = M^-1 (g - k) ([`ForwardDynamicsDerivatives`]).
//!
//! The generated code and the tape engines compute the partials exactly, from the CAS's
//! derivative programs (`maglev_cas::with_partials`, values and derivatives sharing their
//! subexpressions); the hand-written engines, which have no program, difference their
//! equations centrally ([`central_difference_partials`]) and say so
//! ([`MultibodyDynamics::exact_partials`](crate::MultibodyDynamics::exact_partials)).

use crate::{DMatrix, DVector, DynamicsError, PointKinematics, TreeEquations, TreeState, Vector3};

/// M, k and g of eq. 2 at one state and their partial derivatives with respect to the
/// coordinates Y, the rates Yd and the point forces F, for n coordinates and P points.
///
/// A partial that is zero at every state (M does not depend on the rates, nor a rigid
/// vehicle's equations on its position) is zero here; every engine writes every entry.
#[derive(Debug, Clone, PartialEq)]
pub struct EquationPartials {
    /// M, k and g, as the engine's `equations` gives them.
    pub equations: TreeEquations,
    /// ∂M/∂Y_k for k = 0..n: n matrices, n x n, symmetric \[kg/m, kg, kg m per m or rad\].
    pub mass_matrix_by_coordinates: Vec<DMatrix<f64>>,
    /// For each coordinate k, false if ∂M/∂Y_k is zero at every state (M of a rigid vehicle
    /// depends neither on its position nor on its yaw), so that
    /// [`forward_dynamics_derivatives`] skips it and [`zero_partials`](Self::zero_partials)
    /// need not clear it; true where it may not be zero.
    pub mass_matrix_depends_on: Vec<bool>,
    /// ∂k/∂Y, n x n: column k is ∂k/∂Y_k.
    pub gyroscopic_by_coordinates: DMatrix<f64>,
    /// ∂k/∂Yd, n x n: column k is ∂k/∂Yd_k.
    pub gyroscopic_by_rates: DMatrix<f64>,
    /// ∂g/∂Y, n x n (gravity, the point forces turning with the bodies, the joints' springs).
    pub generalized_forces_by_coordinates: DMatrix<f64>,
    /// ∂g/∂Yd, n x n (the joints' dampers).
    pub generalized_forces_by_rates: DMatrix<f64>,
    /// ∂g/∂F, n x 3P: column 3 p + a is the derivative by component a of the force on point
    /// p in its body's axes (the transposed Jacobian of the point): 1 in a force row of g, m
    /// in a moment row.
    pub generalized_forces_by_forces: DMatrix<f64>,
}

impl EquationPartials {
    /// Every entry zero, for `coordinate_count` coordinates and `point_count` points.
    pub fn zeros(coordinate_count: usize, point_count: usize) -> EquationPartials {
        let n = coordinate_count;
        EquationPartials {
            equations: TreeEquations::zeros(n),
            mass_matrix_by_coordinates: vec![DMatrix::zeros(n, n); n],
            mass_matrix_depends_on: vec![false; n],
            gyroscopic_by_coordinates: DMatrix::zeros(n, n),
            gyroscopic_by_rates: DMatrix::zeros(n, n),
            generalized_forces_by_coordinates: DMatrix::zeros(n, n),
            generalized_forces_by_rates: DMatrix::zeros(n, n),
            generalized_forces_by_forces: DMatrix::zeros(n, 3 * point_count),
        }
    }

    /// Number of coordinates n.
    pub fn coordinate_count(&self) -> usize {
        self.equations.gyroscopic.len()
    }

    /// Number of points P.
    pub fn point_count(&self) -> usize {
        self.generalized_forces_by_forces.ncols() / 3
    }

    /// Sets every partial (not the values) to zero and every entry of
    /// [`mass_matrix_depends_on`](Self::mass_matrix_depends_on) to false: what an engine does
    /// before it writes the partials that are not identically zero (and marks the ∂M/∂Y_k it
    /// writes).
    pub fn zero_partials(&mut self) {
        for (m, depends) in
            self.mass_matrix_by_coordinates.iter_mut().zip(&mut self.mass_matrix_depends_on)
        {
            if *depends {
                m.as_mut_slice().fill(0.0);
                *depends = false;
            }
        }
        for m in [
            &mut self.gyroscopic_by_coordinates,
            &mut self.gyroscopic_by_rates,
            &mut self.generalized_forces_by_coordinates,
            &mut self.generalized_forces_by_rates,
            &mut self.generalized_forces_by_forces,
        ] {
            m.as_mut_slice().fill(0.0);
        }
    }

    /// Panics unless these partials are sized for `coordinate_count` coordinates and
    /// `point_count` points.
    pub fn check_size(&self, coordinate_count: usize, point_count: usize) {
        let n = coordinate_count;
        let square = |m: &DMatrix<f64>| m.shape() == (n, n);
        assert!(
            square(&self.equations.mass_matrix)
                && self.equations.gyroscopic.len() == n
                && self.equations.generalized_forces.len() == n
                && self.mass_matrix_by_coordinates.len() == n
                && self.mass_matrix_depends_on.len() == n
                && self.mass_matrix_by_coordinates.iter().all(square)
                && square(&self.gyroscopic_by_coordinates)
                && square(&self.gyroscopic_by_rates)
                && square(&self.generalized_forces_by_coordinates)
                && square(&self.generalized_forces_by_rates)
                && self.generalized_forces_by_forces.shape() == (n, 3 * point_count),
            "equation partials sized for {} coordinates and {} points, not {n} and {point_count}",
            self.coordinate_count(),
            self.point_count()
        );
    }
}

/// The forward dynamics Ydd = M^-1 (g - k) of eq. 2 and its derivatives at one state:
///
/// ```text
/// ∂Ydd/∂Y_k  = M^-1 (∂g/∂Y_k - ∂k/∂Y_k - (∂M/∂Y_k) Ydd)
/// ∂Ydd/∂Yd_k = M^-1 (∂g/∂Yd_k - ∂k/∂Yd_k)
/// ∂Ydd/∂Q    = M^-1            (Q: generalised forces added to g)
/// ∂Ydd/∂F    = M^-1 ∂g/∂F      (F: the point forces, [`by_forces`](Self::by_forces))
/// ```
///
/// [`forward_dynamics_derivatives`] makes one; [`compute`](Self::compute) fills one again
/// without allocating (its buffers are reused), for callers in a loop.
#[derive(Debug, Clone)]
pub struct ForwardDynamicsDerivatives {
    /// Ydd \[m/s^2, rad/s^2\].
    pub accelerations: DVector<f64>,
    /// ∂Ydd/∂Y, n x n \[1/s^2\].
    pub by_coordinates: DMatrix<f64>,
    /// ∂Ydd/∂Yd, n x n \[1/s\].
    pub by_rates: DMatrix<f64>,
    /// ∂Ydd/∂Q = M^-1, n x n, for generalised forces Q added to g \[1/kg, 1/(kg m^2)\].
    pub by_generalized_forces: DMatrix<f64>,
    /// Work space: the Cholesky factor, its inverse, the residual's derivatives (4 n²).
    scratch: Vec<f64>,
}

impl PartialEq for ForwardDynamicsDerivatives {
    /// Equal if the results are (the work space is not compared).
    fn eq(&self, other: &Self) -> bool {
        self.accelerations == other.accelerations
            && self.by_coordinates == other.by_coordinates
            && self.by_rates == other.by_rates
            && self.by_generalized_forces == other.by_generalized_forces
    }
}

impl ForwardDynamicsDerivatives {
    /// Every entry zero, for `coordinate_count` coordinates.
    pub fn zeros(coordinate_count: usize) -> ForwardDynamicsDerivatives {
        let n = coordinate_count;
        ForwardDynamicsDerivatives {
            accelerations: DVector::zeros(n),
            by_coordinates: DMatrix::zeros(n, n),
            by_rates: DMatrix::zeros(n, n),
            by_generalized_forces: DMatrix::zeros(n, n),
            scratch: vec![0.0; 4 * n * n],
        }
    }

    /// Computes these derivatives from the equations' partials (see
    /// [`forward_dynamics_derivatives`]), reusing the buffers (resized if `partials` has
    /// another number of coordinates). Fails if M is not positive definite; the entries are
    /// then unspecified.
    pub fn compute(&mut self, partials: &EquationPartials) -> Result<(), DynamicsError> {
        let n = partials.coordinate_count();
        if self.accelerations.len() != n {
            *self = ForwardDynamicsDerivatives::zeros(n);
        }
        let eq = &partials.equations;
        let (factors, residual) = self.scratch.split_at_mut(2 * n * n);
        spd_inverse(&eq.mass_matrix, factors, self.by_generalized_forces.as_mut_slice())
            .ok_or(DynamicsError::SingularMassMatrix)?;
        let m_inv = self.by_generalized_forces.as_slice();
        // Column-major products written out (`axpy` of columns, skipping zeros): for these
        // sizes nalgebra's general product packs its operands for matrixmultiply's kernel and
        // costs more than the arithmetic (callgrind and criterion,
        // examples/derivative_instructions.rs).
        let times_inverse = |x: &[f64], out: &mut [f64]| {
            out.fill(0.0);
            for (k, &xk) in x.iter().enumerate() {
                if xk != 0.0 {
                    for (o, m) in out.iter_mut().zip(&m_inv[k * n..(k + 1) * n]) {
                        *o += m * xk;
                    }
                }
            }
        };
        // g - k into the first column of the residual's space, then Ydd.
        let rhs = &mut residual[..n];
        for ((r, g), k) in
            rhs.iter_mut().zip(eq.generalized_forces.iter()).zip(eq.gyroscopic.iter())
        {
            *r = g - k;
        }
        let accelerations = self.accelerations.as_mut_slice();
        times_inverse(rhs, accelerations);
        if accelerations.iter().any(|a| !a.is_finite()) {
            return Err(DynamicsError::SingularMassMatrix);
        }
        // The residual's derivatives: ∂(g - k - M Ydd)/∂Y_k, then ∂(g - k)/∂Yd_k, by columns.
        let (by_q, by_qd) = residual.split_at_mut(n * n);
        let difference = |a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut [f64]| {
            for ((o, x), y) in out.iter_mut().zip(a.as_slice()).zip(b.as_slice()) {
                *o = x - y;
            }
        };
        difference(
            &partials.generalized_forces_by_coordinates,
            &partials.gyroscopic_by_coordinates,
            by_q,
        );
        difference(&partials.generalized_forces_by_rates, &partials.gyroscopic_by_rates, by_qd);
        for k in (0..n).filter(|&k| partials.mass_matrix_depends_on[k]) {
            let dm = partials.mass_matrix_by_coordinates[k].as_slice();
            let column = &mut by_q[k * n..(k + 1) * n];
            for (j, &a) in accelerations.iter().enumerate() {
                for (c, m) in column.iter_mut().zip(&dm[j * n..(j + 1) * n]) {
                    *c -= m * a;
                }
            }
        }
        for (column, out) in
            by_q.chunks_exact(n).zip(self.by_coordinates.as_mut_slice().chunks_exact_mut(n))
        {
            times_inverse(column, out);
        }
        for (column, out) in
            by_qd.chunks_exact(n).zip(self.by_rates.as_mut_slice().chunks_exact_mut(n))
        {
            times_inverse(column, out);
        }
        Ok(())
    }

    /// ∂Ydd/∂F = M^-1 ∂g/∂F, n x 3P, of the partials these derivatives were computed from:
    /// column 3 p + a for component a of the force on point p, in its body's axes \[1/kg, or
    /// 1/(kg m) in an angle's row\].
    pub fn by_forces(&self, partials: &EquationPartials) -> DMatrix<f64> {
        &self.by_generalized_forces * &partials.generalized_forces_by_forces
    }
}

/// The forward dynamics and its derivatives from the equations' partials (see
/// [`ForwardDynamicsDerivatives`]): one Cholesky factorisation of M, its inverse, and one
/// product with the 2n columns of the residual's derivatives. Fails if M is not positive
/// definite.
pub fn forward_dynamics_derivatives(
    partials: &EquationPartials,
) -> Result<ForwardDynamicsDerivatives, DynamicsError> {
    let mut out = ForwardDynamicsDerivatives::zeros(partials.coordinate_count());
    out.compute(partials)?;
    Ok(out)
}

/// The inverse of a symmetric positive definite matrix by its Cholesky factor L (M = L Lᵀ,
/// M^-1 = L^-T L^-1), or `None` if it is not positive definite (or not finite).
///
/// Written out rather than nalgebra's `Cholesky::inverse`, which solves for the identity's
/// columns one by one through its general triangular solver: for the sprung conveyor's 10 x 10
/// M that took 24 500 instructions against about 3 000 here (callgrind,
/// `examples/derivative_instructions.rs`), a third of all the forward-dynamics derivatives.
fn spd_inverse(m: &DMatrix<f64>, factors: &mut [f64], inverse: &mut [f64]) -> Option<()> {
    let n = m.nrows();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (l, xt) = factors.split_at_mut(n * n);
    // L by rows: l[i * n + k] = L[i][k], so that the sums run along contiguous rows.
    l.fill(0.0);
    for j in 0..n {
        let d = m[(j, j)] - dot(&l[j * n..j * n + j], &l[j * n..j * n + j]);
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let pivot = d.sqrt();
        l[j * n + j] = pivot;
        for i in j + 1..n {
            l[i * n + j] = (m[(i, j)] - dot(&l[i * n..i * n + j], &l[j * n..j * n + j])) / pivot;
        }
    }
    // X = L^-1 (L X = E), stored transposed: xt[j * n + k] = X[k][j], zero for k < j.
    xt.fill(0.0);
    for j in 0..n {
        xt[j * n + j] = 1.0 / l[j * n + j];
        for i in j + 1..n {
            xt[j * n + i] =
                -dot(&l[i * n + j..i * n + i], &xt[j * n + j..j * n + i]) / l[i * n + i];
        }
    }
    // M^-1 = Xᵀ X (column-major, symmetric): entry (i, j) is the sum over k >= max(i, j) of
    // X[k][i] X[k][j].
    for j in 0..n {
        for i in j..n {
            let v = dot(&xt[i * n + i..i * n + n], &xt[j * n + i..j * n + n]);
            inverse[j * n + i] = v;
            inverse[i * n + j] = v;
        }
    }
    Some(())
}

/// The step of the central differences for a value `x`: 1e-6 of it, at least 1e-6.
fn step(x: f64) -> f64 {
    1e-6 * (1.0 + x.abs())
}

/// `state` moved up and down by the step along component `k` (a coordinate for k < n, else
/// rate k - n), with the step.
fn shifted(state: &TreeState, k: usize) -> (TreeState, TreeState, f64) {
    let n = state.coordinates.len();
    let (mut up, mut down) = (state.clone(), state.clone());
    let (x, up_x, down_x) = if k < n {
        (state.coordinates[k], &mut up.coordinates[k], &mut down.coordinates[k])
    } else {
        (state.rates[k - n], &mut up.rates[k - n], &mut down.rates[k - n])
    };
    let h = step(x);
    *up_x += h;
    *down_x -= h;
    (up, down, h)
}

/// Central differences of `equations` at `state` and `forces`: the partials of an engine that
/// has no derivative program (the hand-written ones), accurate to about 1e-8 relative. Steps
/// are 1e-6 of each component, at least 1e-6 (m, rad, m/s, rad/s, N).
pub fn central_difference_partials(
    equations: impl Fn(&TreeState, &[Vector3<f64>], &mut TreeEquations),
    state: &TreeState,
    forces: &[Vector3<f64>],
    out: &mut EquationPartials,
) {
    let n = state.coordinates.len();
    out.check_size(n, forces.len());
    equations(state, forces, &mut out.equations);
    let (mut plus, mut minus) = (TreeEquations::zeros(n), TreeEquations::zeros(n));
    let difference = |plus: &TreeEquations, minus: &TreeEquations, h: f64| {
        (
            (&plus.mass_matrix - &minus.mass_matrix) / (2.0 * h),
            (&plus.gyroscopic - &minus.gyroscopic) / (2.0 * h),
            (&plus.generalized_forces - &minus.generalized_forces) / (2.0 * h),
        )
    };
    for k in 0..2 * n {
        let (up, down, h) = shifted(state, k);
        equations(&up, forces, &mut plus);
        equations(&down, forces, &mut minus);
        let (dm, dk, dg) = difference(&plus, &minus, h);
        if k < n {
            out.mass_matrix_by_coordinates[k].copy_from(&dm);
            out.mass_matrix_depends_on[k] = true;
            out.gyroscopic_by_coordinates.set_column(k, &dk);
            out.generalized_forces_by_coordinates.set_column(k, &dg);
        } else {
            out.gyroscopic_by_rates.set_column(k - n, &dk);
            out.generalized_forces_by_rates.set_column(k - n, &dg);
        }
    }
    let mut shifted = forces.to_vec();
    for p in 0..forces.len() {
        for a in 0..3 {
            let h = step(forces[p][a]);
            shifted[p][a] = forces[p][a] + h;
            equations(state, &shifted, &mut plus);
            shifted[p][a] = forces[p][a] - h;
            equations(state, &shifted, &mut minus);
            shifted[p][a] = forces[p][a];
            let (_, _, dg) = difference(&plus, &minus, h);
            out.generalized_forces_by_forces.set_column(3 * p + a, &dg);
        }
    }
}

/// The derivatives of one point's inertial position and velocity (paper III.E, Fig. 8) by the
/// coordinates and rates at a state (`point_jacobians` of the engine traits).
#[derive(Debug, Clone, PartialEq)]
pub struct PointJacobian {
    /// d position / dY, 3 x n \[m per m or rad\].
    pub position_by_coordinates: DMatrix<f64>,
    /// d velocity / dY, 3 x n \[1/s\].
    pub velocity_by_coordinates: DMatrix<f64>,
    /// d velocity / dYd, 3 x n (equal to d position / dY).
    pub velocity_by_rates: DMatrix<f64>,
}

impl PointJacobian {
    /// Every entry zero, for `coordinate_count` coordinates.
    pub fn zeros(coordinate_count: usize) -> PointJacobian {
        let zero = DMatrix::zeros(3, coordinate_count);
        PointJacobian {
            position_by_coordinates: zero.clone(),
            velocity_by_coordinates: zero.clone(),
            velocity_by_rates: zero,
        }
    }

    /// Sets every entry to zero: what an engine does before it writes the entries that are
    /// not identically zero.
    pub fn zero(&mut self) {
        for m in [
            &mut self.position_by_coordinates,
            &mut self.velocity_by_coordinates,
            &mut self.velocity_by_rates,
        ] {
            m.as_mut_slice().fill(0.0);
        }
    }

    /// Panics unless every Jacobian of `out` is sized for `coordinate_count` coordinates.
    pub fn check_sizes(out: &[PointJacobian], coordinate_count: usize) {
        let n = coordinate_count;
        assert!(
            out.iter().all(|j| j.position_by_coordinates.shape() == (3, n)
                && j.velocity_by_coordinates.shape() == (3, n)
                && j.velocity_by_rates.shape() == (3, n)),
            "point Jacobians sized for {n} coordinates expected"
        );
    }
}

/// Central differences of `kinematics` (every point's position and velocity at a state): the
/// point Jacobians of an engine without a derivative program, accurate to about 1e-8
/// relative, with the steps of [`central_difference_partials`].
pub fn central_difference_point_jacobians(
    kinematics: impl Fn(&TreeState, &mut [PointKinematics]),
    state: &TreeState,
    out: &mut [PointJacobian],
) {
    let n = state.coordinates.len();
    PointJacobian::check_sizes(out, n);
    let (mut plus, mut minus) =
        (vec![PointKinematics::default(); out.len()], vec![PointKinematics::default(); out.len()]);
    for k in 0..2 * n {
        let (up, down, h) = shifted(state, k);
        kinematics(&up, &mut plus);
        kinematics(&down, &mut minus);
        for (j, (a, b)) in out.iter_mut().zip(plus.iter().zip(&minus)) {
            let dp = (a.position - b.position) / (2.0 * h);
            let dv = (a.velocity - b.velocity) / (2.0 * h);
            if k < n {
                j.position_by_coordinates.set_column(k, &dp);
                j.velocity_by_coordinates.set_column(k, &dv);
            } else {
                j.velocity_by_rates.set_column(k - n, &dv);
            }
        }
    }
}
