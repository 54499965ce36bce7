//! The derivation for a tree of bodies hung on the vehicle (docs/formats.md, "Bodies"): the
//! recursive algorithms of rigid-body dynamics (Featherstone, *Rigid Body Dynamics
//! Algorithms*, 2008) carried out on expressions, so that the generator can eliminate common
//! subexpressions across the whole tree and fold the geometry in as constants, as RobCoGen does
//! for robots.
//!
//! Spatial vectors have the angular part first: a motion vector v = \[omega; u\] (u the
//! velocity of the frame's origin), a force vector f = \[n; f\] (n about the origin), both in the
//! axes of one body's frame.
//!
//! ```text
//! forward, down the tree (named):  v_b = X_b v_p + S_b q_b'
//!                                  c_b = X_b c_p + v_b x (S_b q_b')        (bias, Ydd = 0)
//!                                  e_b = E_b e_p                          (the vertical)
//!                                  R_b = R_p E_b^T, o_b = o_p + R_p r_b   (pose, for points)
//! composite inertias, up the tree: I^c_p += X_b^T I^c_b X_b              (m, h, I_O form)
//! M (composite rigid body):        F = I^c_b S_b, carried up: M_{b,j} = S_j^T F
//! k (Newton-Euler per body):       f_b = I_b c_b + v_b x* I_b v_b, accumulated up the tree
//!                                  and projected on each joint: k_b = S_b^T f^c_b; the
//!                                  vehicle's own share, and its block of M (with I^c_0), by
//!                                  the single body's rows (derive.rs, rigid_body_rows)
//! g (virtual power):               gravity m_b g0 at every mass centre, the point forces in
//!                                  their body's axes, projected alike; plus
//!                                  -stiffness (q - rest) - damping q' on each joint
//! ```
//!
//! That is M and k in each body's own axes ([`MassForm::Carried`]): a force transform per
//! joint and ancestor for M. Long chains are cheaper with every body's joint axis, inertia,
//! velocity and bias in the vehicle's axes about its origin ([`MassForm::VehicleAxes`], as
//! MuJoCo works in the world's): the poses Q_b, p_b relative to the vehicle once, then
//! M_ab = S_a^0 . (I^c_b S_b^0), a dot product per pair, and k by v_b = v_p + S_b^0 q_b',
//! c_b = c_p + v_b x S_b^0 q_b' with no transform between bodies. [`derive_tree`] derives
//! both and keeps the one whose M, k and g take fewer operations after elimination (chains
//! of skewed links: the vehicle's axes, 48 % fewer at 16 links; the sprung conveyor's
//! vertical modules: their own axes).
//!
//! The vehicle is the root, a floating base in the project's coordinates: its velocity is
//! v_0 = S_0 Yd_0 with S_0 = \[\[0, H\], \[R^T, 0\]\] (omega_B = H (alpha', beta', gamma'),
//! u_0 = R^T (x', y', z')), so its rows are S_0^T f = \[R f; H^T n\]: the momentum equation in
//! the inertial frame and H^T times the moment equation about O, exactly the rows of the
//! single-body derivation. Its composite inertia about O is a rigid body's, so the vehicle's
//! block of M is the single body's with the tree's (m, h, I_O) at the current joint
//! coordinates.
//!
//! Expanding a long chain's equations is exponential, so the tree's self-checks are
//! numerical, at three fixed pseudo-random states (module [`check_tree`]): every identity of
//! the single-body check, and the energy identities that tie k to M and g to the forces'
//! power, each evaluated with exact time derivatives (dual numbers through the named
//! intermediates).

use crate::coef::Coef;
use crate::derive::{
    add3, apply_small_angle, attitude, constant_vector, cross, dot, mat_mul, mat_vec,
    rigid_body_rows, sym, transpose, without_accelerations, Attitude, CheckFailed, Derivation,
    Mat3, Vec3,
};
use crate::diff::Partial;
use crate::expr::{inertia_index, Context, Expr, Symbol};
use maglev_geometry::{Geometry, JointKind};

/// A spatial vector: angular part (0..3), linear part (3..6).
type Spatial = [Expr; 6];

/// Most coordinates the CAS's symbols can number (`Symbol::Coordinate(u8)`).
pub const MAX_COORDINATES: usize = 255;

fn spatial(angular: &Vec3, linear: &Vec3) -> Spatial {
    [
        angular[0].clone(),
        angular[1].clone(),
        angular[2].clone(),
        linear[0].clone(),
        linear[1].clone(),
        linear[2].clone(),
    ]
}

fn angular(v: &Spatial) -> Vec3 {
    [v[0].clone(), v[1].clone(), v[2].clone()]
}

fn linear(v: &Spatial) -> Vec3 {
    [v[3].clone(), v[4].clone(), v[5].clone()]
}

fn add6(a: &Spatial, b: &Spatial) -> Spatial {
    std::array::from_fn(|i| a[i].add(&b[i]))
}

fn scale3(v: &Vec3, k: &Expr) -> Vec3 {
    std::array::from_fn(|i| v[i].mul(k))
}

fn sub3(a: &Vec3, b: &Vec3) -> Vec3 {
    std::array::from_fn(|i| a[i].sub(&b[i]))
}

fn zero3() -> Vec3 {
    std::array::from_fn(|_| Expr::zero())
}

fn define6(ctx: &mut Context, name: &str, v: Spatial) -> Spatial {
    let mut i = 0;
    v.map(|x| {
        i += 1;
        name_rounded(ctx, format!("{name}_{i}"), &x)
    })
}

fn define3(ctx: &mut Context, name: &str, v: Vec3) -> Vec3 {
    let mut i = 0;
    v.map(|x| {
        i += 1;
        name_rounded(ctx, format!("{name}_{i}"), &x)
    })
}

/// Names `value` with its coefficients rounded to the nearest `f64`. Products of geometry
/// numbers (a skewed axis times a mass centre times an inertia) have ever longer exact
/// fractions, which make the arithmetic on them, and above all the common-subexpression
/// search, slow; the emitted code rounds them anyway, and the tree's self-checks are
/// numerical, so nothing is lost that exactness would have bought.
fn name_rounded(ctx: &mut Context, name: String, value: &Expr) -> Expr {
    let rounded = value
        .terms()
        .iter()
        .map(|(m, c)| (m.clone(), Coef::from_f64(c.to_f64()).unwrap_or_else(Coef::zero)))
        .collect();
    ctx.define(name, Expr::from_terms(rounded))
}

