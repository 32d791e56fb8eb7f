//! `armsweep report` and `armsweep match`.

use std::path::{Path, PathBuf};

use crate::CliError;
use armsweep_report::frontier::{frontier, write_string_table, FrontierRow, MatchSpec};
use armsweep_report::plot::{LinePlot, Series};
use armsweep_report::report::{default_specs, figure, write_report, PlotSpec};
use armsweep_report::{format_number, ReportError, ResultsTable};
use armsweep_study::TableFormat;

impl From<ReportError> for CliError {
    fn from(e: ReportError) -> Self {
        if e.is_input() {
            CliError::Input(e.to_string())
        } else {
            CliError::Runtime(e.to_string())
        }
    }
}

fn load(dir: &Path) -> Result<ResultsTable, CliError> {
    let t = ResultsTable::load(dir)?;
    if let Some(note) = &t.incomplete {
        eprintln!("warning: {note}");
    }
    if t.rows == 0 {
        return Err(ReportError::Empty {
            dir: dir.to_path_buf(),
        }
        .into());
    }
    Ok(t)
}

fn keys(t: &ResultsTable, list: Option<&str>) -> Result<Vec<String>, CliError> {
    list.map(|l| {
        l.split(',')
            .filter(|k| !k.trim().is_empty())
            .map(|k| t.resolve_key(k.trim()).map_err(CliError::from))
            .collect()
    })
    .unwrap_or(Ok(vec![]))
}

pub struct ReportArgs {
    pub dir: PathBuf,
    pub out: Option<PathBuf>,
    pub x: Option<String>,
    pub y: Option<String>,
    pub by: Option<String>,
    pub log_x: Option<bool>,
    pub log_y: Option<bool>,
}

