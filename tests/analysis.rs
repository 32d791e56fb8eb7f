//! `report` and `match` on synthetic results folders with a known answer, and
//! on a real small study.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;
#[allow(unused_imports)]
use common::TableColumns;

use std::path::{Path, PathBuf};

use armsweep_core::{CaseOutcome, FailureKind, Status};
use armsweep_report::frontier::{bands, bands_batch, MatchSpec};
use armsweep_report::report::{figure, PlotSpec};
use armsweep_report::ResultsTable;
use armsweep_study::params::Value;
use armsweep_study::{Manifest, MANIFEST_FILE};
use armsweep_study::{ResultRow, Results};
use arrow::array::Array;
use common::armsweep;

/// A hand-made part's identity (these tests read parts, not resume them).
/// The identity of the one part (chunk 0 of `total` cases) of a folder
/// whose manifest has study hash "test" and chunks of `total`.
fn identity(rows: usize, total: u64) -> armsweep_study::PartIdentity {
    armsweep_study::PartIdentity {
        study_hash: "test".into(),
        chunk: 0,
        chunk_size: total,
        first_case: 0,
        end_case: total,
        rows: rows as u64,
    }
}

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir("analysis", name)
}

fn row(
    id: u64,
    omega: f64,
    bw: f64,
    payload_error: f64,
    metric: f64,
    status: Status,
    saturated: u32,
) -> ResultRow {
    let mut o = CaseOutcome::failed(FailureKind::PlantDiverged, String::new());
    o.status = status;
    o.failure = (status != Status::Ok).then_some(FailureKind::PlantDiverged);
    o.msqerr1 = if status == Status::Ok {
        metric
    } else {
        f64::NAN
    };
    o.msqerr2 = o.msqerr1;
    o.saturated_periods = saturated;
    ResultRow {
        case_id: id,
        values: Some(vec![
            ("trajectory.omega", Value::Float(omega)),
            ("motor.bandwidth", Value::List(vec![bw, bw])),
            ("payload_error", Value::Float(payload_error)),
        ]),
        outcome: o,
        wall_time_us: 1,
        search_round: None,
        undersampled: false,
    }
}

/// Group e = 0: passes iff bw >= 10 ω, except: (ω 2, bw 20) missing, (ω 1, bw 80)
/// diverged, (ω 4, bw 40) saturated. Group e = 0.5: every case fails.
fn synthetic(dir: &Path) {
    let mut rows = Vec::new();
    let mut id = 0;
    for e in [0.0f64, 0.5] {
        for omega in [1.0f64, 2.0, 4.0] {
            for bw in [10.0f64, 20.0, 40.0, 80.0] {
                id += 1;
                if e == 0.0 && omega == 2.0 && bw == 20.0 {
                    continue;
                }
                let metric = 1e-4 * (10.0 * omega / bw).powi(2) * if e > 0.0 { 100.0 } else { 1.0 };
                let status = if e == 0.0 && omega == 1.0 && bw == 80.0 {
                    Status::Diverged
                } else {
                    Status::Ok
                };
                let sat = if omega == 4.0 && bw == 40.0 { 3 } else { 0 };
                rows.push(row(id, omega, bw, e, metric, status, sat));
            }
        }
    }
    write_folder(dir, "synthetic", &rows, id);
}

/// `rows` as one part of a finished folder of study `name` with `total`
/// cases, and its manifest.
fn write_folder(dir: &Path, name: &str, rows: &[ResultRow], total: u64) {
    Results::new(2)
        .write_part(
            &dir.join("part-00000.parquet"),
            rows,
            &identity(rows.len(), total),
        )
        .unwrap();
    let m = Manifest {
        armsweep_version: "test".into(),
        study_name: name.into(),
        study_hash: "test".into(),
        total_cases: total,
        chunk_size: total,
        schema_version: 1,
        parts: vec!["part-00000.parquet".into()],
        rows: Some(rows.len() as u64),
        started: 0,
        finished: Some(0),
        shard: armsweep_study::Shard::WHOLE,
        robot_files: Vec::new(),
        motor_catalogs: Vec::new(),
        input_hashes: Default::default(),
        robot_assumptions: Default::default(),
    };
    std::fs::write(dir.join(MANIFEST_FILE), serde_json::to_string(&m).unwrap()).unwrap();
}

