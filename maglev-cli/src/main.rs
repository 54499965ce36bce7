//! The `maglev` command-line tool; see `maglev --help`.
#![forbid(unsafe_code)]

mod cli;

fn main() {
    std::process::exit(cli::run(std::env::args_os()));
}
