//! Shared helpers for the integration tests that run the binary.

use std::process::{Command, Output};

/// Runs the `armsweep` binary built for these tests.
#[allow(dead_code)] // not every test binary that includes this module runs the binary
pub fn armsweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// A finished run's standard output, as text.
#[allow(dead_code)]
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A finished run's standard error, as text.
#[allow(dead_code)]
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Writes `text` to the study file `study`, then `armsweep run STUDY --out
/// OUT --quiet`.
#[allow(dead_code)] // not every test binary that includes this module needs it
pub fn run_study(study: &std::path::Path, text: &str, out: &std::path::Path) -> Output {
    std::fs::write(study, text).unwrap();
    armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ])
}

/// `armsweep best` on results of `studies/motors/moves.toml` as the README
/// and `results/regenerate.sh` run it (the cheapest passing motor, then the
/// smallest gear ratio, per move time), writing `out`; run from the
/// repository root, as the committed table's relative paths assume.
#[allow(dead_code)]
pub fn best_of_moves(results: &std::path::Path, out: &std::path::Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["best", results.to_str().unwrap()])
        .args(["--demand", "trajectory.move_time"])
        .args(["--minimise", "motor_price_j1,motor.gear_ratio"])
        .args(["--metric", "max_position_error", "--threshold", "0.02"])
        .args(["--require", "max(current_ratio_rms_j*) <= 1"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .expect("binary runs")
}

/// An empty folder `armsweep-GROUP-PID-NAME` under the system's temporary
/// directory (removed first if a previous run left it).
#[allow(dead_code)] // not every test binary that includes this module needs it
pub fn fresh_dir(group: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("armsweep-{group}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The settings of `KEY=VALUE` assignments, as `--set` takes them.
#[allow(dead_code)]
pub fn settings<S: AsRef<str>>(sets: &[S]) -> armsweep_study::params::Settings {
    let mut settings = armsweep_study::params::Settings::new();
    for s in sets {
        let (spec, v) = armsweep_study::params::parse_assignment(s.as_ref())
            .unwrap_or_else(|e| panic!("`{}`: {e}", s.as_ref()));
        settings.insert(spec.name, v);
    }
    settings
}

/// The case of `KEY=VALUE` assignments, resolved (panics naming them if
/// they do not resolve).
#[allow(dead_code)]
pub fn resolved<S: AsRef<str>>(sets: &[S]) -> armsweep_study::params::Resolved {
    armsweep_study::params::resolve(&settings(sets)).unwrap_or_else(|e| {
        let sets: Vec<&str> = sets.iter().map(|s| s.as_ref()).collect();
        panic!("{sets:?}: {e}")
    })
}

/// [`resolved`]'s case model.
#[allow(dead_code)]
pub fn case<S: AsRef<str>>(sets: &[S]) -> armsweep_core::CaseModel {
    resolved(sets).case
}

/// M(q) by CRBA, row-major.
#[allow(dead_code)]
pub fn mass(c: &armsweep_core::dynamics::Chain, q: &[f64]) -> Vec<f64> {
    let n = c.dof();
    let mut m = vec![0.0; n * n];
    armsweep_core::dynamics::crba(c, q, &mut m);
    m
}

/// `C(q, qd) qd` (+ `g(q)` with gravity on) by RNEA at zero acceleration.
#[allow(dead_code)]
pub fn bias(
    c: &armsweep_core::dynamics::Chain,
    q: &[f64],
    qd: &[f64],
    g: armsweep_core::dynamics::Gravity,
) -> Vec<f64> {
    let n = c.dof();
    let mut t = vec![0.0; n];
    armsweep_core::dynamics::rnea(c, q, qd, &vec![0.0; n], g, &mut t);
    t
}

/// Every row of a results folder (a grid's or a search's) as (case_id,
/// every other column as text, wall time left out), sorted by case id: what
/// a reader of `DIR/**/part-*.parquet` sees, to compare two runs row by row.
#[allow(dead_code)]
pub fn rows_of(dir: &std::path::Path) -> Vec<(u64, String)> {
    use armsweep_report::{label, Projection};
    let t = armsweep_report::ResultsTable::load(dir).unwrap();
    let names: Vec<&str> = t
        .names
        .iter()
        .map(String::as_str)
        .filter(|n| *n != "wall_time_us")
        .collect();
    let p = Projection::new(&t, names.iter().copied());
    let id = p.index("case_id");
    let mut out: Vec<(u64, String)> = Vec::new();
    t.scan(&p, |rows| {
        for i in 0..rows.len() {
            let cells: Vec<String> = names
                .iter()
                .enumerate()
                .map(|(c, n)| format!("{n}={}", label(rows.get(c, i), t.kind(n))))
                .collect();
            let armsweep_study::read::Cell::Int(case) = rows.get(id, i) else {
                panic!("a row without a case_id");
            };
            out.push((case as u64, cells.join(" ")));
        }
        Ok(())
    })
    .unwrap();
    out.sort();
    out
}

/// `armsweep simulate --json --trace FILE.csv` with `sets` (in a fresh
/// folder `group/name`): the JSON and the trace's columns by name.
#[allow(dead_code)]
pub fn simulate_traced(
    group: &str,
    name: &str,
    sets: &[&str],
) -> (
    serde_json::Value,
    std::collections::HashMap<String, Vec<f64>>,
) {
    let dir = fresh_dir(group, name);
    let file = dir.join("trace.csv");
    let mut args = vec!["simulate", "--json", "--trace", file.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = armsweep(&args);
    assert!(o.status.success(), "{sets:?}: {}", stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut columns: std::collections::HashMap<String, Vec<f64>> =
        names.iter().map(|n| (n.clone(), Vec::new())).collect();
    for line in lines {
        for (n, v) in names.iter().zip(line.split(',')) {
            columns.get_mut(n).unwrap().push(v.parse().unwrap());
        }
    }
    (json, columns)
}

/// Every record batch of every Parquet part of results folder `dir`, parts
/// in name order (so rows come in case order).
#[allow(dead_code)]
pub fn record_batches(dir: &std::path::Path) -> Vec<arrow::record_batch::RecordBatch> {
    let mut parts: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    parts.sort();
    parts
        .iter()
        .flat_map(|p| {
            parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(
                std::fs::File::open(p).unwrap(),
            )
            .unwrap()
            .build()
            .unwrap()
            .map(|b| b.unwrap())
        })
        .collect()
}

/// Whole columns of a results folder, for tests that look at every row of
/// a small folder (the library streams instead).
#[allow(dead_code)]
pub trait TableColumns {
    /// A numeric column's values in row order (a null as NaN), `None` for
    /// a column that is not numeric.
    fn num(&self, name: &str) -> Option<Vec<f64>>;
    /// A column's labels in row order, as reports and tables write them.
    fn column(&self, name: &str) -> Labels;
}

/// One column's labels.
#[allow(dead_code)]
pub struct Labels(pub Vec<String>);

#[allow(dead_code)]
impl Labels {
    pub fn label(&self, i: usize) -> String {
        self.0[i].clone()
    }
}

impl TableColumns for armsweep_report::ResultsTable {
    fn num(&self, name: &str) -> Option<Vec<f64>> {
        if !self.is_numeric(name) {
            return None;
        }
        let values = self.column_values(name).unwrap();
        Some(
            values
                .iter()
                .map(|v| v.as_cell().as_f64().unwrap_or(f64::NAN))
                .collect(),
        )
    }

    fn column(&self, name: &str) -> Labels {
        let kind = self.kind(name);
        Labels(
            self.column_values(name)
                .unwrap()
                .iter()
                .map(|v| armsweep_report::label(v.as_cell(), kind))
                .collect(),
        )
    }
}
