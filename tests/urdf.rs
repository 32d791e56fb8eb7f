//! URDF arms (docs/model.md, "URDF arms"): the shipped Panda and UR5 against
//! Pinocchio, armsweep's puma560 written as URDF against its DH table, and
//! the refusals.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use std::path::Path;

use armsweep_core::dynamics::{Chain, Gravity};
use armsweep_study::robots::builtin;
use armsweep_study::robots::urdf::{self, UrdfArm};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn load(path: &str, tip: Option<&str>) -> UrdfArm {
    urdf::load(&root().join(path), tip).unwrap_or_else(|e| panic!("{e}"))
}

/// `|a - b| <= tol * max |b|` entry by entry.
fn close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len(), "{what}");
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * scale,
            "{what}[{i}]: armsweep {x:e} vs {y:e} (scale {scale:e})"
        );
    }
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// M(q), C(q, qd) qd + g(q) and g(q) of the shipped arms equal Pinocchio
/// 4.1's at four pseudo-random states each, to 1e-10 of the largest entry.
/// The values were computed by `bash benches/pinocchio/urdf_reference.sh`
/// (pin.buildModelFromUrdf; the Panda's fingers locked at 0 with
/// pin.buildReducedModel) and are kept in tests/data/pinocchio_urdf.json.
#[test]
fn shipped_arms_agree_with_pinocchio() {
    let reference: serde_json::Value =
        serde_json::from_str(include_str!("data/pinocchio_urdf.json")).unwrap();
    assert_eq!(reference["pinocchio"], "4.1.0");
    let arms = reference["arms"].as_array().unwrap();
    assert_eq!(arms.len(), 2);
    for arm in arms {
        let path = arm["urdf"].as_str().unwrap();
        let a = load(path, None);
        let joints: Vec<String> = arm["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j.as_str().unwrap().to_string())
            .collect();
        assert_eq!(
            a.joint_names, joints,
            "{path}: the chain's joints, in order"
        );
        assert_eq!(a.name, arm["name"].as_str().unwrap());
        for (k, s) in arm["states"].as_array().unwrap().iter().enumerate() {
            let (q, qd) = (floats(&s["q"]), floats(&s["qd"]));
            let what = |x: &str| format!("{path} state {k} {x}");
            close(&what("M"), &mass(&a.chain, &q), &floats(&s["mass"]), 1e-10);
            let b = bias(&a.chain, &q, &qd, Gravity::On);
            close(&what("C qd + g"), &b, &floats(&s["bias"]), 1e-10);
            let g = bias(&a.chain, &q, &vec![0.0; q.len()], Gravity::On);
            close(&what("g"), &g, &floats(&s["gravity"]), 1e-10);
        }
    }
}

#[test]
fn panda_locks_its_fingers_and_ends_at_the_tool_centre_point() {
    let a = load("robots/panda/panda.urdf", None);
    assert_eq!(a.chain.dof(), 7);
    assert_eq!(a.locked, ["panda_finger_joint1", "panda_finger_joint2"]);
    assert_eq!(
        a.tip_link, "panda_hand_tcp",
        "the fixed joints lead to the tool centre point"
    );
    let ur5 = load("robots/ur5/ur5.urdf", None);
    // wrist_3_link has two fixed children (ee_link, tool0): the tip stays there.
    assert_eq!(
        (ur5.chain.dof(), ur5.tip_link.as_str()),
        (6, "wrist_3_link")
    );
}

/// armsweep's own puma560, written as URDF (revolute joints then fixed
/// joints to the DH frames, tests/data/puma560.urdf), gives the DH table's
/// M, C qd + g and g: the two descriptions check each other. The published
/// table breaks the triangle inequality at link 3, which `load` refuses;
/// the test reads it with that check off, and checks the refusal too.
#[test]
fn puma560_as_urdf_equals_its_dh_table() {
    let path = root().join("tests/data/puma560.urdf");
    let text = std::fs::read_to_string(&path).unwrap();
    let e = urdf::parse(&text, "puma560.urdf", None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`dh3`'s inertia breaks the triangle inequality"),
        "{e}"
    );
    let a = urdf::parse_with(&text, "puma560.urdf", None, false).unwrap();
    let r = builtin("puma560").unwrap();
    let dh = r.chain(0.0, &[0.0; 6], &[0.0; 6]);
    assert_eq!(
        a.joint_names,
        ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]
    );
    let mut state = 0x5eed_u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
    };
    for _ in 0..8 {
        let q: Vec<f64> = (0..6).map(|_| next()).collect();
        let qd: Vec<f64> = (0..6).map(|_| next()).collect();
        close("M", &mass(&a.chain, &q), &mass(&dh, &q), 1e-12);
        let b = |c: &Chain, qd: &[f64]| bias(c, &q, qd, Gravity::On);
        close("C qd + g", &b(&a.chain, &qd), &b(&dh, &qd), 1e-12);
        close("g", &b(&a.chain, &[0.0; 6]), &b(&dh, &[0.0; 6]), 1e-12);
    }
    for k in 0..3 {
        assert!(
            (a.chain.tool()[k] - dh.tool()[k]).abs() < 1e-15,
            "tool point"
        );
    }
}

