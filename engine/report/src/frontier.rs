//! `armsweep match`: actuator-bandwidth matching as feasible bands.
//!
//! For every group of the `--by` columns and every demand value (e.g. the
//! trajectory frequency), each tested supply value (e.g. the motors'
//! bandwidth) is a cell. A cell passes when *all* its cases pass: status ok,
//! `metric <= threshold`, and no saturated period (unless allowed). Other
//! varying parameters thus count as conditions the actuator must cope with.
//!
//! - Requirements (`--require EXPR`, over result columns) add to the
//!   threshold: a case passes only if every one holds, and a case that fails
//!   one is blamed on the first it fails.
//! - A failing cell's reason is its worst case's, in the order `error`,
//!   `diverged`, `saturation`, a requirement (the first failed), `metric`.
//! - The passing supplies form intervals of consecutive tested values; the
//!   main band is the widest (most values; the lower on a tie).
//! - An edge is censored when it is the lowest or highest value tested for
//!   that row: the true edge lies beyond the study's range.
//! - Supply values are compared exactly; only values with cases for that
//!   (group, demand) count, and the row says how many.

use std::collections::BTreeMap;

use super::format::format_number;
use super::report::Key;
use super::table::{Projection, ResultsTable};
use crate::ReportError;
use armsweep_study::{CaseValues, CellValue, Criterion, Requirement};

/// What to match (column names, already resolved).
#[derive(Clone, Debug)]
pub struct MatchSpec {
    pub demand: String,
    pub supply: String,
    pub metric: String,
    pub threshold: f64,
    pub by: Vec<String>,
    pub allow_saturation: bool,
    /// Conditions every passing case meets besides the threshold, in order.
    pub require: Vec<Requirement>,
}

/// The outcome of a cell: its worst case's ([`armsweep_study::Criterion`]).
pub use armsweep_study::Outcome;

impl MatchSpec {
    /// The per-case rule of this match.
    pub fn criterion(&self) -> Criterion {
        Criterion {
            metric: self.metric.clone(),
            threshold: self.threshold,
            allow_saturation: self.allow_saturation,
            require: self.require.clone(),
        }
    }
}

/// One tested supply value of a row.
#[derive(Clone, Debug, PartialEq)]
pub struct SupplyCell {
    pub supply: f64,
    pub outcome: Outcome,
    pub cases: usize,
    /// Worst metric among the cell's ok cases (NaN if none).
    pub worst: f64,
}

impl SupplyCell {
    /// A cell of no case yet.
    fn new(supply: f64) -> Self {
        SupplyCell {
            supply,
            outcome: Outcome::Pass,
            cases: 0,
            worst: f64::NAN,
        }
    }
}

/// One (group, demand) row: its band of passing supplies.
#[derive(Clone, Debug, PartialEq)]
pub struct BandRow {
    /// `--by` values, in order.
    pub group: Vec<String>,
    pub demand: f64,
    /// Every tested supply, ascending.
    pub cells: Vec<SupplyCell>,
    /// Passing intervals of consecutive tested supplies, (low, high).
    pub intervals: Vec<(f64, f64)>,
    /// The main (widest) interval.
    pub band: Option<Band>,
    /// The passing cell with the smallest metric: (supply, metric).
    pub best: Option<(f64, f64)>,
    pub cases: usize,
    /// Empty when a band exists; otherwise the dominant failure and the best
    /// metric seen.
    pub note: String,
}

/// The main band of a row and what bounds it.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    pub low: f64,
    pub high: f64,
    /// The edge is the lowest (highest) value tested.
    pub low_censored: bool,
    pub high_censored: bool,
    /// Why the value below (above) the band fails; `None` when censored.
    pub fail_below: Option<Outcome>,
    pub fail_above: Option<Outcome>,
    /// The tested supply just below (above) the band, the failing side of
    /// the edge's bracket; `None` when censored.
    pub below: Option<f64>,
    pub above: Option<f64>,
}

