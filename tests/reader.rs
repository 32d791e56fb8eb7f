//! The one reader of results folders (`armsweep_study::read`), through the
//! commands that use it: `best`, `match` and `report` refuse a part that is
//! not what its name says, read only what they need, answer the same
//! whatever the thread count, and keep integers, text and nulls as written.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use armsweep_report::{label, Projection, ResultsTable};
use armsweep_study::read::{Cell, ColumnKind};
use common::{armsweep, fresh_dir, run_study, stderr, stdout};

/// 4 gear ratios × 3 payload errors × 2 frequencies, dc motors and ideal
/// actuators (the ideal cases have null motor columns), in parts of 64.
const STUDY: &str = r#"
[study]
name = "reader"

[base]
duration = 0.3
control.period = 0.05

[grid]
actuator = ["dc_motor", "ideal"]
motor.gear_ratio = [10, 20, 30, 40]
payload_error = [0.0, 0.1, 0.2]
trajectory.omega = [1.0, 3.0]
"#;

fn folder(name: &str) -> std::path::PathBuf {
    let d = fresh_dir("reader", name);
    let o = run_study(&d.join("s.toml"), STUDY, &d.join("res"));
    assert!(o.status.success(), "{}", stderr(&o));
    d.join("res")
}

/// `armsweep match R` of the gear ratio against the trajectory frequency.
fn match_args(r: &str) -> Vec<&str> {
    vec![
        "match",
        r,
        "--demand",
        "trajectory.omega",
        "--supply",
        "motor.gear_ratio",
        "--metric",
        "msqerr1",
        "--threshold",
        "1e-4",
    ]
}

fn with_threads(threads: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap()
}

#[test]
fn answers_are_the_same_on_one_thread_and_on_several() {
    let res = folder("threads");
    let r = res.to_str().unwrap();
    for args in [
        vec![
            "best",
            r,
            "--demand",
            "trajectory.omega",
            "--minimise",
            "motor.gear_ratio",
            "--by",
            "payload_error",
            "--metric",
            "msqerr1",
            "--threshold",
            "1e-4",
        ],
        match_args(r),
    ] {
        let one = with_threads("1", &args);
        let four = with_threads("4", &args);
        assert!(one.status.success(), "{}", stderr(&one));
        assert_eq!(stdout(&one), stdout(&four), "{args:?}");
    }
    // The report's tables (means summed in row order) too.
    let (a, b) = (res.join("_one"), res.join("_four"));
    for (threads, out) in [("1", &a), ("4", &b)] {
        let o = with_threads(threads, &["report", r, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let md = |d: &Path| std::fs::read_to_string(d.join("report.md")).unwrap();
    assert_eq!(md(&a), md(&b));
    assert!(md(&a).contains("| "), "the report has a table");
}

#[test]
fn a_part_of_another_study_is_refused_by_every_reader() {
    let res = folder("foreign");
    let other = fresh_dir("reader", "foreign-other");
    let o = run_study(
        &other.join("s.toml"),
        &STUDY
            .replace("name = \"reader\"", "name = \"other\"")
            .replace("0.3", "0.25"),
        &other.join("res"),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Chunk 0 of the other study, in this study's folder.
    std::fs::copy(
        other.join("res/part-00000.parquet"),
        res.join("part-00000.parquet"),
    )
    .unwrap();
    let r = res.to_str().unwrap();
    for args in [
        vec![
            "best",
            r,
            "--demand",
            "trajectory.omega",
            "--minimise",
            "motor.gear_ratio",
        ],
        match_args(r),
        vec!["report", r],
    ] {
        let o = armsweep(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains("part-00000.parquet")
                && err.contains("belongs to another study")
                && err.contains("armsweep status"),
            "{err}"
        );
    }
    assert!(!res.join("_report").exists(), "nothing half-written");
}

#[test]
fn integers_text_and_nulls_come_back_as_written() {
    let res = folder("types");
    let t = ResultsTable::load(&res).unwrap();
    assert_eq!(t.rows, 48);
    assert_eq!(t.kind("case_id"), Some(ColumnKind::Int));
    assert_eq!(t.kind("saturated_periods"), Some(ColumnKind::Int));
    assert_eq!(t.kind("status"), Some(ColumnKind::Text));
    assert_eq!(t.kind("msqerr1"), Some(ColumnKind::Float));
    let p = Projection::new(&t, ["case_id", "actuator", "peak_current_j1"]);
    let (mut ids, mut ideal_nulls, mut motor_values) = (Vec::new(), 0, 0);
    t.scan(&p, |rows| {
        for i in 0..rows.len() {
            let Cell::Int(id) = rows.get(0, i) else {
                panic!("case_id is an integer");
            };
            ids.push(id);
            match (rows.text(1, i), rows.get(2, i)) {
                (Some("ideal"), Cell::Null) => ideal_nulls += 1,
                (Some("dc_motor"), Cell::Num(x)) if x.is_finite() => motor_values += 1,
                (a, c) => panic!("case {id}: {a:?} with {c:?}"),
            }
        }
        Ok(())
    })
    .unwrap();
    // Every case once, in case order (parts are read in order).
    assert_eq!(ids, (0..48).collect::<Vec<i64>>());
    assert_eq!((ideal_nulls, motor_values), (24, 24));
    // A null number labels as NaN, null text as nothing; an integer whole.
    assert_eq!(label(Cell::Null, Some(ColumnKind::Float)), "NaN");
    assert_eq!(label(Cell::Null, Some(ColumnKind::Text)), "");
    assert_eq!(label(Cell::Int(123_456), Some(ColumnKind::Int)), "123456");
}
