//! Derivatives of the equations of motion: the partials of M, k and g of eq. 2 with respect to
//! the state and the point forces ([`EquationPartials`]), and from them the derivatives of the
//! forward dynamics Ydd = M^-1 (g - k) ([`ForwardDynamicsDerivatives`]).
//!
//! The generated code and the tape engines compute the partials exactly, from the CAS's
//! derivative programs (`maglev_cas::with_partials`, values and derivatives sharing their
//! subexpressions); the hand-written engines, which have no program, difference their
//! equations centrally ([`central_difference_partials`]) and say so
//! ([`MultibodyDynamics::exact_partials`](crate::MultibodyDynamics::exact_partials)).

use crate::{DMatrix, DVector, DynamicsError, TreeEquations, TreeState, Vector3};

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
    /// ∂k/∂Y, n x n: column k is ∂k/∂Y_k.
    pub gyroscopic_by_coordinates: DMatrix<f64>,
    /// ∂k/∂Yd, n x n: column k is ∂k/∂Yd_k.
    pub gyroscopic_by_rates: DMatrix<f64>,
    /// ∂g/∂Y, n x n (gravity, the point forces turning with the bodies, the joints' springs).
    pub generalized_forces_by_coordinates: DMatrix<f64>,
    /// ∂g/∂Yd, n x n (the joints' dampers).
    pub generalized_forces_by_rates: DMatrix<f64>,
    /// ∂g/∂F, n x 3P: column 3 p + a is the derivative by component a of the force on point
    /// p in its body's axes (the transposed Jacobian of the point) \[m or m/rad per ... 1\].
    pub generalized_forces_by_forces: DMatrix<f64>,
}

impl EquationPartials {
    /// Every entry zero, for `coordinate_count` coordinates and `point_count` points.
    pub fn zeros(coordinate_count: usize, point_count: usize) -> EquationPartials {
        let n = coordinate_count;
        EquationPartials {
            equations: TreeEquations::zeros(n),
            mass_matrix_by_coordinates: vec![DMatrix::zeros(n, n); n],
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

    /// Sets every partial (not the values) to zero: what an engine does before it writes the
    /// partials that are not identically zero.
    pub fn zero_partials(&mut self) {
        for m in &mut self.mass_matrix_by_coordinates {
            m.fill(0.0);
        }
        self.gyroscopic_by_coordinates.fill(0.0);
        self.gyroscopic_by_rates.fill(0.0);
        self.generalized_forces_by_coordinates.fill(0.0);
        self.generalized_forces_by_rates.fill(0.0);
        self.generalized_forces_by_forces.fill(0.0);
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
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardDynamicsDerivatives {
    /// Ydd \[m/s^2, rad/s^2\].
    pub accelerations: DVector<f64>,
    /// ∂Ydd/∂Y, n x n \[1/s^2\].
    pub by_coordinates: DMatrix<f64>,
    /// ∂Ydd/∂Yd, n x n \[1/s\].
    pub by_rates: DMatrix<f64>,
    /// ∂Ydd/∂Q = M^-1, n x n, for generalised forces Q added to g \[1/kg, 1/(kg m^2)\].
    pub by_generalized_forces: DMatrix<f64>,
}

impl ForwardDynamicsDerivatives {
    /// ∂Ydd/∂F = M^-1 ∂g/∂F, n x 3P, of the partials these derivatives were computed from:
    /// column 3 p + a for component a of the force on point p, in its body's axes \[per N s^2\].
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
    let n = partials.coordinate_count();
    let eq = &partials.equations;
    let cholesky =
        nalgebra::Cholesky::new(eq.mass_matrix.clone()).ok_or(DynamicsError::SingularMassMatrix)?;
    let accelerations = cholesky.solve(&(&eq.generalized_forces - &eq.gyroscopic));
    if accelerations.iter().any(|a| !a.is_finite()) {
        return Err(DynamicsError::SingularMassMatrix);
    }
    // Columns of ∂(g - k - M Ydd)/∂Y, then ∂(g - k)/∂Yd.
    let mut residual = DMatrix::zeros(n, 2 * n);
    for k in 0..n {
        let mut column = residual.column_mut(k);
        column.copy_from(&partials.generalized_forces_by_coordinates.column(k));
        column -= &partials.gyroscopic_by_coordinates.column(k);
        column.gemv(-1.0, &partials.mass_matrix_by_coordinates[k], &accelerations, 1.0);
    }
    let mut by_rates = residual.columns_mut(n, n);
    by_rates.copy_from(&partials.generalized_forces_by_rates);
    by_rates -= &partials.gyroscopic_by_rates;
    let inverse = cholesky.inverse();
    let derivatives = &inverse * residual;
    Ok(ForwardDynamicsDerivatives {
        accelerations,
        by_coordinates: derivatives.columns(0, n).into_owned(),
        by_rates: derivatives.columns(n, n).into_owned(),
        by_generalized_forces: inverse,
    })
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
    let step = |x: f64| 1e-6 * (1.0 + x.abs());
    let (mut plus, mut minus) = (TreeEquations::zeros(n), TreeEquations::zeros(n));
    let difference = |plus: &TreeEquations, minus: &TreeEquations, h: f64| {
        (
            (&plus.mass_matrix - &minus.mass_matrix) / (2.0 * h),
            (&plus.gyroscopic - &minus.gyroscopic) / (2.0 * h),
            (&plus.generalized_forces - &minus.generalized_forces) / (2.0 * h),
        )
    };
    for k in 0..2 * n {
        let (mut up, mut down) = (state.clone(), state.clone());
        let (x, up_x, down_x) = if k < n {
            (state.coordinates[k], &mut up.coordinates[k], &mut down.coordinates[k])
        } else {
            (state.rates[k - n], &mut up.rates[k - n], &mut down.rates[k - n])
        };
        let h = step(x);
        *up_x += h;
        *down_x -= h;
        equations(&up, forces, &mut plus);
        equations(&down, forces, &mut minus);
        let (dm, dk, dg) = difference(&plus, &minus, h);
        if k < n {
            out.mass_matrix_by_coordinates[k].copy_from(&dm);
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
