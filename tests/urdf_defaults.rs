//! The defaults of a URDF arm (docs/model.md section 11, "The defaults"):
//! motors sized from the file's `<limit>` or, where it gives no effort or
//! velocity, from the arm; a default sinusoid inside the limits; and every
//! assumption said, per joint, in `simulate`'s notes, its JSON and the
//! manifest. Every arm of the URDF corpus that loads runs its default case
//! with status ok and no saturated period.

use std::path::{Path, PathBuf};

use armsweep_core::Status;
use armsweep_study::params::{resolve, Value};

mod common;
use common::{armsweep, fresh_dir, settings, stdout};

/// The corpus arms armsweep refuses (tests/data/urdf_corpus.md says why).
const REFUSED: [&str; 5] = [
    "human",
    "icub",
    "icub_reduced",
    "romeo_small",
    "romeo_laas_small",
];

/// The corpus arms that load, with their tip links (tests/urdf_corpus.rs
/// keeps what each one is).
fn corpus_arms() -> Vec<(PathBuf, Option<String>)> {
    let table = std::fs::read_to_string("tests/data/urdf_corpus.md").expect("corpus table");
    let refused: Vec<&str> = table
        .lines()
        .filter(|l| l.ends_with("|") && l.contains("| refused"))
        .filter_map(|l| l.split('`').nth(1))
        .collect();
    assert_eq!(refused, REFUSED, "the corpus table's refused arms");
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string("tests/data/urdf_corpus.json").expect("corpus values"),
    )
    .expect("JSON");
    json["arms"]
        .as_array()
        .expect("arms")
        .iter()
        .filter(|a| !REFUSED.contains(&a["name"].as_str().unwrap()))
        .map(|a| {
            (
                Path::new("tests/data/urdf_corpus")
                    .join(format!("{}.urdf", a["name"].as_str().unwrap())),
                a["tip_link"].as_str().map(str::to_string),
            )
        })
        .collect()
}

fn robot_settings(file: &Path, tip: Option<&str>) -> Vec<String> {
    let mut s = vec![format!("robot={}", file.display())];
    if let Some(t) = tip {
        s.push(format!("robot.tip_link={t}"));
    }
    s
}

#[test]
fn every_corpus_arm_runs_its_default_case_ok_and_unsaturated() {
    let arms = corpus_arms();
    assert!(arms.len() >= 40, "{} arms", arms.len());
    let mut bad = Vec::new();
    for (file, tip) in &arms {
        let r = resolve(&settings(&robot_settings(file, tip.as_deref()))).unwrap_or_else(|e| {
            panic!("{}: {e}", file.display());
        });
        let o = armsweep_core::run_case(&r.case, None);
        if o.status != Status::Ok || o.saturated_periods != 0 {
            bad.push(format!(
                "{}: {} with {} of {} periods saturated {}",
                file.display(),
                o.status.as_str(),
                o.saturated_periods,
                r.case.periods,
                o.message
            ));
        }
        // Every joint's motor is said, and the tool point.
        let motors = r
            .notes
            .iter()
            .filter(|n| n.starts_with("motor of "))
            .count();
        let every = r
            .notes
            .iter()
            .any(|n| n.starts_with("motor of every joint: "));
        assert!(
            motors == r.joint_names.len() || every && motors == 1,
            "{}: {:?}",
            file.display(),
            r.notes
        );
        assert!(
            r.notes.iter().any(|n| n.starts_with("tool point")),
            "{}: {:?}",
            file.display(),
            r.notes
        );
    }
    assert!(
        bad.is_empty(),
        "default cases that fail or saturate:\n{}",
        bad.join("\n")
    );
}

