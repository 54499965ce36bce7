//! Hand-written recursive dynamics of a tree of rigid bodies: the vehicle (a floating base in
//! the project's Cardan coordinates) with bodies hung on it by revolute, prismatic and fixed
//! joints (docs/formats.md, "Bodies"). The reference the derived engines for trees will be
//! checked against; clear rather than fast.
//!
//! Spatial vectors after Featherstone, *Rigid Body Dynamics Algorithms* (2008), angular part
//! first: a motion vector is v = \[omega; v_O\], a force vector f = \[n_O; f\], both in the
//! coordinates of one body's frame, about its origin. Each body's frame is fixed to it; the
//! vehicle's is the body frame B with origin O, a child's has its origin at the joint.
//!
//! - The transform from a parent's frame to a child's, X = \[\[E, 0\], \[-E \[r\]x, E\]\], has the
//!   child's origin at r (parent components) and E = child-from-parent rotation. Motion
//!   vectors map with X, force vectors back from child to parent with X^T.
//! - The vehicle's "joint" is its six coordinates: v_0 = S_0 Yd_0 with
//!   S_0 = \[\[0, H\], \[R^T, 0\]\] (omega_B = H (alpha', beta', gamma'), v_O = R^T (x', y', z')),
//!   and d/dt(S_0) Yd_0 = \[Hd (alpha', beta', gamma'); -omega_B x (R^T (x', y', z'))\].
//!   Projecting with S_0^T is Kane's method with these partial velocities, so M, k and g are in
//!   Y coordinates exactly as the single-body engines give them.
//! - A revolute joint about the unit axis a has S = \[a; 0\], a prismatic one S = \[0; a\] (a is
//!   the same in parent and child components, the joint moves along it).
//!
//! M comes from the composite-rigid-body algorithm, k from recursive Newton-Euler with
//! Ydd = 0 and no gravity, g from a backward pass of the applied forces (gravity at every
//! body's mass centre, the point forces in their body's axes) plus the joints' springs and
//! dampers, -k (q - rest) - c q'.

use nalgebra::{Cholesky, DMatrix, DVector, Matrix3, Matrix6, Rotation3, Unit, Vector3, Vector6};

use crate::copy_selected;
use crate::reference::Attitude;
use crate::{central_difference_partials, central_difference_point_jacobians};
use crate::{DynamicsError, Geometry, InertialParameters, Point, PointKinematics, State};
use crate::{EquationPartials, PointJacobian};

/// Coordinates and rates of a tree: Y = \[x, y, z, alpha, beta, gamma, q_1, ..., q_n\] and Yd
/// (docs/formats.md), the joint coordinates in body order (fixed joints have none).
#[derive(Debug, Clone, PartialEq)]
pub struct TreeState {
    /// Y: O's inertial position \[m\], the Cardan angles \[rad\], the joint coordinates \[rad or m\].
    pub coordinates: DVector<f64>,
    /// Yd, the time derivative of Y \[m/s, rad/s\].
    pub rates: DVector<f64>,
}

impl TreeState {
    /// All coordinates and rates zero, for a tree of `coordinate_count` coordinates.
    pub fn zeros(coordinate_count: usize) -> TreeState {
        TreeState {
            coordinates: DVector::zeros(coordinate_count),
            rates: DVector::zeros(coordinate_count),
        }
    }

    /// The vehicle's six coordinates and rates.
    pub fn vehicle(&self) -> State {
        State {
            coordinates: Vector6::from_fn(|i, _| self.coordinates[i]),
            rates: Vector6::from_fn(|i, _| self.rates[i]),
        }
    }
}

/// Panics unless `state` has `n` coordinates and rates (the engines' contract for geometry
/// `name`).
pub(crate) fn check_tree_state(name: &str, n: usize, state: &TreeState) {
    assert!(
        state.coordinates.len() == n && state.rates.len() == n,
        "geometry `{name}` has {n} coordinates; the state has {} coordinates and {} rates",
        state.coordinates.len(),
        state.rates.len()
    );
}

