//! `armsweep report`: a metric against one parameter, one line per value of
//! others, as figures (SVG + PNG) and markdown tables.
//!
//! Aggregation: only cases with status `ok` and a finite metric count; cases
//! sharing the same x and line label are averaged (arithmetic mean), and the
//! report says which other varying parameters were averaged over.

use std::collections::BTreeMap;
use std::path::Path;

use std::collections::HashMap;

use super::format::{format_column, format_number};
use super::plot::{LinePlot, Panel, Series};
use super::table::{same_label, Distinct, Projection, ResultsTable};
use crate::ReportError;
use armsweep_study::read::{OwnedCell, Rows};
use armsweep_study::text::markdown;
/// What to plot ([`armsweep_study::PlotSpec`]); here its names are
/// results columns, resolved from the study's names.
pub use armsweep_study::PlotSpec;
use armsweep_study::{write_text, ComparisonDecl};

/// A totally ordered f64 key (for grouping by exact value).
#[derive(Clone, Copy, Debug)]
pub struct Key(pub f64);
impl PartialEq for Key {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o).is_eq()
    }
}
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
impl std::hash::Hash for Key {
    // Equal under `total_cmp` is equal bits.
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.0.to_bits().hash(h)
    }
}

/// One figure's data: per line label, per x, the mean y and how many cases.
pub struct Aggregate {
    pub lines: BTreeMap<String, BTreeMap<Key, (f64, usize)>>,
    /// Per line label, per x: how many of the cell's cases saturated
    /// (a command clipped in at least one period).
    pub saturated: BTreeMap<String, BTreeMap<Key, usize>>,
    pub skipped: usize,
    pub averaged_over: Vec<String>,
}

/// The label of row `i` for the `by` columns (at `by` in the batch): their
/// values, comma-separated; `all cases` for none.
fn group_label(t: &ResultsTable, p: &Projection, rows: &Rows, by: &[usize], i: usize) -> String {
    match by {
        [] => "all cases".into(),
        [one] => t.label(p, rows, *one, i),
        // The legend title names the keys; the label lists the values.
        many => many
            .iter()
            .map(|&b| t.label(p, rows, b, i))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// Line labels in reading order: comma-separated parts compared as numbers
/// when both are numbers (0.5 < 2.33 < 10.9), as text otherwise.
pub fn label_order(a: &str, b: &str) -> std::cmp::Ordering {
    let (mut pa, mut pb) = (a.split(", "), b.split(", "));
    loop {
        match (pa.next(), pb.next()) {
            (None, None) => return std::cmp::Ordering::Equal,
            (None, Some(_)) => return std::cmp::Ordering::Less,
            (Some(_), None) => return std::cmp::Ordering::Greater,
            (Some(x), Some(y)) => {
                let o = match (x.parse::<f64>(), y.parse::<f64>()) {
                    (Ok(u), Ok(v)) => u.total_cmp(&v),
                    _ => natural_order(x, y),
                };
                if o != std::cmp::Ordering::Equal {
                    return o;
                }
            }
        }
    }
}

/// Text with its runs of digits compared as numbers: M-60 < M-120.
fn natural_order(a: &str, b: &str) -> std::cmp::Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return std::cmp::Ordering::Equal,
            (None, Some(_)) => return std::cmp::Ordering::Less,
            (Some(_), None) => return std::cmp::Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let run = |s: &[u8]| s.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (run(a), run(b));
                let (da, db) = (&a[..na], &b[..nb]);
                // Leading zeros aside, the longer run is the larger number.
                let strip = |d: &[u8]| {
                    let z = d.iter().take_while(|c| **c == b'0').count();
                    d[z.min(d.len().saturating_sub(1))..].to_vec()
                };
                let (sa, sb) = (strip(da), strip(db));
                let o = sa.len().cmp(&sb.len()).then(sa.cmp(&sb)).then(na.cmp(&nb));
                if o != std::cmp::Ordering::Equal {
                    return o;
                }
                (a, b) = (&a[na..], &b[nb..]);
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                (a, b) = (&a[1..], &b[1..]);
            }
        }
    }
}

/// A column name without its common prefixes, for compact labels.
fn short(col: &str) -> &str {
    col.strip_prefix("control_")
        .or_else(|| col.strip_prefix("trajectory_"))
        .unwrap_or(col)
}

