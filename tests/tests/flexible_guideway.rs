//! The conveyor over flexible rails (`guideway.spans`): on very stiff spans it rides as on rigid
//! rails; levitating at rest it sags as Euler-Bernoulli beams under point loads say (closed form,
//! not the modal series); and where the spans' modes destabilise the levitation loop, the
//! simulated disturbance grows at the rate and frequency of the linearisation with the span
//! modes.

use std::path::Path;

use maglev_geometry::Document;
use maglev_sim::{
    check_whole_loop, controller_design, design_closed_loop, run, LinearisationError, Scenario,
    TimeSeries,
};
use serde_json::{json, Value};

mod common;
use common::fit_mode;

const MAGNETS: [&str; 4] =
    ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"];

/// A shipped scenario with `edit` applied to its JSON (read as if from its own file, so that its
/// relative paths hold).
fn edited(name: &str, edit: impl FnOnce(&mut Value)) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name);
    let mut value: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut value);
    let doc = Document::parse(&path, &value.to_string()).unwrap();
    Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"))
}

/// The vehicle levitating at rest with `spans`, no event and no sensor noise.
fn at_rest(spans: Value, x: f64, duration: f64, steps_per_sample: u32) -> Scenario {
    edited("flexible-guideway.json", |s| {
        s["guideway"]["spans"] = spans;
        s["start"] = json!({ "position": [x, 2.5], "levitating": true });
        s["timeline"] = json!([]);
        s["duration"] = json!(duration);
        s["output_rate"] = json!(5000.0);
        s["figures"] = json!("none");
        s["integrator"] = json!({ "steps_per_sample": steps_per_sample });
        s["controller"]["gap_noise_rms"] = json!(0.0);
        s["controller"]["current_noise_rms"] = json!(0.0);
    })
}

