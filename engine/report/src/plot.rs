//! Line figures (SVG and PNG) with plotters: one line per series, axes with
//! units, optional log scales, and the legend in its own panel beside the
//! plot so it never covers data.
//!
//! Log axes are drawn by plotting log10 of the data on linear axes and
//! labelling ticks with the original values.

use std::path::Path;
use std::sync::Once;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::format::format_number;
use crate::ReportError;
use armsweep_study::text::visible;
use armsweep_study::{persist, temporary_sibling_keeping_extension};

/// One line.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    /// (x, y) points, in x order.
    pub points: Vec<(f64, f64)>,
    /// Points to ring in black (saturated cells); empty means none.
    pub marked: Vec<bool>,
}

/// A figure with several lines.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    /// Title of the legend (what distinguishes the lines).
    pub legend_title: String,
    /// The lines (one panel), or with `panels` the legend's entries: a
    /// panel's series take the colour and marker of the entry with their
    /// label.
    pub series: Vec<Series>,
    /// Small multiples sharing axes and legend; empty: one plot of `series`.
    pub panels: Vec<Panel>,
}

/// One panel of a faceted figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// What the panel holds fixed, e.g. `payload_error = 0.1`.
    pub title: String,
    pub series: Vec<Series>,
}

/// Panels per row of a faceted figure of `n` panels: the nearest to a
/// square grid (2 for 4 panels, 3 for 5 to 9, 4 for 10 to 16).
fn panel_columns(n: usize) -> usize {
    (1..).find(|c| c * c >= n).unwrap_or(1)
}

/// Line colours, in order (also the band plot's).
pub(crate) const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Embedded DejaVu Sans: no system fonts needed.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// `text` broken at spaces into lines of at most `width` characters (a
/// longer word stands on its own line): legend titles and entries wrap
/// instead of running out of the figure.
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        match lines.last_mut() {
            Some(l) if l.chars().count() + 1 + word.chars().count() <= width => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    if lines.is_empty() {
        lines.push(String::new());
    }
    lines
}

/// A comma-separated list (a legend title naming several parameters) in
/// lines of at most `width` characters, broken after commas where it can
/// be, and inside an item ([`wrap`]) only when one is longer than a line.
pub fn wrap_list(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let items: Vec<&str> = text.split(", ").collect();
    for (k, item) in items.iter().enumerate() {
        let item = if k + 1 < items.len() {
            format!("{item},")
        } else {
            item.to_string()
        };
        match lines.last_mut() {
            Some(l) if l.chars().count() + 1 + item.chars().count() <= width => {
                l.push(' ');
                l.push_str(&item);
            }
            _ => lines.extend(wrap(&item, width)),
        }
    }
    if lines.is_empty() {
        lines.push(String::new());
    }
    lines
}

/// Drawing inside one backend; the message becomes a [`ReportError::Draw`].
pub(crate) type DrawResult = Result<(), String>;

/// `stem.ext`: the extension appended to the whole stem (a stem holding a
/// dot, `map_bandwidth=0.5`, keeps it), or put in place of a given `.svg`
/// or `.png`.
pub fn with_suffix(stem: &Path, ext: &str) -> std::path::PathBuf {
    match stem.extension().and_then(|e| e.to_str()) {
        Some("svg" | "png") => stem.with_extension(ext),
        _ => {
            let mut s = stem.as_os_str().to_os_string();
            s.push(".");
            s.push(ext);
            s.into()
        }
    }
}

/// Draws one figure into `stem.svg` and `stem.png` (1000×600), each under a
/// temporary name that is persisted only once complete: never half a figure.
/// The two closures draw the same figure on the two backends.
pub(crate) fn write_figure(
    stem: &Path,
    svg_draw: &dyn Fn(&DrawingArea<SVGBackend, Shift>) -> DrawResult,
    png_draw: &dyn Fn(&DrawingArea<BitMapBackend, Shift>) -> DrawResult,
) -> Result<(), ReportError> {
    write_figure_sized(stem, (1000, 600), svg_draw, png_draw)
}

