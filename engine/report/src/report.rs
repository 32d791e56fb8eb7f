//! `armsweep report`: a metric against one parameter, one line per value of
//! others, as figures (SVG + PNG) and markdown tables.
//!
//! Aggregation: only cases with status `ok` and a finite metric count; cases
//! sharing the same x and line label are averaged (arithmetic mean), and the
//! report says which other varying parameters were averaged over.

use std::collections::BTreeMap;
use std::path::Path;

use super::plot::{LinePlot, Series};
use super::table::{format_number, ResultsTable};
use crate::ReportError;
use armsweep_study::write_text;

/// What to plot: column names (already resolved).
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSpec {
    pub x: String,
    pub y: String,
    pub by: Vec<String>,
    /// `None`: decide from the data (log when positive and spanning ≥ 20×).
    pub log_x: Option<bool>,
    pub log_y: Option<bool>,
}

/// A totally ordered f64 key (for grouping by exact value).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Key(pub f64);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// One figure's data: per line label, per x, the mean y and how many cases.
pub struct Aggregate {
    pub lines: BTreeMap<String, BTreeMap<Key, (f64, usize)>>,
    pub skipped: usize,
    pub averaged_over: Vec<String>,
}

/// The label of row `i` for the `by` columns: their values, comma-separated.
pub fn group_label(t: &ResultsTable, by: &[String], i: usize) -> String {
    match by {
        [] => "all cases".into(),
        [one] => t.column(one).label(i),
        // The legend title names the keys; the label lists the values.
        many => many
            .iter()
            .map(|b| t.column(b).label(i))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A column name without its common prefixes, for compact labels.
fn short(col: &str) -> &str {
    col.strip_prefix("control_")
        .or_else(|| col.strip_prefix("trajectory_"))
        .unwrap_or(col)
}

pub fn aggregate(t: &ResultsTable, spec: &PlotSpec) -> Result<Aggregate, ReportError> {
    let x = t
        .num(&spec.x)
        .ok_or_else(|| ReportError::not_numeric(&spec.x, " and cannot be the x axis"))?;
    let y = t
        .num(&spec.y)
        .ok_or_else(|| ReportError::not_numeric(&spec.y, " and cannot be plotted"))?;
    let mut lines: BTreeMap<String, BTreeMap<Key, (f64, usize)>> = BTreeMap::new();
    let mut skipped = 0;
    for i in 0..t.rows {
        if !t.ok(i) || !y[i].is_finite() || !x[i].is_finite() {
            skipped += 1;
            continue;
        }
        let e = lines
            .entry(group_label(t, &spec.by, i))
            .or_default()
            .entry(Key(x[i]))
            .or_insert((0.0, 0));
        e.0 += y[i];
        e.1 += 1;
    }
    for line in lines.values_mut() {
        for v in line.values_mut() {
            v.0 /= v.1 as f64;
        }
    }
    let averaged_over = t
        .varying_parameters()
        .into_iter()
        .filter(|c| *c != spec.x && !spec.by.contains(c))
        .collect();
    Ok(Aggregate {
        lines,
        skipped,
        averaged_over,
    })
}

fn wants_log(values: impl Iterator<Item = f64>) -> bool {
    let v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    let (lo, hi) = (
        v.iter().copied().fold(f64::INFINITY, f64::min),
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    lo > 0.0 && hi / lo >= 20.0
}

fn axis_label(t: &ResultsTable, col: &str) -> String {
    let unit = t.unit(col);
    if unit.is_empty() {
        col.to_string()
    } else {
        format!("{col} [{unit}]")
    }
}

/// A finished figure: the plot and its markdown table.
pub struct Figure {
    pub name: String,
    pub plot: LinePlot,
    pub markdown: String,
}

pub fn figure(t: &ResultsTable, name: &str, spec: &PlotSpec) -> Result<Figure, ReportError> {
    let agg = aggregate(t, spec)?;
    if agg.lines.is_empty() {
        return Err(ReportError::NothingToPlot {
            column: spec.y.clone(),
        });
    }
    let xs: Vec<f64> = agg
        .lines
        .values()
        .flat_map(|l| l.keys().map(|k| k.0))
        .collect();
    let ys: Vec<f64> = agg
        .lines
        .values()
        .flat_map(|l| l.values().map(|v| v.0))
        .collect();
    let log_x = spec.log_x.unwrap_or_else(|| wants_log(xs.iter().copied()));
    let log_y = spec.log_y.unwrap_or_else(|| wants_log(ys.iter().copied()));
    let series = agg
        .lines
        .iter()
        .map(|(label, pts)| Series {
            label: label.clone(),
            points: pts.iter().map(|(k, v)| (k.0, v.0)).collect(),
        })
        .collect();
    let legend_title = if spec.by.is_empty() {
        String::new()
    } else {
        spec.by
            .iter()
            .map(|b| short(b).to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let plot = LinePlot {
        title: format!("{}: {} vs {}", t.study_name, spec.y, spec.x),
        x_label: axis_label(t, &spec.x),
        y_label: axis_label(t, &spec.y),
        log_x,
        log_y,
        legend_title,
        series,
    };
    // Markdown: one row per x, one column per line.
    let mut all_x: Vec<Key> = agg.lines.values().flat_map(|l| l.keys().copied()).collect();
    all_x.sort();
    all_x.dedup();
    let labels: Vec<&String> = agg.lines.keys().collect();
    let mut md = format!(
        "| {} | {} |\n|---|{}\n",
        axis_label(t, &spec.x),
        labels
            .iter()
            .map(|l| l.as_str())
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(labels.len())
    );
    for x in &all_x {
        let cells: Vec<String> = labels
            .iter()
            .map(|l| {
                agg.lines[*l]
                    .get(x)
                    .map(|v| format_number(v.0))
                    .unwrap_or_else(|| "—".into())
            })
            .collect();
        md.push_str(&format!(
            "| {} | {} |\n",
            format_number(x.0),
            cells.join(" | ")
        ));
    }
    md.push_str(&format!(
        "\nValues: {} (mean over cases with status ok).",
        axis_label(t, &spec.y)
    ));
    if !agg.averaged_over.is_empty() {
        md.push_str(&format!(
            " Averaged over: {}.",
            agg.averaged_over.join(", ")
        ));
    }
    if agg.skipped > 0 {
        md.push_str(&format!(
            " {} case(s) left out (not ok or no value).",
            agg.skipped
        ));
    }
    md.push('\n');
    Ok(Figure {
        name: name.to_string(),
        plot,
        markdown: md,
    })
}

/// The paper's Table 1 (real actuators, T = T2): payload error → (MSQERR1,
/// MSQERR2) at T = 0.05 and at T = 0.025.
pub const PAPER_TABLE1: [(f64, [f64; 4]); 3] = [
    (0.05, [0.000012, 0.000447, 0.000001, 0.000118]),
    (0.10, [0.000031, 0.000868, 0.000004, 0.00015]),
    (0.20, [0.000088, 0.001926, 0.000019, 0.000382]),
];

/// Why our Table 1 differs from the paper's in magnitude (written under the table).
pub const TABLE1_NOTE: &str = "The paper reports real (DC-motor) actuators only; the ideal-actuator columns are ours. \
Magnitudes differ because the paper does not give its robot's link or motor parameters: armsweep's planar2r uses chosen \
ones (docs/model.md, section 10), and it follows docs/model.md where the paper leaves details open (exact zero-order-hold \
discretisation with the affine term kept, velocity weight scaled by T^2, RK4 prediction at T2, errors sampled every 1 ms). \
Compare orders of magnitude and trends: errors rise with payload error, halving T cuts MSQERR1 severalfold, and real \
actuators track better than ideal ones in every cell.\n";

/// The default figures for a study (the paper studies by name; otherwise the
/// parameter with most values on x and the others as lines).
pub fn default_specs(t: &ResultsTable) -> Vec<(String, PlotSpec)> {
    let has = |c: &str| t.columns.contains_key(c);
    let spec = |x: &str, y: &str, by: &[&str]| PlotSpec {
        x: x.into(),
        y: y.into(),
        by: by
            .iter()
            .filter(|b| has(b))
            .map(|b| b.to_string())
            .collect(),
        log_x: None,
        log_y: None,
    };
    match t.study_name.as_str() {
        "table1" => vec![
            (
                "msqerr1".into(),
                spec("payload_error", "msqerr1", &["actuator", "control_period"]),
            ),
            (
                "msqerr2".into(),
                spec("payload_error", "msqerr2", &["actuator", "control_period"]),
            ),
        ],
        "fig3" => vec![
            (
                "msqerr1".into(),
                spec("trajectory_velocity_amplitude_j1", "msqerr1", &["actuator"]),
            ),
            (
                "msqerr2".into(),
                spec("trajectory_velocity_amplitude_j1", "msqerr2", &["actuator"]),
            ),
            (
                "peak_command".into(),
                spec(
                    "trajectory_velocity_amplitude_j1",
                    "peak_command_j1",
                    &["actuator"],
                ),
            ),
        ],
        "fig4" => vec![
            (
                "msqerr1".into(),
                spec("trajectory_omega", "msqerr1", &["actuator"]),
            ),
            (
                "msqerr2".into(),
                spec("trajectory_omega", "msqerr2", &["actuator"]),
            ),
            (
                "saturated_periods".into(),
                PlotSpec {
                    log_y: Some(false),
                    ..spec("trajectory_omega", "saturated_periods", &["actuator"])
                },
            ),
        ],
        "delay" => vec![
            (
                "msqerr1".into(),
                spec(
                    "payload_error",
                    "msqerr1",
                    &[
                        "control_delay",
                        "control_prediction",
                        "control_prediction_step",
                    ],
                ),
            ),
            (
                "msqerr2".into(),
                spec(
                    "payload_error",
                    "msqerr2",
                    &[
                        "control_delay",
                        "control_prediction",
                        "control_prediction_step",
                    ],
                ),
            ),
        ],
        _ => {
            let varying: Vec<String> = t.varying_parameters();
            let distinct = |c: &String| {
                let col = t.column(c);
                let mut v: Vec<String> = (0..t.rows).map(|i| col.label(i)).collect();
                v.sort();
                v.dedup();
                v.len()
            };
            let Some(x) = varying
                .iter()
                .filter(|c| t.num(c).is_some())
                .max_by_key(|c| distinct(c))
                .cloned()
            else {
                return vec![];
            };
            let mut by: Vec<String> = Vec::new();
            let mut combos = 1;
            for c in varying.iter().filter(|c| **c != x) {
                let d = distinct(c);
                if combos * d <= 10 {
                    combos *= d;
                    by.push(c.clone());
                }
            }
            ["msqerr1", "msqerr2"]
                .iter()
                .map(|y| {
                    (
                        y.to_string(),
                        PlotSpec {
                            x: x.clone(),
                            y: y.to_string(),
                            by: by.clone(),
                            log_x: None,
                            log_y: None,
                        },
                    )
                })
                .collect()
        }
    }
}

/// Table 1 of the paper beside ours (when the results are the table1 study).
pub fn table1_markdown(t: &ResultsTable) -> Option<String> {
    let (pe, per, act, m1, m2) = (
        t.num("payload_error")?,
        t.num("control_period")?,
        t.column("actuator"),
        t.num("msqerr1")?,
        t.num("msqerr2")?,
    );
    let find = |e: f64, period: f64, a: &str| {
        (0..t.rows)
            .find(|&i| {
                (pe[i] - e).abs() < 1e-12
                    && (per[i] - period).abs() < 1e-12
                    && act.label(i) == a
                    && t.ok(i)
            })
            .map(|i| (m1[i], m2[i]))
    };
    let f = |v: Option<(f64, f64)>, k: usize| {
        v.map(|v| format!("{:.3e}", if k == 0 { v.0 } else { v.1 }))
            .unwrap_or_else(|| "—".into())
    };
    let mut md = String::from("| payload error | T [s] | MSQERR1 paper | MSQERR1 ours (DC motors) | MSQERR1 ours (ideal) | MSQERR2 paper | MSQERR2 ours (DC motors) | MSQERR2 ours (ideal) |\n|---|---|---|---|---|---|---|---|\n");
    for (e, paper) in PAPER_TABLE1 {
        for (ti, period) in [0.05, 0.025].into_iter().enumerate() {
            let (dc, ideal) = (find(e, period, "dc_motor"), find(e, period, "ideal"));
            md.push_str(&format!(
                "| {:.0} % | {period} | {:.1e} | {} | {} | {:.1e} | {} | {} |\n",
                e * 100.0,
                paper[2 * ti],
                f(dc, 0),
                f(ideal, 0),
                paper[2 * ti + 1],
                f(dc, 1),
                f(ideal, 1)
            ));
        }
    }
    Some(md)
}

/// Writes every figure (SVG, PNG) and a `report.md` indexing them into `out`.
pub fn write_report(
    t: &ResultsTable,
    figures: &[Figure],
    out: &Path,
) -> Result<Vec<String>, ReportError> {
    std::fs::create_dir_all(out).map_err(|source| ReportError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    let mut index = format!(
        "# Report: {}\n\n{} cases. Generated by `armsweep report`.\n",
        t.study_name, t.rows
    );
    if let Some(md) = (t.study_name == "table1")
        .then(|| table1_markdown(t))
        .flatten()
    {
        index.push_str(&format!(
            "\n## Table 1: ours beside the paper's\n\n{md}\n{TABLE1_NOTE}"
        ));
        write_text(
            &out.join("table1.md"),
            &format!("# Table 1: ours beside the paper's\n\n{md}\n{TABLE1_NOTE}"),
        )?;
        written.push("table1.md".into());
    }
    for f in figures {
        let stem = out.join(&f.name);
        f.plot.write(&stem)?;
        written.push(format!("{}.svg", f.name));
        written.push(format!("{}.png", f.name));
        index.push_str(&format!(
            "\n## {}\n\n![{}]({}.svg)\n\n{}",
            f.plot.title, f.plot.title, f.name, f.markdown
        ));
    }
    write_text(&out.join("report.md"), &index)?;
    written.push("report.md".into());
    Ok(written)
}
