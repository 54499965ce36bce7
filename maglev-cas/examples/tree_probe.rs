fn main() {
    for path in std::env::args().skip(1) {
        let g = maglev_geometry::Geometry::read(path.as_ref()).unwrap();
        let t = std::time::Instant::now();
        let d = maglev_cas::derive(&g).unwrap();
        let t_derive = t.elapsed();
        let p = maglev_cas::program(&d, maglev_cas::Selection::EQUATIONS);
        let t_cse = t.elapsed() - t_derive;
        println!(
            "{path}: n={} defs={} ops={} trig={} derive {:?} cse {:?}",
            d.coordinate_count,
            d.context.definitions().len(),
            p.counts().operations(),
            p.counts().trig,
            t_derive,
            t_cse
        );
    }
}
