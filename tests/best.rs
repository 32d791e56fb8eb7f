//! `armsweep best` (issue 22): the passing case that minimises a column per
//! demand value, checked against a plain loop over the Parquet parts that
//! shares no code with it, and the rerun command it prints checked by
//! running it.

#![allow(clippy::needless_range_loop)] // row loops over parallel columns, as the check reads

mod common;
use common::{armsweep, best_of_moves, fresh_dir, stderr, stdout};

use arrow::array::{Array, AsArray};
use arrow::datatypes::{DataType, Float64Type};
use serde_json::Value as Json;
use std::collections::BTreeMap;
use std::path::Path;

/// Every column of every part of `dir`, numbers as f64 (NaN for null) and
/// text as strings ("" for null).
fn read_all(dir: &Path) -> (BTreeMap<String, Vec<f64>>, BTreeMap<String, Vec<String>>) {
    let (mut num, mut text) = (BTreeMap::new(), BTreeMap::new());
    for batch in common::record_batches(dir) {
        for (f, a) in batch.schema().fields().iter().zip(batch.columns()) {
            match f.data_type() {
                DataType::Utf8 | DataType::Dictionary(_, _) => {
                    let a = arrow::compute::cast(a, &DataType::Utf8).unwrap();
                    let a = a.as_string::<i32>();
                    text.entry(f.name().clone())
                        .or_insert_with(Vec::new)
                        .extend((0..a.len()).map(|i| {
                            if a.is_null(i) {
                                String::new()
                            } else {
                                a.value(i).to_string()
                            }
                        }));
                }
                DataType::Boolean => {}
                _ => {
                    let a = arrow::compute::cast(a, &DataType::Float64).unwrap();
                    let a = a.as_primitive::<Float64Type>();
                    num.entry(f.name().clone()).or_insert_with(Vec::new).extend(
                        (0..a.len()).map(|i| if a.is_null(i) { f64::NAN } else { a.value(i) }),
                    );
                }
            }
        }
    }
    (num, text)
}

#[test]
fn best_agrees_with_a_plain_loop_and_its_commands_rerun_the_case() {
    let dir = fresh_dir("best", "moves");
    let res = dir.join("res");
    let o = armsweep(&[
        "run",
        "studies/motors/moves.toml",
        "--out",
        res.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = dir.join("best.parquet");
    let o = best_of_moves(&res, &table);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed = stdout(&o);

    // The plain loop: per move time, the passing case with the smallest
    // (price, gear ratio, case id).
    let (num, text) = read_all(&res);
    let n = num["case_id"].len();
    let mut want: BTreeMap<u64, (f64, f64, u64)> = BTreeMap::new();
    for i in 0..n {
        let passes = text["status"][i] == "ok"
            && num["saturated_periods"][i] == 0.0
            && num["max_position_error"][i] <= 0.02
            && num["current_ratio_rms_j1"][i] <= 1.0
            && num["current_ratio_rms_j2"][i] <= 1.0;
        if !passes {
            continue;
        }
        let key = (
            num["motor_price_j1"][i],
            num["motor_gear_ratio_j1"][i],
            num["case_id"][i] as u64,
        );
        let demand = (num["trajectory_move_time"][i] * 1000.0).round() as u64;
        let e = want.entry(demand).or_insert(key);
        if key < *e {
            *e = key;
        }
    }
    assert!(
        want.len() >= 3,
        "the study must have answers to compare: {want:?}"
    );

    let (got_num, got_text) = read_all_file(&table);
    let rows = got_num["case_id"].len();
    assert_eq!(rows, 4, "one row per move time");
    for r in 0..rows {
        let demand = (got_num["trajectory_move_time"][r] * 1000.0).round() as u64;
        match want.get(&demand) {
            Some(&(price, ratio, id)) => {
                assert_eq!(got_num["case_id"][r] as u64, id, "move time {demand} ms");
                assert_eq!(got_num["motor_price_j1"][r], price);
                assert_eq!(got_num["motor_gear_ratio_j1"][r], ratio);
            }
            None => assert!(
                got_num["case_id"][r].is_nan(),
                "no case passes at {demand} ms"
            ),
        }
    }

    // The printed command reruns the case: `simulate --json` gives the
    // row's figures bit for bit.
    let command = printed
        .lines()
        .find_map(|l| l.trim().strip_prefix("rerun: armsweep "))
        .expect("a rerun line");
    assert_eq!(got_text["command"][0], format!("armsweep {command}"));
    let mut args: Vec<&str> = command.split(' ').collect();
    args.push("--json");
    let o = armsweep(&args);
    assert!(o.status.success(), "{command}: {}", stderr(&o));
    let json: Json = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(
        json["max_position_error"].as_f64().unwrap(),
        got_num["max_position_error"][0],
        "{command}"
    );
    // And the GUI link names the same settings.
    let url = &got_text["gui_url"][0];
    assert!(url.starts_with("http://127.0.0.1:8765/?set="), "{url}");
    assert!(url.contains("set=trajectory.kind=joint"), "{url}");

    // `match` takes a move time as its demand; ratios of a gear ratio to a
    // time mean nothing and are not printed (the --out table documents them).
    let o = armsweep(&[
        "match",
        res.to_str().unwrap(),
        "--demand",
        "trajectory.move_time",
        "--supply",
        "motor.gear_ratio",
        "--metric",
        "max_position_error",
        "--threshold",
        "0.02",
        "--by",
        "motor.model",
        "--require",
        "current_ratio_rms_j1 <= 1",
        "--figure",
        dir.join("fr").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    let header = table.lines().next().unwrap();
    assert!(
        header.starts_with("motor_model  trajectory_move_time  band_low"),
        "{header}"
    );
    assert!(!header.contains("ratio_low"), "{header}");
    // M-120 at 1.2 s: ratios 50 and 80 pass; below, the current requirement fails.
    let row = table
        .lines()
        .find(|l| l.starts_with("M-120") && l.split_whitespace().nth(1) == Some("1.2"))
        .unwrap();
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(&cells[2..4], ["50", "80"], "{row}");
    assert_eq!(
        cells[4..8].join(" "),
        "require current_ratio_rms_j1 <= 1",
        "{row}"
    );

    // Refusals: an unknown column (with the nearest), a metric without a
    // threshold.
    for (args, says) in [
        (
            vec![
                "--demand",
                "trajectory.move_time",
                "--minimise",
                "motor_prize_j1",
            ],
            "motor_price_j1",
        ),
        (
            vec![
                "--demand",
                "trajectory.move_time",
                "--minimise",
                "motor_price_j1",
                "--metric",
                "msqerr1",
            ],
            "--threshold",
        ),
    ] {
        let mut all = vec!["best", res.to_str().unwrap()];
        all.extend(args);
        let o = armsweep(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}");
        assert!(stderr(&o).contains(says), "{all:?}: {}", stderr(&o));
    }
}

fn read_all_file(file: &Path) -> (BTreeMap<String, Vec<f64>>, BTreeMap<String, Vec<String>>) {
    let dir = file.with_extension("d");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(file, dir.join("t.parquet")).unwrap();
    read_all(&dir)
}
