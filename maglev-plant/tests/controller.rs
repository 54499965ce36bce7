//! Tests of the levitation controller (paper III.C, Fig. 7) against a small analytic test
//! magnet: the design's poles are checked by a finite-difference linearisation of the full
//! nonlinear 1-DOF plant (eqs. 3, 4) with the continuous control law, which shares no code with
//! the design; the discrete controller is run against a simulated 1-DOF plant.

use maglev_plant::{
    control::design, control::ControllerDesign, control::ControllerSettings, control::DesignSpec,
    control::LevitationController, control::Limit, control::PlantParameters,
};
use maglev_plant::{
    magnet::MagnetInput, magnet::MagnetModel, magnet::MagnetOutput, magnet::OutOfRange,
};
use nalgebra::{Complex, DMatrix};

const MU0: f64 = 1.256_637_062_12e-6;

/// One magnetic loop: coil mmf theta and a permanent magnet (mmf theta_pm, internal reluctance
/// r_pm) in series with two air gaps of area `area` each:
/// Phi = (theta + theta_pm) / (r_pm + 2 delta / (mu0 area)). Co-energy
/// W' = (theta + theta_pm)^2 / (2 (r_pm + R_g)), lift (attracting, toward smaller gaps)
/// F = -dW'/ddelta = Phi^2 / (mu0 area), psi = N dW'/dtheta = N Phi. Reciprocity
/// N dF/dtheta = -dpsi/ddelta holds exactly. With theta_pm = r_pm = 0 it is the analytic
/// electromagnet of eqs. 5/6 at eps = 0 (F = mu0 a l theta^2 / (4 delta^2)).
#[derive(Debug, Clone, Copy)]
struct TestMagnet {
    turns: f64,
    resistance: f64,
    area: f64,
    theta_pm: f64,
    r_pm: f64,
}

impl TestMagnet {
    /// The hybrid magnet of the default design without iron and leakage (pole 20 mm x 60 mm,
    /// NdFeB Br = 1.2 T, mu_rec = 1.05, 3.6 mm; N = 600, R = 6.5 ohm).
    fn hybrid() -> Self {
        let area = 0.02 * 0.06;
        let (br, mu_rec, h_m) = (1.2, 1.05, 3.6e-3);
        TestMagnet {
            turns: 600.0,
            resistance: 6.5,
            area,
            theta_pm: br * h_m / (MU0 * mu_rec),
            r_pm: h_m / (MU0 * mu_rec * area),
        }
    }

    fn electromagnet() -> Self {
        TestMagnet { theta_pm: 0.0, r_pm: 0.0, ..TestMagnet::hybrid() }
    }

    fn gap_reluctance(&self, gap: f64) -> f64 {
        2.0 * gap / (MU0 * self.area)
    }

    /// The current linkage that gives lift `force` at `gap`, on the positive-flux branch.
    fn current_linkage_for(&self, force: f64, gap: f64) -> f64 {
        (force * MU0 * self.area).sqrt() * (self.r_pm + self.gap_reluctance(gap)) - self.theta_pm
    }

    fn force(&self, theta: f64, gap: f64) -> f64 {
        let phi = (theta + self.theta_pm) / (self.r_pm + self.gap_reluctance(gap));
        phi * phi / (MU0 * self.area)
    }
}

impl MagnetModel for TestMagnet {
    fn evaluate(&self, input: MagnetInput) -> Result<MagnetOutput, OutOfRange> {
        let (theta, gap) = (input.current_linkage, input.air_gap);
        if !(2e-4..=1e-2).contains(&gap) {
            return Err(OutOfRange { input: "air_gap", value: gap, min: 2e-4, max: 1e-2 });
        }
        if !(-2e4..=2e4).contains(&theta) {
            return Err(OutOfRange { input: "current_linkage", value: theta, min: -2e4, max: 2e4 });
        }
        let rt = self.r_pm + self.gap_reluctance(gap);
        let rg_d = 2.0 / (MU0 * self.area);
        let phi = (theta + self.theta_pm) / rt;
        let phi_t = 1.0 / rt;
        let phi_d = -phi * rg_d / rt;
        let k = 1.0 / (MU0 * self.area);
        Ok(MagnetOutput {
            lift_force: k * phi * phi,
            guidance_force: 0.0,
            flux_linkage: self.turns * phi,
            dforce_dcurrent_linkage: 2.0 * k * phi * phi_t,
            dforce_dair_gap: 2.0 * k * phi * phi_d,
            dflux_dcurrent_linkage: self.turns * phi_t,
            dflux_dair_gap: self.turns * phi_d,
            dflux_dlateral_offset: 0.0,
            clamped: false,
            ..MagnetOutput::default()
        })
    }
    fn turns(&self) -> f64 {
        self.turns
    }
    fn resistance(&self) -> f64 {
        self.resistance
    }
}

fn c(re: f64, im: f64) -> Complex<f64> {
    Complex::new(re, im)
}

fn real_poles(ps: &[f64]) -> Vec<Complex<f64>> {
    ps.iter().map(|&p| c(p, 0.0)).collect()
}

fn spec(set_point: f64, poles: Vec<Complex<f64>>) -> DesignSpec {
    DesignSpec { set_point, poles, integral_time: 1.0 }
}

