//! Shards, signals and `armsweep status` (issue 11): any shard layout gives
//! the same rows, shards share one folder, a stopped run resumes with every
//! case exactly once, and `status` tells complete, incomplete, corrupted and
//! foreign folders apart.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::armsweep;

/// 1,280 short cases: 20 chunks of 64.
const STUDY: &str = "[study]\nname = \"shards\"\n[base]\nduration = 0.2\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 64 }\nmotor.gear_ratio = { start = 10, stop = 60, num = 20 }\n";

fn study(dir: &Path) -> PathBuf {
    let p = dir.join("study.toml");
    std::fs::write(&p, STUDY).unwrap();
    p
}

/// Every row of a folder, sorted by case id, as text (all columns but the
/// wall time), for exact comparison.
fn rows(dir: &Path) -> Vec<String> {
    use armsweep_study::read::Cell;
    let t = armsweep_report::ResultsTable::load(dir).unwrap();
    let names: Vec<&str> = t
        .names
        .iter()
        .map(String::as_str)
        .filter(|n| *n != "wall_time_us")
        .collect();
    let p = armsweep_report::Projection::new(&t, names.iter().copied());
    let id = p.index("case_id");
    let mut out: Vec<(u64, String)> = Vec::new();
    t.scan(&p, |batch| {
        for i in 0..batch.len() {
            let cells: Vec<String> = (0..names.len())
                .map(|c| match batch.get(c, i) {
                    // Floats by their bits: equal means bit for bit.
                    Cell::Num(x) => format!("{:?}", x.to_bits()),
                    v => armsweep_report::label(v, t.kind(names[c])),
                })
                .collect();
            let Cell::Int(case) = batch.get(id, i) else {
                panic!("a row without a case_id");
            };
            out.push((case as u64, cells.join(",")));
        }
        Ok(())
    })
    .unwrap();
    out.sort();
    out.into_iter().map(|(_, r)| r).collect()
}