impl Band {
    /// The low edge's bracket as a relative width, `band_low / below − 1`
    /// (`None` when censored): the true edge lies within it.
    pub fn low_bracket(&self) -> Option<f64> {
        self.below.map(|b| self.low / b - 1.0)
    }

    /// The high edge's bracket, `above / band_high − 1`.
    pub fn high_bracket(&self) -> Option<f64> {
        self.above.map(|a| a / self.high - 1.0)
    }
}

impl BandRow {
    pub fn tested(&self) -> usize {
        self.cells.len()
    }
}

/// Computes every row's band, streamed: memory holds one cell per
/// (group, demand, supply), never the rows.
pub fn bands(t: &ResultsTable, spec: &MatchSpec) -> Result<Vec<BandRow>, ReportError> {
    for c in [&spec.demand, &spec.supply, &spec.metric] {
        if !t.is_numeric(c) {
            return Err(ReportError::not_numeric(c, ""));
        }
    }
    let criterion = spec.criterion();
    let wanted: Vec<String> = [
        spec.demand.clone(),
        spec.supply.clone(),
        "status".into(),
        "saturated_periods".into(),
    ]
    .into_iter()
    .chain(spec.by.iter().cloned())
    .chain(criterion.columns())
    .collect();
    let p = Projection::new(t, wanted.iter().map(String::as_str));
    let at = |c: &str| p.index(c);
    let (demand, supply, metric) = (at(&spec.demand), at(&spec.supply), at(&spec.metric));
    let (status, saturated) = (at("status"), at("saturated_periods"));
    let by: Vec<usize> = spec.by.iter().map(|c| at(c)).collect();
    // Per row, its cells in ascending supply: the rows of a grid meet their
    // supplies in order, so a cell is almost always appended.
    let mut rows: BTreeMap<(Vec<String>, Key), Vec<SupplyCell>> = BTreeMap::new();
    t.scan(&p, |batch| {
        for i in 0..batch.len() {
            let (Some(d), Some(s)) = (batch.num(demand, i), batch.num(supply, i)) else {
                continue;
            };
            if !d.is_finite() || !s.is_finite() {
                continue;
            }
            let group: Vec<String> = by.iter().map(|&b| t.label(&p, batch, b, i)).collect();
            let cells = rows.entry((group, Key(d))).or_default();
            let k = match cells.last() {
                Some(last) if Key(last.supply) == Key(s) => cells.len() - 1,
                Some(last) if Key(last.supply) > Key(s) => {
                    match cells.binary_search_by(|c| Key(c.supply).cmp(&Key(s))) {
                        Ok(k) => k,
                        Err(k) => {
                            cells.insert(k, SupplyCell::new(s));
                            k
                        }
                    }
                }
                _ => {
                    cells.push(SupplyCell::new(s));
                    cells.len() - 1
                }
            };
            let cell = &mut cells[k];
            cell.cases += 1;
            let status = batch.text(status, i);
            let m = batch.num(metric, i);
            if let Some(m) = m.filter(|m| status == Some("ok") && m.is_finite()) {
                cell.worst = if cell.worst.is_nan() {
                    m
                } else {
                    cell.worst.max(m)
                };
            }
            let value = |c: &str| -> CellValue<'_> {
                p.names()
                    .iter()
                    .position(|n| n == c)
                    .map_or(CellValue::Null, |k| CellValue::from(batch.get(k, i)))
            };
            let case = criterion.classify(&CaseValues {
                status,
                metric: m,
                saturated: batch.num(saturated, i),
                value: &value,
            })?;
            cell.outcome = cell.outcome.max(case);
        }
        Ok(())
    })?;
    let mut out: Vec<BandRow> = rows
        .into_iter()
        .map(|((group, d), cells)| row(group, d.0, cells, spec))
        .collect();
    // Groups in natural order (numbers as numbers: 121 before 1102), then
    // demand ascending.
    out.sort_by(|a, b| {
        a.group
            .iter()
            .zip(&b.group)
            .map(|(x, y)| super::report::label_order(x, y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.demand.total_cmp(&b.demand))
    });
    Ok(out)
}