/// Right-hand side of the full nonlinear closed loop: eq. 4, eq. 3 solved for theta', the
/// integral element and the continuous control law, written out here from the gains alone.
fn closed_loop_rhs(
    magnet: &TestMagnet,
    plant: &PlantParameters,
    d: &ControllerDesign,
    w: f64,
    z: [f64; 4],
) -> [f64; 4] {
    let [delta, v, theta, x_i] = z;
    let g = &d.gains;
    let u = g.feed_forward + g.k_w * w - g.k_s[0] * delta - g.k_s[1] * v - g.k_s[2] * theta
        + g.k_r * x_i;
    let o = magnet
        .evaluate(MagnetInput { current_linkage: theta, air_gap: delta, lateral_offset: 0.0 })
        .unwrap();
    let acc = (-o.lift_force - plant.normal_force_slope * (plant.normal_force_gap - delta)
        + plant.mass * plant.gravity)
        / plant.mass;
    let theta_dot = (u - magnet.resistance * theta / magnet.turns - o.dflux_dair_gap * v)
        / o.dflux_dcurrent_linkage;
    [v, acc, theta_dot, (w - delta) / g.integral_time]
}

/// Eigenvalues of the finite-difference Jacobian of the closed loop at its equilibrium,
/// computed independently of the design code.
fn finite_difference_poles(
    magnet: &TestMagnet,
    plant: &PlantParameters,
    d: &ControllerDesign,
    set_point: f64,
) -> Vec<Complex<f64>> {
    // Independent equilibrium: the test magnet's closed form for theta0, then the x_I that
    // makes eq. 3 stationary under the control law.
    let theta0 = magnet.current_linkage_for(plant.required_lift(set_point), set_point);
    assert!(
        (theta0 - d.operating_point.current_linkage).abs() < 1e-6 * (1.0 + theta0.abs()),
        "operating point {} vs {theta0}",
        d.operating_point.current_linkage
    );
    let g = &d.gains;
    let u0 = magnet.resistance * theta0 / magnet.turns;
    let x_i0 = (u0 - g.feed_forward - g.k_w * set_point + g.k_s[0] * set_point + g.k_s[2] * theta0)
        / g.k_r;
    // With the feed-forward, the equilibrium has x_I = 0 (to rounding).
    assert!(x_i0.abs() < 1e-9 * set_point, "x_I0 = {x_i0}");
    let z0 = [set_point, 0.0, theta0, x_i0];
    let f0 = closed_loop_rhs(magnet, plant, d, set_point, z0);
    assert!(f0[1].abs() < 1e-9 && f0[2].abs() < 1e-6, "not an equilibrium: {f0:?}");
    let steps = [1e-9, 1e-6, 1e-3, 1e-9];
    let mut jac = DMatrix::<f64>::zeros(4, 4);
    for j in 0..4 {
        let mut zp = z0;
        let mut zm = z0;
        zp[j] += steps[j];
        zm[j] -= steps[j];
        let fp = closed_loop_rhs(magnet, plant, d, set_point, zp);
        let fm = closed_loop_rhs(magnet, plant, d, set_point, zm);
        for i in 0..4 {
            jac[(i, j)] = (fp[i] - fm[i]) / (2.0 * steps[j]);
        }
    }
    // Fixed diagonal similarity to typical magnitudes (1 mm, 0.1 m/s, 1000 A, 10 um) so that
    // the QR iteration sees a well-scaled matrix; eigenvalues are unchanged.
    let s = [1e-3, 1e-1, 1e3, 1e-5];
    let scaled = DMatrix::from_fn(4, 4, |i, j| jac[(i, j)] * s[j] / s[i]);
    scaled.complex_eigenvalues().iter().copied().collect()
}

/// Largest relative distance from each wanted pole to its nearest (unused) computed pole.
fn worst_mismatch(wanted: &[Complex<f64>], got: &[Complex<f64>]) -> f64 {
    assert_eq!(wanted.len(), got.len());
    let mut free = got.to_vec();
    let mut worst: f64 = 0.0;
    for p in wanted {
        let (i, dist) = free
            .iter()
            .enumerate()
            .map(|(i, q)| (i, (q - p).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        free.swap_remove(i);
        worst = worst.max(dist / p.norm());
    }
    worst
}

struct Case {
    name: &'static str,
    magnet: TestMagnet,
    plant: PlantParameters,
    set_point: f64,
    poles: Vec<Complex<f64>>,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "hybrid, 80 kg vehicle, motor normal force, default poles",
            magnet: TestMagnet::hybrid(),
            plant: PlantParameters::quarter_vehicle(80.0),
            set_point: 2.5e-3,
            poles: real_poles(&[-60.0, -120.0, -150.0, -250.0]),
        },
        Case {
            name: "hybrid, 105 kg (loaded), default poles",
            magnet: TestMagnet::hybrid(),
            plant: PlantParameters::quarter_vehicle(105.0),
            set_point: 2.5e-3,
            poles: real_poles(&[-60.0, -120.0, -150.0, -250.0]),
        },
        Case {
            name: "electromagnet, 80 kg, one complex pair",
            magnet: TestMagnet::electromagnet(),
            plant: PlantParameters::quarter_vehicle(80.0),
            set_point: 2.5e-3,
            poles: vec![c(-80.0, 60.0), c(-150.0, 0.0), c(-80.0, -60.0), c(-250.0, 0.0)],
        },
        Case {
            name: "hybrid, 20 kg, no motor, 3 mm, two complex pairs",
            magnet: TestMagnet::hybrid(),
            plant: PlantParameters::without_motor(20.0),
            set_point: 3.0e-3,
            poles: vec![c(-100.0, 80.0), c(-100.0, -80.0), c(-200.0, 150.0), c(-200.0, -150.0)],
        },
        Case {
            name: "electromagnet, 30 kg, 2 mm, slow and fast poles",
            magnet: TestMagnet::electromagnet(),
            plant: PlantParameters::without_motor(30.0),
            set_point: 2.0e-3,
            poles: real_poles(&[-20.0, -90.0, -400.0, -1000.0]),
        },
    ]
}