/// One panel's aggregate while streaming.
struct PanelState {
    agg: Aggregate,
    /// Per (line, x) cell, its first row's values of the candidates: a
    /// parameter is "averaged over" only if it differs between rows of one
    /// cell.
    first: HashMap<(String, Key), Vec<OwnedCell>>,
    differs: Vec<bool>,
}

/// One figure's streaming state: where its columns are, its panels.
struct FigureState {
    x: usize,
    y: usize,
    by: Vec<usize>,
    facet: Vec<usize>,
    /// The parameters that may be averaged over (not x, lines or panels).
    candidates: Vec<String>,
    at: Vec<usize>,
    panels: HashMap<String, PanelState>,
}

impl FigureState {
    /// Folds a batch; `steady[c]`: column `c` holds one value in the whole
    /// batch, the one it held in every batch before (it cannot differ
    /// within a cell here).
    fn observe(
        &mut self,
        t: &ResultsTable,
        p: &Projection,
        rows: &Rows,
        (ok, sat): (usize, usize),
        steady: &[bool],
    ) {
        for i in 0..rows.len() {
            let panel = if self.facet.is_empty() {
                String::new()
            } else {
                group_label(t, p, rows, &self.facet, i)
            };
            let n = self.candidates.len();
            let st = self.panels.entry(panel).or_insert_with(|| PanelState {
                agg: Aggregate {
                    lines: BTreeMap::new(),
                    saturated: BTreeMap::new(),
                    skipped: 0,
                    averaged_over: Vec::new(),
                },
                first: HashMap::new(),
                differs: vec![false; n],
            });
            let x = rows.num(self.x, i).filter(|x| x.is_finite());
            let y = rows.num(self.y, i).filter(|y| y.is_finite());
            let (true, Some(x), Some(y)) = (rows.text(ok, i) == Some("ok"), x, y) else {
                st.agg.skipped += 1;
                continue;
            };
            let label = group_label(t, p, rows, &self.by, i);
            let first = st
                .first
                .entry((label.clone(), Key(x)))
                .or_insert_with(|| self.at.iter().map(|&c| t.owned(p, rows, c, i)).collect());
            for (k, d) in st.differs.iter_mut().enumerate() {
                if !*d && !steady[self.at[k]] {
                    let c = self.at[k];
                    *d = !same_label(rows.get(c, i), first[k].as_cell(), p.kind(c));
                }
            }
            if rows.num(sat, i).is_some_and(|s| s > 0.0) {
                *st.agg
                    .saturated
                    .entry(label.clone())
                    .or_default()
                    .entry(Key(x))
                    .or_insert(0) += 1;
            }
            let e = st
                .agg
                .lines
                .entry(label)
                .or_default()
                .entry(Key(x))
                .or_insert((0.0, 0));
            e.0 += y;
            e.1 += 1;
        }
    }

    /// The panels' aggregates, each line's sums turned into means.
    fn finish(self) -> HashMap<String, Aggregate> {
        let candidates = self.candidates;
        self.panels
            .into_iter()
            .map(|(panel, mut st)| {
                for line in st.agg.lines.values_mut() {
                    for v in line.values_mut() {
                        v.0 /= v.1 as f64;
                    }
                }
                st.agg.averaged_over = candidates
                    .iter()
                    .zip(&st.differs)
                    .filter(|(_, d)| **d)
                    .map(|(c, _)| c.clone())
                    .collect();
                (panel, st.agg)
            })
            .collect()
    }
}

