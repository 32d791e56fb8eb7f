//! Armature currents (issue 22): traced, summed into `rms_current` and
//! `peak_current`, and held against the motors' ratings.

mod common;
use common::{fresh_dir, run_study, stderr};

use serde_json::Value as Json;

/// `simulate --json --trace FILE.csv` with `sets`: the JSON and the trace's
/// columns by name.
fn simulate(sets: &[&str], name: &str) -> (Json, std::collections::HashMap<String, Vec<f64>>) {
    common::simulate_traced("currents", name, sets)
}

fn per_joint(json: &Json, key: &str) -> Vec<f64> {
    json["parameters"][key]
        .as_array()
        .unwrap_or_else(|| panic!("{key}"))
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

#[test]
fn without_inductance_the_current_is_the_voltage_left_after_the_back_emf() {
    // i = (u − Kb Kg qd) / Ra at every sample, and rms_current and
    // peak_current are the trace's RMS and largest |i| (MSQERR's samples).
    let (json, t) = simulate(&["duration=1"], "plain");
    let (kb, kg, ra) = (
        per_joint(&json, "plant.motor.kb"),
        per_joint(&json, "motor.gear_ratio"),
        per_joint(&json, "plant.motor.ra"),
    );
    for j in 0..2 {
        let (u, qd, i) = (
            &t[&format!("u_j{}", j + 1)],
            &t[&format!("qd_j{}", j + 1)],
            &t[&format!("current_j{}", j + 1)],
        );
        let scale = i.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for k in 0..i.len() {
            let want = (u[k] - kb[j] * kg[j] * qd[k]) / ra[j];
            assert!(
                (i[k] - want).abs() <= 1e-9 * scale,
                "joint {j} sample {k}: {} vs {want}",
                i[k]
            );
        }
        let rms = (i.iter().map(|x| x * x).sum::<f64>() / i.len() as f64).sqrt();
        let peak = i.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let got_rms = json["rms_current"][j].as_f64().unwrap();
        let got_peak = json["peak_current"][j].as_f64().unwrap();
        // The CSV's decimals carry about 16 digits.
        assert!(
            (got_rms - rms).abs() <= 1e-12 * rms,
            "rms {got_rms} vs {rms}"
        );
        assert!(
            (got_peak - peak).abs() <= 1e-12 * peak,
            "peak {got_peak} vs {peak}"
        );
        assert!(rms > 0.1 && peak > rms, "joint {j}: rms {rms}, peak {peak}");
    }
}

#[test]
fn with_inductance_the_current_is_the_state_of_the_armature_circuit() {
    // La di/dt = u − Ra i − Kb Kg qd (eq. 2) between the traced samples,
    // by the trapezoid rule at a step far below La/Ra = 2 ms.
    let (json, t) = simulate(
        &[
            "plant.inductance=true",
            "duration=0.2",
            "integration.step=0.0001",
        ],
        "inductance",
    );
    let (kb, kg, ra, la) = (
        per_joint(&json, "plant.motor.kb"),
        per_joint(&json, "motor.gear_ratio"),
        per_joint(&json, "plant.motor.ra"),
        per_joint(&json, "motor.la"),
    );
    let time = &t["t"];
    for j in 0..2 {
        let (u, qd, i) = (
            &t[&format!("u_j{}", j + 1)],
            &t[&format!("qd_j{}", j + 1)],
            &t[&format!("current_j{}", j + 1)],
        );
        let slope = |k: usize| (u[k] - ra[j] * i[k] - kb[j] * kg[j] * qd[k]) / la[j];
        let scale = i.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let (mut checked, mut jumps) = (0, 0);
        for k in 0..i.len() - 1 {
            if u[k] != u[k + 1] {
                // A new period's command: a state cannot jump with it (the
                // current without inductance would, by Δu / Ra).
                let du = (u[k + 1] - u[k]).abs();
                if du > 0.5 {
                    assert!(
                        (i[k + 1] - i[k]).abs() < 0.25 * du / ra[j],
                        "joint {j} sample {k}: the current jumps with the command"
                    );
                    jumps += 1;
                }
                continue;
            }
            let h = time[k + 1] - time[k];
            let want = i[k] + 0.5 * h * (slope(k) + slope(k + 1));
            assert!(
                (i[k + 1] - want).abs() <= 2e-3 * scale,
                "joint {j} sample {k}: {} vs {want}",
                i[k + 1]
            );
            checked += 1;
        }
        assert!(
            checked > 1000 && jumps > 0,
            "{checked} steps, {jumps} command steps checked"
        );
    }
}

#[test]
fn the_results_hold_the_currents_against_the_catalogue_ratings() {
    use arrow::array::{Array, Float64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let dir = fresh_dir("currents", "ratings");
    // A rates its currents, B does not.
    std::fs::write(
        dir.join("motors.csv"),
        "name,ra,la,ki,kb,jm,bm,i_cont,i_peak\nA,1.0,2e-3,0.25,0.25,2e-4,1e-4,6,60\nB,1.5,2e-3,0.15,0.15,1e-4,5e-5,,\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = run_study(
        &dir.join("study.toml"),
        "[study]\nname = \"ratings\"\n[base]\nmotor.catalog = \"motors.csv\"\nmotor.model = [\"A\", \"B\"]\nduration = 0.5\n[grid]\nactuator = [\"dc_motor\", \"ideal\"]\n",
        &out,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let part = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .find(|e| e.file_name().to_string_lossy().starts_with("part-"))
        .unwrap();
    let batch = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(part.path()).unwrap())
        .unwrap()
        .build()
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    let col = |name: &str| {
        batch
            .column_by_name(name)
            .unwrap_or_else(|| panic!("{name}"))
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap()
            .clone()
    };
    let (rms, peak) = (col("rms_current_j1"), col("peak_current_j1"));
    let (i_cont, i_peak) = (col("motor_i_cont_j1"), col("motor_i_peak_j1"));
    // Row 0: DC motors; joint 1 rated, joint 2 not.
    assert_eq!((i_cont.value(0), i_peak.value(0)), (6.0, 60.0));
    assert_eq!(col("current_ratio_rms_j1").value(0), rms.value(0) / 6.0);
    assert_eq!(col("current_ratio_peak_j1").value(0), peak.value(0) / 60.0);
    assert!(col("rms_current_j2").is_valid(0));
    assert!(col("motor_i_cont_j2").is_null(0) && col("current_ratio_rms_j2").is_null(0));
    // Row 1: ideal actuators have no currents.
    assert!(rms.is_null(1) && col("current_ratio_rms_j1").is_null(1));
}
