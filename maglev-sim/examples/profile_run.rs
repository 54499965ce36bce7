//! Runs a scenario N times without output (for profilers and quick timings):
//! `profile_run SCENARIO [N]` prints the fastest and the median run.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = maglev_sim::Scenario::read(std::path::Path::new(&args[1])).unwrap();
    let n: usize = args.get(2).map_or(1, |s| s.parse().unwrap());
    let mut best = f64::INFINITY;
    let mut times = Vec::new();
    for _ in 0..n {
        let t = std::time::Instant::now();
        let out = maglev_sim::run(&scenario).unwrap();
        assert!(out.output.error().is_none());
        let e = t.elapsed().as_secs_f64() * 1e3;
        best = best.min(e);
        times.push(e);
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    eprintln!("min {best:.2} ms median {:.2} ms", times[times.len() / 2]);
}