/// Every figure of `specs` (name, what to plot) from one pass over the
/// results: per figure, per panel, per line and x the mean of the ok
/// cases' values (only cases with status ok and a finite value count),
/// never the rows themselves.
pub fn figures(t: &ResultsTable, specs: &[(String, PlotSpec)]) -> Result<Vec<Figure>, ReportError> {
    for (_, spec) in specs {
        if !t.is_numeric(&spec.x) {
            return Err(ReportError::not_numeric(
                &spec.x,
                " and cannot be the x axis",
            ));
        }
        if !t.is_numeric(&spec.y) {
            return Err(ReportError::not_numeric(&spec.y, " and cannot be plotted"));
        }
    }
    // Every parameter column may be averaged over (one that never varies
    // never differs within a cell).
    let parameters: Vec<String> = t.parameter_columns().to_vec();
    let wanted: Vec<&str> = ["status", "saturated_periods"]
        .into_iter()
        .chain(specs.iter().flat_map(|(_, s)| {
            [s.x.as_str(), s.y.as_str()]
                .into_iter()
                .chain(s.by.iter().map(String::as_str))
                .chain(s.facet.iter().map(String::as_str))
        }))
        .chain(parameters.iter().map(String::as_str))
        .collect();
    let p = Projection::new(t, wanted);
    let mut states: Vec<FigureState> = specs
        .iter()
        .map(|(_, spec)| {
            let candidates: Vec<String> = parameters
                .iter()
                .filter(|c| **c != spec.x && !spec.by.contains(c) && !spec.facet.contains(c))
                .cloned()
                .collect();
            FigureState {
                x: p.index(&spec.x),
                y: p.index(&spec.y),
                by: spec.by.iter().map(|c| p.index(c)).collect(),
                facet: spec.facet.iter().map(|c| p.index(c)).collect(),
                at: candidates.iter().map(|c| p.index(c)).collect(),
                candidates,
                panels: HashMap::new(),
            }
        })
        .collect();
    let (ok, sat) = (p.index("status"), p.index("saturated_periods"));
    // Each column's first value, and whether it has held it in every row.
    let mut first: Vec<Option<OwnedCell>> = vec![None; p.names().len()];
    let mut steady = vec![true; p.names().len()];
    t.scan(&p, |rows| {
        if rows.is_empty() {
            return Ok(());
        }
        for (c, (f, s)) in first.iter_mut().zip(&mut steady).enumerate() {
            let f = f.get_or_insert_with(|| rows.get(c, 0).to_owned());
            *s = *s && rows.all_equal(c, f.as_cell());
        }
        for st in &mut states {
            st.observe(t, &p, rows, (ok, sat), &steady);
        }
        Ok(())
    })?;
    specs
        .iter()
        .zip(states)
        .map(|((name, spec), st)| {
            let mut panels = st.finish();
            let aggs: Vec<(String, Aggregate)> = if spec.facet.is_empty() {
                let agg = panels.remove("").unwrap_or(Aggregate {
                    lines: BTreeMap::new(),
                    saturated: BTreeMap::new(),
                    skipped: 0,
                    averaged_over: Vec::new(),
                });
                vec![(String::new(), agg)]
            } else {
                let mut facets: Vec<(String, Aggregate)> = panels.into_iter().collect();
                facets.sort_by(|a, b| a.0.cmp(&b.0));
                facets.sort_by(|a, b| label_order(&a.0, &b.0));
                facets
            };
            assemble(t, name, spec, aggs)
        })
        .collect()
}

/// One figure ([`figures`] of one).
pub fn figure(t: &ResultsTable, name: &str, spec: &PlotSpec) -> Result<Figure, ReportError> {
    let mut out = figures(t, &[(name.to_string(), spec.clone())])?;
    Ok(out.pop().expect("one figure per spec"))
}