fn spec(t: &ResultsTable, allow_saturation: bool) -> MatchSpec {
    MatchSpec {
        demand: t.resolve_key("trajectory.omega").unwrap(),
        supply: t.resolve_key("motor.bandwidth").unwrap(),
        metric: "msqerr1".into(),
        threshold: 1e-4,
        by: vec![t.resolve_key("payload_error").unwrap()],
        allow_saturation,
        require: Vec::new(),
    }
}

/// Writes a results folder whose cells are drawn as text: per row (ω), one
/// character per supply value 1, 2, 4, 8, 16, 32: `#` pass, `.` metric above
/// 1e-4, `s` saturated, `d` diverged, `e` error, `-` not tested. Each cell
/// has two cases (payload errors 0 and 0.1) that agree.
fn drawn(dir: &Path, rows: &[(f64, &str)]) {
    let mut out = Vec::new();
    let mut id = 0;
    for (omega, cells) in rows {
        for (k, c) in cells.chars().enumerate() {
            let bw = 2f64.powi(k as i32);
            for e in [0.0, 0.1] {
                id += 1;
                let (metric, status, sat) = match c {
                    '#' => (1e-5, Status::Ok, 0),
                    '.' => (1e-3, Status::Ok, 0),
                    's' => (1e-5, Status::Ok, 2),
                    'd' => (f64::NAN, Status::Diverged, 0),
                    'e' => (f64::NAN, Status::Error, 0),
                    _ => continue,
                };
                out.push(row(id, *omega, bw, e, metric, status, sat));
            }
        }
    }
    Results::new(2)
        .write_part(
            &dir.join("part-00000.parquet"),
            &out,
            &identity(out.len(), id.max(1)),
        )
        .unwrap();
    let m = Manifest {
        armsweep_version: "test".into(),
        study_name: "drawn".into(),
        study_hash: "test".into(),
        total_cases: id.max(1),
        chunk_size: id.max(1),
        schema_version: 1,
        parts: vec!["part-00000.parquet".into()],
        rows: Some(out.len() as u64),
        started: 0,
        finished: Some(0),
        shard: armsweep_study::Shard::WHOLE,
        robot_files: Vec::new(),
        motor_catalogs: Vec::new(),
        input_hashes: Default::default(),
        robot_assumptions: Default::default(),
    };
    std::fs::write(dir.join(MANIFEST_FILE), serde_json::to_string(&m).unwrap()).unwrap();
}

