//! `armsweep report` and `armsweep match`.

use std::path::{Path, PathBuf};

use crate::CliError;
use armsweep_report::bandplot::{band_plot, feasibility_map, Labels};
use armsweep_report::frontier::{bands, bands_batch, BandRow, MatchSpec, Outcome};
use armsweep_report::report::{default_specs, figures, write_report, PlotSpec};
use armsweep_report::{format_number, ReportError, ResultsTable};
use armsweep_study::text::{file_name_part, visible};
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
        eprintln!(
            "warning: {note}; finish the run with `armsweep run STUDY --out {} --resume`",
            armsweep_study::text::shell_word(&dir.display().to_string())
        );
    }
    if t.rows == 0 {
        return Err(ReportError::Empty {
            dir: dir.to_path_buf(),
        }
        .into());
    }
    Ok(t)
}

/// Checks an `--out` table file before any work: writable, outside the
/// results, `.csv` or `.parquet` (which it returns).
fn table_output(dir: &Path, out: Option<&Path>) -> Result<Option<TableFormat>, CliError> {
    let Some(out) = out else {
        return Ok(None);
    };
    crate::app::usable_output_file(out)?;
    crate::app::outside_results(dir, out, "--out")?;
    TableFormat::from_path(out).map(Some).ok_or_else(|| {
        CliError::Input(format!(
            "--out {}: the file name must end in .csv or .parquet",
            out.display()
        ))
    })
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
    pub facet: Option<String>,
    pub log_x: Option<bool>,
    pub log_y: Option<bool>,
}

