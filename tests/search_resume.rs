//! Hardening, round 3 (issue 33): searches that end, resumes that end with
//! every case exactly once (or say why not), and `status` that checks what
//! `--resume` and the documented reader glob see.

mod common;
#[allow(unused_imports)]
use common::TableColumns;

use std::path::{Path, PathBuf};

use common::{armsweep, fresh_dir, rows_of, stderr, stdout};

/// Two cells (trajectory frequencies) × the motors' no-load bandwidth,
/// searched from 0.05 to 10,000 rad/s; `extra` goes in `[study]`.
fn search_study(name: &str, extra: &str) -> String {
    format!(
        "[study]\nname = \"{name}\"\n{extra}\n[base]\npayload_error = 0.1\nduration = 2.0\n[grid]\ntrajectory.omega = [0.8, 3.0]\n[search]\nsupply = \"motor.bandwidth\"\nrange = {{ min = 0.05, max = 10000.0, scale = \"log\" }}\nmetric = \"msqerr1\"\nthreshold = 1e-4\ntolerance = 0.2\ninitial = 6\n"
    )
}

fn write(dir: &Path, text: &str) -> PathBuf {
    let f = dir.join("study.toml");
    std::fs::write(&f, text).unwrap();
    f
}

/// `armsweep run STUDY --out OUT --quiet [--resume]`: (exit code, stderr).
fn run(study: &Path, out: &Path, resume: bool) -> (Option<i32>, String) {
    let mut args = vec![
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    if resume {
        args.push("--resume");
    }
    let o = armsweep(&args);
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    (o.status.code(), stderr(&o))
}

fn status(out: &Path) -> (Option<i32>, String) {
    let o = armsweep(&["status", out.to_str().unwrap()]);
    (o.status.code(), format!("{}{}", stdout(&o), stderr(&o)))
}

fn rounds(out: &Path) -> Vec<PathBuf> {
    let mut r: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    r.sort();
    r
}

fn parts(folder: &Path) -> Vec<PathBuf> {
    let mut p: Vec<PathBuf> = std::fs::read_dir(folder)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    p.sort();
    p
}

#[test]
fn a_where_filter_that_removes_fine_points_ends_within_the_rounds_bound() {
    let d = fresh_dir("search-resume", "where");
    // Removes a band of supply values in the middle of the range: the
    // bisection would ask for those points again and again.
    let text = search_study(
        "where_search",
        "where = [\"motor.bandwidth < 3 || motor.bandwidth > 300\"]",
    );
    let f = write(&d, &text);
    let out = d.join("out");
    let (code, err) = run(&f, &out, false);
    assert_eq!(code, Some(0), "{err}");
    let study = armsweep_study::load(&f).unwrap();
    let grid = study.search.as_ref().unwrap().grid;
    let made = rounds(&out);
    assert!(
        made.len() as u32 <= grid.rounds() + 1,
        "{} rounds for a bound of {}",
        made.len(),
        grid.rounds() + 1
    );
    // No row is a removed point, and the excluded points' edges are
    // bracketed: some rows lie just outside them.
    let rows = rows_of(&out);
    assert!(!rows.is_empty());
    let t = armsweep_report::ResultsTable::load(&out).unwrap();
    let supply = t.num("motor_bandwidth_j1").unwrap();
    assert!(supply.iter().all(|b| *b < 3.0 || *b > 300.0), "{supply:?}");
    assert!(supply.iter().any(|b| (2.0..3.0).contains(b)), "{supply:?}");
    assert!(
        supply.iter().any(|b| (300.0..450.0).contains(b)),
        "{supply:?}"
    );
    // A resume over the finished search runs nothing and changes nothing.
    let (code, err) = run(&f, &out, true);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(rows_of(&out), rows);
    assert_eq!(status(&out).0, Some(0), "{}", status(&out).1);
}

#[test]
fn a_study_edited_between_rounds_is_refused_at_the_finished_round() {
    let d = fresh_dir("search-resume", "edited");
    let f = write(&d, &search_study("edited_search", ""));
    let out = d.join("out");
    assert_eq!(run(&f, &out, false).0, Some(0));
    // As if killed after round 0: the later rounds and the record gone.
    for r in rounds(&out).into_iter().skip(1) {
        std::fs::remove_dir_all(r).unwrap();
    }
    std::fs::remove_file(out.join("_search.json")).unwrap();
    // The study changes meaning (a tighter threshold) before the resume.
    let edited = search_study("edited_search", "").replace("threshold = 1e-4", "threshold = 5e-5");
    std::fs::write(&f, edited).unwrap();
    let (code, err) = run(&f, &out, true);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("round-00") && err.contains("changed study file"),
        "{err}"
    );
    assert_eq!(
        rounds(&out).len(),
        1,
        "no round of the edited study was run"
    );
    // Without --resume the folder is named another version's, not "already
    // holding this study" (which would advise a --resume that is refused).
    let (code, err) = run(&f, &out, false);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("a different version of") && !err.contains("already holds"),
        "{err}"
    );
}