fn row(group: Vec<String>, demand: f64, cells: Vec<SupplyCell>, spec: &MatchSpec) -> BandRow {
    let cases = cells.iter().map(|c| c.cases).sum();
    // Runs of consecutive passing cells, as index ranges.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for (i, c) in cells.iter().enumerate() {
        if c.outcome == Outcome::Pass {
            match runs.last_mut() {
                Some((_, end)) if *end + 1 == i => *end = i,
                _ => runs.push((i, i)),
            }
        }
    }
    let intervals = runs
        .iter()
        .map(|&(a, b)| (cells[a].supply, cells[b].supply))
        .collect();
    // The widest run; the first (lowest) on a tie.
    let main = runs
        .iter()
        .copied()
        .fold(None, |best: Option<(usize, usize)>, r| match best {
            Some(b) if b.1 - b.0 >= r.1 - r.0 => Some(b),
            _ => Some(r),
        });
    let band = main.map(|(a, b)| Band {
        low: cells[a].supply,
        high: cells[b].supply,
        low_censored: a == 0,
        high_censored: b + 1 == cells.len(),
        fail_below: (a > 0).then(|| cells[a - 1].outcome),
        fail_above: (b + 1 < cells.len()).then(|| cells[b + 1].outcome),
        below: (a > 0).then(|| cells[a - 1].supply),
        above: (b + 1 < cells.len()).then(|| cells[b + 1].supply),
    });
    let best = cells
        .iter()
        .filter(|c| c.outcome == Outcome::Pass)
        .min_by(|x, y| x.worst.total_cmp(&y.worst))
        .map(|c| (c.supply, c.worst));
    let note = if band.is_some() {
        String::new()
    } else {
        let mut count: BTreeMap<Outcome, usize> = BTreeMap::new();
        for c in &cells {
            *count.entry(c.outcome).or_default() += 1;
        }
        let dominant = count
            .iter()
            .max_by_key(|(o, n)| (**n, std::cmp::Reverse(**o)))
            .map(|(o, n)| format!("{} in {n} of {}", o.describe(&spec.require), cells.len()))
            .unwrap_or_default();
        let seen = cells
            .iter()
            .filter(|c| !c.worst.is_nan())
            .min_by(|x, y| x.worst.total_cmp(&y.worst));
        match seen {
            Some(c) => format!(
                "no supply value passes ({dominant}); best {} = {} at {} = {}",
                spec.metric,
                format_number(c.worst),
                spec.supply,
                format_number(c.supply)
            ),
            None => format!("no supply value passes ({dominant}); no case finished ok"),
        }
    };
    BandRow {
        group,
        demand,
        cells,
        intervals,
        band,
        best,
        cases,
        note,
    }
}