/// The three terms of eq. 2 for a tree, M(Y) Ydd + k(Y, Yd) = g(Y, Yd), of size 6 + n.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeEquations {
    /// M(Y), symmetric positive definite \[kg, kg m, kg m^2\].
    pub mass_matrix: DMatrix<f64>,
    /// k(Y, Yd): the generalised inertial forces at Ydd = 0 (centrifugal, Coriolis,
    /// gyroscopic) \[N, N m\].
    pub gyroscopic: DVector<f64>,
    /// g(Y, Yd): gravity on every body, the point forces, the joints' springs and dampers
    /// \[N, N m\].
    pub generalized_forces: DVector<f64>,
}

impl TreeEquations {
    /// All entries zero, for `coordinate_count` coordinates.
    pub fn zeros(coordinate_count: usize) -> TreeEquations {
        TreeEquations {
            mass_matrix: DMatrix::zeros(coordinate_count, coordinate_count),
            gyroscopic: DVector::zeros(coordinate_count),
            generalized_forces: DVector::zeros(coordinate_count),
        }
    }

    /// Solves M Ydd = g - k for Ydd by Cholesky factorisation \[m/s^2, rad/s^2\].
    pub fn accelerations(&self) -> Result<DVector<f64>, DynamicsError> {
        let rhs = &self.generalized_forces - &self.gyroscopic;
        if !self.mass_matrix.iter().all(|x| x.is_finite()) {
            return Err(DynamicsError::NonFinite("mass matrix"));
        }
        if !rhs.iter().all(|x| x.is_finite()) {
            return Err(DynamicsError::NonFinite("generalised force"));
        }
        let cholesky =
            Cholesky::new(self.mass_matrix.clone()).ok_or(DynamicsError::SingularMassMatrix)?;
        Ok(cholesky.solve(&rhs))
    }
}

/// The dynamics of a tree of bodies (6 + n coordinates): what every tree engine provides (the
/// code generated for a geometry with bodies, the tape engine [`TreeTape`](crate::TreeTape)
/// and the hand-written recursive [`TreeDynamics`]). The counterpart of
/// [`VehicleDynamics`](crate::VehicleDynamics), with matrices of dynamic size; `Send` like it.
pub trait MultibodyDynamics: Send {
    /// Name of the geometry the engine was built for.
    fn name(&self) -> &str;

    /// The points; `forces` arguments are indexed in this order.
    fn points(&self) -> &[Point];

    /// The body of every point (0 = vehicle, `i` = the geometry's `bodies[i - 1]`).
    fn point_bodies(&self) -> &[usize];

    /// Number of coordinates, 6 + n.
    fn coordinate_count(&self) -> usize;