fn column(record: &TimeSeries, name: &str) -> Vec<f64> {
    record.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

/// The paper's straight ride on spans a thousand times stiffer than a conveyor's (EI = 2.4e8 N
/// m², first mode at 1.2 kHz, sag under a head 0.05 µm) gives the rigid rails' ride to 1 µm in
/// the height and every air gap, with both integrated at four steps a sample (the spans' two
/// modes need h below 2.8 / omega_2).
#[test]
fn on_very_stiff_spans_the_ride_is_the_rigid_ride() {
    let stiff = edited("flexible-guideway.json", |s| {
        let spans = &mut s["guideway"]["spans"];
        spans["bending_stiffness"] = json!(2.4e8);
        spans["modes"] = json!(2);
        s["integrator"] = json!({ "steps_per_sample": 4 });
    });
    let rigid = edited("straight-ride.json", |s| {
        s["integrator"] = json!({ "steps_per_sample": 4 });
    });
    let (stiff, rigid) = (run(&stiff).unwrap(), run(&rigid).unwrap());
    for out in [&stiff, &rigid] {
        assert!(out.output.error().is_none(), "{:?}", out.output.stop);
        assert!(out.output.violations.is_empty(), "{:?}", out.output.violations);
    }
    let names: Vec<String> =
        std::iter::once("z".to_string()).chain(MAGNETS.map(|m| format!("air_gap.{m}"))).collect();
    for name in &names {
        let d = largest_difference(&column(&stiff.record, name), &column(&rigid.record, name));
        assert!(d < 1e-6, "{name}: {d} m apart");
    }
    // The spans did carry the vehicle: its heads pulled them down.
    for m in MAGNETS {
        let peak = column(&stiff.record, &format!("rail_deflection.{m}"))
            .iter()
            .fold(0.0f64, |a, w| a.max(*w));
        assert!(peak > 1e-9 && peak < 1e-6, "{m}: peak deflection {peak} m");
    }
    assert!(rigid.record.column("rail_deflection.magnet_front_left").is_none());
}

/// Deflection at x of a simply supported beam of length `l` and stiffness `ei` under a unit
/// force at a (both from the same support): b x (L² - b² - x²) / (6 L EI) for x <= a, b = L - a,
/// and by symmetry beyond \[m/N\].
fn beam_influence(x: f64, a: f64, l: f64, ei: f64) -> f64 {
    if x > a {
        return beam_influence(l - x, l - a, l, ei);
    }
    let b = l - a;
    b * x * (l * l - b * b - x * x) / (6.0 * l * ei)
}

/// Levitating at rest the vehicle's weight hangs from the rails: by symmetry each of its four
/// corners (a magnet and the motor at the same point) pulls its rail down with a quarter of it,
/// and the rail under each head sags as a simply supported beam under those point loads says,
/// to the truncation of 12 modes (2e-4 of the sag here, 5e-4 allowed), and so does every span's
/// midspan in the run's span peaks. Once with the vehicle over a pier (every head alone on its
/// span) and once over a midspan (two heads on each span). The gaps stay at the set point: the
/// vehicle is as much lower than on rigid rails.
#[test]
fn levitating_at_rest_the_spans_sag_as_beams_under_the_corners_loads() {
    let (l, ei, mass_per_length) = (2.0, 1.83e6, 25.0);
    let spans = json!({ "start": 0.0, "length": l, "count": 6, "mass_per_length": mass_per_length,
                        "bending_stiffness": ei, "damping_ratio": 0.05, "modes": 12 });
    // omega_12 = 144 omega_1 = 9.6e4 rad/s: RK4 at ten steps a sample (h = 2e-5 s) is stable.
    for x in [-6.0, -5.0] {
        let flexible = at_rest(spans.clone(), x, 0.3, 10);
        let rigid = edited("straight-ride.json", |s| {
            s["start"] = json!({ "position": [x, 2.5], "levitating": true });
            s["timeline"] = json!([]);
            s["duration"] = json!(0.3);
            s["controller"]["gap_noise_rms"] = json!(0.0);
            s["controller"]["current_noise_rms"] = json!(0.0);
        });
        let weight = flexible.geometry().mass() * flexible.gravity();
        let corner = weight / 4.0;
        let out = run(&flexible).unwrap();
        assert!(out.output.error().is_none(), "{:?}", out.output.stop);
        let last = |name: &str| *column(&out.record, name).last().unwrap();
        // Each head's position along its rail on the entry straight: the rails' arc lengths
        // start at the straight's start, 10 m before the bend at x = 0.
        let along: Vec<f64> =
            MAGNETS.iter().map(|m| last(&format!("point_x.{m}")) + 10.0).collect();
        for (i, m) in MAGNETS.iter().enumerate() {
            let span = (along[i] / l).floor();
            let xi = along[i] - span * l;
            // The corners on the same rail (left or right: the same side of the name) and span.
            let side = |name: &str| name.ends_with("left");
            let expected: f64 = MAGNETS
                .iter()
                .enumerate()
                .filter(|(j, other)| side(other) == side(m) && (along[*j] / l).floor() == span)
                .map(|(j, _)| corner * beam_influence(xi, along[j] - span * l, l, ei))
                .sum();
            let w = last(&format!("rail_deflection.{m}"));
            assert!(
                (w - expected).abs() < 5e-4 * expected,
                "x = {x}: {m} sags {w} m, the beam {expected} m"
            );
            let gap = last(&format!("air_gap.{m}"));
            assert!((gap - 2.5e-3).abs() < 2e-8, "x = {x}: {m} gap {gap} m");
        }
        // Every span's midspan peaks: as the beam says under the corners over it (the ride at
        // rest: no amplification, no acceleration worth the name).
        for peaks in &out.output.spans {
            let (rail, span) = peaks.name.split_once('.').unwrap();
            let span = span.parse::<f64>().unwrap() - 1.0;
            let side = if rail == "outer" { "left" } else { "right" };
            let expected: f64 = MAGNETS
                .iter()
                .enumerate()
                .filter(|(j, m)| m.ends_with(side) && (along[*j] / l).floor() == span)
                .map(|(j, _)| corner * beam_influence(l / 2.0, along[j] - span * l, l, ei))
                .sum();
            let w = peaks.deflection;
            assert!(
                (w - expected).abs() <= 5e-4 * expected,
                "x = {x}: span {} sags {w} m at midspan, the beam {expected} m",
                peaks.name
            );
            if expected > 0.0 {
                assert!((peaks.dynamic_amplification() - 1.0).abs() < 1e-3, "{peaks:?}");
                assert!(peaks.acceleration < 1e-2, "{peaks:?}");
            }
        }
        assert_eq!(out.output.spans.len(), 12);
        let rigid_out = run(&rigid).unwrap();
        let lowered = *column(&rigid_out.record, "z").last().unwrap() - last("z");
        let mean_sag: f64 =
            MAGNETS.iter().map(|m| last(&format!("rail_deflection.{m}"))).sum::<f64>() / 4.0;
        assert!(
            (lowered - mean_sag).abs() < 0.01 * mean_sag,
            "x = {x}: lowered {lowered} m on spans sagging {mean_sag} m"
        );
    }
}

/// Deflection at x of a girder over two spans of `l`, pinned at 0, l and 2 l, under a unit force
/// at a \[m/N\]: by the force method, the beam over 2 l less the middle pier's reaction R times
/// its influence, R the force that brings the middle back to zero.
fn two_span_influence(x: f64, a: f64, l: f64, ei: f64) -> f64 {
    let reaction = beam_influence(l, a, 2.0 * l, ei) / beam_influence(l, l, 2.0 * l, ei);
    beam_influence(x, a, 2.0 * l, ei) - reaction * beam_influence(x, l, 2.0 * l, ei)
}

/// Levitating at rest on girders continuous over two spans each (`"support": "continuous"`):
/// the rail under each head sags as the two-span beam under the corners' loads says (the force
/// method on the closed form above, not the girder's own elements), to the truncation of 12
/// modes a span; a head on one span lifts the next span of its girder and leaves the next
/// girder straight. Once with the heads on two girders, once with them on one span.
#[test]
fn levitating_at_rest_continuous_girders_sag_as_two_span_beams() {
    let (l, ei, mass_per_length) = (2.0, 1.83e6, 25.0);
    let spans = json!({ "start": 0.0, "length": l, "count": 6, "mass_per_length": mass_per_length,
                        "bending_stiffness": ei, "damping_ratio": 0.05, "modes": 12,
                        "support": "continuous", "spans_per_girder": 2 });
    for x in [-6.0, -5.0] {
        let flexible = at_rest(spans.clone(), x, 0.3, 10);
        let corner = flexible.geometry().mass() * flexible.gravity() / 4.0;
        let out = run(&flexible).unwrap();
        assert!(out.output.error().is_none(), "{:?}", out.output.stop);
        let last = |name: &str| *column(&out.record, name).last().unwrap();
        let along: Vec<f64> =
            MAGNETS.iter().map(|m| last(&format!("point_x.{m}")) + 10.0).collect();
        let girder = |s: f64| (s / (2.0 * l)).floor();
        for (i, m) in MAGNETS.iter().enumerate() {
            let g = girder(along[i]);
            let side = |name: &str| name.ends_with("left");
            let expected: f64 = MAGNETS
                .iter()
                .enumerate()
                .filter(|(j, other)| side(other) == side(m) && girder(along[*j]) == g)
                .map(|(j, _)| {
                    corner
                        * two_span_influence(along[i] - g * 2.0 * l, along[j] - g * 2.0 * l, l, ei)
                })
                .sum();
            let w = last(&format!("rail_deflection.{m}"));
            assert!(
                (w - expected).abs() < 1e-3 * expected,
                "x = {x}: {m} sags {w} m, the two-span beam {expected} m"
            );
            let gap = last(&format!("air_gap.{m}"));
            assert!((gap - 2.5e-3).abs() < 2e-8, "x = {x}: {m} gap {gap} m");
        }
        // The midspans: the loaded spans sag, their girders' other spans lift, and the
        // girders without a head stay straight.
        for peaks in &out.output.spans {
            let (rail, span) = peaks.name.split_once('.').unwrap();
            let span = span.parse::<f64>().unwrap() - 1.0;
            let side = if rail == "outer" { "left" } else { "right" };
            let on =
                |j: usize, m: &str| m.ends_with(side) && girder(along[j]) == (span / 2.0).floor();
            let expected: f64 = MAGNETS
                .iter()
                .enumerate()
                .filter(|(j, m)| on(*j, m))
                .map(|(j, _)| {
                    let g = (span / 2.0).floor() * 2.0 * l;
                    corner * two_span_influence(span * l + l / 2.0 - g, along[j] - g, l, ei)
                })
                .sum();
            // The peak is the largest downward deflection seen: a lifted span's is its start
            // at 0 m, or the little it sagged while the spans settled.
            if expected > 0.0 {
                let w = peaks.deflection;
                assert!(
                    (w - expected).abs() <= 1e-3 * expected,
                    "x = {x}: {} {w} {expected}",
                    peaks.name
                );
            } else {
                assert!(
                    peaks.deflection < 1e-3 * corner * beam_influence(l, l, 2.0 * l, ei),
                    "{peaks:?}"
                );
            }
        }
    }
}

/// Rails that bend sideways (`lateral_bending_stiffness`, 2e4 N m², first lateral mode 11 Hz):
/// the vehicle released levitating 1 mm to the left and turned by 2 mrad sways and yaws on its
/// guidance forces, and the rails' sideways deflection under every head, at every row, is what
/// the spans' lateral modes give when driven by the recorded guidance forces (the force on the
/// rail the opposite of the vehicle's, at the heads' recorded positions): integrated here again,
/// span by span with the closed-form modes of a simply supported beam of that stiffness, from
/// straight rails at the start. The lateral offsets are the heads' offsets from the ideal centre
/// lines less that deflection, and the vertical sag is the one without lateral bending.
#[test]
fn rails_that_bend_sideways_follow_the_guidance_forces() {
    let (l, ei_lateral, mu, zeta, modes) = (2.0, 2e4, 25.0, 0.02, 4);
    let spans = json!({ "start": 0.0, "length": l, "count": 6, "mass_per_length": mu,
                        "bending_stiffness": 1.83e6, "lateral_bending_stiffness": ei_lateral,
                        "damping_ratio": zeta, "modes": modes });
    let start = |s: &mut Value| {
        s["start"] = json!({ "position": [-5.0, 2.501], "yaw": 0.002, "levitating": true });
    };
    let bent = {
        let mut scenario = at_rest(spans.clone(), -5.0, 0.6, 1).to_value().clone();
        start(&mut scenario);
        edited("flexible-guideway.json", |s| *s = scenario)
    };
    let out = run(&bent).unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    let time = column(&out.record, "time");
    let span = maglev_plant::track::Span::new(l, mu, ei_lateral, zeta, modes).unwrap();
    let guideway = bent.guideway();
    let mut largest: f64 = 0.0;
    for rail in [maglev_plant::track::Rail::Inner, maglev_plant::track::Rail::Outer] {
        // The left magnets run under the outer rail.
        let side = if rail == maglev_plant::track::Rail::Outer { "left" } else { "right" };
        let heads: Vec<&str> = MAGNETS.iter().copied().filter(|m| m.ends_with(side)).collect();
        let along: Vec<Vec<f64>> = heads
            .iter()
            .map(|m| {
                column(&out.record, &format!("point_x.{m}")).iter().map(|x| x + 10.0).collect()
            })
            .collect();
        let pulls: Vec<Vec<f64>> = heads
            .iter()
            .map(|m| {
                column(&out.record, &format!("guidance_force.{m}")).iter().map(|f| -f).collect()
            })
            .collect();
        // Every span's lateral modes, by RK4 at the rows' spacing with the forces and positions
        // interpolated linearly between rows.
        let mut q = vec![[0.0; 2]; 6 * modes];
        let forcing = |k: usize, frac: f64, j: usize, n: usize| -> f64 {
            (0..heads.len())
                .map(|h| {
                    let at = |r: usize| (along[h][r], pulls[h][r]);
                    let ((s0, f0), (s1, f1)) = (at(k), at((k + 1).min(time.len() - 1)));
                    let (s, f) = (s0 + frac * (s1 - s0), f0 + frac * (f1 - f0));
                    f * span.mode_shape(n + 1, s - j as f64 * l)
                })
                .sum::<f64>()
                / span.modal_mass()
        };
        let mut worst: f64 = 0.0;
        // Each span's largest sideways deflection and acceleration at midspan, where the
        // shapes are 1, 0, -1, 0, ...
        let mut midspan_peaks = [(0.0f64, 0.0f64); 6];
        for k in 0..time.len() {
            for (j, peaks) in midspan_peaks.iter_mut().enumerate() {
                let (mut v, mut a) = (0.0, 0.0);
                for n in 0..modes {
                    let shape = [1.0, 0.0, -1.0, 0.0][n % 4];
                    let w = span.natural_frequency(n + 1);
                    let [x, rate] = q[j * modes + n];
                    v += shape * x;
                    a += shape * (forcing(k, 0.0, j, n) - 2.0 * zeta * w * rate - w * w * x);
                }
                *peaks = (peaks.0.max(v.abs()), peaks.1.max(a.abs()));
            }
            for (h, m) in heads.iter().enumerate() {
                let s = along[h][k];
                let j = (s / l).floor() as usize;
                let v: f64 = (0..modes)
                    .map(|n| q[j * modes + n][0] * span.mode_shape(n + 1, s - j as f64 * l))
                    .sum();
                let recorded = column(&out.record, &format!("rail_lateral_deflection.{m}"))[k];
                worst = worst.max((recorded - v).abs());
                largest = largest.max(v.abs());
            }
            if k + 1 == time.len() {
                break;
            }
            let dt = time[k + 1] - time[k];
            for j in 0..6 {
                for n in 0..modes {
                    let w = span.natural_frequency(n + 1);
                    let rate = |frac: f64, [x, v]: [f64; 2]| -> [f64; 2] {
                        [v, forcing(k, frac, j, n) - 2.0 * zeta * w * v - w * w * x]
                    };
                    let x0 = q[j * modes + n];
                    let add =
                        |a: [f64; 2], b: [f64; 2], by: f64| [a[0] + by * b[0], a[1] + by * b[1]];
                    let k1 = rate(0.0, x0);
                    let k2 = rate(0.5, add(x0, k1, dt / 2.0));
                    let k3 = rate(0.5, add(x0, k2, dt / 2.0));
                    let k4 = rate(1.0, add(x0, k3, dt));
                    q[j * modes + n] = [
                        x0[0] + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                        x0[1] + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
                    ];
                }
            }
        }
        assert!(worst < 1e-3 * largest, "{rail:?}: {worst:e} m off, of {largest:e} m");
        // The summary's sideways peaks are those of the same modes.
        let rail_name = if rail == maglev_plant::track::Rail::Outer { "outer" } else { "inner" };
        let deepest = midspan_peaks.iter().fold(0.0f64, |m, p| m.max(p.0));
        let hardest = midspan_peaks.iter().fold(0.0f64, |m, p| m.max(p.1));
        for (j, (v, a)) in midspan_peaks.iter().enumerate() {
            let name = format!("{rail_name}.{}", j + 1);
            let peaks = out.output.spans.iter().find(|s| s.name == name).unwrap();
            let lateral = peaks.lateral.expect("sideways peaks on rails that bend sideways");
            assert!((lateral.deflection - v).abs() < 1e-3 * deepest, "{name}: {lateral:?}, {v:e}");
            assert!(
                (lateral.acceleration - a).abs() < 1e-2 * hardest,
                "{name}: {lateral:?}, {a:e} m/s²"
            );
        }
        assert!(deepest > 1e-7, "{rail:?}: the spans hardly bent at midspan ({deepest:e} m)");
        // The lateral offsets lose the deflection.
        for m in &heads {
            let point = bent.geometry().points().iter().find(|p| p.name == *m).unwrap();
            let body = nalgebra::Vector3::from(point.position);
            let pose: Vec<Vec<f64>> = ["x", "y", "z", "alpha", "beta", "gamma"]
                .iter()
                .map(|c| column(&out.record, c))
                .collect();
            let offsets = column(&out.record, &format!("lateral_offset.{m}"));
            let bend = column(&out.record, &format!("rail_lateral_deflection.{m}"));
            for k in (0..time.len()).step_by(50) {
                let y = nalgebra::Vector6::from_fn(|i, _| pose[i][k]);
                let p =
                    nalgebra::Vector3::new(y[0], y[1], y[2]) + maglev_dynamics::rotation(&y) * body;
                let expected = guideway.lateral_offset(rail, &p) - bend[k];
                assert!((offsets[k] - expected).abs() < 1e-12, "{m} at {}", time[k]);
            }
        }
    }
    assert!(largest > 1e-6, "the rails hardly bent: {largest:e} m");
    // The vertical sag is that of the same spans without lateral bending, but for the little
    // the sway, a little different, changes the vertical forces (0.2 % here).
    let mut straight = bent.to_value().clone();
    straight["guideway"]["spans"].as_object_mut().unwrap().remove("lateral_bending_stiffness");
    let straight = edited("flexible-guideway.json", |s| *s = straight);
    let plain = run(&straight).unwrap();
    assert!(plain.record.column("rail_lateral_deflection.magnet_front_left").is_none());
    assert!(plain.output.spans.iter().all(|s| s.lateral.is_none()));
    for m in MAGNETS {
        let name = format!("rail_deflection.{m}");
        let d = largest_difference(&column(&out.record, &name), &column(&plain.record, &name));
        assert!(d < 1e-2 * column(&plain.record, &name)[0], "{m}: {d:e}");
    }
}

/// Rails on light 80 x 80 x 5 mm box girders (EI = 2.4e5 N m², 20 kg/m, 2 % damping, second mode
/// 172 Hz): the controllers that hold the vehicle on rigid rails pump the spans' second modes,
/// four modes of the closed loop near 180 Hz grow. `maglev design` says so, naming the spans;
/// the vehicle levitating at rest, symmetric, rings in the loop's heave alone (every head's rail
/// alike), and its sag grows at that mode's rate and frequency, to 1 % and 0.1 % (0.07 % and 0.002 % here).
#[test]
fn the_spans_modes_grow_in_the_levitation_loop_as_the_linearisation_predicts() {
    let spans = json!({ "start": 0.0, "length": 2.0, "count": 6, "mass_per_length": 20.0,
                        "bending_stiffness": 2.4e5, "damping_ratio": 0.02, "modes": 4 });
    let s = at_rest(spans, -6.0, 1.0, 1);
    let design = controller_design(&s).unwrap();
    let err = check_whole_loop(&s, &design).unwrap_err();
    assert!(matches!(err, LinearisationError::UnstableOnSpans { .. }), "{err}");
    assert!(err.to_string().contains("guideway.spans"), "{err}");
    let (lin, whole) = design_closed_loop(&s, &design).unwrap();
    assert!(lin.states.iter().any(|n| n == "span_mode_rate.outer.3.2"), "{:?}", lin.states);
    let growing: Vec<_> =
        whole.s_plane().into_iter().filter(|p| p.re > 0.0 && p.im > 0.0).collect();
    assert!(!growing.is_empty());
    let out = run(&s).unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    let t = column(&out.record, "time");
    let sag: Vec<Vec<f64>> =
        MAGNETS.iter().map(|m| column(&out.record, &format!("rail_deflection.{m}"))).collect();
    let heave: Vec<f64> = (0..t.len())
        .filter(|&k| (0.3..0.9).contains(&t[k]))
        .map(|k| sag.iter().map(|w| w[k]).sum())
        .collect();
    let (growth, frequency) = fit_mode(&heave, 1.0 / 5000.0);
    println!("simulated growth {growth:.4} 1/s at {frequency:.2} rad/s; predicted {growing:?}");
    let matched = growing
        .iter()
        .find(|p| (growth - p.re).abs() < 0.01 * p.re && (frequency - p.im).abs() < 1e-3 * p.im);
    assert!(
        matched.is_some(),
        "simulated growth {growth} 1/s at {frequency} rad/s; predicted {growing:?}"
    );
}

/// A span that is not physical, or a layout the reader cannot take, is refused before the run
/// with the scenario file, the field and the reason; the open-loop plant (of the FMU and
/// Python) and the linear model of chosen inputs take the spans but refuse rail joints,
/// naming it.
#[test]
fn spans_that_cannot_be_run_are_refused_naming_file_and_field() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/flexible-guideway.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let cases: [(&str, Value, &str); 7] = [
        ("bending_stiffness", json!(-2.4e5), "positive"),
        ("mass_per_length", json!(0.0), "positive"),
        ("damping_ratio", json!(1.0), "damping_ratio"),
        ("modes", json!(0), "modes"),
        ("support", json!("clamped"), "simply_supported"),
        ("lengths", json!([2.0, 2.0]), "not both"),
        ("spans_per_girder", json!(2), "continuous"),
    ];
    for (field, value, reason) in cases {
        let mut s: Value = serde_json::from_str(&text).unwrap();
        s["guideway"]["spans"][field] = value;
        let doc = Document::parse(&path, &s.to_string()).unwrap();
        let e = Scenario::from_document(&doc).unwrap_err().to_string();
        assert!(e.contains("flexible-guideway.json"), "{field}: {e}");
        assert!(e.contains(&format!("guideway.spans.{field}")), "{field}: {e}");
        assert!(e.contains(reason), "{field}: {e}");
    }
    let scenario = Scenario::read(&path).unwrap();
    // The open-loop plant (of the FMU and Python) and the linear model of chosen inputs take
    // the spans (their modes are among their states) and an irregular profile, but not yet
    // rail joints.
    let plant = maglev_sim::OpenLoopPlant::new(&scenario).unwrap();
    let names = plant.state_names();
    assert_eq!(names.len(), plant.vehicle_states() + 2 * 48, "{names:?}");
    assert_eq!(names[plant.vehicle_states()], "span_mode.inner.1.1");
    let request = maglev_sim::LinearModelRequest::default();
    let model = maglev_sim::linear_model(&scenario, None, &request).unwrap();
    assert!(model.states.iter().any(|s| s == "span_mode.inner.1.1"), "{:?}", model.states);
    let irregular = scenario
        .edited(|json| {
            json["guideway"]["irregularity"] =
                json!({ "roughness": 1e-8, "cutoff": 0.8, "roll_off": 0.02 })
        })
        .unwrap();
    maglev_sim::OpenLoopPlant::new(&irregular).unwrap();
    let jointed = scenario
        .edited(|json| {
            json["guideway"]["irregularity"] =
                json!({ "joints": { "spacing": 0.25, "start": 4.1, "height_rms": 1e-5 } })
        })
        .unwrap();
    let e = maglev_sim::linear_model(&jointed, None, &request).unwrap_err().to_string();
    assert!(e.contains("flexible-guideway.json") && e.contains("irregularity.joints"), "{e}");
    let e = maglev_sim::OpenLoopPlant::new(&jointed).err().expect("refused").to_string();
    assert!(e.contains("flexible-guideway.json") && e.contains("irregularity.joints"), "{e}");
}
