//! Prints operation counts after CSE for a geometry file.
fn main() {
    let path = std::env::args().nth(1).expect("usage: counts GEOMETRY.json");
    let g = maglev_geometry::Geometry::read(std::path::Path::new(&path)).unwrap();
    let ((d, p), t) = {
        let start = std::time::Instant::now();
        (maglev_cas::programs(&g).unwrap(), start.elapsed())
    };
    let (mk, eq, all) = maglev_cas::counts(&d);
    println!("M+k: {mk:?} ops {}", mk.operations());
    println!("M+k+g: {eq:?} ops {}", eq.operations());
    println!("all: {all:?} ops {}", all.operations());
    if std::env::var("DUMP").is_ok() {
        dump(&maglev_cas::program(
            &d,
            maglev_cas::Selection { generalized_forces: false, ..maglev_cas::Selection::EQUATIONS },
        ));
    }
    println!(
        "equations {} kinematics {} in {t:?}",
        p.equations.counts().operations(),
        p.kinematics.counts().operations()
    );
    // What selected_point_kinematics evaluates: the shared prefix, then the arm of each
    // chosen class of coincident points.
    let split = p.kinematics.split_by_point(g.points().len());
    println!("selected kinematics: prefix {} ops", split.prefix_counts.operations());
    for arm in &split.arms {
        let names: Vec<&str> =
            arm.points.iter().map(|&q| g.points()[q as usize].name.as_str()).collect();
        println!("  arm {:?} ({}): {} ops", arm.points, names.join(", "), arm.counts.operations());
    }
    let magnets: Vec<usize> = (0..g.points().len())
        .filter(|&i| g.points()[i].kind == maglev_geometry::PointKind::SupportMagnet)
        .collect();
    println!(
        "support magnets {magnets:?}: {} ops (all points: {})",
        split.cost(&magnets).operations(),
        p.kinematics.counts().operations()
    );
}

#[allow(dead_code)]
fn dump(p: &maglev_cas::Program) {
    use maglev_cas::Instruction::*;
    for (i, ins) in p.instructions.iter().enumerate() {
        let s = match *ins {
            Input(s) => format!("{s}"),
            Constant(b) => format!("{}", f64::from_bits(b)),
            Add(a, b) => format!("t{a} + t{b}"),
            Sub(a, b) => format!("t{a} - t{b}"),
            Mul(a, b) => format!("t{a} * t{b}"),
            Neg(a) => format!("-t{a}"),
        };
        println!("t{i} = {s}");
    }
    for (o, n) in &p.outputs {
        println!("{o:?} = t{n}");
    }
}