/// [`write_figure`] at `size` pixels (width, height).
pub(crate) fn write_figure_sized(
    stem: &Path,
    size: (u32, u32),
    svg_draw: &dyn Fn(&DrawingArea<SVGBackend, Shift>) -> DrawResult,
    png_draw: &dyn Fn(&DrawingArea<BitMapBackend, Shift>) -> DrawResult,
) -> Result<(), ReportError> {
    register_font();
    let (svg, png) = (with_suffix(stem, "svg"), with_suffix(stem, "png"));
    let (svg_tmp, png_tmp) = (
        temporary_sibling_keeping_extension(&svg),
        temporary_sibling_keeping_extension(&png),
    );
    let failed = |path: &Path, message: String| ReportError::Draw {
        path: path.to_path_buf(),
        message,
    };
    let drawn = (|| {
        {
            let root = SVGBackend::new(&svg_tmp, size).into_drawing_area();
            svg_draw(&root).map_err(|m| failed(&svg, m))?;
            root.present().map_err(|e| failed(&svg, e.to_string()))?;
        }
        let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
        png_draw(&root).map_err(|m| failed(&png, m))?;
        root.present().map_err(|e| failed(&png, e.to_string()))?;
        Ok(())
    })();
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&svg_tmp);
        let _ = std::fs::remove_file(&png_tmp);
        return Err(e);
    }
    persist(&svg_tmp, &svg)?;
    persist(&png_tmp, &png)?;
    Ok(())
}

/// Tick values for a log axis on `[lo, hi]`: 1, 2, 5 × 10^k, or every
/// 1…9 × 10^k when that leaves fewer than three ticks, or only the decades
/// when there are too many.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let within = |m: &[f64]| -> Vec<f64> {
        let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        (k0..=k1)
            .flat_map(|k| m.iter().map(move |x| x * 10f64.powi(k)))
            .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .collect()
    };
    let nice = within(&[1.0, 2.0, 5.0]);
    if nice.len() > 12 {
        within(&[1.0])
    } else if nice.len() < 3 {
        within(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    } else {
        nice
    }
}

/// Line `i`'s marker: circle, triangle or cross by `i`, larger past each
/// round of colours, so lines that coincide still show one marker each.
/// `$draw` draws one element (a chart's `draw_series` over `$points`, or a
/// drawing area's `draw` of one point).
macro_rules! markers {
    ($i:expr, $points:expr, |$e:ident| $draw:expr) => {{
        let i: usize = $i;
        let c = COLOURS[i % COLOURS.len()];
        let size = 3 + (i / COLOURS.len()) as i32 + (i % 3) as i32;
        match i % 3 {
            0 => {
                let $e = $points.map(|p| Circle::new(p, size, c.filled()));
                $draw
            }
            1 => {
                let $e = $points.map(|p| TriangleMarker::new(p, size + 1, c.filled()));
                $draw
            }
            _ => {
                let $e = $points.map(|p| Cross::new(p, size, c.stroke_width(2)));
                $draw
            }
        }
    }};
}

impl LinePlot {
    /// Writes `stem.svg` and `stem.png`: 1000×600, or with panels 380 px
    /// per panel column ([`panel_columns`]) and 300 px per row, plus the
    /// legend.
    pub fn write(&self, stem: &Path) -> Result<(), ReportError> {
        let size = if self.panels.is_empty() {
            (1000, 600)
        } else {
            let cols = panel_columns(self.panels.len());
            let rows = self.panels.len().div_ceil(cols) as u32;
            let cols = cols as u32;
            (280 + 380 * cols, 50 + 300 * rows)
        };
        let shown = self.with_visible_text();
        write_figure_sized(stem, size, &|area| shown.draw(area), &|area| {
            shown.draw(area)
        })
    }