/// A joint's transform from the parent's frame to the child's: `rotation` E takes parent
/// components to child components, `origin` r is the child's origin in parent components.
#[derive(Clone)]
struct Transform {
    rotation: Mat3,
    origin: Vec3,
}

impl Transform {
    /// X v for a motion vector of the parent frame: \[E omega; E (u - r x omega)\].
    fn motion(&self, v: &Spatial) -> Spatial {
        let w = angular(v);
        let u = sub3(&linear(v), &cross(&self.origin, &w));
        spatial(&mat_vec(&self.rotation, &w), &mat_vec(&self.rotation, &u))
    }

    /// X^T f for a force vector of the child frame: the same force about the parent's
    /// origin, in parent components.
    fn force_to_parent(&self, f: &Spatial) -> Spatial {
        let et = transpose(&self.rotation);
        let force = mat_vec(&et, &linear(f));
        let moment = add3(&mat_vec(&et, &angular(f)), &cross(&self.origin, &force));
        spatial(&moment, &force)
    }
}

/// v x m, the motion cross product.
fn cross_motion(v: &Spatial, m: &Spatial) -> Spatial {
    let (w, u, mw, mu) = (angular(v), linear(v), angular(m), linear(m));
    spatial(&cross(&w, &mw), &add3(&cross(&w, &mu), &cross(&u, &mw)))
}

/// v x* f, the force cross product.
fn cross_force(v: &Spatial, f: &Spatial) -> Spatial {
    let (w, u, n, force) = (angular(v), linear(v), angular(f), linear(f));
    spatial(&add3(&cross(&w, &n), &cross(&u, &force)), &cross(&w, &force))
}

/// A rigid body's inertia about a frame's origin in its axes: mass m, first moment h = m c,
/// rotational inertia I_O (symmetric; entry (i, j) and (j, i) are the same expression).
#[derive(Clone)]
struct RigidInertia {
    mass: Expr,
    first_moment: Vec3,
    inertia: Mat3,
}

impl RigidInertia {
    /// I v = \[I_O omega + h x u; m u + omega x h\].
    fn apply(&self, v: &Spatial) -> Spatial {
        let (w, u) = (angular(v), linear(v));
        let moment = add3(&mat_vec(&self.inertia, &w), &cross(&self.first_moment, &u));
        let force = add3(&scale3(&u, &self.mass), &cross(&w, &self.first_moment));
        spatial(&moment, &force)
    }

    /// The same body's inertia about the parent's origin in parent axes (X^T I X), by
    /// parallel axes with a first moment: with h' = E^T h, h_p = h' + m r and
    /// I_p = E^T I_O E + m (|r|^2 E - r r^T) + 2 (r . h') E - h' r^T - r h'^T.
    fn to_parent(&self, x: &Transform) -> RigidInertia {
        let et = transpose(&x.rotation);
        let h = mat_vec(&et, &self.first_moment);
        let r = &x.origin;
        let rotated = mat_mul(&mat_mul(&et, &self.inertia), &x.rotation);
        let (r_r, r_h) = (dot(r, r), dot(r, &h));
        let inertia = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let mut e = rotated[i][j]
                    .sub(&self.mass.mul(&r[i]).mul(&r[j]))
                    .sub(&h[i].mul(&r[j]))
                    .sub(&r[i].mul(&h[j]));
                if i == j {
                    e = e.add(&self.mass.mul(&r_r)).add(&r_h.add(&r_h));
                }
                e
            })
        });
        RigidInertia {
            mass: self.mass.clone(),
            first_moment: add3(&h, &scale3(r, &self.mass)),
            inertia,
        }
    }

    fn add(&self, other: &RigidInertia) -> RigidInertia {
        RigidInertia {
            mass: self.mass.add(&other.mass),
            first_moment: add3(&self.first_moment, &other.first_moment),
            inertia: std::array::from_fn(|i| {
                std::array::from_fn(|j| self.inertia[i][j].add(&other.inertia[i][j]))
            }),
        }
    }

    /// Names the ten parameters (the inertia's six distinct entries once each).
    fn define(&self, ctx: &mut Context, name: &str) -> RigidInertia {
        let mass = name_rounded(ctx, format!("{name}_m"), &self.mass);
        let first_moment = define3(ctx, &format!("{name}_h"), self.first_moment.clone());
        let mut entries: Vec<Expr> = Vec::with_capacity(6);
        for k in 0..6u8 {
            let (i, j) = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)][k as usize];
            entries.push(name_rounded(
                ctx,
                format!("{name}_i{}{}", i + 1, j + 1),
                &self.inertia[i][j],
            ));
        }
        let inertia = std::array::from_fn(|i| {
            std::array::from_fn(|j| entries[inertia_index(i, j) as usize].clone())
        });
        RigidInertia { mass, first_moment, inertia }
    }
}

/// One body of the tree with its joint, as the derivation needs it.
struct TreeBody {
    /// 0 for the vehicle, `i` for the geometry's `bodies[i - 1]`.
    parent: usize,
    /// The joint's motion subspace S (zero for a fixed joint).
    subspace: Spatial,
    /// Index of the joint coordinate in Y (none for a fixed joint).
    coordinate: Option<u8>,
    /// Parent-to-body transform at the current joint coordinate.
    transform: Transform,
    /// Inertia about the body's origin, body axes (constants from the geometry).
    inertia: RigidInertia,
    stiffness: Expr,
    damping: Expr,
    rest: Expr,
}

fn constant(x: f64) -> Expr {
    // Geometry values were validated finite, so the exact conversion cannot fail.
    Expr::constant(Coef::from_f64(x).unwrap_or_else(Coef::zero))
}

/// E = Rot(a, q)^T = cos q E - sin q \[a\]x + (1 - cos q) a a^T: child components from parent
/// components of a frame turned by q about the unit axis a.
fn revolute_rotation(axis: &Vec3, q: u8) -> Mat3 {
    let (s, c) = (sym(Symbol::Sin(q)), sym(Symbol::Cos(q)));
    let one_minus_c = Expr::int(1).sub(&c);
    let skew = [
        [Expr::zero(), axis[2].neg(), axis[1].clone()],
        [axis[2].clone(), Expr::zero(), axis[0].neg()],
        [axis[1].neg(), axis[0].clone(), Expr::zero()],
    ];
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let mut e = one_minus_c.mul(&axis[i]).mul(&axis[j]).sub(&s.mul(&skew[i][j]));
            if i == j {
                e = e.add(&c);
            }
            e
        })
    })
}

fn identity() -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| Expr::int(i64::from(i == j))))
}

