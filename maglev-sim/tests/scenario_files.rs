//! Every default can be changed in the scenario file: here the magnet's circuit.

use std::path::Path;

use maglev_geometry::Document;
use maglev_sim::controller_design;
use maglev_sim::Scenario;

fn scenario(magnet: &str) -> Scenario {
    let geometry = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    let text = format!(
        r#"{{ "geometry": "{}", "magnet": {magnet}, "duration": 0.1 }}"#,
        geometry.display()
    );
    Scenario::from_document(&Document::parse("test.json".as_ref(), &text).unwrap()).unwrap()
}

#[test]
fn a_weaker_permanent_magnet_needs_more_current_at_the_operating_point() {
    let default = controller_design(&scenario(r#"{ "model": "hybrid" }"#)).unwrap();
    let weaker = controller_design(&scenario(
        r#"{ "model": "hybrid", "circuit": { "remanence": 1.0 }, "grid": { "delta_max": 0.005 } }"#,
    ))
    .unwrap();
    let (d, w) = (default.operating_point.current_linkage, weaker.operating_point.current_linkage);
    assert!(d.abs() < 50.0, "the default magnet carries the weight almost alone: {d} A");
    assert!(w > d + 100.0, "a weaker magnet needs more current linkage: {w} A vs {d} A");
}
