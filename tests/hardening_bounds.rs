//! Hardening, round 3 (issue 33), exits and bounds: every command fails
//! (exit 1) when its output cannot be written, no number in a study file
//! sizes an allocation beyond a stated bound (refused at its line, exit 2,
//! never an abort), `expand --count` estimates without running whole cases,
//! a search's `demand` is one of its axes, and errors show numbers short.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{armsweep, stderr, stdout};

fn study(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `armsweep ARGS` with its address space limited to 2 GB, so that an
/// allocation sized by the input fails at once rather than taking the
/// machine's memory (a regression aborts with SIGABRT, exit 134), and
/// killed (failing the test) if it runs for a minute.
fn limited(args: &[&str]) -> Output {
    limited_to(2_000_000, args)
}

/// [`limited`] to `kb` kilobytes of address space.
fn limited_to(kb: u64, args: &[&str]) -> Output {
    let child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {kb} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_armsweep"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    finished_within(child, Duration::from_secs(60))
}

/// The study `text` is refused by `expand --count` under [`limited`] at
/// `line`, with `needle` in the message, without a panic or an abort.
fn refused_at(dir: &Path, text: &str, line: usize, needle: &str) {
    let f = study(dir, "study.toml", text);
    let o = limited(&["expand", f.to_str().unwrap(), "--count"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{text}\n{e}");
    assert!(
        e.contains(&format!("study.toml:{line}:")),
        "wanted line {line}: {e}"
    );
    assert!(e.contains(needle), "wanted `{needle}`: {e}");
    assert!(
        !e.contains("panicked") && !e.contains("memory allocation"),
        "{e}"
    );
}

/// `armsweep ARGS` with standard output on /dev/full.
fn into_full(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args(args)
        .stdout(std::fs::File::create("/dev/full").unwrap())
        .output()
        .unwrap()
}

#[test]
fn help_and_version_into_a_full_stdout_fail_like_every_command() {
    let d = common::fresh_dir("bounds", "full");
    let f = study(
        &d,
        "q.toml",
        "[study]\nname = \"q\"\n[base]\nduration = 0.2\n[grid]\npayload_error = [0, 0.1]\n",
    );
    let f = f.to_str().unwrap();
    for args in [
        &["--help"][..],
        &["-h"][..],
        &["--version"][..],
        &["run", "--help"][..],
        &["help", "run"][..],
        &["expand", "--help"][..],
        &["expand", f][..],
        &["expand", f, "--count"][..],
        &["expand", f, "--layout"][..],
    ] {
        let o = into_full(args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("cannot write to standard output"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    // Written normally they succeed, and a usage error stays exit 2.
    for args in [&["--help"][..], &["--version"][..], &["help", "run"][..]] {
        let o = armsweep(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}");
        assert!(!o.stdout.is_empty());
    }
    let o = into_full(&["--no-such-flag"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// `armsweep ARGS` with standard error on /dev/full.
fn stderr_full(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args(args)
        .stderr(std::fs::File::create("/dev/full").unwrap())
        .output()
        .unwrap()
}

#[test]
fn a_full_stderr_loses_the_diagnostics_not_the_work() {
    let d = common::fresh_dir("bounds", "stderr");
    let f = study(
        &d,
        "q.toml",
        "[study]\nname = \"q\"\n[base]\nduration = 0.2\n[grid]\npayload_error = [0, 0.1]\n",
    );
    let out = d.join("out");
    // The run's estimate, progress and summary cannot be written: it runs.
    let o = stderr_full(&["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let o = armsweep(&["status", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "complete: {}", stdout(&o));
    // What goes to stdout still arrives; an error still has its exit code.
    let o = stderr_full(&["expand", f.to_str().unwrap(), "--count"]);
    assert_eq!((o.status.code(), stdout(&o).trim()), (Some(0), "2"));
    for (args, code) in [
        (&["simulate", "--set", "payload_error=x"][..], 2),
        (&["--no-such-flag"][..], 2),
        (&["status", d.join("none").to_str().unwrap()][..], 2),
    ] {
        assert_eq!(stderr_full(args).status.code(), Some(code), "{args:?}");
    }
}

#[test]
fn numbers_in_a_study_size_nothing_beyond_a_stated_bound() {
    let d = common::fresh_dir("bounds", "alloc");
    let raised = "[study]\nname = \"s\"\nmax_cases = 100_000_000_000\n";
    // A Latin hypercube of 5e9 samples would hold 37 GiB.
    refused_at(
        &d,
        &format!("{raised}[sample]\nmethod = \"lhs\"\ncount = 5_000_000_000\npayload_error = {{ min = 0, max = 1 }}\n"),
        6,
        "GiB",
    );
    // TOML's 5e9 is a float, and said to be.
    refused_at(
        &d,
        &format!("{raised}[sample]\ncount = 5e9\npayload_error = {{ min = 0, max = 1 }}\n"),
        5,
        "got 5e9, a float: write it as an integer, e.g. 5_000_000_000",
    );
    // One axis of 5e9 values, on the grid or in a zip.
    refused_at(
        &d,
        &format!(
            "{raised}[grid]\npayload_error = {{ start = 0, stop = 1, num = 5_000_000_000 }}\n"
        ),
        5,
        "one axis takes",
    );
    refused_at(
        &d,
        &format!("{raised}[[zip]]\npayload_error = {{ start = 0, stop = 1, num = 5_000_000_000 }}\nmotor.gear_ratio = {{ start = 1, stop = 50, num = 5_000_000_000 }}\n"),
        5,
        "one axis takes",
    );
    // A search's coarse points per cell.
    refused_at(
        &d,
        &format!("{raised}[base]\nduration = 0.2\n[search]\nsupply = \"motor.bandwidth\"\nrange = {{ min = 1, max = 1000 }}\nthreshold = 1e-4\ninitial = 5_000_000_000\n"),
        10,
        "coarse points per cell",
    );
    // A random sample holds no table: 5e9 of them are counted at once.
    let f = study(
        &d,
        "random.toml",
        &format!("{raised}[base]\nduration = 0.2\n[sample]\nmethod = \"random\"\ncount = 5_000_000_000\npayload_error = {{ min = 0, max = 1 }}\n"),
    );
    let o = limited(&["expand", f.to_str().unwrap(), "--count"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stdout(&o).trim(), "5000000000");
    // The largest study: its estimate and layout list no part by part
    // (10^12 cases are 15 million parts).
    let largest = "[study]\nname = \"s\"\nmax_cases = 1_000_000_000_000\n[base]\nduration = 0.2\n[sample]\nmethod = \"random\"\ncount = 1_000_000_000_000\npayload_error = { min = 0, max = 1 }\n";
    let f = study(&d, "largest.toml", largest);
    let o = limited(&["expand", f.to_str().unwrap(), "--count"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stdout(&o).trim(), "1000000000000");
    let o = limited(&["expand", f.to_str().unwrap(), "--layout", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("15258790 files")
            && stdout(&o).contains("each with 5086263 or 5086264 parts"),
        "{}",
        stdout(&o)
    );
    // Beyond it, `max_cases` itself is refused (a run of 10^18 samples
    // aborted listing its 10^13 parts).
    refused_at(
        &d,
        &largest.replace(
            "max_cases = 1_000_000_000_000",
            "max_cases = 1_000_000_000_001",
        ),
        3,
        "at most 1_000_000_000_000 (10^12) cases make one study",
    );
    // A search over many cells lists its coarse round without holding it.
    let f = study(
        &d,
        "search.toml",
        &format!("{raised}[base]\nduration = 0.2\n[grid]\npayload_error = {{ start = 0, stop = 0.2, num = 10_000 }}\nmotor.gear_ratio = {{ start = 10, stop = 60, num = 50_000 }}\n[search]\nsupply = \"motor.bandwidth\"\nrange = {{ min = 1, max = 1000 }}\nthreshold = 1e-4\n"),
    );
    let o = limited(&["expand", f.to_str().unwrap(), "--count"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stdout(&o).trim(), "8000000000", "500 million cells × 16");
}

/// Waits for `child` at most `limit`; kills it and fails when it runs on.
fn finished_within(mut child: std::process::Child, limit: Duration) -> Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn expand_count_estimates_long_cases_without_running_them() {
    let d = common::fresh_dir("bounds", "estimate");
    // Four cases of 2·10^7 periods each: about a minute and a half apiece.
    let f = study(
        &d,
        "long.toml",
        "[study]\nname = \"long\"\n[base]\nduration = 1e6\nintegration.step = 0.05\ncontrol.prediction_step = 0.05\nintegration.max_steps = 1_000_000_000\n[grid]\npayload_error = [0, 0.05, 0.1, 0.15]\n",
    );
    let derived = study(
        &d,
        "derived.toml",
        "[study]\nname = \"derived\"\n[base]\nintegration.step = 0.05\ncontrol.prediction_step = 0.05\nintegration.max_steps = 1_000_000_000\n[grid]\npayload_error = [0, 0.05, 0.1, 0.15]\n[derive]\nduration = \"1e6 + payload_error\"\n",
    );
    for f in [&f, &derived] {
        let child = Command::new(env!("CARGO_BIN_EXE_armsweep"))
            .args(["expand", f.to_str().unwrap(), "--count"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let o = finished_within(child, Duration::from_secs(60));
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert_eq!(stdout(&o).trim(), "4");
        assert!(stderr(&o).contains("estimated"), "{}", stderr(&o));
    }
}

#[test]
fn a_search_demand_is_one_of_the_study_axes() {
    let d = common::fresh_dir("bounds", "demand");
    let search = "[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1, max = 1000 }\nthreshold = 1e-4\n";
    let grid = "[grid]\ntrajectory.omega = [1, 2]\nmotor.gear_ratio = [20, 30]\n";
    let base = "[study]\nname = \"s\"\n[base]\nduration = 0.2\n";
    refused_at(
        &d,
        &format!("{base}{grid}{search}demand = \"trajectory.velocity_amplitude\"\n"),
        12,
        "is not an axis of this study; the demand is one of the cells' axes ([grid] or [[zip]]): `trajectory.omega`, `motor.gear_ratio`",
    );
    refused_at(
        &d,
        &format!("{base}{grid}{search}demand = \"motor.gear_ration\"\n"),
        12,
        "did you mean `motor.gear_ratio`",
    );
    refused_at(
        &d,
        &format!("{base}{search}demand = \"trajectory.omega\"\n"),
        9,
        "no [grid] or [[zip]] axis",
    );
    // An axis is taken, in the grid or in a zip.
    for (axes, demand) in [
        (grid.to_string(), "motor.gear_ratio"),
        (
            "[[zip]]\ntrajectory.omega = [1, 2]\nmotor.vmax = [24, 48]\n".to_string(),
            "motor.vmax",
        ),
    ] {
        let f = study(
            &d,
            "ok.toml",
            &format!("{base}{axes}{search}demand = \"{demand}\"\n"),
        );
        let o = armsweep(&["expand", f.to_str().unwrap(), "--count"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
}

/// A run of `n` or more digits in `text`.
fn long_digits(text: &str, n: usize) -> bool {
    text.split(|c: char| !c.is_ascii_digit())
        .any(|w| w.len() >= n)
}

#[test]
fn errors_show_numbers_as_written_not_in_309_digits() {
    let d = common::fresh_dir("bounds", "digits");
    for (set, want) in [
        ("control.period=1e300", "T = 1e300 s"),
        ("duration=1e300", "t_f = 1e300 s"),
        ("trajectory.omega=1e300", "w = 1e300 rad/s"),
    ] {
        let o = armsweep(&["simulate", "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "{set}: {}", stderr(&o));
        assert!(!long_digits(&stderr(&o), 20), "{set}: {}", stderr(&o));
    }
    for (text, want) in [
        (
            "[grid]\npayload_error = { start = 1e308, stop = 0, step = 1 }\n",
            "`step` = 1 never reaches stop = 0 from start = 1e308",
        ),
        (
            "[grid]\npayload_error = { start = 0, stop = 1e308, step = 1 }\n",
            "has 1e308 values",
        ),
        (
            "[sample]\ncount = 4\npayload_error = { min = 1e308, max = -1e308 }\n",
            "got 1e308 and -1e308",
        ),
        (
            "[base]\nrobot = \"planar2r\"\ntrajectory.kind = \"tip\"\ntrajectory.tip_radius = 1e308\n",
            "radius 1e308 m",
        ),
        (
            "where = [\"payload_error * 1e300\"]\n[base]\npayload_error = 0.1\n",
            "gave 1e299",
        ),
        (
            "[grid]\ntrajectory.omega = [1, 2]\n[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1e300, max = 1 }\nthreshold = 1e-4\n",
            "1e300",
        ),
    ] {
        let f = study(&d, "study.toml", &format!("[study]\nname = \"s\"\n{text}"));
        let o = armsweep(&["expand", f.to_str().unwrap(), "--count"]);
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{text}: {}", stderr(&o));
        assert!(!long_digits(&stderr(&o), 20), "{text}: {}", stderr(&o));
    }
}

#[test]
fn a_listing_streams_to_its_file() {
    let d = common::fresh_dir("bounds", "listing");
    // Ten million cases: held whole, their cells alone took over 600 MB.
    let f = study(
        &d,
        "ten.toml",
        "[study]\nname = \"ten\"\n[sample]\nmethod = \"random\"\ncount = 10_000_000\npayload_error = { min = 0, max = 1e-5 }\n",
    );
    let out = d.join("ten.parquet");
    let o = limited_to(
        500_000,
        &[
            "expand",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    {
        use parquet::file::reader::FileReader;
        let r = parquet::file::serialized_reader::SerializedFileReader::new(
            std::fs::File::open(&out).unwrap(),
        )
        .unwrap();
        assert_eq!(r.metadata().file_metadata().num_rows(), 10_000_000);
    }
    std::fs::remove_file(&out).unwrap();
    // Over several batches, every case once and in order, in plain decimals.
    let f = study(
        &d,
        "some.toml",
        "[study]\nname = \"some\"\n[grid]\npayload_error = { start = 0, stop = 1e-5, num = 1000 }\nmotor.gear_ratio = { start = 10, stop = 60, num = 150 }\n",
    );
    let out = d.join("some.csv");
    let o = armsweep(&[
        "expand",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("case_id,payload_error,motor_gear_ratio"));
    let ids: Vec<u64> = lines
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(ids, (0..150_000).collect::<Vec<u64>>());
    assert!(
        text.contains("\n150,0.00000001001001001001001,10\n"),
        "plain decimals"
    );
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left.len(), 3, "no temporary left: {left:?}");
}
