//! The sampled closed loop ([`SampledLoop`]) against independent references: the running
//! controller ([`LevitationController`], levitation.rs) driving the linearised plant integrated
//! by RK4 with fine steps, and the full nonlinear plant (eqs. 3, 4 with the magnet model) at
//! small amplitude; the decay or growth of those simulated responses; and the limit T_s -> 0,
//! where the sampled loop must approach the continuous design, z = exp(p T_s).

use maglev_plant::{
    control::design, control::ControllerDesign, control::ControllerSettings, control::DesignSpec,
    control::LevitationController, control::Limit, control::PlantParameters, control::SampledLoop,
    control::SampledLoopError, magnet::default_table, magnet::Electromagnet, magnet::MagnetInput,
    magnet::MagnetModel,
};
use nalgebra::{Complex, DVector};

fn quiet() -> ControllerSettings {
    ControllerSettings { gap_noise_rms: 0.0, current_noise_rms: 0.0, ..Default::default() }
}

fn real_poles(ps: &[f64]) -> Vec<Complex<f64>> {
    ps.iter().map(|&p| Complex::new(p, 0.0)).collect()
}

/// The too-fast poles of tests/tests/violations.rs: ten times the default ones.
const TOO_FAST: [f64; 4] = [-600.0, -1200.0, -1500.0, -2500.0];

fn magnets() -> Vec<(&'static str, Box<dyn MagnetModel>)> {
    vec![
        ("hybrid table", Box::new(default_table().model())),
        ("electromagnet", Box::new(Electromagnet::default())),
    ]
}

fn design_with(magnet: &dyn MagnetModel, settings: &ControllerSettings) -> ControllerDesign {
    design(magnet, &PlantParameters::quarter_vehicle(80.0), &settings.design_spec()).unwrap()
}

/// How the plant between samples is computed in [`simulate`].
enum PlantModel<'a> {
    /// The design's linearised plant x' = A x + b (u - u0), RK4 with 200 steps per sample.
    Linear,
    /// Eq. 4 and eq. 3 with the magnet model, RK4 with 200 steps per sample.
    Nonlinear(&'a dyn MagnetModel),
}

/// One sample of a simulated response: the plant at t_k (deviations from the operating point)
/// and the voltage the controller computed at t_k (deviation from u0).
#[derive(Debug, Clone, Copy)]
struct Row {
    gap: f64,
    velocity: f64,
    current_linkage: f64,
    computed: f64,
    /// The running controller's amplifier limited the voltage (never in the model).
    limited: bool,
}

