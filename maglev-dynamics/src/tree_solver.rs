//! The solve of a tree's eq. 2 that the simulation runs between evaluations of any
//! [`MultibodyDynamics`](crate::MultibodyDynamics) engine. It lives beside the recursive
//! engine, as the sparse factorisation of a joint-space inertia matrix belongs with the
//! algorithm that builds it.

use crate::{DVector, DynamicsError, Geometry, TreeEquations};

/// Solves a tree's eq. 2, M Ydd = g - k, by the L^T D L factorisation of a branched tree
/// (Featherstone, "Efficient factorization of the joint-space inertia matrix for branched
/// kinematic trees", 2005) into buffers kept between evaluations.
///
/// M\[i\]\[k\] is zero unless one of the coordinates i, k is an ancestor of the other: the
/// vehicle's six coordinates form a chain (each the parent of the next, all of them ancestors
/// of every joint coordinate), a joint's coordinate hangs on its nearest ancestor body's joint
/// coordinate, or on the vehicle's last. Eliminating the coordinates from the leaves up
/// (M = L^T D L, L unit lower triangular with M's sparsity) creates no entry that is not
/// already there: the four magnet modules of the sprung conveyor never meet, and its 10 x 10 M
/// costs a dense 6 x 6 and four rank-one updates of it. The vehicle's block is kept in
/// fixed-size arrays: loops of a length known at compile time are unrolled, where the many
/// loops of one to six entries of a general sparse factorisation cost more in their set-up
/// than in their arithmetic (callgrind: 1 112 M instructions for the sprung ride against
/// 1 019 M for a dense Cholesky, and this layout's figure in BENCHMARKS.md).
pub struct TreeSolver {
    /// For each joint coordinate k (6 and up), its ancestors among the joint coordinates,
    /// nearest first: `chains[starts[k - 6]..starts[k - 5]]`. The ancestors of an ancestor of k
    /// are the rest of k's chain after it, and the vehicle's six.
    chains: Vec<usize>,
    starts: Vec<usize>,
    /// M's rows of the vehicle's six coordinates, columns 0 to 5 (only j <= k of row k is
    /// stored); then L below the diagonal and D on it.
    vehicle: [[f64; VEHICLE_COORDINATES]; VEHICLE_COORDINATES],
    /// M's rows of the joint coordinates (row k - 6 for coordinate k, all n columns,
    /// row-major; only the ancestors' columns are read or written); then L and D.
    joints: Vec<f64>,
    /// 1 / D\[k\]: the divisions are done once per coordinate, off the chain of the solves.
    inverse_pivots: Vec<f64>,
    /// g - k, then Ydd \[m/s^2, rad/s^2\].
    solution: DVector<f64>,
}

/// x, y, z, alpha, beta, gamma: the coordinates every tree's Y starts with.
const VEHICLE_COORDINATES: usize = 6;

impl TreeSolver {
    /// A solver for coordinates whose parents are `parents`: `None` and then 0 to 4 for the
    /// vehicle's six, an earlier coordinate for each joint coordinate.
    pub fn new(parents: &[Option<usize>]) -> TreeSolver {
        let n = parents.len();
        assert!(
            n >= VEHICLE_COORDINATES
                && (0..VEHICLE_COORDINATES).all(|k| parents[k] == k.checked_sub(1)),
            "the vehicle's six coordinates come first, in a chain"
        );
        let (mut chains, mut starts) = (Vec::new(), vec![0]);
        for k in VEHICLE_COORDINATES..n {
            let mut ancestor = parents[k];
            while let Some(i) = ancestor.filter(|&i| i >= VEHICLE_COORDINATES) {
                assert!(i < k, "a coordinate's parent comes before it");
                chains.push(i);
                ancestor = parents[i];
            }
            starts.push(chains.len());
        }
        TreeSolver {
            chains,
            starts,
            vehicle: [[0.0; VEHICLE_COORDINATES]; VEHICLE_COORDINATES],
            joints: vec![0.0; (n - VEHICLE_COORDINATES) * n],
            inverse_pivots: vec![0.0; n],
            solution: DVector::zeros(n),
        }
    }