/// The bodies of `geometry` with their joints at symbolic coordinates; index 0 of the result
/// is body 1 (the vehicle is not in the list).
fn tree_bodies(geometry: &Geometry) -> Result<Vec<TreeBody>, CheckFailed> {
    let mut next = 6usize;
    let mut bodies = Vec::with_capacity(geometry.bodies().len());
    for b in geometry.bodies() {
        let axis = constant_vector(b.joint.axis);
        let position = constant_vector(b.joint.position);
        let moves = b.joint.kind != JointKind::Fixed;
        if moves && next >= MAX_COORDINATES {
            return Err(CheckFailed(format!(
                "geometry `{}` has more than {} joint coordinates; the CAS numbers at most \
                 {MAX_COORDINATES} coordinates (use the recursive engine for it)",
                geometry.name(),
                MAX_COORDINATES - 6
            )));
        }
        let coordinate = moves.then(|| {
            next += 1;
            (next - 1) as u8
        });
        let (subspace, transform) = match (b.joint.kind, coordinate) {
            (JointKind::Revolute, Some(q)) => (
                spatial(&axis, &zero3()),
                Transform { rotation: revolute_rotation(&axis, q), origin: position },
            ),
            (JointKind::Prismatic, Some(q)) => (
                spatial(&zero3(), &axis),
                Transform {
                    rotation: identity(),
                    origin: add3(&position, &scale3(&axis, &sym(Symbol::Coordinate(q)))),
                },
            ),
            _ => {
                (spatial(&zero3(), &zero3()), Transform { rotation: identity(), origin: position })
            }
        };
        let mass = constant(b.mass);
        let c = constant_vector(b.center_of_mass);
        let c_c = dot(&c, &c);
        // Parallel axes: I_O = I_c + m (|c|^2 E - c c^T).
        let inertia = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let mut e = constant(b.inertia[i][j]).sub(&mass.mul(&c[i]).mul(&c[j]));
                if i == j {
                    e = e.add(&mass.mul(&c_c));
                }
                e
            })
        });
        bodies.push(TreeBody {
            parent: b.parent,
            subspace,
            coordinate,
            transform,
            inertia: RigidInertia { first_moment: scale3(&c, &mass), mass, inertia },
            stiffness: constant(b.joint.stiffness),
            damping: constant(b.joint.damping),
            rest: constant(b.joint.rest),
        });
    }
    Ok(bodies)
}

/// What the numerical self-checks need besides the derivation: per body, its rotation to the
/// inertial frame and its mass times the height of its mass centre; per point, its body; per
/// joint coordinate, its spring and damper.
#[derive(Debug)]
pub(crate) struct TreeExtras {
    rotations: Vec<Mat3>,
    height_moments: Vec<Expr>,
    point_bodies: Vec<usize>,
    joints: Vec<(u8, Expr, Expr, Expr)>,
}

/// How M and k are formed (module docs): both give the same M and k; which has fewer
/// operations after elimination depends on the tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MassForm {
    /// Each joint's force F = I^c_b S_b in its body's axes, carried up the tree joint by
    /// joint (a force transform per ancestor): short trees, joints whose transforms fold to
    /// little (the sprung conveyor's vertical prismatic modules).
    Carried,
    /// Every body's joint axis, inertia, velocity and bias in the vehicle's axes about its
    /// origin, as MuJoCo's composite rigid bodies are in the world's: each body's pose
    /// relative to the vehicle (Q_b, p_b) once, the joint axes
    /// S_b^0 = \[Q_b s_w; p_b x Q_b s_w + Q_b s_v\], each body's inertia carried to the
    /// vehicle once and summed over its subtree (I^c_b), then M_ab = S_a^0 . (I^c_b S_b^0), a
    /// dot product per pair instead of a transform per pair, and k with no transform between
    /// bodies (long chains).
    VehicleAxes,
}

/// Derives M, k, g and the point kinematics of a tree (module docs) and checks them: M and k
/// in both [`MassForm`]s, keeping the derivation whose equations (M, k, g after elimination)
/// take fewer operations. A form whose self-check fails gives way to the other (the two are
/// independent derivations of the same equations); the error is the carried form's when
/// both fail.
pub(crate) fn derive_tree(geometry: &Geometry) -> Result<Derivation, CheckFailed> {
    let carried = derive_tree_with(geometry, MassForm::Carried);
    let vehicle_axes = derive_tree_with(geometry, MassForm::VehicleAxes);
    let cost = |d: &Derivation| {
        crate::vehicle::program(d, crate::vehicle::Selection::EQUATIONS).counts().operations()
    };
    match (carried, vehicle_axes) {
        (Ok(carried), Ok(vehicle_axes)) => {
            Ok(if cost(&vehicle_axes) < cost(&carried) { vehicle_axes } else { carried })
        }
        (Ok(one), Err(_)) | (Err(_), Ok(one)) => Ok(one),
        (Err(e), Err(_)) => Err(e),
    }
}

