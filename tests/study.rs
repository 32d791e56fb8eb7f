//! Study files, expansion, the parallel runner and its Parquet results (issue 3).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use std::path::{Path, PathBuf};
mod common;
#[allow(unused_imports)]
use common::TableColumns;

use common::armsweep;

use arrow::array::{Array, Float64Array, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir("study", name)
}

const SMALL: &str = r#"
[study]
name = "small"
seed = 3
where = ["control.prediction_step <= control.period"]

[base]
duration = 0.5

[grid]
control.period = [0.05, 0.025]
payload_error = { start = 0.0, stop = 0.2, num = 3 }

[[zip]]
trajectory.omega = [1.0, 2.0]
trajectory.velocity_amplitude = [2.0, 4.0]

[sample]
method = "lhs"
count = 3
"motor.bandwidth" = { min = 50, max = 400, scale = "log" }

[derive]
"control.prediction_step" = "control.period / 2"
"#;

fn write_study(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// (case_id, msqerr1) of every row, sorted by case_id.
fn read_rows(dir: &Path) -> Vec<(u64, f64)> {
    let mut rows = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !(name.starts_with("part-") && name.ends_with(".parquet")) {
            continue;
        }
        let r = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(e.path()).unwrap())
            .unwrap()
            .build()
            .unwrap();
        for b in r {
            let b = b.unwrap();
            let ids = b
                .column_by_name("case_id")
                .unwrap()
                .as_any()
                .downcast_ref::<UInt64Array>()
                .unwrap()
                .clone();
            let m = b
                .column_by_name("msqerr1")
                .unwrap()
                .as_any()
                .downcast_ref::<Float64Array>()
                .unwrap()
                .clone();
            for i in 0..b.num_rows() {
                rows.push((ids.value(i), m.value(i)));
            }
        }
    }
    rows.sort_by_key(|r| r.0);
    rows
}