    /// The parents of a geometry's coordinates: x, y, z, alpha, beta, gamma in a chain, then
    /// each joint coordinate on the coordinate of its nearest ancestor body that has one (the
    /// vehicle's gamma if none does).
    pub fn of_geometry(geometry: &Geometry) -> TreeSolver {
        let mut parents: Vec<Option<usize>> = (0..6usize).map(|k| k.checked_sub(1)).collect();
        // The coordinate carried by each body's chain to the vehicle (index 0: the vehicle).
        let mut body_coordinate = vec![5];
        for body in geometry.bodies() {
            let above = body_coordinate[body.parent];
            if body.joint.kind.has_coordinate() {
                parents.push(Some(above));
                body_coordinate.push(parents.len() - 1);
            } else {
                body_coordinate.push(above);
            }
        }
        TreeSolver::new(&parents)
    }

    /// Whether coordinate `i` is an ancestor of coordinate `k` (`i < k`): the entries of M the
    /// solver reads above the diagonal, the only ones a tree's M may have.
    pub fn is_ancestor(&self, i: usize, k: usize) -> bool {
        const V: usize = VEHICLE_COORDINATES;
        i < k
            && (i < V
                || k >= V && self.chains[self.starts[k - V]..self.starts[k - V + 1]].contains(&i))
    }

