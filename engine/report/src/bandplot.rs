//! The two figures of `armsweep match` (SVG and PNG, drawn under temporary
//! names and then persisted):
//!
//! - a **feasibility map** per group: supply on x, demand on y, each tested
//!   cell coloured by its outcome (pass, saturation, metric, diverged,
//!   error; untested cells stay white);
//! - a **band plot**: `band_low`..`band_high` against demand, one shaded band
//!   per group, with censored edges drawn as open markers.
//!
//! An axis is logarithmic when its values are positive and span at least 20×.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::format::format_number;
use super::frontier::{BandRow, Outcome};
use super::plot::{log_ticks, wrap, write_figure, DrawResult, COLOURS};
use super::report::wants_log;
use crate::ReportError;
use armsweep_study::text::visible;

/// Axis labels (with units) of both figures.
pub struct Labels {
    pub title: String,
    pub supply: String,
    pub demand: String,
    pub legend_title: String,
    /// The `--require` expressions, in order (each failure has its colour).
    pub requirements: Vec<String>,
}

impl Labels {
    /// Every label as [`visible`] shows it: text from the inputs draws no
    /// control or invisible formatting character (plotters escapes `<`,
    /// `&` and quotes in the SVG itself).
    fn visible(&self) -> Labels {
        let v = |s: &str| visible(s).into_owned();
        Labels {
            title: v(&self.title),
            supply: v(&self.supply),
            demand: v(&self.demand),
            legend_title: v(&self.legend_title),
            requirements: self.requirements.iter().map(|r| v(r)).collect(),
        }
    }
}

fn outcome_colour(o: Outcome) -> RGBColor {
    match o {
        Outcome::Pass => RGBColor(44, 160, 44),
        Outcome::Saturation => RGBColor(214, 39, 40),
        Outcome::Metric => RGBColor(255, 187, 120),
        // Blues and teals, distinct from the other outcomes, cycling.
        Outcome::Requirement(k) => [
            RGBColor(31, 119, 180),
            RGBColor(23, 190, 207),
            RGBColor(174, 199, 232),
            RGBColor(0, 84, 110),
        ][k as usize % 4],
        Outcome::Diverged => RGBColor(148, 103, 189),
        Outcome::Error => RGBColor(60, 60, 60),
    }
}

/// Cell edges around sorted distinct `values`: midpoints (geometric on a
/// log axis), the ends extended by half a step.
fn edges(values: &[f64], log: bool) -> Vec<f64> {
    type Map = fn(f64) -> f64;
    let (f, inv): (Map, Map) = if log {
        (f64::ln, f64::exp)
    } else {
        (|x| x, |x| x)
    };
    let t: Vec<f64> = values.iter().map(|v| f(*v)).collect();
    let half = if t.len() > 1 {
        (t[t.len() - 1] - t[0]) / (2.0 * (t.len() - 1) as f64)
    } else {
        0.5
    };
    let mut e = vec![t[0] - half];
    for w in t.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    e.push(t[t.len() - 1] + half);
    e.into_iter().map(inv).collect()
}

