//! The committed paper tables and the matching frontier are what the
//! documented commands produce today (regenerate them with the commands in
//! docs/paper.md when a change is intended).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;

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
        "results/paper/table1/table1.md is stale: rerun the commands in docs/paper.md"
    );
    // The paper's trends (docs/model.md section 11), on the fresh numbers.
    let rows: Vec<Vec<f64>> = fresh
        .lines()
        .filter(|l| l.starts_with("| 0."))
        .map(|l| {
            l.split('|')
                .skip(3)
                .take(3)
                .map(|c| c.trim().parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    // rows: (0.05, .05), (0.05, .025), (0.1, .05), (0.1, .025), (0.2, .05), (0.2, .025); cols: paper, DC, ideal.
    assert_eq!(rows.len(), 6, "{fresh}");
    for pair in rows.chunks(2) {
        assert!(
            pair[0][1] / pair[1][1] >= 2.0,
            "halving T cuts MSQERR1 at least twofold"
        );
    }
    for r in &rows {
        assert!(r[1] < r[2], "real actuators track better than ideal ones");
    }
    for t in 0..2 {
        assert!(
            rows[t][1] < rows[2 + t][1] && rows[2 + t][1] < rows[4 + t][1],
            "errors rise with payload error"
        );
    }
    let (ours, paper) = (rows[2][1], rows[2][0]);
    assert!(
        ours / paper > 0.1 && ours / paper < 10.0,
        "10 %, T = 0.05: {ours} vs the paper's {paper}"
    );
}

#[test]
fn committed_frontier_is_current() {
    let d = tmp("matching");
    run("studies/bandwidth/matching.toml", &d.join("res"));
    for (supply, file) in [
        ("motor.bandwidth", "frontier.csv"),
        ("bandwidth_loaded_j1", "frontier_loaded.csv"),
    ] {
        let out = d.join(file);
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
            "motor.gear_ratio",
            "--out",
            out.to_str().unwrap(),
            "--figure",
            d.join("fig").to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let committed =
            std::fs::read_to_string(root().join("results/bandwidth").join(file)).unwrap();
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            committed,
            "results/bandwidth/{file} is stale: rerun the commands in docs/paper.md"
        );
        check_frontier_independently(&d.join("res"), &supply.replace('.', "_"), &committed);
    }
}

/// Recomputes the committed frontier from the raw results with the rule of
/// docs/paper.md ("How `match` decides") written out here, independently of
/// the frontier code: per (gear ratio, frequency), the least supply value
/// whose every case is ok, meets msqerr1 <= 1e-4 and never saturates; a
/// failing larger value marks the row non-monotone.
fn check_frontier_independently(results: &Path, supply: &str, committed: &str) {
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
    // (kg, omega) -> supply value -> passes?
    let mut cells: std::collections::BTreeMap<(u64, u64), std::collections::BTreeMap<u64, bool>> =
        Default::default();
    for i in 0..t.rows {
        let pass = t.ok(i) && m1[i] <= 1e-4 && sat[i] == 0.0;
        let cell = cells
            .entry((kg[i].to_bits(), omega[i].to_bits()))
            .or_default()
            .entry(bw[i].to_bits())
            .or_insert(true);
        *cell &= pass;
    }
    let rows: Vec<Vec<&str>> = committed
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    // Within the printing's rounding: 4 decimals in [1e-3, 1e5), else 3
    // significant digits.
    let close = |printed: &str, x: f64| {
        let p: f64 = printed.parse().unwrap();
        if (1e-3..1e5).contains(&x.abs()) {
            (p - x).abs() <= 0.50001e-4
        } else {
            (p - x).abs() <= 0.50001e-2 * x.abs()
        }
    };
    let mut checked = 0;
    for ((k, w), by_supply) in &cells {
        let (k, w) = (f64::from_bits(*k), f64::from_bits(*w));
        let row = rows
            .iter()
            .find(|r| close(r[0], k) && close(r[1], w))
            .unwrap_or_else(|| panic!("{supply}: no committed row for Kg = {k}, omega = {w}"));
        let mut supplies: Vec<(f64, bool)> = by_supply
            .iter()
            .map(|(b, p)| (f64::from_bits(*b), *p))
            .collect();
        supplies.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(
            row[4],
            supplies.len().to_string(),
            "{supply}: tested at {k}, {w}"
        );
        match supplies.iter().find(|(_, p)| *p) {
            Some(&(least, _)) => {
                assert!(
                    close(row[2], least),
                    "{supply}: least at Kg = {k}, omega = {w}: committed {} vs {least}",
                    row[2]
                );
                assert!(close(row[3], least / w), "{supply}: ratio at {k}, {w}");
                let fails_again = supplies.iter().any(|(b, p)| *b > least && !p);
                assert_eq!(
                    row[6].starts_with("non-monotone"),
                    fails_again,
                    "{supply}: {row:?}"
                );
            }
            None => {
                assert_eq!(row[2], "none", "{supply}: Kg = {k}, omega = {w}");
                assert!(row[6].starts_with("no supply value suffices"));
            }
        }
        checked += 1;
    }
    assert_eq!(
        checked,
        rows.len(),
        "{supply}: every committed row recomputed"
    );
}