    /// Evaluates M, k and g of eq. 2 into `out`, every entry written (callers reuse one
    /// [`TreeEquations::zeros`] across calls).
    ///
    /// `parameters` are the vehicle's (with its load); `forces[i]` is the force on point `i`
    /// in the axes of the point's body \[N\]; gravity `(0, 0, -g0)` acts on every body.
    /// Panics if the state or `out` does not have [`coordinate_count`](Self::coordinate_count)
    /// coordinates or `forces.len() != self.points().len()`.
    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut TreeEquations,
    );

    /// Inertial position and velocity of every point (`out[i]` for point `i`), whatever body
    /// it is on. Panics if `out.len() != self.points().len()` or the state has the wrong size.
    fn point_kinematics(&self, state: &TreeState, out: &mut [PointKinematics]);

    /// The kinematics of the points `points` only (any order, repeats allowed): `out[j]` for
    /// point `points[j]`, equal bit for bit to what [`point_kinematics`](Self::point_kinematics)
    /// gives. Panics if `points.len() != out.len()` or an index is not below
    /// `self.points().len()`.
    ///
    /// The default implementation computes every point (into a temporary `Vec`) and copies the
    /// chosen ones. The generated engines compute what the chosen points share, then only what
    /// each needs; the recursive engine only the chosen points.
    fn selected_point_kinematics(
        &self,
        state: &TreeState,
        points: &[usize],
        out: &mut [PointKinematics],
    ) {
        let mut all = vec![PointKinematics::default(); self.points().len()];
        self.point_kinematics(state, &mut all);
        copy_selected(&all, points, out);
    }

    /// M, k and g with their partial derivatives by the coordinates, the rates and the point
    /// forces ([`EquationPartials`], sized by `EquationPartials::zeros(n, points)`), every
    /// entry written. Panics on a wrongly sized state, `out` or force list.
    ///
    /// The default implementation differences [`equations`](Self::equations) centrally
    /// ([`central_difference_partials`]); the generated and tape engines override it with the
    /// CAS's exact derivatives and say so in [`exact_partials`](Self::exact_partials).
    fn equation_partials(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut EquationPartials,
    ) {
        central_difference_partials(
            |s, f, o| self.equations(parameters, s, f, g0, o),
            state,
            forces,
            out,
        );
    }

    /// The derivatives of every point's position and velocity by the coordinates and rates
    /// (`out[i]` for point `i`, each `PointJacobian::zeros(n)`), every entry written. Panics
    /// if `out.len() != self.points().len()` or the state has the wrong size.
    ///
    /// The default differences [`point_kinematics`](Self::point_kinematics) centrally
    /// ([`central_difference_point_jacobians`]); the generated and tape engines override it
    /// with the CAS's exact derivatives.
    fn point_jacobians(&self, state: &TreeState, out: &mut [PointJacobian]) {
        assert_eq!(out.len(), self.points().len(), "one Jacobian per point of the geometry");
        central_difference_point_jacobians(|s, k| self.point_kinematics(s, k), state, out);
    }

    /// True if [`equation_partials`](Self::equation_partials) and
    /// [`point_jacobians`](Self::point_jacobians) are exact (derived by the CAS), false if they
    /// difference the equations and kinematics (the defaults).
    fn exact_partials(&self) -> bool {
        false
    }

    /// M, k and g (eq. 2) of many states at once, as flat row-major arrays (NumPy's (N, n)
    /// and (N, n, n) for n = [`coordinate_count`](Self::coordinate_count)): state `i`'s Y is
    /// `coordinates[n i..n i + n]`, its Yd `rates[n i..]`, the force on its point `p`
    /// `forces[3 (i P + p)..]` for `P` points \[N\] (`None`: no point forces, gravity only),
    /// and its results are `out`'s `i`-th
    /// ([`EquationBatch`](crate::EquationBatch), sized by `EquationBatch::zeros(n, N)`). Each
    /// state's results equal [`equations`](Self::equations) of that state bit for bit.
    ///
    /// The default evaluates one state at a time; the generated engines evaluate
    /// [`Batch::WIDTH`](crate::Lanes::WIDTH) states at once in SIMD lanes. Panics on wrongly
    /// sized arrays.
    fn equations_batch(
        &self,
        parameters: &InertialParameters,
        (coordinates, rates): (&[f64], &[f64]),
        forces: Option<&[f64]>,
        g0: f64,
        out: &mut crate::EquationBatch,
    ) {
        let (n, points) = (self.coordinate_count(), self.points().len());
        crate::batch::tree_one_by_one(n, points, coordinates, rates, forces, out, |s, f, one| {
            self.equations(parameters, s, f, g0, one)
        });
    }

    /// [`equations`](Self::equations) into new matrices.
    fn evaluate(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        forces: &[Vector3<f64>],
        g0: f64,
    ) -> TreeEquations {
        let mut out = TreeEquations::zeros(self.coordinate_count());
        self.equations(parameters, state, forces, g0, &mut out);
        out
    }
}