/// [`derive_tree`] with M and k in the form `form`.
pub(crate) fn derive_tree_with(
    geometry: &Geometry,
    form: MassForm,
) -> Result<Derivation, CheckFailed> {
    let bodies = tree_bodies(geometry)?;
    let n = 6 + bodies.iter().filter(|b| b.coordinate.is_some()).count();
    let count = bodies.len() + 1;
    let mut ctx = Context::new();
    let vehicle_attitude = attitude(&mut ctx)?;
    let Attitude { rotation, h_jac, omega_b, alpha_b_bias, .. } = vehicle_attitude.clone();
    let rates: Vec3 = std::array::from_fn(|i| sym(Symbol::Rate(i as u8)));
    let rt = transpose(&rotation);
    let parent = |i: usize| bodies[i - 1].parent;

    // Forward pass: velocities, bias accelerations, the vertical, poses.
    let u0 = define3(&mut ctx, "u_0", mat_vec(&rt, &rates));
    let c0_linear = define3(&mut ctx, "c_0", cross(&u0, &omega_b));
    let mut velocities: Vec<Spatial> = vec![spatial(&omega_b, &u0)];
    let mut biases: Vec<Spatial> = vec![spatial(&alpha_b_bias, &c0_linear)];
    let mut verticals: Vec<Vec3> = vec![std::array::from_fn(|k| rotation[2][k].clone())];
    let mut rotations: Vec<Mat3> = vec![rotation.clone()];
    let mut origins: Vec<Vec3> = vec![std::array::from_fn(|i| sym(Symbol::Coordinate(i as u8)))];
    for (i, body) in bodies.iter().enumerate().map(|(i, b)| (i + 1, b)) {
        let p = body.parent;
        let x = &body.transform;
        let joint_velocity: Spatial = match body.coordinate {
            Some(q) => body.subspace.clone().map(|s| s.mul(&sym(Symbol::Rate(q)))),
            None => std::array::from_fn(|_| Expr::zero()),
        };
        let v = add6(&x.motion(&velocities[p]), &joint_velocity);
        let v = define6(&mut ctx, &format!("v{i}"), v);
        let c = add6(&x.motion(&biases[p]), &cross_motion(&v, &joint_velocity));
        let c = define6(&mut ctx, &format!("c{i}"), c);
        let e = define3(&mut ctx, &format!("e{i}"), mat_vec(&x.rotation, &verticals[p]));
        let r = mat_mul(&rotations[p], &transpose(&x.rotation));
        let r: Mat3 = std::array::from_fn(|a| {
            std::array::from_fn(|b| {
                name_rounded(&mut ctx, format!("r{i}_{}{}", a + 1, b + 1), &r[a][b])
            })
        });
        let o = add3(&origins[p], &mat_vec(&rotations[p], &x.origin));
        let o = define3(&mut ctx, &format!("o{i}"), o);
        velocities.push(v);
        biases.push(c);
        verticals.push(e);
        rotations.push(r);
        origins.push(o);
    }

    // Inertias about each body's origin: the vehicle's are the run-time parameters.
    let vehicle_inertia = RigidInertia {
        mass: sym(Symbol::Mass),
        first_moment: std::array::from_fn(|i| sym(Symbol::FirstMoment(i as u8))),
        inertia: std::array::from_fn(|i| {
            std::array::from_fn(|j| sym(Symbol::Inertia(inertia_index(i, j))))
        }),
    };
    let inertia = |i: usize| if i == 0 { &vehicle_inertia } else { &bodies[i - 1].inertia };

    // M by composite rigid bodies, each body's composite inertia in its own axes (`Carried`)
    // or in the vehicle's (`VehicleAxes`, with the joint axes there); the vehicle's own is
    // the same either way.
    let mut composite: Vec<RigidInertia> = (0..count).map(|i| inertia(i).clone()).collect();
    let mut vehicle_axes: Vec<Spatial> = Vec::new();
    // `VehicleAxes`: each body's own inertia about the vehicle's origin, in the vehicle's axes.
    let mut vehicle_inertias: Vec<RigidInertia> = Vec::new();
    match form {
        MassForm::Carried => {
            for i in (1..count).rev() {
                let named = composite[i].define(&mut ctx, &format!("ic{i}"));
                let carried = named.to_parent(&bodies[i - 1].transform);
                composite[parent(i)] = composite[parent(i)].add(&carried);
                composite[i] = named;
            }
        }
        MassForm::VehicleAxes => {
            // Poses relative to the vehicle: Q_b (body components to the vehicle's) and p_b.
            let mut poses: Vec<Transform> =
                vec![Transform { rotation: identity(), origin: zero3() }];
            for i in 1..count {
                let (x, up) = (&bodies[i - 1].transform, &poses[parent(i)]);
                let q = mat_mul(&up.rotation, &transpose(&x.rotation));
                let q: Mat3 = std::array::from_fn(|a| {
                    std::array::from_fn(|b| {
                        name_rounded(&mut ctx, format!("qv{i}_{}{}", a + 1, b + 1), &q[a][b])
                    })
                });
                let p = add3(&up.origin, &mat_vec(&up.rotation, &x.origin));
                let p = define3(&mut ctx, &format!("pv{i}"), p);
                poses.push(Transform { rotation: q, origin: p });
            }
            // Each body's inertia about the vehicle's origin in the vehicle's axes (E = Q_b^T,
            // r = p_b), summed over the subtrees.
            vehicle_inertias.push(vehicle_inertia.clone());
            for i in 1..count {
                let pose = Transform {
                    rotation: transpose(&poses[i].rotation),
                    origin: poses[i].origin.clone(),
                };
                let own = inertia(i).to_parent(&pose).define(&mut ctx, &format!("iv{i}"));
                composite[i] = own.clone();
                vehicle_inertias.push(own);
            }
            for i in (1..count).rev() {
                let named = composite[i].define(&mut ctx, &format!("icv{i}"));
                composite[parent(i)] = composite[parent(i)].add(&named);
                composite[i] = named;
            }
            vehicle_axes.push(std::array::from_fn(|_| Expr::zero()));
            for (i, pose) in poses.iter().enumerate().skip(1) {
                let s = &bodies[i - 1].subspace;
                let w = mat_vec(&pose.rotation, &angular(s));
                let u = add3(&cross(&pose.origin, &w), &mat_vec(&pose.rotation, &linear(s)));
                vehicle_axes.push(define6(&mut ctx, &format!("sv{i}"), spatial(&w, &u)));
            }
        }
    }
    let composite0 = composite[0].define(&mut ctx, "ic0");
    let mut mass_matrix: Vec<Vec<Expr>> = vec![vec![Expr::zero(); n]; n];
    // The vehicle's block, S_0^T I^c_0 S_0: the single body's M with the tree's (m, h, I_O).
    let composite_rows = rigid_body_rows(
        &mut ctx,
        &vehicle_attitude,
        &composite0.mass,
        &composite0.first_moment,
        &composite0.inertia,
        "composite_",
    );
    let mut d_dacc: [Partial; 6] =
        std::array::from_fn(|j| Partial::new(&ctx, Symbol::Acceleration(j as u8)));
    for (i, row) in composite_rows.iter().enumerate() {
        for (entry, d) in mass_matrix[i].iter_mut().zip(&mut d_dacc) {
            *entry = d.of(row);
        }
    }
    let project_base = |f: &Spatial| -> Vec<Expr> {
        let translational = mat_vec(&rotation, &linear(f));
        let n = angular(f);
        let rotational: Vec3 = std::array::from_fn(|j| {
            (0..3).fold(Expr::zero(), |acc, k| acc.add(&h_jac[k][j].mul(&n[k])))
        });
        translational.into_iter().chain(rotational).collect()
    };
    for i in 1..count {
        let body = &bodies[i - 1];
        let Some(ci) = body.coordinate.map(usize::from) else { continue };
        match form {
            // F = I^c_b S_b^0 once, a dot product with each ancestor's axis.
            MassForm::VehicleAxes => {
                let f = composite[i].apply(&vehicle_axes[i]);
                let f = define6(&mut ctx, &format!("fv{i}"), f);
                let mut j = i;
                while j != 0 {
                    if let Some(cj) = bodies[j - 1].coordinate.map(usize::from) {
                        set_symmetric(&mut mass_matrix, cj, ci, dot6(&vehicle_axes[j], &f));
                    }
                    j = parent(j);
                }
                for (k, entry) in project_base(&f).into_iter().enumerate() {
                    set_symmetric(&mut mass_matrix, k, ci, entry);
                }
            }
            // F = I^c_b S_b in the body's axes, carried to each ancestor in turn.
            MassForm::Carried => {
                let f = composite[i].apply(&body.subspace);
                let mut f = define6(&mut ctx, &format!("fc{i}_{i}"), f);
                mass_matrix[ci][ci] = dot6(&body.subspace, &f);
                let mut j = i;
                while j != 0 {
                    let carried = bodies[j - 1].transform.force_to_parent(&f);
                    j = parent(j);
                    f = define6(&mut ctx, &format!("fc{i}_{j}"), carried);
                    if j == 0 {
                        for (k, entry) in project_base(&f).into_iter().enumerate() {
                            set_symmetric(&mut mass_matrix, k, ci, entry);
                        }
                    } else if let Some(cj) = bodies[j - 1].coordinate.map(usize::from) {
                        let entry = dot6(&bodies[j - 1].subspace, &f);
                        set_symmetric(&mut mass_matrix, cj, ci, entry);
                    }
                }
            }
        }
    }

    // k: Newton-Euler per body at Ydd = 0 without gravity, accumulated up the tree; the
    // vehicle's own share is the single body's (momentum equation in the inertial frame, fewer
    // operations than the spatial form in its body axes), its children's are carried to it.
    let vehicle_rows = rigid_body_rows(
        &mut ctx,
        &vehicle_attitude,
        &vehicle_inertia.mass,
        &vehicle_inertia.first_moment,
        &vehicle_inertia.inertia,
        "vehicle_",
    );
    let mut inertial_forces: Vec<Spatial> = match form {
        // In each body's axes about its origin.
        MassForm::Carried => (0..count)
            .map(|i| {
                if i == 0 {
                    return std::array::from_fn(|_| Expr::zero());
                }
                let v = &velocities[i];
                let momentum = define6(&mut ctx, &format!("p{i}"), inertia(i).apply(v));
                add6(&inertia(i).apply(&biases[i]), &cross_force(v, &momentum))
            })
            .collect(),
        // In the vehicle's axes about its origin, with the velocities and bias accelerations
        // there: v_b = v_p + S_b^0 q_b', c_b = c_p + v_b x S_b^0 q_b' (one basis for all
        // bodies: no transform between them).
        MassForm::VehicleAxes => {
            let mut forces = vec![std::array::from_fn(|_| Expr::zero()); count];
            let (mut v_all, mut c_all) = (vec![velocities[0].clone()], vec![biases[0].clone()]);
            for i in 1..count {
                let p = parent(i);
                let joint_velocity: Spatial = match bodies[i - 1].coordinate {
                    Some(q) => vehicle_axes[i].clone().map(|s| s.mul(&sym(Symbol::Rate(q)))),
                    None => std::array::from_fn(|_| Expr::zero()),
                };
                let v = define6(&mut ctx, &format!("vv{i}"), add6(&v_all[p], &joint_velocity));
                let c = add6(&c_all[p], &cross_motion(&v, &joint_velocity));
                let c = define6(&mut ctx, &format!("cv{i}"), c);
                let momentum = define6(&mut ctx, &format!("hv{i}"), vehicle_inertias[i].apply(&v));
                forces[i] = add6(&vehicle_inertias[i].apply(&c), &cross_force(&v, &momentum));
                v_all.push(v);
                c_all.push(c);
            }
            forces
        }
    };
    // g: gravity at every mass centre and the point forces, body axes, about the origin.
    let gravity = sym(Symbol::Gravity);
    let mut applied: Vec<Spatial> = (0..count)
        .map(|i| {
            let weight = scale3(&verticals[i], &gravity.neg());
            let b = inertia(i);
            spatial(&cross(&b.first_moment, &weight), &scale3(&weight, &b.mass))
        })
        .collect();
    let point_bodies: Vec<usize> =
        (0..geometry.points().len()).map(|p| geometry.point_body(p)).collect();
    let mut per_body_forces: Vec<Vec<(Vec3, Vec3)>> = vec![Vec::new(); count];
    for (p, point) in geometry.points().iter().enumerate() {
        let force: Vec3 = std::array::from_fn(|a| sym(Symbol::Force(p as u16, a as u8)));
        per_body_forces[point_bodies[p]].push((constant_vector(point.position), force));
    }
    for (i, forces) in per_body_forces.iter().enumerate() {
        if forces.is_empty() {
            continue;
        }
        // Sums over all points at once (one sort), so that the derivation stays linear in them.
        let moments: Vec<Vec3> = forces.iter().map(|(r, f)| cross(r, f)).collect();
        let force: Vec3 = std::array::from_fn(|a| Expr::sum(forces.iter().map(|(_, f)| &f[a])));
        let moment: Vec3 = std::array::from_fn(|a| Expr::sum(moments.iter().map(|m| &m[a])));
        applied[i] = add6(&applied[i], &spatial(&moment, &force));
    }
    let mut gyroscopic = vec![Expr::zero(); n];
    let mut generalized_forces = vec![Expr::zero(); n];
    for i in (0..count).rev() {
        let k = define6(&mut ctx, &format!("fk{i}"), inertial_forces[i].clone());
        let g = define6(&mut ctx, &format!("fg{i}"), applied[i].clone());
        if i == 0 {
            let carried = project_base(&k);
            for (j, row) in vehicle_rows.iter().enumerate() {
                gyroscopic[j] = without_accelerations(row).add(&carried[j]);
            }
            generalized_forces[..6].clone_from_slice(&project_base(&g));
            break;
        }
        let body = &bodies[i - 1];
        if let Some(c) = body.coordinate {
            let (q, qd) = (sym(Symbol::Coordinate(c)), sym(Symbol::Rate(c)));
            gyroscopic[c as usize] = match form {
                MassForm::Carried => dot6(&body.subspace, &k),
                MassForm::VehicleAxes => dot6(&vehicle_axes[i], &k),
            };
            generalized_forces[c as usize] = dot6(&body.subspace, &g)
                .sub(&body.stiffness.mul(&q.sub(&body.rest)))
                .sub(&body.damping.mul(&qd));
        }
        let p = body.parent;
        let k_in_parent = match form {
            MassForm::Carried => body.transform.force_to_parent(&k),
            MassForm::VehicleAxes => k,
        };
        inertial_forces[p] = add6(&inertial_forces[p], &k_in_parent);
        applied[p] = add6(&applied[p], &body.transform.force_to_parent(&g));
    }

    // Point kinematics: o_b + R_b p and R_b (u_b + omega_b x p).
    let mut positions = Vec::with_capacity(geometry.points().len());
    let mut point_velocities = Vec::with_capacity(geometry.points().len());
    let mut arms: Vec<((usize, [f64; 3]), Vec3, Vec3)> = Vec::new();
    for (point, &b) in geometry.points().iter().zip(&point_bodies) {
        let key = (b, point.position);
        let (arm, velocity) = match arms.iter().find(|(k, _, _)| *k == key) {
            Some((_, a, v)) => (a.clone(), v.clone()),
            None => {
                let local = constant_vector(point.position);
                let arm = define3(
                    &mut ctx,
                    &format!("arm_{}", point.name),
                    mat_vec(&rotations[b], &local),
                );
                let w = angular(&velocities[b]);
                let body_velocity = add3(&linear(&velocities[b]), &cross(&w, &local));
                let velocity = mat_vec(&rotations[b], &body_velocity);
                arms.push((key, arm.clone(), velocity.clone()));
                (arm, velocity)
            }
        };
        positions.push(add3(&origins[b], &arm));
        point_velocities.push(velocity);
    }

    let height_moments = (0..count)
        .map(|i| {
            let b = inertia(i);
            let h_inertial = mat_vec(&rotations[i], &b.first_moment);
            b.mass.mul(&origins[i][2]).add(&h_inertial[2])
        })
        .collect();
    let joints = bodies
        .iter()
        .filter_map(|b| {
            b.coordinate.map(|c| (c, b.stiffness.clone(), b.damping.clone(), b.rest.clone()))
        })
        .collect();
    let extras = TreeExtras { rotations, height_moments, point_bodies, joints };
    let mut d = Derivation {
        context: ctx,
        coordinate_count: n,
        mass_matrix,
        gyroscopic,
        generalized_forces,
        positions,
        velocities: point_velocities,
        tree: Some(std::sync::Arc::new(extras)),
    };
    crate::derive::check(&d)?;
    apply_small_angle(&mut d, geometry);
    Ok(d)
}

