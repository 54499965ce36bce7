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

fn tree_derivation() -> maglev_cas::Derivation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/reference-data/two-body.json");
    derive(&Geometry::read(&path).unwrap()).unwrap()
}

#[test]
fn the_tree_self_checks_reject_wrong_results() {
    let d = tree_derivation();
    assert_eq!(d.coordinate_count, 7);
    assert!(check(&d).is_ok());
    let rate = Expr::symbol(Symbol::Rate(6));
    type Corruption = fn(&mut maglev_cas::Derivation, &Expr);
    let corruptions: [(&str, Corruption); 7] = [
        ("M[6][6] depends on rates", |d, r| d.mass_matrix[6][6] = d.mass_matrix[6][6].add(r)),
        ("k[3] depends on accelerations", |d, _| {
            d.gyroscopic[3] = d.gyroscopic[3].add(&Expr::symbol(Symbol::Acceleration(6)))
        }),
        ("k[6] is", |d, _| d.gyroscopic[6] = d.gyroscopic[6].add(&Expr::symbol(Symbol::Mass))),
        ("velocity of point 4", |d, r| d.velocities[4][1] = d.velocities[4][1].add(r)),
        // A k that is zero at rest but wrong in motion breaks the energy identity.
        ("1/2 Yd^T M' Yd", |d, r| d.gyroscopic[6] = d.gyroscopic[6].add(&r.mul(r))),
        // So does a mass matrix with a wrong (rate-free) entry.
        ("1/2 Yd^T M' Yd", |d, _| {
            let q = Expr::symbol(Symbol::Sin(6));
            d.mass_matrix[6][6] = d.mass_matrix[6][6].add(&q);
        }),
        ("power of the applied forces", |d, _| {
            d.generalized_forces[6] =
                d.generalized_forces[6].add(&Expr::symbol(Symbol::Force(4, 2)))
        }),
    ];
    for (what, corrupt) in corruptions {
        let mut d = tree_derivation();
        corrupt(&mut d, &rate);
        let e = check(&d).unwrap_err();
        assert!(e.0.contains(what), "{what}: {e}");
    }
}
