//! The derivation's self-checks catch a wrong result.
use std::path::Path;

use maglev_cas::{check, derive};
use maglev_cas::{Expr, Symbol};
use maglev_geometry::Geometry;

fn derivation() -> maglev_cas::Derivation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    derive(&Geometry::read(&path).unwrap()).unwrap()
}

#[test]
fn self_checks_reject_wrong_results() {
    assert!(check(&derivation()).is_ok());

    let mut d = derivation();
    d.mass_matrix[3][0] = d.mass_matrix[3][0].add(&Expr::symbol(Symbol::Mass));
    assert!(check(&d).unwrap_err().0.contains("symmetric"));

    let mut d = derivation();
    d.mass_matrix[4][4] = d.mass_matrix[4][4].add(&Expr::symbol(Symbol::Rate(1)));
    assert!(check(&d).unwrap_err().0.contains("rates"));

    let mut d = derivation();
    d.gyroscopic[2] = d.gyroscopic[2].add(&Expr::symbol(Symbol::Gravity));
    assert!(check(&d).unwrap_err().0.contains("zero at Yd = 0"));

    let mut d = derivation();
    d.gyroscopic[1] = d.gyroscopic[1].add(&Expr::symbol(Symbol::Acceleration(0)));
    assert!(check(&d).unwrap_err().0.contains("accelerations"));

    // Point 11 shares its place with no other, point 5 (a motor) with point 1 (a magnet),
    // whose kinematics are checked first.
    for p in [11, 5] {
        let mut d = derivation();
        d.velocities[p][2] = d.velocities[p][2].add(&Expr::symbol(Symbol::Rate(4)));
        assert!(check(&d).unwrap_err().0.contains(&format!("velocity of point {p}")), "{p}");
    }
}
