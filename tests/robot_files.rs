//! Which file a result came from (issue 34): two URDF files that share a
//! `<robot name>` (the UR5 and a variant of it with a heavier upper arm)
//! are two arms in the rows (`robot_file`), in `report`'s tables, and in
//! `match` and `best --by robot`; and every `rerun:` command `best` prints
//! for a URDF study reruns its row bit for bit.

mod common;
use common::{fresh_dir, stderr, stdout};

use arrow::array::{Array, AsArray};
use arrow::datatypes::{DataType, Float64Type};
use serde_json::Value as Json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Two same-named files, in two folders, by the same file name.
const FILES: [&str; 2] = ["arms/a/ur5.urdf", "arms/b/ur5.urdf"];
/// How `report`, `match` and `best` label them.
const LABELS: [&str; 2] = ["ur5 (a/ur5.urdf)", "ur5 (b/ur5.urdf)"];

/// A study over both files: 2 files x 2 payloads x 2 gear ratios, cases of
/// 0.05 s, and a figure with one line per arm.
const STUDY: &str = r#"[study]
name = "two-ur5s"

[base]
duration = 0.05
control.period = 0.01

[grid]
robot = ["arms/a/ur5.urdf", "arms/b/ur5.urdf"]
"robot.payload" = [0, 2]
"motor.gear_ratio" = [50, 100]

[[report.figure]]
name = "by_arm"
x = "robot.payload"
y = "msqerr1"
by = ["robot"]
"#;

/// `armsweep ARGS` run in `dir`, as a user in the study's folder runs it.
fn armsweep_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("binary runs")
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let o = armsweep_in(dir, args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    stdout(&o)
}

