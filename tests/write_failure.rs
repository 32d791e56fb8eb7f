//! A run whose parts cannot be written stops at the first write error
//! instead of simulating every remaining chunk. The disk is "full" through
//! the file-size limit (RLIMIT_FSIZE, with SIGXFSZ ignored, so a write past
//! the limit fails with EFBIG). The limit is set only in a child process
//! (this test binary run again, its output a pipe, which the limit does not
//! touch), so neither this process nor a log file it writes to is affected.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use armsweep_study::{parse, run, Progress, RunError, RunOptions, Shard};

/// The largest case count any progress report gave.
struct MostCases(AtomicU64);

impl Progress for MostCases {
    fn case_done(&self, done: u64, _counts: armsweep_study::StatusCounts) {
        self.0.fetch_max(done, Ordering::Relaxed);
    }
}

const CHILD: &str = "ARMSWEEP_FULL_DISK_CHILD";

#[test]
fn a_failed_part_write_stops_the_run() {
    if std::env::var_os(CHILD).is_some() {
        return full_disk_run();
    }
    use std::os::unix::process::CommandExt;
    let mut child = std::process::Command::new(std::env::current_exe().unwrap());
    child
        .args([
            "--exact",
            "a_failed_part_write_stops_the_run",
            "--nocapture",
        ])
        .env(CHILD, "1");
    // SAFETY: async-signal-safe libc calls between fork and exec.
    unsafe {
        child.pre_exec(|| {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let limit = libc::rlimit {
                rlim_cur: 6 * 1024,
                rlim_max: libc::RLIM_INFINITY,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let out = child.output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{text}");
    assert!(text.contains("simulated after the disk filled"), "{text}");
}

/// The run under the file-size limit (in the child).
fn full_disk_run() {
    // 64 chunks of 64 short cases.
    let text = r#"
[study]
name = "full-disk"
[base]
duration = 0.5
[grid]
trajectory.omega = { start = 0.5, stop = 16.0, num = 64, scale = "log" }
payload_error = { start = 0.0, stop = 0.2, num = 64 }
"#;
    let study = parse(Path::new("full-disk.toml"), text).unwrap();
    let total = study.total().unwrap();
    assert_eq!(total, 4096);
    let dir = std::env::temp_dir().join(format!("armsweep-full-disk-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = RunOptions {
        out_dir: dir.clone(),
        threads: 1,
        resume: false,
        force: false,
        calibrate: false,
        shard: Shard::WHOLE,
        stop: None,
    };
    let progress = MostCases(AtomicU64::new(0));
    let result = run(&study, &opts, &progress);
    let ran = progress.0.load(Ordering::Relaxed);
    let _ = std::fs::remove_dir_all(&dir);
    match result {
        Err(RunError::Io { .. }) | Err(RunError::Write(_)) => {}
        Err(e) => panic!("expected a write error, got {e}"),
        Ok(summary) => panic!("the run succeeded: {} rows", summary.rows),
    }
    // The first part fails; the worker may have simulated the chunks the
    // channel holds (2 per thread) and the one in flight, not the other 60.
    assert!(
        ran <= 4 * 64,
        "{ran} of {total} cases simulated after the disk filled"
    );
    println!("{ran} of {total} cases simulated after the disk filled");
}
