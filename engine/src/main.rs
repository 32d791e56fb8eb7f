//! The `armsweep` binary.

mod cli;

use clap::Parser;

fn main() {
    let parsed = cli::Cli::parse();
    if let Err(e) = cli::run(parsed) {
        eprintln!("error: {}", e.message());
        std::process::exit(e.exit_code());
    }
}
