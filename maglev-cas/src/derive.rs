//! The derivation: Newton-Euler equations of a rigid body projected onto the generalised
//! coordinates with Jacobians (Popp and Schiehlen, the paper's ref. \[3\]), giving the terms of
//! eq. 2, M(Y) Ydd + k(Y, Yd) = g(Y, Yd), and the inertial kinematics of every point.
//!
//! Reference point is O, the unloaded vehicle's mass centre, so a load moves the mass centre
//! away from O: the first moment h appears in M and k and the ten inertial parameters
//! (m, h, I_O) stay run-time inputs. With Y = \[r; q\], q = (alpha, beta, gamma):
//!
//! ```text
//! R = Rz(gamma) Ry(beta) Rx(alpha)            omega_B = vee(R^T R'),  omega_I = vee(R' R^T)
//! H = d omega_B / d q',  G = d omega_I / d q'  (angular-velocity Jacobians)
//! momentum:   m r'' + omega_I' x (R h) + omega_I x (omega_I x R h)          = F_I
//! moment (O): I_O omega_B' + omega_B x I_O omega_B + h x (R^T r'')         = M_B
//! projection: rows 1-3 = momentum equation, rows 4-6 = H^T (moment equation)
//! M = d(rows)/d Ydd,   k = rows at Ydd = 0
//! g_j = d P / d Yd_j,  P = r' . (R F_total - m g0 e_z) + omega_B . (M_total - g0 h x R^T e_z)
//! ```
//!
//! where F_total and M_total = sum p_i x F_i are the body-frame resultant force and moment
//! about O of the point forces (the virtual power of a body-frame force F at p is
//! (r' + R (omega_B x p)) . R F = r' . R F + omega_B . (p x F), since R^T R = E).
//! Intermediate vectors are named (see [`Context::define`]) so that expansion does not
//! multiply them out.

use std::fmt;

use crate::coef::Coef;
use crate::cse::{HashMap, HashSet};
use crate::diff::{Partial, TimeDerivative};
use crate::expr::{inertia_index, Context, Expander, Expr, Symbol};
use crate::simplify::small_angle;
use maglev_geometry::Geometry;

/// A 3-vector of expressions.
pub type Vec3 = [Expr; 3];

/// Result of the derivation, all in terms of the symbols of [`Symbol`] and named
/// intermediates in `context`.
#[derive(Clone, Debug)]
pub struct Derivation {
    /// Named intermediate quantities.
    pub context: Context,
    /// Number of coordinates: 6, plus one per joint that moves for a tree.
    pub coordinate_count: usize,
    /// M(Y), `coordinate_count` rows of `coordinate_count` entries (for a single body the
    /// lower triangle is derived independently of the upper one, and the self-check compares
    /// them).
    pub mass_matrix: Vec<Vec<Expr>>,
    /// k(Y, Yd).
    pub gyroscopic: Vec<Expr>,
    /// g(Y, Yd): gravity, the point forces [`Symbol::Force`] and the joints' springs and
    /// dampers.
    pub generalized_forces: Vec<Expr>,
    /// Inertial position of every point, in geometry order.
    pub positions: Vec<Vec3>,
    /// Inertial velocity of every point.
    pub velocities: Vec<Vec3>,
    /// For a tree, what its numerical self-checks need besides the above (the bodies'
    /// rotations, heights and joints).
    pub(crate) tree: Option<std::sync::Arc<crate::tree::TreeExtras>>,
}

/// A failed self-check of the derivation (a bug in the CAS or the derivation, never an
/// input error).
#[derive(Clone, Debug, PartialEq)]
pub struct CheckFailed(pub String);

impl fmt::Display for CheckFailed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "derivation self-check failed: {}", self.0)
    }
}

impl std::error::Error for CheckFailed {}

pub(crate) fn sym(s: Symbol) -> Expr {
    Expr::symbol(s)
}

pub(crate) fn cross(a: &Vec3, b: &Vec3) -> Vec3 {
    [
        a[1].mul(&b[2]).sub(&a[2].mul(&b[1])),
        a[2].mul(&b[0]).sub(&a[0].mul(&b[2])),
        a[0].mul(&b[1]).sub(&a[1].mul(&b[0])),
    ]
}

