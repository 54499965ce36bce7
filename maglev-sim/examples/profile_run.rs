//! Runs a scenario N times without output (for profilers): `profile_run SCENARIO [N]`.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = maglev_sim::scenario::Scenario::read(std::path::Path::new(&args[1])).unwrap();
    let n: usize = args.get(2).map_or(1, |s| s.parse().unwrap());
    let t = std::time::Instant::now();
    for _ in 0..n {
        let out = maglev_sim::simulation::run(&scenario, &mut |_| {}).unwrap();
        assert!(out.error.is_none());
    }
    eprintln!("{:.1} ms per run", t.elapsed().as_secs_f64() * 1e3 / n as f64);
}