/// The real controller, primed at the operating point (two samples of the equilibrium
/// measurements, so that its previous gap, velocity estimate and delayed voltage are those of
/// the equilibrium), then run for `samples` samples on the plant started at the operating
/// point plus `initial` = [delta, delta', theta] with the set point raised by `set_point_step`.
fn simulate(
    d: &ControllerDesign,
    settings: &ControllerSettings,
    plant: PlantModel<'_>,
    initial: [f64; 3],
    set_point_step: f64,
    samples: usize,
) -> Vec<Row> {
    let op = d.operating_point;
    let mut ctl = LevitationController::new(d, settings, 1).unwrap();
    let ts = ctl.sample_period();
    ctl.switch_on(0.0, op.air_gap);
    for k in 0..2 {
        ctl.sample(k as f64 * ts, op.air_gap, op.current_linkage);
    }
    assert!((ctl.state().computed_voltage - op.voltage).abs() < 1e-9 * op.voltage.abs().max(1.0));
    ctl.set_set_point(op.air_gap + set_point_step);
    let a = d.linearisation.a_matrix(true);
    let b = d.linearisation.b_vector(true);
    let p = d.plant;
    let rhs = |x: [f64; 3], u: f64| -> [f64; 3] {
        match plant {
            PlantModel::Linear => {
                let dx = &a * DVector::from_row_slice(&x) + &b * (u - op.voltage);
                [dx[0], dx[1], dx[2]]
            }
            PlantModel::Nonlinear(m) => {
                let (delta, v, theta) = (op.air_gap + x[0], x[1], op.current_linkage + x[2]);
                let o = m
                    .evaluate(MagnetInput {
                        current_linkage: theta,
                        air_gap: delta,
                        lateral_offset: 0.0,
                    })
                    .unwrap();
                let acc = (-o.lift_force - p.normal_force_slope * (p.normal_force_gap - delta)
                    + p.mass * p.gravity)
                    / p.mass;
                let theta_dot = (u - m.resistance() * theta / m.turns() - o.dflux_dair_gap * v)
                    / o.dflux_dcurrent_linkage;
                [v, acc, theta_dot]
            }
        }
    };
    let substeps = 200;
    let h = ts / substeps as f64;
    let mut x = initial;
    let mut rows = Vec::with_capacity(samples);
    for k in 0..samples {
        let t = (k + 2) as f64 * ts;
        let u = ctl.sample(t, op.air_gap + x[0], op.current_linkage + x[2]);
        rows.push(Row {
            gap: x[0],
            velocity: x[1],
            current_linkage: x[2],
            computed: ctl.state().computed_voltage - op.voltage,
            limited: ctl.state().limit != Limit::None,
        });
        for _ in 0..substeps {
            let add = |x: [f64; 3], k: [f64; 3], s: f64| {
                [x[0] + s * k[0], x[1] + s * k[1], x[2] + s * k[2]]
            };
            let k1 = rhs(x, u);
            let k2 = rhs(add(x, k1, h / 2.0), u);
            let k3 = rhs(add(x, k2, h / 2.0), u);
            let k4 = rhs(add(x, k3, h), u);
            for i in 0..3 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }
    rows
}

/// The sampled model's prediction of the same response: xi_k+1 = F xi_k + g w, xi_0 = the
/// plant's initial deviation and zeros; each row as in [`simulate`], the computed voltage
/// being the next sample's applied voltage.
fn predict(l: &SampledLoop, initial: [f64; 3], set_point_step: f64, samples: usize) -> Vec<Row> {
    let mut xi = DVector::<f64>::zeros(SampledLoop::STATES);
    for i in 0..3 {
        xi[i] = initial[i];
    }
    let mut rows = Vec::with_capacity(samples);
    for _ in 0..samples {
        let next = &l.transition_matrix * &xi + &l.set_point_input * set_point_step;
        rows.push(Row {
            gap: xi[SampledLoop::AIR_GAP],
            velocity: xi[SampledLoop::GAP_VELOCITY],
            current_linkage: xi[SampledLoop::CURRENT_LINKAGE],
            computed: next[SampledLoop::APPLIED_VOLTAGE],
            limited: false,
        });
        xi = next;
    }
    rows
}

/// Largest difference of each signal between two responses, relative to the signal's largest
/// magnitude in `reference`.
fn mismatch(got: &[Row], reference: &[Row]) -> f64 {
    let signals: [fn(&Row) -> f64; 4] =
        [|r| r.gap, |r| r.velocity, |r| r.current_linkage, |r| r.computed];
    signals
        .iter()
        .map(|s| {
            let scale = reference.iter().map(|r| s(r).abs()).fold(0.0, f64::max);
            let diff =
                got.iter().zip(reference).map(|(a, b)| (s(a) - s(b)).abs()).fold(0.0, f64::max);
            diff / scale
        })
        .fold(0.0, f64::max)
}

/// (what, poles, initial gap deviation \[m\], set-point step \[m\], samples).
type Case = (&'static str, Vec<Complex<f64>>, f64, f64, usize);

/// Designs whose sampled loops the tests compare with simulations: (what, poles, initial gap
/// deviation \[m\], set-point step \[m\], samples). Amplitudes keep the running controller
/// inside its amplifier's limits (the model has none).
fn cases() -> Vec<Case> {
    let c = Complex::new;
    vec![
        ("default poles", DesignSpec::default_poles(), 1e-6, 2e-6, 2000),
        (
            "two complex pairs",
            vec![c(-100.0, 80.0), c(-100.0, -80.0), c(-200.0, 150.0), c(-200.0, -150.0)],
            1e-6,
            -1e-6,
            2000,
        ),
        ("ten times the default (stable, barely damped)", real_poles(&TOO_FAST), 1e-9, 0.0, 1500),
        ("twelve times the default (unstable)", scaled(12.0), 1e-11, 0.0, 120),
    ]
}

/// The default poles times `c`.
fn scaled(c: f64) -> Vec<Complex<f64>> {
    DesignSpec::default_poles().iter().map(|p| p * c).collect()
}

fn settings_with(poles: Vec<Complex<f64>>) -> ControllerSettings {
    ControllerSettings { poles, ..quiet() }
}

#[test]
fn the_sampled_model_is_the_running_controller_on_the_linearised_plant() {
    for (magnet, m) in magnets() {
        for (what, poles, gap, step, samples) in cases() {
            let settings = settings_with(poles);
            let d = design_with(m.as_ref(), &settings);
            let l = SampledLoop::new(&d, &settings).unwrap();
            let initial = [gap, 0.0, 0.0];
            let sim = simulate(&d, &settings, PlantModel::Linear, initial, step, samples);
            assert!(sim.iter().all(|r| !r.limited), "{magnet}, {what}: amplifier limited");
            let pred = predict(&l, initial, step, samples);
            let err = mismatch(&pred, &sim);
            eprintln!("{magnet}, {what}: rho {:.5}, mismatch {err:.2e}", l.spectral_radius);
            assert!(err < 1e-6, "{magnet}, {what}: mismatch {err:e}");
        }
    }
}

#[test]
fn the_sampled_model_is_the_running_controller_on_the_nonlinear_plant_at_small_amplitude() {
    for (magnet, m) in magnets() {
        for (what, poles, _, _, samples) in cases().into_iter().take(2) {
            let settings = settings_with(poles);
            let d = design_with(m.as_ref(), &settings);
            let l = SampledLoop::new(&d, &settings).unwrap();
            let initial = [1e-7, 0.0, 0.0];
            let nonlinear = PlantModel::Nonlinear(m.as_ref());
            let sim = simulate(&d, &settings, nonlinear, initial, 1e-7, samples);
            let err = mismatch(&predict(&l, initial, 1e-7, samples), &sim);
            eprintln!("{magnet}, {what}: nonlinear plant, mismatch {err:.2e}");
            assert!(err < 2e-3, "{magnet}, {what}: mismatch {err:e}");
            // The comparison can fail: a model with the DT1 time constant 10 % off (or the
            // running controller with it) is told apart.
            let off = ControllerSettings { derivative_time: 0.55e-3, ..settings.clone() };
            let wrong = SampledLoop::new(&d, &off).unwrap();
            let err = mismatch(&predict(&wrong, initial, 1e-7, samples), &sim);
            assert!(err > 1e-2, "{magnet}, {what}: a wrong model matches to {err:e}");
        }
    }
}

/// Coefficients of prod (z - z_i), lowest order first, for eigenvalues in conjugate pairs.
fn polynomial(roots: &[Complex<f64>]) -> Vec<f64> {
    let mut c = vec![Complex::new(1.0, 0.0)];
    for r in roots {
        let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
        for (i, ci) in c.iter().enumerate() {
            next[i + 1] += ci;
            next[i] -= ci * r;
        }
        c = next;
    }
    c.iter().map(|z| z.re).collect()
}

/// Largest |sum_j c_j y_k+j| over k, relative to the largest sum_j |c_j y_k+j|: zero (to
/// rounding) if `y` is a free response of a system whose characteristic polynomial is `c`.
fn annihilation_residual(c: &[f64], y: &[f64]) -> f64 {
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for w in y.windows(c.len()) {
        worst = worst.max(c.iter().zip(w).map(|(a, b)| a * b).sum::<f64>().abs());
        scale = scale.max(c.iter().zip(w).map(|(a, b)| (a * b).abs()).sum::<f64>());
    }
    worst / scale
}

#[test]
fn the_eigenvalues_annihilate_the_simulated_free_response() {
    // Cayley-Hamilton: the loop's characteristic polynomial p(z) = prod (z - z_i) has p(F) = 0,
    // so sum_j c_j y_k+j = 0 for every signal y of a free response. The simulated responses of
    // the running controller pass this with the sampled model's eigenvalues, to rounding; they
    // fail it with the slowest pair moved by 1e-4 of its magnitude, and with the continuous
    // design's poles mapped by z = exp(p T_s) (and three at z = 0 for the extra states).
    for (magnet, m) in magnets() {
        for (what, poles, gap, _, samples) in cases() {
            let settings = settings_with(poles);
            let d = design_with(m.as_ref(), &settings);
            let l = SampledLoop::new(&d, &settings).unwrap();
            let sim = simulate(&d, &settings, PlantModel::Linear, [gap, 0.0, 0.0], 0.0, samples);
            let gaps: Vec<f64> = sim.iter().map(|r| r.gap).collect();
            let currents: Vec<f64> = sim.iter().map(|r| r.current_linkage).collect();
            let c = polynomial(&l.eigenvalues);
            let res = annihilation_residual(&c, &gaps);
            let res_current = annihilation_residual(&c, &currents);
            let mut moved = l.eigenvalues.clone();
            moved[0] *= 1.0 - 1e-4;
            moved[1] *= 1.0 - 1e-4;
            let res_moved = annihilation_residual(&polynomial(&moved), &gaps);
            let ts = l.sample_period;
            let mut naive: Vec<Complex<f64>> =
                d.closed_loop_poles.iter().map(|p| (p * ts).exp()).collect();
            naive.extend([Complex::new(0.0, 0.0); 3]);
            let res_naive = annihilation_residual(&polynomial(&naive), &gaps);
            eprintln!(
                "{magnet}, {what}: residual {res:.2e} (current linkage {res_current:.2e}), slowest \
                 pair moved {res_moved:.2e}, exp(p T_s) {res_naive:.2e}"
            );
            assert!(
                res < 1e-11 && res_current < 1e-10,
                "{magnet}, {what}: {res:e}, {res_current:e}"
            );
            assert!(res_moved > 30.0 * res, "{magnet}, {what}: moved {res_moved:e}");
            assert!(res_naive > 1e4 * res, "{magnet}, {what}: exp(p T_s) {res_naive:e}");
        }
    }
}

/// Largest |gap| of the samples in [from, from + len).
fn envelope(rows: &[Row], from: usize, len: usize) -> f64 {
    rows[from..from + len].iter().map(|r| r.gap.abs()).fold(0.0, f64::max)
}

#[test]
fn the_spectral_radius_is_the_decay_or_growth_of_the_simulated_response() {
    // Poles ten and twelve times the default ones: a barely damped and an unstable sampled
    // loop, whose dominant pair oscillates at 2300 and 5150 rad/s (2.7 and 1.2 ms), so that
    // the envelope over 30 samples follows e^(-rate t). The running controller drives the
    // full nonlinear plant at amplitudes that stay inside the amplifier's limits.
    let m = default_table().model();
    for (factor, gap, skip, span) in [(10.0, 1e-9, 200, 800), (12.0, 1e-12, 50, 70)] {
        let settings = settings_with(scaled(factor));
        let d = design_with(&m, &settings);
        let l = SampledLoop::new(&d, &settings).unwrap();
        let nonlinear = PlantModel::Nonlinear(&m);
        let rows = simulate(&d, &settings, nonlinear, [gap, 0.0, 0.0], 0.0, skip + span + 30);
        assert!(rows.iter().all(|r| !r.limited), "x{factor}: amplifier limited");
        let ratio = envelope(&rows, skip + span, 30) / envelope(&rows, skip, 30);
        let simulated = -ratio.ln() / (span as f64 * l.sample_period);
        eprintln!(
            "x{factor}: decay rate {:.1} rad/s (|z| = {:.4}), simulated {simulated:.1} rad/s",
            l.decay_rate(),
            l.spectral_radius
        );
        assert!(
            (simulated - l.decay_rate()).abs() < 0.03 * l.decay_rate().abs(),
            "x{factor}: simulated {simulated} rad/s, model {} rad/s",
            l.decay_rate()
        );
        assert_eq!(l.is_stable(), factor < 11.0);
    }
}

#[test]
fn the_default_design_is_stable_with_a_margin() {
    for (magnet, m) in magnets() {
        let settings = ControllerSettings::default();
        let mut d = design_with(m.as_ref(), &settings);
        let l = d.check_sampled_loop(&settings).unwrap().clone();
        let ts = l.sample_period;
        assert_eq!(l.eigenvalues.len(), SampledLoop::LOOP_STATES);
        // Slowest decay about that of the slowest designed pole (60 rad/s).
        assert!(l.decay_rate() > 55.0, "{magnet}: decays at {} rad/s", l.decay_rate());
        assert!(l.spectral_radius < (-55.0 * ts).exp(), "{magnet}: {}", l.spectral_radius);
        assert!(l.realises(&d.requested_poles), "{magnet}");
        assert_eq!(d.sampled_loop_warning(), None, "{magnet}");
        for s in l.s_plane() {
            assert!(s.re < -55.0, "{magnet}: {s}");
            // Well damped: the oscillating pairs have a damping ratio above 0.7 (z = 0, whose
            // s is -inf, is as damped as can be).
            assert!(s.re.is_infinite() || -s.re / s.norm() > 0.7, "{magnet}: {s}");
        }
        // At most one eigenvalue is zero to rounding (|z| < 1e-12, reported as s = -inf).
        assert!(l.eigenvalues.iter().filter(|z| z.norm() < 1e-12).count() <= 1);
        // The set-point filter's pole is outside the loop: exp(-T_s / T_w).
        assert_eq!(l.set_point_filter_pole(), (-ts / settings.filter_time).exp());
        // The JSON of the design carries the check.
        let j = d.to_json();
        let sj = &j["sampled_loop"];
        assert_eq!(sj["eigenvalues"].as_array().unwrap().len(), 7);
        assert_eq!(sj["stable"], true);
        assert_eq!(sj["spectral_radius"].as_f64(), Some(l.spectral_radius));
        for (z, mag) in
            sj["eigenvalues"].as_array().unwrap().iter().zip(sj["magnitudes"].as_array().unwrap())
        {
            let (re, im) = (z[0].as_f64().unwrap(), z[1].as_f64().unwrap());
            assert!((re.hypot(im) - mag.as_f64().unwrap()).abs() < 1e-15);
        }
    }
}

#[test]
fn as_the_sample_period_shrinks_the_sampled_loop_approaches_the_continuous_design() {
    // With T_d shrinking along with T_s (the default ratio 2.5), four eigenvalues tend to
    // exp(p T_s) of the designed poles p, and the other three (delay, DT1, difference quotient)
    // move out of the way, decaying faster than 5 max |p| f_s / 5 kHz.
    let m = Electromagnet::default();
    let poles = DesignSpec::default_poles();
    let mut errors = Vec::new();
    for f_s in [5e3, 5e4, 5e5, 5e6] {
        let settings = ControllerSettings {
            sample_frequency: f_s,
            derivative_time: 2.5 / f_s,
            ..ControllerSettings::default()
        };
        let d = design_with(&m, &settings);
        let l = SampledLoop::new(&d, &settings).unwrap();
        let ts = l.sample_period;
        let mut free = l.eigenvalues.clone();
        let mut worst: f64 = 0.0;
        for p in &d.closed_loop_poles {
            let target = (p * ts).exp();
            let (i, _) = free
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - target).norm().total_cmp(&(b.1 - target).norm()))
                .unwrap();
            let z = free.swap_remove(i);
            // |z - exp(p T_s)| / |p T_s|: the relative error of the s-plane equivalent.
            worst = worst.max((z - target).norm() / (p.norm() * ts));
        }
        let fastest = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
        for z in &free {
            let s = (z.norm().ln()) / ts;
            let fast = 5.0 * fastest * f_s / 5e3;
            assert!(-s > fast, "f_s {f_s}: eigenvalue {z} (s = {s}) is not fast");
        }
        eprintln!("f_s {f_s} Hz: relative pole error {worst:.3e}");
        errors.push(worst);
    }
    // At 5 kHz the DT1 lag and the delay split the close poles -120 and -150 into a complex
    // pair (error about 1); from there the error falls by a decade per decade of f_s.
    assert!(errors[0] > 0.5, "{errors:?}");
    assert!(errors.windows(2).all(|e| e[1] < e[0] / 2.0), "{errors:?}");
    assert!(errors[3] < 0.01 && errors[3] < errors[2] / 5.0, "{errors:?}");
}