pub fn report(a: ReportArgs) -> Result<(), CliError> {
    let t = load(&a.dir)?;
    // Inside the folder but under a `_` name, which dataset readers skip, so
    // the folder still reads as one table.
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("_report"));
    crate::app::usable_output_dir(&out)?;
    crate::app::outside_results(&a.dir, &out, "--out")?;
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
                    facet: keys(&t, a.facet.as_deref())?,
                    log_x: a.log_x,
                    log_y: a.log_y,
                    title: None,
                },
            )]
        }
        None => {
            if a.y.is_some() || a.by.is_some() || a.facet.is_some() {
                return Err(CliError::Input(
                    "--y, --by and --facet go with --x (without --x the report picks its figures)"
                        .into(),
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
    let figures = figures(&t, &specs).map_err(CliError::from)?;
    let written = write_report(&t, &figures, &out).map_err(CliError::from)?;
    println!(
        "report of `{}` ({} cases) in {}: {}",
        visible(&t.study_name),
        t.rows,
        out.display(),
        written.join(", ")
    );
    Ok(())
}

/// `armsweep match`'s arguments (the help is `armsweep match --help`).
#[derive(clap::Args, Debug)]
pub struct MatchArgs {
    /// The results folder.
    pub dir: PathBuf,
    /// What the path demands (x of the frontier). [a search's folder: its `demand`,
    /// or the grid axis with the most values]
    #[arg(long, value_name = "KEY")]
    pub demand: Option<String>,
    /// What the actuator supplies (the value to minimise). [a search's folder: its `supply`]
    #[arg(long, value_name = "KEY")]
    pub supply: Option<String>,
    /// The figure of merit, e.g. msqerr1. [a search's folder: its `metric`]
    #[arg(long, value_name = "COLUMN")]
    pub metric: Option<String>,
    /// Largest acceptable metric. [a search's folder: its `threshold`]
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub threshold: Option<f64>,
    /// Separate frontiers per value of these (comma-separated). [a search's folder:
    /// its other grid axes]
    #[arg(long, value_name = "KEYS")]
    pub by: Option<String>,
    /// Count cases with saturated periods as acceptable.
    #[arg(long)]
    pub allow_saturation: bool,
    /// A condition every passing case also meets, over result columns
    /// (repeatable): `current_ratio_rms_j1 <= 1`, `peak_voltage_j2 <= 40`.
    /// A null value (no rating, ideal actuators) fails it.
    #[arg(long = "require", value_name = "EXPR")]
    pub require: Vec<String>,
    /// Also write the table to FILE (.csv or .parquet).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Figure file stem (writes .svg and .png; default DIR/_frontier, which dataset readers skip).
    #[arg(long, value_name = "STEM")]
    pub figure: Option<PathBuf>,
}

pub fn matching(a: MatchArgs) -> Result<(), CliError> {
    if let Some(x) = a.threshold.filter(|x| !x.is_finite()) {
        return Err(CliError::Input(format!(
            "--threshold {x}: must be a finite number"
        )));
    }
    // Refuse an unusable --out before any work.
    let out_format = table_output(&a.dir, a.out.as_deref())?;
    let stem = a.figure.clone().unwrap_or_else(|| a.dir.join("_frontier"));
    crate::app::usable_output_file(&stem)?;
    crate::app::outside_results(&a.dir, &stem, "--figure")?;
    let t = load(&a.dir)?;
    let spec = match_spec(&t, &a)?;
    let search = t.study.as_ref().and_then(|s| s.search.as_ref());
    let rows = bands(&t, &spec).map_err(CliError::from)?;
    // A ratio of supply to demand reads as a bandwidth ratio only when both
    // are frequencies (the same unit); otherwise the printed table leaves it
    // out (the --out table keeps the columns, documented in schemas/bands.md).
    let ratios = !t.unit(&spec.demand).is_empty() && t.unit(&spec.demand) == t.unit(&spec.supply);
    // The printed table: one line per (group, demand), the band and its edges.
    let header: Vec<String> = spec
        .by
        .iter()
        .cloned()
        .chain(
            [
                spec.demand.as_str(),
                "band_low",
                "band_high",
                "ratio_low",
                "ratio_high",
                "fail_below",
                "fail_above",
                "brackets",
                "tested",
                "cells (low → high supply)",
            ]
            .map(String::from),
        )
        .filter(|h| ratios || !h.starts_with("ratio_"))
        .filter(|h| search.is_some() || h != "brackets")
        .collect();
    let lines: Vec<Vec<String>> = rows
        .iter()
        .map(|r| row_cells(r, &spec, ratios, search.is_some()))
        .collect();
    print_table(&header, &lines);
    let required: String = spec
        .require
        .iter()
        .enumerate()
        .map(|(k, r)| {
            format!(
                ", {} fails `{}`",
                Outcome::Requirement(k.min(255) as u8).symbol(),
                visible(&r.text)
            )
        })
        .collect();
    println!(
        "cells: # pass, s saturation{required}, . {} above {}, d diverged, e error; a band edge at the first or last cell is censored",
        spec.metric,
        format_number(spec.threshold)
    );
    let with_band = rows.iter().filter(|r| r.band.is_some()).count();
    println!(
        "bands: {with_band} of {} rows have supply values that pass; {} of them are censored at the low end, {} at the high end",
        rows.len(),
        rows.iter().filter(|r| r.band.as_ref().is_some_and(|b| b.low_censored)).count(),
        rows.iter().filter(|r| r.band.as_ref().is_some_and(|b| b.high_censored)).count(),
    );
    if let (Some(out), Some(format)) = (&a.out, out_format) {
        armsweep_study::write_table(out, &bands_batch(&rows, &spec), format)
            .map_err(|e| CliError::Runtime(e.to_string()))?;
        println!("table written to {}", out.display());
    }
    if let Some(parent) = stem.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| CliError::Runtime(format!("{}: {e}", parent.display())))?;
    }
    let labels = |title: String| Labels {
        title,
        supply: unit_label(&t, &spec.supply),
        demand: unit_label(&t, &spec.demand),
        legend_title: spec.by.join(", "),
        requirements: spec.require.iter().map(|r| r.text.clone()).collect(),
    };
    let mut groups: Vec<(String, Vec<&BandRow>)> = Vec::new();
    for r in &rows {
        let label = if r.group.is_empty() {
            "all".to_string()
        } else {
            r.group.join(", ")
        };
        match groups.iter_mut().find(|(l, _)| *l == label) {
            Some((_, v)) => v.push(r),
            None => groups.push((label, vec![r])),
        }
    }
    groups.sort_by(|a, b| armsweep_report::report::label_order(&a.0, &b.0));
    band_plot(
        &groups,
        &labels(format!(
            "{}: {} that keeps {} <= {}",
            t.study_name,
            spec.supply,
            spec.metric,
            format_number(spec.threshold)
        )),
        &stem,
    )
    .map_err(CliError::from)?;
    let stem_name = stem
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut maps = Vec::new();
    for (label, rows) in &groups {
        let map = stem.with_file_name(format!("{stem_name}_map_{}", file_name_part(label)));
        feasibility_map(
            rows,
            &labels(format!("{}: outcome per cell ({label})", t.study_name)),
            &map,
        )
        .map_err(CliError::from)?;
        maps.push(format!(
            "  {} ({})",
            armsweep_report::plot::with_suffix(&map, "svg").display(),
            visible(label)
        ));
    }
    println!(
        "band plot written to {} and .png",
        armsweep_report::plot::with_suffix(&stem, "svg").display()
    );
    println!("feasibility maps (each also as .png):\n{}", maps.join("\n"));
    Ok(())
}

fn unit_label(t: &ResultsTable, c: &str) -> String {
    match t.unit(c) {
        "" => c.to_string(),
        u => format!("{c} [{u}]"),
    }
}

/// Parses every `--require` against the results' columns.
pub fn requirements(
    t: &ResultsTable,
    texts: &[String],
) -> Result<Vec<armsweep_study::Requirement>, CliError> {
    texts
        .iter()
        .map(|text| {
            armsweep_study::Requirement::parse(text, &t.names)
                .map_err(|e| CliError::Input(format!("--require: {e}")))
        })
        .collect()
}

/// The match asked for: the flags, and for a `[search]`'s folder the
/// study's search where a flag is not given.
fn match_spec(t: &ResultsTable, a: &MatchArgs) -> Result<MatchSpec, CliError> {
    let search = t
        .study
        .as_ref()
        .and_then(|s| s.search.as_ref().map(|x| (s, x)));
    let need = |flag: &str| {
        CliError::Input(format!(
            "--{flag} is needed: {} is not the folder of a study with `[search]`, which would supply it (see `armsweep match --help`)",
            a.dir.display()
        ))
    };
    let key = |given: &Option<String>, flag: &str, from_search: Option<String>| match given
        .clone()
        .or(from_search)
    {
        Some(k) => t.resolve_key(&k).map_err(CliError::from),
        None => Err(need(flag)),
    };
    // A search's axes: the demand is its `demand` or the axis with the most
    // values; the others group the bands.
    let axes: Vec<(&str, usize)> = search
        .map(|(s, _)| {
            s.grid
                .iter()
                .chain(s.zips.iter().flatten())
                .map(|a| (a.spec.name, a.values.len()))
                .collect()
        })
        .unwrap_or_default();
    let demand_name = search.map(|(_, x)| {
        x.demand.map(|d| d.name).unwrap_or_else(|| {
            axes.iter()
                .fold(None, |best: Option<(&str, usize)>, &(n, k)| match best {
                    Some((_, bk)) if bk >= k => best,
                    _ => Some((n, k)),
                })
                .map_or("trajectory.omega", |(n, _)| n)
        })
    });
    let demand = key(&a.demand, "demand", demand_name.map(String::from))?;
    let by = match (&a.by, search) {
        (None, Some(_)) => {
            let others: Vec<&str> = axes
                .iter()
                .map(|(n, _)| *n)
                .filter(|n| Some(*n) != demand_name)
                .collect();
            keys(t, (!others.is_empty()).then(|| others.join(",")).as_deref())?
        }
        _ => keys(t, a.by.as_deref())?,
    };
    let mut require = search.map_or(Vec::new(), |(_, x)| x.criterion.require.clone());
    require.extend(requirements(t, &a.require)?);
    Ok(MatchSpec {
        supply: key(
            &a.supply,
            "supply",
            search.map(|(_, x)| x.supply.name.to_string()),
        )?,
        metric: key(
            &a.metric,
            "metric",
            search.map(|(_, x)| x.criterion.metric.clone()),
        )?,
        threshold: a
            .threshold
            .or(search.map(|(_, x)| x.criterion.threshold))
            .ok_or_else(|| need("threshold"))?,
        demand,
        by,
        allow_saturation: a.allow_saturation
            || search.is_some_and(|(_, x)| x.criterion.allow_saturation),
        require,
    })
}

fn row_cells(r: &BandRow, spec: &MatchSpec, ratios: bool, brackets: bool) -> Vec<String> {
    let mut v = r.group.clone();
    v.push(format_number(r.demand));
    let num = |x: Option<f64>| x.map(format_number).unwrap_or_default();
    let b = r.band.as_ref();
    v.push(b.map_or("none".into(), |b| format_number(b.low)));
    v.push(num(b.map(|b| b.high)));
    if ratios {
        v.push(num(b.map(|b| b.low / r.demand)));
        v.push(num(b.map(|b| b.high / r.demand)));
    }
    let reason = |o: Option<Outcome>, censored: bool| {
        if censored {
            "none (censored)".to_string()
        } else {
            o.map_or(String::new(), |o| o.describe(&spec.require))
        }
    };
    v.push(b.map_or(String::new(), |b| reason(b.fail_below, b.low_censored)));
    v.push(b.map_or(String::new(), |b| reason(b.fail_above, b.high_censored)));
    if brackets {
        // Each edge's bracket as a relative width (`-` when censored).
        let pct = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{:.2} %", 100.0 * x));
        v.push(b.map_or(String::new(), |b| {
            format!("{}, {}", pct(b.low_bracket()), pct(b.high_bracket()))
        }));
    }
    v.push(r.tested().to_string());
    let mut cells: String = r.cells.iter().map(|c| c.outcome.symbol()).collect();
    if r.intervals.len() > 1 {
        cells.push_str(&format!("  ({} intervals)", r.intervals.len()));
    }
    if !r.note.is_empty() {
        cells.push_str(&format!("  {}", r.note));
    }
    v.push(cells);
    v
}

fn print_table(header: &[String], rows: &[Vec<String>]) {
    print_table_with_notes(header, rows, &[]);
}

/// A table with its columns aligned; `notes[k]` (when given) are lines
/// printed under row `k`. A column of numbers is written one way: when any
/// of them needs an exponent, all of them get one (never `0.0013` above
/// `3.5e-5`). Every cell and note is printed as [`visible`] shows it (text
/// from a results folder sends no escape sequence to the terminal).
fn print_table_with_notes(header: &[String], rows: &[Vec<String>], notes: &[Vec<String>]) {
    let shown = |cells: &[String]| -> Vec<String> {
        cells.iter().map(|c| visible(c).into_owned()).collect()
    };
    let header = &shown(header);
    let rows: Vec<Vec<String>> = uniform_numbers(rows).iter().map(|r| shown(r)).collect();
    let rows = &rows;
    let widths: Vec<usize> = (0..header.len())
        .map(|c| {
            rows.iter()
                .map(|r| r[c].chars().count())
                .chain([header[c].chars().count()])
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
    for (k, r) in rows.iter().enumerate() {
        println!("{}", line(r));
        for n in notes.get(k).into_iter().flatten() {
            println!("{}", visible(n));
        }
    }
}

/// `rows` with each column whose cells are all numbers (or empty, or
/// `none`) written in one notation ([`armsweep_report::format_column`]).
fn uniform_numbers(rows: &[Vec<String>]) -> Vec<Vec<String>> {
    let mut out = rows.to_vec();
    let columns = rows.first().map_or(0, Vec::len);
    for c in 0..columns {
        let cells: Vec<&str> = rows
            .iter()
            .filter_map(|r| r.get(c))
            .map(|s| s.trim())
            .collect();
        let numeric = cells
            .iter()
            .all(|x| x.is_empty() || *x == "none" || x.parse::<f64>().is_ok_and(f64::is_finite));
        // A column of whole numbers (case ids, counts) stays whole: 123456,
        // never 1.23e5.
        let whole = cells
            .iter()
            .all(|x| x.is_empty() || *x == "none" || x.parse::<i64>().is_ok());
        if !numeric || whole {
            continue;
        }
        // The column's numbers written as a report table writes a column.
        let values: Vec<f64> = cells.iter().filter_map(|x| x.parse::<f64>().ok()).collect();
        let mut written = armsweep_report::format_column(&values).into_iter();
        for r in &mut out {
            if let Some(cell) = r.get_mut(c).filter(|x| x.trim().parse::<f64>().is_ok()) {
                *cell = written.next().expect("one per number");
            }
        }
    }
    out
}

/// `armsweep best`'s arguments (the help is `armsweep best --help`).
#[derive(clap::Args, Debug)]
pub struct BestArgs {
    /// The results folder.
    pub dir: PathBuf,
    /// One answer per value of this (e.g. trajectory.move_time).
    #[arg(long, value_name = "KEY")]
    pub demand: String,
    /// The column whose smallest value wins (motor.gear_ratio, motor_price_j1, ...);
    /// several, comma-separated, are taken in order (ties of the first go to the second).
    #[arg(long, value_name = "KEYS")]
    pub minimise: String,
    /// Separate answers per value of these (comma-separated).
    #[arg(long, value_name = "KEYS")]
    pub by: Option<String>,
    /// A figure of merit a passing case keeps at or below --threshold.
    #[arg(long, value_name = "COLUMN", requires = "threshold")]
    pub metric: Option<String>,
    /// Largest acceptable --metric.
    #[arg(
        long,
        value_name = "X",
        allow_hyphen_values = true,
        requires = "metric"
    )]
    pub threshold: Option<f64>,
    /// A condition every passing case meets, over result columns (repeatable).
    #[arg(long = "require", value_name = "EXPR")]
    pub require: Vec<String>,
    /// Count cases with saturated periods as passing.
    #[arg(long)]
    pub allow_saturation: bool,
    /// Also write the table to FILE (.csv or .parquet).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// The port of `armsweep gui` in the printed links.
    #[arg(long, value_name = "PORT", default_value_t = 8765)]
    pub port: u16,
}

pub fn best(a: BestArgs) -> Result<(), CliError> {
    use armsweep_report::best::{
        best as best_rows, best_batch, gui_url, rerun_command, rerun_settings, BestSpec,
    };
    use armsweep_study::read::Cell;
    if let Some(x) = a.threshold.filter(|x| !x.is_finite()) {
        return Err(CliError::Input(format!(
            "--threshold {x}: must be a finite number"
        )));
    }
    let out_format = table_output(&a.dir, a.out.as_deref())?;
    let t = load(&a.dir)?;
    let metric = match (&a.metric, a.threshold) {
        (Some(m), Some(x)) => Some((t.resolve_key(m).map_err(CliError::from)?, x)),
        _ => None,
    };
    let spec = BestSpec {
        demand: t.resolve_key(&a.demand).map_err(CliError::from)?,
        minimise: keys(&t, Some(&a.minimise))?,
        by: keys(&t, a.by.as_deref())?,
        metric,
        require: requirements(&t, &a.require)?,
        allow_saturation: a.allow_saturation,
    };
    let answer = best_rows(&t, &spec)?;
    let rows = &answer.rows;
    // The study beside the results names each case's settings; a file
    // under the current folder is named relative to it, so that the printed
    // commands read (and work) the same from the same folder on any machine.
    let cwd = std::env::current_dir().ok();
    let settings: Vec<_> = rows
        .iter()
        .map(|r| {
            r.winner.as_ref()?;
            let mut s = rerun_settings(t.study.as_ref()?, &|c| answer.cell(r, c))?;
            for v in s.values_mut() {
                if let (armsweep_study::params::Value::Text(p), Some(cwd)) = (v, &cwd) {
                    if let Ok(rel) = Path::new(p.as_str()).strip_prefix(cwd) {
                        *p = rel.to_string_lossy().into_owned();
                    }
                }
            }
            Some(s)
        })
        .collect();
    let commands: Vec<Option<String>> = settings
        .iter()
        .map(|s| s.as_ref().map(rerun_command))
        .collect();
    // The GUI drives moves of the built-in planar arms (not a URDF arm,
    // whatever its name).
    let in_gui = |r: &armsweep_report::best::BestRow| {
        let text = |c: &str| answer.cell(r, c).as_text().unwrap_or_default();
        r.winner.is_some()
            && ["planar2r", "planar3r"].contains(&text("robot"))
            && text(armsweep_study::ROBOT_FILE).is_empty()
            && ["joint", "tip"].contains(&text("trajectory_kind"))
    };
    let urls: Vec<Option<String>> = rows
        .iter()
        .zip(&settings)
        .map(|(r, s)| Some(gui_url(s.as_ref()?, a.port)).filter(|_| in_gui(r)))
        .collect();
    let shown = &answer.shown;
    let header: Vec<String> = spec
        .by
        .iter()
        .cloned()
        .chain([spec.demand.clone(), "case_id".into()])
        .chain(spec.minimise.iter().cloned())
        .chain(shown.iter().cloned())
        .chain(["passing".to_string()])
        .collect();
    let lines: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut v = r.group.clone();
            v.push(format_number(r.demand));
            let cell = |c: &str| match answer.cell(r, c) {
                Cell::Null if r.winner.is_none() => String::new(),
                v => armsweep_report::label(v, t.kind(c)),
            };
            match r.winner {
                Some(_) => v.push(cell("case_id")),
                None => v.push("none".into()),
            }
            v.extend(spec.minimise.iter().map(|c| cell(c)));
            v.extend(shown.iter().map(|c| cell(c)));
            v.push(format!("{} of {}", r.passing, r.cases));
            v
        })
        .collect();
    let extra: Vec<Vec<String>> = rows
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let mut v = Vec::new();
            if r.winner.is_none() {
                v.push("  no case passes".to_string());
            }
            if let Some(c) = &commands[k] {
                v.push(format!("  rerun: {c}"));
            } else if r.winner.is_some() {
                v.push(match &t.study {
                    None => "  rerun: no study copy beside the results names this case's settings".into(),
                    Some(s) if s.robot.is_some() => "  rerun: the study defines its own robot; no --set command names this case".into(),
                    Some(s) if !s.robot_files().is_empty() && !t.has(armsweep_study::ROBOT_FILE) => "  rerun: the results do not record the case's URDF file (written before results layout 12); run the study again".into(),
                    Some(_) => "  rerun: the study copy does not expand to this case_id (was the study file edited?)".into(),
                });
            }
            if let Some(u) = &urls[k] {
                v.push(format!(
                    "  gui:   {u}   (with `armsweep gui --port {}` running)",
                    a.port
                ));
            }
            v
        })
        .collect();
    print_table_with_notes(&header, &lines, &extra);
    let answered = rows.iter().filter(|r| r.winner.is_some()).count();
    println!(
        "best: {answered} of {} rows have a passing case; the smallest {} is chosen, ties to the lowest case_id",
        rows.len(),
        visible(&spec.minimise.join(", then "))
    );
    if let (Some(out), Some(format)) = (&a.out, out_format) {
        armsweep_study::write_table(
            out,
            &best_batch(&t, &answer, &spec, &commands, &urls),
            format,
        )
        .map_err(|e| CliError::Runtime(e.to_string()))?;
        println!("table written to {}", out.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_of_numbers_is_written_one_way() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let rows = vec![
            s(&["M-60", "0.0013", "12", "none"]),
            s(&["M-120", "3.5e-5", "7.5", "0.25"]),
            s(&["M-250", "", "100", "1e-4"]),
        ];
        let out = uniform_numbers(&rows);
        // Whole numbers stay whole, however large.
        let ids = uniform_numbers(&[s(&["123456"]), s(&["9007199254740993"])]);
        assert_eq!(ids, [s(&["123456"]), s(&["9007199254740993"])]);
        // Mixed notations: all scientific; text and plain columns untouched.
        assert_eq!(
            out.iter().map(|r| r[1].as_str()).collect::<Vec<_>>(),
            ["1.3e-3", "3.5e-5", ""]
        );
        assert_eq!(out[0][0], "M-60");
        assert_eq!(
            out.iter().map(|r| r[2].as_str()).collect::<Vec<_>>(),
            ["12", "7.5", "100"]
        );
        assert_eq!(
            out.iter().map(|r| r[3].as_str()).collect::<Vec<_>>(),
            ["none", "2.5e-1", "1e-4"]
        );
    }
}
