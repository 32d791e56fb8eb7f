//! Per-joint columns come from the robots a study really resolves: a study's
//! own 3-joint planar arm, its own 6-joint DH arm, and a robot axis mixing
//! 2 and 6 joints all write `_j1` … `_jN`, filled where the joint exists and
//! null where a robot has no such joint.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;

use std::path::PathBuf;

use arrow::array::{Array, AsArray};
use arrow::datatypes::{DataType, Float64Type};
use arrow::record_batch::RecordBatch;
use common::armsweep;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir("joints", name)
}

/// Runs `text` as a study and returns its rows as one batch.
fn run(name: &str, text: &str) -> RecordBatch {
    let d = tmp(name);
    let f = d.join("study.toml");
    std::fs::write(&f, text).unwrap();
    let out = d.join("out");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut batches = Vec::new();
    let mut parts: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    parts.sort();
    for p in parts {
        let r = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(p).unwrap())
            .unwrap()
            .build()
            .unwrap();
        batches.extend(r.map(|b| b.unwrap()));
    }
    arrow::compute::concat_batches(&batches[0].schema(), &batches).unwrap()
}

const PER_JOINT: &[&str] = &[
    "motor_gear_ratio",
    "motor_ki",
    "motor_jm",
    "peak_voltage",
    "bandwidth_no_load",
    "bandwidth_loaded",
    "bandwidth_electrical",
];

fn column<'a>(b: &'a RecordBatch, name: &str) -> &'a arrow::array::Float64Array {
    b.column_by_name(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .as_primitive::<Float64Type>()
}

/// Every per-joint column exists up to `_jN` and not beyond; row `i` has
/// values for its first `joints(i)` joints and nulls after.
fn check(b: &RecordBatch, n: usize, joints: impl Fn(usize) -> usize) {
    for stem in PER_JOINT {
        assert!(
            b.column_by_name(&format!("{stem}_j{}", n + 1)).is_none(),
            "{stem}_j{} should not exist",
            n + 1
        );
        for j in 1..=n {
            let c = column(b, &format!("{stem}_j{j}"));
            for i in 0..b.num_rows() {
                if j <= joints(i) {
                    assert!(
                        c.is_valid(i) && c.value(i).is_finite(),
                        "{stem}_j{j} row {i} is filled"
                    );
                } else {
                    assert!(c.is_null(i), "{stem}_j{j} row {i} is null");
                }
            }
        }
    }
}

#[test]
fn a_study_defined_three_joint_planar_arm_writes_three_joint_columns() {
    let b = run(
        "planar3",
        r#"
[study]
name = "own3r"
[robot]
name = "my3r"
kind = "planar"
payload = 0.5
links = [
  { length = 0.4, mass = 4.0, com = 0.2, inertia = 0.0533 },
  { length = 0.3, mass = 2.5, com = 0.15, inertia = 0.01875 },
  { length = 0.2, mass = 1.0, com = 0.1, inertia = 0.00333 },
]
[motors]
ra = [1.0, 1.5, 2.0]
la = 2e-3
ki = [0.25, 0.15, 0.1]
kb = [0.25, 0.15, 0.1]
jm = [2e-4, 1e-4, 5e-5]
bm = [1e-4, 5e-5, 2e-5]
gear_ratio = [30, 30, 45]
vmax = 48
[base]
duration = 0.2
trajectory.velocity_amplitude = 1
[grid]
payload_error = [0.0, 0.1]
"#,
    );
    check(&b, 3, |_| 3);
    let kg3 = column(&b, "motor_gear_ratio_j3");
    assert_eq!(kg3.value(0), 45.0, "joint 3's own gear ratio is kept");
}

#[test]
fn a_study_defined_six_joint_dh_arm_writes_six_joint_columns() {
    let b = run(
        "dh6",
        r#"
[study]
name = "own6"
[robot]
name = "my6"
kind = "dh_standard"
payload = 1.0
links = [
  { a = 0.0, alpha = 1.5707963267948966, d = 0.67, mass = 0.0, com = [0, 0, 0], inertia = [0.175, 0.35, 0.175] },
  { a = 0.43, alpha = 0.0, d = 0.0, mass = 17.4, com = [-0.36, 0.006, 0.23], inertia = [0.13, 0.524, 0.539] },
  { a = 0.02, alpha = -1.5707963267948966, d = 0.15, mass = 4.8, com = [-0.02, -0.014, 0.07], inertia = [0.066, 0.086, 0.02] },
  { a = 0.0, alpha = 1.5707963267948966, d = 0.43, mass = 0.82, com = [0, 0.019, 0], inertia = [1.8e-3, 1.3e-3, 1.8e-3] },
  { a = 0.0, alpha = -1.5707963267948966, d = 0.0, mass = 0.34, com = [0, 0, 0], inertia = [0.3e-3, 0.4e-3, 0.3e-3] },
  { a = 0.0, alpha = 0.0, d = 0.0, mass = 0.09, com = [0, 0, 0.032], inertia = [0.15e-3, 0.15e-3, 0.04e-3] },
]
[motors]
ra = [2.1, 2.1, 2.1, 6.7, 6.7, 6.7]
la = 2e-3
ki = [0.22, 0.22, 0.22, 0.075, 0.075, 0.075]
kb = [0.22, 0.22, 0.22, 0.075, 0.075, 0.075]
jm = [2e-4, 2e-4, 2e-4, 3.3e-5, 3.3e-5, 3.3e-5]
bm = [1.5e-3, 8e-4, 1.4e-3, 7e-5, 8e-5, 4e-5]
gear_ratio = [62, 108, 54, 76, 72, 77]
vmax = 40
[base]
duration = 0.1
trajectory.velocity_amplitude = 0.5
"#,
    );
    check(&b, 6, |_| 6);
    assert_eq!(column(&b, "motor_gear_ratio_j6").value(0), 77.0);
}

#[test]
fn a_robot_axis_mixing_two_and_six_joints_fills_what_exists() {
    let b = run(
        "mixed",
        "[study]\nname = \"mixed\"\n[base]\nduration = 0.1\ntrajectory.velocity_amplitude = 0.5\n[grid]\nrobot = [\"planar2r\", \"puma560\"]\n",
    );
    let robot = arrow::compute::cast(b.column_by_name("robot").unwrap(), &DataType::Utf8).unwrap();
    let robot = robot.as_string::<i32>();
    let names: Vec<&str> = (0..b.num_rows()).map(|i| robot.value(i)).collect();
    assert_eq!(names, ["planar2r", "puma560"]);
    check(&b, 6, |i| if names[i] == "planar2r" { 2 } else { 6 });
}