/// A copy of `source` with every `effort="…"` (and, if asked, every
/// `velocity="…"`) of its `<limit>`s replaced by 0, as ROS-Industrial files
/// give them.
fn zeroed(source: &str, name: &str, velocity_too: bool) -> PathBuf {
    let text = std::fs::read_to_string(source).expect("URDF");
    let attr = |t: String, a: &str| {
        let re = format!("{a}=\"");
        let mut out = String::new();
        let mut rest = t.as_str();
        while let Some(i) = rest.find(&re) {
            out.push_str(&rest[..i + re.len()]);
            rest = &rest[i + re.len()..];
            let end = rest.find('"').expect("closing quote");
            out.push('0');
            rest = &rest[end..];
        }
        out.push_str(rest);
        out
    };
    let mut text = attr(text, "effort");
    if velocity_too {
        text = attr(text, "velocity");
    }
    let dir = fresh_dir("urdf_defaults", name);
    let path = dir.join(format!("{name}.urdf"));
    std::fs::write(&path, text).expect("write");
    path
}

#[test]
fn an_arm_without_effort_limits_gets_motors_sized_from_its_weight() {
    // The UR10 (28 kg) with effort="0" everywhere: the old 50 N m default
    // could not hold its shoulder.
    let file = zeroed(
        "tests/data/urdf_corpus/ur10_robot.urdf",
        "ur10_no_effort",
        false,
    );
    let r = resolve(&settings(&robot_settings(&file, None))).expect("loads");
    let o = armsweep_core::run_case(&r.case, None);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    assert_eq!(o.saturated_periods, 0, "{:?}", o.peak_command);
    for v in &o.peak_command {
        assert!(*v < 48.0, "peak voltage {v} V");
    }
    let shoulder = &r.notes[1];
    assert!(
        shoulder.starts_with("motor of shoulder_lift_joint: the generic 48 V DC motor")
            && shoulder.contains("sized from the arm since its <limit effort> is 0 or missing")
            && shoulder.contains("gravity"),
        "{shoulder}"
    );
    // The shoulder's motor holds the stretched-out arm with margin: its
    // stall torque Ki Kg V / Ra is twice 1.5 times the bound, which is
    // at least the static torque at any pose (here: arm horizontal).
    let m = &r.case.motors[1];
    let stall = m.ki * m.kg * m.vmax / m.ra;
    let chain = &r.case.plant.chain();
    let mut tau = vec![0.0; 6];
    armsweep_core::dynamics::rnea(
        chain,
        &[0.0; 6],
        &[0.0; 6],
        &[0.0; 6],
        armsweep_core::dynamics::Gravity::On,
        &mut tau,
    );
    assert!(
        stall >= 3.0 * tau[1].abs(),
        "stall {stall} N m, gravity {} N m",
        tau[1]
    );
    // A file's own effort is used as given: the unedited UR10's shoulder.
    let given = resolve(&settings(&["robot=tests/data/urdf_corpus/ur10_robot.urdf"])).unwrap();
    assert!(
        given.notes[1].contains("its <limit effort> 330 N m"),
        "{}",
        given.notes[1]
    );
}

#[test]
fn an_effort_below_what_the_default_path_takes_is_raised_and_said() {
    // The PR2's counterbalanced shoulder: 30 N m in the file, more needed
    // without its spring.
    let r = resolve(&settings(&[
        "robot=tests/data/urdf_corpus/pr2.urdf",
        "robot.tip_link=l_gripper_tool_frame",
    ]))
    .unwrap();
    let lift = &r.notes[1];
    assert!(
        lift.starts_with("motor of l_shoulder_lift_joint:")
            && lift.contains("since its <limit effort> 30 N m is below the"),
        "{lift}"
    );
    // Its stall torque is three times what the path takes (1.5, then twice).
    let m = &r.case.motors[1];
    let stall = m.ki * m.kg * m.vmax / m.ra;
    assert!(stall > 2.0 * 30.0, "stall {stall} N m");
    // The shoulder pan's 30 N m suffices: taken as given.
    assert!(
        r.notes[0].ends_with("stall torque twice its <limit effort> 30 N m"),
        "{}",
        r.notes[0]
    );
}

