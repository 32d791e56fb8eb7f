//! The committed paper tables and the matching frontier are what the
//! documented commands produce today (regenerate them with the commands in
//! docs/paper.md when a change is intended).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;
#[allow(unused_imports)]
use common::TableColumns;

use std::path::{Path, PathBuf};

use common::armsweep;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir("paper", name)
}

fn run(study: &str, out: &Path) {
    let o = armsweep(&[
        "run",
        root().join(study).to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        o.status.success(),
        "{study}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn committed_table1_is_current() {
    let d = tmp("table1");
    run("studies/paper/table1.toml", &d.join("res"));
    let o = armsweep(&[
        "report",
        d.join("res").to_str().unwrap(),
        "--out",
        d.join("rep").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fresh = std::fs::read_to_string(d.join("rep/table1.md")).unwrap();
    let committed = std::fs::read_to_string(root().join("results/paper/table1/table1.md")).unwrap();
    assert_eq!(
        fresh, committed,
        "results/paper/table1/table1.md is stale: run `bash results/regenerate.sh`"
    );
    // The paper's Table 1 as printed (real actuators, T = T2), in the rows'
    // order: payload error 5, 10, 20 %, each at T = 0.05 and 0.025 s.
    const PAPER_MSQERR1: [f64; 6] = [1.2e-5, 1.0e-6, 3.1e-5, 4.0e-6, 8.8e-5, 1.9e-5];
    const PAPER_MSQERR2: [f64; 6] = [4.47e-4, 1.18e-4, 8.68e-4, 1.5e-4, 1.926e-3, 3.82e-4];
    // Columns after payload error and period: MSQERR1 paper, DC, ideal,
    // MSQERR2 paper, DC, ideal.
    let rows: Vec<Vec<f64>> = fresh
        .lines()
        .filter(|l| l.starts_with("| 0."))
        .map(|l| {
            l.split('|')
                .skip(3)
                .take(6)
                .map(|c| c.trim().parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 6, "{fresh}");
    for (k, r) in rows.iter().enumerate() {
        // The study file transcribes the paper's values exactly.
        assert!(
            (r[0] - PAPER_MSQERR1[k]).abs() <= 1e-9 * PAPER_MSQERR1[k],
            "row {k}: {}",
            r[0]
        );
        assert!(
            (r[3] - PAPER_MSQERR2[k]).abs() <= 1e-9 * PAPER_MSQERR2[k],
            "row {k}: {}",
            r[3]
        );
        // Magnitudes: the paper gives neither its links' nor its motors'
        // parameters, so planar2r's are chosen ones (docs/model.md section
        // 10) and only the order of magnitude can be reproduced. MSQERR1 is
        // at 0.67-0.96 of the paper's in every real-actuator cell, so it is
        // held within a factor of 1.5; MSQERR2 (the velocity error, more
        // sensitive to the unknown motor constants) at 0.49-1.73, so within
        // 2.5. A change that moved a cell past that changes the model, and
        // must be explained in docs/paper.md.
        for (ours, paper, factor, what) in [
            (r[1], PAPER_MSQERR1[k], 1.5, "MSQERR1"),
            (r[4], PAPER_MSQERR2[k], 2.5, "MSQERR2"),
        ] {
            assert!(
                ours / paper > 1.0 / factor && ours / paper < factor,
                "row {k}: {what} {ours} against the paper's {paper}"
            );
        }
    }
    // The trends, which the chosen parameters must not change (docs/model.md
    // section 11), exactly: halving T cuts MSQERR1 at least twofold (the
    // paper's cut 4.6-12x), real actuators track better than ideal ones in
    // both figures, and errors rise with the payload error.
    for pair in rows.chunks(2) {
        assert!(
            pair[0][1] / pair[1][1] >= 2.0,
            "halving T cuts MSQERR1 at least twofold"
        );
        assert!(pair[0][0] / pair[1][0] >= 2.0, "and the paper's too");
    }
    for r in &rows {
        assert!(
            r[1] < r[2] && r[4] < r[5],
            "real actuators track better than ideal ones"
        );
    }
    for t in 0..2 {
        assert!(
            rows[t][1] < rows[2 + t][1] && rows[2 + t][1] < rows[4 + t][1],
            "errors rise with payload error"
        );
    }
}

#[test]
fn committed_bands_are_current_and_agree_with_an_independent_computation() {
    let d = tmp("matching");
    run("studies/bandwidth/matching.toml", &d.join("res"));
    for (supply, file) in [
        ("motor.bandwidth", "bands"),
        ("bandwidth_loaded_j1", "bands_loaded"),
    ] {
        let out = d.join(format!("{file}.csv"));
        let o = armsweep(&[
            "match",
            d.join("res").to_str().unwrap(),
            "--demand",
            "trajectory.omega",
            "--supply",
            supply,
            "--metric",
            "msqerr1",
            "--threshold",
            "1e-4",
            "--by",
            "motor.gear_ratio,control.prediction_method",
            "--out",
            out.to_str().unwrap(),
            "--figure",
            d.join(file).to_str().unwrap(),
        ]);
        let committed = committed_bands(&o, &out, file);
        check_bands_independently(&d.join("res"), &supply.replace('.', "_"), &committed);
    }
}

#[test]
fn committed_search_bands_are_current_and_agree_with_an_independent_computation() {
    let d = tmp("matching_search");
    run("studies/bandwidth/matching_search.toml", &d.join("res"));
    for (supply, file) in [
        (None, "search_bands"),
        (Some("bandwidth_loaded_j1"), "search_bands_loaded"),
    ] {
        let out = d.join(format!("{file}.csv"));
        let dir = d.join("res").to_str().unwrap().to_string();
        let figure = d.join(file).to_str().unwrap().to_string();
        let out_s = out.to_str().unwrap().to_string();
        let mut args: Vec<&str> = vec!["match", &dir, "--out", &out_s, "--figure", &figure];
        if let Some(s) = supply {
            args.extend(["--supply", s]);
        }
        let o = armsweep(&args);
        let committed = committed_bands(&o, &out, file);
        check_bands_independently(
            &d.join("res"),
            supply.unwrap_or("motor_bandwidth"),
            &committed,
        );
        // Every uncensored edge is bracketed within the study's 1 %.
        let header: Vec<&str> = committed.lines().next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let mut brackets = 0;
        for line in committed.lines().skip(1) {
            let cells: Vec<&str> = line.split(',').collect();
            for c in ["low_bracket", "high_bracket"] {
                if let Ok(w) = cells[col(c)].parse::<f64>() {
                    assert!(w > 0.0 && w <= 0.01, "{file}: {c} = {w}");
                    brackets += 1;
                }
            }
        }
        assert!(brackets >= 100, "{file}: {brackets} brackets");
    }
}

/// The committed `results/bandwidth/FILE.csv`, after checking that `match`
/// (its output `o`) succeeded and wrote exactly it to `out`.
fn committed_bands(o: &std::process::Output, out: &Path, file: &str) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let committed =
        std::fs::read_to_string(root().join(format!("results/bandwidth/{file}.csv"))).unwrap();
    assert_eq!(
        std::fs::read_to_string(out).unwrap(),
        committed,
        "results/bandwidth/{file}.csv is stale: run `bash results/regenerate.sh`"
    );
    committed
}

/// Recomputes the committed bands from the raw results with the rule of
/// docs/paper.md ("How `match` decides") written out here, sharing no code
/// with `match`: per (gear ratio, method, frequency), each tested supply
/// passes when all its cases are ok, meet msqerr1 <= 1e-4 and never
/// saturate; the band is the widest run of consecutive passing supplies,
/// censored where it touches the first or last value tested, and bounded by
/// the neighbour's worst failure (error > diverged > saturation > metric).
fn check_bands_independently(results: &Path, supply: &str, committed: &str) {
    let t = armsweep_report::ResultsTable::load(results).unwrap();
    let supply_col = if t.num(supply).is_some() {
        supply.to_string()
    } else {
        format!("{supply}_j1")
    };
    let (kg, omega, bw, m1, sat) = (
        t.num("motor_gear_ratio_j1").unwrap(),
        t.num("trajectory_omega").unwrap(),
        t.num(&supply_col).unwrap(),
        t.num("msqerr1").unwrap(),
        t.num("saturated_periods").unwrap(),
    );
    let (method, status) = (t.column("control_prediction_method"), t.column("status"));
    // 0 pass, 1 metric, 2 saturation, 3 diverged, 4 error
    type Cells = std::collections::BTreeMap<u64, (f64, u8)>;
    let mut rows: std::collections::BTreeMap<(u64, String, u64), Cells> = Default::default();
    for i in 0..t.rows {
        let outcome = match status.label(i).as_str() {
            "ok" if sat[i] > 0.0 => 2,
            "ok" if m1[i] <= 1e-4 => 0,
            "ok" => 1,
            "diverged" => 3,
            _ => 4,
        };
        let cell = rows
            .entry((kg[i].to_bits(), method.label(i), omega[i].to_bits()))
            .or_default()
            .entry(bw[i].to_bits())
            .or_insert((bw[i], 0));
        cell.1 = cell.1.max(outcome);
    }
    let reason = |o: u8| ["pass", "metric", "saturation", "diverged", "error"][o as usize];
    let header: Vec<&str> = committed.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let lines: Vec<Vec<&str>> = committed
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let same = |printed: &str, x: f64| printed.parse::<f64>().unwrap() == x;
    assert_eq!(
        lines.len(),
        rows.len(),
        "{supply}: one committed row per computed row"
    );
    for ((k, m, w), cells) in &rows {
        let (k, w) = (f64::from_bits(*k), f64::from_bits(*w));
        let line = lines
            .iter()
            .find(|l| {
                same(l[col("motor_gear_ratio_j1")], k)
                    && l[col("control_prediction_method")] == m
                    && same(l[col("trajectory_omega")], w)
            })
            .unwrap_or_else(|| panic!("{supply}: no committed row for Kg = {k}, {m}, omega = {w}"));
        let mut v: Vec<(f64, u8)> = cells.values().copied().collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(line[col("tested")], v.len().to_string());
        // The widest run of passes (the first on a tie).
        let (mut best, mut start): (Option<(usize, usize)>, Option<usize>) = (None, None);
        for i in 0..=v.len() {
            let pass = i < v.len() && v[i].1 == 0;
            match (pass, start) {
                (true, None) => start = Some(i),
                (false, Some(a)) => {
                    if best.is_none_or(|(x, y)| i - 1 - a > y - x) {
                        best = Some((a, i - 1));
                    }
                    start = None;
                }
                _ => {}
            }
        }
        match best {
            None => assert_eq!(
                line[col("band_low")],
                "",
                "{supply}: Kg = {k}, {m}, omega = {w}"
            ),
            Some((a, b)) => {
                let ctx = format!("{supply}: Kg = {k}, {m}, omega = {w}");
                assert!(same(line[col("band_low")], v[a].0), "{ctx}");
                assert!(same(line[col("band_high")], v[b].0), "{ctx}");
                assert_eq!(line[col("low_censored")], (a == 0).to_string(), "{ctx}");
                assert_eq!(
                    line[col("high_censored")],
                    (b + 1 == v.len()).to_string(),
                    "{ctx}"
                );
                let below = if a == 0 { "none" } else { reason(v[a - 1].1) };
                let above = if b + 1 == v.len() {
                    "none"
                } else {
                    reason(v[b + 1].1)
                };
                assert_eq!(
                    (line[col("fail_below")], line[col("fail_above")]),
                    (below, above),
                    "{ctx}"
                );
                // The failing side of each bracket: the neighbour tested.
                let side = |printed: &str, i: Option<usize>| match i {
                    None => printed.is_empty(),
                    Some(i) => same(printed, v[i].0),
                };
                assert!(side(line[col("below_band")], a.checked_sub(1)), "{ctx}");
                assert!(
                    side(line[col("above_band")], (b + 1 < v.len()).then_some(b + 1)),
                    "{ctx}"
                );
            }
        }
    }
}

#[test]
fn committed_paper_rrr_and_urdf_reports_are_current() {
    let studies = ["table1", "fig3", "fig4", "delay", "prediction"]
        .map(|s| format!("paper/{s}"))
        .into_iter()
        .chain(
            [
                "rrr/tip",
                "rrr/joint",
                "examples/quickstart",
                "urdf/panda",
                "urdf/ur5",
                "motors/catalogue",
                "motors/moves",
            ]
            .map(String::from),
        );
    for s in studies {
        let d = tmp(&format!("report-{}", s.replace('/', "-")));
        run(&format!("studies/{s}.toml"), &d.join("res"));
        // (The quickstart's report is the README's figure.)
        let o = armsweep(&[
            "report",
            d.join("res").to_str().unwrap(),
            "--out",
            d.join("rep").to_str().unwrap(),
        ]);
        assert!(
            o.status.success(),
            "{s}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let fresh = std::fs::read_to_string(d.join("rep/report.md")).unwrap();
        let committed =
            std::fs::read_to_string(root().join(format!("results/{s}/report.md"))).unwrap();
        assert_eq!(
            fresh, committed,
            "results/{s}/report.md is stale: run `bash results/regenerate.sh`"
        );
        if s == "motors/moves" {
            // Its `best` table, the README's answer, as regenerate.sh writes it.
            let best = d.join("best.csv");
            let o = common::best_of_moves(&d.join("res"), &best);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            assert_eq!(
                std::fs::read_to_string(&best).unwrap(),
                std::fs::read_to_string(root().join("results/motors/moves/best.csv")).unwrap(),
                "results/motors/moves/best.csv is stale: run `bash results/regenerate.sh`"
            );
        }
    }
}