/// A small arm in URDF text, `extra` spliced in before `</robot>`.
fn arm(joint1: &str, link2: &str, extra: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  {joint1}
  <link name="l1">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
  </joint>
  {link2}
  {extra}
</robot>
"#
    )
}

const J1: &str = r#"<joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
  </joint>"#;
const L2: &str = r#"<link name="l2">
    <inertial><mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>
  </link>"#;

/// The small arm with two revolute fingers on its last link: a branch.
fn fingers() -> String {
    arm(
        J1,
        L2,
        r#"<joint name="f1" type="revolute"><parent link="l2"/><child link="finger1"/><axis xyz="1 0 0"/></joint>
  <link name="finger1"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="f2" type="revolute"><parent link="l2"/><child link="finger2"/><axis xyz="1 0 0"/></joint>
  <link name="finger2"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>"#,
    )
}

fn refusal(text: &str, tip: Option<&str>) -> String {
    match urdf::parse(text, "arm.urdf", tip) {
        Ok(a) => panic!("accepted: {:?}", a.joint_names),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_small_arm_loads_and_what_cannot_be_simulated_is_refused_at_its_line() {
    let ok = urdf::parse(&arm(J1, L2, ""), "arm.urdf", None).unwrap();
    assert_eq!(ok.joint_names, ["j1", "j2"]);

    let no_inertial = arm(J1, r#"<link name="l2"/>"#, "");
    let e = refusal(&no_inertial, None);
    assert!(
        e.starts_with("arm.urdf:14:") && e.contains("add <inertial>"),
        "{e}"
    );

    let negative_mass = arm(J1, &L2.replace("0.5", "-0.5"), "");
    assert!(refusal(&negative_mass, None).contains("must be positive"));
    // Mass 0 is a massless frame, but a moving body needs mass.
    let zero_mass = arm(J1, &L2.replace("0.5", "0"), "");
    assert!(refusal(&zero_mass, None).contains("has no mass"));

    let not_pd = arm(J1, &L2.replace(r#"izz="0.001""#, r#"izz="-0.001""#), "");
    assert!(refusal(&not_pd, None).contains("not positive definite"));

    let triangle = arm(J1, &L2.replace(r#"izz="0.001""#, r#"izz="0.005""#), "");
    assert!(refusal(&triangle, None).contains("triangle inequality"));

    let zero_axis = arm(&J1.replace("0 0 1", "0 0 0"), L2, "");
    let e = refusal(&zero_axis, None);
    assert!(
        e.starts_with("arm.urdf:4:") && e.contains("zero axis"),
        "{e}"
    );

    let limits = arm(
        &J1.replace(
            "<axis",
            r#"<limit lower="1" upper="-1" effort="5" velocity="1"/><axis"#,
        ),
        L2,
        "",
    );
    assert!(refusal(&limits, None).contains("lower <= upper"));

    let unknown = arm(&J1.replace("revolute", "hinge"), L2, "");
    assert!(refusal(&unknown, None).contains("type `hinge`"));

    let missing = arm(
        &J1.replace(r#"parent link="base""#, r#"parent link="bse""#),
        L2,
        "",
    );
    assert!(refusal(&missing, None).contains("`bse`, which the file does not define"));

    let xacro = arm(J1, L2, r#"<xacro:include filename="x.xacro"/>"#);
    assert!(refusal(&xacro, None).contains("xacro"));

    assert!(refusal("<html><body/></html>", None).contains("not a URDF"));

    // Two revolute fingers: the chain branches; the leaves are listed and
    // robot.tip_link picks one (the other finger is locked at 0).
    let fingers = fingers();
    let e = refusal(&fingers, None);
    assert!(
        e.contains("`finger1`, `finger2`") && e.contains("robot.tip_link"),
        "{e}"
    );
    let picked = urdf::parse(&fingers, "arm.urdf", Some("finger2")).unwrap();
    assert_eq!(picked.joint_names, ["j1", "j2", "f2"]);
    assert_eq!(picked.locked, ["f1"]);
    assert!(refusal(&fingers, Some("finger3")).contains("did you mean `finger1`"));

    let cycle = arm(
        J1,
        L2,
        r#"<joint name="back" type="fixed"><parent link="l2"/><child link="base"/></joint>"#,
    );
    assert!(refusal(&cycle, None).contains("cycle"));
}

/// Locking a finger merges its inertia rigidly: the same arm with the
/// finger's mass folded into its parent by hand has the same M and g.
#[test]
fn a_locked_joint_merges_its_child_into_the_parent() {
    let with_finger = arm(
        J1,
        L2,
        r#"<joint name="slide" type="prismatic"><parent link="l2"/><child link="f"/><origin xyz="0.1 0 0"/><axis xyz="1 0 0"/></joint>
  <link name="f"><inertial><mass value="0.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>"#,
    );
    // Two equal masses 0.1 m apart: centre at 0.05, and each one's inertia
    // plus m (0.05)^2 about the axes across x.
    let folded = arm(
        J1,
        r#"<link name="l2"><inertial><origin xyz="0.05 0 0"/><mass value="1"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.0065" iyz="0" izz="0.0045"/></inertial></link>"#,
        "",
    );
    let a = urdf::parse(&with_finger, "a.urdf", None).unwrap();
    let b = urdf::parse(&folded, "b.urdf", None).unwrap();
    assert_eq!(a.locked, ["slide"]);
    for q in [[0.3, -0.8], [1.2, 0.4]] {
        close("M", &mass(&a.chain, &q), &mass(&b.chain, &q), 1e-14);
        let g = |c: &Chain| bias(c, &q, &[0.0; 2], Gravity::On);
        close("g", &g(&a.chain), &g(&b.chain), 1e-14);
    }
}

mod common;
use common::{armsweep, bias, fresh_dir, mass, run_study, stderr, stdout};

/// `--set robot=FILE.urdf`: the default case of each shipped arm runs with
/// status ok, no saturated period and no warning (its default motors and
/// trajectory, docs/model.md "URDF arms"), and names its joints.
#[test]
fn the_shipped_arms_default_cases_run_clean() {
    for (path, first, n) in [
        ("robots/panda/panda.urdf", "panda_joint1", 7),
        ("robots/ur5/ur5.urdf", "shoulder_pan_joint", 6),
    ] {
        let robot = format!("robot={}", root().join(path).display());
        let o = armsweep(&["simulate", "--set", &robot, "--json"]);
        assert!(o.status.success(), "{path}: {}", stderr(&o));
        assert!(stderr(&o).is_empty(), "{path} warns: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(v["status"], "ok", "{path}");
        assert_eq!(v["saturated_periods"], 0, "{path}");
        assert_eq!(v["joints"][0], first);
        assert_eq!(v["joints"].as_array().unwrap().len(), n);
        let o = armsweep(&[
            "dynamics",
            "--set",
            &robot,
            "--q",
            &vec!["0.1"; n].join(","),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            stdout(&o).contains(&format!("chain: {first}, ")),
            "{}",
            stdout(&o)
        );
    }
    let o = armsweep(&["simulate", "--set", "robot=missing.urdf"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("missing.urdf: cannot read the URDF file"),
        "{}",
        stderr(&o)
    );
}

/// In a study file a URDF path is relative to the study file; a file that
/// cannot be simulated is the study's error at the value's line (exit 2).
#[test]
fn a_study_reads_its_urdf_relative_to_itself() {
    let dir = fresh_dir("urdf", "relative");
    std::fs::create_dir_all(dir.join("arms")).unwrap();
    std::fs::copy(
        root().join("robots/ur5/ur5.urdf"),
        dir.join("arms/ur5.urdf"),
    )
    .unwrap();
    let study = dir.join("study.toml");
    let text = "[study]\nname = \"ur5\"\n[base]\nrobot = \"arms/ur5.urdf\"\nduration = 0.5\n[grid]\npayload_error = [0.0, 0.1]\n";
    std::fs::write(&study, text).unwrap();
    let out = dir.join("out");
    let o = armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = armsweep(&["status", out.to_str().unwrap()]);
    assert!(stdout(&o).contains("ok 2"), "{}", stdout(&o));
    std::fs::write(&study, text.replace("arms/ur5.urdf", "arms/ur6.urdf")).unwrap();
    let o = armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        dir.join("o2").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("study.toml:4:") && e.contains("ur6.urdf: cannot read"),
        "{e}"
    );
}

/// `bench --robot FILE.urdf` measures a URDF arm.
#[test]
fn bench_measures_a_urdf_arm() {
    let ur5 = root().join("robots/ur5/ur5.urdf");
    let o = armsweep(&[
        "bench",
        "--robot",
        ur5.to_str().unwrap(),
        "--cases",
        "16",
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.trim_end().ends_with("cases/s"), "{out}");
}

/// The manifest names the URDF file a run read, and `report` reads the
/// results folder's study copy although its relative path points nowhere
/// from there.
#[test]
fn the_manifest_names_the_urdf_and_report_reads_the_copy() {
    let dir = fresh_dir("urdf", "manifest");
    std::fs::create_dir_all(dir.join("deep/arms")).unwrap();
    std::fs::copy(
        root().join("robots/ur5/ur5.urdf"),
        dir.join("deep/arms/ur5.urdf"),
    )
    .unwrap();
    let study = dir.join("deep/study.toml");
    std::fs::write(&study, "[study]\nname = \"m\"\n[base]\nrobot = \"arms/ur5.urdf\"\nduration = 0.3\n[grid]\npayload_error = [0.0, 0.1]\n").unwrap();
    let out = dir.join("out");
    let o = armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("_manifest.json")).unwrap())
            .unwrap();
    let files = m["robot_files"].as_array().unwrap();
    assert_eq!(files.len(), 1);
    let named = std::path::PathBuf::from(files[0].as_str().unwrap());
    assert!(
        named.is_absolute() && named.ends_with("deep/arms/ur5.urdf"),
        "{files:?}"
    );
    let o = armsweep(&[
        "report",
        out.to_str().unwrap(),
        "--out",
        dir.join("rep").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A robot path with a control character is refused before any file is
/// touched (it would reach error messages and the manifest).
#[test]
fn a_robot_path_with_control_characters_is_refused() {
    let o = armsweep(&["simulate", "--set", "robot=arm\u{1b}[2J.urdf"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no control characters"),
        "{}",
        stderr(&o)
    );
}

/// The `robot.tip_link` column of a results folder's rows, by case id.
fn tip_links(out: &Path) -> Vec<(u64, Option<String>)> {
    use arrow::array::{Array, StringArray, UInt64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let mut rows = Vec::new();
    for e in std::fs::read_dir(out).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !(name.starts_with("part-") && name.ends_with(".parquet")) {
            continue;
        }
        let reader =
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(e.path()).unwrap())
                .unwrap()
                .build()
                .unwrap();
        for batch in reader {
            let batch = batch.unwrap();
            let ids = batch.column_by_name("case_id").unwrap();
            let ids = ids.as_any().downcast_ref::<UInt64Array>().unwrap();
            let tip = arrow::compute::cast(
                batch.column_by_name("robot_tip_link").unwrap(),
                &arrow::datatypes::DataType::Utf8,
            )
            .unwrap();
            let tip = tip.as_any().downcast_ref::<StringArray>().unwrap();
            for i in 0..batch.num_rows() {
                rows.push((
                    ids.value(i),
                    tip.is_valid(i).then(|| tip.value(i).to_string()),
                ));
            }
        }
    }
    rows.sort();
    rows
}

#[test]
fn robot_tip_link_picks_the_chain_of_a_branching_arm() {
    let dir = fresh_dir("urdf", "tip-link");
    let file = dir.join("fingers.urdf");
    std::fs::write(&file, fingers()).unwrap();
    let robot = format!("robot={}", file.display());
    // Without a tip link: refused with the leaves and what to set (exit 2).
    let o = armsweep(&["simulate", "--set", &robot]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("robot.tip_link"), "{}", stderr(&o));
    // With one: the chain ends at that finger; the other is locked.
    let o = armsweep(&[
        "simulate",
        "--set",
        &robot,
        "--set",
        "robot.tip_link=finger2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(j["joints"], serde_json::json!(["j1", "j2", "f2"]));
    let o = armsweep(&[
        "dynamics",
        "--set",
        &robot,
        "--set",
        "robot.tip_link=finger1",
        "--q",
        "0,0,0",
    ]);
    assert!(
        o.status.success() && stdout(&o).contains("f1"),
        "{}",
        stderr(&o)
    );
    // A link the file lacks: did-you-mean; a tip link on a built-in arm: refused.
    let o = armsweep(&[
        "simulate",
        "--set",
        &robot,
        "--set",
        "robot.tip_link=finger3",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("did you mean `finger1`"),
        "{}",
        stderr(&o)
    );
    let o = armsweep(&["simulate", "--set", "robot.tip_link=finger1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a URDF file"), "{}", stderr(&o));

    // The table form, and the tip link as a column of the results.
    let study = dir.join("table.toml");
    let out = dir.join("out-table");
    let o = run_study(
        &study,
        "[study]\nname = \"fingers\"\n[robot]\nurdf = \"fingers.urdf\"\ntip_link = \"finger1\"\n[base]\nduration = 0.3\n[grid]\npayload_error = [0.0, 0.1]\n",
        &out,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let finger1 = Some("finger1".to_string());
    assert_eq!(
        tip_links(&out),
        [(0, finger1.clone()), (1, finger1.clone())]
    );

    // On an axis: one chain per value, each row naming its own.
    let study = dir.join("axis.toml");
    let out = dir.join("out-axis");
    let o = run_study(
        &study,
        "[study]\nname = \"fingers\"\n[base]\nrobot = \"fingers.urdf\"\nduration = 0.3\n[grid]\nrobot.tip_link = [\"finger1\", \"finger2\"]\n",
        &out,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        tip_links(&out),
        [(0, finger1), (1, Some("finger2".to_string()))]
    );

    // A study without the tip link stops at the robot line; a wrong one at its own.
    for (text, line, needle) in [
        ("[study]\nname = \"f\"\n[base]\nrobot = \"fingers.urdf\"\n", 4, "robot.tip_link"),
        ("[study]\nname = \"f\"\n[base]\nrobot = \"fingers.urdf\"\n\"robot.tip_link\" = \"fnger1\"\n", 5, "did you mean `finger1`"),
        ("[study]\nname = \"f\"\n[robot]\nurdf = \"fingers.urdf\"\ntip_link = \"fnger1\"\n", 0, "did you mean `finger1`"),
        ("[study]\nname = \"f\"\n[robot]\nurdf = \"fingers.urdf\"\nlinks = []\n", 5, "takes urdf, tip_link and payload"),
        ("[study]\nname = \"f\"\n[robot]\nurdf = \"fingers.urdf\"\n[base]\nrobot = \"puma560\"\n", 6, "give it once"),
    ] {
        std::fs::write(&study, text).unwrap();
        let o = armsweep(&["run", study.to_str().unwrap(), "--out", dir.join("never").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        let e = stderr(&o);
        assert!(e.contains(needle), "{text}: {e}");
        if line > 0 {
            assert!(e.contains(&format!("axis.toml:{line}:")), "{text}: {e}");
        }
        assert!(!dir.join("never").exists(), "nothing written");
    }
}

#[test]
fn the_trace_names_the_urdf_joints() {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let dir = fresh_dir("urdf", "trace");
    let file = dir.join("trace.parquet");
    let o = armsweep(&[
        "simulate",
        "--set",
        "robot=robots/panda/panda.urdf",
        "--set",
        "duration=0.2",
        "--trace",
        file.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("trace joints: j1 = panda_joint1,")
            && stdout(&o).contains("j7 = panda_joint7"),
        "{}",
        stdout(&o)
    );
    let reader =
        ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&file).unwrap()).unwrap();
    let schema = reader.schema();
    let names: Vec<String> = serde_json::from_str(&schema.metadata()["armsweep.joints"]).unwrap();
    assert_eq!(
        names,
        (1..=7)
            .map(|j| format!("panda_joint{j}"))
            .collect::<Vec<_>>()
    );
    for (column, joint) in [
        ("q_j1", "panda_joint1"),
        ("u_j7", "panda_joint7"),
        ("qd_d_j4", "panda_joint4"),
    ] {
        let field = schema.field_with_name(column).unwrap();
        assert_eq!(field.metadata()["joint"], joint, "{column}");
    }
    assert!(!schema
        .field_with_name("t")
        .unwrap()
        .metadata()
        .contains_key("joint"));
}
