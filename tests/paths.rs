//! Joint and tip moves (docs/model.md section 8): the quintic timing, the
//! closed-form inverse kinematics of planar 2R/3R arms against forward
//! kinematics and numerical differentiation, the refusals, and the figures
//! and trace columns the moves add.

mod common;

use armsweep_core::{planar_tip, quintic, Elbow, JointMove, TipMove, Trajectory};
use common::{armsweep, fresh_dir, stderr};

/// (q, qd, qdd) at `t` of a 3-or-fewer-joint trajectory.
fn at(tr: &Trajectory, t: f64, n: usize) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let (mut q, mut qd, mut qdd) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    tr.eval(t, &mut q[..n], &mut qd[..n], &mut qdd[..n]);
    (q, qd, qdd)
}

/// Checks `qd` and `qdd` against central differences of `q` and `qd`, at
/// times inside the move (h = 1e-5 s: truncation ~1e-10, rounding ~1e-10).
fn check_derivatives(tr: &Trajectory, n: usize, move_time: f64) {
    let h = 1e-5;
    for i in 1..40 {
        let t = move_time * i as f64 / 40.0;
        let (_, qd, qdd) = at(tr, t, n);
        let (qp, qdp, _) = at(tr, t + h, n);
        let (qm, qdm, _) = at(tr, t - h, n);
        for j in 0..n {
            let fd_v = (qp[j] - qm[j]) / (2.0 * h);
            let fd_a = (qdp[j] - qdm[j]) / (2.0 * h);
            assert!(
                (fd_v - qd[j]).abs() <= 1e-6 * (1.0 + qd[j].abs()),
                "t {t} joint {j}: qd {} vs finite difference {fd_v}",
                qd[j]
            );
            assert!(
                (fd_a - qdd[j]).abs() <= 1e-5 * (1.0 + qdd[j].abs()),
                "t {t} joint {j}: qdd {} vs finite difference {fd_a}",
                qdd[j]
            );
        }
    }
}

#[test]
fn quintic_starts_and_ends_at_rest_and_its_derivatives_are_exact() {
    let d = 0.8;
    assert_eq!(quintic(0.0, d), (0.0, 0.0, 0.0));
    assert_eq!(quintic(d, d), (1.0, 0.0, 0.0));
    assert_eq!(quintic(2.0 * d, d), (1.0, 0.0, 0.0));
    let (s, sd, sdd) = quintic(d / 2.0, d);
    assert!((s - 0.5).abs() < 1e-15);
    assert!((sd - 1.875 / d).abs() < 1e-12, "peak rate 15/8 / d");
    assert!(sdd.abs() < 1e-12);
    let h = 1e-6;
    for i in 1..20 {
        let t = d * i as f64 / 20.0;
        let (_, sd, sdd) = quintic(t, d);
        let fd = (quintic(t + h, d).0 - quintic(t - h, d).0) / (2.0 * h);
        let fdd = (quintic(t + h, d).1 - quintic(t - h, d).1) / (2.0 * h);
        assert!((fd - sd).abs() < 1e-8 && (fdd - sdd).abs() < 1e-6, "t {t}");
    }
}

#[test]
fn joint_move_goes_from_start_to_target_then_holds() {
    let m = Trajectory::Joint(JointMove {
        start: vec![0.5, -1.0, 0.5],
        target: vec![1.2, -0.6, -0.6],
        move_time: 0.7,
    });
    let (q, qd, _) = at(&m, 0.0, 3);
    assert_eq!(&q, &[0.5, -1.0, 0.5]);
    assert_eq!(qd, [0.0; 3]);
    let (q, qd, qdd) = at(&m, 5.0, 3);
    assert_eq!(&q, &[1.2, -0.6, -0.6]);
    assert_eq!((qd, qdd), ([0.0; 3], [0.0; 3]));
    check_derivatives(&m, 3, 0.7);
    let e = m.final_errors(&[1.2, -0.6, -0.5]).1.unwrap();
    assert!((e - 0.1).abs() < 1e-15, "{e}");
    assert_eq!(m.final_errors(&[1.2, -0.6, -0.5]).0, None);
}