/// The typed table of bands: snake_case names, numbers as float64, flags
/// as booleans, empty cells as nulls. `group_names` are the `--by` columns'.
pub fn bands_batch(rows: &[BandRow], spec: &MatchSpec) -> arrow::record_batch::RecordBatch {
    use arrow::array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
    use arrow::datatypes::{DataType, Field, Schema};
    use std::sync::Arc;
    let mut fields = Vec::new();
    let mut cols: Vec<ArrayRef> = Vec::new();
    for (g, name) in spec.by.iter().enumerate() {
        // A numeric `--by` column stays a number.
        let numbers: Option<Vec<f64>> = rows.iter().map(|r| r.group[g].parse().ok()).collect();
        match numbers {
            Some(v) if !v.is_empty() => {
                fields.push(Field::new(name, DataType::Float64, false));
                cols.push(Arc::new(Float64Array::from_iter_values(v)));
            }
            _ => {
                fields.push(Field::new(name, DataType::Utf8, false));
                cols.push(Arc::new(StringArray::from_iter_values(
                    rows.iter().map(|r| r.group[g].as_str()),
                )));
            }
        }
    }
    let num = |name: &str,
               f: &dyn Fn(&BandRow) -> Option<f64>,
               fields: &mut Vec<Field>,
               cols: &mut Vec<ArrayRef>| {
        fields.push(Field::new(name, DataType::Float64, true));
        cols.push(Arc::new(Float64Array::from_iter(rows.iter().map(f))));
    };
    let flag = |name: &str,
                f: &dyn Fn(&BandRow) -> Option<bool>,
                fields: &mut Vec<Field>,
                cols: &mut Vec<ArrayRef>| {
        fields.push(Field::new(name, DataType::Boolean, true));
        cols.push(Arc::new(BooleanArray::from_iter(rows.iter().map(f))));
    };
    let text = |name: &str,
                f: &dyn Fn(&BandRow) -> Option<String>,
                fields: &mut Vec<Field>,
                cols: &mut Vec<ArrayRef>| {
        fields.push(Field::new(name, DataType::Utf8, true));
        cols.push(Arc::new(StringArray::from_iter(rows.iter().map(f))));
    };
    let reason = |o: Option<Outcome>, censored: bool| {
        Some(if censored {
            "none".into()
        } else {
            o.map_or("none".into(), |o| o.describe(&spec.require))
        })
    };
    num(&spec.demand, &|r| Some(r.demand), &mut fields, &mut cols);
    num(
        "band_low",
        &|r| r.band.as_ref().map(|b| b.low),
        &mut fields,
        &mut cols,
    );
    num(
        "band_high",
        &|r| r.band.as_ref().map(|b| b.high),
        &mut fields,
        &mut cols,
    );
    flag(
        "low_censored",
        &|r| r.band.as_ref().map(|b| b.low_censored),
        &mut fields,
        &mut cols,
    );
    flag(
        "high_censored",
        &|r| r.band.as_ref().map(|b| b.high_censored),
        &mut fields,
        &mut cols,
    );
    text(
        "fail_below",
        &|r| {
            r.band
                .as_ref()
                .and_then(|b| reason(b.fail_below, b.low_censored))
        },
        &mut fields,
        &mut cols,
    );
    text(
        "fail_above",
        &|r| {
            r.band
                .as_ref()
                .and_then(|b| reason(b.fail_above, b.high_censored))
        },
        &mut fields,
        &mut cols,
    );
    num(
        "below_band",
        &|r| r.band.as_ref().and_then(|b| b.below),
        &mut fields,
        &mut cols,
    );
    num(
        "above_band",
        &|r| r.band.as_ref().and_then(|b| b.above),
        &mut fields,
        &mut cols,
    );
    num(
        "low_bracket",
        &|r| r.band.as_ref().and_then(Band::low_bracket),
        &mut fields,
        &mut cols,
    );
    num(
        "high_bracket",
        &|r| r.band.as_ref().and_then(Band::high_bracket),
        &mut fields,
        &mut cols,
    );
    num(
        "ratio_low",
        &|r| r.band.as_ref().map(|b| b.low / r.demand),
        &mut fields,
        &mut cols,
    );
    num(
        "ratio_high",
        &|r| r.band.as_ref().map(|b| b.high / r.demand),
        &mut fields,
        &mut cols,
    );
    num(
        "best_supply",
        &|r| r.best.map(|b| b.0),
        &mut fields,
        &mut cols,
    );
    num(
        "best_metric",
        &|r| r.best.map(|b| b.1),
        &mut fields,
        &mut cols,
    );
    text(
        "intervals",
        &|r| {
            Some(
                r.intervals
                    .iter()
                    .map(|(a, b)| format!("{}-{}", format_number(*a), format_number(*b)))
                    .collect::<Vec<_>>()
                    .join("; "),
            )
        },
        &mut fields,
        &mut cols,
    );
    fields.push(Field::new("tested", DataType::UInt64, false));
    cols.push(Arc::new(UInt64Array::from_iter_values(
        rows.iter().map(|r| r.tested() as u64),
    )));
    fields.push(Field::new("cases", DataType::UInt64, false));
    cols.push(Arc::new(UInt64Array::from_iter_values(
        rows.iter().map(|r| r.cases as u64),
    )));
    text(
        "note",
        &|r| (!r.note.is_empty()).then(|| r.note.clone()),
        &mut fields,
        &mut cols,
    );
    arrow::record_batch::RecordBatch::try_new(Arc::new(Schema::new(fields)), cols)
        .expect("one column per field")
}

