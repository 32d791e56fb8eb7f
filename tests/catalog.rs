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