#[test]
fn a_deleted_or_flipped_part_of_a_finished_round_is_run_again_or_refused() {
    let d = fresh_dir("search-resume", "deleted");
    let f = write(&d, &search_study("deleted_search", ""));
    let out = d.join("out");
    assert_eq!(run(&f, &out, false).0, Some(0));
    let reference = rows_of(&out);

    // A part with flipped data bytes: refused by the resume as by status.
    let round0 = &rounds(&out)[0];
    let part = parts(round0)[0].clone();
    let good = std::fs::read(&part).unwrap();
    let mut bad = good.clone();
    bad[40] ^= 0xff;
    std::fs::write(&part, &bad).unwrap();
    assert_ne!(status(&out).0, Some(0));
    let (code, err) = run(&f, &out, true);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("checksum") && err.contains("delete it"),
        "{err}"
    );

    // Deleted as the message advises: the resume runs its cases again and
    // the search ends as the uninterrupted one, every case once.
    std::fs::remove_file(&part).unwrap();
    let (code, err) = run(&f, &out, true);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(rows_of(&out), reference);
    let (code, text) = status(&out);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("complete"), "{text}");

    // The same for a grid folder: a flipped part is refused on resume.
    let grid = d.join("grid.toml");
    std::fs::write(
        &grid,
        "[study]\nname = \"flipped_grid\"\n[base]\nduration = 0.2\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 200 }\n",
    )
    .unwrap();
    let gout = d.join("grid");
    assert_eq!(run(&grid, &gout, false).0, Some(0));
    let part = parts(&gout)[1].clone();
    let mut bad = std::fs::read(&part).unwrap();
    bad[40] ^= 0x01;
    std::fs::write(&part, &bad).unwrap();
    let (code, err) = run(&grid, &gout, true);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("part-00001.parquet") && err.contains("checksum"),
        "{err}"
    );
}

#[test]
fn status_of_a_search_sees_every_part_the_reader_glob_reads() {
    let d = fresh_dir("search-resume", "strays");
    let f = write(&d, &search_study("stray_search", ""));
    let out = d.join("out");
    assert_eq!(run(&f, &out, false).0, Some(0));
    assert_eq!(status(&out).0, Some(0));
    let round0 = rounds(&out)[0].clone();
    let part = parts(&round0)[0].clone();
    let copies = [
        out.join("round-00.bak"),
        out.join("_old").join("round-00"),
        out.join(".snapshot"),
    ];
    for c in &copies {
        std::fs::create_dir_all(c).unwrap();
        std::fs::copy(&part, c.join("part-00000.parquet")).unwrap();
        let (code, text) = status(&out);
        assert_eq!(code, Some(1), "{text}");
        let shown = c.strip_prefix(&out).unwrap().join("part-00000.parquet");
        assert!(
            text.contains(&format!("stray file {}", shown.display())),
            "{text}"
        );
        std::fs::remove_dir_all(c).unwrap();
    }
    std::fs::copy(&part, out.join("part-00000.parquet")).unwrap();
    let (code, text) = status(&out);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("stray file part-00000.parquet"), "{text}");
    std::fs::remove_file(out.join("part-00000.parquet")).unwrap();
    assert_eq!(status(&out).0, Some(0));
}