/// A body of the tree other than the vehicle, with what the recursion needs.
#[derive(Debug, Clone, PartialEq)]
struct TreeBody {
    /// 0 for the vehicle, `i` for `bodies[i - 1]`: always below this body's own index.
    parent: usize,
    /// The joint's motion: revolute, prismatic or none.
    motion: JointMotion,
    /// The joint's place in the parent frame at zero coordinate \[m\].
    position: Vector3<f64>,
    /// Index of the joint coordinate in Y (none for a fixed joint).
    coordinate: Option<usize>,
    /// Joint spring stiffness, damping and rest coordinate.
    stiffness: f64,
    damping: f64,
    rest: f64,
    /// Mass \[kg\] and mass centre in the body frame \[m\].
    mass: f64,
    center_of_mass: Vector3<f64>,
    /// Spatial inertia about the body's origin, body axes.
    inertia: Matrix6<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum JointMotion {
    Revolute(Unit<Vector3<f64>>),
    Prismatic(Unit<Vector3<f64>>),
    Fixed,
}

/// A spatial transform from a parent's frame to a child's: `rotation` E (child from parent
/// components) and `origin` r (the child's origin in parent components) \[m\].
#[derive(Debug, Clone, Copy)]
struct Transform {
    rotation: Matrix3<f64>,
    origin: Vector3<f64>,
}

impl Transform {
    /// X v for a motion vector v = \[omega; v_O\] of the parent frame.
    fn motion(&self, v: &Vector6<f64>) -> Vector6<f64> {
        let (w, lin) = split(v);
        join(&(self.rotation * w), &(self.rotation * (lin - self.origin.cross(&w))))
    }

    /// X^T f for a force vector f = \[n; f\] of the child frame: the same force about the
    /// parent's origin, in parent components.
    fn force_to_parent(&self, f: &Vector6<f64>) -> Vector6<f64> {
        let (n, lin) = split(f);
        let lin_parent = self.rotation.transpose() * lin;
        join(&(self.rotation.transpose() * n + self.origin.cross(&lin_parent)), &lin_parent)
    }

    /// X^T I X for a rigid body's spatial inertia I in the child frame: the same inertia
    /// about the parent's origin in parent axes. Computed from the body's mass m, first moment
    /// h and rotational inertia I_O (the blocks of I) by parallel axes with a first moment,
    /// with h' = E^T h: h_p = h' + m r, I_p = E^T I_O E + m (|r|^2 E - r r^T)
    /// + 2 (r . h') E - h' r^T - r h'^T; a fifth of the work of the two 6x6 products.
    fn inertia_to_parent(&self, inertia: &Matrix6<f64>) -> Matrix6<f64> {
        let mass = inertia[(3, 3)];
        let first_moment = Vector3::new(inertia[(2, 4)], inertia[(0, 5)], inertia[(1, 3)]);
        let rotational = inertia.fixed_view::<3, 3>(0, 0).into_owned();
        let et = self.rotation.transpose();
        let h = et * first_moment;
        let r = &self.origin;
        let rotated = et * rotational * self.rotation;
        let outer = h * r.transpose();
        let about_parent = rotated
            + Matrix3::identity() * (mass * r.norm_squared() + 2.0 * r.dot(&h))
            - r * r.transpose() * mass
            - outer
            - outer.transpose();
        spatial_inertia(mass, &(h + r * mass), &about_parent)
    }
}

fn split(v: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (v.fixed_rows::<3>(0).into_owned(), v.fixed_rows::<3>(3).into_owned())
}

fn join(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a[0], a[1], a[2], b[0], b[1], b[2])
}

/// The motion cross product v x m (Featherstone's crm(v) m).
fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let ((w, vo), (mw, mv)) = (split(v), split(m));
    join(&w.cross(&mw), &(w.cross(&mv) + vo.cross(&mw)))
}

/// The force cross product v x* f (Featherstone's crf(v) f).
fn cross_force(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let ((w, vo), (n, fl)) = (split(v), split(f));
    join(&(w.cross(&n) + vo.cross(&fl)), &w.cross(&fl))
}