    /// The plot with every piece of text as [`visible`] shows it: a label
    /// from the inputs draws no control or invisible formatting character
    /// (most have no place in the SVG's XML; plotters escapes `<`, `&` and
    /// quotes itself).
    fn with_visible_text(&self) -> LinePlot {
        let v = |s: &str| visible(s).into_owned();
        let series = |list: &[Series]| -> Vec<Series> {
            list.iter()
                .map(|s| Series {
                    label: v(&s.label),
                    ..s.clone()
                })
                .collect()
        };
        LinePlot {
            title: v(&self.title),
            x_label: v(&self.x_label),
            y_label: v(&self.y_label),
            log_x: self.log_x,
            log_y: self.log_y,
            legend_title: v(&self.legend_title),
            series: series(&self.series),
            panels: self
                .panels
                .iter()
                .map(|p| Panel {
                    title: v(&p.title),
                    series: series(&p.series),
                })
                .collect(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
        root.fill(&WHITE).map_err(err)?;
        let (width, _) = root.dim_in_pixel();
        let (main, legend) = root.split_horizontally(width as i32 - 280);
        let keep = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        let drawable = |series: &[Series]| -> Vec<Vec<(f64, f64)>> {
            series
                .iter()
                .map(|s| {
                    s.points
                        .iter()
                        .copied()
                        .filter(|p| keep(p.0, self.log_x) && keep(p.1, self.log_y))
                        .collect()
                })
                .collect()
        };
        let rings = |series: &[Series]| -> Vec<(f64, f64)> {
            series
                .iter()
                .flat_map(|s| {
                    s.points
                        .iter()
                        .zip(&s.marked)
                        .filter(|(_, m)| **m)
                        .map(|(p, _)| *p)
                })
                .filter(|p| keep(p.0, self.log_x) && keep(p.1, self.log_y))
                .collect()
        };
        // One panel of `series`, or one per facet; the axes span every panel.
        let panels: Vec<(&str, &[Series])> = if self.panels.is_empty() {
            vec![(self.title.as_str(), &self.series[..])]
        } else {
            self.panels
                .iter()
                .map(|p| (p.title.as_str(), &p.series[..]))
                .collect()
        };
        let all: Vec<(f64, f64)> = panels
            .iter()
            .flat_map(|(_, s)| drawable(s).into_iter().flatten())
            .collect();
        let span = |f: fn(&(f64, f64)) -> f64, log: bool| {
            let lo = all.iter().map(f).fold(f64::INFINITY, f64::min);
            let hi = all.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
            match (lo.is_finite(), log) {
                (false, _) => (1.0, 10.0),
                (true, true) if hi / lo < 1.0 + 1e-9 => (lo / 2.0, hi * 2.0),
                (true, true) => (lo / (hi / lo).powf(0.05), hi * (hi / lo).powf(0.05)),
                (true, false) if hi - lo < 1e-12 => (lo - 0.5, hi + 0.5),
                (true, false) => (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)),
            }
        };
        let (x0, x1) = span(|p| p.0, self.log_x);
        let (y0, y1) = span(|p| p.1, self.log_y);
        let areas = if self.panels.is_empty() {
            vec![main]
        } else {
            let (title, grid) = main.split_vertically(50);
            title
                .draw(&Text::new(self.title.clone(), (20, 14), ("sans-serif", 22)))
                .map_err(err)?;
            let cols = panel_columns(self.panels.len());
            let rows = self.panels.len().div_ceil(cols);
            grid.split_evenly((rows, cols))
        };
        let small = !self.panels.is_empty();
        for ((caption, series), area) in panels.iter().zip(&areas) {
            let points = drawable(series);
            let rings = rings(series);
            // Each line's style is its legend entry's.
            let styles: Vec<usize> = series
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    if small {
                        self.series
                            .iter()
                            .position(|e| e.label == s.label)
                            .unwrap_or(i)
                    } else {
                        i
                    }
                })
                .collect();
            let panel = Chart {
                caption,
                small,
                points: &points,
                styles: &styles,
                rings: &rings,
            };
            match (self.log_x, self.log_y) {
                (false, false) => self.chart(area, x0..x1, y0..y1, &panel),
                (true, false) => self.chart(
                    area,
                    (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                    y0..y1,
                    &panel,
                ),
                (false, true) => self.chart(
                    area,
                    x0..x1,
                    (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
                    &panel,
                ),
                (true, true) => self.chart(
                    area,
                    (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                    (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
                    &panel,
                ),
            }?;
        }
        self.legend(&legend)
    }

    fn chart<DB: DrawingBackend, X: AsRangedCoord<Value = f64>, Y: AsRangedCoord<Value = f64>>(
        &self,
        area: &DrawingArea<DB, Shift>,
        x: X,
        y: Y,
        panel: &Chart,
    ) -> DrawResult
    where
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
        let (caption, label, desc) = if panel.small {
            (15, 12, 13)
        } else {
            (22, 14, 16)
        };
        let mut chart = ChartBuilder::on(area)
            .caption(panel.caption, ("sans-serif", caption))
            .margin(if panel.small { 8 } else { 12 })
            .x_label_area_size(if panel.small { 42 } else { 55 })
            .y_label_area_size(if panel.small { 70 } else { 90 })
            .build_cartesian_2d(x, y)
            .map_err(err)?;
        let scale = |log: bool| if log { " (log scale)" } else { "" };
        chart
            .configure_mesh()
            .x_desc(format!("{}{}", self.x_label, scale(self.log_x)))
            .y_desc(format!("{}{}", self.y_label, scale(self.log_y)))
            .x_label_formatter(&|v: &f64| format_number(*v))
            .y_label_formatter(&|v: &f64| format_number(*v))
            .x_labels(if panel.small { 5 } else { 7 })
            .y_labels(if panel.small { 6 } else { 8 })
            .label_style(("sans-serif", label))
            .axis_desc_style(("sans-serif", desc))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        for (pts, &i) in panel.points.iter().zip(panel.styles) {
            let c = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(err)?;
            markers!(i, pts.iter().copied(), |e| chart
                .draw_series(e)
                .map(|_| ())
                .map_err(err))?;
        }
        chart
            .draw_series(
                panel
                    .rings
                    .iter()
                    .map(|p| Circle::new(*p, 8, BLACK.stroke_width(2))),
            )
            .map_err(err)?;
        Ok(())
    }

    fn legend<DB: DrawingBackend>(&self, legend: &DrawingArea<DB, Shift>) -> DrawResult {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
        // A long title wraps rather than running out of the figure.
        let mut y = 40;
        for line in wrap_list(&self.legend_title, 28) {
            legend
                .draw(&Text::new(line, (10, y), ("sans-serif", 16)))
                .map_err(err)?;
            y += 20;
        }
        y += 10;
        for (i, s) in self.series.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            legend
                .draw(&PathElement::new(vec![(10, y), (40, y)], c.stroke_width(3)))
                .map_err(err)?;
            // The line's marker, as on the plot.
            markers!(i, std::iter::once((25, y)), |e| e
                .into_iter()
                .try_for_each(|m| legend.draw(&m))
                .map_err(err))?;
            legend
                .draw(&Text::new(s.label.clone(), (48, y - 8), ("sans-serif", 14)))
                .map_err(err)?;
            y += 24;
        }
        let marked = |s: &Series| s.marked.iter().any(|m| *m);
        if self.series.iter().any(marked) || self.panels.iter().any(|p| p.series.iter().any(marked))
        {
            let y = y + 12;
            legend
                .draw(&Circle::new((25, y), 8, BLACK.stroke_width(2)))
                .map_err(err)?;
            legend
                .draw(&Text::new(
                    "saturated (clipped)".to_string(),
                    (48, y - 8),
                    ("sans-serif", 14),
                ))
                .map_err(err)?;
        }
        Ok(())
    }
}

/// What one panel draws.
struct Chart<'a> {
    caption: &'a str,
    /// A panel of small multiples (smaller type).
    small: bool,
    points: &'a [Vec<(f64, f64)>],
    /// Per line, its legend entry (colour and marker).
    styles: &'a [usize],
    rings: &'a [(f64, f64)],
}

#[cfg(test)]
mod wrap_tests {
    #[test]
    fn a_list_breaks_after_its_commas() {
        assert_eq!(
            super::wrap_list("omega [rad/s], motor_la_j1 [H]", 28),
            ["omega [rad/s],", "motor_la_j1 [H]"]
        );
        assert_eq!(
            super::wrap_list("gear_ratio_j1, period [s]", 28),
            ["gear_ratio_j1, period [s]"]
        );
    }

    #[test]
    fn long_text_wraps_at_spaces_and_short_text_stays_whole() {
        assert_eq!(super::wrap("pass", 26), ["pass"]);
        assert_eq!(
            super::wrap(
                "fails current_ratio_rms_j1 <= 1 && peak_voltage_j1 <= 40",
                26
            ),
            [
                "fails current_ratio_rms_j1",
                "<= 1 && peak_voltage_j1 <=",
                "40"
            ]
        );
        assert_eq!(
            super::wrap("a_very_long_single_word_beyond", 10),
            ["a_very_long_single_word_beyond"]
        );
    }
}
