//! The `armsweep` binary end to end: output formats, traces and bad input.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;

use common::{armsweep, stderr, stdout};

#[test]
fn simulate_json_has_the_documented_fields() {
    let o = armsweep(&["simulate", "--set", "payload_error=0.1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in [
        "status",
        "failure",
        "message",
        "msqerr1",
        "msqerr2",
        "max_position_error",
        "peak_voltage",
        "peak_torque",
        "saturated_periods",
        "bandwidth_electrical",
        "bandwidth_no_load",
        "bandwidth_loaded",
        "parameters",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["status"], "ok");
    let m1 = v["msqerr1"].as_f64().unwrap();
    assert!(
        (m1 - 1.9922728858e-5).abs() / 1.9922728858e-5 < 1e-6,
        "{m1}"
    );
    assert_eq!(v["peak_voltage"].as_array().unwrap().len(), 2);
    assert!(
        v["peak_torque"].is_null(),
        "DC motors: the torque key is null"
    );
    assert!(v["message"].is_null(), "an ok case has no message");
    let p = &v["parameters"];
    assert_eq!(p["payload_error"], 0.1);
    let t2 = p["control.prediction_step"].as_f64().unwrap();
    assert!((t2 - 0.005).abs() < 1e-15, "T2 defaults to T/10: {t2}");
    assert_eq!(p["motor.gear_ratio"], serde_json::json!([30.0, 30.0]));
}

/// The kind of a failure is a value (`failure`), the same whatever the
/// message says; `null` when the case ran.
#[test]
fn simulate_json_names_the_kind_of_failure() {
    let kind = |sets: &[&str]| {
        let mut args = vec!["simulate", "--json"];
        for s in sets {
            args.extend(["--set", s]);
        }
        let o = armsweep(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        (v["status"].clone(), v["failure"].clone())
    };
    assert_eq!(kind(&[]), ("ok".into(), serde_json::Value::Null));
    let no_weights = [
        "control.q1_position=0",
        "control.q1_velocity=0",
        "control.q2=0",
    ];
    assert_eq!(
        kind(&no_weights),
        ("error".into(), "design_singular_gain".into())
    );
    // A 0.2 s RK4 prediction amplifies the fastest mode ~5000-fold.
    assert_eq!(
        kind(&[
            "control.period=0.2",
            "control.prediction_step=0.2",
            "trajectory.omega=3"
        ]),
        ("diverged".into(), "prediction_diverged".into())
    );
}

#[test]
fn simulate_summary_is_human_readable() {
    let o = armsweep(&[
        "simulate",
        "--set",
        "payload_error=0.1",
        "--set",
        "actuator=ideal",
    ]);
    assert!(o.status.success());
    let s = stdout(&o);
    assert!(
        s.contains("ideal actuators")
            && s.contains("(T2 = 0.005 s)")
            && s.contains("msqerr1")
            && s.contains("5.3535e-4"),
        "{s}"
    );
}

#[test]
fn trace_is_written_as_csv_and_parquet() {
    let dir = std::env::temp_dir().join(format!("armsweep-trace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("t.csv");
    let o = armsweep(&[
        "simulate",
        "--set",
        "duration=0.5",
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,q_j1,q_j2,qd_j1,qd_j2,q_d_j1,q_d_j2,qd_d_j1,qd_d_j2,u_j1,u_j2,x_tip,y_tip,x_tip_d,y_tip_d,current_j1,current_j2"
    );
    // N_t + 1 samples: 10 periods of 50 steps, plus t = 0.
    assert_eq!(lines.count(), 501);

    let pq = dir.join("t.parquet");
    let o = armsweep(&[
        "simulate",
        "--set",
        "duration=0.5",
        "--trace",
        pq.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let file = std::fs::File::open(&pq).unwrap();
    let reader =
        parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let schema = reader.schema().clone();
    assert_eq!(schema.field(0).name(), "t");
    assert_eq!(
        schema
            .field_with_name("u_j1")
            .unwrap()
            .metadata()
            .get("unit")
            .map(String::as_str),
        Some("V")
    );
    assert_eq!(
        schema.field_with_name("current_j2").unwrap().metadata()["unit"],
        "A"
    );
    let rows: usize = reader.build().unwrap().map(|b| b.unwrap().num_rows()).sum();
    assert_eq!(rows, 501);
    // No temporary file is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dynamics_reports_puma_gravity() {
    let o = armsweep(&[
        "dynamics",
        "--set",
        "robot=puma560",
        "--set",
        "robot.payload=0",
        "--q",
        "0,0,0,0,0,0",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let g: Vec<f64> = v["gravity"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (g[1] - 37.48).abs() < 5e-3 && (g[2] - 0.249).abs() < 5e-4,
        "{g:?}"
    );
    assert_eq!(v["mass_matrix"].as_array().unwrap().len(), 6);
    // Negative lists work with `=`, and bias includes velocity terms.
    let o = armsweep(&["dynamics", "--q=-0.5,1.0", "--qd", "1,-2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_ne!(v["bias"], v["gravity"]);
}

#[test]
fn params_lists_every_parameter() {
    let o = armsweep(&["params"]);
    assert!(o.status.success());
    let s = stdout(&o);
    for p in armsweep_study::params::PARAMS {
        assert!(s.contains(p.name), "{} missing", p.name);
    }
    assert!(s.contains("sampling period T"));
}

/// Bad input: exit code 2, a one-line message naming the key, no panic.
fn rejects(args: &[&str], key: &str, hint: &str) {
    let o = armsweep(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(!e.contains("panicked"), "{args:?}: {e}");
    assert!(
        e.contains(key) && e.contains(hint),
        "{args:?}: `{e}` should name `{key}` and say `{hint}`"
    );
    assert_eq!(e.trim().lines().count(), 1, "{args:?}: one line: {e}");
    assert!(stdout(&o).is_empty());
}

#[test]
fn bad_input_is_refused_with_a_clear_message() {
    rejects(
        &["simulate", "--set", "control.perod=0.1"],
        "control.perod",
        "did you mean `control.period`",
    );
    rejects(
        &["simulate", "--set", "control.period=fast"],
        "control.period",
        "expected a number",
    );
    rejects(
        &["simulate", "--set", "control.period=-0.05"],
        "control.period",
        "> 0",
    );
    rejects(
        &[
            "simulate",
            "--set",
            "control.period=0.0125",
            "--set",
            "integration.step=0.002",
        ],
        "control.period",
        "multiple",
    );
    rejects(
        &["simulate", "--set", "control.prediction_step=0.03"],
        "control.prediction_step",
        "divide",
    );
    rejects(
        &["simulate", "--set", "motor.gear_ratio=10,20,30"],
        "motor.gear_ratio",
        "2 joints",
    );
    rejects(
        &["simulate", "--set", "payload_error=nan"],
        "payload_error",
        "finite",
    );
    rejects(
        &["simulate", "--set", "motor.vmax=inf"],
        "motor.vmax",
        "finite",
    );
    rejects(
        &["simulate", "--set", "actuator=dc"],
        "actuator",
        "dc_motor",
    );
    rejects(&["simulate", "--set", "robot=puma"], "robot", "puma560");
    rejects(
        &["simulate", "--set", "control.delay=2"],
        "control.delay",
        "0 ..= 1",
    );
    rejects(
        &["simulate", "--set", "control.prediction=maybe"],
        "control.prediction",
        "true or false",
    );
    rejects(
        &["simulate", "--set", "payload_error"],
        "payload_error",
        "KEY=VALUE",
    );
    rejects(
        &["simulate", "--set", "duration=1", "--set", "duration=2"],
        "duration",
        "more than once",
    );
    rejects(
        &[
            "simulate",
            "--set",
            "motor.bandwidth=50",
            "--set",
            "motor.jm=1e-4",
        ],
        "motor.bandwidth",
        "one of them",
    );
    rejects(
        &[
            "simulate",
            "--set",
            "actuator=ideal",
            "--set",
            "plant.inductance=true",
        ],
        "plant.inductance",
        "dc_motor",
    );
    rejects(
        &["simulate", "--trace", "out.txt"],
        "--trace",
        ".csv or .parquet",
    );
    rejects(&["dynamics", "--q", "1,2,3"], "--q", "2 joints");
    rejects(&["dynamics", "--q", "1,x"], "--q", "not a finite number");
}

#[test]
fn bench_prints_its_figure_last() {
    for mix in ["shared", "distinct"] {
        let o = armsweep(&["bench", "--threads", "2", "--cases", "40", "--mix", mix]);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = stdout(&o);
        let lines: Vec<&str> = out.lines().collect();
        let last = lines.last().unwrap();
        let rate: f64 = last
            .strip_suffix(" cases/s")
            .expect("last line is `N cases/s`")
            .parse()
            .unwrap();
        // The figure is the 2-thread measurement's, as printed on its line.
        let two = lines
            .iter()
            .find(|l| l.starts_with("2 threads: "))
            .expect("a 2-thread line");
        let printed: f64 = two["2 threads: ".len()..]
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(rate, printed, "{out}");
        assert!(two.contains("cases not ok 0"), "{out}");
        assert!(
            out.contains("1 thread:") && out.contains("scaling 1 -> 2 threads"),
            "{out}"
        );
        if mix == "distinct" {
            assert!(out.contains("schedules designed 40, reused 0"), "{out}");
        }
    }
    let o = armsweep(&["bench", "--robot", "nope"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn simulate_warns_when_the_rk4_prediction_amplifies_and_not_otherwise() {
    // The paper's T2 = T with light rotors: one RK4 step over T amplifies.
    let o = armsweep(&[
        "simulate",
        "--set",
        "motor.bandwidth=1000",
        "--set",
        "control.prediction_step=0.05",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let a = v["prediction_amplification"].as_f64().unwrap();
    assert!(a > 100.0, "{a}");
    assert!(
        stderr(&o).starts_with("warning: prediction_amplification = ")
            && stderr(&o).contains("control.prediction_method = \"linear\""),
        "{}",
        stderr(&o)
    );
    // The defaults (T2 = T/10), with the default rotors and the light ones,
    // and the linear prediction are quiet.
    for quiet in [
        &["simulate"][..],
        &["simulate", "--set", "motor.bandwidth=1000"][..],
        &[
            "simulate",
            "--set",
            "control.prediction_method=linear",
            "--json",
        ],
    ] {
        let o = armsweep(quiet);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(!stderr(&o).contains("warning"), "{quiet:?}: {}", stderr(&o));
    }
    let o = armsweep(&[
        "simulate",
        "--set",
        "control.prediction_method=linear",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["prediction_amplification"].is_null());
    assert_eq!(v["parameters"]["control.prediction_method"], "linear");
    let o = armsweep(&["simulate", "--set", "control.prediction_method=euler"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("rk4") && stderr(&o).contains("linear"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn run_counts_the_amplifying_cases_and_refuses_to_resume_another_layout() {
    let dir = common::fresh_dir("cli", "amplifying");
    let study = dir.join("s.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"amp\"\n[base]\nduration = 0.5\n[grid]\ncontrol.prediction_step = [0.05, 0.025, 0.005]\nmotor.bandwidth = [100, 1000]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let (s, o) = (study.to_str().unwrap(), out.to_str().unwrap());
    let r = armsweep(&["run", s, "--out", o]);
    assert!(r.status.success(), "{}", stderr(&r));
    // Over these ten periods only the light rotor at T2 = T amplifies (1.07;
    // the others stay below 0.3). Count with `simulate`, case by case.
    let expected = {
        let mut n = 0;
        for step in ["0.05", "0.025", "0.005"] {
            for bw in ["100", "1000"] {
                let c = armsweep(&[
                    "simulate",
                    "--json",
                    "--set",
                    "duration=0.5",
                    "--set",
                    &format!("control.prediction_step={step}"),
                    "--set",
                    &format!("motor.bandwidth={bw}"),
                ]);
                let v: serde_json::Value = serde_json::from_str(&stdout(&c)).unwrap();
                if v["prediction_amplification"].as_f64().unwrap() > 1.0 {
                    n += 1;
                }
            }
        }
        n
    };
    assert_eq!(expected, 1);
    assert!(
        stderr(&r).contains(&format!(
            "warning: in {expected} of these cases the RK4 prediction"
        )),
        "{}",
        stderr(&r)
    );
    // A folder whose manifest records another column layout is not resumed into.
    let manifest = out.join("_manifest.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["schema_version"] = serde_json::json!(1);
    std::fs::write(&manifest, serde_json::to_string(&m).unwrap()).unwrap();
    let r = armsweep(&["run", s, "--out", o, "--resume"]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("column layout 1") && stderr(&r).contains("--force"),
        "{}",
        stderr(&r)
    );
    let r = armsweep(&["run", s, "--out", o, "--force", "--quiet"]);
    assert!(r.status.success(), "{}", stderr(&r));
}

#[test]
fn a_closed_pipe_ends_quietly() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    for args in [&["params"][..], &["schema"], &["schema", "--results"]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_armsweep"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        // The reader is gone (as `| head -1` leaves it).
        let out = child.wait_with_output().unwrap();
        assert!(!first.is_empty());
        let err = stderr(&out);
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{args:?}: {err}"
        );
        #[cfg(unix)]
        {
            use std::os::unix::process::ExitStatusExt;
            // The schema (over 64 KiB) outgrows the pipe's buffer, so the
            // write really fails; smaller outputs may finish first.
            if args == ["schema"] {
                assert_eq!(
                    out.status.signal(),
                    Some(libc_sigpipe()),
                    "{:?}",
                    out.status
                );
            } else {
                assert!(
                    out.status.success() || out.status.signal() == Some(libc_sigpipe()),
                    "{args:?}: {:?}",
                    out.status
                );
            }
        }
    }
}

#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}

#[test]
fn unusable_output_paths_are_bad_input() {
    let dir = common::fresh_dir("cli", "paths");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let cases: Vec<Vec<String>> = vec![
        vec![
            "simulate".into(),
            "--trace".into(),
            dir.join("no/such/x.csv").display().to_string(),
        ],
        vec![
            "run".into(),
            "studies/paper/table1.toml".into(),
            "--out".into(),
            file.display().to_string(),
        ],
        vec![
            "expand".into(),
            "studies/paper/table1.toml".into(),
            "--out".into(),
            dir.join("nodir/l.csv").display().to_string(),
        ],
    ];
    for args in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = armsweep(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {}", stderr(&o));
        assert!(stderr(&o).starts_with("error: "), "{a:?}: {}", stderr(&o));
    }
    assert!(!dir.join("no").exists());
}

#[test]
fn trace_csv_has_plain_decimals_and_messages_count_right() {
    let dir = common::fresh_dir("cli", "decimals");
    let csv = dir.join("t.csv");
    let o = armsweep(&[
        "simulate",
        "--set",
        "duration=0.05",
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let first = text.lines().nth(1).unwrap();
    assert!(first.starts_with("0,"), "{first}");
    assert!(
        !text.contains("e-") && !text.contains("e0"),
        "{}",
        &text[..300.min(text.len())]
    );
    assert!(text.lines().nth(2).unwrap().starts_with("0.001,"));
    let o = armsweep(&["simulate", "--set", "motor.gear_ratio=1,2,3"]);
    assert!(stderr(&o).contains("got 3 values"));
    let o = armsweep(&["dynamics", "--q", "0.1"]);
    assert!(stderr(&o).contains("got 1 value;"), "{}", stderr(&o));
    // --threads 0 means every core.
    let o = armsweep(&[
        "run",
        "studies/paper/table1.toml",
        "--out",
        dir.join("r").to_str().unwrap(),
        "--threads",
        "0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("on 0 thread"), "{}", stderr(&o));
}

#[test]
fn frequencies_the_sampling_cannot_resolve_are_flagged_or_refused() {
    // Above pi/T (62.8 rad/s at T = 0.05 s): a warning.
    let o = armsweep(&[
        "simulate",
        "--set",
        "trajectory.omega=70",
        "--set",
        "duration=0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("above pi/T = 62.8319"),
        "{}",
        stderr(&o)
    );
    let o = armsweep(&[
        "simulate",
        "--set",
        "trajectory.omega=20",
        "--set",
        "duration=0.5",
    ]);
    assert!(!stderr(&o).contains("above pi/T"), "{}", stderr(&o));
    // Above pi/T1 (3141.6 rad/s at T1 = 1 ms): refused.
    let o = armsweep(&["simulate", "--set", "trajectory.omega=4000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("pi/T1"), "{}", stderr(&o));
    // `run` counts the under-sampled cases.
    let dir = common::fresh_dir("cli", "nyquist");
    let study = dir.join("s.toml");
    std::fs::write(&study, "[study]\nname = \"ny\"\n[base]\nduration = 0.5\n[grid]\ntrajectory.omega = [10.0, 70.0, 80.0]\n").unwrap();
    let r = armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("in 2 of these cases trajectory.omega is above pi/control.period"),
        "{}",
        stderr(&r)
    );
}

#[test]
fn simulate_says_when_most_periods_saturate() {
    let o = armsweep(&["simulate", "--set", "motor.vmax=20"]);
    assert!(o.status.success());
    assert!(
        stderr(&o).contains("clipped to the supply in"),
        "{}",
        stderr(&o)
    );
    let o = armsweep(&["simulate"]);
    assert!(!stderr(&o).contains("clipped"), "{}", stderr(&o));
}

#[test]
fn oversized_work_is_refused_before_anything_is_allocated_or_written() {
    let dir = common::fresh_dir("cli", "oversized");
    let t0 = std::time::Instant::now();
    let o = armsweep(&["simulate", "--set", "duration=1e9"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("integration.max_steps"),
        "{}",
        stderr(&o)
    );
    // Raising the bound is the documented way past it.
    let o = armsweep(&[
        "simulate",
        "--set",
        "duration=20",
        "--set",
        "integration.max_steps=10000",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let study = dir.join("long.toml");
    std::fs::write(&study, "[study]\nname = \"long\"\n[base]\nduration = 1e9\n").unwrap();
    let out = dir.join("out");
    let o = armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists(), "nothing written");
    // A billion-value range is counted, not built.
    std::fs::write(
        &study,
        "[study]\nname = \"wide\"\n[grid]\nmotor.gear_ratio = { start = 1, stop = 1e9, step = 1 }\n",
    )
    .unwrap();
    let o = armsweep(&["expand", study.to_str().unwrap(), "--count"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("more than max_cases = 10000000"),
        "{}",
        stderr(&o)
    );
    assert!(t0.elapsed().as_secs() < 10, "refused at once");
}

#[test]
fn every_built_in_robot_follows_its_default_path_without_saturating() {
    for robot in ["planar2r", "planar3r", "puma560"] {
        let o = armsweep(&["simulate", "--set", &format!("robot={robot}"), "--json"]);
        assert!(o.status.success(), "{robot}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(v["saturated_periods"], 0, "{robot}");
        assert_eq!(v["status"], "ok", "{robot}");
        assert!(!stderr(&o).contains("clipped"), "{robot}: {}", stderr(&o));
    }
    // The puma's default amplitude is its own, and documented in `params`.
    let o = armsweep(&["simulate", "--set", "robot=puma560", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["parameters"]["trajectory.velocity_amplitude"][0], 1.0);
    assert!(stdout(&armsweep(&["params"])).contains("1 for puma560"));
}

/// Every subcommand's own `--help` starts with the line `armsweep --help`
/// lists for it, and every option of `slurm` has a description.
#[test]
fn each_subcommand_help_is_its_own() {
    let o = common::armsweep(&["--help"]);
    let top = String::from_utf8_lossy(&o.stdout).into_owned();
    let listed: Vec<(String, String)> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| {
            let l = l.trim();
            let (name, text) = l.split_once(' ')?;
            Some((name.to_string(), text.trim().to_string()))
        })
        .filter(|(n, _)| n != "help")
        .collect();
    assert!(listed.len() >= 12, "{top}");
    // No two commands share a description (a doc comment on the wrong variant).
    for (i, (a, ta)) in listed.iter().enumerate() {
        for (b, tb) in &listed[..i] {
            assert_ne!(ta, tb, "`{a}` and `{b}` have the same description");
        }
    }
    for (name, text) in &listed {
        assert!(!text.is_empty(), "`{name}` has no description in --help");
        let o = common::armsweep(&[name, "--help"]);
        let own = String::from_utf8_lossy(&o.stdout).into_owned();
        let first = own.lines().next().unwrap_or("").trim_end_matches('.');
        assert_eq!(
            first,
            text.trim_end_matches('.'),
            "`{name} --help` starts with another command's text"
        );
    }
    let o = common::armsweep(&["slurm", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout).into_owned();
    for flag in ["--partition <P>", "--account <A>"] {
        let line = help
            .lines()
            .position(|l| l.trim_start().starts_with(flag))
            .unwrap();
        let described = help.lines().nth(line).unwrap().trim().len() > flag.len()
            || help
                .lines()
                .nth(line + 1)
                .is_some_and(|l| !l.trim().is_empty() && !l.trim_start().starts_with('-'));
        assert!(described, "`{flag}` has no description:\n{help}");
    }
}