/// Spatial inertia about a frame's origin from the mass m, the first moment h = m c and the
/// rotational inertia about the origin I_O: \[\[I_O, \[h\]x\], \[\[h\]x^T, m E\]\].
fn spatial_inertia(
    mass: f64,
    first_moment: &Vector3<f64>,
    inertia_origin: &Matrix3<f64>,
) -> Matrix6<f64> {
    let hx = first_moment.cross_matrix();
    let mut i = Matrix6::zeros();
    i.fixed_view_mut::<3, 3>(0, 0).copy_from(inertia_origin);
    i.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
    i.fixed_view_mut::<3, 3>(3, 0).copy_from(&hx.transpose());
    i.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * mass));
    i
}

/// The inertial position and velocity of the point at `p` (body axes) on body `body`.
fn point_on(poses: &Poses, body: usize, p: &Vector3<f64>) -> PointKinematics {
    let (w, v_origin) = split(&poses.velocities[body]);
    PointKinematics {
        position: poses.origins[body] + poses.rotations[body] * p,
        velocity: poses.rotations[body] * (v_origin + w.cross(p)),
    }
}

/// The pose and velocity of every body at one state, from the forward pass.
struct Poses {
    /// Parent-to-body transforms (entry 0, the vehicle's, unused).
    transforms: Vec<Transform>,
    /// Body-to-inertial rotations.
    rotations: Vec<Matrix3<f64>>,
    /// Inertial positions of the body origins \[m\].
    origins: Vec<Vector3<f64>>,
    /// Spatial velocities in body coordinates.
    velocities: Vec<Vector6<f64>>,
}

/// The dynamics of a geometry with bodies (or without: then the single rigid body, in the same
/// numbers as [`ReferenceDynamics`](crate::ReferenceDynamics) gives). Built once per
/// geometry; the vehicle's inertial parameters (with its load) arrive with every call, the
/// other bodies' come from the geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeDynamics {
    name: String,
    points: Vec<Point>,
    /// Body index of each point (0 = vehicle).
    point_bodies: Vec<usize>,
    /// Body-frame positions of the points \[m\].
    positions: Vec<Vector3<f64>>,
    /// `bodies[i - 1]` is body `i`; body 0, the vehicle, is not stored.
    bodies: Vec<TreeBody>,
    coordinate_count: usize,
}

impl TreeDynamics {
    /// The dynamics of `geometry`'s tree.
    pub fn new(geometry: &Geometry) -> TreeDynamics {
        let mut next_coordinate = 6;
        let bodies = geometry
            .bodies()
            .iter()
            .map(|b| {
                let axis = Unit::new_normalize(Vector3::from(b.joint.axis));
                let motion = match b.joint.kind {
                    maglev_geometry::JointKind::Revolute => JointMotion::Revolute(axis),
                    maglev_geometry::JointKind::Prismatic => JointMotion::Prismatic(axis),
                    maglev_geometry::JointKind::Fixed => JointMotion::Fixed,
                };
                let coordinate = (motion != JointMotion::Fixed).then(|| {
                    next_coordinate += 1;
                    next_coordinate - 1
                });
                let c = Vector3::from(b.center_of_mass);
                let inertia_centre = Matrix3::from_fn(|i, j| b.inertia[i][j]);
                // Parallel axes: I_O = I_c + m (|c|^2 E - c c^T).
                let inertia_origin = inertia_centre
                    + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * b.mass;
                TreeBody {
                    parent: b.parent,
                    motion,
                    position: Vector3::from(b.joint.position),
                    coordinate,
                    stiffness: b.joint.stiffness,
                    damping: b.joint.damping,
                    rest: b.joint.rest,
                    mass: b.mass,
                    center_of_mass: c,
                    inertia: spatial_inertia(b.mass, &(c * b.mass), &inertia_origin),
                }
            })
            .collect();
        TreeDynamics {
            name: geometry.name().to_string(),
            points: geometry.points().to_vec(),
            point_bodies: (0..geometry.points().len()).map(|i| geometry.point_body(i)).collect(),
            positions: geometry.points().iter().map(|p| Vector3::from(p.position)).collect(),
            bodies,
            coordinate_count: next_coordinate,
        }
    }

    fn check_state(&self, state: &TreeState) {
        check_tree_state(&self.name, self.coordinate_count, state);
    }