#[test]
fn requirements_fail_cases_and_name_the_first_requirement_failed() {
    use armsweep_report::frontier::Outcome::*;
    let d = tmp("require");
    drawn(
        &d,
        &[
            (1.0, "######"), // passes everywhere on the metric
            (2.0, "s#####"), // saturation outranks a requirement
            (3.0, "##d..."), // so do diverged cases; the metric ranks below
        ],
    );
    let t = ResultsTable::load(&d).unwrap();
    let mut sp = spec(&t, false);
    sp.by.clear();
    let parse = |text: &str| armsweep_study::Requirement::parse(text, &t.names).unwrap();
    // Supplies 1, 2, 4, 8, 16, 32: the first requirement cuts below 4, the
    // second above 16 (payload_error is 0 and 0.1 in every cell: the 0.1
    // case fails `payload_error < 0.05` only where the other holds).
    sp.require = vec![
        parse("motor.bandwidth >= 4"),
        parse("motor_bandwidth_j1 <= 16 || payload_error < 0.05"),
    ];
    let rows = bands(&t, &sp).unwrap();
    let get = |w: f64| rows.iter().find(|r| r.demand == w).unwrap();
    let outcomes = |w: f64| get(w).cells.iter().map(|c| c.outcome).collect::<Vec<_>>();
    assert_eq!(
        outcomes(1.0),
        [
            Requirement(0),
            Requirement(0),
            Pass,
            Pass,
            Pass,
            Requirement(1)
        ]
    );
    let b = get(1.0).band.clone().unwrap();
    assert_eq!((b.low, b.high), (4.0, 16.0));
    assert_eq!(
        (b.fail_below, b.fail_above),
        (Some(Requirement(0)), Some(Requirement(1)))
    );
    assert_eq!(
        Requirement(1).describe(&sp.require),
        "require motor_bandwidth_j1 <= 16 || payload_error < 0.05"
    );
    assert_eq!(
        outcomes(2.0),
        [Saturation, Requirement(0), Pass, Pass, Pass, Requirement(1)]
    );
    assert_eq!(
        outcomes(3.0),
        [
            Requirement(0),
            Requirement(0),
            Diverged,
            Metric,
            Metric,
            Requirement(1)
        ]
    );
    let cells: String = get(3.0).cells.iter().map(|c| c.outcome.symbol()).collect();
    assert_eq!(cells, "11d..2");
    // The typed table names the requirement.
    let batch = bands_batch(&rows, &sp);
    let below = batch
        .column_by_name("fail_below")
        .unwrap()
        .as_any()
        .downcast_ref::<arrow::array::StringArray>()
        .unwrap()
        .value(0)
        .to_string();
    assert_eq!(below, "require motor.bandwidth >= 4");
    // A diverged case's msqerr1 is null (it would fail the requirement),
    // but the case is blamed on its status, which ranks higher.
    sp.require = vec![parse("msqerr1 >= 0")];
    sp.threshold = 1.0;
    let rows = bands(&t, &sp).unwrap();
    let diverged = &rows.iter().find(|r| r.demand == 3.0).unwrap().cells[2];
    assert_eq!(
        diverged.outcome, Diverged,
        "status outranks the requirement"
    );
    // Unknown columns are refused with the closest one.
    let e = armsweep_study::Requirement::parse("motor.bandwith >= 4", &t.names).unwrap_err();
    assert!(
        e.to_string().contains("did you mean `motor_bandwidth_j1`"),
        "{e}"
    );
}