pub fn report(a: ReportArgs) -> Result<(), CliError> {
    let t = load(&a.dir)?;
    // Inside the folder but under a `_` name, which dataset readers skip, so
    // the folder still reads as one table.
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("_report"));
    crate::app::usable_output_dir(&out)?;
    let specs: Vec<(String, PlotSpec)> = match &a.x {
        Some(x) => {
            let x = t.resolve_key(x).map_err(CliError::from)?;
            let y = t
                .resolve_key(a.y.as_deref().unwrap_or("msqerr1"))
                .map_err(CliError::from)?;
            vec![(
                y.clone(),
                PlotSpec {
                    x,
                    y,
                    by: keys(&t, a.by.as_deref())?,
                    log_x: a.log_x,
                    log_y: a.log_y,
                    title: None,
                },
            )]
        }
        None => {
            if a.y.is_some() || a.by.is_some() {
                return Err(CliError::Input(
                    "--y and --by go with --x (without --x the report picks its figures)".into(),
                ));
            }
            default_specs(&t)?
                .into_iter()
                .map(|(n, s)| {
                    (
                        n,
                        PlotSpec {
                            log_x: a.log_x.or(s.log_x),
                            log_y: a.log_y.or(s.log_y),
                            ..s
                        },
                    )
                })
                .collect()
        }
    };
    if specs.is_empty() {
        return Err(CliError::Input(
            "nothing varies in these results: give --x KEY".into(),
        ));
    }
    let figures = specs
        .iter()
        .map(|(n, s)| figure(&t, n, s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(CliError::from)?;
    let written = write_report(&t, &figures, &out).map_err(CliError::from)?;
    println!(
        "report of `{}` ({} cases) in {}: {}",
        t.study_name,
        t.rows,
        out.display(),
        written.join(", ")
    );
    Ok(())
}

pub struct MatchArgs {
    pub dir: PathBuf,
    pub demand: String,
    pub supply: String,
    pub metric: String,
    pub threshold: f64,
    pub by: Option<String>,
    pub allow_saturation: bool,
    pub out: Option<PathBuf>,
    pub figure: Option<PathBuf>,
}

pub fn matching(a: MatchArgs) -> Result<(), CliError> {
    if !a.threshold.is_finite() {
        return Err(CliError::Input(format!(
            "--threshold {}: must be a finite number",
            a.threshold
        )));
    }
    let t = load(&a.dir)?;
    let spec = MatchSpec {
        demand: t.resolve_key(&a.demand).map_err(CliError::from)?,
        supply: t.resolve_key(&a.supply).map_err(CliError::from)?,
        metric: t.resolve_key(&a.metric).map_err(CliError::from)?,
        threshold: a.threshold,
        by: keys(&t, a.by.as_deref())?,
        allow_saturation: a.allow_saturation,
    };
    let rows = frontier(&t, &spec).map_err(CliError::from)?;
    let header: Vec<String> = spec
        .by
        .iter()
        .cloned()
        .chain([
            spec.demand.clone(),
            format!("least {}", spec.supply),
            "ratio".into(),
            "tested".into(),
            "cases".into(),
            "note".into(),
        ])
        .collect();
    let lines: Vec<Vec<String>> = rows.iter().map(row_cells).collect();
    print_table(&header, &lines);
    let ratios: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.supply.map(|s| s / r.demand))
        .collect();
    if !ratios.is_empty() {
        let mut r = ratios.clone();
        r.sort_by(f64::total_cmp);
        println!(
            "frontier: {} of {} rows met {} <= {}; {} / {} at the frontier: min {}, median {}, max {}",
            ratios.len(),
            rows.len(),
            spec.metric,
            format_number(spec.threshold),
            spec.supply,
            spec.demand,
            format_number(r[0]),
            format_number(r[r.len() / 2]),
            format_number(r[r.len() - 1])
        );
    } else {
        println!(
            "frontier: no supply value meets {} <= {} for any row",
            spec.metric,
            format_number(spec.threshold)
        );
    }
    if let Some(out) = &a.out {
        crate::app::usable_output_file(out)?;
        write_rows(out, &header, &lines)?;
        println!("table written to {}", out.display());
    }
    let stem = a.figure.clone().unwrap_or_else(|| a.dir.join("_frontier"));
    crate::app::usable_output_file(&stem)?;
    let mut groups: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    for r in &rows {
        if let Some(s) = r.supply {
            groups
                .entry(r.group.join(", "))
                .or_default()
                .push((r.demand, s));
        }
    }
    let plot = LinePlot {
        title: format!(
            "{}: least {} with {} <= {}",
            t.study_name,
            spec.supply,
            spec.metric,
            format_number(spec.threshold)
        ),
        x_label: unit_label(&t, &spec.demand),
        y_label: unit_label(&t, &spec.supply),
        log_x: true,
        log_y: true,
        legend_title: spec.by.join(", "),
        series: groups
            .into_iter()
            .map(|(label, points)| Series {
                label: if label.is_empty() {
                    "all".into()
                } else {
                    label
                },
                points,
                marked: Vec::new(),
            })
            .collect(),
    };
    if let Some(parent) = stem.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| CliError::Runtime(format!("{}: {e}", parent.display())))?;
    }
    plot.write(&stem).map_err(CliError::from)?;
    println!("figure written to {}.svg and .png", stem.display());
    Ok(())
}

fn unit_label(t: &ResultsTable, c: &str) -> String {
    match t.unit(c) {
        "" => c.to_string(),
        u => format!("{c} [{u}]"),
    }
}

fn row_cells(r: &FrontierRow) -> Vec<String> {
    let mut v = r.group.clone();
    v.push(format_number(r.demand));
    v.push(r.supply.map(format_number).unwrap_or_else(|| "none".into()));
    v.push(
        r.supply
            .map(|s| format_number(s / r.demand))
            .unwrap_or_default(),
    );
    v.push(r.supply_values_tested.to_string());
    v.push(r.cases.to_string());
    v.push(r.note.clone());
    v
}

fn print_table(header: &[String], rows: &[Vec<String>]) {
    let widths: Vec<usize> = (0..header.len())
        .map(|c| {
            rows.iter()
                .map(|r| r[c].len())
                .chain([header[c].len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
    };
    println!("{}", line(header));
    for r in rows {
        println!("{}", line(r));
    }
}

fn write_rows(path: &Path, header: &[String], rows: &[Vec<String>]) -> Result<(), CliError> {
    let format = TableFormat::from_path(path).ok_or_else(|| {
        CliError::Input(format!(
            "--out {}: the file name must end in .csv or .parquet",
            path.display()
        ))
    })?;
    Ok(write_string_table(path, header, rows, format)?)
}
