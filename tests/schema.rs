//! Checked-in schemas match the code, and study files can define their own robot.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;

use std::path::Path;

use armsweep_study as study;
use common::armsweep;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn checked_in_schemas_are_current() {
    let json =
        serde_json::to_string_pretty(&armsweep_study::schema::study_schema()).unwrap() + "\n";
    let on_disk = std::fs::read_to_string(root().join("schemas/study.schema.json")).unwrap();
    assert!(on_disk == json, "schemas/study.schema.json is stale: run `cargo run --release -- schema > schemas/study.schema.json`");
    let md = armsweep_study::schema::results_markdown();
    let on_disk = std::fs::read_to_string(root().join("schemas/results.md")).unwrap();
    assert!(on_disk == md, "schemas/results.md is stale: run `cargo run --release -- schema --results > schemas/results.md`");
    let bands = armsweep_report::frontier::bands_markdown();
    let on_disk = std::fs::read_to_string(root().join("schemas/bands.md")).unwrap();
    assert!(
        on_disk == bands,
        "schemas/bands.md is stale: run `cargo run --release -- schema --bands > schemas/bands.md`"
    );
    let params = armsweep_study::schema::parameters_markdown();
    let on_disk = std::fs::read_to_string(root().join("schemas/parameters.md")).unwrap();
    assert!(
        on_disk == params,
        "schemas/parameters.md is stale: run `cargo run --release -- schema --params > schemas/parameters.md`"
    );
    // `armsweep schema` prints the same.
    let o = armsweep(&["schema"]);
    assert_eq!(String::from_utf8_lossy(&o.stdout), json);
    let o = armsweep(&["schema", "--params"]);
    assert_eq!(String::from_utf8_lossy(&o.stdout), params);
}

#[test]
fn the_parameter_table_lists_every_parameter_with_what_it_allows() {
    let md = armsweep_study::schema::parameters_markdown();
    for p in armsweep_study::params::PARAMS {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", p.name)))
            .unwrap_or_else(|| panic!("{} missing", p.name));
        // A choice lists its names, not a numeric range.
        if let armsweep_study::params::Kind::Choice(names) = p.kind {
            assert!(!row.contains("finite number"), "{row}");
            for n in names {
                assert!(row.contains(n), "{row}");
            }
        }
    }
    for name in [
        "trajectory.kind",
        "trajectory.tip_radius",
        "integration.max_steps",
        "trajectory.elbow",
    ] {
        assert!(md.contains(&format!("| `{name}` |")), "{name}");
    }
}

#[test]
fn results_description_lists_every_column() {
    let md = armsweep_study::schema::results_markdown();
    for f in armsweep_study::Results::new(2).schema().fields() {
        assert!(
            md.contains(&format!("| `{}` |", f.name())),
            "{} missing",
            f.name()
        );
    }
    assert!(!md.contains("|  |\n"), "every column has a meaning");
}

const OWN_2R: &str = r#"
[study]
name = "own"

[robot]
name = "my2r"
kind = "planar"
payload = 1.5
links = [
  { length = 0.5, mass = 6.0, com = 0.25, inertia = 0.125 },
  { length = 0.4, mass = 3.0, com = 0.20, inertia = 0.04 },
]

[motors]
ra = [1.0, 1.5]
la = 2e-3
ki = [0.25, 0.15]
kb = [0.25, 0.15]
jm = [2e-4, 1e-4]
bm = [1e-4, 5e-5]
gear_ratio = 30
vmax = 48

[base]
payload_error = 0.1
"#;

#[test]
fn a_study_robot_identical_to_planar2r_gives_identical_numbers() {
    let s = study::parse(Path::new("own.toml"), OWN_2R).unwrap();
    let own = s.resolve(&s.case(0).unwrap().unwrap()).unwrap();
    assert_eq!(
        own.values[0],
        ("robot", armsweep_study::params::Value::Text("my2r".into()))
    );
    let mut settings = armsweep_study::params::Settings::new();
    settings.insert("payload_error", armsweep_study::params::Value::Float(0.1));
    let builtin = armsweep_study::params::resolve(&settings).unwrap();
    let (a, b) = (
        armsweep_core::run_case(&own.case, None),
        armsweep_core::run_case(&builtin.case, None),
    );
    assert_eq!(a.msqerr1.to_bits(), b.msqerr1.to_bits());
    assert_eq!(a.msqerr2.to_bits(), b.msqerr2.to_bits());
}

#[test]
fn a_dh_study_robot_runs() {
    let text = r#"
[study]
name = "dh"
[robot]
name = "arm3"
kind = "dh_standard"
links = [
  { a = 0.0, alpha = 1.5707963, d = 0.3, mass = 2.0, com = [0, -0.1, 0], inertia = [0.02, 0.01, 0.02] },
  { a = 0.3, alpha = 0.0, d = 0.0, mass = 1.5, com = [-0.15, 0, 0], inertia = [[0.001, 0, 0], [0, 0.012, 0], [0, 0, 0.012]] },
  { a = 0.25, alpha = 0.0, d = 0.0, mass = 1.0, com = [-0.12, 0, 0], inertia = [0.001, 0.006, 0.006] },
]
[motors]
ra = 1.0
la = 2e-3
ki = 0.2
kb = 0.2
jm = 1e-4
bm = 1e-4
gear_ratio = 50
vmax = 48
[base]
trajectory.velocity_amplitude = 1.0
duration = 1.0
"#;
    let s = study::parse(Path::new("dh.toml"), text).unwrap();
    let r = s.resolve(&s.case(0).unwrap().unwrap()).unwrap();
    assert_eq!(r.case.dof(), 3);
    let o = armsweep_core::run_case(&r.case, None);
    assert_eq!(o.status, armsweep_core::Status::Ok, "{}", o.message);
}

#[test]
fn bad_study_robots_are_refused_with_their_location() {
    let err = |text: &str| {
        study::parse(Path::new("r.toml"), text)
            .unwrap_err()
            .to_string()
    };
    let motors_missing = OWN_2R.split("[motors]").next().unwrap().to_string();
    assert!(err(&motors_missing).contains("needs a [motors] table"));
    assert!(
        err(&OWN_2R.replace("kind = \"planar\"", "kind = \"scara\""))
            .contains("r.toml:7:8: `[robot] kind` must be one of planar")
    );
    assert!(
        err(&OWN_2R.replace("gear_ratio = 30", "gear_ratio = [30, 30, 30]"))
            .contains("has 3 values; the robot has 2 joints")
    );
    assert!(
        err(&OWN_2R.replace("name = \"my2r\"", "name = \"puma560\""))
            .contains("built-in robot's name")
    );
    let massless = OWN_2R
        .replace(
            "mass = 3.0, com = 0.20, inertia = 0.04",
            "mass = 0.0, com = 0.20, inertia = 0.0",
        )
        .replace("payload = 1.5", "payload = 0");
    assert!(err(&massless).contains("not positive definite"));
    assert!(
        err(&OWN_2R.replace("[base]\n", "[base]\nrobot = \"planar3r\"\n")).contains("remove one")
    );
    assert!(err("[study]\nname = \"x\"\n[motors]\nra = 1\n").contains("belongs to a `[robot]`"));
}
