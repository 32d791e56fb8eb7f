//! `[search]`: band edges by bisection (docs/paper.md, "Band search").
//! A search against a fine grid of the same cells, censored bands, cells
//! with nothing passing, edges that are failure-reason changes, resume
//! after an interruption between and within rounds, shards, `match`
//! without flags, `expand`, `status`, and the refusals.

mod common;
#[allow(unused_imports)]
use common::TableColumns;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use armsweep_report::frontier::{bands, BandRow, MatchSpec};
use armsweep_report::ResultsTable;
use armsweep_study::{Progress, RunOptions, Shard, StatusCounts};
use common::{armsweep, fresh_dir, rows_of, stderr, stdout};

/// Cells: gear ratio 10 and 20 × three trajectory frequencies, with a 10 %
/// payload error; each cell's supply, the motors' no-load bandwidth, from
/// 0.05 to 10,000 rad/s. The fast path (7 rad/s) passes nowhere: at gear
/// ratio 10 every motor saturates, at ratio 20 light rotors saturate and
/// heavy ones miss the threshold (the edge between is a reason change).
/// At ratio 20 the slow paths' bands run to the top of the range
/// (censored).
const CELLS: &str = "[base]\npayload_error = 0.1\n[grid]\nmotor.gear_ratio = [10, 20]\ntrajectory.omega = [0.8, 3.0, 7.0]\n";
const CRITERION: &str = "metric = \"msqerr1\"\nthreshold = 1e-4\n";

fn search_study(name: &str, extra: &str) -> String {
    format!(
        "[study]\nname = \"{name}\"\n{CELLS}[search]\nsupply = \"motor.bandwidth\"\nrange = {{ min = 0.05, max = 10000.0, scale = \"log\" }}\n{CRITERION}tolerance = 0.05\ninitial = 8\n{extra}[derive]\n\"control.prediction_step\" = \"control.period / 10\"\n"
    )
}

fn options(out: &Path) -> RunOptions {
    RunOptions {
        out_dir: out.to_path_buf(),
        threads: 2,
        resume: false,
        force: false,
        calibrate: false,
        shard: Shard::WHOLE,
        stop: None,
    }
}

fn run(text: &str, dir: &Path, opts: &RunOptions) -> armsweep_study::RunSummary {
    let study = armsweep_study::parse(&dir.join("study.toml"), text).unwrap();
    armsweep_study::run(&study, opts, &armsweep_study::Silent).unwrap()
}

/// The bands of a folder, as `match` computes them, by (gear ratio, omega).
fn bands_of(dir: &Path, supply: &str) -> BTreeMap<(String, String), BandRow> {
    let t = ResultsTable::load(dir).unwrap();
    let spec = MatchSpec {
        demand: "trajectory_omega".into(),
        supply: supply.into(),
        metric: "msqerr1".into(),
        threshold: 1e-4,
        by: vec!["motor_gear_ratio_j1".into()],
        allow_saturation: false,
        require: vec![],
    };
    bands(&t, &spec)
        .unwrap()
        .into_iter()
        .map(|r| ((r.group[0].clone(), format!("{}", r.demand)), r))
        .collect()
}