#[test]
fn expansion_counts_and_lists_the_cases() {
    let d = tmp("expand");
    let f = write_study(&d, SMALL);
    let o = armsweep(&["expand", f.to_str().unwrap(), "--count"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 2 periods x 3 payload errors x 2 zipped x 3 samples = 36 (the filter keeps all).
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "36");
    let o = armsweep(&["expand", f.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "case_id,control_period,payload_error,trajectory_omega,trajectory_velocity_amplitude,motor_bandwidth,control_prediction_step");
    assert_eq!(lines.count(), 36);
    assert!(text.contains("\n0,0.05,0,1,2,"));
}

#[test]
fn results_are_identical_for_any_thread_count_and_survive_a_resume() {
    let d = tmp("threads");
    let f = write_study(&d, SMALL);
    let (one, two) = (d.join("one"), d.join("two"));
    for (dir, threads) in [(&one, "1"), (&two, "2")] {
        let o = armsweep(&[
            "run",
            f.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--threads",
            threads,
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let a = read_rows(&one);
    assert_eq!(a.len(), 36);
    assert!(
        a.iter().enumerate().all(|(i, r)| r.0 == i as u64),
        "case ids 0..36 exactly once"
    );
    let b = read_rows(&two);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.0, y.0);
        assert_eq!(
            x.1.to_bits(),
            y.1.to_bits(),
            "bit-identical msqerr1 for case {}",
            x.0
        );
    }
    // Same study again without --resume: refused.
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    // A crash: a part lost, a temporary file left behind. --resume redoes only what is missing.
    std::fs::remove_file(one.join("part-00000.parquet")).unwrap();
    std::fs::write(one.join(".part-00000.parquet.tmp-1"), b"half").unwrap();
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--resume",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read_rows(&one), a);
    assert!(
        !one.join(".part-00000.parquet.tmp-1").exists(),
        "temporary files are cleaned"
    );
    // A changed study file cannot resume these results.
    let f2 = write_study(&d, &SMALL.replace("seed = 3", "seed = 4"));
    let o = armsweep(&[
        "run",
        f2.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--resume",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("changed study file"));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("_manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["rows"], 36);
    assert_eq!(manifest["total_cases"], 36);
}

/// A bad study file: exit 2, `file:line:column: message`, nothing written.
fn refused(name: &str, text: &[u8], line: Option<usize>, hint: &str) {
    let d = tmp(name);
    let f = d.join("bad.toml");
    std::fs::write(&f, text).unwrap();
    let out = d.join("out");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{name}: {e}");
    assert!(!e.contains("panicked"), "{name}: {e}");
    assert!(
        e.contains(&format!("{}:", f.display())),
        "{name}: names the file: {e}"
    );
    if let Some(l) = line {
        assert!(
            e.contains(&format!("bad.toml:{l}:")),
            "{name}: line {l}: {e}"
        );
    }
    assert!(e.contains(hint), "{name}: `{e}` should say `{hint}`");
    assert!(!out.exists(), "{name}: nothing written");
}

#[test]
fn bad_study_files_are_refused_before_anything_is_written() {
    let head = "[study]\nname = \"x\"\n";
    let with = |rest: &str| format!("{head}{rest}").into_bytes();
    refused(
        "syntax",
        &with("[grid\ncontrol.period = [0.05]\n"),
        Some(3),
        "TOML syntax error",
    );
    refused("empty", b"", None, "empty");
    refused(
        "binary",
        &[0x00, 0xff, 0xfe, 0x12, 0x00],
        None,
        "not a text file",
    );
    refused(
        "unknown-key",
        &with("[base]\ncontrol.perod = 0.05\n"),
        Some(4),
        "did you mean `control.period`",
    );
    refused(
        "unknown-table",
        &with("[grids]\n"),
        Some(3),
        "did you mean `[grid]`",
    );
    refused(
        "wrong-type",
        &with("[base]\ncontrol.period = \"fast\"\n"),
        Some(4),
        "expected number",
    );
    refused(
        "zero-period",
        &with("[grid]\ncontrol.period = [0.05, 0.0]\n"),
        Some(4),
        "> 0",
    );
    refused(
        "negative-step",
        &with("[base]\nintegration.step = -0.001\n"),
        Some(4),
        "> 0",
    );
    refused(
        "not-multiple",
        &with("[grid]\ncontrol.period = [0.05, 0.0125]\n[base]\nintegration.step = 0.002\n"),
        None,
        "multiple of integration.step",
    );
    refused(
        "t2-not-dividing",
        &with("[base]\ncontrol.prediction_step = 0.03\n"),
        None,
        "does not divide",
    );
    refused(
        "per-joint-count",
        &with("[base]\nmotor.gear_ratio = [10, 20, 30]\n"),
        None,
        "2 joints",
    );
    refused(
        "nan",
        &with("[base]\npayload_error = nan\n"),
        Some(4),
        "finite",
    );
    refused(
        "inf",
        &with("[grid]\nmotor.vmax = [48, inf]\n"),
        Some(4),
        "finite",
    );
    // `where` and `[derive]`: located at the expression, in our words.
    refused(
        "where-incomplete",
        b"[study]\nname = \"x\"\nwhere = [\"payload_error <= \"]\n[grid]\npayload_error = [0.1, 0.2]\n",
        Some(3),
        "an operator needs 2 operands and has 1",
    );
    refused(
        "derive-incomplete",
        &with("[grid]\npayload_error = [0.1, 0.2]\n[derive]\n\"control.q2\" = \"payload_error * * 2\"\n"),
        Some(6),
        "an operator needs 2 operands",
    );
    refused(
        "where-type",
        b"[study]\nname = \"x\"\nwhere = [\"actuator > 2\"]\n[grid]\npayload_error = [0.1, 0.2]\n",
        Some(3),
        "is not a number",
    );
    // [report]: the figures and comparison a study declares.
    refused(
        "report-unknown-column",
        &with("[grid]\npayload_error = [0.1, 0.2]\n[[report.figure]]\nx = \"payload_eror\"\ny = \"msqerr1\"\n"),
        Some(6),
        "did you mean `payload_error`",
    );
    refused(
        "report-unknown-key",
        &with("[[report.figure]]\nx = \"payload_error\"\ny = \"msqerr1\"\nlogy = true\n"),
        Some(6),
        "did you mean `log_y`",
    );
    refused(
        "report-figure-without-y",
        &with("[[report.figure]]\nx = \"payload_error\"\n"),
        Some(3),
        "needs `y",
    );
    refused(
        "report-per-joint-metric",
        &with("[[report.figure]]\nx = \"payload_error\"\ny = \"peak_voltage_j3\"\n"),
        Some(5),
        "not a column of this study's results; did you mean `peak_voltage_j1`",
    );
    refused(
        "report-row-without-key",
        &with("[report.comparison]\nkeys = [\"payload_error\"]\nmetrics = [\"msqerr1\"]\nrows = [{ msqerr1 = 1e-5 }]\n"),
        Some(6),
        "no `payload_error`",
    );
    refused(
        "report-row-unknown-name",
        &with("[report.comparison]\nkeys = [\"payload_error\"]\nmetrics = [\"msqerr1\"]\nrows = [{ payload_error = 0.1, msqerr = 1e-5 }]\n"),
        Some(6),
        "did you mean `msqerr1`",
    );
    refused(
        "report-unknown-section",
        &with("[report.figures]\nx = 1\n"),
        Some(3),
        "did you mean `figure`",
    );
    refused(
        "unknown-robot",
        &with("[base]\nrobot = \"puma\"\n"),
        Some(4),
        "did you mean `puma560`",
    );
    refused(
        "unknown-actuator",
        &with("[grid]\nactuator = [\"dc_motor\", \"servo\"]\n"),
        Some(4),
        "dc_motor, ideal",
    );
    refused(
        "gear-ratio",
        &with("[grid]\nmotor.gear_ratio = [30, -5]\n"),
        Some(4),
        "> 0",
    );
    refused(
        "name-path",
        b"[study]\nname = \"../evil\"\n",
        Some(2),
        "plain identifier",
    );
    refused(
        "too-many",
        &with("max_cases = 10\n[grid]\npayload_error = { start = 0, stop = 1, num = 11 }\n"),
        None,
        "more than max_cases = 10",
    );
    refused(
        "filter-all",
        &with("where = [\"payload_error > 5\"]\n[grid]\npayload_error = [0.0, 0.1]\n"),
        None,
        "remove every one",
    );
    refused(
        "twice",
        &with("[base]\npayload_error = 0.1\n[grid]\npayload_error = [0.0, 0.1]\n"),
        Some(6),
        "set twice",
    );
    refused(
        "zip-lengths",
        &with("[[zip]]\ntrajectory.omega = [1, 2]\npayload_error = [0.0]\n"),
        Some(5),
        "equal lengths",
    );
}

#[test]
fn quickstart_has_exactly_its_documented_cases() {
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/examples/quickstart.toml");
    let o = armsweep(&["expand", f.to_str().unwrap(), "--count"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let n: u64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
    // 2 actuator models x 16 frequencies x 3 payload errors x 2 periods.
    assert_eq!(n, 192);
    // Its first figure shows the paper's effect, with saturation marked.
    let d = tmp("quickstart");
    let res = d.join("res");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = armsweep(&["report", res.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(res.join("_report/report.md")).unwrap();
    let first_table: Vec<Vec<String>> = md
        .split("## ")
        .nth(1)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| trajectory"))
        .map(|l| {
            l.split(" | ")
                .map(|c| c.trim_matches(['|', ' ']).to_string())
                .collect()
        })
        .collect();
    assert_eq!(first_table.len(), 16);
    let num = |c: &str| c.split(' ').next().unwrap().parse::<f64>().unwrap();
    // Columns: omega, dc 0.025, dc 0.05, ideal 0.025, ideal 0.05. At low
    // frequency the modelled motors track at least 5x better at each period.
    for row in &first_table[..8] {
        assert!(
            num(&row[1]) * 5.0 < num(&row[3]) && num(&row[2]) * 5.0 < num(&row[4]),
            "{row:?}"
        );
    }
    assert!(
        first_table[15][1].contains('*'),
        "saturation is marked: {:?}",
        first_table[15]
    );
    assert!(!first_table[0][1].contains('*'));
}

#[test]
fn kill_minus_nine_then_resume_loses_and_duplicates_nothing() {
    let d = tmp("kill");
    // 10,000 short cases: 157 parts of 64, a few seconds of work, so the kill
    // after the third part always lands mid-run.
    let f = write_study(
        &d,
        "[study]\nname = \"kill\"\n[base]\nduration = 0.2\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 200 }\nmotor.gear_ratio = { start = 10, stop = 100, num = 50 }\n",
    );
    const TOTAL: usize = 10_000;
    const PARTS: usize = 157;
    let (killed, clean) = (d.join("killed"), d.join("clean"));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            killed.to_str().unwrap(),
            "--quiet",
            "--threads",
            "2",
        ])
        .spawn()
        .unwrap();
    let parts = |dir: &Path| {
        std::fs::read_dir(dir)
            .map(|r| {
                r.flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with("part-"))
                    .count()
            })
            .unwrap_or(0)
    };
    let t0 = std::time::Instant::now();
    while parts(&killed) < 3 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let partial = parts(&killed);
    assert!(partial >= 3, "the run got going before the kill");
    assert!(
        partial < PARTS,
        "the kill landed mid-run ({partial} of {PARTS} parts)"
    );
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        killed.to_str().unwrap(),
        "--resume",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let told = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        told.contains("resuming:"),
        "a resumed run says what it found: {told}"
    );
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        clean.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success());
    let (a, b) = (read_rows(&killed), read_rows(&clean));
    assert_eq!(a.len(), TOTAL);
    assert!(
        a.iter().enumerate().all(|(i, r)| r.0 == i as u64),
        "every case exactly once"
    );
    assert!(
        a.iter()
            .zip(&b)
            .all(|(x, y)| x.0 == y.0 && x.1.to_bits() == y.1.to_bits()),
        "same numbers as an uninterrupted run"
    );
    assert_eq!(parts(&killed), PARTS);
    assert!(
        std::fs::read_dir(&killed)
            .unwrap()
            .flatten()
            .all(|e| !e.file_name().to_string_lossy().starts_with(".part-")),
        "no temporary file left"
    );
}

#[test]
fn a_failing_case_is_recorded_and_the_study_goes_on() {
    let d = tmp("failing");
    // With wp = wv = 0 and Q2 = 0, Γ'Q1Γ + Q2 is singular: that case cannot be designed.
    let f = write_study(&d, "[study]\nname = \"failing\"\n[base]\nduration = 0.3\ncontrol.q1_velocity = 0\n[grid]\ncontrol.q1_position = [0, 1]\n");
    let out = d.join("out");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let file = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .find(|e| e.file_name().to_string_lossy().starts_with("part-"))
        .unwrap();
    let batch = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(file.path()).unwrap())
        .unwrap()
        .build()
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    let status = arrow::compute::cast(
        batch.column_by_name("status").unwrap(),
        &arrow::datatypes::DataType::Utf8,
    )
    .unwrap();
    let status = status
        .as_any()
        .downcast_ref::<arrow::array::StringArray>()
        .unwrap();
    let message = batch
        .column_by_name("message")
        .unwrap()
        .as_any()
        .downcast_ref::<arrow::array::StringArray>()
        .unwrap();
    assert_eq!((status.value(0), status.value(1)), ("error", "ok"));
    assert!(
        message.value(0).contains("singular"),
        "{}",
        message.value(0)
    );
    let m1 = batch
        .column_by_name("msqerr1")
        .unwrap()
        .as_any()
        .downcast_ref::<Float64Array>()
        .unwrap();
    // The failed case has no figures: null, not NaN.
    assert!(m1.is_null(0) && !m1.is_null(1) && m1.value(1).is_finite());
}

#[test]
fn another_studys_folder_is_refused_unless_forced() {
    let d = tmp("foreign");
    let out = d.join("out");
    let a = write_study(&d, &SMALL.replace("name = \"small\"", "name = \"first\""));
    assert!(armsweep(&[
        "run",
        a.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet"
    ])
    .status
    .success());
    let b = d.join("second.toml");
    std::fs::write(&b, "[study]\nname = \"second\"\n[base]\nduration = 0.2\n").unwrap();
    let o = armsweep(&[
        "run",
        b.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("another study `first`"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(read_rows(&out).len(), 36, "untouched");
    let o = armsweep(&[
        "run",
        b.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--force",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read_rows(&out).len(), 1, "replaced by the second study");
}

#[test]
fn ctrl_c_says_how_to_resume_and_the_resume_completes() {
    let d = tmp("sigint");
    let f = write_study(
        &d,
        "[study]\nname = \"sigint\"\n[base]\nduration = 0.2\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 100 }\nmotor.gear_ratio = { start = 10, stop = 100, num = 50 }\n",
    );
    let out = d.join("out");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let has_part = |dir: &Path| {
        std::fs::read_dir(dir)
            .map(|r| {
                r.flatten()
                    .any(|e| e.file_name().to_string_lossy().starts_with("part-"))
            })
            .unwrap_or(false)
    };
    while !has_part(&out) && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(75), "{err}");
    assert!(
        err.contains("interrupted") && err.contains("--resume"),
        "{err}"
    );
    // The printed line continues the run to the full study.
    let line = err
        .lines()
        .find(|l| l.trim_start().starts_with("armsweep run"))
        .unwrap();
    let args: Vec<&str> = line.split_whitespace().skip(1).collect();
    let r = armsweep(&[&args[..], &["--quiet"]].concat());
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("_manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["rows"], 5000);
}

#[test]
fn a_comment_does_not_block_resume_but_a_change_of_meaning_does() {
    let d = tmp("comment");
    let text = "[study]\nname = \"c\"\n[base]\nduration = 0.2\n[grid]\npayload_error = [0.0, 0.1]\nmotor.gear_ratio = [20, 30]\n";
    let f = write_study(&d, text);
    let out = d.join("out");
    let run = |extra: &[&str]| {
        let mut a = vec![
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ];
        a.extend_from_slice(extra);
        armsweep(&a)
    };
    assert!(run(&[]).status.success());
    // Comments, spacing and number spelling are not changes.
    std::fs::write(
        &f,
        format!(
            "# a note\n{}",
            text.replace("0.1]", "0.10 ]  # ten per cent")
        ),
    )
    .unwrap();
    let r = run(&["--resume"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // Swapping the axes reorders the cases: a real change.
    std::fs::write(
        &f,
        "[study]\nname = \"c\"\n[base]\nduration = 0.2\n[grid]\nmotor.gear_ratio = [20, 30]\npayload_error = [0.0, 0.1]\n",
    )
    .unwrap();
    let r = run(&["--resume"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("changed study file"));
}

#[test]
fn an_error_row_keeps_the_parameters_that_caused_it() {
    let d = tmp("error-row");
    // Cases 2,100 and later (beyond the 2,000 validated up front) have
    // T = 0.015 s; those with payload_error > 0.9 derive T1 = 0.002 s, which
    // does not divide T.
    let f = write_study(
        &d,
        "[study]\nname = \"e\"\n[base]\nduration = 0.1\n[grid]\ncontrol.period = [0.05, 0.015]\npayload_error = { start = 0.0, stop = 1.0, num = 2100 }\n[derive]\n\"integration.step\" = \"if(payload_error > 0.9, 0.002, 0.001)\"\n",
    );
    let out = d.join("out");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = armsweep_report::ResultsTable::load(&out).unwrap();
    let (status, step, period, pe, wp) = (
        t.column("status"),
        t.num("integration_step").unwrap(),
        t.num("control_period").unwrap(),
        t.num("payload_error").unwrap(),
        t.num("control_q1_position").unwrap(),
    );
    let errors: Vec<usize> = (0..t.rows)
        .filter(|&i| status.label(i) == "error")
        .collect();
    assert!(!errors.is_empty());
    for &i in &errors {
        assert_eq!(step[i], 0.002, "the value that caused the error is kept");
        assert_eq!(period[i], 0.015);
        assert!(pe[i] > 0.9);
        assert_eq!(wp[i], 1.0, "plain defaults are filled in");
        assert!(t
            .column("message")
            .label(i)
            .contains("not a whole multiple"));
    }
    // In the files themselves the figures of a case that did not finish are
    // null, not NaN, and an ok row's message is null (schemas/results.md).
    let (mut rows, mut null_errors, mut null_messages, mut nans) = (0, 0, 0, 0);
    for part in std::fs::read_dir(&out).unwrap().flatten() {
        let name = part.file_name().to_string_lossy().into_owned();
        if !name.starts_with("part-") {
            continue;
        }
        let file = std::fs::File::open(part.path()).unwrap();
        for batch in ParquetRecordBatchReaderBuilder::try_new(file)
            .unwrap()
            .build()
            .unwrap()
        {
            let batch = batch.unwrap();
            rows += batch.num_rows();
            let m1 = batch
                .column_by_name("msqerr1")
                .unwrap()
                .as_any()
                .downcast_ref::<Float64Array>()
                .unwrap();
            null_errors += m1.null_count();
            nans += m1.iter().flatten().filter(|x| x.is_nan()).count();
            null_messages += batch.column_by_name("message").unwrap().null_count();
        }
    }
    assert_eq!(rows, t.rows);
    assert_eq!(
        null_errors,
        errors.len(),
        "msqerr1 is null exactly where the case did not finish"
    );
    assert_eq!(
        null_messages,
        t.rows - errors.len(),
        "message is null exactly on ok rows"
    );
    assert_eq!(nans, 0);
}

/// `control.prediction_step` defaults to a tenth of the period it follows,
/// in a resolved case and in a study's `where` expressions alike; a value
/// given wins.
#[test]
fn the_default_prediction_step_is_a_tenth_of_the_period() {
    for (sets, t2, steps) in [
        (&[][..], 0.005, 10),
        (&["control.period=0.02"][..], 0.002, 10),
        (
            &["control.period=0.02", "control.prediction_step=0.02"][..],
            0.02,
            1,
        ),
    ] {
        let c = common::case(sets);
        assert!(
            (c.control.prediction_step - t2).abs() < 1e-15,
            "{sets:?}: {}",
            c.control.prediction_step
        );
        assert_eq!(c.prediction_steps, steps, "{sets:?}");
    }
    let dir = tmp("default_t2");
    let count = |text: &str| {
        let f = write_study(&dir, text);
        let o = armsweep(&["expand", f.to_str().unwrap(), "--count"]);
        (o.status.code(), common::stdout(&o))
    };
    let study = |rule: &str| {
        format!(
            "[study]\nname = \"t2\"\nwhere = [\"{rule}\"]\n[grid]\ncontrol.period = [0.05, 0.02]\n"
        )
    };
    let (code, out) = count(&study("control.prediction_step * 5 < control.period"));
    assert_eq!((code, out.trim()), (Some(0), "2"), "the filter sees T/10");
    let (code, _) = count(&study("control.prediction_step * 20 < control.period"));
    assert_eq!(code, Some(2), "a filter that removes every case is refused");
}