    /// Ydd of `equations`, or why there is none.
    pub fn accelerations(
        &mut self,
        equations: &TreeEquations,
    ) -> Result<&DVector<f64>, DynamicsError> {
        let n = self.inverse_pivots.len();
        let m = equations.mass_matrix.as_slice();
        let (g, k) = (equations.generalized_forces.as_slice(), equations.gyroscopic.as_slice());
        assert_eq!(m.len(), n * n, "M of the solver's size");
        // A value that is not a number in M or g - k makes a pivot or the solution one: the
        // inputs are looked at only then (`failure`), off the common path.
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let failure = |singular: bool| {
            if !finite(m) {
                DynamicsError::NonFinite("mass matrix")
            } else if !g.iter().zip(k).all(|(g, k)| (g - k).is_finite()) {
                // g or k not a number, or g - k beyond the range of doubles.
                DynamicsError::NonFinite("generalised force")
            } else if singular {
                DynamicsError::SingularMassMatrix
            } else {
                DynamicsError::NonFinite("accelerations")
            }
        };
        let x = self.solution.as_mut_slice();
        for ((x, g), k) in x.iter_mut().zip(g).zip(k) {
            *x = g - k;
        }
        const V: usize = VEHICLE_COORDINATES;
        let (vehicle, joints, inverse) =
            (&mut self.vehicle, &mut self.joints, &mut self.inverse_pivots);
        let chain = |k: usize| &self.chains[self.starts[k - V]..self.starts[k - V + 1]];
        // nalgebra stores M column-major: its column k holds M[i][k] for i <= k (the upper
        // triangle, which the engines fill), row k of the symmetric M's lower triangle.
        for (k, row) in vehicle.iter_mut().enumerate() {
            row[..=k].copy_from_slice(&m[k * n..k * n + k + 1]);
        }
        for k in V..n {
            let (row, column) = (&mut joints[(k - V) * n..(k - V + 1) * n], &m[k * n..k * n + n]);
            row[k] = column[k];
            row[..V].copy_from_slice(&column[..V]);
            for &i in chain(k) {
                row[i] = column[i];
            }
        }
        // Joint coordinates from the leaves up: every ancestor i (and its own ancestors) loses
        // row k's share, M[i][j] -= M[k][i] M[k][j] / D[k]; then L[k][i] = M[k][i] / D[k].
        for k in (V..n).rev() {
            let (above, below) = joints.split_at_mut((k - V) * n);
            let row_k = &mut below[..n];
            let pivot = row_k[k];
            if !(pivot > 0.0) {
                return Err(failure(true));
            }
            let inverse_pivot = 1.0 / pivot;
            inverse[k] = inverse_pivot;
            let ancestors = chain(k);
            for (p, &i) in ancestors.iter().enumerate() {
                let row_i = &mut above[(i - V) * n..(i - V + 1) * n];
                let share = row_k[i] * inverse_pivot;
                row_i[i] -= share * row_k[i];
                for &j in &ancestors[p + 1..] {
                    row_i[j] -= share * row_k[j];
                }
                for j in 0..V {
                    row_i[j] -= share * row_k[j];
                }
                row_k[i] = share;
            }
            let row_k: &mut [f64; V] = (&mut row_k[..V]).try_into().expect("six columns");
            for i in (0..V).rev() {
                let share = row_k[i] * inverse_pivot;
                for j in 0..=i {
                    vehicle[i][j] -= share * row_k[j];
                }
                row_k[i] = share;
            }
        }
        // The vehicle's block, dense.
        for k in (0..V).rev() {
            let pivot = vehicle[k][k];
            if !(pivot > 0.0) {
                return Err(failure(true));
            }
            let inverse_pivot = 1.0 / pivot;
            inverse[k] = inverse_pivot;
            for i in (0..k).rev() {
                let share = vehicle[k][i] * inverse_pivot;
                for j in 0..=i {
                    vehicle[i][j] -= share * vehicle[k][j];
                }
                vehicle[k][i] = share;
            }
        }
        // M = L^T D L: L^T z = b from the leaves up, D w = z, L x = w from the root down.
        for k in (V..n).rev() {
            let (row_k, xk) = (&joints[(k - V) * n..(k - V + 1) * n], x[k]);
            for &i in chain(k) {
                x[i] -= row_k[i] * xk;
            }
            for j in 0..V {
                x[j] -= row_k[j] * xk;
            }
        }
        for k in (0..V).rev() {
            let xk = x[k];
            for i in 0..k {
                x[i] -= vehicle[k][i] * xk;
            }
        }
        for k in 0..V {
            let dot: f64 = (0..k).map(|i| vehicle[k][i] * x[i]).sum();
            x[k] = x[k] * inverse[k] - dot;
        }
        for k in V..n {
            let row_k = &joints[(k - V) * n..(k - V + 1) * n];
            let dot = chain(k).iter().map(|&i| row_k[i] * x[i]).sum::<f64>()
                + (0..V).map(|j| row_k[j] * x[j]).sum::<f64>();
            x[k] = x[k] * inverse[k] - dot;
        }
        // The sum of the solution is finite only if every entry is (short of an overflow of
        // the sum, which the entry-wise look settles).
        if !x.iter().sum::<f64>().is_finite() && !finite(x) {
            return Err(failure(false));
        }
        Ok(&self.solution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DMatrix, InertialParameters, MultibodyDynamics, TreeDynamics, TreeState, Vector3};

    /// A symmetric positive definite M = A A^T + n E of size n from a fixed pseudo-random A,
    /// and g, k, as a tree's equations.
    fn equations(n: usize) -> TreeEquations {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = DMatrix::from_fn(n, n, |_, _| next());
        let mass_matrix = &a * a.transpose() + DMatrix::identity(n, n) * n as f64;
        TreeEquations {
            mass_matrix,
            gyroscopic: DVector::from_fn(n, |_, _| next()),
            generalized_forces: DVector::from_fn(n, |_, _| next()),
        }
    }

    /// Parents that make every coordinate an ancestor of the later ones: a dense M.
    fn dense(n: usize) -> Vec<Option<usize>> {
        (0..n).map(|k| k.checked_sub(1)).collect()
    }

    #[test]
    fn the_tree_solver_agrees_with_nalgebras_cholesky() {
        for n in [6, 7, 10, 17] {
            let e = equations(n);
            let mut solver = TreeSolver::new(&dense(n));
            let ours = solver.accelerations(&e).unwrap().clone();
            let reference = e.accelerations().unwrap();
            let residual = &e.mass_matrix * &ours - (&e.generalized_forces - &e.gyroscopic);
            assert!(residual.amax() < 1e-12, "n = {n}: residual {}", residual.amax());
            assert!((&ours - &reference).amax() < 1e-12 * reference.amax(), "n = {n}");
            // Reused: the same answer again.
            assert_eq!(solver.accelerations(&e).unwrap(), &ours);
        }
    }

    /// On branched trees (the sprung conveyor; a random tree with fixed joints and bodies on
    /// bodies) the solver reads only the entries of ancestors, and solves M from the recursive
    /// engine as nalgebra's dense Cholesky does.
    #[test]
    fn the_tree_solver_solves_branched_trees_as_a_dense_factorisation() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry");
        let sprung = Geometry::read(&dir.join("sprung-conveyor.json")).unwrap();
        let inertia = |i: f64| serde_json::json!([[i, 0.0, 0.0], [0.0, i, 0.0], [0.0, 0.0, i]]);
        let body = |name: &str, parent: &str, joint: serde_json::Value| {
            serde_json::json!({ "name": name, "parent": parent, "joint": joint, "mass": 2.0,
                "center_of_mass": [0.1, 0.0, -0.1], "inertia": inertia(0.1) })
        };
        let branched = serde_json::json!({
            "name": "branched",
            "vehicle": { "mass": 40.0, "inertia": inertia(3.0) },
            "bodies": [
                body("a", "vehicle",
                    serde_json::json!({ "type": "revolute", "axis": [0, 1, 0], "position": [0.5, 0, 0] })),
                body("b", "a", serde_json::json!({ "type": "fixed", "position": [0.2, 0, 0] })),
                body("c", "b",
                    serde_json::json!({ "type": "prismatic", "axis": [0, 0, 1], "position": [0, 0.1, 0] })),
                body("d", "vehicle",
                    serde_json::json!({ "type": "revolute", "axis": [1, 0, 0], "position": [-0.5, 0, 0] })),
                body("e", "c",
                    serde_json::json!({ "type": "revolute", "axis": [0, 0, 1], "position": [0, 0, 0.1] })),
            ],
            "points": []
        });
        let branched =
            Geometry::parse(std::path::Path::new("branched.json"), &branched.to_string()).unwrap();
        for geometry in [sprung, branched] {
            let n = geometry.coordinate_count();
            let engine = TreeDynamics::new(&geometry);
            let params = InertialParameters::of_geometry(&geometry);
            let mut state = TreeState::zeros(n);
            for i in 0..n {
                state.coordinates[i] = 0.1 * (i as f64 + 1.0).sin();
                state.rates[i] = 0.3 * (i as f64 + 2.0).cos();
            }
            let forces = vec![Vector3::new(1.0, -2.0, 30.0); geometry.points().len()];
            let mut e = TreeEquations::zeros(n);
            engine.equations(&params, &state, &forces, 9.81, &mut e);
            let mut solver = TreeSolver::of_geometry(&geometry);
            let ours = solver.accelerations(&e).unwrap().clone();
            let reference = e.accelerations().unwrap();
            assert!(
                (&ours - &reference).amax() < 1e-11 * reference.amax(),
                "{}: {ours} against {reference}",
                geometry.name()
            );
            // M is zero between coordinates of which neither is an ancestor of the other, and
            // the solver reads neither those entries nor the lower triangle: NaN there changes
            // no bit of the solution.
            let mut poisoned = e.clone();
            let mut unread = 0;
            for i in 0..n {
                for k in 0..n {
                    if i > k || (i < k && !solver.is_ancestor(i, k)) {
                        if i < k {
                            assert_eq!(
                                e.mass_matrix[(i, k)],
                                0.0,
                                "{}: M[{i}][{k}]",
                                geometry.name()
                            );
                            unread += 1;
                        }
                        poisoned.mass_matrix[(i, k)] = f64::NAN;
                    }
                }
            }
            assert!(unread > 0 || geometry.name() != "branched", "the tree is branched");
            let again = solver.accelerations(&poisoned).unwrap();
            assert!(again.iter().zip(ours.iter()).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn the_tree_solver_names_what_is_wrong() {
        let mut solver = TreeSolver::new(&dense(6));
        let mut e = equations(6);
        // M is symmetric by the engines' contract: the solver reads its upper triangle.
        e.mass_matrix[(1, 4)] = f64::NAN;
        assert!(matches!(solver.accelerations(&e), Err(DynamicsError::NonFinite("mass matrix"))));
        let mut e = equations(6);
        e.generalized_forces[3] = f64::INFINITY;
        let found = solver.accelerations(&e);
        assert!(matches!(found, Err(DynamicsError::NonFinite("generalised force"))), "{found:?}");
        let mut e = equations(6);
        e.mass_matrix[(2, 2)] = -1.0;
        assert!(matches!(solver.accelerations(&e), Err(DynamicsError::SingularMassMatrix)));
        // And it recovers on good equations.
        assert!(solver.accelerations(&equations(6)).is_ok());
    }
}