#[test]
fn a_search_finds_the_fine_grids_edges_with_a_fraction_of_its_cases() {
    let d = fresh_dir("search", "fine");
    let text = search_study("fine_search", "");
    let search = d.join("search");
    let summary = run(&text, &d, &options(&search));
    // The fine grid of the same cells: 200 log-spaced bandwidths (a
    // spacing of 6.3 %), every other parameter as in the search.
    let grid_text = format!(
        "[study]\nname = \"fine_grid\"\n{CELLS}motor.bandwidth = {{ start = 0.05, stop = 10000.0, num = 200, scale = \"log\" }}\n[derive]\n\"control.prediction_step\" = \"control.period / 10\"\n"
    );
    let grid = d.join("grid");
    let grid_summary = run(&grid_text, &d, &options(&grid));
    assert_eq!(grid_summary.rows, 1200);
    assert!(
        summary.rows * 4 <= grid_summary.rows,
        "the search took {} cases, the fine grid {}",
        summary.rows,
        grid_summary.rows
    );
    let study = armsweep_study::parse(&d.join("s.toml"), &text).unwrap();
    let g = study.search.as_ref().unwrap().grid;
    assert!(summary.rows <= 6 * g.max_cases(2) + 6 * 2 * u64::from(g.rounds()));

    let found = bands_of(&search, "motor_bandwidth_j1");
    let fine = bands_of(&grid, "motor_bandwidth_j1");
    assert_eq!(found.len(), 6);
    let (tolerance, spacing) = (0.05f64, (2e5f64).powf(1.0 / 199.0) - 1.0);
    let slack = (1.0 + tolerance).ln() + (1.0 + spacing).ln() + 1e-9;
    let mut compared = 0;
    let mut censored = 0;
    let mut none = 0;
    for (key, f) in &fine {
        let s = &found[key];
        match (&f.band, &s.band) {
            (None, None) => none += 1,
            (Some(fb), Some(sb)) if f.intervals.len() == 1 && s.intervals.len() == 1 => {
                assert_eq!(fb.low_censored, sb.low_censored, "{key:?}");
                assert_eq!(fb.high_censored, sb.high_censored, "{key:?}");
                for (edge, a, b, cens) in [
                    ("low", fb.low, sb.low, sb.low_censored),
                    ("high", fb.high, sb.high, sb.high_censored),
                ] {
                    if cens {
                        censored += 1;
                        continue;
                    }
                    assert!(
                        (a.ln() - b.ln()).abs() <= slack,
                        "{key:?} {edge} edge: fine grid {a}, search {b}"
                    );
                    compared += 1;
                }
                // Each uncensored bracket is within the tolerance.
                for w in [sb.low_bracket(), sb.high_bracket()].into_iter().flatten() {
                    assert!(w <= tolerance + 1e-12, "{key:?}: bracket {w}");
                }
            }
            (fb, sb) => panic!("{key:?}: fine grid {fb:?}, search {sb:?}"),
        }
    }
    assert!(compared >= 4, "{compared} edges compared");
    assert!(censored >= 1, "a band censored at the range's end");
    assert!(none >= 1, "a cell where nothing passes");
    // Where nothing passes, the search still bisects a change of failure
    // reason (saturation to the metric) to the tolerance.
    let mut reason_changes = 0;
    for row in found.values().filter(|r| r.band.is_none()) {
        for w in row.cells.windows(2) {
            if w[0].outcome != w[1].outcome {
                let (a, b) = (w[0].supply, w[1].supply);
                assert!(
                    b / a <= 1.0 + tolerance + 1e-12,
                    "reason change bracketed: {a}..{b}"
                );
                reason_changes += 1;
            }
        }
    }
    assert!(
        reason_changes >= 1,
        "an edge that is a failure-reason change"
    );
    // Every row says its round; the coarse round is 6 cells × 8 points.
    let t = ResultsTable::load(&search).unwrap();
    let rounds = t.num("search_round").unwrap();
    assert_eq!(rounds.iter().filter(|r| **r == 0.0).count(), 48);
    assert!(rounds.iter().all(|r| r.is_finite()));
    assert!(t.incomplete.is_none());
    let grid_t = ResultsTable::load(&grid).unwrap();
    assert!(grid_t
        .num("search_round")
        .unwrap()
        .iter()
        .all(|r| r.is_nan()));
}

/// Stops the run after `after` cases.
struct StopAfter {
    after: u64,
    stop: Arc<AtomicBool>,
}

impl Progress for StopAfter {
    fn case_done(&self, done: u64, _: StatusCounts) {
        if done >= self.after {
            self.stop.store(true, Ordering::SeqCst);
        }
    }
}