/// Whether an axis over `values` should be logarithmic: positive and
/// spanning at least 20× (non-finite values ignored).
pub(crate) fn wants_log(values: impl Iterator<Item = f64>) -> bool {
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

/// [`axis_label`] as Markdown: the column and its unit (text from the
/// inputs) escaped, the brackets around the unit kept.
fn axis_label_md(t: &ResultsTable, col: &str) -> String {
    let unit = t.unit(col);
    if unit.is_empty() {
        markdown(col)
    } else {
        format!("{} [{}]", markdown(col), markdown(unit))
    }
}

/// A finished figure: the plot and its markdown table.
pub struct Figure {
    pub name: String,
    pub plot: LinePlot,
    pub markdown: String,
}

/// A figure from its panels' aggregates (panels in reading order).
fn assemble(
    t: &ResultsTable,
    name: &str,
    spec: &PlotSpec,
    aggs: Vec<(String, Aggregate)>,
) -> Result<Figure, ReportError> {
    let aggs: Vec<(String, Aggregate)> = aggs
        .into_iter()
        .filter(|(_, a)| !a.lines.is_empty() || spec.facet.is_empty())
        .collect();
    if aggs.iter().all(|(_, a)| a.lines.is_empty()) {
        return Err(ReportError::NothingToPlot {
            column: spec.y.clone(),
        });
    }
    let xs: Vec<f64> = aggs
        .iter()
        .flat_map(|(_, a)| a.lines.values().flat_map(|l| l.keys().map(|k| k.0)))
        .collect();
    let ys: Vec<f64> = aggs
        .iter()
        .flat_map(|(_, a)| a.lines.values().flat_map(|l| l.values().map(|v| v.0)))
        .collect();
    let log_x = spec.log_x.unwrap_or_else(|| wants_log(xs.iter().copied()));
    let log_y = spec.log_y.unwrap_or_else(|| wants_log(ys.iter().copied()));
    // Each piece of text from the inputs (names, units, values) as the
    // figure draws it, and escaped for the Markdown.
    let legend = |esc: &dyn Fn(&str) -> String| {
        spec.by
            .iter()
            .map(|b| match t.unit(b) {
                "" => esc(short(b)),
                u => format!("{} [{}]", esc(short(b)), esc(u)),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (legend_title, legend_md) = (legend(&|s| s.to_string()), legend(&markdown));
    let facet_name = spec
        .facet
        .iter()
        .map(|f| short(f))
        .collect::<Vec<_>>()
        .join(", ");
    // One facet parameter with a unit: `move_time = 0.3 s`.
    let facet_unit = match spec.facet.as_slice() {
        [one] if !t.unit(one).is_empty() => format!(" {}", t.unit(one)),
        _ => String::new(),
    };
    let mut panels: Vec<Panel> = Vec::new();
    let mut md = String::new();
    for (facet, agg) in &aggs {
        let series = panel_series(agg);
        if !spec.facet.is_empty() {
            md.push_str(&format!(
                "**{} = {}{}**\n\n",
                markdown(&facet_name),
                markdown(facet),
                markdown(&facet_unit)
            ));
        }
        md.push_str(&panel_table(t, spec, agg, &legend_md));
        md.push('\n');
        panels.push(Panel {
            title: if spec.facet.is_empty() {
                String::new()
            } else {
                format!("{facet_name} = {facet}{facet_unit}")
            },
            series,
        });
    }
    // The legend: every line label of any panel, in reading order.
    let mut labels: Vec<String> = panels
        .iter()
        .flat_map(|p| p.series.iter().map(|s| s.label.clone()))
        .collect();
    labels.sort_by(|a, b| label_order(a, b));
    labels.dedup();
    let all_series: Vec<&Series> = panels.iter().flat_map(|p| &p.series).collect();
    // Points a log axis cannot show (x or y ≤ 0).
    let hidden = all_series
        .iter()
        .flat_map(|s| &s.points)
        .filter(|(x, y)| (log_x && *x <= 0.0) || (log_y && *y <= 0.0))
        .count();
    let identical = all_series
        .iter()
        .find(|s| s.label.contains("(identical to "))
        .map(|s| s.label.clone());
    let title = spec
        .title
        .clone()
        .unwrap_or_else(|| format!("{}: {} vs {}", t.study_name, spec.y, spec.x));
    // One panel: its lines. Panels: the legend's entries, and the panels.
    let (series, panels) = if spec.facet.is_empty() {
        (
            panels.pop().map(|p| p.series).unwrap_or_default(),
            Vec::new(),
        )
    } else {
        let entries = labels
            .iter()
            .map(|l| Series {
                label: l.clone(),
                points: Vec::new(),
                marked: Vec::new(),
            })
            .collect();
        (entries, panels)
    };
    let plot = LinePlot {
        title,
        x_label: axis_label(t, &spec.x),
        y_label: axis_label(t, &spec.y),
        log_x,
        log_y,
        legend_title,
        series,
        panels,
    };
    md.push_str(&format!(
        "Values: {} (mean over cases with status ok).",
        axis_label_md(t, &spec.y)
    ));
    let mut averaged: Vec<String> = Vec::new();
    for (_, a) in &aggs {
        for c in &a.averaged_over {
            if !averaged.contains(c) {
                averaged.push(c.clone());
            }
        }
    }
    if !averaged.is_empty() {
        let names: Vec<String> = averaged.iter().map(|c| markdown(c)).collect();
        md.push_str(&format!(" Averaged over: {}.", names.join(", ")));
    }
    let skipped: usize = aggs.iter().map(|(_, a)| a.skipped).sum();
    if skipped > 0 {
        md.push_str(&format!(
            " {skipped} case(s) left out (not ok or no value)."
        ));
    }
    if aggs
        .iter()
        .any(|(_, a)| a.saturated.values().any(|m| !m.is_empty()))
    {
        md.push_str(" A cell marked *k/n averages n cases of which k saturated (a command clipped in at least one period); the figure rings those points.");
    }
    if hidden > 0 {
        md.push_str(&format!(
            " {hidden} point(s) at or below zero are in the table but not in the figure: its log axis cannot show them."
        ));
    }
    if let Some(label) = identical {
        md.push_str(&format!(
            " Some lines coincide exactly ({}); the legend says which.",
            markdown(&label)
        ));
    }
    if let Some(note) = &t.incomplete {
        md.push_str(&format!(" Warning: {}.", markdown(note)));
    }
    md.push('\n');
    Ok(Figure {
        name: name.to_string(),
        plot,
        markdown: md,
    })
}

/// One panel's lines, in reading order; a line drawn exactly over an
/// earlier one is labelled as such.
fn panel_series(agg: &Aggregate) -> Vec<Series> {
    let mut labels: Vec<&String> = agg.lines.keys().collect();
    labels.sort_by(|a, b| label_order(a, b));
    let mut series: Vec<Series> = labels
        .iter()
        .map(|label| Series {
            label: (*label).clone(),
            points: agg.lines[*label].iter().map(|(k, v)| (k.0, v.0)).collect(),
            marked: agg.lines[*label]
                .keys()
                .map(|k| agg.saturated.get(*label).is_some_and(|m| m.contains_key(k)))
                .collect(),
        })
        .collect();
    for i in 1..series.len() {
        if let Some(j) = (0..i).find(|&j| series[j].points == series[i].points) {
            let same = series[j].label.clone();
            series[i].label = format!("{} (identical to {same})", series[i].label);
        }
    }
    series
}

/// One panel's markdown table: one row per x, one column per line; the
/// corner cell names both (`x ↓ · lines →`). `lines_name` is Markdown
/// already; the line labels are escaped here.
fn panel_table(t: &ResultsTable, spec: &PlotSpec, agg: &Aggregate, lines_name: &str) -> String {
    let mut labels: Vec<&String> = agg.lines.keys().collect();
    labels.sort_by(|a, b| label_order(a, b));
    let mut all_x: Vec<Key> = agg.lines.values().flat_map(|l| l.keys().copied()).collect();
    all_x.sort();
    all_x.dedup();
    let corner = if lines_name.is_empty() {
        axis_label_md(t, &spec.x)
    } else {
        format!("{} ↓ · {lines_name} →", axis_label_md(t, &spec.x))
    };
    let mut md = format!(
        "| {corner} | {} |\n|---|{}\n",
        labels
            .iter()
            .map(|l| markdown(l))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(labels.len())
    );
    // Each column's numbers in one notation (format_column).
    let columns: Vec<Vec<String>> = labels
        .iter()
        .map(|l| {
            let values: Vec<f64> = all_x
                .iter()
                .filter_map(|x| agg.lines[*l].get(x).map(|v| v.0))
                .collect();
            let mut written = format_column(&values).into_iter();
            all_x
                .iter()
                .map(|x| match agg.lines[*l].get(x) {
                    None => "—".into(),
                    Some(v) => {
                        let number = written.next().expect("one per value");
                        match agg.saturated.get(*l).and_then(|m| m.get(x)) {
                            Some(k) => format!("{number} *{k}/{}", v.1),
                            None => number,
                        }
                    }
                })
                .collect()
        })
        .collect();
    for (row, x) in all_x.iter().enumerate() {
        let cells: Vec<String> = columns.iter().map(|c| c[row].clone()).collect();
        md.push_str(&format!(
            "| {} | {} |\n",
            format_number(x.0),
            cells.join(" | ")
        ));
    }
    md
}

/// Most lines a figure's legend holds; a parameter with more values is
/// never drawn as lines.
pub const MAX_LINES: usize = 12;
/// Most panels of a faceted figure; parameters whose combinations would
/// make more are averaged over, and the table says so.
pub const MAX_PANELS: usize = 12;

/// The figures for a study: those its `[report]` declares, or else the
/// default that follows the sweep. Of the parameters the study sweeps (its
/// axes and samples, never `[derive]`d ones):
/// - x is the numeric one with the most values (the first on a tie);
/// - lines are the next with the most values that a legend can hold (at
///   most [`MAX_LINES`]);
/// - every other one facets the figure into small multiples, one panel per
///   combination, as long as they make at most [`MAX_PANELS`] panels
///   (parameters with the fewest values first); what does not fit is
///   averaged over, and the figure's table says over what.
pub fn default_specs(t: &ResultsTable) -> Result<Vec<(String, PlotSpec)>, ReportError> {
    if let Some(decl) = t.report.as_ref().filter(|d| !d.figures.is_empty()) {
        return decl
            .figures
            .iter()
            .map(|f| {
                let resolve = |names: &[String]| {
                    names
                        .iter()
                        .map(|b| t.resolve_key(b))
                        .collect::<Result<Vec<_>, _>>()
                };
                Ok((
                    f.name.clone(),
                    PlotSpec {
                        x: t.resolve_key(&f.plot.x)?,
                        y: t.resolve_key(&f.plot.y)?,
                        by: resolve(&f.plot.by)?,
                        facet: resolve(&f.plot.facet)?,
                        ..f.plot.clone()
                    },
                ))
            })
            .collect();
    }
    // One pass: which swept parameters vary, and how many values each has.
    let mut variation = t.swept_variation();
    let watched: Vec<String> = variation.columns().map(String::from).collect();
    let mut distinct = Distinct::new(t, &watched);
    let p = Projection::new(t, watched.iter().map(String::as_str));
    t.scan(&p, |rows| {
        variation.observe(&p, rows);
        distinct.observe(&p, rows);
        Ok(())
    })?;
    let swept: Vec<String> = variation.swept_columns(t);
    let counts: Vec<usize> = swept.iter().map(|c| distinct.count(c)).collect();
    // The first with the most values: max_by_key keeps the last on a tie.
    let pick = |ok: &dyn Fn(usize) -> bool| -> Option<usize> {
        (0..swept.len())
            .filter(|&k| ok(k))
            .fold(None, |best: Option<usize>, k| match best {
                Some(b) if counts[b] >= counts[k] => Some(b),
                _ => Some(k),
            })
    };
    let Some(x) = pick(&|k| t.is_numeric(&swept[k])) else {
        return Ok(vec![]);
    };
    let line = pick(&|k| k != x && counts[k] <= MAX_LINES);
    let mut rest: Vec<usize> = (0..swept.len())
        .filter(|&k| k != x && Some(k) != line)
        .collect();
    rest.sort_by_key(|&k| (counts[k], k));
    let mut facet = Vec::new();
    let mut panels = 1;
    for k in rest {
        if panels * counts[k] <= MAX_PANELS {
            panels *= counts[k];
            facet.push(k);
        }
    }
    facet.sort();
    let by: Vec<String> = line.map(|k| swept[k].clone()).into_iter().collect();
    let facet: Vec<String> = facet.into_iter().map(|k| swept[k].clone()).collect();
    Ok(["msqerr1", "msqerr2"]
        .iter()
        .map(|y| {
            (
                y.to_string(),
                PlotSpec {
                    x: swept[x].clone(),
                    y: y.to_string(),
                    by: by.clone(),
                    facet: facet.clone(),
                    log_x: None,
                    log_y: None,
                    title: None,
                },
            )
        })
        .collect())
}

/// A comparison's cells, streamed: per (row, metric, by value) the sum and
/// count of the ok cases' values and which parameters differ among them.
struct ComparisonCells {
    cells: HashMap<(usize, usize, String), ComparisonCell>,
    by_values: Vec<String>,
    /// The parameters that may be averaged over, in column order.
    varying: Vec<String>,
}

/// One (comparison row, metric, by value) cell: the sum and count of its
/// cases' values, its first case's varying values, which differ.
struct ComparisonCell {
    sum: f64,
    cases: usize,
    first: Vec<OwnedCell>,
    differs: Vec<bool>,
}

impl ComparisonCells {
    fn read(
        t: &ResultsTable,
        c: &ComparisonDecl,
        key_cols: &[String],
        metric_cols: &[String],
        by_col: Option<&String>,
    ) -> Result<Self, ReportError> {
        let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300);
        // Parameters that may differ between cases averaged into one cell
        // (one that never varies never differs).
        let varying: Vec<String> = t
            .parameter_columns()
            .iter()
            .filter(|v| !key_cols.contains(*v) && by_col != Some(*v))
            .cloned()
            .collect();
        let wanted: Vec<&str> = ["status"]
            .into_iter()
            .chain(key_cols.iter().map(String::as_str))
            .chain(metric_cols.iter().map(String::as_str))
            .chain(by_col.map(String::as_str))
            .chain(varying.iter().map(String::as_str))
            .collect();
        let p = Projection::new(t, wanted);
        let keys: Vec<usize> = key_cols.iter().map(|k| p.index(k)).collect();
        let metrics: Vec<usize> = metric_cols.iter().map(|m| p.index(m)).collect();
        let by = by_col.map(|b| p.index(b));
        let at: Vec<usize> = varying.iter().map(|v| p.index(v)).collect();
        let status = p.index("status");
        let mut cells: HashMap<(usize, usize, String), ComparisonCell> = HashMap::new();
        let mut by_values: std::collections::BTreeSet<String> = std::collections::BTreeSet::new();
        t.scan(&p, |rows| {
            for i in 0..rows.len() {
                let b = by.map_or(String::new(), |b| t.label(&p, rows, b, i));
                if !by_values.contains(&b) {
                    by_values.insert(b.clone());
                }
                if rows.text(status, i) != Some("ok") {
                    continue;
                }
                for (r, row) in c.rows.iter().enumerate() {
                    let matches = keys
                        .iter()
                        .zip(&row.keys)
                        .all(|(&col, v)| rows.num(col, i).is_some_and(|x| same(x, *v)));
                    if !matches {
                        continue;
                    }
                    for (m, &col) in metrics.iter().enumerate() {
                        let Some(value) = rows.num(col, i).filter(|x| x.is_finite()) else {
                            continue;
                        };
                        let cell =
                            cells
                                .entry((r, m, b.clone()))
                                .or_insert_with(|| ComparisonCell {
                                    sum: 0.0,
                                    cases: 0,
                                    first: at.iter().map(|&v| t.owned(&p, rows, v, i)).collect(),
                                    differs: vec![false; at.len()],
                                });
                        cell.sum += value;
                        cell.cases += 1;
                        for (k, d) in cell.differs.iter_mut().enumerate() {
                            if !*d {
                                *d = !same_label(
                                    rows.get(at[k], i),
                                    cell.first[k].as_cell(),
                                    p.kind(at[k]),
                                );
                            }
                        }
                    }
                }
            }
            Ok(())
        })?;
        let by_values: Vec<String> = if by_col.is_some() {
            by_values.into_iter().collect()
        } else {
            vec![String::new()]
        };
        Ok(ComparisonCells {
            cells,
            by_values,
            varying,
        })
    }

    /// The mean of cell (row `r`, metric `m`, by value `by`), adding to
    /// `averaged` the parameters that differ among its cases.
    fn mean(&self, r: usize, m: usize, by: &str, averaged: &mut Vec<String>) -> Option<f64> {
        let cell = self.cells.get(&(r, m, by.to_string()))?;
        for (v, d) in self.varying.iter().zip(&cell.differs) {
            if *d && !averaged.contains(v) {
                averaged.push(v.clone());
            }
        }
        Some(cell.sum / cell.cases as f64)
    }
}

/// The comparison table a study declares: one row per declared row (its key
/// values), for each metric the reference value and ours (the mean over ok
/// cases with those key values, one column per value of `by`).
pub fn comparison_markdown(t: &ResultsTable, c: &ComparisonDecl) -> Result<String, ReportError> {
    let key_cols: Vec<String> = c
        .keys
        .iter()
        .map(|k| t.resolve_key(k))
        .collect::<Result<_, _>>()?;
    if let Some(k) = key_cols.iter().find(|k| !t.is_numeric(k)) {
        return Err(ReportError::not_numeric(
            k,
            " and cannot name a comparison row",
        ));
    }
    let metric_cols: Vec<String> = c
        .metrics
        .iter()
        .map(|m| t.resolve_key(m))
        .collect::<Result<_, _>>()?;
    if let Some(m) = metric_cols.iter().find(|m| !t.is_numeric(m)) {
        return Err(ReportError::not_numeric(m, " and cannot be compared"));
    }
    let by_col = c.by.as_deref().map(|b| t.resolve_key(b)).transpose()?;
    let read = ComparisonCells::read(t, c, &key_cols, &metric_cols, by_col.as_ref())?;
    let by_values = &read.by_values;
    // Parameters that differ between cases averaged into one cell, in the
    // order the cells are read.
    let mut averaged: Vec<String> = Vec::new();
    let mut header: Vec<String> = c.keys.iter().map(|k| markdown(k)).collect();
    for m in &c.metrics {
        let m = markdown(m);
        header.push(format!("{m} {}", markdown(&c.reference)));
        for b in by_values {
            header.push(if b.is_empty() {
                format!("{m} ours")
            } else {
                format!("{m} ours ({})", markdown(b))
            });
        }
    }
    let mut md = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for (r, row) in c.rows.iter().enumerate() {
        let mut cells: Vec<String> = row.keys.iter().map(|v| format_number(*v)).collect();
        for m in 0..c.metrics.len() {
            cells.push(
                // As given in the study file (shortest exact form).
                row.reference[m]
                    .map(|v| v.to_string())
                    .unwrap_or_else(|| "—".into()),
            );
            for b in by_values {
                cells.push(
                    read.mean(r, m, b, &mut averaged)
                        .map(|v| format!("{v:.3e}"))
                        .unwrap_or_else(|| "—".into()),
                );
            }
        }
        md.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    md.push_str("\nOurs: the case with status ok and the row's values");
    if !averaged.is_empty() {
        let names: Vec<String> = averaged.iter().map(|c| markdown(c)).collect();
        md.push_str(&format!(
            " (the mean of several, which differ in {})",
            names.join(", ")
        ));
    }
    md.push_str("; — where none.\n");
    Ok(md)
}

/// `name` when it can be a file stem inside the report's folder (letters,
/// digits, `-` and `_`, as a study file's figure names are): a name from a
/// results folder's copy or columns never writes elsewhere.
fn file_stem(name: &str) -> Result<&str, ReportError> {
    let plain = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if plain {
        Ok(name)
    } else {
        Err(ReportError::FileStem {
            name: armsweep_study::text::visible(name).into_owned(),
        })
    }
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
        markdown(&t.study_name),
        t.rows
    );
    if let Some(note) = &t.incomplete {
        index.push_str(&format!("\n**Warning: {}.**\n", markdown(note)));
    }
    if let Some(c) = t.report.as_ref().and_then(|r| r.comparison.as_ref()) {
        let md = comparison_markdown(t, c)?;
        // The note is prose: each of its lines escaped, the lines kept.
        let note = if c.note.is_empty() {
            String::new()
        } else {
            let lines: Vec<String> = c.note.trim_end().lines().map(markdown).collect();
            format!("\n{}\n", lines.join("\n"))
        };
        let title = markdown(&c.title);
        index.push_str(&format!("\n## {title}\n\n{md}{note}"));
        let file = format!("{}.md", file_stem(&c.name)?);
        write_text(&out.join(&file), &format!("# {title}\n\n{md}{note}"))?;
        written.push(file);
    }
    for f in figures {
        let name = file_stem(&f.name)?;
        f.plot.write(&out.join(name))?;
        written.push(format!("{name}.svg"));
        written.push(format!("{name}.png"));
        let title = markdown(&f.plot.title);
        index.push_str(&format!(
            "\n## {title}\n\n![{title}]({name}.svg)\n\n{}",
            f.markdown
        ));
    }
    write_text(&out.join("report.md"), &index)?;
    written.push("report.md".into());
    Ok(written)
}

#[cfg(test)]
mod stem_tests {
    #[test]
    fn a_report_file_is_named_by_a_plain_stem_only() {
        assert_eq!(super::file_stem("msqerr1").unwrap(), "msqerr1");
        assert_eq!(super::file_stem("by-omega_2").unwrap(), "by-omega_2");
        for bad in ["", "../up", "a/b", ".hidden", "a b", "x\u{1b}"] {
            assert!(super::file_stem(bad).is_err(), "{bad:?}");
        }
    }
}

#[cfg(test)]
mod order_tests {
    use super::label_order;
    use std::cmp::Ordering::*;

    #[test]
    fn labels_read_in_number_order() {
        assert_eq!(label_order("M-60", "M-120"), Less);
        assert_eq!(label_order("M-750", "M-120"), Greater);
        assert_eq!(label_order("121", "1102"), Less);
        assert_eq!(label_order("10, rk4", "10, linear"), Greater);
        assert_eq!(label_order("0.5, b", "2.33, a"), Less);
        assert_eq!(label_order("RE40", "RE40"), Equal);
        assert_eq!(label_order("a007", "a7"), Greater);
    }
}