    /// The transform from body `body`'s parent to it at joint coordinate `q`.
    fn joint_transform(body: &TreeBody, q: f64) -> Transform {
        match body.motion {
            JointMotion::Revolute(axis) => Transform {
                // The child frame is the parent's turned by q about the axis, so child
                // components are the parent's turned back.
                rotation: Rotation3::from_axis_angle(&axis, q).into_inner().transpose(),
                origin: body.position,
            },
            JointMotion::Prismatic(axis) => Transform {
                rotation: Matrix3::identity(),
                origin: body.position + axis.into_inner() * q,
            },
            JointMotion::Fixed => {
                Transform { rotation: Matrix3::identity(), origin: body.position }
            }
        }
    }

    /// The joint's motion subspace S (a single column; zero for a fixed joint).
    fn motion_subspace(body: &TreeBody) -> Vector6<f64> {
        match body.motion {
            JointMotion::Revolute(a) => join(&a, &Vector3::zeros()),
            JointMotion::Prismatic(a) => join(&Vector3::zeros(), &a),
            JointMotion::Fixed => Vector6::zeros(),
        }
    }

    /// q and q' of a body's joint (0 for a fixed joint).
    fn joint_state(body: &TreeBody, state: &TreeState) -> (f64, f64) {
        body.coordinate.map_or((0.0, 0.0), |c| (state.coordinates[c], state.rates[c]))
    }

    /// The vehicle's motion subspace S_0 (6x6, Yd_0 to v_0) and its bias d/dt(S_0) Yd_0.
    fn base(state: &TreeState) -> (Matrix3<f64>, Matrix6<f64>, Vector6<f64>) {
        let vehicle = state.vehicle();
        let attitude = Attitude::new(&vehicle);
        let r = attitude.rotation;
        let mut s0 = Matrix6::zeros();
        s0.fixed_view_mut::<3, 3>(0, 3).copy_from(&attitude.h_matrix);
        s0.fixed_view_mut::<3, 3>(3, 0).copy_from(&r.transpose());
        let angle_rates = vehicle.rates.fixed_rows::<3>(3).into_owned();
        let translation_rates = vehicle.rates.fixed_rows::<3>(0).into_owned();
        let omega = attitude.h_matrix * angle_rates;
        let bias = join(
            &(attitude.h_dot * angle_rates),
            &-omega.cross(&(r.transpose() * translation_rates)),
        );
        (r, s0, bias)
    }

    /// The forward pass: transforms, poses and velocities of every body.
    fn poses(&self, state: &TreeState) -> Poses {
        let count = self.bodies.len() + 1;
        let (r, s0, _) = Self::base(state);
        let mut poses = Poses {
            transforms: Vec::with_capacity(count),
            rotations: Vec::with_capacity(count),
            origins: Vec::with_capacity(count),
            velocities: Vec::with_capacity(count),
        };
        let rates0 = Vector6::from_fn(|i, _| state.rates[i]);
        poses
            .transforms
            .push(Transform { rotation: Matrix3::identity(), origin: Vector3::zeros() });
        poses.rotations.push(r);
        poses.origins.push(Vector3::new(
            state.coordinates[0],
            state.coordinates[1],
            state.coordinates[2],
        ));
        poses.velocities.push(s0 * rates0);
        for body in &self.bodies {
            let (q, qd) = Self::joint_state(body, state);
            let x = Self::joint_transform(body, q);
            let p = body.parent;
            let rotation = poses.rotations[p] * x.rotation.transpose();
            let origin = poses.origins[p] + poses.rotations[p] * x.origin;
            let velocity = x.motion(&poses.velocities[p]) + Self::motion_subspace(body) * qd;
            poses.transforms.push(x);
            poses.rotations.push(rotation);
            poses.origins.push(origin);
            poses.velocities.push(velocity);
        }
        poses
    }