#[test]
fn bands_have_known_answers_with_censoring_gaps_and_failure_reasons() {
    use armsweep_report::frontier::Outcome::*;
    let d = tmp("bands");
    drawn(
        &d,
        &[
            (1.0, "ss##.."), // one interval inside the range
            (2.0, "#.##.#"), // three intervals; the widest is the band
            (3.0, "###..."), // censored below
            (4.0, "...###"), // censored above
            (5.0, "ssssss"), // all fail by saturation
            (6.0, "......"), // all fail by metric
            (7.0, "s#-#d."), // a missing cell: 2 and 8 are neighbours
            (8.0, "#e####"), // two intervals, the upper wider
        ],
    );
    let t = ResultsTable::load(&d).unwrap();
    let mut sp = spec(&t, false);
    sp.by.clear();
    let rows = bands(&t, &sp).unwrap();
    assert_eq!(rows.len(), 8);
    let get = |w: f64| rows.iter().find(|r| r.demand == w).unwrap();
    let band = |w: f64| get(w).band.clone().unwrap();
    let b = band(1.0);
    assert_eq!(
        (b.low, b.high, b.low_censored, b.high_censored),
        (4.0, 8.0, false, false)
    );
    assert_eq!(
        (b.fail_below, b.fail_above),
        (Some(Saturation), Some(Metric))
    );
    assert_eq!(
        get(2.0).intervals,
        vec![(1.0, 1.0), (4.0, 8.0), (32.0, 32.0)]
    );
    assert_eq!((band(2.0).low, band(2.0).high), (4.0, 8.0));
    let b = band(3.0);
    assert_eq!(
        (b.low, b.high, b.low_censored, b.fail_below, b.fail_above),
        (1.0, 4.0, true, None, Some(Metric))
    );
    let b = band(4.0);
    assert_eq!(
        (b.low, b.high, b.high_censored, b.fail_below, b.fail_above),
        (8.0, 32.0, true, Some(Metric), None)
    );
    for (w, dominant) in [(5.0, "saturation in 6 of 6"), (6.0, "metric in 6 of 6")] {
        let r = get(w);
        assert!(r.band.is_none() && r.best.is_none());
        assert!(r.note.contains(dominant), "{}", r.note);
    }
    let r = get(7.0);
    assert_eq!(r.tested(), 5);
    assert_eq!(r.cases, 10);
    let b = r.band.clone().unwrap();
    assert_eq!(
        (b.low, b.high, b.fail_below, b.fail_above),
        (2.0, 8.0, Some(Saturation), Some(Diverged))
    );
    let r = get(8.0);
    assert_eq!(r.intervals, vec![(1.0, 1.0), (4.0, 32.0)]);
    let b = r.band.clone().unwrap();
    assert_eq!(
        (b.low, b.fail_below, b.high_censored),
        (4.0, Some(Error), true)
    );
    // Allowing saturation turns the saturated cells into passes.
    sp.allow_saturation = true;
    let allowed = bands(&t, &sp).unwrap();
    let b = allowed
        .iter()
        .find(|r| r.demand == 1.0)
        .unwrap()
        .band
        .clone()
        .unwrap();
    assert_eq!((b.low, b.high, b.low_censored), (1.0, 8.0, true));
    // The typed table: floats, booleans, nulls, snake_case names.
    let batch = bands_batch(&rows, &sp);
    let schema = batch.schema();
    for (name, ty) in [
        ("trajectory_omega", arrow::datatypes::DataType::Float64),
        ("band_low", arrow::datatypes::DataType::Float64),
        ("low_censored", arrow::datatypes::DataType::Boolean),
        ("fail_above", arrow::datatypes::DataType::Utf8),
        ("tested", arrow::datatypes::DataType::UInt64),
    ] {
        assert_eq!(
            schema.field_with_name(name).unwrap().data_type(),
            &ty,
            "{name}"
        );
    }
    let low = batch
        .column_by_name("band_low")
        .unwrap()
        .as_any()
        .downcast_ref::<arrow::array::Float64Array>()
        .unwrap();
    assert_eq!(low.null_count(), 2, "the two rows without a band");
    assert!(schema.fields().iter().all(|f| !f.name().contains(' ')));
    // schemas/bands.md documents every column.
    let doc = armsweep_report::frontier::bands_markdown();
    for f in schema.fields().iter().skip(1) {
        assert!(
            doc.contains(&format!("`{}`", f.name())),
            "{} undocumented",
            f.name()
        );
    }
}

