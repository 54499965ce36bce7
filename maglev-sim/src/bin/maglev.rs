//! The `maglev` command-line tool.
fn main() {
    eprintln!("maglev: not yet implemented");
    std::process::exit(2);
}
