//! Shared helpers for the integration tests that run the binary.

use std::process::{Command, Output};

/// Runs the `armsweep` binary built for these tests.
pub fn armsweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// An empty folder `armsweep-GROUP-PID-NAME` under the system's temporary
/// directory (removed first if a previous run left it).
#[allow(dead_code)] // not every test binary that includes this module needs it
pub fn fresh_dir(group: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("armsweep-{group}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
