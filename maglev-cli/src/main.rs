//! The `maglev` command-line tool; see `maglev help`.
#![forbid(unsafe_code)]

mod cli;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = cli::run(&args) {
        eprintln!("maglev: {e}");
        std::process::exit(e.exit_code());
    }
}