pub(crate) fn dot(a: &Vec3, b: &Vec3) -> Expr {
    a[0].mul(&b[0]).add(&a[1].mul(&b[1])).add(&a[2].mul(&b[2]))
}

pub(crate) fn add3(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0].add(&b[0]), a[1].add(&b[1]), a[2].add(&b[2])]
}

pub(crate) type Mat3 = [[Expr; 3]; 3];

pub(crate) fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| (0..3).fold(Expr::zero(), |acc, k| acc.add(&a[i][k].mul(&b[k][j]))))
    })
}

pub(crate) fn mat_vec(a: &Mat3, v: &Vec3) -> Vec3 {
    std::array::from_fn(|i| (0..3).fold(Expr::zero(), |acc, k| acc.add(&a[i][k].mul(&v[k]))))
}

pub(crate) fn transpose(a: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i].clone()))
}

/// Elementary rotation about axis `axis` by coordinate `q`.
fn rotation(axis: usize, q: u8) -> Mat3 {
    let (s, c) = (sym(Symbol::Sin(q)), sym(Symbol::Cos(q)));
    let (one, zero) = (Expr::int(1), Expr::zero());
    match axis {
        0 => [[one, zero.clone(), zero.clone()], [zero.clone(), c.clone(), s.neg()], [zero, s, c]],
        1 => [
            [c.clone(), zero.clone(), s.clone()],
            [zero.clone(), one, zero.clone()],
            [s.neg(), zero, c],
        ],
        _ => [[c.clone(), s.neg(), zero.clone()], [s, c, zero.clone()], [zero.clone(), zero, one]],
    }
}

/// vee of a skew matrix: (W32, W13, W21).
fn vee(w: &Mat3) -> Vec3 {
    [w[2][1].clone(), w[0][2].clone(), w[1][0].clone()]
}

fn check_skew(w: &Mat3, what: &str) -> Result<(), CheckFailed> {
    for i in 0..3 {
        for j in 0..3 {
            if !w[i][j].add(&w[j][i]).is_zero() {
                return Err(CheckFailed(format!("{what} is not skew-symmetric at ({i}, {j})")));
            }
        }
    }
    Ok(())
}

pub(crate) fn define3(ctx: &mut Context, name: &str, v: Vec3) -> Vec3 {
    let [a, b, c] = v;
    [
        ctx.define(format!("{name}_1"), a),
        ctx.define(format!("{name}_2"), b),
        ctx.define(format!("{name}_3"), c),
    ]
}

pub(crate) fn without_accelerations(e: &Expr) -> Expr {
    e.substitute(&|s| matches!(s, Symbol::Acceleration(_)).then(Expr::zero))
}

/// The vehicle's attitude and its rates, shared by the single-body and the tree derivation:
/// R(q), the angular velocities (named), their Jacobians H = d omega_B / d q' and
/// G = d omega_I / d q', and the rate-dependent parts of the angular accelerations (named).
#[derive(Clone)]
pub(crate) struct Attitude {
    pub rotation: Mat3,
    pub h_jac: Mat3,
    pub g_jac: Mat3,
    pub omega_b: Vec3,
    pub omega_i: Vec3,
    pub alpha_b_bias: Vec3,
    pub alpha_i_bias: Vec3,
}