    /// Spatial inertia of body `i` about its origin (the vehicle's from `parameters`).
    fn inertia(&self, parameters: &InertialParameters, i: usize) -> Matrix6<f64> {
        match i {
            0 => spatial_inertia(parameters.mass, &parameters.first_moment, &parameters.inertia),
            _ => self.bodies[i - 1].inertia,
        }
    }

    /// M, k and g of eq. 2 at `state` into `out` (module docs; the contract of
    /// [`MultibodyDynamics::equations`]).
    fn equations_into(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut TreeEquations,
    ) {
        self.check_state(state);
        assert_eq!(
            forces.len(),
            self.points.len(),
            "one force per point of geometry `{}`",
            self.name
        );
        let n = self.coordinate_count;
        let count = self.bodies.len() + 1;
        let poses = self.poses(state);
        let (_, s0, base_bias) = Self::base(state);
        let inertias: Vec<Matrix6<f64>> = (0..count).map(|i| self.inertia(parameters, i)).collect();

        // Composite-rigid-body algorithm: composite inertias from the leaves up, then each
        // joint's column F = I^c S carried up the path to the root.
        let mut composite = inertias.clone();
        for i in (1..count).rev() {
            let carried = poses.transforms[i].inertia_to_parent(&composite[i]);
            composite[self.bodies[i - 1].parent] += carried;
        }
        assert!(
            out.mass_matrix.shape() == (n, n)
                && out.gyroscopic.len() == n
                && out.generalized_forces.len() == n,
            "the equations of geometry `{}` have {n} coordinates",
            self.name
        );
        let TreeEquations { mass_matrix, gyroscopic, generalized_forces } = out;
        mass_matrix.fill(0.0);
        let base_block = s0.transpose() * composite[0] * s0;
        mass_matrix.view_mut((0, 0), (6, 6)).copy_from(&base_block);
        for i in 1..count {
            let body = &self.bodies[i - 1];
            let Some(ci) = body.coordinate else { continue };
            let mut f = composite[i] * Self::motion_subspace(body);
            mass_matrix[(ci, ci)] = Self::motion_subspace(body).dot(&f);
            let mut j = i;
            while j != 0 {
                f = poses.transforms[j].force_to_parent(&f);
                j = self.bodies[j - 1].parent;
                if j == 0 {
                    let column = s0.transpose() * f;
                    for k in 0..6 {
                        mass_matrix[(ci, k)] = column[k];
                        mass_matrix[(k, ci)] = column[k];
                    }
                } else if let Some(cj) = self.bodies[j - 1].coordinate {
                    let entry = Self::motion_subspace(&self.bodies[j - 1]).dot(&f);
                    mass_matrix[(ci, cj)] = entry;
                    mass_matrix[(cj, ci)] = entry;
                }
            }
        }

        // Recursive Newton-Euler at Ydd = 0 without gravity: the bias accelerations, the
        // forces they need, and those forces projected on the joints from the leaves up.
        let mut accelerations = Vec::with_capacity(count);
        accelerations.push(base_bias);
        for i in 1..count {
            let body = &self.bodies[i - 1];
            let (_, qd) = Self::joint_state(body, state);
            let a = poses.transforms[i].motion(&accelerations[body.parent])
                + cross_motion(&poses.velocities[i], &(Self::motion_subspace(body) * qd));
            accelerations.push(a);
        }
        let mut body_forces: Vec<Vector6<f64>> = (0..count)
            .map(|i| {
                let v = &poses.velocities[i];
                inertias[i] * accelerations[i] + cross_force(v, &(inertias[i] * v))
            })
            .collect();

        // The applied forces on each body about its origin, body axes: gravity at the mass
        // centre and the point forces.
        let gravity = Vector3::new(0.0, 0.0, -g0);
        let mut applied: Vec<Vector6<f64>> = (0..count)
            .map(|i| {
                let g_body = poses.rotations[i].transpose() * gravity;
                let (mass, first_moment) = match i {
                    0 => (parameters.mass, parameters.first_moment),
                    _ => {
                        let b = &self.bodies[i - 1];
                        (b.mass, b.center_of_mass * b.mass)
                    }
                };
                join(&first_moment.cross(&g_body), &(g_body * mass))
            })
            .collect();
        for ((p, f), &b) in self.positions.iter().zip(forces).zip(&self.point_bodies) {
            applied[b] += join(&p.cross(f), f);
        }

        gyroscopic.fill(0.0);
        generalized_forces.fill(0.0);
        for i in (1..count).rev() {
            let body = &self.bodies[i - 1];
            if let Some(c) = body.coordinate {
                let s = Self::motion_subspace(body);
                let (q, qd) = Self::joint_state(body, state);
                gyroscopic[c] = s.dot(&body_forces[i]);
                generalized_forces[c] =
                    s.dot(&applied[i]) - body.stiffness * (q - body.rest) - body.damping * qd;
            }
            let x = poses.transforms[i];
            let (to_parent_inertial, to_parent_applied) =
                (x.force_to_parent(&body_forces[i]), x.force_to_parent(&applied[i]));
            body_forces[body.parent] += to_parent_inertial;
            applied[body.parent] += to_parent_applied;
        }
        gyroscopic.rows_mut(0, 6).copy_from(&(s0.transpose() * body_forces[0]));
        generalized_forces.rows_mut(0, 6).copy_from(&(s0.transpose() * applied[0]));
    }

