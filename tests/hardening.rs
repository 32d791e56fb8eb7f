//! Hardening, round 2 (issue 19): hostile and unlucky input is refused with
//! exit code 2 and a message that names what is wrong, never a panic, a hang
//! or a script that runs something else.

mod common;

use std::path::{Path, PathBuf};

use common::{armsweep, stderr};

/// 1,280 short cases: 20 chunks of 64.
const STUDY: &str = "[study]\nname = \"hard\"\n[base]\nduration = 0.2\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 64 }\nmotor.gear_ratio = { start = 10, stop = 60, num = 20 }\n";

fn study(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `args`, expects exit code 2 and `needle` in the error.
fn refused(args: &[&str], needle: &str) {
    let o = armsweep(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert!(
        stderr(&o).contains(needle),
        "{args:?}: wanted `{needle}` in\n{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn slurm_refuses_control_characters_and_quotes_paths() {
    let d = common::fresh_dir("hardening", "slurm-inject");
    let f = study(&d, STUDY);
    let f = f.to_str().unwrap();
    let canary = d.join("pwned");
    let injected = format!("x\ntouch {}", canary.display());
    let out = d.join("out");
    let out = out.to_str().unwrap();
    for flag in ["--partition", "--account", "--mem"] {
        refused(
            &["slurm", f, "--tasks", "2", "--out", out, flag, &injected],
            "a newline is not allowed",
        );
        refused(
            &["slurm", f, "--tasks", "2", "--out", out, flag, "a b"],
            "a space is not allowed",
        );
    }
    let bad_out = format!("{}/a\ntouch {}", d.display(), canary.display());
    refused(
        &["slurm", f, "--tasks", "2", "--out", &bad_out],
        "a newline in a path",
    );
    refused(
        &["slurm", f, "--tasks", "2", "--out", out, "--time", "1\n:00"],
        "--time",
    );
    assert!(!Path::new(out).exists(), "nothing written after a refusal");
    // A folder with a space, quotes and a % survives into #SBATCH --output.
    let odd = d.join("o d'd\"%x");
    let o = armsweep(&["slurm", f, "--tasks", "2", "--out", odd.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let array = std::fs::read_to_string(odd.join("_slurm/array.sbatch")).unwrap();
    let expected = format!(
        "#SBATCH --output=\"{}/_slurm/task-%A_%a.out\"",
        odd.display()
            .to_string()
            .replace('"', "\\\"")
            .replace('%', "%%")
    );
    assert!(array.lines().any(|l| l == expected), "{expected}\n{array}");
    // No line of the header is anything but a comment or #SBATCH.
    for line in array.lines().skip(1).take_while(|l| !l.is_empty()) {
        assert!(line.starts_with('#'), "{line}");
    }
    assert!(!canary.exists());
}

#[test]
fn slurm_checks_its_numbers() {
    let d = common::fresh_dir("hardening", "slurm-args");
    let f = study(&d, STUDY);
    let f = f.to_str().unwrap();
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let base = ["slurm", f, "--out", out];
    let with = |extra: &[&'static str]| -> Vec<String> {
        base.iter()
            .map(|s| s.to_string())
            .chain(extra.iter().map(|s| s.to_string()))
            .collect()
    };
    let cases: &[(&[&str], &str)] = &[
        (&["--tasks", "64"], "has 20 chunks"),
        (&["--tasks", "2", "--max-running", "0"], "--max-running 0"),
        (&["--tasks", "2", "--time", "00:01:00"], "sent SIGTERM 90 s"),
        (
            &["--tasks", "2", "--grace", "18446744073709551615"],
            "--grace",
        ),
        (
            &["--tasks", "2", "--time", "99999999999999999:00:00"],
            "--time",
        ),
        (
            &["--tasks", "2", "--time", "5124095576030431:00:00"],
            "--time",
        ),
        (&["--tasks", "2", "--time", "01:75:00"], "below 60"),
        (
            &["--tasks", "2", "--cpus-per-task", "18446744073709551615"],
            "--cpus-per-task",
        ),
    ];
    for (extra, needle) in cases {
        let args = with(extra);
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        refused(&args, needle);
    }
    // The largest useful layout is accepted, with a finite estimate.
    let o = armsweep(
        &with(&["--tasks", "20", "--time", "2-00:00:00"])
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(!text.contains("inf") && !text.contains("NaN"), "{text}");
    let array = std::fs::read_to_string(Path::new(out).join("_slurm/array.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --time=2-00:00:00"), "{array}");
}

#[test]
fn an_idle_shard_says_it_has_nothing_to_do() {
    let d = common::fresh_dir("hardening", "idle-shard");
    let f = study(&d, STUDY);
    let out = d.join("out");
    let o = armsweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "30/64",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stderr(&o);
    assert!(text.contains("none of them this shard's"), "{text}");
    assert!(
        !text.contains("already done") && !text.contains("0 rows"),
        "{text}"
    );
}

/// 256 cases in 4 chunks of 64, quick to run.
const SMALL: &str = "[study]\nname = \"small\"\n[base]\nduration = 0.1\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 64 }\nmotor.gear_ratio = [10, 20, 30, 40]\n";
const SMALL_CASES: u64 = 256;

fn run_ok(args: &[&str]) {
    let o = armsweep(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
}

/// A complete small study's folder.
fn complete(d: &Path, name: &str) -> (PathBuf, PathBuf) {
    let f = study(d, SMALL);
    let out = d.join(name);
    run_ok(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    (f, out)
}

/// The case ids a dataset reader sees in `dir` (every file not starting
/// with `_` or `.`), or why it cannot read them.
fn reader_ids(dir: &Path) -> Result<Vec<u64>, String> {
    use arrow::array::AsArray;
    use arrow::datatypes::UInt64Type;
    let mut ids = Vec::new();
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            !n.starts_with('_') && !n.starts_with('.')
        })
        .map(|e| e.path())
        .collect();
    names.sort();
    for p in names {
        let f = std::fs::File::open(&p).map_err(|e| e.to_string())?;
        let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
            .and_then(|b| b.build())
            .map_err(|e| format!("{}: {e}", p.display()))?;
        for batch in reader {
            let batch = batch.map_err(|e| format!("{}: {e}", p.display()))?;
            let col = batch
                .column_by_name("case_id")
                .ok_or(format!("{}: no case_id", p.display()))?;
            let col = col.as_primitive::<UInt64Type>();
            ids.extend((0..col.len()).map(|i| col.value(i)));
        }
    }
    ids.sort();
    Ok(ids)
}

fn every_case_once(dir: &Path, total: u64) -> bool {
    reader_ids(dir).is_ok_and(|ids| ids == (0..total).collect::<Vec<_>>())
}

fn code(args: &[&str]) -> (Option<i32>, String) {
    let o = armsweep(args);
    (
        o.status.code(),
        stderr(&o) + &String::from_utf8_lossy(&o.stdout),
    )
}

#[test]
fn parts_prove_what_they_are_on_resume_and_in_status() {
    let d = common::fresh_dir("hardening", "parts");
    let (f, out) = complete(&d, "out");
    let f = f.to_str().unwrap();
    let o = out.to_str().unwrap();
    let part = |k: u64| out.join(format!("part-{k:05}.parquet"));
    assert_eq!(code(&["status", o]).0, Some(0));
    let pristine: Vec<(PathBuf, Vec<u8>)> = (0..4)
        .map(|k| (part(k), std::fs::read(part(k)).unwrap()))
        .collect();
    let restore = || {
        for e in std::fs::read_dir(&out).unwrap().flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with("part-") || n == "notes.txt" {
                std::fs::remove_file(e.path()).unwrap();
            }
        }
        for (p, b) in &pristine {
            std::fs::write(p, b).unwrap();
        }
    };
    // A part copied in under another chunk's name.
    std::fs::copy(part(0), part(2)).unwrap();
    let (c, text) = code(&["run", f, "--out", o, "--resume"]);
    assert_eq!(c, Some(2), "{text}");
    assert!(
        text.contains("part-00002.parquet") && text.contains("chunk 0"),
        "{text}"
    );
    assert_eq!(code(&["status", o]).0, Some(1));
    restore();
    // An extra part beyond the study, and two files for one chunk.
    for extra in ["part-00099.parquet", "part-0000.parquet"] {
        std::fs::copy(part(0), out.join(extra)).unwrap();
        let (c, text) = code(&["run", f, "--out", o, "--resume"]);
        assert_eq!(c, Some(2), "{extra}: {text}");
        assert!(text.contains(extra), "{text}");
        let (c, text) = code(&["status", o]);
        assert_eq!(c, Some(1), "{extra}: {text}");
        assert!(out.join(extra).exists(), "nothing is silently deleted");
        restore();
    }
    // A truncated part and an empty one: refused, naming the file and what to do.
    for len in [0usize, 100] {
        std::fs::write(part(1), &pristine[1].1[..len]).unwrap();
        let (c, text) = code(&["run", f, "--out", o, "--resume"]);
        assert_eq!(c, Some(2), "{text}");
        assert!(
            text.contains("part-00001.parquet") && text.contains("delete it"),
            "{text}"
        );
        assert_eq!(code(&["status", o]).0, Some(1));
        restore();
    }
    // Bytes flipped inside a data page: the full status finds it.
    let mut bytes = pristine[3].1.clone();
    for b in &mut bytes[200..260] {
        *b ^= 0x5a;
    }
    std::fs::write(part(3), &bytes).unwrap();
    let (c, text) = code(&["status", o]);
    assert_eq!(c, Some(1), "{text}");
    assert!(
        text.contains("part-00003.parquet") && text.contains("corrupted"),
        "{text}"
    );
    restore();
    // A file readers would take for data.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    assert_eq!(code(&["status", o]).0, Some(1));
    assert_eq!(code(&["run", f, "--out", o, "--resume"]).0, Some(2));
    restore();
    assert_eq!(code(&["status", o]).0, Some(0));
    // A tampered manifest.
    let m = out.join("_manifest.json");
    let text = std::fs::read_to_string(&m).unwrap();
    std::fs::write(&m, text.replace("\"chunk_size\": 64", "\"chunk_size\": 1")).unwrap();
    let (c, msg) = code(&["run", f, "--out", o, "--resume"]);
    assert_eq!(c, Some(2), "{msg}");
    assert!(
        msg.contains("_manifest.json") && msg.contains("edited"),
        "{msg}"
    );
    assert_eq!(code(&["status", o]).0, Some(2));
    std::fs::write(&m, text.replace("\"chunk_size\": 64", "\"chunk_size\": 0")).unwrap();
    assert_eq!(code(&["run", f, "--out", o, "--resume"]).0, Some(2));
    std::fs::write(
        &m,
        text.replace("\"total_cases\": 256", "\"total_cases\": 100000000000"),
    )
    .unwrap();
    assert_eq!(code(&["status", o]).0, Some(2));
    std::fs::write(&m, &text).unwrap();
    assert_eq!(code(&["status", o]).0, Some(0));
}

#[test]
fn folders_armsweep_did_not_write_are_left_alone() {
    let d = common::fresh_dir("hardening", "foreign");
    let f = study(&d, SMALL);
    let f = f.to_str().unwrap();
    let theirs = d.join("theirs");
    std::fs::create_dir_all(&theirs).unwrap();
    std::fs::write(theirs.join("part-0001-spark.snappy.parquet"), "spark").unwrap();
    let o = theirs.to_str().unwrap();
    for extra in [&["--resume"][..], &["--force"][..], &[][..]] {
        let mut args = vec!["run", f, "--out", o];
        args.extend_from_slice(extra);
        let (c, text) = code(&args);
        assert_eq!(c, Some(2), "{extra:?}: {text}");
        assert!(text.contains("part-0001-spark.snappy.parquet"), "{text}");
    }
    assert!(theirs.join("part-0001-spark.snappy.parquet").exists());
    assert!(
        !theirs.join("_manifest.json").exists(),
        "no manifest written"
    );
    // --force on armsweep's own folder with a foreign file in it: refused, nothing deleted.
    let (_, out) = complete(&d, "ours");
    std::fs::write(out.join("part-0001-spark.snappy.parquet"), "spark").unwrap();
    let (c, text) = code(&["run", f, "--out", out.to_str().unwrap(), "--force"]);
    assert_eq!(c, Some(2), "{text}");
    assert!(
        out.join("part-00000.parquet").exists()
            && out.join("part-0001-spark.snappy.parquet").exists()
    );
}

#[test]
fn a_folder_keeps_its_layout_and_copies_do_not_count_twice() {
    let d = common::fresh_dir("hardening", "layout");
    let (f, whole) = complete(&d, "whole");
    let f = f.to_str().unwrap();
    let w = whole.to_str().unwrap();
    let (c, text) = code(&["run", f, "--out", w, "--shard", "1/4", "--resume"]);
    assert_eq!(c, Some(2), "{text}");
    assert!(text.contains("split"), "{text}");
    let split = d.join("split");
    let s = split.to_str().unwrap();
    run_ok(&["run", f, "--out", s, "--shard", "0/2", "--quiet"]);
    let (c, text) = code(&["run", f, "--out", s, "--resume"]);
    assert_eq!(c, Some(2), "{text}");
    // Two complete copies of one study are not one complete study.
    let copy = d.join("copy");
    run_ok(&["run", f, "--out", copy.to_str().unwrap(), "--quiet"]);
    let (c, text) = code(&["status", w, copy.to_str().unwrap()]);
    assert_eq!(c, Some(1), "{text}");
    assert!(text.contains("also in"), "{text}");
}

#[test]
fn two_runs_of_one_folder_do_not_both_run() {
    let d = common::fresh_dir("hardening", "lock");
    // Long enough to overlap: 1,280 cases of 1 s.
    let f = study(
        &d,
        &SMALL
            .replace("num = 64", "num = 320")
            .replace("duration = 0.1", "duration = 1.0"),
    );
    let out = d.join("out");
    let mut first = std::process::Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
        ])
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !out.join("_manifest.json").exists() && t0.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    for extra in [&[][..], &["--resume"][..], &["--force"][..]] {
        let mut args = vec!["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (c, text) = code(&args);
        assert_eq!(c, Some(2), "{extra:?}: {text}");
        assert!(
            text.contains("in use") && text.contains(&format!("pid {}", first.id())),
            "{text}"
        );
    }
    assert!(first.wait().unwrap().success());
    assert_eq!(code(&["status", out.to_str().unwrap()]).0, Some(0));
    assert!(every_case_once(&out, 1280));
}

#[test]
fn outputs_stay_out_of_the_results_folder() {
    let d = common::fresh_dir("hardening", "outputs");
    let (_, out) = complete(&d, "out");
    let o = out.to_str().unwrap();
    let inside = |name: &str| out.join(name).to_str().unwrap().to_string();
    let m = [
        "match",
        o,
        "--demand",
        "payload_error",
        "--supply",
        "motor.gear_ratio",
        "--metric",
        "msqerr1",
        "--threshold",
        "1",
    ];
    for (extra, flag) in [
        (vec!["--out".to_string(), inside("bands.parquet")], "--out"),
        (vec!["--figure".to_string(), inside("x")], "--figure"),
    ] {
        let mut args: Vec<String> = m.iter().map(|s| s.to_string()).collect();
        args.extend(extra);
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        refused(&args, flag);
    }
    refused(&["report", o, "--out", o], "inside the results folder");
    refused(
        &["report", o, "--out", &inside("figs")],
        "inside the results folder",
    );
    // `_` names are skipped by readers: allowed. A demand holding 0 does not panic.
    let mut args: Vec<String> = m.iter().map(|s| s.to_string()).collect();
    args.extend([
        "--out".to_string(),
        inside("_bands.csv"),
        "--figure".to_string(),
        inside("_b"),
    ]);
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    run_ok(&args);
    run_ok(&["report", o, "--out", &inside("_figs")]);
    assert_eq!(code(&["status", o]).0, Some(0));
    assert!(every_case_once(&out, SMALL_CASES));
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    /// One thing done to a complete folder.
    #[derive(Clone, Debug)]
    enum Damage {
        Delete(u64),
        Truncate(u64, usize),
        CopyOver(u64, u64),
        Duplicate(u64),
        Beyond(u64),
        Foreign,
        Temporary(u64),
        ManifestField(&'static str, u64),
        DeleteManifest,
    }

    fn damage() -> impl Strategy<Value = Damage> {
        prop_oneof![
            (0u64..4).prop_map(Damage::Delete),
            (0u64..4, 0usize..3000).prop_map(|(k, n)| Damage::Truncate(k, n)),
            (0u64..4, 0u64..4).prop_map(|(a, b)| Damage::CopyOver(a, b)),
            (0u64..4).prop_map(Damage::Duplicate),
            (4u64..100).prop_map(Damage::Beyond),
            Just(Damage::Foreign),
            (0u64..4).prop_map(Damage::Temporary),
            (
                prop_oneof![Just("chunk_size"), Just("total_cases")],
                0u64..1000
            )
                .prop_map(|(f, v)| Damage::ManifestField(f, v)),
            Just(Damage::DeleteManifest),
        ]
    }

    fn apply(out: &Path, d: &Damage) {
        let part = |k: u64| out.join(format!("part-{k:05}.parquet"));
        match *d {
            Damage::Delete(k) => {
                let _ = std::fs::remove_file(part(k));
            }
            Damage::Truncate(k, n) => {
                if let Ok(b) = std::fs::read(part(k)) {
                    std::fs::write(part(k), &b[..n.min(b.len())]).unwrap();
                }
            }
            Damage::CopyOver(a, b) => {
                let _ = std::fs::copy(part(a), part(b));
            }
            Damage::Duplicate(k) => {
                let _ = std::fs::copy(part(k), out.join(format!("part-{k:04}.parquet")));
            }
            Damage::Beyond(k) => {
                let _ = std::fs::copy(part(0), part(k));
            }
            Damage::Foreign => std::fs::write(out.join("stray.parquet"), "x").unwrap(),
            Damage::Temporary(k) => {
                std::fs::write(out.join(format!(".part-{k:05}.parquet.tmp-1-2")), "x").unwrap()
            }
            Damage::ManifestField(field, v) => {
                let m = out.join("_manifest.json");
                let text = std::fs::read_to_string(&m).unwrap_or_default();
                let mut json: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
                if let Some(o) = json.as_object_mut() {
                    o.insert(field.to_string(), v.into());
                }
                std::fs::write(&m, json.to_string()).unwrap();
            }
            Damage::DeleteManifest => {
                let _ = std::fs::remove_file(out.join("_manifest.json"));
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        /// Whatever was done to the folder: `status` exits 0 only when readers
        /// see every case exactly once, and `--resume` completes with every case
        /// exactly once or refuses with exit 2.
        #[test]
        fn damaged_folders_are_refused_or_repaired(damages in proptest::collection::vec(damage(), 1..4), seed in 0u32..1_000_000) {
            let d = common::fresh_dir("hardening", &format!("fuzz-{seed}"));
            let (f, out) = complete(&d, "out");
            for x in &damages {
                apply(&out, x);
            }
            let o = out.to_str().unwrap();
            let (c, text) = code(&["status", o]);
            if c == Some(0) {
                prop_assert!(every_case_once(&out, SMALL_CASES), "{damages:?}: status 0 but {:?}\n{text}", reader_ids(&out).map(|v| v.len()));
            }
            let (c, text) = code(&["run", f.to_str().unwrap(), "--out", o, "--resume", "--quiet"]);
            prop_assert!(c == Some(0) || c == Some(2), "{damages:?}: exit {c:?}\n{text}");
            prop_assert!(!text.contains("panicked"), "{text}");
            if c == Some(0) {
                prop_assert!(every_case_once(&out, SMALL_CASES), "{damages:?}: resumed but {:?}", reader_ids(&out).map(|v| v.len()));
                prop_assert_eq!(code(&["status", o]).0, Some(0));
            }
            let _ = std::fs::remove_dir_all(&d);
        }
    }
}

const MOTORS2: &str = "[motors]\nra = [1.0, 1.5]\nla = 2e-3\nki = [0.25, 0.15]\nkb = [0.25, 0.15]\njm = [2e-4, 1e-4]\nbm = [1e-4, 5e-5]\ngear_ratio = 30\nvmax = 48\n";

/// Loads a study text with `expand --count`; (exit code, stderr).
fn load_study(d: &Path, text: &str) -> (Option<i32>, String) {
    let f = study(d, text);
    let o = armsweep(&["expand", f.to_str().unwrap(), "--count"]);
    (o.status.code(), stderr(&o))
}

/// The study at `text` is refused at `line` with `needle` in the message.
fn refused_at(d: &Path, text: &str, line: usize, needle: &str) {
    let (c, e) = load_study(d, text);
    assert_eq!(c, Some(2), "{text}\n{e}");
    assert!(
        e.contains(&format!("study.toml:{line}:")),
        "wanted line {line}: {e}"
    );
    assert!(e.contains(needle), "wanted `{needle}`: {e}");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn work_without_bound_is_refused_before_it_starts() {
    let d = common::fresh_dir("hardening", "bound");
    let t0 = std::time::Instant::now();
    refused(
        &["simulate", "--set", "control.prediction_step=1e-12"],
        "control.prediction_step",
    );
    refused_at(
        &d,
        "[study]\nname = \"s\"\n[base]\npayload_error = 0.1\ncontrol.prediction_step = 1e-12\n",
        5,
        "prediction RK4 steps",
    );
    refused_at(&d, "[study]\nname = \"s\"\n[sample]\ncount = 100000000\npayload_error = { min = 0, max = 1 }\n", 4, "max_cases");
    refused_at(&d, "[study]\nname = \"s\"\n[sample]\ncount = 9223372036854775807\npayload_error = { min = 0, max = 1 }\n", 4, "max_cases");
    let long = vec!["payload_error"; 5_000].join(" + ");
    refused_at(
        &d,
        &format!(
            "[study]\nname = \"s\"\nwhere = [\"{long} < 1\"]\n[grid]\npayload_error = [0.1]\n"
        ),
        3,
        "characters",
    );
    let deep = format!("{}1{}", "(".repeat(100), ")".repeat(100));
    refused_at(
        &d,
        &format!("[study]\nname = \"s\"\n[derive]\npayload_error = \"{deep}\"\n"),
        4,
        "deep",
    );
    assert!(t0.elapsed().as_secs() < 20, "refused quickly");
}

#[test]
fn a_long_trace_streams_to_its_file() {
    let d = common::fresh_dir("hardening", "trace");
    for ext in ["csv", "parquet"] {
        let p = d.join(format!("t.{ext}"));
        let o = armsweep(&[
            "simulate",
            "--set",
            "duration=40",
            "--trace",
            p.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("40001 rows"));
        if ext == "csv" {
            let text = std::fs::read_to_string(&p).unwrap();
            assert_eq!(text.lines().count(), 40_002, "one header, every step");
            assert_eq!(text.lines().filter(|l| l.starts_with("t,")).count(), 1);
            assert!(
                text.lines().last().unwrap().starts_with("40,"),
                "the last step is t = 40"
            );
        } else {
            let f = std::fs::File::open(&p).unwrap();
            let r = parquet::file::serialized_reader::SerializedFileReader::new(f).unwrap();
            use parquet::file::reader::FileReader;
            assert_eq!(r.metadata().file_metadata().num_rows(), 40_001);
        }
    }
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left.len(), 2, "no temporary left: {left:?}");
}

#[test]
fn what_cannot_run_is_refused_without_a_panic() {
    let d = common::fresh_dir("hardening", "panics");
    // match over a demand holding 0 (payload_error) and over case_id.
    let (_, out) = complete(&d, "out");
    for demand in ["payload_error", "case_id"] {
        let o = armsweep(&[
            "match",
            out.to_str().unwrap(),
            "--demand",
            demand,
            "--supply",
            "motor.gear_ratio",
            "--metric",
            "msqerr1",
            "--threshold",
            "1",
            "--figure",
            out.join("_f").to_str().unwrap(),
        ]);
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    // A zero-length link on a tip move.
    let robot = format!("[study]\nname = \"s\"\n[robot]\nname = \"z\"\nkind = \"planar\"\nlinks = [\n  {{ length = 0.5, mass = 6.0, com = 0.25, inertia = 0.125 }},\n  {{ length = 0.0, mass = 3.0, com = 0.0, inertia = 0.04 }},\n]\n{MOTORS2}[base]\ntrajectory.kind = \"tip\"\n");
    let (c, e) = load_study(&d, &robot);
    assert_eq!(c, Some(2), "{e}");
    assert!(e.contains("link 2 has length 0"), "{e}");
    // A full stdout is an I/O failure, reported.
    for args in [
        &["params"][..],
        &["simulate", "--json"][..],
        &["schema"][..],
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_armsweep"))
            .args(args)
            .stdout(std::fs::File::create("/dev/full").unwrap())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(
            stderr(&o).contains("cannot write to standard output"),
            "{}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"));
    }
    let f = study(&d, SMALL);
    let f = f.to_str().unwrap();
    for threads in ["100000", "4294967296"] {
        refused(
            &[
                "run",
                f,
                "--out",
                d.join("t").to_str().unwrap(),
                "--threads",
                threads,
            ],
            "--threads",
        );
    }
    refused(
        &["run", f, "--out", "/proc/armsweep-cannot-be-here"],
        "cannot write results there",
    );
    let long_name = format!("[study]\nname = \"{}\"\n", "a".repeat(100_000));
    let (c, e) = load_study(&d, &long_name);
    assert_eq!(c, Some(2), "{e}");
}

#[test]
fn input_that_should_be_refused_is_refused_at_its_line() {
    let d = common::fresh_dir("hardening", "input");
    refused_at(
        &d,
        "[study]\nname = \"s\"\n[base]\ncontrol.period = 0.05\n\"control.period\" = 0.025\n",
        5,
        "set twice",
    );
    refused_at(
        &d,
        "[study]\nname = \"s\"\n[base]\nrobot.payload = { a = 1 }\n",
        4,
        "`robot.payload`",
    );
    refused_at(&d, "[study]\nname = \"s\"\n[grid]\npayload_error = { start = 1e16, stop = 1.0000000000000002e16, step = 1 }\n", 4, "repeats the value");
    refused_at(
        &d,
        "[study]\nname = \"s\"\n[grid]\nmotor.gear_ratio = [20, 30, 20]\n",
        4,
        "repeats the value",
    );
    // The key at fault, at its own line.
    refused_at(
        &d,
        "[study]\nname = \"s\"\n[base]\nrobot = \"planar3r\"\ntrajectory.kind = \"tip\"\n[grid]\nmotor.bandwidth = [100, 200]\ntrajectory.tip_radius = [5.0, 0.5]\n",
        8,
        "trajectory.tip_radius",
    );
    refused_at(
        &d,
        "[study]\nname = \"s\"\n[base]\nduration = 1e9\n[grid]\npayload_error = [0, 0.1]\n",
        4,
        "duration",
    );
    // The reach boundary is excluded, and said so.
    let (c, e) = load_study(&d, "[study]\nname = \"s\"\n[base]\nrobot = \"planar3r\"\ntrajectory.kind = \"tip\"\ntrajectory.tip_radius = 0.9\n");
    assert_eq!(c, Some(2));
    assert!(
        e.contains("strictly between") || e.contains("singular"),
        "{e}"
    );
    // Physically impossible DH inertias, naming the link.
    for (inertia, why) in [
        (
            "[[0.01, 0.02, 0], [0.02, 0.01, 0], [0, 0, 0.01]]",
            "negative",
        ),
        ("[0.01, 0.01, 0.5]", "triangle"),
    ] {
        let text = format!("[study]\nname = \"s\"\n[robot]\nname = \"d\"\nkind = \"dh_standard\"\nlinks = [\n  {{ a = 0.4, alpha = 0.0, d = 0.0, mass = 3.0, com = [-0.2, 0, 0], inertia = [0.01, 0.05, 0.05] }},\n  {{ a = 0.3, alpha = 0.0, d = 0.0, mass = 2.0, com = [-0.15, 0, 0], inertia = {inertia} }},\n]\n{MOTORS2}");
        let (c, e) = load_study(&d, &text);
        assert_eq!(c, Some(2), "{e}");
        assert!(e.contains("link 2") && e.contains(why), "{e}");
    }
}

#[test]
fn signals_early_or_doubled_still_stop_cleanly() {
    use std::process::{Command, Stdio};
    let d = common::fresh_dir("hardening", "signals");
    let f = study(&d, &SMALL.replace("num = 64", "num = 640"));
    let out = d.join("out");
    let start = || {
        Command::new(env!("CARGO_BIN_EXE_armsweep"))
            .args([
                "run",
                f.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--threads",
                "1",
                "--grace",
                "30",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let signal = |pid: u32, sig: &str| {
        Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .unwrap();
    };
    // SIGTERM in the first milliseconds.
    let child = start();
    std::thread::sleep(std::time::Duration::from_millis(30));
    signal(child.id(), "-TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(75),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Two SIGINTs 50 ms apart are one: the chunks in flight finish.
    let _ = std::fs::remove_dir_all(&out);
    let child = start();
    let t0 = std::time::Instant::now();
    while !out.join("part-00000.parquet").exists() && t0.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    signal(child.id(), "-INT");
    std::thread::sleep(std::time::Duration::from_millis(50));
    signal(child.id(), "-INT");
    let o = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(75), "{text}");
    assert!(!text.contains("interrupted (second signal)"), "{text}");
    run_ok(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]);
    assert!(every_case_once(&out, 2560));
}