#[test]
fn a_missing_velocity_limit_is_said_and_taken_as_2_rad_s() {
    let file = zeroed(
        "tests/data/urdf_corpus/ur5_robot.urdf",
        "ur5_no_limits",
        true,
    );
    let r = resolve(&settings(&robot_settings(&file, None))).expect("loads");
    assert!(
        r.notes[0].contains("2 rad/s, since its <limit velocity> is 0 or missing"),
        "{}",
        r.notes[0]
    );
    let o = armsweep_core::run_case(&r.case, None);
    assert_eq!(
        (o.status, o.saturated_periods),
        (Status::Ok, 0),
        "{}",
        o.message
    );
}

#[test]
fn the_default_sinusoid_keeps_within_velocity_and_position_limits() {
    // The Kinova's 0.628 rad/s limits: the amplitude is half of each.
    let r = resolve(&settings(&["robot=tests/data/urdf_corpus/kinova.urdf"])).unwrap();
    let amplitude = match r
        .values
        .iter()
        .find(|(k, _)| *k == "trajectory.velocity_amplitude")
    {
        Some((_, Value::List(a))) => a.clone(),
        other => panic!("{other:?}"),
    };
    assert_eq!(amplitude[0], 0.5 * 0.628318530718);
    assert_eq!(amplitude[3], 0.5 * 0.837758040957);
    let o = armsweep_core::run_case(&r.case, None);
    assert_eq!(
        (o.status, o.saturated_periods),
        (Status::Ok, 0),
        "{}",
        o.message
    );
    // The shipped Panda keeps one amplitude of 1 rad/s (its limits allow
    // it), so its shipped results are unchanged.
    let panda = resolve(&settings(&["robot=robots/panda/panda.urdf"])).unwrap();
    let a = panda
        .values
        .iter()
        .find(|(k, _)| *k == "trajectory.velocity_amplitude");
    assert!(
        matches!(a, Some((_, Value::List(v))) if v.iter().all(|x| *x == 1.0)),
        "{a:?}"
    );
}

#[test]
fn simulate_says_where_each_motor_came_from() {
    // Text and JSON carry the same notes.
    let args = ["simulate", "--set", "robot=robots/panda/panda.urdf"];
    let text = stdout(&armsweep(&args));
    let notes: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("note: "))
        .collect();
    assert_eq!(notes.len(), 9, "{text}");
    assert!(notes[0].starts_with("motor of panda_joint1: the generic 48 V DC motor (docs/model.md section 11), gear ratio 176.6 for its <limit velocity> 2.175 rad/s, stall torque twice its <limit effort> 87 N m"), "{}", notes[0]);
    assert!(notes[8].starts_with("locked at 0"), "{}", notes[8]);
    assert!(
        notes[7].starts_with(
            "tool point (where robot.payload sits): the origin of link `panda_hand_tcp`"
        ),
        "{}",
        notes[7]
    );
    let json: serde_json::Value =
        serde_json::from_str(&stdout(&armsweep(&[&args[..], &["--json"]].concat()))).unwrap();
    let json_notes: Vec<&str> = json["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(json_notes, notes);
    // Given constants and catalogue rows are said as such.
    let r = resolve(&settings(&[
        "robot=robots/panda/panda.urdf",
        "motor.gear_ratio=100",
    ]))
    .unwrap();
    assert!(
        r.notes[0].starts_with("motor of panda_joint1: given: motor.gear_ratio; the rest from the generic 48 V DC motor"),
        "{}",
        r.notes[0]
    );
    let r = resolve(&settings(&[
        "robot=planar2r",
        "motor.catalog=motors/illustrative.csv",
        "motor.model=M-60,M-120",
    ]))
    .unwrap();
    assert_eq!(
        r.notes[..2],
        [
            "motor of j1: `M-60` of the catalogue motors/illustrative.csv (its ra, la, ki, kb, jm, bm); gear ratio and supply from planar2r's own motor (docs/model.md section 10) (what the motor gives at the joint is on its `motor:` line)",
            "motor of j2: `M-120` of the catalogue motors/illustrative.csv (its ra, la, ki, kb, jm, bm); gear ratio and supply from planar2r's own motor (docs/model.md section 10) (what the motor gives at the joint is on its `motor:` line)",
        ]
    );
    let ideal = resolve(&settings(&["robot=puma560", "actuator=ideal"])).unwrap();
    assert!(
        ideal.notes[0].starts_with("actuator = \"ideal\""),
        "{:?}",
        ideal.notes
    );
}

