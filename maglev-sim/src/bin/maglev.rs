//! The `maglev` command-line tool; see `maglev help`.
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = maglev_sim::cli::run(&args) {
        eprintln!("maglev: {e}");
        std::process::exit(e.exit_code());
    }
}
