//! The derivation, evaluated symbol by symbol, against the independent reference data.
use std::path::Path;

use maglev_cas::derive;
use maglev_cas::{inertia_index, Symbol};
use maglev_geometry::Geometry;

fn main_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

#[test]
fn derivation_matches_reference_cases() {
    let dir = main_dir().join("tests/reference-data");
    let geometry = Geometry::read(&dir.join("test-vehicle.json")).unwrap();
    let t = std::time::Instant::now();
    let d = derive(&geometry).unwrap();
    eprintln!("derive: {:?}, {} definitions", t.elapsed(), d.context.definitions().len());
    let cases: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("test-vehicle-cases.json")).unwrap(),
    )
    .unwrap();
    for (n, case) in cases["cases"].as_array().unwrap().iter().enumerate() {
        let st = &case["state"];
        let v = |k: &str, i: usize| st[k][i].as_f64().unwrap();
        let y: Vec<f64> = (0..6).map(|i| v("Y", i)).collect();
        let yd: Vec<f64> = (0..6).map(|i| v("Yd", i)).collect();
        let g0 = st["g0"].as_f64().unwrap();
        let (mut m, mut h, mut inertia) = (geometry.mass(), [0.0; 3], geometry.inertia());
        if let Some(load) = st.get("load") {
            let ml = load["mass"].as_f64().unwrap();
            let p: Vec<f64> = (0..3).map(|i| load["position"][i].as_f64().unwrap()).collect();
            let pp: f64 = p.iter().map(|x| x * x).sum();
            m += ml;
            for i in 0..3 {
                h[i] += ml * p[i];
                for j in 0..3 {
                    inertia[i][j] += load["inertia"][i][j].as_f64().unwrap()
                        + ml * (if i == j { pp } else { 0.0 } - p[i] * p[j]);
                }
            }
        }
        let mut forces = vec![[0.0; 3]; geometry.points().len()];
        if let Some(f) = st.get("forces") {
            for (i, p) in geometry.points().iter().enumerate() {
                if let Some(x) = f.get(&p.name) {
                    for a in 0..3 {
                        forces[i][a] = x[a].as_f64().unwrap();
                    }
                }
            }
        }
        let value = |s: Symbol| match s {
            Symbol::Sin(i) => y[i as usize].sin(),
            Symbol::Cos(i) => y[i as usize].cos(),
            Symbol::Coordinate(i) => y[i as usize],
            Symbol::Rate(i) => yd[i as usize],
            Symbol::Acceleration(_) => f64::NAN,
            Symbol::Mass => m,
            Symbol::FirstMoment(i) => h[i as usize],
            Symbol::Inertia(k) => {
                let (i, j) = (0..3)
                    .flat_map(|i| (0..3).map(move |j| (i, j)))
                    .find(|&(i, j)| inertia_index(i, j) == k)
                    .unwrap();
                inertia[i][j]
            }
            Symbol::Force(p, a) => forces[p as usize][a as usize],
            Symbol::Gravity => g0,
            Symbol::Aux(_) => unreachable!(),
        };
        let e = &case["expected"];
        let close = |got: f64, want: f64, scale: f64, what: &str| {
            assert!(
                (got - want).abs() <= 1e-9 * scale.max(1.0),
                "case {n} {what}: got {got}, want {want}"
            );
        };
        let mscale = (0..6)
            .flat_map(|i| (0..6).map(move |j| (i, j)))
            .map(|(i, j)| e["mass_matrix"][i][j].as_f64().unwrap().abs())
            .fold(0.0, f64::max);
        for i in 0..6 {
            for j in 0..6 {
                close(
                    d.context.eval(&d.mass_matrix[i][j], &value),
                    e["mass_matrix"][i][j].as_f64().unwrap(),
                    mscale,
                    &format!("M[{i}][{j}]"),
                );
            }
        }
        for (key, exprs) in
            [("gyroscopic", &d.gyroscopic), ("generalized_forces", &d.generalized_forces)]
        {
            let scale = (0..6).map(|i| e[key][i].as_f64().unwrap().abs()).fold(0.0, f64::max);
            for i in 0..6 {
                close(
                    d.context.eval(&exprs[i], &value),
                    e[key][i].as_f64().unwrap(),
                    scale,
                    &format!("{key}[{i}]"),
                );
            }
        }
        for (p, point) in geometry.points().iter().enumerate() {
            for a in 0..3 {
                close(
                    d.context.eval(&d.positions[p][a], &value),
                    e["points"][&point.name]["position"][a].as_f64().unwrap(),
                    3.0,
                    "position",
                );
                close(
                    d.context.eval(&d.velocities[p][a], &value),
                    e["points"][&point.name]["velocity"][a].as_f64().unwrap(),
                    3.0,
                    "velocity",
                );
            }
        }
    }
}