/// Derives [`Attitude`] by differentiating R, checking R^T R = E and the skew symmetry of
/// R^T R' and R' R^T on the way.
pub(crate) fn attitude(ctx: &mut Context) -> Result<Attitude, CheckFailed> {
    // Kinematics of the rotation, by differentiation.
    let rotation_matrix = mat_mul(&mat_mul(&rotation(2, 5), &rotation(1, 4)), &rotation(0, 3));
    let mut d_dt = TimeDerivative::new(ctx);
    let rotation_rate: Mat3 =
        std::array::from_fn(|i| std::array::from_fn(|j| d_dt.of(&rotation_matrix[i][j])));
    let rt = transpose(&rotation_matrix);
    let check_orthogonal = mat_mul(&rt, &rotation_matrix);
    for (i, row) in check_orthogonal.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            if *x != Expr::int(i64::from(i == j)) {
                return Err(CheckFailed("R^T R is not the identity".into()));
            }
        }
    }
    let body_spin = mat_mul(&rt, &rotation_rate);
    check_skew(&body_spin, "R^T R'")?;
    let inertial_spin = mat_mul(&rotation_rate, &rt);
    check_skew(&inertial_spin, "R' R^T")?;

    let omega_b = define3(ctx, "omega_b", vee(&body_spin));
    let omega_i = define3(ctx, "omega_i", vee(&inertial_spin));
    // Jacobians of the angular velocities with respect to the angle rates.
    let mut d_drate: [Partial; 3] =
        std::array::from_fn(|j| Partial::new(ctx, Symbol::Rate(3 + j as u8)));
    let h_jac: Mat3 = std::array::from_fn(|k| std::array::from_fn(|j| d_drate[j].of(&omega_b[k])));
    let g_jac: Mat3 = std::array::from_fn(|k| std::array::from_fn(|j| d_drate[j].of(&omega_i[k])));
    // Velocity-dependent part of the angular accelerations (omega' at Ydd = 0).
    let bias = |ctx: &Context, w: &Vec3| -> Vec3 {
        let mut d_dt = TimeDerivative::new(ctx);
        std::array::from_fn(|k| without_accelerations(&d_dt.of(&w[k])))
    };
    let alpha_b_bias = bias(ctx, &omega_b);
    let alpha_b_bias = define3(ctx, "alpha_b_bias", alpha_b_bias);
    let alpha_i_bias = bias(ctx, &omega_i);
    let alpha_i_bias = define3(ctx, "alpha_i_bias", alpha_i_bias);
    Ok(Attitude {
        rotation: rotation_matrix,
        h_jac,
        g_jac,
        omega_b,
        omega_i,
        alpha_b_bias,
        alpha_i_bias,
    })
}

/// Derives M, k, g and the point kinematics for a geometry, and checks the result.
pub fn derive(geometry: &Geometry) -> Result<Derivation, CheckFailed> {
    if geometry.is_multibody() {
        return crate::tree::derive_tree(geometry);
    }
    let mut ctx = Context::new();
    let rates: Vec3 = std::array::from_fn(|i| sym(Symbol::Rate(i as u8)));
    let position: Vec3 = std::array::from_fn(|i| sym(Symbol::Coordinate(i as u8)));

    let attitude = attitude(&mut ctx)?;
    let rotation_matrix = attitude.rotation.clone();
    let omega_i = attitude.omega_i.clone();
    let omega_b = attitude.omega_b.clone();
    let rt = transpose(&rotation_matrix);

    // Inertial parameters (run-time symbols).
    let mass = sym(Symbol::Mass);
    let first_moment: Vec3 = std::array::from_fn(|i| sym(Symbol::FirstMoment(i as u8)));
    let inertia: Mat3 =
        std::array::from_fn(|i| std::array::from_fn(|j| sym(Symbol::Inertia(inertia_index(i, j)))));
    let rows = rigid_body_rows(&mut ctx, &attitude, &mass, &first_moment, &inertia, "");
    let mut d_dacc: [Partial; 6] =
        std::array::from_fn(|j| Partial::new(&ctx, Symbol::Acceleration(j as u8)));
    let mass_matrix: Vec<Vec<Expr>> =
        (0..6).map(|i| (0..6).map(|j| d_dacc[j].of(&rows[i])).collect()).collect();
    let gyroscopic: Vec<Expr> = rows.iter().map(without_accelerations).collect();

    // Generalised forces from the virtual power of gravity and the point forces.
    let n = geometry.points().len();
    let force = |p: usize, a: usize| sym(Symbol::Force(p as u16, a as u8));
    // Sums over all points at once (one sort), so that the derivation stays linear in them.
    let forces: Vec<Vec3> = (0..n).map(|p| std::array::from_fn(|a| force(p, a))).collect();
    let total_force: Vec3 = std::array::from_fn(|a| Expr::sum(forces.iter().map(|f| &f[a])));
    let total_force = define3(&mut ctx, "force_b", total_force);
    let moments: Vec<Vec3> = geometry
        .points()
        .iter()
        .zip(&forces)
        .map(|(point, f)| cross(&constant_vector(point.position), f))
        .collect();
    let total_moment: Vec3 = std::array::from_fn(|a| Expr::sum(moments.iter().map(|m| &m[a])));
    let total_moment = define3(&mut ctx, "moment_b", total_moment);
    let gravity = sym(Symbol::Gravity);
    let vertical_in_body: Vec3 = std::array::from_fn(|k| rt[k][2].clone());
    let mut applied_force = mat_vec(&rotation_matrix, &total_force);
    applied_force[2] = applied_force[2].sub(&mass.mul(&gravity));
    let gravity_moment = cross(&first_moment, &vertical_in_body);
    let applied_moment: Vec3 =
        std::array::from_fn(|k| total_moment[k].sub(&gravity.mul(&gravity_moment[k])));
    let power = dot(&rates, &applied_force).add(&dot(&omega_b, &applied_moment));
    let generalized_forces: Vec<Expr> =
        (0..6).map(|j| Partial::new(&ctx, Symbol::Rate(j as u8)).of(&power)).collect();

    // Point kinematics: r + R p and r' + omega_I x (R p).
    let mut positions = Vec::with_capacity(n);
    let mut velocities = Vec::with_capacity(n);
    // Points at the same place share their arm, found by the position's bits (+ 0.0 makes
    // -0 and 0 one place, as `==` does; a search through the arms made a geometry of 65 535
    // points take minutes).
    let mut arms: HashMap<[u64; 3], Vec3> = HashMap::default();
    for point in geometry.points() {
        let place = point.position.map(|x| (x + 0.0).to_bits());
        let arm = match arms.get(&place) {
            Some(a) => a.clone(),
            None => {
                let a = mat_vec(&rotation_matrix, &constant_vector(point.position));
                let a = define3(&mut ctx, &format!("arm_{}", point.name), a);
                arms.insert(place, a.clone());
                a
            }
        };
        positions.push(add3(&position, &arm));
        velocities.push(add3(&rates, &cross(&omega_i, &arm)));
    }

    let mut d = Derivation {
        context: ctx,
        coordinate_count: 6,
        mass_matrix,
        gyroscopic,
        generalized_forces,
        positions,
        velocities,
        tree: None,
    };
    check(&d)?;
    apply_small_angle(&mut d, geometry);
    Ok(d)
}