/// `schemas/bands.md`: the columns of `armsweep match --out` (generated by
/// `armsweep schema --bands`, checked in CI).
pub fn bands_markdown() -> String {
    let rows: [(&str, &str, &str); 20] = [
        ("<by columns>", "float64 or string", "the `--by` values of the row (numbers stay numbers), one column each, named as in the results"),
        ("<demand column>", "float64", "the demand value of the row, e.g. `trajectory_omega` [rad/s]"),
        ("band_low", "float64, nullable", "lowest supply of the main band (the widest run of consecutive tested supplies that pass); null when none passes"),
        ("band_high", "float64, nullable", "highest supply of the main band"),
        ("low_censored", "bool, nullable", "band_low is the lowest supply tested: the true edge lies below the study's range"),
        ("high_censored", "bool, nullable", "band_high is the highest supply tested: the true edge lies above the study's range"),
        ("fail_below", "string, nullable", "why the tested supply just below the band fails: saturation, metric, diverged, error, or `require EXPR` (the first `--require` its worst case fails); none when censored"),
        ("fail_above", "string, nullable", "why the tested supply just above the band fails; none when censored"),
        ("below_band", "float64, nullable", "the tested supply just below band_low, the failing side of the low edge's bracket (the true edge lies between the two); null when censored"),
        ("above_band", "float64, nullable", "the tested supply just above band_high, the failing side of the high edge's bracket; null when censored"),
        ("low_bracket", "float64, nullable", "the low edge's bracket as a relative width, band_low / below_band − 1 (a grid's spacing there; within a `[search]`'s tolerance once it finished); null when censored"),
        ("high_bracket", "float64, nullable", "the high edge's bracket, above_band / band_high − 1; null when censored"),
        ("ratio_low", "float64, nullable", "band_low / demand"),
        ("ratio_high", "float64, nullable", "band_high / demand"),
        ("best_supply", "float64, nullable", "the passing supply with the smallest metric"),
        ("best_metric", "float64, nullable", "that metric (the worst of the cell's cases)"),
        ("intervals", "string", "every passing interval, low-high, separated by `; `"),
        ("tested", "uint64", "distinct supply values with cases for this row"),
        ("cases", "uint64", "cases behind the row"),
        ("note", "string, nullable", "when nothing passes: the dominant failure and the best metric seen"),
    ];
    let mut out = String::from(
        "# Band columns\n\nGenerated by `armsweep schema --bands`; do not edit. One row per (`--by` group, demand value) of\n`armsweep match --out FILE.csv|FILE.parquet`. A cell (group, demand, supply) passes when all its cases\nfinish ok, meet `metric <= threshold` and every `--require` condition, and never saturate (unless\n`--allow-saturation`); a failing cell's reason is its worst case's, in the order error, diverged,\nsaturation, requirement (the first one failed), metric. `ratio_low` and `ratio_high` divide by the demand\nwhatever it is: they read as bandwidth ratios only when supply and demand are both frequencies.\n\n| column | type | meaning |\n|---|---|---|\n",
    );
    for (name, ty, meaning) in rows {
        out.push_str(&format!("| `{name}` | {ty} | {meaning} |\n"));
    }
    out
}