#[test]
fn poles_too_fast_for_the_sample_rate_are_refused_with_slower_ones_that_work() {
    let m = default_table().model();
    let settings = settings_with(scaled(12.0));
    let mut d = design_with(&m, &settings);
    let err = d.check_sampled_loop(&settings).unwrap_err();
    let text = err.to_string();
    eprintln!("{text}");
    let SampledLoopError::Unstable { eigenvalues, spectral_radius, stable_scale, .. } = &err else {
        panic!("{err:?}")
    };
    // The loop is kept for reporting; the error names its eigenvalues outside the unit circle.
    let l = d.sampled_loop.clone().unwrap();
    assert_eq!(*spectral_radius, l.spectral_radius);
    assert!(*spectral_radius > 1.0);
    assert!(!eigenvalues.is_empty() && eigenvalues.iter().all(|z| z.norm() >= 1.0));
    assert_eq!(eigenvalues.len(), l.eigenvalues.iter().filter(|z| z.norm() >= 1.0).count());
    assert!(text.contains(&format!("|z| = {spectral_radius:.4} >= 1")), "{text}");
    assert!(text.contains("5000 Hz with one sample of delay"), "{text}");
    // The slower poles it suggests work, and a little faster ones do not.
    let (c, fastest) = stable_scale.unwrap();
    assert!(c < 1.0 && text.contains(&format!("slow them below about {fastest:.0} rad/s")));
    let slower = settings_with(scaled(12.0 * c));
    let mut ok = design_with(&m, &slower);
    assert!(ok.check_sampled_loop(&slower).is_ok());
    assert_eq!(ok.sampled_loop_warning(), None);
    let faster = settings_with(scaled(12.0 * c * 1.05));
    let mut warned = design_with(&m, &faster);
    assert!(warned.check_sampled_loop(&faster).is_ok());
    assert!(warned.sampled_loop_warning().is_some());
    // Ten times the default: stable, but decaying at a fraction of the 600 rad/s asked for.
    let ten = settings_with(scaled(10.0));
    let mut d = design_with(&m, &ten);
    let l = d.check_sampled_loop(&ten).unwrap().clone();
    assert!(l.decay_rate() < 0.1 * 600.0, "{}", l.decay_rate());
    let warning = d.sampled_loop_warning().unwrap();
    assert!(warning.contains("does not realise these poles"), "{warning}");
    // A faster sample rate (and DT1) realises the twelvefold poles.
    let fast = ControllerSettings {
        sample_frequency: 20e3,
        derivative_time: 0.125e-3,
        ..settings.clone()
    };
    let mut d = design_with(&m, &fast);
    assert!(d.check_sampled_loop(&fast).is_ok());
    assert_eq!(d.sampled_loop_warning(), None);
}

