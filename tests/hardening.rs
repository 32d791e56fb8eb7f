//! Hardening, round 2 (issue 19): hostile and unlucky input is refused with
//! exit code 2 and a message that names what is wrong, never a panic, a hang
//! or a script that runs something else.

mod common;

use std::path::{Path, PathBuf};

use common::armsweep;

/// 1,280 short cases: 20 chunks of 64.
const STUDY: &str = "[study]\nname = \"hard\"\n[base]\nduration = 0.2\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 64 }\nmotor.gear_ratio = { start = 10, stop = 60, num = 20 }\n";

fn study(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `args`, expects exit code 2 and `needle` in the error.
fn refused(args: &[&str], needle: &str) {
    let o = armsweep(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert!(
        stderr(&o).contains(needle),
        "{args:?}: wanted `{needle}` in\n{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn slurm_refuses_control_characters_and_quotes_paths() {
    let d = common::fresh_dir("hardening", "slurm-inject");
    let f = study(&d, STUDY);
    let f = f.to_str().unwrap();
    let canary = d.join("pwned");
    let injected = format!("x\ntouch {}", canary.display());
    let out = d.join("out");
    let out = out.to_str().unwrap();
    for flag in ["--partition", "--account", "--mem"] {
        refused(
            &["slurm", f, "--tasks", "2", "--out", out, flag, &injected],
            "a newline is not allowed",
        );
        refused(
            &["slurm", f, "--tasks", "2", "--out", out, flag, "a b"],
            "a space is not allowed",
        );
    }
    let bad_out = format!("{}/a\ntouch {}", d.display(), canary.display());
    refused(
        &["slurm", f, "--tasks", "2", "--out", &bad_out],
        "a newline in a path",
    );
    refused(
        &["slurm", f, "--tasks", "2", "--out", out, "--time", "1\n:00"],
        "--time",
    );
    assert!(!Path::new(out).exists(), "nothing written after a refusal");
    // A folder with a space, quotes and a % survives into #SBATCH --output.
    let odd = d.join("o d'd\"%x");
    let o = armsweep(&["slurm", f, "--tasks", "2", "--out", odd.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let array = std::fs::read_to_string(odd.join("_slurm/array.sbatch")).unwrap();
    let expected = format!(
        "#SBATCH --output=\"{}/_slurm/task-%A_%a.out\"",
        odd.display()
            .to_string()
            .replace('"', "\\\"")
            .replace('%', "%%")
    );
    assert!(array.lines().any(|l| l == expected), "{expected}\n{array}");
    // No line of the header is anything but a comment or #SBATCH.
    for line in array.lines().skip(1).take_while(|l| !l.is_empty()) {
        assert!(line.starts_with('#'), "{line}");
    }
    assert!(!canary.exists());
}

#[test]
fn slurm_checks_its_numbers() {
    let d = common::fresh_dir("hardening", "slurm-args");
    let f = study(&d, STUDY);
    let f = f.to_str().unwrap();
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let base = ["slurm", f, "--out", out];
    let with = |extra: &[&'static str]| -> Vec<String> {
        base.iter()
            .map(|s| s.to_string())
            .chain(extra.iter().map(|s| s.to_string()))
            .collect()
    };
    let cases: &[(&[&str], &str)] = &[
        (&["--tasks", "64"], "has 20 chunks"),
        (&["--tasks", "2", "--max-running", "0"], "--max-running 0"),
        (&["--tasks", "2", "--time", "00:01:00"], "sent SIGTERM 90 s"),
        (
            &["--tasks", "2", "--grace", "18446744073709551615"],
            "--grace",
        ),
        (
            &["--tasks", "2", "--time", "99999999999999999:00:00"],
            "--time",
        ),
        (
            &["--tasks", "2", "--time", "5124095576030431:00:00"],
            "--time",
        ),
        (&["--tasks", "2", "--time", "01:75:00"], "below 60"),
        (
            &["--tasks", "2", "--cpus-per-task", "18446744073709551615"],
            "--cpus-per-task",
        ),
    ];
    for (extra, needle) in cases {
        let args = with(extra);
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        refused(&args, needle);
    }
    // The largest useful layout is accepted, with a finite estimate.
    let o = armsweep(
        &with(&["--tasks", "20", "--time", "2-00:00:00"])
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(!text.contains("inf") && !text.contains("NaN"), "{text}");
    let array = std::fs::read_to_string(Path::new(out).join("_slurm/array.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --time=2-00:00:00"), "{array}");
}

#[test]
fn an_idle_shard_says_it_has_nothing_to_do() {
    let d = common::fresh_dir("hardening", "idle-shard");
    let f = study(&d, STUDY);
    let out = d.join("out");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "30/64",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stderr(&o);
    assert!(text.contains("none of them this shard's"), "{text}");
    assert!(
        !text.contains("already done") && !text.contains("0 rows"),
        "{text}"
    );
}