#[test]
fn finite_difference_linearisation_of_the_closed_loop_has_the_assigned_poles() {
    for case in cases() {
        let d = design(&case.magnet, &case.plant, &spec(case.set_point, case.poles.clone()))
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let fd = finite_difference_poles(&case.magnet, &case.plant, &d, case.set_point);
        let err = worst_mismatch(&case.poles, &fd);
        eprintln!(
            "{}: theta0 {:.2} A, u0 {:.4} V, k_s {:?}, k_r {:.6e}, FD pole error {err:.2e}",
            case.name,
            d.operating_point.current_linkage,
            d.operating_point.voltage,
            d.gains.k_s,
            d.gains.k_r
        );
        assert!(
            err < 1e-4,
            "{}: poles {fd:?}, wanted {:?} (rel. error {err:e})",
            case.name,
            case.poles
        );
        // The design's own eigenvalue check agrees.
        assert!(d.pole_placement_error() < 1e-8, "{}: {}", case.name, d.pole_placement_error());
        assert!(worst_mismatch(&case.poles, &d.closed_loop_poles) < 1e-8, "{}", case.name);
        // The plant alone is unstable (attractive suspension).
        assert!(d.open_loop_poles.iter().any(|p| p.re > 0.0), "{}", case.name);
    }
}

#[test]
fn a_wrong_gain_is_caught_by_the_finite_difference_check() {
    // The check above can fail: perturbing one gain by 1 % moves the poles beyond tolerance.
    let case = &cases()[0];
    let mut d =
        design(&case.magnet, &case.plant, &spec(case.set_point, case.poles.clone())).unwrap();
    d.gains.k_s[1] *= 1.01;
    let fd = finite_difference_poles(&case.magnet, &case.plant, &d, case.set_point);
    assert!(worst_mismatch(&case.poles, &fd) > 1e-3);
}

#[test]
fn complex_pole_pairs_are_placed_with_their_imaginary_parts() {
    let magnet = TestMagnet::hybrid();
    let plant = PlantParameters::quarter_vehicle(80.0);
    let poles = vec![c(-70.0, 120.0), c(-70.0, -120.0), c(-150.0, 0.0), c(-250.0, 0.0)];
    let d = design(&magnet, &plant, &spec(2.5e-3, poles.clone())).unwrap();
    let fd = finite_difference_poles(&magnet, &plant, &d, 2.5e-3);
    let upper = fd.iter().find(|p| p.im > 1.0).expect("a complex pole in the closed loop");
    assert!((upper - c(-70.0, 120.0)).norm() < 1e-4 * 139.0, "{upper}");
    assert!(fd.iter().any(|p| (p - c(-70.0, -120.0)).norm() < 1e-2), "{fd:?}");
    // The reported closed-loop poles carry the pair too.
    let reported: Vec<_> = d.closed_loop_poles.iter().filter(|p| p.im != 0.0).collect();
    assert_eq!(reported.len(), 2, "{:?}", d.closed_loop_poles);
    // A complex pole without its conjugate is refused.
    let bad = vec![c(-70.0, 120.0), c(-70.0, -100.0), c(-150.0, 0.0), c(-250.0, 0.0)];
    let err = design(&magnet, &plant, &spec(2.5e-3, bad)).unwrap_err();
    assert!(err.to_string().contains("conjugate"), "{err}");
}

#[test]
fn design_json_has_the_documented_shape() {
    let magnet = TestMagnet::hybrid();
    let plant = PlantParameters::quarter_vehicle(80.0);
    let d = design(&magnet, &plant, &DesignSpec::default()).unwrap();
    let j = d.to_json();
    eprintln!("{}", serde_json::to_string_pretty(&j).unwrap());
    for key in ["operating_point", "open_loop_poles", "gains", "closed_loop_poles"] {
        assert!(j.get(key).is_some(), "missing {key}");
    }
    let cl = j["closed_loop_poles"].as_array().unwrap();
    assert_eq!(cl.len(), 4);
    assert!(cl.iter().all(|p| p.as_array().unwrap().len() == 2));
    assert_eq!(j["open_loop_poles"].as_array().unwrap().len(), 3);
    assert_eq!(j["gains"]["k_s"].as_array().unwrap().len(), 3);
    assert_eq!(j["gains"]["k_w"], j["gains"]["k_s"][0]);
    // Equilibrium: F(theta0) = m g (delta0 = delta_A, so the normal-force term vanishes).
    let op = &d.operating_point;
    assert!((magnet.force(op.current_linkage, op.air_gap) - 80.0 / 4.0 * 9.81).abs() < 1e-9);
    assert!((op.voltage - 6.5 * op.current_linkage / 600.0).abs() < 1e-12);
    // Sign structure of Fig. 7 with the gap growing downward.
    let g = &d.gains;
    assert!(g.k_s[0] < 0.0 && g.k_s[1] < 0.0 && g.k_s[2] > 0.0 && g.k_r < 0.0, "{g:?}");
}