    /// Kinetic energy sum 1/2 v_i^T I_i v_i over the bodies, from their spatial velocities
    /// (not from M) \[J\].
    pub fn kinetic_energy(&self, parameters: &InertialParameters, state: &TreeState) -> f64 {
        self.check_state(state);
        let poses = self.poses(state);
        (0..=self.bodies.len())
            .map(|i| {
                let v = &poses.velocities[i];
                0.5 * v.dot(&(self.inertia(parameters, i) * v))
            })
            .sum()
    }

    /// Potential energy of gravity and the joint springs \[J\], zero at z = 0 and every joint at
    /// rest.
    pub fn potential_energy(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        g0: f64,
    ) -> f64 {
        self.check_state(state);
        let poses = self.poses(state);
        let mut energy = 0.0;
        for i in 0..=self.bodies.len() {
            let (mass, centre) = match i {
                0 => (parameters.mass, parameters.mass_centre()),
                _ => (self.bodies[i - 1].mass, self.bodies[i - 1].center_of_mass),
            };
            energy += mass * g0 * (poses.origins[i] + poses.rotations[i] * centre)[2];
        }
        for body in &self.bodies {
            let (q, _) = Self::joint_state(body, state);
            energy += 0.5 * body.stiffness * (q - body.rest).powi(2);
        }
        energy
    }
}

impl MultibodyDynamics for TreeDynamics {
    fn name(&self) -> &str {
        &self.name
    }

    fn points(&self) -> &[Point] {
        &self.points
    }

    fn point_bodies(&self) -> &[usize] {
        &self.point_bodies
    }

    fn coordinate_count(&self) -> usize {
        self.coordinate_count
    }

    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &TreeState,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut TreeEquations,
    ) {
        self.equations_into(parameters, state, forces, g0, out);
    }

    fn point_kinematics(&self, state: &TreeState, out: &mut [PointKinematics]) {
        self.check_state(state);
        assert_eq!(
            out.len(),
            self.points.len(),
            "one output per point of geometry `{}`",
            self.name
        );
        let poses = self.poses(state);
        for ((p, &b), k) in self.positions.iter().zip(&self.point_bodies).zip(out.iter_mut()) {
            *k = point_on(&poses, b, p);
        }
    }

    fn selected_point_kinematics(
        &self,
        state: &TreeState,
        points: &[usize],
        out: &mut [PointKinematics],
    ) {
        self.check_state(state);
        assert_eq!(points.len(), out.len(), "one output per selected point");
        let poses = self.poses(state);
        let n = self.points.len();
        for (&i, k) in points.iter().zip(out.iter_mut()) {
            assert!(i < n, "point index {i} out of range: the geometry has {n} points");
            *k = point_on(&poses, self.point_bodies[i], &self.positions[i]);
        }
    }
}
