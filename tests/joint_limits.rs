//! The motion against a URDF arm's joint limits (docs/model.md section 9):
//! `position_limit_ratio_jN` and `velocity_limit_ratio_jN` in `simulate`,
//! its JSON, the results and `best --require`, and the warning `simulate`
//! and the GUI give when the desired path leaves a limit.
#![allow(clippy::needless_range_loop)] // row loops over parallel columns

mod common;
use common::{armsweep, fresh_dir, stderr, stdout};

use arrow::array::{Array, AsArray};
use arrow::datatypes::{DataType, Float64Type};
use serde_json::Value as Json;
use std::collections::BTreeMap;
use std::path::Path;

/// The shipped Panda.
const PANDA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/panda/panda.urdf");

/// The Panda's `<limit lower upper velocity>` per joint, as its file gives them.
const PANDA_LIMITS: [(f64, f64, f64); 7] = [
    (-2.8973, 2.8973, 2.175),
    (-1.7628, 1.7628, 2.175),
    (-2.8973, 2.8973, 2.175),
    (-3.0718, -0.0698, 2.175),
    (-2.8973, 2.8973, 2.61),
    (-0.0175, 3.7525, 2.61),
    (-2.8973, 2.8973, 2.61),
];

/// A joint move of the Panda from `start` to `target` in `move_time` s
/// (every other joint still), as `--set` assignments.
fn panda_move(j1_start: f64, j1_target: f64, move_time: f64) -> Vec<String> {
    vec![
        format!("robot={PANDA}"),
        "trajectory.kind=joint".into(),
        format!("trajectory.start={j1_start},0,0,-1.5,0,1.8,0"),
        format!("trajectory.target={j1_target},0,0,-1.5,0,1.8,0"),
        format!("trajectory.move_time={move_time}"),
        "trajectory.settle_time=0.3".into(),
    ]
}