#[test]
fn operating_point_errors_are_reported() {
    let magnet = TestMagnet::electromagnet();
    // Outside the magnet's gap range.
    let e = design(
        &magnet,
        &PlantParameters::without_motor(20.0),
        &spec(2e-2, DesignSpec::default_poles()),
    )
    .unwrap_err();
    assert!(e.to_string().contains("air_gap"), "{e}");
    // More force than the current-linkage range can give.
    let e =
        design(&magnet, &PlantParameters::without_motor(1e5), &DesignSpec::default()).unwrap_err();
    assert!(e.to_string().contains("no operating point"), "{e}");
}

// ---------------------------------------------------------------------------------------
// The discrete controller against a simulated plant.

/// A 1-DOF plant (eq. 3, 4) with mechanical stops at 1.5 mm and 4.0 mm, integrated by RK4 with
/// `substeps` steps per controller period.
struct Plant {
    magnet: TestMagnet,
    params: PlantParameters,
    delta: f64,
    v: f64,
    theta: f64,
    /// Blocked at the lower stop regardless of forces (for saturation tests).
    blocked: bool,
}

impl Plant {
    fn rhs(&self, z: [f64; 3], u: f64) -> [f64; 3] {
        let [delta, v, theta] = z;
        let o = self
            .magnet
            .evaluate(MagnetInput { current_linkage: theta, air_gap: delta, lateral_offset: 0.0 })
            .unwrap();
        let acc =
            if self.blocked { 0.0 } else { self.params.gap_acceleration(o.lift_force, delta) };
        let v = if self.blocked { 0.0 } else { v };
        let theta_dot =
            (u - self.magnet.resistance * theta / self.magnet.turns - o.dflux_dair_gap * v)
                / o.dflux_dcurrent_linkage;
        [v, acc, theta_dot]
    }