/// The tip follows the straight line in (radius, angle), the last link's
/// orientation its own line, and the rates agree with differentiation.
fn check_tip_move(
    lengths: &[f64],
    start: &[f64],
    radius: f64,
    angle: f64,
    orientation: Option<f64>,
) {
    let n = lengths.len();
    let move_time = 0.9;
    let m = TipMove::new(lengths, start, radius, angle, orientation, None, move_time).unwrap();
    let tr = Trajectory::Tip(m.clone());
    let (x0, y0) = planar_tip(lengths, start);
    let (r0, a0) = (x0.hypot(y0), y0.atan2(x0));
    let phi0 = {
        let s: f64 = start.iter().sum();
        (s + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
    };
    let (q, _, _) = at(&tr, 0.0, n);
    for j in 0..n {
        assert!(
            (q[j] - start[j]).abs() < 1e-12,
            "t = 0 gives the start pose itself: {q:?} vs {start:?}"
        );
    }
    for i in 0..=30 {
        let t = move_time * i as f64 / 30.0;
        let s = quintic(t, move_time).0;
        let (q, _, _) = at(&tr, t, n);
        let (x, y) = planar_tip(lengths, &q[..n]);
        let (r, a) = (r0 + (radius - r0) * s, a0 + (angle - a0) * s);
        assert!(
            (x - r * a.cos()).abs() < 1e-12 && (y - r * a.sin()).abs() < 1e-12,
            "t {t}: tip ({x}, {y}) vs the line's ({}, {})",
            r * a.cos(),
            r * a.sin()
        );
        assert_eq!(Elbow::of(q[1]), Elbow::of(start[1]), "the branch is kept");
        if n == 3 {
            let phi1 = orientation.unwrap_or(angle);
            let phi = phi0 + (phi1 - phi0) * s;
            let th3: f64 = q.iter().sum();
            assert!(
                (th3 - phi).abs() < 1e-12
                    || ((th3 - phi).abs() - std::f64::consts::TAU).abs() < 1e-9,
                "t {t}: orientation {th3} vs {phi}"
            );
        }
    }
    check_derivatives(&tr, n, move_time);
    let (q, qd, qdd) = at(&tr, 2.0 * move_time, n);
    assert!(m.final_error(&q[..n]) < 1e-12, "held at the target");
    assert!(
        qd.iter().chain(&qdd).all(|v| v.abs() < 1e-9),
        "at rest after the move: {qd:?} {qdd:?}"
    );
}

#[test]
fn planar_2r_tip_move_follows_its_line_with_exact_rates() {
    check_tip_move(&[0.5, 0.4], &[0.5, -1.0], 0.6, 1.0, None);
    // Elbow down, turning clockwise past -pi/2, radius growing.
    check_tip_move(&[0.5, 0.4], &[-0.2, 1.4], 0.85, -2.0, None);
}

#[test]
fn planar_3r_tip_move_follows_its_line_with_exact_rates() {
    check_tip_move(&[0.4, 0.3, 0.2], &[0.5, -1.0, 0.5], 0.6, 1.0, None);
    // A start pose off the principal range and a turned tool.
    check_tip_move(
        &[0.4, 0.3, 0.2],
        &[0.5 + std::f64::consts::TAU, 1.2, -0.4],
        0.45,
        2.5,
        Some(1.5),
    );
}

fn simulate(sets: &[&str], extra: &[&str]) -> std::process::Output {
    let mut args = vec!["simulate"];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(extra);
    armsweep(&args)
}

fn refuses(sets: &[&str], words: &[&str]) {
    let o = simulate(sets, &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{sets:?}: {e}");
    for w in words {
        assert!(e.contains(w), "{sets:?}: `{w}` missing from: {e}");
    }
}

#[test]
fn bad_paths_are_refused_with_what_is_wrong() {
    refuses(
        &[
            "robot=planar3r",
            "trajectory.kind=tip",
            "trajectory.tip_radius=1.2",
        ],
        &[
            "trajectory.tip_radius",
            "outside the workspace",
            "between 0.3000 and 0.9000 m",
        ],
    );
    refuses(
        &[
            "robot=planar2r",
            "trajectory.kind=tip",
            "trajectory.tip_radius=0.9",
        ],
        &["singularity at t = 0.9", "joint 2"],
    );
    refuses(
        &["robot=puma560", "trajectory.kind=tip"],
        &["planar arm of 2 or 3 joints", "trajectory.kind = \"joint\""],
    );
    refuses(
        &[
            "robot=planar3r",
            "trajectory.kind=joint",
            "trajectory.target=[1, 2]",
        ],
        &["trajectory.target", "got 2 values", "3 joints"],
    );
    refuses(
        &[
            "robot=planar2r",
            "trajectory.kind=tip",
            "trajectory.start=[0.1, 0.2, 0.3]",
        ],
        &["trajectory.start", "got 3 values"],
    );
    refuses(
        &["trajectory.kind=tip", "trajectory.start=0"],
        &["start pose is singular"],
    );
    refuses(
        &["trajectory.kind=tip", "trajectory.elbow=down"],
        &["elbow up", "would jump at t = 0"],
    );
    refuses(
        &["trajectory.kind=tip", "trajectory.omega=3"],
        &["belongs to trajectory.kind = sinusoid"],
    );
    refuses(
        &["trajectory.kind=joint", "duration=0.5"],
        &["ends before the move"],
    );
}

#[test]
fn moves_report_their_final_error_and_trace_the_tip() {
    let dir = fresh_dir("paths", "trace");
    let trace = dir.join("t.csv");
    let o = simulate(
        &[
            "robot=planar3r",
            "trajectory.kind=tip",
            "trajectory.move_time=0.6",
            "control.prediction_method=linear",
        ],
        &["--json", "--trace", trace.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["parameters"]["duration"], 1.1, "move time + settle time");
    assert_eq!(
        j["parameters"]["trajectory.elbow"], "up",
        "the start pose's branch"
    );
    assert!(
        j["parameters"].get("trajectory.omega").is_none(),
        "only the tip path's keys"
    );
    assert!(j["final_position_error"].is_null());
    let tip_error = j["final_tip_error"].as_f64().unwrap();
    assert!(tip_error > 0.0 && tip_error < 1e-3, "{tip_error}");
    // The trace's last row: its tip is the final tip, and the desired tip
    // is the target point (radius 0.6, angle 1.0).
    let text = std::fs::read_to_string(&trace).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let col = |name: &str| last[header.iter().position(|h| *h == name).unwrap()];
    assert!(
        (col("x_tip_d") - 0.6 * 1f64.cos()).abs() < 1e-12
            && (col("y_tip_d") - 0.6 * 1f64.sin()).abs() < 1e-12
    );
    let miss = (col("x_tip") - col("x_tip_d")).hypot(col("y_tip") - col("y_tip_d"));
    assert!(
        (miss - tip_error).abs() < 1e-12 * (1.0 + tip_error),
        "{miss} vs {tip_error}"
    );
    let (x, y) = planar_tip(&[0.4, 0.3, 0.2], &[col("q_j1"), col("q_j2"), col("q_j3")]);
    assert!((x - col("x_tip")).abs() < 1e-12 && (y - col("y_tip")).abs() < 1e-12);

    let o = simulate(
        &["trajectory.kind=joint", "trajectory.target=[0.9, -0.2]"],
        &["--json"],
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["final_tip_error"].is_null());
    let e = j["final_position_error"].as_f64().unwrap();
    assert!(e > 0.0 && e < 1e-3, "{e}");
    // The sinusoid has neither.
    let o = simulate(&[], &["--json"]);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["final_tip_error"].is_null() && j["final_position_error"].is_null());
    let _ = std::fs::remove_dir_all(dir);
}

/// A tip study through the runner: an out-of-reach target is refused before
/// anything runs, at its axis's line; then final_tip_error and the tip keys
/// are in the Parquet rows, the sinusoid's keys null, with the same numbers
/// as `simulate`.
#[test]
fn tip_studies_refuse_bad_targets_up_front_and_write_their_figures() {
    use arrow::array::{Array, AsArray};
    use arrow::datatypes::Float64Type;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

    let dir = fresh_dir("paths", "study");
    let study = dir.join("tip.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"tip-test\"\n[base]\nrobot = \"planar3r\"\ntrajectory.kind = \"tip\"\ntrajectory.move_time = 0.3\ncontrol.prediction_method = \"linear\"\n[grid]\ntrajectory.tip_radius = [0.5, 1.5]\ntrajectory.tip_angle = [1.0, -2.0]\n",
    )
    .unwrap();
    let out = dir.join("res");
    let o = armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("tip.toml:9:1")
            && e.contains("= 1.5")
            && e.contains("between 0.3000 and 0.9000 m"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written");
    let text = std::fs::read_to_string(&study)
        .unwrap()
        .replace("[0.5, 1.5]", "[0.5, 0.7]");
    std::fs::write(&study, text).unwrap();
    let o = armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let part = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "parquet"))
        .unwrap();
    let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(part).unwrap())
        .unwrap()
        .build()
        .unwrap();
    let batches: Vec<_> = reader.map(|b| b.unwrap()).collect();
    let b = arrow::compute::concat_batches(&batches[0].schema(), &batches).unwrap();
    assert_eq!(b.num_rows(), 4);
    let f = |name: &str| {
        b.column_by_name(name)
            .unwrap_or_else(|| panic!("{name}"))
            .as_primitive::<Float64Type>()
            .clone()
    };
    let (radius, tip, joint, omega) = (
        f("trajectory_tip_radius"),
        f("final_tip_error"),
        f("final_position_error"),
        f("trajectory_omega"),
    );
    let status = arrow::compute::cast(
        b.column_by_name("status").unwrap(),
        &arrow::datatypes::DataType::Utf8,
    )
    .unwrap();
    let status = status.as_string::<i32>();
    for i in 0..4 {
        assert!(omega.is_null(i), "no sinusoid keys in a tip row");
        assert!(joint.is_null(i), "no joint-move figure in a tip row");
        assert_eq!(status.value(i), "ok");
        assert!(
            tip.value(i) > 0.0 && tip.value(i) < 1e-3,
            "row {i}: {}",
            tip.value(i)
        );
    }
    // The same case through `simulate` gives the same figure.
    let o = simulate(
        &[
            "robot=planar3r",
            "trajectory.kind=tip",
            "trajectory.move_time=0.3",
            "control.prediction_method=linear",
            "trajectory.tip_radius=0.5",
            "trajectory.tip_angle=-2.0",
        ],
        &["--json"],
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let row = (0..4)
        .find(|&i| radius.value(i) == 0.5 && f("trajectory_tip_angle").value(i) == -2.0)
        .unwrap();
    assert_eq!(j["final_tip_error"].as_f64().unwrap(), tip.value(row));
    let _ = std::fs::remove_dir_all(dir);
}

/// Error rows carry what can be known without resolving; for a move that is
/// its own kind's keys and its derived duration, as a resolved row has.
#[test]
fn error_rows_of_moves_know_their_duration_and_keys() {
    use armsweep_study::params::{known_values, Settings, Value};
    let settings = common::settings(&["trajectory.kind=tip", "trajectory.move_time=0.8"]);
    let known = known_values(&settings);
    let get = |k: &str| known.iter().find(|(n, _)| *n == k).map(|(_, v)| v.clone());
    assert_eq!(get("duration"), Some(Value::Float(1.3)));
    assert_eq!(get("trajectory.tip_radius"), Some(Value::Float(0.6)));
    assert_eq!(
        get("trajectory.omega"),
        None,
        "no sinusoid key in a tip row"
    );
    // The sinusoid keeps its own.
    let known = known_values(&Settings::new());
    assert!(known
        .iter()
        .any(|(n, v)| *n == "duration" && *v == Value::Float(std::f64::consts::PI)));
    assert!(!known.iter().any(|(n, _)| *n == "trajectory.tip_radius"));
}