/// A folder holding the UR5, a variant with its upper arm's mass changed
/// (same `<robot name>`), and the study over both, run into `res`.
fn two_ur5s(name: &str) -> PathBuf {
    let d = fresh_dir("robot-files", name);
    let ur5 =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/ur5/ur5.urdf"))
            .unwrap();
    let heavier = ur5.replacen(r#"<mass value="8.393"/>"#, r#"<mass value="12.0"/>"#, 1);
    assert_ne!(heavier, ur5, "the upper arm's mass is in the file");
    assert!(heavier.contains(r#"<robot name="ur5""#));
    for (file, text) in FILES.iter().zip([&ur5, &heavier]) {
        let path = d.join(file);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
    std::fs::write(d.join("study.toml"), STUDY).unwrap();
    ok(&d, &["run", "study.toml", "--out", "res", "--quiet"]);
    d
}

/// The columns of every part of `dir`: numbers as f64 (NaN for null),
/// text as strings ("" for null).
type Columns = (BTreeMap<String, Vec<f64>>, BTreeMap<String, Vec<String>>);

fn read_parts(dir: &Path) -> Columns {
    let mut parts: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    parts.sort();
    read_files(&parts)
}

/// The columns of the Parquet `files`, in order.
fn read_files(files: &[PathBuf]) -> Columns {
    let (mut num, mut text) = (BTreeMap::new(), BTreeMap::new());
    for p in files {
        let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(
            std::fs::File::open(p).unwrap(),
        )
        .unwrap()
        .build()
        .unwrap();
        for batch in reader {
            let batch = batch.unwrap();
            for (f, a) in batch.schema().fields().iter().zip(batch.columns()) {
                match f.data_type() {
                    DataType::Utf8 | DataType::Dictionary(_, _) => {
                        let a = arrow::compute::cast(a, &DataType::Utf8).unwrap();
                        let a = a.as_string::<i32>();
                        let v: &mut Vec<String> = text.entry(f.name().clone()).or_default();
                        v.extend((0..a.len()).map(|i| {
                            Some(a.value(i))
                                .filter(|_| !a.is_null(i))
                                .unwrap_or_default()
                                .to_string()
                        }));
                    }
                    DataType::Boolean => {}
                    _ => {
                        let a = arrow::compute::cast(a, &DataType::Float64).unwrap();
                        let a = a.as_primitive::<Float64Type>();
                        let v: &mut Vec<f64> = num.entry(f.name().clone()).or_default();
                        v.extend((0..a.len()).map(|i| {
                            if a.is_null(i) {
                                f64::NAN
                            } else {
                                a.value(i)
                            }
                        }));
                    }
                }
            }
        }
    }
    (num, text)
}

/// Per file (absolute path), the rows of `res` that came from it.
fn rows_by_file(text: &BTreeMap<String, Vec<String>>) -> BTreeMap<String, Vec<usize>> {
    let mut out: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, f) in text["robot_file"].iter().enumerate() {
        out.entry(f.clone()).or_default().push(i);
    }
    out
}

#[test]
fn two_files_that_share_a_robot_name_stay_two_arms() {
    let d = two_ur5s("apart");
    let (num, text) = read_parts(&d.join("res"));
    assert_eq!(num["case_id"].len(), 8);

    // The rows: one robot name, and the file each came from, absolute.
    assert!(
        text["robot"].iter().all(|r| r == "ur5"),
        "{:?}",
        text["robot"]
    );
    let files: Vec<String> = FILES
        .iter()
        .map(|f| std::fs::canonicalize(d.join(f)).unwrap())
        .map(|p| p.to_str().unwrap().to_string())
        .collect();
    let by_file = rows_by_file(&text);
    assert_eq!(by_file.keys().collect::<Vec<_>>(), [&files[0], &files[1]]);
    assert!(by_file.values().all(|rows| rows.len() == 4), "{by_file:?}");
    // The heavier upper arm follows its path differently: merging the two
    // would average two arms.
    let metric = |file: &str, payload: f64, ratio: f64| -> f64 {
        let i = by_file[file]
            .iter()
            .copied()
            .find(|&i| num["robot_payload"][i] == payload && num["motor_gear_ratio_j1"][i] == ratio)
            .unwrap();
        num["msqerr1"][i]
    };
    assert_ne!(metric(&files[0], 2.0, 50.0), metric(&files[1], 2.0, 50.0));

    // `report`: one line per file, each the mean of that file's cases.
    ok(&d, &["report", "res", "--out", "rep"]);
    let md = std::fs::read_to_string(d.join("rep/report.md")).unwrap();
    let header = format!(
        "| robot_payload [kg] ↓ · robot → | {} | {} |",
        LABELS[0], LABELS[1]
    );
    assert!(md.contains(&header), "{md}");
    let columns: Vec<Vec<String>> = files
        .iter()
        .map(|f| {
            let means: Vec<f64> = [0.0, 2.0]
                .iter()
                .map(|&p| (metric(f, p, 50.0) + metric(f, p, 100.0)) / 2.0)
                .collect();
            armsweep_report::format_column(&means)
        })
        .collect();
    for (k, payload) in ["0", "2"].iter().enumerate() {
        let row = format!("| {payload} | {} | {} |", columns[0][k], columns[1][k]);
        assert!(md.contains(&row), "{row} in\n{md}");
    }
    assert!(!md.contains("Averaged over: robot"), "{md}");

    // `match --by robot` and `best --by robot`: one answer per file and
    // payload, each over that file's own cases.
    let label_of = |i: usize| {
        LABELS[files
            .iter()
            .position(|f| *f == text["robot_file"][i])
            .unwrap()]
    };
    ok(
        &d,
        &[
            "match",
            "res",
            "--demand",
            "robot.payload",
            "--supply",
            "motor.gear_ratio",
            "--metric",
            "msqerr1",
            "--threshold",
            "1e-3",
            "--by",
            "robot",
            "--out",
            "bands.parquet",
        ],
    );
    let (bands_num, bands_text) = read_files(&[d.join("bands.parquet")]);
    assert_eq!(
        bands_text["robot"],
        [LABELS[0], LABELS[0], LABELS[1], LABELS[1]]
    );
    assert_eq!(bands_num["robot_payload"], [0.0, 2.0, 0.0, 2.0]);
    assert!(
        bands_num["cases"].iter().all(|c| *c == 2.0),
        "{bands_num:?}"
    );
    assert!(
        bands_num["tested"].iter().all(|c| *c == 2.0),
        "{bands_num:?}"
    );

    let out = ok(
        &d,
        &[
            "best",
            "res",
            "--demand",
            "robot.payload",
            "--minimise",
            "msqerr1",
            "--by",
            "robot",
            "--out",
            "best.parquet",
        ],
    );
    for label in LABELS {
        let rows: Vec<&str> = out.lines().filter(|l| l.starts_with(label)).collect();
        assert_eq!(rows.len(), 2, "{label}: {out}");
        assert!(rows.iter().all(|r| r.ends_with("2 of 2")), "{rows:?}");
    }
    let (best_num, best_text) = read_files(&[d.join("best.parquet")]);
    assert_eq!(
        best_text["robot"],
        [LABELS[0], LABELS[0], LABELS[1], LABELS[1]]
    );
    for (k, id) in best_num["case_id"].iter().enumerate() {
        let i = num["case_id"].iter().position(|c| c == id).unwrap();
        assert_eq!(best_text["robot"][k], label_of(i), "case {id}");
        assert_eq!(best_num["cases"][k], 2.0);
    }
}

#[test]
fn every_rerun_command_best_prints_for_a_urdf_study_reruns_its_row_bit_for_bit() {
    let d = two_ur5s("rerun");
    let (num, text) = read_parts(&d.join("res"));
    let out = ok(
        &d,
        &[
            "best",
            "res",
            "--demand",
            "robot.payload",
            "--minimise",
            "msqerr1",
            "--by",
            "robot",
            "--out",
            "best.parquet",
        ],
    );
    let printed: Vec<&str> = out
        .lines()
        .filter_map(|l| l.trim().strip_prefix("rerun: "))
        .collect();
    assert_eq!(printed.len(), 4, "one per answer: {out}");
    let (best_num, best_text) = read_files(&[d.join("best.parquet")]);
    assert_eq!(
        best_text["command"], printed,
        "the table holds the printed commands"
    );
    // Every URDF study's answer names a file relative to the working
    // folder, as a catalogue is named; the GUI drives the built-in planar
    // arms only, so no link is printed.
    assert!(!out.contains("gui:"), "{out}");

    let scalars = [
        "msqerr1",
        "msqerr2",
        "max_position_error",
        "final_position_error",
        "final_tip_error",
        "prediction_amplification",
        "saturated_periods",
    ];
    let per_joint = [
        "peak_voltage",
        "bandwidth_no_load",
        "bandwidth_loaded",
        "bandwidth_electrical",
        "rms_current",
        "peak_current",
    ];
    for (k, command) in printed.iter().enumerate() {
        let i = num["case_id"]
            .iter()
            .position(|c| *c == best_num["case_id"][k])
            .unwrap();
        let file = Path::new(&text["robot_file"][i])
            .strip_prefix(std::fs::canonicalize(&d).unwrap())
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        assert!(
            command.contains(&format!(" --set robot={file} ")),
            "{command} names {file}"
        );
        // Plain words (no quoting needed): the command splits on spaces.
        assert!(!command.contains(['\'', '"', '\\', '$']), "{command}");
        let words: Vec<&str> = command.split(' ').collect();
        assert_eq!(words[..2], ["armsweep", "simulate"], "{command}");
        let mut args = words[1..].to_vec();
        args.push("--json");
        let o = armsweep_in(&d, &args);
        assert!(o.status.success(), "{command}: {}", stderr(&o));
        let json: Json = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(json["status"], "ok", "{command}");
        assert_eq!(text["status"][i], "ok");
        // A JSON null is the row's null (NaN here).
        let bits = |v: &Json| v.as_f64().unwrap_or(f64::NAN).to_bits();
        for c in scalars {
            assert_eq!(bits(&json[c]), num[c][i].to_bits(), "{c}: {command}");
        }
        let joints = json["joints"].as_array().unwrap().len();
        assert_eq!(joints, 6);
        for c in per_joint {
            for j in 0..joints {
                let column = &num[&format!("{c}_j{}", j + 1)];
                assert_eq!(
                    bits(&json[c][j]),
                    column[i].to_bits(),
                    "{c}_j{}: {command}",
                    j + 1
                );
            }
        }
    }
}