#[test]
fn the_manifest_records_each_urdf_arms_assumptions() {
    let dir = fresh_dir("urdf_defaults", "manifest");
    let study = dir.join("study.toml");
    let panda = std::fs::canonicalize("robots/panda/panda.urdf").unwrap();
    let out = dir.join("out");
    let o = common::run_study(
        &study,
        &format!(
            "[study]\nname = \"assumed\"\n[base]\nrobot = \"{}\"\nduration = 0.2\n",
            panda.display()
        ),
        &out,
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("_manifest.json")).unwrap())
            .unwrap();
    let assumed = &manifest["robot_assumptions"][panda.to_str().unwrap()];
    let lines: Vec<&str> = assumed
        .as_array()
        .expect("assumptions")
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();
    assert_eq!(lines.len(), 9, "{lines:?}");
    assert!(
        lines[6].starts_with("motor of panda_joint7: the generic 48 V DC motor"),
        "{}",
        lines[6]
    );
    assert!(lines[7].contains("panda_hand_tcp"), "{}", lines[7]);
    assert_eq!(
        lines[8],
        "locked at 0 and merged into their parents: panda_finger_joint1, panda_finger_joint2"
    );
}

#[test]
fn a_joint_without_range_is_said_to_be_held_still() {
    let dir = fresh_dir("urdf_defaults", "no_range");
    let file = dir.join("two.urdf");
    let link = |name: &str| {
        format!("<link name=\"{name}\"><inertial><mass value=\"1\"/><origin xyz=\"0.2 0 0\"/><inertia ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>")
    };
    std::fs::write(
        &file,
        format!(
            "<robot name=\"two\"><link name=\"base\"/>{}{}\
             <joint name=\"a\" type=\"revolute\"><parent link=\"base\"/><child link=\"l1\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"20\" velocity=\"2\"/></joint>\
             <joint name=\"b\" type=\"revolute\"><parent link=\"l1\"/><child link=\"l2\"/><origin xyz=\"0.4 0 0\"/><axis xyz=\"0 1 0\"/><limit effort=\"5\" velocity=\"1\"/></joint></robot>",
            link("l1"),
            link("l2")
        ),
    )
    .unwrap();
    let r = resolve(&settings(&robot_settings(&file, None))).expect("loads");
    assert!(
        r.notes.iter().any(|n| n.starts_with("b: its <limit> gives no position range (lower = upper = 0 rad")),
        "{:?}",
        r.notes
    );
    // What a motor changed by hand gives at the joint is on its motor line.
    let text = stdout(&armsweep(&[
        "simulate",
        "--set",
        &format!("robot={}", file.display()),
        "--set",
        "motor.gear_ratio=50",
    ]));
    let a = text
        .lines()
        .find(|l| l.starts_with("motor: a "))
        .expect(&text);
    let ra: f64 = a
        .split("Ra ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let stall: f64 = a
        .split("stall torque ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (stall - 0.1 * 50.0 * 48.0 / ra).abs() <= 1e-4 * stall,
        "{a}"
    );
    assert!(
        text.contains("note: motor of a: given: motor.gear_ratio; the rest from"),
        "{text}"
    );
}
