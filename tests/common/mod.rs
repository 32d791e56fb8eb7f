//! Shared helpers for the integration tests that run the binary.

use std::process::{Command, Output};

/// Runs the `armsweep` binary built for these tests.
pub fn armsweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args(args)
        .output()
        .expect("binary runs")
}
