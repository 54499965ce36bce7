//! Prints operation counts after CSE for a geometry file.
fn main() {
    let path = std::env::args().nth(1).expect("usage: counts GEOMETRY.json");
    let g = codegen::geometry::Geometry::read(std::path::Path::new(&path)).unwrap();
    let ((d, p), t) = codegen::generate::timed(|| codegen::generate::programs(&g).unwrap());
    let (mk, eq, all) = codegen::generate::counts(&d);
    println!("M+k: {mk:?} ops {}", mk.operations());
    println!("M+k+g: {eq:?} ops {}", eq.operations());
    println!("all: {all:?} ops {}", all.operations());
    if std::env::var("DUMP").is_ok() {
        dump(&codegen::generate::program(
            &d,
            codegen::generate::Selection {
                generalized_forces: false,
                ..codegen::generate::Selection::EQUATIONS
            },
        ));
    }
    println!(
        "equations {} kinematics {} in {t:?}",
        p.equations.counts().operations(),
        p.kinematics.counts().operations()
    );
}

#[allow(dead_code)]
fn dump(p: &codegen::program::Program) {
    use codegen::program::Instruction::*;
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