fn run(args: &[&str]) {
    let o = armsweep(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn any_shard_layout_gives_the_single_machine_rows_bit_for_bit() {
    let d = common::fresh_dir("shards", "layouts");
    let f = study(&d);
    let f = f.to_str().unwrap();
    let whole = d.join("whole");
    run(&["run", f, "--out", whole.to_str().unwrap(), "--quiet"]);
    let expected = rows(&whole);
    assert_eq!(expected.len(), 1280);
    for n in [1u64, 3, 7] {
        let out = d.join(format!("n{n}"));
        // The shards of a layout run at the same time, into one folder.
        let children: Vec<_> = (0..n)
            .map(|i| {
                Command::new(env!("CARGO_BIN_EXE_armsweep"))
                    .args([
                        "run",
                        f,
                        "--out",
                        out.to_str().unwrap(),
                        "--quiet",
                        "--threads",
                        "1",
                    ])
                    .args(["--shard", &format!("{i}/{n}")])
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(
                o.status.success(),
                "n = {n}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        assert_eq!(rows(&out), expected, "layout {n}");
        let s = armsweep(&["status", out.to_str().unwrap()]);
        assert_eq!(
            s.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&s.stdout)
        );
        if n > 1 {
            for i in 0..n {
                assert!(out
                    .join(format!("_manifest.shard-{i:04}-of-{n:04}.json"))
                    .exists());
            }
        }
    }
    // A folder split one way refuses another split.
    let o = armsweep(&[
        "run",
        f,
        "--out",
        d.join("n3").to_str().unwrap(),
        "--shard",
        "0/7",
        "--resume",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("split 3 ways"));
}

#[test]
fn shard_arguments_are_checked() {
    let d = common::fresh_dir("shards", "args");
    let f = study(&d);
    for bad in ["3/3", "1", "a/b", "0/0"] {
        let o = armsweep(&[
            "run",
            f.to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
            "--shard",
            bad,
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
    }
    // `auto` outside a Slurm array says so.
    let o = Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
            "--shard",
            "auto",
        ])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not inside a Slurm job array"));
    // Inside one (an array 4-6 of three tasks), task 5 is shard 1/3.
    let o = Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            d.join("auto").to_str().unwrap(),
            "--shard",
            "auto",
            "--quiet",
        ])
        .env("SLURM_ARRAY_TASK_ID", "5")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .env("SLURM_ARRAY_TASK_MIN", "4")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(d.join("auto/_manifest.shard-0001-of-0003.json").exists());
}

#[test]
fn status_tells_complete_incomplete_corrupted_and_foreign_folders_apart() {
    let d = common::fresh_dir("shards", "status");
    let f = study(&d);
    let out = d.join("out");
    run(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let status = |dir: &Path| {
        let o = armsweep(&["status", dir.to_str().unwrap(), "--json"]);
        let v: serde_json::Value =
            serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
        (o.status.code(), v)
    };
    let (code, v) = status(&out);
    assert_eq!(code, Some(0));
    assert_eq!(v["cases_done"], 1280);
    assert_eq!(v["shards"][0]["ok"], 1280);
    // Missing chunks: incomplete, with the missing ids as ranges.
    for k in [3, 4, 5, 9] {
        std::fs::remove_file(out.join(format!("part-{k:05}.parquet"))).unwrap();
    }
    let (code, v) = status(&out);
    assert_eq!(code, Some(1));
    assert_eq!(
        v["shards"][0]["missing_chunks"],
        serde_json::json!(["3-5", "9"])
    );
    // A truncated part is invalid, and named.
    let p = out.join("part-00007.parquet");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let (code, v) = status(&out);
    assert_eq!(code, Some(1));
    assert_eq!(v["invalid_parts"][0]["part"], "part-00007.parquet");
    // Not a study's results at all.
    let (code, _) = status(&d);
    assert_eq!(code, Some(2));
    // Resuming repairs the folder: the truncated part is not a finished chunk
    // for status, but it is for run, so remove it as a user would.
    std::fs::remove_file(&p).unwrap();
    run(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]);
    assert_eq!(status(&out).0, Some(0));
}

fn parts(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .map(|r| {
            r.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with("part-"))
                .count()
        })
        .unwrap_or(0)
}

#[test]
fn sigterm_stops_cleanly_and_resume_gives_every_case_once() {
    let d = common::fresh_dir("shards", "sigterm");
    let f = study(&d);
    let whole = d.join("whole");
    run(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
        "--quiet",
    ]);
    for second_signal in [false, true] {
        let out = d.join(format!("out-{second_signal}"));
        let child = Command::new(env!("CARGO_BIN_EXE_armsweep"))
            .args([
                "run",
                f.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
                "--threads",
                "1",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        while parts(&out) < 2 && t0.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let term = || {
            Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status()
                .unwrap()
        };
        assert!(term().success());
        if second_signal {
            std::thread::sleep(std::time::Duration::from_millis(20));
            term();
        }
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(75), "{err}");
        assert!(err.contains("--resume"), "{err}");
        if second_signal {
            assert!(err.contains("second signal"), "{err}");
        }
        // Only whole parts and side files are left: no temporary file.
        for e in std::fs::read_dir(&out).unwrap().flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            assert!(!n.starts_with(".part-"), "temporary file {n} left behind");
        }
        assert!(parts(&out) < 20, "the stop came mid-run");
        run(&[
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--resume",
            "--quiet",
        ]);
        assert_eq!(rows(&out), rows(&whole), "second signal: {second_signal}");
    }
}

#[test]
fn a_billion_case_study_makes_a_bounded_number_of_parts() {
    // The layout rule alone (nothing runs): at most about 16,384 parts up to
    // 10^9 cases, and about 20,000 at 1.3e9.
    for (total, chunk, parts) in [
        (192u64, 64u64, 3u64),
        (10_000_000, 4_096, 2_442),
        (100_000_000, 8_192, 12_208),
        (1_000_000_000, 65_536, 15_259),
        (1_300_000_000, 65_536, 19_837),
    ] {
        assert_eq!(armsweep_study::chunk_size(total), chunk, "{total}");
        assert_eq!(total.div_ceil(chunk), parts, "{total}");
    }
    // A real 10^9-case study file expands in constant memory and reports its layout.
    let d = common::fresh_dir("shards", "billion");
    let f = d.join("big.toml");
    std::fs::write(
        &f,
        "[study]\nname = \"big\"\nmax_cases = 1_000_000_000\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 1000 }\nmotor.gear_ratio = { start = 10, stop = 60, num = 1000 }\ntrajectory.omega = { start = 0.5, stop = 8.0, num = 1000 }\n",
    )
    .unwrap();
    let o = armsweep(&["expand", f.to_str().unwrap(), "--count"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "1000000000");
    // What the folder will look like over 400 array tasks.
    let o = armsweep(&["expand", f.to_str().unwrap(), "--layout", "400"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("15259 files part-00000.parquet ... part-15258.parquet, 65536 cases each"),
        "{text}"
    );
    assert!(text.contains("each with 38 or 39 parts"), "{text}");
}

#[test]
fn slurm_writes_an_array_script_that_runs_shards_and_a_finishing_job() {
    let d = common::fresh_dir("shards", "slurm");
    let f = study(&d);
    let out = d.join("out");
    let o = armsweep(&[
        "slurm",
        f.to_str().unwrap(),
        "--tasks",
        "8",
        "--out",
        out.to_str().unwrap(),
        "--cpus-per-task",
        "4",
        "--max-running",
        "3",
        "--time",
        "01:00:00",
        "--partition",
        "short",
        "--grace",
        "20",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("expected") && stdout.contains("per task"),
        "{stdout}"
    );
    assert!(
        stdout.contains("sbatch --parsable") && stdout.contains("--dependency=afterany:$jid"),
        "{stdout}"
    );
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"));
    // A time limit within the signal's lead time leaves a task no time: refused.
    let o = armsweep(&[
        "slurm",
        f.to_str().unwrap(),
        "--tasks",
        "1",
        "--out",
        d.join("w").to_str().unwrap(),
        "--time",
        "00:00:00",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("sent SIGTERM 90 s"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let array = std::fs::read_to_string(out.join("_slurm/array.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-7%3",
        "#SBATCH --requeue",
        "#SBATCH --signal=B:TERM@50",
        "#SBATCH --cpus-per-task=4",
        "#SBATCH --partition=short",
        "#SBATCH --time=01:00:00",
    ] {
        assert!(
            array.lines().any(|l| l == line),
            "missing `{line}` in\n{array}"
        );
    }
    let task = array.lines().find(|l| l.starts_with("exec ")).unwrap();
    for part in [
        "run",
        "--shard auto",
        "--resume",
        "--threads \"${SLURM_CPUS_PER_TASK:-1}\"",
        "--grace 20",
    ] {
        assert!(task.contains(part), "{task}");
    }
    let finish = std::fs::read_to_string(out.join("_slurm/finish.sbatch")).unwrap();
    assert!(
        finish.contains(" status ") && finish.contains(" report "),
        "{finish}"
    );
    // The scripts live under `_slurm`, which readers skip and `run` accepts.
    run(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(
        armsweep(&["status", out.to_str().unwrap()]).status.code(),
        Some(0)
    );
    let o = armsweep(&["slurm", f.to_str().unwrap(), "--tasks", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn status_takes_the_folders_of_shards_run_apart_together() {
    let d = common::fresh_dir("shards", "apart");
    let f = study(&d);
    let (a, b) = (d.join("a"), d.join("b"));
    run(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        a.to_str().unwrap(),
        "--shard",
        "0/2",
        "--quiet",
    ]);
    run(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
        "--shard",
        "1/2",
        "--quiet",
    ]);
    assert_eq!(
        armsweep(&["status", a.to_str().unwrap()]).status.code(),
        Some(1)
    );
    let o = armsweep(&["status", a.to_str().unwrap(), b.to_str().unwrap(), "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["cases_done"], 1280);
}

#[test]
fn status_summarises_many_shards_and_lists_them_on_request() {
    let d = common::fresh_dir("shards", "summary");
    let f = study(&d);
    let out = d.join("out");
    // 1,280 cases in 20 chunks of 64; shards 0 and 2 of 5 run, the rest not.
    for shard in ["0/5", "2/5"] {
        run(&[
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shard",
            shard,
            "--quiet",
        ]);
    }
    let o = armsweep(&["status", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "incomplete");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("5 shards: 2 complete, 0 in progress or stopped, 3 not started"),
        "{text}"
    );
    // Shards 1, 3, 4 own chunks k with k mod 5 in {1, 3, 4}: merged ranges.
    assert!(
        text.contains("missing chunks: 1, 3-4, 6, 8-9, 11, 13-14, 16, 18-19"),
        "{text}"
    );
    assert!(
        !text.contains("shard 1/5:"),
        "no line per shard by default: {text}"
    );
    let o = armsweep(&["status", out.to_str().unwrap(), "--shards"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for i in 0..5 {
        assert!(text.contains(&format!("shard {i}/5:")), "{text}");
    }
}