#[test]
fn status_and_resume_agree_on_an_edited_manifest() {
    let d = fresh_dir("search-resume", "manifest");
    let grid = d.join("grid.toml");
    std::fs::write(
        &grid,
        "[study]\nname = \"edited_manifest\"\n[base]\nduration = 0.2\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 100 }\n",
    )
    .unwrap();
    let out = d.join("out");
    assert_eq!(run(&grid, &out, false).0, Some(0));
    let manifest = out.join("_manifest.json");
    let good = std::fs::read_to_string(&manifest).unwrap();
    for (from, to) in [
        ("\"schema_version\": ", "\"schema_version\": 1"),
        ("\"total_cases\": 100", "\"total_cases\": 64"),
    ] {
        let edited = good.replacen(from, to, 1);
        assert_ne!(edited, good);
        std::fs::write(&manifest, &edited).unwrap();
        let (scode, stext) = status(&out);
        let (rcode, rtext) = run(&grid, &out, true);
        assert_eq!(rcode, Some(2), "{rtext}");
        assert_eq!(
            scode,
            Some(2),
            "status must refuse what --resume refuses: {stext}"
        );
        std::fs::write(&manifest, &good).unwrap();
    }
    assert_eq!(status(&out).0, Some(0));
}

/// Deletes every second part of a complete grid folder, as a killed run
/// leaves it (the manifest unfinished).
fn interrupt(out: &Path) {
    for p in parts(out).into_iter().step_by(2) {
        std::fs::remove_file(p).unwrap();
    }
}

#[test]
fn a_study_whose_urdf_or_catalogue_changed_is_not_resumed() {
    let d = fresh_dir("search-resume", "inputs");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let catalogue = d.join("motors.csv");
    std::fs::copy(root.join("motors/illustrative.csv"), &catalogue).unwrap();
    let arm = d.join("ur5.urdf");
    std::fs::copy(root.join("robots/ur5/ur5.urdf"), &arm).unwrap();
    let studies = [
        (
            "[study]\nname = \"catalogue_edit\"\n[base]\nduration = 0.3\nmotor.catalog = \"motors.csv\"\n[grid]\nmotor.model = [\"M-60\", \"M-120\", \"M-250\"]\nmotor.gear_ratio = { start = 10, stop = 60, num = 50 }\n",
            catalogue.clone(),
        ),
        (
            "[study]\nname = \"urdf_edit\"\n[base]\nrobot = \"ur5.urdf\"\nduration = 0.05\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 130 }\n",
            arm.clone(),
        ),
    ];
    for (text, input) in studies {
        let f = write(&d, text);
        let out = d.join(input.file_stem().unwrap());
        assert_eq!(run(&f, &out, false).0, Some(0));
        let manifest = std::fs::read_to_string(out.join("_manifest.json")).unwrap();
        assert!(manifest.contains("\"input_hashes\""), "{manifest}");
        interrupt(&out);
        let reference = std::fs::read(&input).unwrap();
        // One value of the file changes: a resistance, a link's mass.
        let edited = String::from_utf8(reference.clone())
            .unwrap()
            .replacen("M-60,3.0", "M-60,1.5", 1)
            .replacen("<mass value=\"3.7\"/>", "<mass value=\"3.9\"/>", 1);
        assert_ne!(edited.as_bytes(), reference.as_slice(), "the edit applies");
        std::fs::write(&input, &edited).unwrap();
        let before = parts(&out).len();
        let (code, err) = run(&f, &out, true);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("another version of")
                && err.contains(input.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
        assert_eq!(parts(&out).len(), before, "nothing ran");
        let (code, text) = status(&out);
        assert_eq!(code, Some(1), "{text}");
        assert!(text.contains("changed since the run read it"), "{text}");
        // Restored, the folder resumes and completes.
        std::fs::write(&input, &reference).unwrap();
        let (code, err) = run(&f, &out, true);
        assert_eq!(code, Some(0), "{err}");
        let (code, text) = status(&out);
        assert_eq!(code, Some(0), "{text}");
        assert!(!text.contains("changed since"), "{text}");
    }
}

#[test]
fn a_study_of_built_in_robots_keeps_the_hash_of_its_text() {
    let text = "[study]\nname = \"plain\"\n[grid]\npayload_error = [0.0, 0.1]\n";
    let s = armsweep_study::parse(Path::new("plain.toml"), text).unwrap();
    assert!(s.inputs.is_empty());
    let spaced = "# a comment\n[study]\nname   = \"plain\"\n[grid]\npayload_error = [0.0, 0.10]\n";
    let t = armsweep_study::parse(Path::new("plain.toml"), spaced).unwrap();
    assert_eq!(s.hash, t.hash, "comments and spelling do not count");
}

#[test]
fn a_search_whose_round_cannot_be_held_in_memory_is_refused_before_it_starts() {
    let d = fresh_dir("search-resume", "huge");
    // 20,000 × 20,000 cells of 2 coarse points: 8·10^8 coarse cases.
    let text = "[study]\nname = \"huge_search\"\nmax_cases = 1_000_000_000\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 20000 }\ntrajectory.omega = { start = 0.5, stop = 2.0, num = 20000 }\n[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1.0, max = 100.0, scale = \"log\" }\nmetric = \"msqerr1\"\nthreshold = 1e-4\ntolerance = 1000.0\ninitial = 2\n";
    let f = write(&d, text);
    let out = d.join("out");
    let (code, err) = run(&f, &out, false);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("coarse round alone has 800000000 cases"),
        "{err}"
    );
}