#[test]
fn report_aggregates_only_ok_cases_and_labels_units() {
    let d = tmp("report");
    synthetic(&d);
    let t = ResultsTable::load(&d).unwrap();
    let s = PlotSpec {
        x: "trajectory_omega".into(),
        y: "msqerr1".into(),
        by: vec!["payload_error".into()],
        facet: Vec::new(),
        log_x: None,
        log_y: None,
        title: None,
    };
    let f = figure(&t, "m", &s).unwrap();
    assert_eq!(f.plot.series.len(), 2);
    // Group 0, ω = 1: ok cases at bw 10, 20, 40 (80 diverged): mean of 1e-4 × (1, 1/4, 1/16).
    let p = f.plot.series[0].points[0];
    assert_eq!(p.0, 1.0);
    assert!((p.1 - 1e-4 * (1.0 + 0.25 + 0.0625) / 3.0).abs() < 1e-15);
    assert!(f.plot.x_label.contains("[rad/s]") && f.plot.y_label.contains("[rad^2]"));
    assert!(
        f.markdown
            .contains("Averaged over: motor_bandwidth_j1, motor_bandwidth_j2"),
        "{}",
        f.markdown
    );
    assert!(f.markdown.contains("1 case(s) left out"));
    // Files are written and the PNG is a real image.
    let out = d.join("out");
    armsweep_report::report::write_report(&t, &[f], &out).unwrap();
    let png = std::fs::read(out.join("m.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(std::fs::read_to_string(out.join("m.svg"))
        .unwrap()
        .contains("<svg"));
}

#[test]
fn match_and_report_commands_on_a_real_small_study() {
    let d = tmp("real");
    let f = d.join("s.toml");
    std::fs::write(&f, "[study]\nname = \"small\"\n[base]\nduration = 1.0\npayload_error = 0.1\n[grid]\ntrajectory.omega = [1.0, 4.0]\nmotor.bandwidth = [1.0, 30.0, 300.0]\n").unwrap();
    let res = d.join("res");
    assert!(armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
        "--quiet"
    ])
    .status
    .success());
    let csv = d.join("frontier.csv");
    let o = armsweep(&[
        "match",
        res.to_str().unwrap(),
        "--demand",
        "trajectory.omega",
        "--supply",
        "motor.bandwidth",
        "--metric",
        "msqerr1",
        "--threshold",
        "1e-3",
        "--out",
        csv.to_str().unwrap(),
        "--figure",
        d.join("fr").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        text.lines().count(),
        3,
        "header + one row per demand value: {text}"
    );
    assert!(d.join("fr.svg").exists() && d.join("fr.png").exists());
    let o = armsweep(&[
        "report",
        res.to_str().unwrap(),
        "--out",
        d.join("rep").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(d.join("rep/report.md"))
        .unwrap()
        .contains("msqerr1"));
    // Bad keys are refused with a suggestion.
    let o = armsweep(&[
        "match",
        res.to_str().unwrap(),
        "--demand",
        "trajectory.omga",
        "--supply",
        "motor.bandwidth",
        "--metric",
        "msqerr1",
        "--threshold",
        "1e-3",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("trajectory_omega"));
    // So are requirements over unknown columns, and ones that are no condition.
    for (require, says) in [
        ("peak_voltag_j1 <= 40", "did you mean `peak_voltage_j1`"),
        ("peak_voltage_j1 + 40", "not true or false"),
    ] {
        let o = armsweep(&[
            "match",
            res.to_str().unwrap(),
            "--demand",
            "trajectory.omega",
            "--supply",
            "motor.bandwidth",
            "--metric",
            "msqerr1",
            "--threshold",
            "1e-3",
            "--require",
            require,
        ]);
        assert_eq!(o.status.code(), Some(2), "{require}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(says) && err.contains("--require"),
            "{require}: {err}"
        );
    }
    // An unknown --out extension is refused before any work (nothing printed).
    let o = armsweep(&[
        "match",
        res.to_str().unwrap(),
        "--demand",
        "trajectory.omega",
        "--supply",
        "motor.bandwidth",
        "--metric",
        "msqerr1",
        "--threshold",
        "1e-3",
        "--out",
        d.join("bands.txt").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty(), "refused before the table is printed");
    assert!(String::from_utf8_lossy(&o.stderr).contains(".csv or .parquet"));
    let o = armsweep(&["report", res.to_str().unwrap(), "--x", "trajectory.omga"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("did you mean `trajectory_omega`"));
    let o = armsweep(&["report", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "not a results folder");
}

#[test]
fn report_draws_what_the_study_declares() {
    let d = tmp("declared");
    let f = d.join("s.toml");
    std::fs::write(
        &f,
        r#"[study]
name = "declared"
[base]
duration = 0.5
[grid]
actuator = ["dc_motor", "ideal"]
payload_error = [0.05, 0.1]
trajectory.omega = [1.0, 2.0]

[[report.figure]]
name = "by_omega"
x = "trajectory.omega"
y = "max_position_error"
by = "actuator"
log_y = false
title = "Largest error against frequency"

[report.comparison]
name = "cells"
title = "Ours beside made-up numbers"
keys = ["payload_error", "trajectory.omega"]
metrics = ["msqerr1"]
by = "actuator"
reference = "book"
note = "Made up for the test."
rows = [
  { payload_error = 0.1, trajectory = { omega = 2.0 }, msqerr1 = 0.000031 },
  { payload_error = 0.05, "trajectory.omega" = 1.0 },
  { payload_error = 0.3, "trajectory.omega" = 1.0, msqerr1 = 1e-3 },
]
"#,
    )
    .unwrap();
    let res = d.join("res");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep = d.join("rep");
    let o = armsweep(&[
        "report",
        res.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Exactly the declared figure (not the default msqerr1/msqerr2) and the table.
    let mut files: Vec<String> = std::fs::read_dir(&rep)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        ["by_omega.png", "by_omega.svg", "cells.md", "report.md"]
    );
    let svg = std::fs::read_to_string(rep.join("by_omega.svg")).unwrap();
    assert!(svg.contains("Largest error against frequency"));
    // The comparison's "ours" cells, read independently from the Parquet.
    let t = ResultsTable::load(&res).unwrap();
    let value = |act: &str, pe: f64, om: f64| -> f64 {
        let (a, p, w, m) = (
            t.column("actuator"),
            t.num("payload_error").unwrap(),
            t.num("trajectory_omega").unwrap(),
            t.num("msqerr1").unwrap(),
        );
        let i = (0..t.rows)
            .find(|&i| a.label(i) == act && p[i] == pe && w[i] == om)
            .unwrap();
        m[i]
    };
    let md = std::fs::read_to_string(rep.join("cells.md")).unwrap();
    let lines: Vec<&str> = md.lines().filter(|l| l.starts_with("| ")).collect();
    assert_eq!(
        lines[0],
        "| payload_error | trajectory.omega | msqerr1 book | msqerr1 ours (dc_motor) | msqerr1 ours (ideal) |"
    );
    assert_eq!(
        lines[1],
        format!(
            "| 0.1 | 2 | 0.000031 | {:.3e} | {:.3e} |",
            value("dc_motor", 0.1, 2.0),
            value("ideal", 0.1, 2.0)
        )
    );
    assert_eq!(
        lines[2],
        format!(
            "| 0.05 | 1 | — | {:.3e} | {:.3e} |",
            value("dc_motor", 0.05, 1.0),
            value("ideal", 0.05, 1.0)
        )
    );
    assert_eq!(lines[3], "| 0.3 | 1 | 0.001 | — | — |", "no such case");
    assert!(md.contains("Made up for the test."));
    let index = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(index.contains("## Ours beside made-up numbers") && index.contains("by_omega.svg"));
}

#[test]
fn report_orders_labels_as_numbers_and_says_what_it_cannot_draw() {
    let d = tmp("labels");
    let f = d.join("s.toml");
    std::fs::write(
        &f,
        "[study]\nname = \"labels\"\n[base]\nduration = 0.3\n[grid]\ntrajectory.omega = [10.9, 0.5, 2.33]\npayload_error = [0.0, 0.1, 0.2]\nmotor.la = [0.002, 0.004]\n",
    )
    .unwrap();
    let res = d.join("res");
    assert!(armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
        "--quiet"
    ])
    .status
    .success());
    let rep = d.join("rep");
    // motor.la does not enter a case without plant inductance: its two lines coincide.
    let o = armsweep(&[
        "report",
        res.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
        "--x",
        "payload_error",
        "--by",
        "trajectory.omega,motor.la",
        "--log-x",
        "true",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    let header = md
        .lines()
        .find(|l| l.starts_with("| payload_error"))
        .unwrap();
    let order: Vec<&str> = header.split(" | ").skip(1).collect();
    assert!(
        order[0].starts_with("0.5,")
            && order[2].starts_with("2.33,")
            && order[4].starts_with("10.9,"),
        "{header}"
    );
    assert!(md.contains("(identical to 0.5, 0.002)"), "{md}");
    assert!(
        md.contains("at or below zero are in the table but not in the figure"),
        "{md}"
    );
    assert!(
        !md.contains("Averaged over"),
        "nothing varies within a line: {md}"
    );
    let svg = std::fs::read_to_string(rep.join("msqerr1.svg")).unwrap();
    assert!(
        svg.contains("omega [rad/s],") && svg.contains("motor_la_j1 [H]"),
        "legend units, the title wrapped after its comma"
    );
    // An interrupted run's folder says so.
    let big = d.join("big.toml");
    std::fs::write(&big, "[study]\nname = \"big\"\n[base]\nduration = 0.2\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 130 }\n").unwrap();
    let res2 = d.join("res2");
    assert!(armsweep(&[
        "run",
        big.to_str().unwrap(),
        "--out",
        res2.to_str().unwrap(),
        "--quiet"
    ])
    .status
    .success());
    std::fs::remove_file(res2.join("part-00001.parquet")).unwrap();
    let manifest = res2.join("_manifest.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    m["finished"] = serde_json::Value::Null;
    std::fs::write(&manifest, m.to_string()).unwrap();
    let o = armsweep(&[
        "report",
        res2.to_str().unwrap(),
        "--out",
        d.join("rep2").to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("incomplete results: 2 of 3 parts are present") && err.contains("--resume"),
        "{err}"
    );
    assert!(std::fs::read_to_string(d.join("rep2/report.md"))
        .unwrap()
        .contains("incomplete results"));
}

/// Without `[report]`, the default report follows the sweep: x is the swept
/// parameter with most values, lines the next, the other swept ones facet
/// the figure into panels (nothing averaged), and a `[derive]`d parameter is
/// neither lines nor panels.
#[test]
fn the_default_report_follows_a_sweep_of_four_axes_and_a_derived_one() {
    use armsweep_report::report::default_specs;
    let d = tmp("default-report");
    let f = d.join("s.toml");
    std::fs::write(
        &f,
        "[study]\nname = \"four\"\n[base]\nduration = 0.4\n\
         [grid]\nactuator = [\"dc_motor\", \"ideal\"]\ncontrol.period = [0.02, 0.05]\n\
         payload_error = [0.0, 0.1, 0.2]\ntrajectory.omega = [1.0, 2.0, 3.0, 4.0]\n\
         [derive]\n\"control.prediction_step\" = \"control.period / 2\"\n",
    )
    .unwrap();
    let res = d.join("res");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = ResultsTable::load(&res).unwrap();
    // The derived parameter varies too, but is not swept.
    assert!(t
        .varying_parameters()
        .unwrap()
        .contains(&"control_prediction_step".to_string()));
    let specs = default_specs(&t).unwrap();
    assert_eq!(specs.len(), 2, "msqerr1 and msqerr2");
    let (_, s) = &specs[0];
    assert_eq!(s.x, "trajectory_omega", "the most values");
    assert_eq!(s.by, ["payload_error"], "the next most");
    assert_eq!(
        s.facet,
        ["actuator", "control_period"],
        "the rest, in the study's order"
    );
    let fig = figure(&t, "msqerr1", s).unwrap();
    assert_eq!(fig.plot.panels.len(), 4, "2 actuators x 2 periods");
    assert_eq!(
        fig.plot.series.len(),
        3,
        "one legend entry per payload error"
    );
    for p in &fig.plot.panels {
        assert_eq!(p.series.len(), 3, "{}", p.title);
        assert!(
            p.series.iter().all(|l| l.points.len() == 4),
            "{}: every omega",
            p.title
        );
    }
    assert_eq!(
        fig.plot.panels[0].title,
        "actuator, period = dc_motor, 0.02"
    );
    assert!(!fig.markdown.contains("Averaged over"), "{}", fig.markdown);
    assert_eq!(fig.markdown.matches("**actuator, period = ").count(), 4);
    assert!(
        fig.markdown
            .contains("| trajectory_omega [rad/s] ↓ · payload_error → |"),
        "{}",
        fig.markdown
    );
    // Each panel's value is the one case with those settings.
    let panel = &fig.plot.panels[3]; // ideal, 0.05
    let line = panel.series.iter().find(|l| l.label == "0.1").unwrap();
    let (omega, y) = line.points[1];
    let (om, pe, act, per, m) = (
        t.num("trajectory_omega").unwrap(),
        t.num("payload_error").unwrap(),
        t.column("actuator"),
        t.num("control_period").unwrap(),
        t.num("msqerr1").unwrap(),
    );
    let i = (0..t.rows)
        .find(|&i| om[i] == omega && pe[i] == 0.1 && act.label(i) == "ideal" && per[i] == 0.05)
        .unwrap();
    assert_eq!(y, m[i]);
    // The command draws it: one figure per metric, faceted.
    let o = armsweep(&[
        "report",
        res.to_str().unwrap(),
        "--out",
        d.join("rep").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(d.join("rep/msqerr1.svg").exists() && d.join("rep/msqerr2.png").exists());
    // Byte-stable: the same results draw the same files.
    let o = armsweep(&[
        "report",
        res.to_str().unwrap(),
        "--out",
        d.join("rep2").to_str().unwrap(),
    ]);
    assert!(o.status.success());
    for file in ["msqerr1.svg", "msqerr1.png", "report.md"] {
        assert_eq!(
            std::fs::read(d.join("rep").join(file)).unwrap(),
            std::fs::read(d.join("rep2").join(file)).unwrap(),
            "{file}"
        );
    }

    // A parameter with more values than a legend holds is never lines, and
    // what makes too many panels is averaged over, said in the table.
    let f2 = d.join("wide.toml");
    std::fs::write(
        &f2,
        "[study]\nname = \"wide\"\n[base]\nduration = 0.2\n\
         [grid]\npayload_error = { start = 0.0, stop = 0.26, num = 14 }\n\
         trajectory.omega = { start = 1.0, stop = 3.0, num = 15 }\n",
    )
    .unwrap();
    let res2 = d.join("res2");
    let o = armsweep(&[
        "run",
        f2.to_str().unwrap(),
        "--out",
        res2.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t2 = ResultsTable::load(&res2).unwrap();
    let (_, s2) = &default_specs(&t2).unwrap()[0];
    assert_eq!(s2.x, "trajectory_omega");
    assert!(
        s2.by.is_empty() && s2.facet.is_empty(),
        "14 values: neither lines nor panels"
    );
    let fig = figure(&t2, "m", s2).unwrap();
    assert!(
        fig.markdown.contains("Averaged over: payload_error."),
        "{}",
        fig.markdown
    );
}

#[test]
fn numeric_groups_sort_as_numbers() {
    let d = tmp("numeric-groups");
    // Groups of payload error 121, 1102 and 1346 (as labels: "121" sorts
    // after "1102" and before "1346" as text).
    let mut rows = Vec::new();
    for (k, e) in [1346.0, 121.0, 1102.0].into_iter().enumerate() {
        for (m, omega) in [2.0, 1.0].into_iter().enumerate() {
            let id = (k * 2 + m) as u64;
            rows.push(row(id, omega, 10.0, e, 1e-5, Status::Ok, 0));
        }
    }
    write_folder(&d, "groups", &rows, rows.len() as u64);
    let t = ResultsTable::load(&d).unwrap();
    let order: Vec<(String, f64)> = bands(&t, &spec(&t, false))
        .unwrap()
        .into_iter()
        .map(|r| (r.group[0].clone(), r.demand))
        .collect();
    assert_eq!(
        order,
        [
            ("121".to_string(), 1.0),
            ("121".to_string(), 2.0),
            ("1102".to_string(), 1.0),
            ("1102".to_string(), 2.0),
            ("1346".to_string(), 1.0),
            ("1346".to_string(), 2.0)
        ]
    );
}
