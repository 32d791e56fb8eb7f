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

use super::table::format_number;
use crate::ReportError;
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
    pub series: Vec<Series>,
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

#[cfg(test)]
mod wrap_tests {
    #[test]
    fn long_text_wraps_at_spaces_and_short_text_stays_whole() {
        assert_eq!(super::wrap("pass", 26), ["pass"]);
        assert_eq!(
            super::wrap(
                "fails current_ratio_rms_j1 <= 1 && peak_command_j1 <= 40",
                26
            ),
            [
                "fails current_ratio_rms_j1",
                "<= 1 && peak_command_j1 <=",
                "40"
            ]
        );
        assert_eq!(
            super::wrap("a_very_long_single_word_beyond", 10),
            ["a_very_long_single_word_beyond"]
        );
    }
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
            let root = SVGBackend::new(&svg_tmp, (1000, 600)).into_drawing_area();
            svg_draw(&root).map_err(|m| failed(&svg, m))?;
            root.present().map_err(|e| failed(&svg, e.to_string()))?;
        }
        let root = BitMapBackend::new(&png_tmp, (1000, 600)).into_drawing_area();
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

impl LinePlot {
    /// Writes `stem.svg` and `stem.png`.
    pub fn write(&self, stem: &Path) -> Result<(), ReportError> {
        write_figure(stem, &|area| self.draw(area), &|area| self.draw(area))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
        root.fill(&WHITE).map_err(err)?;
        let (main, legend) = root.split_horizontally(720);
        let keep = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        let points: Vec<Vec<(f64, f64)>> = self
            .series
            .iter()
            .map(|s| {
                s.points
                    .iter()
                    .copied()
                    .filter(|p| keep(p.0, self.log_x) && keep(p.1, self.log_y))
                    .collect()
            })
            .collect();
        let rings: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| {
                s.points
                    .iter()
                    .zip(&s.marked)
                    .filter(|(_, m)| **m)
                    .map(|(p, _)| *p)
            })
            .filter(|p| keep(p.0, self.log_x) && keep(p.1, self.log_y))
            .collect();
        let all: Vec<(f64, f64)> = points.iter().flatten().copied().collect();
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
        match (self.log_x, self.log_y) {
            (false, false) => self.chart(&main, x0..x1, y0..y1, &points, &rings),
            (true, false) => self.chart(
                &main,
                (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                y0..y1,
                &points,
                &rings,
            ),
            (false, true) => self.chart(
                &main,
                x0..x1,
                (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
                &points,
                &rings,
            ),
            (true, true) => self.chart(
                &main,
                (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
                &points,
                &rings,
            ),
        }?;
        self.legend(&legend)
    }

    fn chart<DB: DrawingBackend, X: AsRangedCoord<Value = f64>, Y: AsRangedCoord<Value = f64>>(
        &self,
        area: &DrawingArea<DB, Shift>,
        x: X,
        y: Y,
        points: &[Vec<(f64, f64)>],
        rings: &[(f64, f64)],
    ) -> DrawResult
    where
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(55)
            .y_label_area_size(90)
            .build_cartesian_2d(x, y)
            .map_err(err)?;
        let scale = |log: bool| if log { " (log scale)" } else { "" };
        chart
            .configure_mesh()
            .x_desc(format!("{}{}", self.x_label, scale(self.log_x)))
            .y_desc(format!("{}{}", self.y_label, scale(self.log_y)))
            .x_label_formatter(&|v: &f64| format_number(*v))
            .y_label_formatter(&|v: &f64| format_number(*v))
            .x_labels(7)
            .y_labels(8)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        for (i, pts) in points.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(err)?;
            // Marker shape and size vary by line, so lines that coincide
            // still show one marker each.
            let size = 3 + (i / COLOURS.len()) as i32 + (i % 3) as i32;
            match i % 3 {
                0 => chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, size, c.filled())))
                    .map(|_| ()),
                1 => chart
                    .draw_series(
                        pts.iter()
                            .map(|p| TriangleMarker::new(*p, size + 1, c.filled())),
                    )
                    .map(|_| ()),
                _ => chart
                    .draw_series(pts.iter().map(|p| Cross::new(*p, size, c.stroke_width(2))))
                    .map(|_| ()),
            }
            .map_err(err)?;
        }
        chart
            .draw_series(
                rings
                    .iter()
                    .map(|p| Circle::new(*p, 8, BLACK.stroke_width(2))),
            )
            .map_err(err)?;
        Ok(())
    }

    fn legend<DB: DrawingBackend>(&self, legend: &DrawingArea<DB, Shift>) -> DrawResult {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
        legend
            .draw(&Text::new(
                self.legend_title.clone(),
                (10, 40),
                ("sans-serif", 16),
            ))
            .map_err(err)?;
        for (i, s) in self.series.iter().enumerate() {
            let y = 70 + 24 * i as i32;
            let c = COLOURS[i % COLOURS.len()];
            legend
                .draw(&PathElement::new(vec![(10, y), (40, y)], c.stroke_width(3)))
                .map_err(err)?;
            legend
                .draw(&Text::new(s.label.clone(), (48, y - 8), ("sans-serif", 14)))
                .map_err(err)?;
        }
        if self.series.iter().any(|s| s.marked.iter().any(|m| *m)) {
            let y = 70 + 24 * self.series.len() as i32 + 12;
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
