//! The programs of the shipped geometries: the comparison counts of `generate::counts` are
//! those of separately built programs, `generate` emits the programs of `programs`, and the
//! operation counts stay within the limits.
use std::path::Path;

use codegen::generate::{counts, generate, program, programs, Selection};
use codegen::geometry::Geometry;

fn geometry(name: &str) -> Geometry {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry").join(name);
    Geometry::read(&path).unwrap()
}

#[test]
fn comparison_counts_are_those_of_separate_programs() {
    for name in ["conveyor.json", "test-vehicle.json"] {
        let g = geometry(name);
        let (d, p) = programs(&g).unwrap();
        let mk = Selection { generalized_forces: false, ..Selection::EQUATIONS };
        let all = Selection { kinematics: true, ..Selection::EQUATIONS };
        let separate = (
            program(&d, mk).counts(),
            program(&d, Selection::EQUATIONS).counts(),
            program(&d, all).counts(),
        );
        assert_eq!(counts(&d), separate, "{name}");
        let generated = generate(&g, &codegen::emit::EmitOptions::default()).unwrap();
        assert_eq!(generated.programs.equations, p.equations, "{name}");
        assert_eq!(generated.programs.kinematics, p.kinematics, "{name}");
        assert_eq!(generated.summary.equations, p.equations.counts(), "{name}");
    }
}

#[test]
fn operation_counts_stay_within_limits() {
    // M + k at most 200 operations and 6 sin/cos (the issue); the test vehicle at most
    // 195 / 299 / 503 (M + k, with g, with the point kinematics).
    for (name, limits) in
        [("conveyor.json", [200, 316, 508]), ("test-vehicle.json", [195, 299, 503])]
    {
        let (d, _) = programs(&geometry(name)).unwrap();
        let (mk, eq, all) = counts(&d);
        assert!(mk.trig <= 6, "{name}: {mk:?}");
        for (c, limit) in [mk, eq, all].iter().zip(limits) {
            assert!(c.operations() <= limit, "{name}: {c:?} above {limit}");
        }
    }
}