    fn step(&mut self, u: f64, h: f64) {
        let z = [self.delta, self.v, self.theta];
        let add =
            |a: [f64; 3], b: [f64; 3], s: f64| [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];
        let k1 = self.rhs(z, u);
        let k2 = self.rhs(add(z, k1, h / 2.0), u);
        let k3 = self.rhs(add(z, k2, h / 2.0), u);
        let k4 = self.rhs(add(z, k3, h), u);
        for i in 0..3 {
            let dz = h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            match i {
                0 => self.delta += dz,
                1 => self.v += dz,
                _ => self.theta += dz,
            }
        }
        if self.delta >= 4.0e-3 {
            self.delta = 4.0e-3;
            self.v = self.v.min(0.0);
        }
        if self.delta <= 1.5e-3 {
            self.delta = 1.5e-3;
            self.v = self.v.max(0.0);
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    gap: f64,
    theta: f64,
    u: f64,
    integral: f64,
    limit: Limit,
}

struct Run {
    samples: Vec<Sample>,
}

impl Run {
    fn window(&self, t0: f64, t1: f64) -> impl Iterator<Item = &Sample> {
        self.samples.iter().filter(move |s| s.t >= t0 && s.t < t1)
    }
    fn mean_gap(&self, t0: f64, t1: f64) -> f64 {
        let v: Vec<f64> = self.window(t0, t1).map(|s| s.gap).collect();
        v.iter().sum::<f64>() / v.len() as f64
    }
    fn min_gap(&self, t0: f64, t1: f64) -> f64 {
        self.window(t0, t1).map(|s| s.gap).fold(f64::INFINITY, f64::min)
    }
}

struct Scenario {
    magnet: TestMagnet,
    plant: PlantParameters,
    settings: ControllerSettings,
    seed: u64,
    switch_on: f64,
    end: f64,
    /// (time, extra mass per magnet \[kg\])
    load_step: Option<(f64, f64)>,
    blocked: bool,
}

impl Scenario {
    fn new(settings: ControllerSettings, seed: u64, end: f64) -> Self {
        Scenario {
            magnet: TestMagnet::hybrid(),
            plant: PlantParameters::quarter_vehicle(80.0),
            settings,
            seed,
            switch_on: 0.1,
            end,
            load_step: None,
            blocked: false,
        }
    }

    fn run(&self) -> Run {
        let d = design(&self.magnet, &self.plant, &self.settings.design_spec()).unwrap();
        let mut ctl = LevitationController::new(&d, &self.settings, self.seed).unwrap();
        let ts = ctl.sample_period();
        let substeps = 10;
        let mut plant = Plant {
            magnet: self.magnet,
            params: self.plant,
            delta: 4.0e-3,
            v: 0.0,
            theta: 0.0,
            blocked: self.blocked,
        };
        let mut samples = Vec::new();
        let n = (self.end / ts).round() as usize;
        let mut loaded = false;
        for k in 0..n {
            let t = k as f64 * ts;
            if !ctl.is_on() && t >= self.switch_on - 1e-12 {
                ctl.switch_on(t, plant.delta);
            }
            if let Some((tl, dm)) = self.load_step {
                if !loaded && t >= tl - 1e-12 {
                    plant.params.mass += dm;
                    loaded = true;
                }
            }
            let u = ctl.sample(t, plant.delta, plant.theta);
            samples.push(Sample {
                t,
                gap: plant.delta,
                theta: plant.theta,
                u,
                integral: ctl.state().integral,
                limit: ctl.state().limit,
            });
            for _ in 0..substeps {
                plant.step(u, ts / substeps as f64);
            }
        }
        Run { samples }
    }
}

/// Gap statistics of a run with the set point 2.5 mm, switched on at 0.1 s, a quarter of the
/// 25 kg load added at 1.5 s, run to 4 s.
struct LiftReport {
    /// Smallest gap between switch-on and the load step \[m\].
    min_before_load: f64,
    /// Mean gap over [1.2, 1.5) s \[m\].
    settled: f64,
    /// Standard deviation of the gap over [1.2, 1.5) s \[m\].
    jitter: f64,
    /// Largest gap after the load step \[m\].
    dip: f64,
    /// Mean gap over [3.5, 4.0) s \[m\].
    end: f64,
}

fn lift_and_load(settings: ControllerSettings, seed: u64) -> (Run, LiftReport) {
    let mut sc = Scenario::new(settings, seed, 4.0);
    sc.load_step = Some((1.5, 25.0 / 4.0));
    let run = sc.run();
    let settled = run.mean_gap(1.2, 1.5);
    let g: Vec<f64> = run.window(1.2, 1.5).map(|s| s.gap).collect();
    let jitter = (g.iter().map(|x| (x - settled).powi(2)).sum::<f64>() / g.len() as f64).sqrt();
    let rep = LiftReport {
        min_before_load: run.min_gap(0.1, 1.5),
        settled,
        jitter,
        dip: run.window(1.5, 2.0).map(|s| s.gap).fold(0.0, f64::max),
        end: run.mean_gap(3.5, 4.0),
    };
    let max_u = run.samples.iter().map(|s| s.u.abs()).fold(0.0, f64::max);
    eprintln!(
        "seed {seed}: min gap before load {:.5} mm, settled {:.5} mm (jitter {:.3} um rms), \
         load dip {:.5} mm, final {:.5} mm, max |u| {max_u:.2} V",
        rep.min_before_load * 1e3,
        rep.settled * 1e3,
        rep.jitter * 1e6,
        rep.dip * 1e3,
        rep.end * 1e3,
    );
    (run, rep)
}

#[test]
fn lift_off_has_no_overshoot_and_the_integral_removes_a_load_offset() {
    // Noise off: the deterministic response itself.
    let quiet =
        ControllerSettings { gap_noise_rms: 0.0, current_noise_rms: 0.0, ..Default::default() };
    let (run, rep) = lift_and_load(quiet, 1);
    let w = 2.5e-3;
    // Resting on the lower stop before switch-on.
    assert_eq!(run.min_gap(0.0, 0.1), 4.0e-3);
    // Lift-off from 4.0 mm: the gap falls monotonically onto the set point, no overshoot.
    let gaps: Vec<f64> = run.window(0.1, 1.5).map(|s| s.gap).collect();
    let rise = gaps.windows(2).map(|w| w[1] - w[0]).fold(f64::NEG_INFINITY, f64::max);
    assert!(rise < 1e-9, "the gap grows again during lift-off by {rise:e} m per sample");
    assert!(rep.min_before_load > w - 1e-6, "overshoot: {:.6} mm", rep.min_before_load * 1e3);
    assert!(rep.min_before_load > w - 1e-9, "overshoot: {:.6} mm", rep.min_before_load * 1e3);
    assert!((rep.settled - w).abs() < 1e-8, "settled at {:.6} mm", rep.settled * 1e3);
    // The load step opens the gap noticeably...
    assert!(rep.dip > w + 20e-6, "load step hardly visible: {:.5} mm", rep.dip * 1e3);
    // ...and the integrator takes it back: no steady offset.
    assert!((rep.end - w).abs() < 0.05e-6, "offset after the load: {:.4} um", (rep.end - w) * 1e6);
    let xi_before = run.window(1.4, 1.5).last().unwrap().integral;
    let xi_after = run.window(3.9, 4.0).last().unwrap().integral;
    // Before the load the feed-forward holds the operating point with x_I ~ 0.
    assert!(xi_before.abs() < 1e-8, "x_I before the load {xi_before:e}");
    assert!((xi_after - xi_before).abs() > 1e-6, "integral did not move: {xi_after:e}");
}

#[test]
fn lift_off_and_load_step_with_sensor_noise() {
    // Default noise (1 um gap, 10 mA current): the true gap jitters by about 0.3 um rms
    // (closed-loop response to the gap noise), so excursions below the set point of up to
    // about 3 sigma occur without any overshoot of the response itself.
    let w = 2.5e-3;
    for seed in [1, 2] {
        let (_, rep) = lift_and_load(ControllerSettings::default(), seed);
        assert!(rep.jitter < 0.5e-6, "jitter {:.3} um", rep.jitter * 1e6);
        assert!(rep.min_before_load > w - 2e-6, "minimum {:.5} mm", rep.min_before_load * 1e3);
        assert!((rep.settled - w).abs() < 0.2e-6, "settled at {:.5} mm", rep.settled * 1e3);
        assert!(rep.dip > w + 20e-6);
        assert!((rep.end - w).abs() < 0.2e-6, "final {:.5} mm", rep.end * 1e3);
    }
}

#[test]
fn lift_off_without_noise_is_monotonic_for_the_electromagnet() {
    let quiet =
        ControllerSettings { gap_noise_rms: 0.0, current_noise_rms: 0.0, ..Default::default() };
    let mut sc = Scenario::new(quiet, 1, 1.5);
    sc.magnet = TestMagnet::electromagnet();
    let run = sc.run();
    let gaps: Vec<f64> = run.window(0.1, 1.5).map(|s| s.gap).collect();
    let rise = gaps.windows(2).map(|w| w[1] - w[0]).fold(f64::NEG_INFINITY, f64::max);
    assert!(rise < 1e-9, "the gap grows again during lift-off by {rise:e} m per sample");
    assert!(2.5e-3 - run.min_gap(0.1, 1.5) < 1e-9);
    assert!(gaps.last().unwrap() - 2.5e-3 < 1e-7);
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let settings = ControllerSettings::default();
    let a = Scenario::new(settings.clone(), 42, 0.4).run();
    let b = Scenario::new(settings.clone(), 42, 0.4).run();
    let c = Scenario::new(settings, 43, 0.4).run();
    let bits = |r: &Run| r.samples.iter().map(|s| s.u.to_bits()).collect::<Vec<u64>>();
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    let differing = bits(&a).iter().zip(bits(&c)).filter(|(x, y)| **x != *y).count();
    assert!(differing > a.samples.len() / 2);
}

#[test]
fn returned_voltage_is_the_one_computed_one_sample_earlier() {
    let plant = PlantParameters::quarter_vehicle(80.0);
    let settings = ControllerSettings::default();
    let d = design(&TestMagnet::hybrid(), &plant, &settings.design_spec()).unwrap();
    let mut ctl = LevitationController::new(&d, &settings, 3).unwrap();
    assert_eq!(ctl.sample(0.0, 4e-3, 0.0), 0.0);
    ctl.switch_on(2e-4, 4e-3);
    let first = ctl.sample(2e-4, 4e-3, 0.0);
    assert_eq!(first, 0.0, "computed while off, applied now");
    let computed = ctl.state().computed_voltage;
    assert!(computed != 0.0);
    assert_eq!(ctl.sample(4e-4, 4e-3, 0.0), computed);
    ctl.switch_off();
    let still = ctl.state().computed_voltage;
    assert_eq!(ctl.sample(6e-4, 4e-3, 0.0), still);
    assert_eq!(ctl.sample(8e-4, 4e-3, 0.0), 0.0);
}

#[test]
fn velocity_estimate_follows_a_ramp_exactly() {
    let plant = PlantParameters::quarter_vehicle(80.0);
    let settings =
        ControllerSettings { gap_noise_rms: 0.0, current_noise_rms: 0.0, ..Default::default() };
    let d = design(&TestMagnet::hybrid(), &plant, &settings.design_spec()).unwrap();
    let mut ctl = LevitationController::new(&d, &settings, 3).unwrap();
    let ts = ctl.sample_period();
    let slope = -0.02;
    for k in 0..100 {
        let t = k as f64 * ts;
        ctl.sample(t, 3e-3 + slope * t, 0.0);
    }
    let v = ctl.state().velocity_estimate;
    assert!((v - slope).abs() < 1e-9 * slope.abs(), "{v}");
}

#[test]
fn anti_windup_holds_the_integrator_while_the_voltage_saturates() {
    // The vehicle is held on the lower stop: the controller saturates at +48 V.
    let mut on = Scenario::new(ControllerSettings::default(), 5, 2.0);
    on.blocked = true;
    let mut off =
        Scenario::new(ControllerSettings { anti_windup: false, ..Default::default() }, 5, 2.0);
    off.blocked = true;
    let (r_on, r_off) = (on.run(), off.run());
    let last = |r: &Run| *r.samples.last().unwrap();
    assert_eq!(last(&r_on).limit, Limit::Voltage);
    assert!((last(&r_on).u - 48.0).abs() < 1e-12);
    let xi_on = last(&r_on).integral.abs();
    let xi_off = last(&r_off).integral.abs();
    assert!(xi_off > 1.0e-3, "without anti-windup the integrator winds up: {xi_off}");
    assert!(xi_on < 0.1 * xi_off, "with anti-windup: {xi_on} vs {xi_off}");
}

#[test]
fn current_limit_caps_the_coil_current() {
    let settings = ControllerSettings { current_limit: 3.0, ..Default::default() };
    let mut sc = Scenario::new(settings, 6, 1.0);
    sc.blocked = true;
    let run = sc.run();
    let max_i = run.samples.iter().map(|s| s.theta / 600.0).fold(0.0, f64::max);
    assert!(max_i < 3.02, "current {max_i} A");
    let tail_i = run.window(0.8, 1.0).map(|s| s.theta / 600.0).fold(0.0, f64::max);
    assert!(tail_i > 2.9, "current held near the limit, {tail_i} A");
    assert_eq!(run.samples.last().unwrap().limit, Limit::Current);
}

#[test]
fn zero_power_mode_drives_the_current_to_zero() {
    let mut settings = ControllerSettings::default();
    settings.zero_power.enabled = true;
    settings.zero_power.rate = 2.0;
    let sc = Scenario::new(settings, 7, 5.0);
    let run = sc.run();
    // Independent zero-power gap: F(0, delta) = m g - f_h (delta_A - delta), by bisection.
    let (mut lo, mut hi) = (2.0e-3, 3.4e-3);
    let r = |g: f64| sc.magnet.force(0.0, g) - sc.plant.required_lift(g);
    assert!(r(lo) > 0.0 && r(hi) < 0.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if r(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let gap = run.mean_gap(4.5, 5.0);
    let theta: f64 = run.window(4.5, 5.0).map(|s| s.theta).sum::<f64>() / 2500.0;
    let theta_start = run.window(0.5, 0.6).map(|s| s.theta).sum::<f64>() / 500.0;
    eprintln!("zero power: gap {:.4} mm (expected {:.4} mm), theta {theta:.2} A (from {theta_start:.1} A)", gap * 1e3, lo * 1e3);
    assert!(theta_start.abs() > 100.0);
    assert!(theta.abs() < 5.0, "mean theta {theta}");
    assert!((gap - lo).abs() < 5e-6);
}

/// A magnet whose lift has a maximum: F = 300 N sin(theta / 2000 A) (gap-independent apart
/// from a weak 1/delta factor), to exercise the operating-point search past an extremum.
struct PeakMagnet;

impl MagnetModel for PeakMagnet {
    fn evaluate(&self, input: MagnetInput) -> Result<MagnetOutput, OutOfRange> {
        let (theta, gap) = (input.current_linkage, input.air_gap);
        let k = 2.5e-3 / gap;
        Ok(MagnetOutput {
            lift_force: 300.0 * k * (theta / 2000.0).sin(),
            dforce_dcurrent_linkage: 0.15 * k * (theta / 2000.0).cos(),
            dforce_dair_gap: -300.0 * k / gap * (theta / 2000.0).sin(),
            flux_linkage: 1e-4 * theta,
            dflux_dcurrent_linkage: 1e-4,
            ..MagnetOutput::default()
        })
    }
    fn turns(&self) -> f64 {
        600.0
    }
    fn resistance(&self) -> f64 {
        6.5
    }
}

#[test]
fn operating_point_search_handles_a_force_maximum() {
    let op = maglev_plant::control::operating_point(
        &PeakMagnet,
        &PlantParameters::without_motor(290.0 / 9.81),
        2.5e-3,
    )
    .unwrap();
    let want = 2000.0 * (290.0_f64 / 300.0).asin();
    assert!((op.current_linkage - want).abs() < 1e-6, "{} vs {want}", op.current_linkage);
    let e = maglev_plant::control::operating_point(
        &PeakMagnet,
        &PlantParameters::without_motor(310.0 / 9.81),
        2.5e-3,
    )
    .unwrap_err();
    assert!(e.to_string().contains("extremum of 300.000 N"), "{e}");
}

/// The nonlinear two-mass closed loop written out here: the magnet's module m_1 (eq. 4 with
/// the carriage's share hanging on it through the spring-damper), the carriage's share m_2,
/// eq. 3 and the continuous control law. State [delta, delta', theta, x_I, e, e'], e the
/// carriage's height over the module from its rest.
fn two_mass_rhs(
    magnet: &TestMagnet,
    plant: &PlantParameters,
    s: &maglev_plant::control::Suspension,
    d: &ControllerDesign,
    w: f64,
    z: [f64; 6],
) -> [f64; 6] {
    let [delta, v, theta, x_i, e, e_rate] = z;
    let g = &d.gains;
    let u = g.feed_forward + g.k_w * w - g.k_s[0] * delta - g.k_s[1] * v - g.k_s[2] * theta
        + g.k_r * x_i;
    let o = magnet
        .evaluate(MagnetInput { current_linkage: theta, air_gap: delta, lateral_offset: 0.0 })
        .unwrap();
    let spring = s.stiffness * e + s.damping * e_rate;
    // Upward on the module: lift, the motor's normal force, its weight and the carriage's.
    let module_up = o.lift_force + plant.normal_force_slope * (plant.normal_force_gap - delta)
        - (s.module_mass + s.carried_mass) * plant.gravity
        + spring;
    let module_acceleration = module_up / s.module_mass;
    let carriage_acceleration = -spring / s.carried_mass;
    let theta_dot = (u - magnet.resistance * theta / magnet.turns - o.dflux_dair_gap * v)
        / o.dflux_dcurrent_linkage;
    [
        v,
        -module_acceleration,
        theta_dot,
        (w - delta) / g.integral_time,
        e_rate,
        carriage_acceleration - module_acceleration,
    ]
}

/// With the magnet on a module hung from its share of the carriage by a spring-damper, the
/// design assigns the four requested poles exactly on the two-mass plant: they are among the six
/// eigenvalues of a finite-difference linearisation of the nonlinear loop above, which shares no
/// code with the design; a stiff spring gives the rigid design's gains.
#[test]
fn the_two_mass_design_places_the_requested_poles_on_the_module_and_carriage() {
    let magnet = TestMagnet::hybrid();
    let plant = PlantParameters::quarter_vehicle(80.0);
    let poles = vec![c(-60.0, 0.0), c(-90.0, 40.0), c(-90.0, -40.0), c(-250.0, 0.0)];
    let spec = spec(2.5e-3, poles.clone());
    let suspension = maglev_plant::control::Suspension {
        module_mass: 6.0,
        carried_mass: 14.0,
        stiffness: 8840.0,
        damping: 493.0,
    };
    let d =
        maglev_plant::control::design_with_suspension(&magnet, &plant, &spec, &suspension).unwrap();
    assert_eq!(d.closed_loop_poles.len(), 6);
    let theta0 = d.operating_point.current_linkage;
    let z0 = [2.5e-3, 0.0, theta0, 0.0, 0.0, 0.0];
    let f0 = two_mass_rhs(&magnet, &plant, &suspension, &d, 2.5e-3, z0);
    assert!(f0.iter().all(|v| v.abs() < 1e-6), "not an equilibrium: {f0:?}");
    let steps = [1e-9, 1e-6, 1e-3, 1e-9, 1e-9, 1e-6];
    let mut jac = DMatrix::<f64>::zeros(6, 6);
    for j in 0..6 {
        let (mut zp, mut zm) = (z0, z0);
        zp[j] += steps[j];
        zm[j] -= steps[j];
        let fp = two_mass_rhs(&magnet, &plant, &suspension, &d, 2.5e-3, zp);
        let fm = two_mass_rhs(&magnet, &plant, &suspension, &d, 2.5e-3, zm);
        for i in 0..6 {
            jac[(i, j)] = (fp[i] - fm[i]) / (2.0 * steps[j]);
        }
    }
    let s = [1e-3, 1e-1, 1e3, 1e-5, 1e-3, 1e-1];
    let scaled = DMatrix::from_fn(6, 6, |i, j| jac[(i, j)] * s[j] / s[i]);
    let mut free: Vec<Complex<f64>> = scaled.complex_eigenvalues().iter().copied().collect();
    for p in &poles {
        let (i, distance) = free
            .iter()
            .enumerate()
            .map(|(i, q)| (i, (q - p).norm() / p.norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(distance < 1e-4, "{p} not among the loop's poles: {free:?}");
        free.swap_remove(i);
    }
    // The two left: the carriage bouncing on its spring, stable, near its passive mode
    // (sqrt(k / m_2) = 25 rad/s).
    assert!(free.iter().all(|q| q.re < 0.0 && (q.norm() - 25.1).abs() < 10.0), "{free:?}");
    // A spring a million times stiffer: the module and the carriage move as one body, and the
    // gains are the rigid design's on their sum.
    let stiff =
        maglev_plant::control::Suspension { stiffness: 8.84e9, damping: 4.93e5, ..suspension };
    let rigid = design(&magnet, &plant, &spec).unwrap().gains;
    let gains = maglev_plant::control::design_with_suspension(&magnet, &plant, &spec, &stiff)
        .unwrap()
        .gains;
    for (ours, theirs) in
        gains.k_s.iter().chain([&gains.k_r]).zip(rigid.k_s.iter().chain([&rigid.k_r]))
    {
        assert!((ours - theirs).abs() < 1e-3 * theirs.abs(), "{ours} against {theirs}");
    }
    // Repeated poles (the fourfold -100 and a double complex pair) are assigned with their
    // multiplicities: the characteristic polynomial of the two-mass loop, evaluated by its
    // eigenvalues, has the requested roots.
    for repeated in [
        vec![c(-100.0, 0.0); 4],
        vec![c(-80.0, 30.0), c(-80.0, -30.0), c(-80.0, 30.0), c(-80.0, -30.0)],
    ] {
        let d = maglev_plant::control::design_with_suspension(
            &magnet,
            &plant,
            &DesignSpec { poles: repeated.clone(), ..spec.clone() },
            &suspension,
        )
        .unwrap();
        let closed = d.closed_loop_matrix();
        // det(pI - A_cl) and its derivatives at the requested pole vanish: check the
        // polynomial's value and the eigenvalues' cluster around it.
        let p = repeated[0];
        let near = d.closed_loop_poles.iter().filter(|q| {
            (*q - p).norm() < 0.05 * p.norm() || (*q - p.conj()).norm() < 0.05 * p.norm()
        });
        assert_eq!(near.count(), 4, "{:?}", d.closed_loop_poles);
        let shifted = DMatrix::from_fn(6, 6, |i, j| {
            let diagonal = if i == j { p } else { c(0.0, 0.0) };
            diagonal - c(closed[(i, j)], 0.0)
        });
        let scale: f64 = d.closed_loop_poles.iter().map(|q| p.norm() + q.norm()).product();
        assert!(shifted.determinant().norm() < 1e-9 * scale, "{:?}", d.closed_loop_poles);
    }
    let wrong_share = PlantParameters { mass: 25.0, ..plant };
    let e =
        maglev_plant::control::design_with_suspension(&magnet, &wrong_share, &spec, &suspension)
            .unwrap_err();
    assert!(e.to_string().contains("module's and the carried mass's sum"), "{e}");
    // Refused: a suspension without a spring.
    let loose = maglev_plant::control::Suspension { stiffness: 0.0, ..suspension };
    let e =
        maglev_plant::control::design_with_suspension(&magnet, &plant, &spec, &loose).unwrap_err();
    assert!(e.to_string().contains("stiffness must be positive"), "{e}");
}
