//! The `armsweep` binary: argument parsing (clap), progress output
//! (indicatif), human-readable output and exit codes. It only wires the
//! library crates: armsweep-core (one case), armsweep-study (parameters,
//! study files, runner, Parquet) and armsweep-report (report and match).

mod analysis;
mod app;
mod dynamics;
mod gui;
mod params;
mod progress;
mod simulate;
mod slurm;
mod study;

pub(crate) use app::{threads_or_all, CliError};

use clap::Parser;

fn main() {
    // A closed pipe (`armsweep params | head -1`) is a normal end: die of
    // SIGPIPE quietly, as `cat` and `ls` do, instead of panicking on the
    // failed write.
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition before any thread
    // starts has no memory-safety preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let parsed = app::Cli::parse();
    if let Err(e) = app::run(parsed) {
        if !e.message().is_empty() {
            eprintln!("error: {}", e.message());
        }
        std::process::exit(e.exit_code());
    }
}
