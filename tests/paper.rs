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
    }
}
