//! Motor catalogues (issue 22): `motor.catalog` + `motor.model` set the
//! motors of the controller's model and the plant, from the command line
//! and in studies, and what cannot be used is refused where it is.

mod common;
use common::{armsweep, fresh_dir, run_study, stderr, stdout};

use serde_json::Value as Json;

/// `simulate --json` with `sets`: its parameters.
fn parameters(sets: &[&str]) -> Json {
    let mut args = vec!["simulate", "--json", "--set", "duration=0.2"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = armsweep(&args);
    assert!(o.status.success(), "{sets:?}: {}", stderr(&o));
    serde_json::from_str::<Json>(&stdout(&o)).unwrap()["parameters"].clone()
}

#[test]
fn a_catalogue_motor_sets_both_models_motors() {
    let cat = "motor.catalog=motors/illustrative.csv";
    // One name for every joint: M-400's row of motors/illustrative.csv.
    let p = parameters(&[cat, "motor.model=M-400"]);
    for (key, want) in [
        ("motor.ra", 0.6),
        ("motor.la", 1.5e-3),
        ("motor.ki", 0.32),
        ("motor.kb", 0.32),
        ("motor.jm", 4.5e-4),
        ("motor.bm", 1.5e-4),
        // The plant's follow unless plant.motor.* says otherwise.
        ("plant.motor.ra", 0.6),
        ("plant.motor.jm", 4.5e-4),
    ] {
        assert_eq!(p[key], serde_json::json!([want, want]), "{key}");
    }
    assert_eq!(p["motor.model"], "M-400");
    // Gear ratio and supply stay the robot's (planar2r: 30, 48 V).
    assert_eq!(p["motor.gear_ratio"], serde_json::json!([30.0, 30.0]));
    assert_eq!(p["motor.vmax"], serde_json::json!([48.0, 48.0]));
    // One per joint; a plant override still applies.
    let p = parameters(&[cat, "motor.model=M-400,M-120", "plant.motor.ra=2"]);
    assert_eq!(p["motor.ra"], serde_json::json!([0.6, 1.6]));
    assert_eq!(p["motor.ki"], serde_json::json!([0.32, 0.18]));
    assert_eq!(p["plant.motor.ra"], serde_json::json!([2.0, 2.0]));
}

#[test]
fn what_cannot_be_used_is_refused_with_what_would_be_right() {
    let cat = "motor.catalog=motors/illustrative.csv";
    for (sets, needle) in [
        (&["motor.model=M-400"][..], "set motor.catalog"),
        (&[cat], "no motor.model picks from it"),
        (&[cat, "motor.model=M-4OO"], "did you mean `M-400`"),
        (
            &[cat, "motor.model=M-400,M-120,M-60"],
            "3 names for 2 joints",
        ),
        (
            &[cat, "motor.model=M-400", "motor.ra=1"],
            "set together with motor.model",
        ),
        (
            &[cat, "motor.model=M-400", "motor.bandwidth=40"],
            "set together with motor.model",
        ),
        (
            &["motor.catalog=motors/missing.csv", "motor.model=M-400"],
            "cannot read the motor catalogue",
        ),
        (
            &["motor.catalog=motors/illustrative.txt", "motor.model=M-400"],
            "ending in .csv",
        ),
        (&[cat, "motor.model=M-400,"], "an empty name"),
    ] {
        let mut args = vec!["simulate"];
        for s in sets {
            args.extend(["--set", s]);
        }
        let o = armsweep(&args);
        assert_eq!(o.status.code(), Some(2), "{sets:?}");
        assert!(stderr(&o).contains(needle), "{sets:?}: {}", stderr(&o));
    }
}

#[test]
fn a_study_sweeps_catalogue_motors_and_refuses_a_bad_catalogue_at_its_line() {
    let dir = fresh_dir("catalog", "study");
    let (csv, study) = (dir.join("motors.csv"), dir.join("study.toml"));
    let header = "name,ra,la,ki,kb,jm,bm\n";
    let (a, b) = (
        "A,1.0,2e-3,0.25,0.25,2e-4,1e-4\n",
        "B,1.6,2e-3,0.18,0.18,8e-5,4e-5\n",
    );
    std::fs::write(&csv, format!("{header}{a}{b}")).unwrap();
    let sweep = "[study]\nname = \"cat\"\n[base]\nmotor.catalog = \"motors.csv\"\nduration = 0.3\n[grid]\nmotor.model = [\"A\", \"B\", [\"A\", \"B\"]]\n";
    let out = dir.join("out");
    let o = run_study(&study, sweep, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = armsweep(&["status", out.to_str().unwrap()]);
    assert!(stdout(&o).contains("ok 3"), "{}", stdout(&o));
    // The manifest names the catalogue the run read, by its absolute path.
    let manifest: Json =
        serde_json::from_str(&std::fs::read_to_string(out.join("_manifest.json")).unwrap())
            .unwrap();
    let want = std::fs::canonicalize(&csv).unwrap();
    assert_eq!(
        manifest["motor_catalogs"],
        serde_json::json!([want.to_str().unwrap()])
    );

    // Refused with exit 2 and nothing written: a bad row at the CSV's own
    // file and line, inside the study's error at the motor.catalog line;
    // an unknown name on an axis at the axis, with the nearest name.
    let unknown = "[study]\nname = \"cat\"\n[base]\nmotor.catalog = \"motors.csv\"\n[grid]\nmotor.model = [\"A\", \"C\"]\n";
    let duplicate = format!("{header}{a}{}", a.replace("1.0", "1.6"));
    for (rows, text, needles) in [
        (
            duplicate.as_str(),
            sweep,
            &["study.toml:4:", "motors.csv:3:", "also at line 2"][..],
        ),
        (
            &format!("{header}{a}{b}"),
            unknown,
            &["study.toml:6:", "no motor named `C`"],
        ),
    ] {
        std::fs::write(&csv, rows).unwrap();
        let never = dir.join("never");
        let o = run_study(&study, text, &never);
        assert_eq!(o.status.code(), Some(2), "{text}");
        let e = stderr(&o);
        assert!(needles.iter().all(|n| e.contains(n)), "{needles:?}: {e}");
        assert!(!never.exists(), "nothing written");
    }
}

/// A catalogue's extra columns (price, part number) travel into the results
/// as `motor_<column>_jN`, per joint, typed, with the header's unit.
#[test]
fn catalogue_columns_travel_into_the_results_per_joint() {
    use arrow::array::{Array, AsArray};
    use arrow::datatypes::{DataType, Float64Type};
    let dir = fresh_dir("catalog", "columns");
    let (csv, study) = (dir.join("motors.csv"), dir.join("study.toml"));
    std::fs::write(
        &csv,
        "name,ra,la,ki,kb,jm,bm,price [EUR],part number\n\
         A,1.0,2e-3,0.25,0.25,2e-4,1e-4,390,P-17\n\
         B,1.6,2e-3,0.18,0.18,8e-5,4e-5,,Q 4\n",
    )
    .unwrap();
    let sweep = "[study]\nname = \"cat\"\n[base]\nmotor.catalog = \"motors.csv\"\nduration = 0.2\n[grid]\nmotor.model = [\"A\", [\"B\", \"A\"]]\n";
    let out = dir.join("out");
    let o = run_study(&study, sweep, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let part = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "parquet"))
        .unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(
        std::fs::File::open(&part).unwrap(),
    )
    .unwrap()
    .build()
    .unwrap();
    let batch = reader.into_iter().next().unwrap().unwrap();
    let schema = batch.schema();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    // Last, in catalogue order, per joint.
    assert_eq!(
        names[names.len() - 4..],
        [
            "motor_price_j1",
            "motor_price_j2",
            "motor_part_number_j1",
            "motor_part_number_j2"
        ]
    );
    let price = schema.field_with_name("motor_price_j1").unwrap();
    assert_eq!(price.data_type(), &DataType::Float64);
    assert_eq!(price.metadata()["unit"], "EUR");
    assert_eq!(
        schema
            .field_with_name("motor_part_number_j1")
            .unwrap()
            .data_type(),
        &DataType::Utf8
    );
    let num = |c: &str| {
        let a = batch
            .column_by_name(c)
            .unwrap()
            .as_primitive::<Float64Type>();
        (0..a.len())
            .map(|i| a.is_valid(i).then(|| a.value(i)))
            .collect::<Vec<_>>()
    };
    let text = |c: &str| {
        let a = batch.column_by_name(c).unwrap().as_string::<i32>();
        (0..a.len())
            .map(|i| a.value(i).to_string())
            .collect::<Vec<_>>()
    };
    // Case 0: A on both joints; case 1: B on joint 1 (no price: null), A on 2.
    assert_eq!(num("motor_price_j1"), [Some(390.0), None]);
    assert_eq!(num("motor_price_j2"), [Some(390.0), Some(390.0)]);
    assert_eq!(text("motor_part_number_j1"), ["P-17", "Q 4"]);
    assert_eq!(text("motor_part_number_j2"), ["P-17", "P-17"]);
    // A requirement or a `best` over them reads them by name.
    let o = armsweep(&[
        "match",
        out.to_str().unwrap(),
        "--demand",
        "trajectory.omega",
        "--supply",
        "motor.gear_ratio",
        "--metric",
        "msqerr1",
        "--threshold",
        "1",
        "--require",
        "motor_price_j1 < 400",
        "--figure",
        dir.join("fr").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// An extra column may not take a name armsweep writes itself: every
/// `motor.*` parameter's column is refused, at the header's line.
#[test]
fn a_catalogue_column_may_not_shadow_a_motor_parameter() {
    let dir = fresh_dir("catalog", "reserved");
    let csv = dir.join("motors.csv");
    let motor_params: Vec<&str> = armsweep_study::params::PARAMS
        .iter()
        .map(|p| p.name)
        .filter(|n| n.starts_with("motor."))
        .collect();
    assert!(motor_params.len() >= 10);
    for p in motor_params {
        let column = p.trim_start_matches("motor.");
        // The known columns (ra, ki, ...) are read as such; any other is extra.
        if ["ra", "la", "ki", "kb", "jm", "bm", "i_cont", "i_peak"].contains(&column) {
            continue;
        }
        std::fs::write(
            &csv,
            format!("# header below\nname,ra,ki,kb,jm,{column}\nA,1,0.2,0.2,1e-4,3\n"),
        )
        .unwrap();
        let o = armsweep(&[
            "simulate",
            "--set",
            &format!("motor.catalog={}", csv.display()),
            "--set",
            "motor.model=A",
            "--set",
            "duration=0.1",
        ]);
        assert_eq!(o.status.code(), Some(2), "{column}");
        let e = stderr(&o);
        assert!(
            e.contains("motors.csv:2:") && e.contains("writes itself"),
            "{column}: {e}"
        );
    }
}