#[test]
fn a_shard_of_an_edited_study_does_not_join_the_other_shards() {
    let d = fresh_dir("search-resume", "shards");
    let f = write(&d, &search_study("sharded_search", ""));
    let out = d.join("out");
    let shard = |i: &str, resume: bool| {
        let mut args = vec![
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--shard",
            i,
        ];
        if resume {
            args.push("--resume");
        }
        let o = armsweep(&args);
        (o.status.code(), stderr(&o))
    };
    assert_eq!(shard("0/2", false).0, Some(0));
    std::fs::write(
        &f,
        search_study("sharded_search", "").replace("threshold = 1e-4", "threshold = 5e-5"),
    )
    .unwrap();
    for resume in [false, true] {
        let (code, err) = shard("1/2", resume);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("different version of"), "{err}");
    }
    assert!(
        !out.join("shard-0001-of-0002")
            .join("round-00")
            .join("_manifest.json")
            .exists(),
        "nothing of the edited study was written"
    );
}

#[test]
fn status_of_a_search_needs_every_round_its_record_counts_and_no_other() {
    let d = fresh_dir("search-resume", "rounds");
    let f = write(&d, &search_study("rounds_search", ""));
    let out = d.join("out");
    assert_eq!(run(&f, &out, false).0, Some(0));
    assert_eq!(status(&out).0, Some(0));
    let all = rounds(&out);
    assert!(all.len() >= 3, "{all:?}");
    let last = all.last().unwrap().clone();
    // A copy under a name armsweep does not write, a round past the last,
    // and a link to a round: each is read by the glob, none is the search's.
    let n = all.len();
    let copies = [out.join("round-000"), out.join(format!("round-{n:02}"))];
    for c in &copies {
        std::fs::create_dir_all(c).unwrap();
        for p in parts(&last) {
            std::fs::copy(&p, c.join(p.file_name().unwrap())).unwrap();
        }
        std::fs::copy(last.join("_manifest.json"), c.join("_manifest.json")).unwrap();
        let (code, text) = status(&out);
        assert_eq!(code, Some(1), "{}: {text}", c.display());
        assert!(text.contains("stray file"), "{text}");
        std::fs::remove_dir_all(c).unwrap();
    }
    let link = out.join("round-00-link");
    std::os::unix::fs::symlink(&all[0], &link).unwrap();
    let (code, text) = status(&out);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("symbolic link"), "{text}");
    std::fs::remove_file(&link).unwrap();
    assert_eq!(status(&out).0, Some(0));
    // The last round deleted: the record counts a round that is not there.
    std::fs::remove_dir_all(&last).unwrap();
    let (code, text) = status(&out);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("not finished"), "{text}");
    // --resume runs it again, and the search is whole.
    assert_eq!(run(&f, &out, true).0, Some(0));
    assert_eq!(status(&out).0, Some(0));
}