/// Sets M\[a\]\[b\] and M\[b\]\[a\] to `entry`.
fn set_symmetric(mass_matrix: &mut [Vec<Expr>], a: usize, b: usize, entry: Expr) {
    mass_matrix[a][b] = entry.clone();
    mass_matrix[b][a] = entry;
}

fn dot6(a: &Spatial, b: &Spatial) -> Expr {
    (0..6).fold(Expr::zero(), |acc, k| acc.add(&a[k].mul(&b[k])))
}

/// Values and exact time derivatives of every named intermediate at one state: forward-mode
/// differentiation (dual numbers) through the definitions.
struct Duals {
    aux: Vec<(f64, f64)>,
    input: Box<dyn Fn(Symbol) -> (f64, f64)>,
}

impl Duals {
    fn new(ctx: &Context, input: Box<dyn Fn(Symbol) -> (f64, f64)>) -> Duals {
        let mut duals = Duals { aux: Vec::with_capacity(ctx.definitions().len()), input };
        for (_, definition) in ctx.definitions() {
            let v = duals.eval(definition);
            duals.aux.push(v);
        }
        duals
    }

    /// (value, d/dt value) of `e`.
    fn eval(&self, e: &Expr) -> (f64, f64) {
        let mut total = (0.0, 0.0);
        for (monomial, coef) in e.terms() {
            let (mut value, mut derivative) = (coef.to_f64(), 0.0);
            for &(s, exponent) in &monomial.0 {
                let (x, dx) = match s {
                    Symbol::Aux(n) => self.aux[n as usize],
                    other => (self.input)(other),
                };
                let power = x.powi(exponent as i32);
                let d_power = f64::from(exponent) * x.powi(exponent as i32 - 1) * dx;
                derivative = derivative * power + value * d_power;
                value *= power;
            }
            total.0 += value;
            total.1 += derivative;
        }
        total
    }