#[test]
fn an_interrupted_search_resumes_without_repeating_a_case_and_shards_union_to_one_run() {
    let d = fresh_dir("search", "resume");
    let text = search_study("resume_search", "");
    let study = armsweep_study::parse(&d.join("study.toml"), &text).unwrap();
    let whole = d.join("whole");
    let first = run(&text, &d, &options(&whole));
    let reference = rows_of(&whole);
    assert_eq!(reference.len() as u64, first.rows);

    // Interrupted inside the coarse round, then (each time a round
    // finishes) between rounds; every resume runs only what is missing.
    let out = d.join("interrupted");
    let stop = Arc::new(AtomicBool::new(false));
    let mut opts = RunOptions {
        stop: Some(stop.clone()),
        threads: 1,
        ..options(&out)
    };
    let mut ran = 0;
    let mut attempts = 0;
    loop {
        stop.store(false, Ordering::SeqCst);
        let s = armsweep_study::run(
            &study,
            &opts,
            &StopAfter {
                after: 1,
                stop: stop.clone(),
            },
        )
        .unwrap();
        ran += s.ran;
        attempts += 1;
        opts.resume = true;
        if !s.interrupted {
            break;
        }
        assert!(
            ResultsTable::load(&out).unwrap().incomplete.is_some(),
            "an interrupted search reads as incomplete"
        );
        assert!(attempts < 200, "the search does not progress");
    }
    assert!(attempts > 3, "interrupted in several rounds ({attempts})");
    assert_eq!(ran, first.rows, "no case ran twice");
    assert_eq!(rows_of(&out), reference);

    // Shards own whole cells; their union is the single run, row for row.
    let sharded = d.join("sharded");
    for index in 0..3 {
        let opts = RunOptions {
            shard: Shard { index, count: 3 },
            ..options(&sharded)
        };
        assert!(!run(&text, &d, &opts).interrupted);
    }
    assert!(sharded.join("shard-0002-of-0003/round-00").is_dir());
    assert_eq!(rows_of(&sharded), reference);
    let o = armsweep(&["status", sharded.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("3 of 3 shards finished"),
        "{}",
        stdout(&o)
    );

    // A finished search is not rerun without --resume, and resumes as a no-op.
    let again = armsweep_study::run(&study, &options(&whole), &armsweep_study::Silent);
    assert!(matches!(
        again,
        Err(armsweep_study::RunError::AlreadyThere { .. })
    ));
    let resumed = run(
        &text,
        &d,
        &RunOptions {
            resume: true,
            ..options(&whole)
        },
    );
    assert_eq!(resumed.ran, 0);
    assert_eq!(rows_of(&whole), reference);
}

#[test]
fn match_expand_and_status_read_the_search_from_the_study() {
    let d = fresh_dir("search", "cli");
    let study = d.join("study.toml");
    let out = d.join("out");
    std::fs::write(
        &study,
        search_study("cli_search", "require = [\"peak_voltage_j1 <= 48\"]\n"),
    )
    .unwrap();
    let o = armsweep(&["expand", study.to_str().unwrap(), "--count"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o).trim(), "48");
    assert!(
        stderr(&o).contains("6 cells × 8 coarse points"),
        "{}",
        stderr(&o)
    );
    // And the time it would take, from cases timed across the study.
    assert!(stderr(&o).contains("estimated at most"), "{}", stderr(&o));
    let o = common::run_study(&study, &std::fs::read_to_string(&study).unwrap(), &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = d.join("bands.csv");
    let o = armsweep(&[
        "match",
        out.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    // Demand: the axis with the most values; the other axis groups.
    assert!(
        text.starts_with("motor_gear_ratio_j1  trajectory_omega  band_low"),
        "{text}"
    );
    assert!(text.contains("brackets"), "{text}");
    let table = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    for c in ["below_band", "above_band", "low_bracket", "high_bracket"] {
        assert!(header.contains(&c), "{header:?}");
    }
    assert_eq!(table.lines().count(), 7);
    let o = armsweep(&["status", out.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("rounds complete"), "{}", stdout(&o));
    // A grid folder still needs the flags, and says so.
    let grid = d.join("grid.toml");
    let o = common::run_study(
        &grid,
        "[study]\nname = \"g\"\n[grid]\nmotor.bandwidth = [10, 100]\n",
        &d.join("g"),
    );
    assert!(o.status.success());
    let o = armsweep(&["expand", grid.to_str().unwrap(), "--count"]);
    assert_eq!(stdout(&o).trim(), "2", "the count alone on stdout");
    assert!(
        stderr(&o).contains("estimated") && stderr(&o).contains(" ± "),
        "{}",
        stderr(&o)
    );
    let o = armsweep(&["match", d.join("g").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--demand is needed"), "{}", stderr(&o));
}

#[test]
fn bad_searches_are_refused_at_their_line() {
    let d = fresh_dir("search", "refusals");
    let cases: [(&str, &str, &str); 8] = [
        (
            "[grid]\nmotor.bandwidth = [1, 2]\n[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1, max = 10 }\nthreshold = 1\n",
            ":4:",
            "set twice",
        ),
        (
            "[search]\nsupply = \"payload_error\"\nrange = { min = 0, max = 0.5 }\nthreshold = 1\n",
            ":3:",
            "log scale needs a positive range",
        ),
        (
            "[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1, max = 10 }\nthreshold = 1\ntolerance = 0\n",
            ":5:",
            "positive number",
        ),
        (
            "[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1, max = 10 }\nthreshold = 1\nmetric = \"msqer1\"\n",
            ":5:",
            "did you mean `msqerr1`",
        ),
        (
            "[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1, max = 10 }\nthreshold = 1\nrequire = [\"curent_ratio_rms_j1 <= 1\"]\n",
            ":5:",
            "did you mean `current_ratio_rms_j1`",
        ),
        (
            "[sample]\ncount = 4\npayload_error = { min = 0, max = 0.1 }\n[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1, max = 10 }\nthreshold = 1\n",
            ":1:",
            "do not go together",
        ),
        (
            "[search]\nsupply = \"motor.bandwith\"\nrange = { min = 1, max = 10 }\nthreshold = 1\n",
            ":2:",
            "did you mean",
        ),
        (
            "[search]\nsupply = \"motor.bandwidth\"\nrange = { min = 1, max = 10, scale = \"linear\" }\nthreshold = 1\n",
            ":1:",
            "needs `tolerance",
        ),
    ];
    for (i, (body, at, what)) in cases.iter().enumerate() {
        let study = d.join(format!("bad{i}.toml"));
        std::fs::write(&study, format!("[study]\nname = \"bad\"\n{body}")).unwrap();
        let o = armsweep(&["expand", study.to_str().unwrap(), "--count"]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{body}: {err}");
        // Lines count from the two-line [study] header.
        let line = at.trim_matches(':').parse::<usize>().unwrap() + 2;
        assert!(
            err.contains(&format!("bad{i}.toml:{line}:")),
            "{body}: expected line {line}: {err}"
        );
        assert!(err.contains(what), "{body}: {err}");
    }
}

#[test]
fn slurm_runs_a_search_as_an_array_of_shards_and_finishes_with_its_bands() {
    let d = fresh_dir("search", "slurm");
    let study = d.join("study.toml");
    let text = search_study("slurm_search", "");
    std::fs::write(&study, &text).unwrap();
    let out = d.join("out");
    let o = armsweep(&[
        "slurm",
        study.to_str().unwrap(),
        "--tasks",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("a band search of at most"),
        "{}",
        stdout(&o)
    );
    // More tasks than cells: the extra ones would have nothing to do.
    let o = armsweep(&[
        "slurm",
        study.to_str().unwrap(),
        "--tasks",
        "7",
        "--out",
        d.join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("6 cells"), "{}", stderr(&o));
    // Each array task's line, as Slurm would run it.
    let array = std::fs::read_to_string(out.join("_slurm/array.sbatch")).unwrap();
    assert!(array.lines().any(|l| l == "#SBATCH --array=0-3"), "{array}");
    for task in 0..4 {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_armsweep"))
            .args([
                "run",
                study.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--shard", "auto", "--resume", "--quiet"])
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "4")
            .output()
            .unwrap();
        assert!(o.status.success(), "task {task}: {}", stderr(&o));
    }
    let whole = d.join("whole");
    run(&text, &d, &options(&whole));
    assert_eq!(rows_of(&out), rows_of(&whole));
    let finish = std::fs::read_to_string(out.join("_slurm/finish.sbatch")).unwrap();
    assert!(
        finish.contains(" status ") && finish.contains(" match "),
        "{finish}"
    );
    let o = armsweep(&["match", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_search_refuses_a_folder_holding_a_grids_results() {
    let d = fresh_dir("search", "foreign");
    let out = d.join("out");
    let o = common::run_study(
        &d.join("grid.toml"),
        "[study]\nname = \"g\"\n[grid]\nmotor.bandwidth = [10, 100]\n",
        &out,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = common::run_study(&d.join("search.toml"), &search_study("s", ""), &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("holds results of another study `g`"),
        "{}",
        stderr(&o)
    );
    assert!(!out.join("round-00").exists(), "nothing was written");
}
