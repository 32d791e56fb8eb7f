//! The `armsweep` binary: argument parsing (clap), progress output
//! (indicatif), human-readable output and exit codes. It only wires the
//! library crates: armsweep-core (one case), armsweep-study (parameters,
//! study files, runner, Parquet) and armsweep-report (report and match).

/// `eprintln!` for every module below: a diagnostic that cannot be written
/// (standard error on a full disk, `2>/dev/full`) is dropped instead of
/// panicking, so that a run is not killed by its log (the exit code still
/// says how the command ended). It shadows the standard macro by being
/// defined before the modules.
macro_rules! eprintln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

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

use std::io::Write;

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
    let parsed = match app::Cli::try_parse() {
        Ok(parsed) => parsed,
        Err(e) => exit_for_clap(&e),
    };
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
    // What is still buffered is part of the output: a failure to write it
    // fails the command as a failed `println!` would.
    let result = result.and_then(|()| {
        std::io::stdout()
            .flush()
            .map_err(|why| CliError::Runtime(format!("cannot write to standard output: {why}")))
    });
    if let Err(e) = result {
        if !e.message().is_empty() {
            // Text from an input in the message (a name, a path, a file's
            // line) sends no escape sequence or reordering to the terminal.
            eprintln!("error: {}", armsweep_study::text::terminal(e.message()));
        }
        std::process::exit(e.exit_code());
    }
}

/// Ends the process for what clap returned instead of arguments: `--help`
/// and `--version` print on stdout and exit 0, usage errors print on stderr
/// and exit 2; a help text that cannot be written (`--help > /dev/full`) is
/// an I/O failure (exit 1), as for every other command.
fn exit_for_clap(e: &clap::Error) -> ! {
    let printed = e.print().and_then(|()| {
        if e.use_stderr() {
            Ok(())
        } else {
            std::io::stdout().flush()
        }
    });
    match printed {
        Err(why) if !e.use_stderr() => {
            eprintln!("error: cannot write to standard output: {why}");
            std::process::exit(1)
        }
        _ => std::process::exit(e.exit_code()),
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