    fn value(&self, e: &Expr) -> f64 {
        self.eval(e).0
    }
}

/// Deterministic pseudo-random numbers in [-1, 1) (a 64-bit LCG: the checks must not depend
/// on a clock or a seed from outside).
struct Sequence(u64);

impl Sequence {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Whether each named intermediate depends (directly or through others) on a rate, and on an
/// acceleration.
fn dependencies(ctx: &Context) -> Vec<(bool, bool)> {
    let mut flags: Vec<(bool, bool)> = Vec::with_capacity(ctx.definitions().len());
    for (_, definition) in ctx.definitions() {
        let mut f = (false, false);
        for s in definition.symbols() {
            match s {
                Symbol::Rate(_) => f.0 = true,
                Symbol::Acceleration(_) => f.1 = true,
                Symbol::Aux(n) => {
                    let (r, a) = flags[n as usize];
                    f = (f.0 || r, f.1 || a);
                }
                _ => {}
            }
        }
        flags.push(f);
    }
    flags
}

fn depends(e: &Expr, flags: &[(bool, bool)], on_rates: bool) -> bool {
    e.symbols().into_iter().any(|s| match s {
        Symbol::Rate(_) => on_rates,
        Symbol::Acceleration(_) => true,
        Symbol::Aux(n) => {
            let (r, a) = flags[n as usize];
            a || (on_rates && r)
        }
        _ => false,
    })
}

/// The tree's self-checks (module docs): M free of rates and k and g of accelerations (by the
/// dependencies of the named intermediates); then at three pseudo-random states, to 1e-9
/// relative: k = 0 at Yd = 0, every point velocity the time derivative of its position,
/// Yd^T k = 1/2 Yd^T M' Yd (the inertial forces' power is the kinetic energy's rate less
/// Yd^T M Ydd), and Yd^T g = the power of the point forces, gravity and the joints.
pub(crate) fn check_tree(d: &Derivation, extras: &TreeExtras) -> Result<(), CheckFailed> {
    let ctx = &d.context;
    let n = d.coordinate_count;
    let flags = dependencies(ctx);
    for (i, row) in d.mass_matrix.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            if depends(x, &flags, true) {
                return Err(CheckFailed(format!("M[{i}][{j}] depends on rates")));
            }
        }
    }
    for (i, k) in d.gyroscopic.iter().enumerate() {
        if depends(k, &flags, false) {
            return Err(CheckFailed(format!("k[{i}] depends on accelerations")));
        }
    }
    for (i, g) in d.generalized_forces.iter().enumerate() {
        if depends(g, &flags, false) {
            return Err(CheckFailed(format!("g[{i}] depends on accelerations")));
        }
    }
    let mut random = Sequence(0x6d61_676c_6576);
    for round in 0..3 {
        let draw = |count: usize, scale: f64, random: &mut Sequence| -> Vec<f64> {
            (0..count).map(|_| scale * random.next()).collect()
        };
        let (q, qd, qdd) =
            (draw(n, 1.0, &mut random), draw(n, 1.0, &mut random), draw(n, 1.0, &mut random));
        let forces = draw(3 * d.positions.len(), 10.0, &mut random);
        let first_moment = draw(3, 2.0, &mut random);
        let input = move |rates_on: bool| {
            let (q, qd, qdd, forces, h) =
                (q.clone(), qd.clone(), qdd.clone(), forces.clone(), first_moment.clone());
            Box::new(move |s: Symbol| -> (f64, f64) {
                let rate = |i: u8| if rates_on { qd[i as usize] } else { 0.0 };
                let acceleration = |i: u8| if rates_on { qdd[i as usize] } else { 0.0 };
                match s {
                    Symbol::Coordinate(i) => (q[i as usize], rate(i)),
                    Symbol::Sin(i) => (q[i as usize].sin(), q[i as usize].cos() * rate(i)),
                    Symbol::Cos(i) => (q[i as usize].cos(), -q[i as usize].sin() * rate(i)),
                    Symbol::Rate(i) => (rate(i), acceleration(i)),
                    Symbol::Acceleration(i) => (acceleration(i), 0.0),
                    Symbol::Mass => (40.0, 0.0),
                    Symbol::FirstMoment(i) => (h[i as usize], 0.0),
                    Symbol::Inertia(k) => ([9.0, 10.0, 12.0, 0.5, -0.3, 0.2][k as usize], 0.0),
                    Symbol::Force(p, a) => (forces[3 * p as usize + a as usize], 0.0),
                    Symbol::Gravity => (9.81, 0.0),
                    Symbol::Aux(_) => unreachable!("named intermediates come from the context"),
                }
            }) as Box<dyn Fn(Symbol) -> (f64, f64)>
        };
        let at_rest = Duals::new(ctx, input(false));
        for (i, k) in d.gyroscopic.iter().enumerate() {
            let v = at_rest.value(k);
            if v.abs() > 1e-9 {
                return Err(CheckFailed(format!("k[{i}] is {v:e} at Yd = 0 (state {round})")));
            }
        }
        let moving = Duals::new(ctx, input(true));
        let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-9 * (1.0 + scale);
        for (p, (position, velocity)) in d.positions.iter().zip(&d.velocities).enumerate() {
            for a in 0..3 {
                let (_, from_position) = moving.eval(&position[a]);
                let v = moving.value(&velocity[a]);
                if !close(from_position, v, v.abs()) {
                    return Err(CheckFailed(format!(
                        "velocity of point {p} is not the derivative of its position (axis {a}, \
                         state {round}: {v} against {from_position})"
                    )));
                }
            }
        }
        let rate = |i: usize| moving.value(&sym(Symbol::Rate(i as u8)));
        let (mut power_k, mut half_mdot, mut scale) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let k = moving.value(&d.gyroscopic[i]);
            power_k += rate(i) * k;
            scale += (rate(i) * k).abs();
            for j in 0..n {
                let (_, m_dot) = moving.eval(&d.mass_matrix[i][j]);
                let term = 0.5 * rate(i) * m_dot * rate(j);
                half_mdot += term;
                scale += term.abs();
            }
        }
        if !close(power_k, half_mdot, scale) {
            return Err(CheckFailed(format!(
                "Yd^T k = {power_k} is not 1/2 Yd^T M' Yd = {half_mdot} (state {round})"
            )));
        }
        let power_g: f64 = (0..n).map(|i| rate(i) * moving.value(&d.generalized_forces[i])).sum();
        let mut power = 0.0;
        let mut scale = power_g.abs();
        for (p, velocity) in d.velocities.iter().enumerate() {
            let rotation = &extras.rotations[extras.point_bodies[p]];
            for a in 0..3 {
                let force: f64 = (0..3)
                    .map(|k| {
                        moving.value(&rotation[a][k])
                            * moving.value(&sym(Symbol::Force(p as u16, k as u8)))
                    })
                    .sum();
                let term = moving.value(&velocity[a]) * force;
                power += term;
                scale += term.abs();
            }
        }
        for height in &extras.height_moments {
            let term = -9.81 * moving.eval(height).1;
            power += term;
            scale += term.abs();
        }
        for (c, stiffness, damping, rest) in &extras.joints {
            let (q, qd) = moving.eval(&sym(Symbol::Coordinate(*c)));
            let term = -moving.value(stiffness) * (q - moving.value(rest)) * qd
                - moving.value(damping) * qd * qd;
            power += term;
            scale += term.abs();
        }
        if !close(power_g, power, scale) {
            return Err(CheckFailed(format!(
                "Yd^T g = {power_g} is not the power of the applied forces, {power} (state {round})"
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of `links` revolute links hung below the vehicle, each axis a different skewed
    /// direction and each link's mass centre and inertia off its axes (no product of rotations
    /// simplifies), with a support magnet on the last link.
    fn skewed_chain(links: usize) -> Geometry {
        let bodies: Vec<String> = (0..links)
            .map(|i| {
                let k = i as f64;
                let axis = [0.3 * (k + 1.0).sin(), 0.4 * (k + 2.0).cos(), 1.0];
                let length = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
                let [ax, ay, az] = axis.map(|a| a / length);
                format!(
                    r#"{{ "name": "link{i}", "parent": {parent}, "mass": {m},
                         "center_of_mass": [0.05, {c}, -0.1],
                         "inertia": [[0.02, 0.001, 0.0], [0.001, 0.03, 0.002], [0.0, 0.002, 0.025]],
                         "joint": {{ "type": "revolute", "axis": [{ax}, {ay}, {az}],
                                    "position": [0.1, 0.02, -0.2] }} }}"#,
                    parent = if i == 0 {
                        "\"vehicle\"".to_string()
                    } else {
                        format!("\"link{}\"", i - 1)
                    },
                    m = 1.0 + 0.1 * k,
                    c = 0.01 * k,
                )
            })
            .collect();
        let text = format!(
            r#"{{ "name": "chain", "vehicle": {{ "mass": 20.0,
                   "inertia": [[1.0, 0, 0], [0, 2.0, 0], [0, 0, 2.5]] }},
                 "bodies": [{}],
                 "points": [ {{ "name": "tip", "kind": "support_magnet", "body": "link{}",
                               "position": [0.0, 0.1, -0.1] }} ] }}"#,
            bodies.join(","),
            links - 1
        );
        Geometry::parse("chain.json".as_ref(), &text).unwrap()
    }

    /// A tree with a branch below the vehicle's first child, a prismatic joint along a skewed
    /// axis under a turned and offset parent, a fixed body and a second branch on the vehicle.
    fn branched_tree() -> Geometry {
        let inertia =
            r#""inertia": [[0.02, 0.001, 0.0], [0.001, 0.03, 0.002], [0.0, 0.002, 0.025]]"#;
        let text = format!(
            r#"{{ "name": "branched", "vehicle": {{ "mass": 20.0,
                   "inertia": [[1.0, 0, 0], [0, 2.0, 0], [0, 0, 2.5]] }},
                 "bodies": [
                   {{ "name": "arm", "parent": "vehicle", "mass": 2.0,
                      "center_of_mass": [0.1, 0.02, -0.05], {inertia},
                      "joint": {{ "type": "revolute", "axis": [0.6, 0.0, 0.8],
                                 "position": [0.2, 0.1, -0.1] }} }},
                   {{ "name": "slide", "parent": "arm", "mass": 1.0,
                      "center_of_mass": [0.0, 0.03, 0.01], {inertia},
                      "joint": {{ "type": "prismatic", "axis": [0.0, 0.6, 0.8],
                                 "position": [0.3, -0.05, 0.02] }} }},
                   {{ "name": "bracket", "parent": "arm", "mass": 0.5,
                      "center_of_mass": [0.02, 0.0, 0.0], {inertia},
                      "joint": {{ "type": "fixed", "position": [-0.1, 0.0, 0.05] }} }},
                   {{ "name": "wing", "parent": "bracket", "mass": 0.7,
                      "center_of_mass": [0.0, 0.05, 0.0], {inertia},
                      "joint": {{ "type": "revolute", "axis": [0.0, 0.8, 0.6],
                                 "position": [0.0, 0.1, 0.0] }} }},
                   {{ "name": "leg", "parent": "vehicle", "mass": 1.5,
                      "center_of_mass": [0.0, 0.0, -0.1], {inertia},
                      "joint": {{ "type": "revolute", "axis": [1.0, 0.0, 0.0],
                                 "position": [-0.3, 0.0, -0.1] }} }} ],
                 "points": [ {{ "name": "tip", "kind": "support_magnet", "body": "wing",
                               "position": [0.0, 0.1, -0.1] }} ] }}"#
        );
        Geometry::parse("branched.json".as_ref(), &text).unwrap()
    }

    /// M and, as a last row, k of `d` at a pseudo-random state (the same for the same seed).
    fn equations_at(d: &Derivation, seed: u64) -> Vec<Vec<f64>> {
        let mut random = Sequence(seed);
        let q: Vec<f64> = (0..d.coordinate_count).map(|_| random.next()).collect();
        let qd: Vec<f64> = (0..d.coordinate_count).map(|_| random.next()).collect();
        let h: Vec<f64> = (0..3).map(|_| 0.2 * random.next()).collect();
        let input = Box::new(move |s: Symbol| -> (f64, f64) {
            let v = match s {
                Symbol::Coordinate(i) => q[i as usize],
                Symbol::Rate(i) => qd[i as usize],
                Symbol::Sin(i) => q[i as usize].sin(),
                Symbol::Cos(i) => q[i as usize].cos(),
                Symbol::Mass => 40.0,
                Symbol::FirstMoment(i) => h[i as usize],
                Symbol::Inertia(k) => [9.0, 10.0, 12.0, 0.5, -0.3, 0.2][k as usize],
                Symbol::Gravity => 9.81,
                _ => 0.0,
            };
            (v, 0.0)
        });
        let values = Duals::new(&d.context, input);
        let rows = d.mass_matrix.iter().chain(std::iter::once(&d.gyroscopic));
        rows.map(|row| row.iter().map(|m| values.value(m)).collect()).collect()
    }

    fn largest_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> (f64, f64) {
        let entries = a.iter().flatten().zip(b.iter().flatten());
        entries.fold((0.0f64, 0.0f64), |(d, m), (x, y)| (d.max((x - y).abs()), m.max(x.abs())))
    }

    #[test]
    fn both_forms_of_the_equations_agree_and_the_cheaper_is_kept() {
        let sprung = Geometry::read(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../geometry/sprung-conveyor.json"),
        )
        .unwrap();
        for (name, geometry) in [
            ("chain of 1", skewed_chain(1)),
            ("chain of 3", skewed_chain(3)),
            ("chain of 8", skewed_chain(8)),
            ("branched tree", branched_tree()),
            ("sprung conveyor", sprung),
        ] {
            let carried = derive_tree_with(&geometry, MassForm::Carried).unwrap();
            let vehicle = derive_tree_with(&geometry, MassForm::VehicleAxes).unwrap();
            for seed in [1, 2, 3] {
                let (a, b) = (equations_at(&carried, seed), equations_at(&vehicle, seed));
                let n = carried.coordinate_count;
                let (difference, largest) = largest_difference(&a[..n], &b[..n]);
                assert!(difference < 1e-12 * largest, "{name}: M {difference:e} of {largest:e}");
                // The joints' block too, not only the vehicle's mass.
                let joints =
                    a[6..n].iter().map(|row| row[6..].iter().fold(0.0f64, |m, x| m.max(x.abs())));
                assert!(joints.fold(0.0, f64::max) > 1e-3, "{name}: the joints' M is zero");
                let (difference, largest) = largest_difference(&a[n..], &b[n..]);
                assert!(difference < 1e-12 * largest, "{name}: k {difference:e} of {largest:e}");
                assert!(largest > 1e-2, "{name}: k is {largest:e} at most");
            }
            let cost = |d: &Derivation| {
                crate::vehicle::program(d, crate::vehicle::Selection::EQUATIONS)
                    .counts()
                    .operations()
            };
            let (c, v) = (cost(&carried), cost(&vehicle));
            let kept = cost(&derive_tree(&geometry).unwrap());
            assert_eq!(kept, c.min(v), "{name}: carried {c}, vehicle axes {v}");
            eprintln!("{name}: carried {c}, vehicle axes {v} operations");
            if name == "chain of 8" {
                assert!(v < c, "{name}: carried {c}, vehicle axes {v}");
            }
        }
    }
}