/// The six rows of eq. 2 of one rigid body about O, with the accelerations as symbols: the
/// momentum equation in the inertial frame, and H^T times the moment equation about O (body
/// frame). M is their derivative by the accelerations, k their value at Ydd = 0. `name`
/// prefixes the named intermediates.
pub(crate) fn rigid_body_rows(
    ctx: &mut Context,
    attitude: &Attitude,
    mass: &Expr,
    first_moment: &Vec3,
    inertia: &Mat3,
    name: &str,
) -> [Expr; 6] {
    let Attitude {
        rotation: rotation_matrix,
        h_jac,
        g_jac,
        omega_b,
        omega_i,
        alpha_b_bias,
        alpha_i_bias,
    } = attitude;
    let accelerations: Vec3 = std::array::from_fn(|i| sym(Symbol::Acceleration(i as u8)));
    let rt = transpose(rotation_matrix);
    let angle_acc: Vec3 = std::array::from_fn(|j| sym(Symbol::Acceleration(3 + j as u8)));
    let alpha_i = add3(&mat_vec(g_jac, &angle_acc), alpha_i_bias);

    // Momentum equation (inertial frame).
    let moment_arm = define3(ctx, &format!("{name}h_i"), mat_vec(rotation_matrix, first_moment));
    let arm_rate = define3(ctx, &format!("{name}h_i_rate"), cross(omega_i, &moment_arm));
    let mut momentum_rate = cross(&alpha_i, &moment_arm);
    momentum_rate = add3(&momentum_rate, &cross(omega_i, &arm_rate));
    for k in 0..3 {
        momentum_rate[k] = momentum_rate[k].add(&mass.mul(&accelerations[k]));
    }

    // Moment equation about O (body frame).
    // I_O omega_B' = (I_O H) q'' + (I_O alpha_bias + omega_B x I_O omega_B): the inertia
    // times the angular-velocity Jacobian, and the velocity-dependent part, are named so that
    // the projection with H^T does not multiply them out.
    let spin_momentum = define3(ctx, &format!("{name}i_omega"), mat_vec(inertia, omega_b));
    let inertia_jacobian = mat_mul(inertia, h_jac);
    let inertia_jacobian: Mat3 = std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            ctx.define(format!("{name}i_h_{}{}", i + 1, j + 1), inertia_jacobian[i][j].clone())
        })
    });
    let moment_bias = add3(&mat_vec(inertia, alpha_b_bias), &cross(omega_b, &spin_momentum));
    let moment_bias = define3(ctx, &format!("{name}moment_bias"), moment_bias);
    let body_acceleration = mat_vec(&rt, &accelerations);
    let moment_rate = add3(
        &add3(&mat_vec(&inertia_jacobian, &angle_acc), &moment_bias),
        &cross(first_moment, &body_acceleration),
    );

    // Projection with the Jacobians: d v_O / d Yd selects rows 1-3, d omega_B / d q' = H.
    std::array::from_fn(|j| {
        if j < 3 {
            momentum_rate[j].clone()
        } else {
            (0..3).fold(Expr::zero(), |acc, k| acc.add(&h_jac[k][j - 3].mul(&moment_rate[k])))
        }
    })
}

