//! The thermal check's duty cycle (issue 35): `trajectory.cycle_time`, the
//! rms current over one whole cycle whose time after the simulated end holds
//! the final pose at the final current, against a trace; the default (the
//! simulated time) leaves every figure as it was; a short cycle is refused.

mod common;
use common::{armsweep, fresh_dir, run_study, stderr, stdout};

use serde_json::Value as Json;

/// A joint move of planar2r: 1 s move, 0.5 s settle, so t_sim = 30 periods
/// of T = 0.05 s.
const MOVE: &[&str] = &["trajectory.kind=joint", "motor.i_cont=6"];

/// `simulate --json --trace FILE.csv` with [`MOVE`] and `sets`: the JSON
/// and the trace's columns by name.
fn simulate(sets: &[&str], name: &str) -> (Json, std::collections::HashMap<String, Vec<f64>>) {
    let all: Vec<&str> = MOVE.iter().chain(sets).copied().collect();
    common::simulate_traced("cycle", name, &all)
}

fn joints(json: &Json, key: &str) -> Vec<f64> {
    json[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key}: {json}"))
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

#[test]
fn the_cycle_rms_is_the_traces_rms_plus_the_hold_at_the_final_current() {
    let cycle = 5.0;
    let (json, t) = simulate(&["trajectory.cycle_time=5"], "formula");
    // t_sim: the 30 periods of T that ran; the trace's samples are t = i T1,
    // i = 0 … 1500 (both ends), and its last time is t_sim.
    let t_sim = json["simulated_time"].as_f64().unwrap();
    assert_eq!(t_sim, 30.0 * 0.05);
    assert_eq!(json["periods"], 30);
    let time = &t["t"];
    assert_eq!(time.len(), 1501);
    assert!((time[time.len() - 1] - t_sim).abs() < 1e-12 && time[0] == 0.0);
    assert_eq!(json["parameters"]["trajectory.cycle_time"], 5.0);
    let (rms, last, got) = (
        joints(&json, "rms_current"),
        joints(&json, "final_current"),
        joints(&json, "rms_current_cycle"),
    );
    for j in 0..2 {
        let i = &t[&format!("current_j{}", j + 1)];
        let mean_sq = i.iter().map(|x| x * x).sum::<f64>() / i.len() as f64;
        let i_final = i[i.len() - 1];
        // rms_cycle² · cycle = rms_sim² · t_sim + (cycle − t_sim) · i_final².
        let want = ((mean_sq * t_sim + (cycle - t_sim) * i_final * i_final) / cycle).sqrt();
        assert!(
            (got[j] - want).abs() <= 1e-12 * want,
            "joint {j}: {} vs {want}",
            got[j]
        );
        assert!((last[j] - i_final).abs() <= 1e-12 * i_final.abs().max(1e-300));
        assert!((rms[j] - mean_sq.sqrt()).abs() <= 1e-12 * rms[j]);
        // Holding the pose against gravity takes less current than the
        // move: the longer cycle lowers the rms, but not to zero.
        assert!(
            got[j] < rms[j] && got[j] > i_final.abs() * 0.99,
            "joint {j}"
        );
    }
    // The text says the same numbers.
    let mut args = vec!["simulate"];
    for s in MOVE.iter().chain(&["trajectory.cycle_time=5"]) {
        args.extend(["--set", s]);
    }
    let text = stdout(&armsweep(&args));
    let line = text
        .lines()
        .find(|l| l.starts_with("rms current over cycle"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        line.contains(&format!("{:.4}, {:.4} A", got[0], got[1]))
            && line.contains("cycle 5 s: t_sim = 1.5000 s, then 3.5000 s held at"),
        "{line}"
    );
}

#[test]
fn the_default_cycle_is_the_simulated_time_and_changes_nothing() {
    // Unset, set to t_sim as the user writes it (1.5, within 1e-9 of
    // 30 × 0.05), and set to exactly what resolution defaults to: the
    // same outcome bit for bit, and the cycle rms is the simulated one.
    let base = common::resolved(MOVE);
    let default = match base
        .values
        .iter()
        .find(|(k, _)| *k == "trajectory.cycle_time")
    {
        Some((_, armsweep_study::params::Value::Float(x))) => *x,
        other => panic!("{other:?}"),
    };
    assert_eq!(default, 30.0 * 0.05);
    let outcome = |extra: &[String]| {
        let sets: Vec<String> = MOVE
            .iter()
            .map(|s| s.to_string())
            .chain(extra.iter().cloned())
            .collect();
        let r = common::resolved(&sets);
        let o = armsweep_core::run_case(&r.case, None);
        let cycle = armsweep_study::params::rms_current_cycle(
            &o,
            armsweep_study::params::CycleTimes::of_values(&r.values),
        );
        (format!("{o:?}"), o.rms_current.clone(), cycle)
    };
    let (unset, rms, cycle) = outcome(&[]);
    assert_eq!(
        cycle.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        rms.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    for extra in [
        "trajectory.cycle_time=1.5".to_string(),
        format!("trajectory.cycle_time={default:?}"),
    ] {
        let (set, rms_set, cycle_set) = outcome(std::slice::from_ref(&extra));
        assert_eq!(set, unset, "{extra}");
        assert_eq!(rms_set, rms, "{extra}");
        assert_eq!(cycle_set, rms, "{extra}");
    }
    // And a longer cycle does change the cycle's rms, not the simulated one.
    let (longer, rms_longer, cycle_longer) = outcome(&["trajectory.cycle_time=3".into()]);
    assert_eq!(longer, unset);
    assert_eq!(rms_longer, rms);
    assert!(cycle_longer[0] != rms[0] && cycle_longer[1] != rms[1]);
}

#[test]
fn the_results_take_the_thermal_ratio_over_the_cycle() {
    use arrow::array::{Array, Float64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let dir = fresh_dir("cycle", "results");
    let batch = |name: &str, extra: &str| {
        let out = dir.join(name);
        let o = run_study(
            &dir.join(format!("{name}.toml")),
            &format!("[study]\nname = \"{name}\"\n[base]\ntrajectory.kind = \"joint\"\nmotor.i_cont = 6\n{extra}"),
            &out,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let part = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .find(|e| e.file_name().to_string_lossy().starts_with("part-"))
            .unwrap();
        ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(part.path()).unwrap())
            .unwrap()
            .build()
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
    };
    // Row 0: the cycle unset (t_sim); rows 1, 2: 1.5 s (t_sim as written)
    // and a 6 s cycle.
    let unset = batch("unset", "");
    let set = batch("set", "[grid]\ntrajectory.cycle_time = [1.5, 6]\n");
    // Column `name`'s value at row 0 (unset), 1 (1.5 s), 2 (6 s); NaN for null.
    let value = |name: &str, row: usize| {
        let (b, r) = if row == 0 {
            (&unset, 0)
        } else {
            (&set, row - 1)
        };
        let c = b
            .column_by_name(name)
            .unwrap_or_else(|| panic!("{name}"))
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap()
            .clone();
        if c.is_null(r) {
            f64::NAN
        } else {
            c.value(r)
        }
    };
    assert_eq!((unset.num_rows(), set.num_rows()), (1, 2));
    let cycle_time = |row| value("trajectory_cycle_time", row);
    assert_eq!(
        (cycle_time(0), cycle_time(1), cycle_time(2)),
        (30.0 * 0.05, 1.5, 6.0)
    );
    for j in 1..=2 {
        let rms = |row| value(&format!("rms_current_j{j}"), row);
        let cycle = |row| value(&format!("rms_current_cycle_j{j}"), row);
        let ratio = |row| value(&format!("current_ratio_rms_j{j}"), row);
        for row in 0..3 {
            assert_eq!(ratio(row), cycle(row) / 6.0, "j{j} row {row}");
            assert_eq!(rms(row).to_bits(), rms(0).to_bits(), "j{j} row {row}");
        }
        // The default and t_sim as written: exactly the simulated rms, the
        // ratio as before the cycle existed.
        for row in 0..2 {
            assert_eq!(cycle(row).to_bits(), rms(row).to_bits(), "j{j} row {row}");
            assert_eq!(ratio(row), rms(row) / 6.0);
        }
        assert!(cycle(2) < rms(2), "j{j}: {} vs {}", cycle(2), rms(2));
    }
}

#[test]
fn a_cycle_shorter_than_the_simulated_time_is_refused() {
    let mut args = vec!["simulate"];
    for s in MOVE.iter().chain(&["trajectory.cycle_time=1.2"]) {
        args.extend(["--set", s]);
    }
    let o = armsweep(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("trajectory.cycle_time")
            && e.contains("1.2 s is shorter than the simulated time t_sim = 1.5 s")
            && e.contains("at least 1.5 s"),
        "{e}"
    );
    assert!(stdout(&o).is_empty());
    // A sinusoid's t_sim: 63 periods for t_f = pi.
    let o = armsweep(&["simulate", "--set", "trajectory.cycle_time=3.1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("t_sim = 3.15 s (63 control periods"),
        "{}",
        stderr(&o)
    );
}
