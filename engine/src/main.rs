//! The `armsweep` binary.

mod cli;

use clap::Parser;

fn main() {
    let parsed = cli::Cli::parse();
    if let Err(e) = cli::run(parsed) {
        if !e.message().is_empty() {
            eprintln!("error: {}", e.message());
        }
        std::process::exit(e.exit_code());
    }
}
