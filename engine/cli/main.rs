//! The `armsweep` binary: argument parsing (clap), progress output
//! (indicatif), human-readable output and exit codes. It only wires the
//! library crates: armsweep-core (one case), armsweep-study (parameters,
//! study files, runner, Parquet) and armsweep-report (report and match).

mod analysis;
mod app;
mod bench;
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
    // `println!` panics when stdout cannot be written (`> /dev/full`): that
    // is an I/O failure of the command, reported as one (exit 1), not a crash.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if stdout_failure(info.payload()).is_none() {
            default_hook(info);
        }
    }));
    let outcome = std::panic::catch_unwind(|| app::run(parsed));
    let result = match outcome {
        Ok(r) => r,
        Err(payload) => match stdout_failure(payload.as_ref()) {
            Some(why) => Err(CliError::Runtime(format!(
                "cannot write to standard output: {why}"
            ))),
            None => std::panic::resume_unwind(payload),
        },
    };
    if let Err(e) = result {
        if !e.message().is_empty() {
            eprintln!("error: {}", e.message());
        }
        std::process::exit(e.exit_code());
    }
}

/// The reason, if a panic is the standard library's "failed printing to stdout".
fn stdout_failure(payload: &(dyn std::any::Any + Send)) -> Option<String> {
    let text = payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))?;
    text.strip_prefix("failed printing to stdout: ")
        .map(|s| s.to_string())
}