#[test]
fn absurd_sample_rates_are_refused_not_computed_forever() {
    let m = Electromagnet::default();
    // A sample period of 1e300 s: e^(A T_s) is refused before it is computed.
    let slow = ControllerSettings { sample_frequency: 1e-300, ..ControllerSettings::default() };
    let d = design_with(&m, &slow);
    let err = SampledLoop::new(&d, &slow).unwrap_err();
    assert!(err.to_string().contains("out of all proportion"), "{err}");
    // 1e300 Hz: the DT1 stage sees no difference (a = 1 to rounding), so no velocity feedback:
    // unstable, refused, and no slower poles help.
    let fast = ControllerSettings { sample_frequency: 1e300, ..ControllerSettings::default() };
    let mut d = design_with(&m, &fast);
    match d.check_sampled_loop(&fast) {
        Err(SampledLoopError::Unstable { stable_scale, .. }) => assert_eq!(stable_scale, None),
        other => panic!("{other:?}"),
    }
    // Absurd poles: the design refuses gains that are not finite numbers.
    let poles = real_poles(&[-1e299, -1e299, -1e299, -1e299]);
    let e = design(
        &m,
        &PlantParameters::quarter_vehicle(80.0),
        &DesignSpec { poles, ..Default::default() },
    );
    assert!(e.is_err(), "{e:?}");
}