/// `armsweep simulate --set …` (plus `extra` arguments): (exit code,
/// standard output, standard error).
fn simulate(sets: &[String], extra: &[&str]) -> (Option<i32>, String, String) {
    let mut args = vec!["simulate".to_string()];
    for s in sets {
        args.push("--set".into());
        args.push(s.clone());
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = armsweep(&args);
    (o.status.code(), stdout(&o), stderr(&o))
}

/// `simulate --json`'s answer, and its standard error.
fn simulate_json(sets: &[String]) -> (Json, String) {
    let (code, out, err) = simulate(sets, &["--json"]);
    assert_eq!(code, Some(0), "{err}");
    (serde_json::from_str(&out).unwrap(), err)
}

fn numbers(v: &Json) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("a list: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::NAN))
        .collect()
}

#[test]
fn the_panda_limits_are_its_files() {
    let case = common::case(&[format!("robot={PANDA}")]);
    let got: Vec<(f64, f64, f64)> = case
        .joint_limits
        .iter()
        .map(|l| (l.lower, l.upper, l.velocity))
        .collect();
    assert_eq!(got, PANDA_LIMITS);
    // Built-in arms have none.
    for robot in ["planar2r", "planar3r", "puma560"] {
        let case = common::case(&[format!("robot={robot}")]);
        assert!(case.joint_limits.is_empty(), "{robot}");
    }
}

#[test]
fn a_move_that_ends_on_a_limit_has_a_ratio_of_exactly_one() {
    // Joint 1 from the middle to its upper limit, and to its lower one, slowly
    // enough to track without overshoot: the path touches the limit.
    for target in [2.8973, -2.8973] {
        let r = common::resolved(&panda_move(0.0, target, 3.0));
        let o = armsweep_core::run_case(&r.case, None);
        assert_eq!(o.status, armsweep_core::Status::Ok, "{}", o.message);
        let desired = armsweep_core::desired_extent(&r.case);
        let lim = r.case.joint_limit(0);
        assert_eq!(desired[0].position_ratio(&lim), 1.0, "{target}");
        assert_eq!(o.position_limit_ratio[0], 1.0, "{target}");
        // No warning: touching a limit is not leaving it.
        assert_eq!(
            armsweep_study::case_warnings(&r, &o),
            Vec::<String>::new(),
            "{target}"
        );
        // The joints that stay still are well inside.
        assert!(o.position_limit_ratio[1..].iter().all(|x| *x < 0.2));
        // The quintic's peak speed 1.875 * 2.8973 / 3 against 2.175 rad/s.
        let v = o.velocity_limit_ratio[0];
        assert!((v - 1.875 * 2.8973 / 3.0 / 2.175).abs() < 1e-3, "{v}");
    }
}

#[test]
fn a_target_beyond_the_upper_limit_is_above_one_and_warned() {
    let sets = panda_move(0.0, 3.0, 3.0);
    let (json, err) = simulate_json(&sets);
    assert_eq!(json["status"], "ok");
    let ratio = numbers(&json["position_limit_ratio"]);
    assert_eq!(ratio.len(), 7);
    // The desired path alone reaches 3 / 2.8973 of the half range.
    assert!(
        ratio[0] >= 3.0 / 2.8973 && ratio[0] < 3.0 / 2.8973 + 1e-4,
        "{ratio:?}"
    );
    let warning = "panda_joint1 (j1): the desired path reaches 3.0000 rad, beyond its upper limit 2.8973 rad \
                   (range [-2.8973, 2.8973] rad, desired position_limit_ratio_j1 = 1.0354): keep \
                   trajectory.start and trajectory.target within the range.";
    assert_eq!(json["warnings"], serde_json::json!([warning]));
    assert!(err.contains(&format!("warning: {warning}")), "{err}");
    // The text says the same, and the ratios per joint.
    let (code, out, err) = simulate(&sets, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains(&format!("warning: {warning}")), "{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("position limit ratio"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains(&format!("{:.4}, ", ratio[0])), "{line}");
    assert!(out.contains("velocity limit ratio    0.8621, "), "{out}");

    // Below the lower limit, and faster than the velocity limit: one
    // warning each, naming what to change.
    let (json, _) = simulate_json(&panda_move(0.0, -3.0, 1.0));
    let w: Vec<&str> = json["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .filter(|w| w.starts_with("panda_joint"))
        .collect();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(
        w[0].starts_with("panda_joint1 (j1): the desired path reaches -3.0000 rad, beyond its lower limit -2.8973 rad"),
        "{w:?}"
    );
    // 1.875 * 3 rad / 1 s = 5.625 rad/s.
    assert_eq!(
        w[1],
        "panda_joint1 (j1): the desired path reaches 5.6250 rad/s, beyond its velocity limit 2.175 rad/s \
         (desired velocity_limit_ratio_j1 = 2.5862): lengthen trajectory.move_time."
    );
    assert!(numbers(&json["velocity_limit_ratio"])[0] >= 5.625 / 2.175);
}

/// A two-joint arm: `j1` continuous with only a velocity limit, `j2`
/// revolute with a range but `velocity="0"` (not given).
const CONTINUOUS: &str = r#"<robot name="c">
  <link name="base"/>
  <joint name="j1" type="continuous">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="3"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1.5" effort="10" velocity="0"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>
  </link>
</robot>
"#;

#[test]
fn built_in_arms_and_joints_without_a_limit_have_no_ratio() {
    // A built-in arm: null in the JSON, no line in the text.
    let (json, _) = simulate_json(&["robot=planar2r".to_string()]);
    assert!(json["position_limit_ratio"].is_null(), "{json}");
    assert!(json["velocity_limit_ratio"].is_null(), "{json}");
    let (_, out, _) = simulate(&["robot=puma560".to_string()], &[]);
    assert!(!out.contains("limit ratio"), "{out}");

    // A continuous joint has no position ratio, a velocity of 0 no velocity one.
    let dir = fresh_dir("joint-limits", "continuous");
    let file = dir.join("c.urdf");
    std::fs::write(&file, CONTINUOUS).unwrap();
    let sets = vec![format!("robot={}", file.display())];
    let (json, _) = simulate_json(&sets);
    assert_eq!(json["status"], "ok");
    let (p, v) = (&json["position_limit_ratio"], &json["velocity_limit_ratio"]);
    assert!(p[0].is_null() && p[1].as_f64().is_some(), "{p}");
    assert!(v[0].as_f64().is_some() && v[1].is_null(), "{v}");
    let (_, out, _) = simulate(&sets, &[]);
    assert!(out.contains("position limit ratio    -, "), "{out}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("velocity limit ratio") && l.ends_with(", -")),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_ratios_are_the_traces_extremes_against_the_limits() {
    // A sinusoid of 1 rad/s about the middle of each joint's range: every
    // joint moves.
    let dir = fresh_dir("joint-limits", "trace");
    let trace = dir.join("t.csv");
    let sets = vec![
        format!("robot={PANDA}"),
        "trajectory.kind=sinusoid".into(),
        "trajectory.velocity_amplitude=1".into(),
        "trajectory.omega=2".into(),
        "duration=3".into(),
    ];
    let (json, _) = simulate_json(&sets);
    let (code, _, err) = simulate(&sets, &["--trace", trace.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let col = |name: &str| -> Vec<f64> {
        let i = header.iter().position(|h| *h == name).unwrap();
        rows.iter().map(|r| r[i]).collect()
    };
    let (position, velocity) = (
        numbers(&json["position_limit_ratio"]),
        numbers(&json["velocity_limit_ratio"]),
    );
    for (j, &(lower, upper, limit)) in PANDA_LIMITS.iter().enumerate() {
        let k = j + 1;
        // Actual and desired, every sample of the trace.
        let q: Vec<f64> = [col(&format!("q_j{k}")), col(&format!("q_d_j{k}"))].concat();
        let qd: Vec<f64> = [col(&format!("qd_j{k}")), col(&format!("qd_d_j{k}"))].concat();
        let peak = qd.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert_eq!(velocity[j], peak / limit, "joint {k}");
        let (lo, hi) = q
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        let mid = 0.5 * lower + 0.5 * upper;
        let want = ((hi - mid) / (upper - mid)).max((mid - lo) / (mid - lower));
        assert_eq!(position[j], want, "joint {k}");
        assert!(want > 0.0 && want < 1.0, "joint {k}: {want}");
    }
    // The actual motion counts, not the desired alone: a joint's speed
    // overshoots the sinusoid's amplitude.
    let overshoots = (0..7).filter(|&j| {
        let desired = col(&format!("qd_d_j{}", j + 1))
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        velocity[j] > desired / PANDA_LIMITS[j].2
    });
    assert!(overshoots.count() > 0, "{velocity:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The numbers of `columns` in every part of `dir` (NaN for null), in case
/// order.
fn parquet_columns(dir: &Path, columns: &[&str]) -> BTreeMap<String, Vec<f64>> {
    let mut out: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for batch in common::record_batches(dir) {
        for name in columns {
            let a = batch
                .column_by_name(name)
                .unwrap_or_else(|| panic!("no column {name}"));
            let a = arrow::compute::cast(a, &DataType::Float64).unwrap();
            let a = a.as_primitive::<Float64Type>();
            out.entry(name.to_string())
                .or_default()
                .extend((0..a.len()).map(|i| if a.is_null(i) { f64::NAN } else { a.value(i) }));
        }
    }
    out
}

/// Joint 1 of the Panda to -3 rad (beyond its lower limit) or -2.8 rad, in
/// 1.5 s (beyond its velocity limit) or 3 s: 4 cases.
fn limits_study(robot: &str) -> String {
    format!(
        r#"[study]
name = "limits"

[base]
robot = "{robot}"
trajectory.kind = "joint"
trajectory.start = [0.0, 0.0, 0.0, -1.5, 0.0, 1.8, 0.0]
trajectory.settle_time = 0.2

[grid]
trajectory.move_time = [1.5, 3.0]
trajectory.target = [[-3.0, 0.0, 0.0, -1.5, 0.0, 1.8, 0.0], [-2.8, 0.0, 0.0, -1.5, 0.0, 1.8, 0.0]]
"#
    )
}

/// `armsweep best DIR` by move time, the smallest joint-1 target first,
/// under `require`: the chosen case ids, one per move time (`None` where
/// no case passes).
fn best(res: &Path, require: Option<&str>) -> Vec<Option<u64>> {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let out = res.with_file_name(format!("best-{call}.csv"));
    let mut args = vec![
        "best",
        res.to_str().unwrap(),
        "--demand",
        "trajectory.move_time",
        "--minimise",
        "trajectory_target_j1",
        "--allow-saturation",
        "--out",
        out.to_str().unwrap(),
    ];
    if let Some(r) = require {
        args.extend(["--require", r]);
    }
    let o = armsweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let id = header.iter().position(|h| *h == "case_id").unwrap();
    lines
        .map(|l| l.split(',').nth(id).unwrap().parse().ok())
        .collect()
}

#[test]
fn best_require_keeps_the_joints_within_their_limits_and_the_ratios_round_trip() {
    let dir = fresh_dir("joint-limits", "best");
    let study = dir.join("limits.toml");
    let res = dir.join("res");
    let o = common::run_study(&study, &limits_study(PANDA), &res);
    assert!(o.status.success(), "{}", stderr(&o));
    let names = [
        "case_id",
        "trajectory_move_time",
        "trajectory_target_j1",
        "position_limit_ratio_j1",
        "position_limit_ratio_j7",
        "velocity_limit_ratio_j1",
        "velocity_limit_ratio_j7",
    ];
    let t = parquet_columns(&res, &names);
    assert_eq!(t["case_id"], [0.0, 1.0, 2.0, 3.0]);
    // Each row's ratios are what `simulate` gives its case, bit for bit.
    for i in 0..4 {
        let (time, target) = (t["trajectory_move_time"][i], t["trajectory_target_j1"][i]);
        let (json, _) = simulate_json(&[
            format!("robot={PANDA}"),
            "trajectory.kind=joint".into(),
            "trajectory.start=0,0,0,-1.5,0,1.8,0".into(),
            format!("trajectory.target={target},0,0,-1.5,0,1.8,0"),
            format!("trajectory.move_time={time}"),
            "trajectory.settle_time=0.2".into(),
        ]);
        for (column, key, j) in [
            ("position_limit_ratio_j1", "position_limit_ratio", 0),
            ("position_limit_ratio_j7", "position_limit_ratio", 6),
            ("velocity_limit_ratio_j1", "velocity_limit_ratio", 0),
            ("velocity_limit_ratio_j7", "velocity_limit_ratio", 6),
        ] {
            let want = numbers(&json[key])[j];
            assert_eq!(t[column][i].to_bits(), want.to_bits(), "{column}, case {i}");
        }
        // -3 rad is beyond the lower limit, -2.8 inside; 1.5 s is too fast.
        assert_eq!(
            t["position_limit_ratio_j1"][i] > 1.0,
            target == -3.0,
            "case {i}"
        );
        assert_eq!(
            t["velocity_limit_ratio_j1"][i] > 1.0,
            time == 1.5,
            "case {i}"
        );
    }

    // Without a requirement the farthest target wins at either move time;
    // with one, the case that keeps joint 1 within the limit.
    let far = |time: f64| {
        (0..4)
            .find(|&i| t["trajectory_move_time"][i] == time && t["trajectory_target_j1"][i] == -3.0)
    };
    let near = |time: f64| {
        (0..4)
            .find(|&i| t["trajectory_move_time"][i] == time && t["trajectory_target_j1"][i] == -2.8)
    };
    let id = |i: Option<usize>| i.map(|i| t["case_id"][i] as u64);
    assert_eq!(best(&res, None), [id(far(1.5)), id(far(3.0))]);
    assert_eq!(
        best(&res, Some("position_limit_ratio_j1 <= 1")),
        [id(near(1.5)), id(near(3.0))]
    );
    // Within the velocity limit only the slow move passes, to either target.
    assert_eq!(
        best(&res, Some("velocity_limit_ratio_j1 <= 1")),
        [None, id(far(3.0))]
    );
    assert_eq!(
        best(
            &res,
            Some("position_limit_ratio_j1 <= 1 && velocity_limit_ratio_j1 <= 1")
        ),
        [None, id(near(3.0))]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_built_in_arms_results_have_null_limit_columns() {
    let dir = fresh_dir("joint-limits", "builtin");
    let study = dir.join("s.toml");
    let res = dir.join("res");
    let text = "[study]\nname = \"b\"\n\n[base]\nrobot = \"planar2r\"\nduration = 0.5\n\n[grid]\nmotor.gear_ratio = [20, 30]\n";
    let o = common::run_study(&study, text, &res);
    assert!(o.status.success(), "{}", stderr(&o));
    let names = [
        "position_limit_ratio_j1",
        "position_limit_ratio_j2",
        "velocity_limit_ratio_j1",
        "velocity_limit_ratio_j2",
        "msqerr1",
    ];
    let t = parquet_columns(&res, &names);
    for name in &names[..4] {
        assert_eq!(t[*name].len(), 2);
        assert!(
            t[*name].iter().all(|x| x.is_nan()),
            "{name}: {:?}",
            t[*name]
        );
    }
    assert!(t["msqerr1"].iter().all(|x| x.is_finite()));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_gui_warns_as_simulate_does() {
    use std::io::{Read, Write};
    let root = std::fs::canonicalize(env!("CARGO_MANIFEST_DIR")).unwrap();
    let gui = armsweep_gui::Gui::bind(
        0,
        armsweep_gui::Limits {
            root,
            ..armsweep_gui::Limits::default()
        },
    )
    .unwrap();
    let addr = gui.addr();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    let server = std::thread::spawn(move || gui.serve_until(flag));
    let sets = panda_move(0.0, 3.0, 1.0);
    let mut set = serde_json::Map::new();
    for s in &sets {
        let (k, v) = s.split_once('=').unwrap();
        let v: Json = match v.parse::<f64>() {
            Ok(x) => x.into(),
            Err(_) if v.contains(',') => v.split(',').map(|x| x.parse::<f64>().unwrap()).collect(),
            Err(_) => v.into(),
        };
        set.insert(k.to_string(), v);
    }
    let body = serde_json::json!({ "set": set }).to_string();
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    write!(
        s,
        "POST /api/simulate HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut raw = String::new();
    s.read_to_string(&mut raw).unwrap();
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let (head, answer) = raw.split_once("\r\n\r\n").unwrap();
    assert!(head.starts_with("HTTP/1.1 200"), "{raw}");
    let answer: Json = serde_json::from_str(answer).unwrap();
    let (json, _) = simulate_json(&sets);
    assert_eq!(answer["warnings"], json["warnings"]);
    let warnings = answer["warnings"].as_array().unwrap();
    assert!(
        warnings.iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("beyond its upper limit 2.8973 rad")),
        "{answer}"
    );
    assert!(
        warnings.iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("beyond its velocity limit 2.175 rad/s")),
        "{answer}"
    );
    assert_eq!(answer["position_limit_ratio"], json["position_limit_ratio"]);
    drop(server);
}

#[test]
fn match_require_takes_the_limit_ratios() {
    // Joint 1 turns 2.8 rad: its quintic's peak speed 1.875 * 2.8 / T is
    // above the 2.175 rad/s limit for T = 2 s, below it for T = 2.5 s.
    let dir = fresh_dir("joint-limits", "match");
    let study = dir.join("m.toml");
    let res = dir.join("res");
    let text = format!(
        r#"[study]
name = "m"

[base]
robot = "{PANDA}"
trajectory.kind = "joint"
trajectory.start = [0.0, 0.0, 0.0, -1.5, 0.0, 1.8, 0.0]
trajectory.target = [-2.8, 0.0, 0.0, -1.5, 0.0, 1.8, 0.0]
trajectory.settle_time = 0.2

[grid]
trajectory.move_time = [2.0, 2.5]
motor.gear_ratio = [100, 160]
"#
    );
    let o = common::run_study(&study, &text, &res);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = |require: Option<&str>| {
        let mut args = vec![
            "match",
            res.to_str().unwrap(),
            "--demand",
            "trajectory.move_time",
            "--supply",
            "motor.gear_ratio",
            "--metric",
            "max_position_error",
            "--threshold",
            "0.01",
        ];
        if let Some(r) = require {
            args.extend(["--require", r]);
        }
        let o = armsweep(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    let row = |out: &str, time: &str| -> String {
        out.lines()
            .find(|l| l.split_whitespace().next() == Some(time))
            .unwrap_or_else(|| panic!("{out}"))
            .to_string()
    };
    let free = run(None);
    assert!(row(&free, "2").ends_with(" ##"), "{free}");
    let limited = run(Some("velocity_limit_ratio_j1 <= 1"));
    assert!(
        row(&limited, "2")
            .contains("no supply value passes (require velocity_limit_ratio_j1 <= 1 in 2 of 2)"),
        "{limited}"
    );
    assert_eq!(row(&limited, "2.5"), row(&free, "2.5"), "{limited}");
    let _ = std::fs::remove_dir_all(&dir);
}