fn distinct(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Most squares a feasibility map draws along an axis: past it, values are
/// binned ([`bin_width`]) and the legend says so.
pub const MAP_BINS: usize = 120;

/// How many consecutive tested values of an axis of `n` share one square.
pub fn bin_width(n: usize) -> usize {
    n.div_ceil(MAP_BINS).max(1)
}

/// One square of a feasibility map: its corners (supply, demand) and colour.
type Square = ((f64, f64), (f64, f64), RGBColor);

/// A feasibility map's squares, computed once for both its drawings.
struct MapCells {
    /// Distinct tested supplies and demands, ascending.
    supplies: usize,
    demands: usize,
    /// Each axis logarithmic.
    log: (bool, bool),
    /// The axes' ranges: (x0, x1, y0, y1).
    range: (f64, f64, f64, f64),
    /// Values per square along each axis ([`bin_width`]).
    bins: (usize, usize),
    /// Each square's corners and colour.
    squares: Vec<Square>,
}

impl MapCells {
    fn of(rows: &[&BandRow]) -> Option<Self> {
        let supplies = distinct(
            rows.iter()
                .flat_map(|r| r.cells.iter().map(|c| c.supply))
                .collect(),
        );
        let demands = distinct(rows.iter().map(|r| r.demand).collect());
        if supplies.is_empty() || demands.is_empty() {
            return None;
        }
        let (lx, ly) = (
            wants_log(supplies.iter().copied()),
            wants_log(demands.iter().copied()),
        );
        let (ex, ey) = (edges(&supplies, lx), edges(&demands, ly));
        // Past MAP_BINS values on an axis, consecutive values share a square
        // (each bin's worst outcome: a square passes only if all its cells do).
        let (bx, by) = (bin_width(supplies.len()), bin_width(demands.len()));
        let mut bins: std::collections::BTreeMap<(usize, usize), Outcome> = Default::default();
        for r in rows {
            let j = demands.partition_point(|d| d.total_cmp(&r.demand).is_lt());
            for c in &r.cells {
                let i = supplies.partition_point(|s| s.total_cmp(&c.supply).is_lt());
                // Row by row (demand), as the squares are drawn.
                let o = bins.entry((j / by, i / bx)).or_insert(c.outcome);
                *o = (*o).max(c.outcome);
            }
        }
        let squares = bins
            .into_iter()
            .map(|((j, i), o)| {
                let i1 = ((i + 1) * bx).min(supplies.len());
                let j1 = ((j + 1) * by).min(demands.len());
                (
                    (ex[i * bx], ey[j * by]),
                    (ex[i1], ey[j1]),
                    outcome_colour(o),
                )
            })
            .collect();
        Some(MapCells {
            supplies: supplies.len(),
            demands: demands.len(),
            log: (lx, ly),
            range: (ex[0], ex[ex.len() - 1], ey[0], ey[ey.len() - 1]),
            bins: (bx, by),
            squares,
        })
    }
}

/// Writes the feasibility map of one group's rows to `stem.svg|png`.
pub fn feasibility_map(rows: &[&BandRow], labels: &Labels, stem: &Path) -> Result<(), ReportError> {
    let labels = &labels.visible();
    let map = &MapCells::of(rows);
    write_figure(stem, &|area| map_on(area, map, labels), &|area| {
        map_on(area, map, labels)
    })
}

fn map_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &Option<MapCells>,
    labels: &Labels,
) -> DrawResult {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (main, legend) = root.split_horizontally(760);
    let Some(map) = map else {
        return Ok(());
    };
    let (lx, ly) = map.log;
    let (x0, x1, y0, y1) = map.range;
    let (bx, by) = map.bins;
    let cells = &map.squares;
    let scale = |l: bool| if l { " (log scale)" } else { "" };
    let descs = (
        format!("{}{}", labels.supply, scale(lx)),
        format!("{}{}", labels.demand, scale(ly)),
    );
    macro_rules! chart {
        ($x:expr, $y:expr) => {{
            let mut chart = ChartBuilder::on(&main)
                .caption(&labels.title, ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(55)
                .y_label_area_size(80)
                .build_cartesian_2d($x, $y)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(descs.0.clone())
                .y_desc(descs.1.clone())
                .x_label_formatter(&|v: &f64| format_number(*v))
                .y_label_formatter(&|v: &f64| format_number(*v))
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .draw()
                .map_err(err)?;
            chart
                .draw_series(
                    cells
                        .iter()
                        .map(|(a, b, c)| Rectangle::new([*a, *b], c.filled())),
                )
                .map_err(err)?;
            chart
                .draw_series(
                    cells
                        .iter()
                        .map(|(a, b, _)| Rectangle::new([*a, *b], WHITE.stroke_width(1))),
                )
                .map_err(err)?;
        }};
    }
    match (lx, ly) {
        (true, true) => chart!(
            (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
            (y0..y1).log_scale().with_key_points(log_ticks(y0, y1))
        ),
        (true, false) => chart!(
            (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
            y0..y1
        ),
        (false, true) => chart!(
            x0..x1,
            (y0..y1).log_scale().with_key_points(log_ticks(y0, y1))
        ),
        (false, false) => chart!(x0..x1, y0..y1),
    }
    legend
        .draw(&Text::new(
            "outcome".to_string(),
            (10, 40),
            ("sans-serif", 16),
        ))
        .map_err(err)?;
    let mut entries = vec![
        (Outcome::Pass, "pass".to_string()),
        (Outcome::Saturation, "saturation".to_string()),
        (Outcome::Metric, "metric above threshold".to_string()),
    ];
    for (k, r) in labels.requirements.iter().enumerate() {
        entries.push((Outcome::Requirement(k.min(255) as u8), format!("fails {r}")));
    }
    entries.extend([
        (Outcome::Diverged, "diverged".to_string()),
        (Outcome::Error, "error".to_string()),
    ]);
    // Entries stack downwards; a long one (a requirement) wraps.
    let mut y = 70;
    for (o, name) in &entries {
        legend
            .draw(&Rectangle::new(
                [(10, y - 8), (34, y + 8)],
                outcome_colour(*o).filled(),
            ))
            .map_err(err)?;
        for line in wrap(name, 26) {
            legend
                .draw(&Text::new(line, (42, y - 8), ("sans-serif", 14)))
                .map_err(err)?;
            y += 18;
        }
        y += 8;
    }
    legend
        .draw(&Rectangle::new(
            [(10, y - 8), (34, y + 8)],
            BLACK.stroke_width(1),
        ))
        .map_err(err)?;
    legend
        .draw(&Text::new(
            "not tested".to_string(),
            (42, y - 8),
            ("sans-serif", 14),
        ))
        .map_err(err)?;
    if bx > 1 || by > 1 {
        let note = format!(
            "binned: each square is {bx} supply × {by} demand values tested ({} × {} in all), coloured by its worst outcome",
            map.supplies, map.demands
        );
        y += 36;
        for line in wrap(&note, 30) {
            legend
                .draw(&Text::new(line, (10, y - 8), ("sans-serif", 14)))
                .map_err(err)?;
            y += 18;
        }
    }
    Ok(())
}

/// Writes the band plot of every group to `stem.svg|png`: `groups` pairs a
/// legend label with that group's rows.
pub fn band_plot(
    groups: &[(String, Vec<&BandRow>)],
    labels: &Labels,
    stem: &Path,
) -> Result<(), ReportError> {
    let labels = &labels.visible();
    let groups: &[(String, Vec<&BandRow>)] = &groups
        .iter()
        .map(|(label, rows)| (visible(label).into_owned(), rows.clone()))
        .collect::<Vec<_>>();
    write_figure(stem, &|area| bands_on(area, groups, labels), &|area| {
        bands_on(area, groups, labels)
    })
}

fn bands_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    groups: &[(String, Vec<&BandRow>)],
    labels: &Labels,
) -> DrawResult {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (main, legend) = root.split_horizontally(760);
    let demands: Vec<f64> = groups
        .iter()
        .flat_map(|(_, r)| r.iter().map(|r| r.demand))
        .collect();
    let supplies: Vec<f64> = groups
        .iter()
        .flat_map(|(_, r)| r.iter().flat_map(|r| r.cells.iter().map(|c| c.supply)))
        .collect();
    if demands.is_empty() || supplies.is_empty() {
        return Ok(());
    }
    let (lx, ly) = (
        wants_log(demands.iter().copied()),
        wants_log(supplies.iter().copied()),
    );
    let span = |v: &[f64], log: bool| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if log {
            let r = (hi / lo).max(1.0 + 1e-9).powf(0.05);
            (lo / r, hi * r)
        } else {
            let d = (hi - lo).max(1e-9) * 0.05;
            (lo - d, hi + d)
        }
    };
    let (x0, x1) = span(&demands, lx);
    let (y0, y1) = span(&supplies, ly);
    let scale = |l: bool| if l { " (log scale)" } else { "" };
    let descs = (
        format!("{}{}", labels.demand, scale(lx)),
        format!("{}{}", labels.supply, scale(ly)),
    );
    macro_rules! chart {
        ($x:expr, $y:expr) => {{
            let mut chart = ChartBuilder::on(&main)
                .caption(&labels.title, ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(55)
                .y_label_area_size(80)
                .build_cartesian_2d($x, $y)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(descs.0.clone())
                .y_desc(descs.1.clone())
                .x_label_formatter(&|v: &f64| format_number(*v))
                .y_label_formatter(&|v: &f64| format_number(*v))
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            for (k, (_, rows)) in groups.iter().enumerate() {
                let c = COLOURS[k % COLOURS.len()];
                let with: Vec<(f64, &super::frontier::Band)> = rows
                    .iter()
                    .filter_map(|r| r.band.as_ref().map(|b| (r.demand, b)))
                    .collect();
                if with.is_empty() {
                    continue;
                }
                // The shaded band: up along band_high, back along band_low.
                let mut outline: Vec<(f64, f64)> = with.iter().map(|(d, b)| (*d, b.high)).collect();
                outline.extend(with.iter().rev().map(|(d, b)| (*d, b.low)));
                chart
                    .draw_series(std::iter::once(Polygon::new(outline, c.mix(0.18).filled())))
                    .map_err(err)?;
                for edge in [0, 1] {
                    let pts: Vec<(f64, f64)> = with
                        .iter()
                        .map(|(d, b)| (*d, if edge == 0 { b.low } else { b.high }))
                        .collect();
                    chart
                        .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                        .map_err(err)?;
                }
                // Edges: filled where the study found them, open where censored.
                for (d, b) in &with {
                    for (v, censored) in [(b.low, b.low_censored), (b.high, b.high_censored)] {
                        let style = if censored {
                            c.stroke_width(2)
                        } else {
                            c.filled()
                        };
                        chart
                            .draw_series(std::iter::once(Circle::new((*d, v), 5, style)))
                            .map_err(err)?;
                    }
                }
            }
        }};
    }
    match (lx, ly) {
        (true, true) => chart!(
            (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
            (y0..y1).log_scale().with_key_points(log_ticks(y0, y1))
        ),
        (true, false) => chart!(
            (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
            y0..y1
        ),
        (false, true) => chart!(
            x0..x1,
            (y0..y1).log_scale().with_key_points(log_ticks(y0, y1))
        ),
        (false, false) => chart!(x0..x1, y0..y1),
    }
    legend
        .draw(&Text::new(
            labels.legend_title.clone(),
            (10, 40),
            ("sans-serif", 16),
        ))
        .map_err(err)?;
    for (k, (label, _)) in groups.iter().enumerate() {
        let y = 70 + 24 * k as i32;
        let c = COLOURS[k % COLOURS.len()];
        legend
            .draw(&Rectangle::new(
                [(10, y - 7), (40, y + 7)],
                c.mix(0.4).filled(),
            ))
            .map_err(err)?;
        legend
            .draw(&Text::new(label.clone(), (48, y - 8), ("sans-serif", 14)))
            .map_err(err)?;
    }
    let y = 70 + 24 * groups.len() as i32 + 16;
    legend
        .draw(&Circle::new((25, y), 5, BLACK.filled()))
        .map_err(err)?;
    legend
        .draw(&Text::new(
            "edge found".to_string(),
            (48, y - 8),
            ("sans-serif", 14),
        ))
        .map_err(err)?;
    legend
        .draw(&Circle::new((25, y + 24), 5, BLACK.stroke_width(2)))
        .map_err(err)?;
    legend
        .draw(&Text::new(
            "edge censored".to_string(),
            (48, y + 16),
            ("sans-serif", 14),
        ))
        .map_err(err)?;
    Ok(())
}