/// The paper's small-angle approximation (III.A) of alpha and beta, if the geometry asks for
/// it, applied to every expression of a checked derivation.
pub(crate) fn apply_small_angle(d: &mut Derivation, geometry: &Geometry) {
    if geometry.options().small_angle {
        let approx = |e: &Expr| small_angle(e, &[3, 4]);
        d.context.map_definitions(approx);
        for row in &mut d.mass_matrix {
            for x in row.iter_mut() {
                *x = approx(x);
            }
        }
        for x in d.gyroscopic.iter_mut().chain(d.generalized_forces.iter_mut()) {
            *x = approx(x);
        }
        for v in d.positions.iter_mut().chain(d.velocities.iter_mut()) {
            for x in v.iter_mut() {
                *x = approx(x);
            }
        }
    }
}

pub(crate) fn constant_vector(p: [f64; 3]) -> Vec3 {
    // Geometry values were validated finite, so the exact conversion cannot fail.
    std::array::from_fn(|i| Expr::constant(Coef::from_f64(p[i]).unwrap_or_else(Coef::zero)))
}

/// The generator's checks of its own result (issue: M symmetric and free of rates; k free of
/// accelerations; k = 0 at Yd = 0; point velocities are the time derivatives of the point
/// positions). Runs on the exact (not small-angle) result. A tree's are numerical (module
/// `tree`).
pub fn check(d: &Derivation) -> Result<(), CheckFailed> {
    if let Some(extras) = &d.tree {
        return crate::tree::check_tree(d, extras);
    }
    let ctx = &d.context;
    let mut expander = Expander::new(ctx);
    let expanded_m: Vec<Vec<Expr>> =
        d.mass_matrix.iter().map(|row| row.iter().map(|x| expander.expand(x)).collect()).collect();
    let n = d.coordinate_count;
    for i in 0..n {
        for j in 0..n {
            let x = &expanded_m[i][j];
            if x.contains(|s| matches!(s, Symbol::Rate(_) | Symbol::Acceleration(_))) {
                return Err(CheckFailed(format!("M[{i}][{j}] depends on rates")));
            }
            if j > i && *x != expanded_m[j][i] {
                return Err(CheckFailed(format!("M is not symmetric at ({i}, {j})")));
            }
        }
    }
    for (i, k) in d.gyroscopic.iter().enumerate() {
        let k = expander.expand(k);
        if k.contains(|s| matches!(s, Symbol::Acceleration(_))) {
            return Err(CheckFailed(format!("k[{i}] depends on accelerations")));
        }
        if !k.substitute(&|s| matches!(s, Symbol::Rate(_)).then(Expr::zero)).is_zero() {
            return Err(CheckFailed(format!("k[{i}] is not zero at Yd = 0")));
        }
    }
    let mut d_dt = TimeDerivative::new(ctx);
    let mut checked: HashSet<(&Vec3, &Vec3)> = HashSet::default();
    for (p, (pos, vel)) in d.positions.iter().zip(&d.velocities).enumerate() {
        // Points at the same place have the same kinematics: check it once.
        if !checked.insert((pos, vel)) {
            continue;
        }
        for k in 0..3 {
            let from_derivative = expander.expand(&d_dt.of(&pos[k]));
            if from_derivative != expander.expand(&vel[k]) {
                return Err(CheckFailed(format!(
                    "velocity of point {p} is not the derivative of its position (axis {k})"
                )));
            }
        }
    }
    Ok(())
}
