//! `armsweep match`: actuator-bandwidth matching.
//!
//! For every group of the `--by` columns and every demand value (e.g. the
//! trajectory frequency), find the least supply value (e.g. the motor's
//! bandwidth or gear ratio) whose cases *all* meet the requirement:
//! status ok, `metric <= threshold`, and no saturated period (unless allowed).
//!
//! - Ties: supply values are compared exactly; all cases that share a
//!   (group, demand, supply) cell must pass for the cell to pass (other
//!   varying parameters count as conditions the actuator must cope with).
//! - Missing cases: only supply values present for that (group, demand) are
//!   considered; the row reports how many were tested.
//! - Non-monotone results: the least passing value is reported, and if a
//!   larger supply value fails again the row is marked `monotone = false`
//!   with the failing value in its note.
//! - No supply value passes: `supply` is empty and the note gives the best
//!   metric seen and where.

use std::collections::BTreeMap;

use super::report::Key;
use super::table::{format_number, ResultsTable};
use crate::ReportError;

/// What to match (column names, already resolved).
#[derive(Clone, Debug, PartialEq)]
pub struct MatchSpec {
    pub demand: String,
    pub supply: String,
    pub metric: String,
    pub threshold: f64,
    pub by: Vec<String>,
    pub allow_saturation: bool,
}

/// One (group, demand) row of the frontier.
#[derive(Clone, Debug, PartialEq)]
pub struct FrontierRow {
    /// `--by` values, in order.
    pub group: Vec<String>,
    pub demand: f64,
    /// The least sufficient supply value, if any.
    pub supply: Option<f64>,
    /// Distinct supply values with cases for this demand.
    pub supply_values_tested: usize,
    pub cases: usize,
    /// Every tested supply value above `supply` passes too.
    pub monotone: bool,
    pub note: String,
}

#[derive(Default)]
struct Cell {
    cases: usize,
    pass: bool,
    /// Worst metric among the cell's ok cases (NaN if none).
    worst: f64,
}

pub fn frontier(t: &ResultsTable, spec: &MatchSpec) -> Result<Vec<FrontierRow>, ReportError> {
    let demand = t
        .num(&spec.demand)
        .ok_or_else(|| ReportError::not_numeric(&spec.demand, ""))?;
    let supply = t
        .num(&spec.supply)
        .ok_or_else(|| ReportError::not_numeric(&spec.supply, ""))?;
    let metric = t
        .num(&spec.metric)
        .ok_or_else(|| ReportError::not_numeric(&spec.metric, ""))?;
    let saturated = t.num("saturated_periods");
    let mut cells: BTreeMap<(Vec<String>, Key), BTreeMap<Key, Cell>> = BTreeMap::new();
    for i in 0..t.rows {
        if !demand[i].is_finite() || !supply[i].is_finite() {
            continue;
        }
        let group: Vec<String> = spec.by.iter().map(|b| t.column(b).label(i)).collect();
        let cell = cells
            .entry((group, Key(demand[i])))
            .or_default()
            .entry(Key(supply[i]))
            .or_insert(Cell {
                cases: 0,
                pass: true,
                worst: f64::NAN,
            });
        cell.cases += 1;
        let sat_ok = spec.allow_saturation || saturated.is_none_or(|s| s[i] == 0.0);
        let ok = t.ok(i) && metric[i].is_finite();
        if ok {
            cell.worst = if cell.worst.is_nan() {
                metric[i]
            } else {
                cell.worst.max(metric[i])
            };
        }
        cell.pass &= ok && metric[i] <= spec.threshold && sat_ok;
    }
    let mut rows = Vec::new();
    for ((group, d), by_supply) in cells {
        let least = by_supply.iter().find(|(_, c)| c.pass).map(|(s, _)| s.0);
        let cases = by_supply.values().map(|c| c.cases).sum();
        let (monotone, note) = match least {
            Some(s0) => match by_supply.iter().find(|(s, c)| s.0 > s0 && !c.pass) {
                Some((s, _)) => (
                    false,
                    format!(
                        "non-monotone: fails again at {} = {}",
                        spec.supply,
                        format_number(s.0)
                    ),
                ),
                None => (true, String::new()),
            },
            None => {
                let best = by_supply
                    .iter()
                    .filter(|(_, c)| !c.worst.is_nan())
                    .min_by(|a, b| a.1.worst.total_cmp(&b.1.worst));
                let note = match best {
                    Some((s, c)) => format!(
                        "no supply value suffices (best: {} = {} at {} = {})",
                        spec.metric,
                        format_number(c.worst),
                        spec.supply,
                        format_number(s.0)
                    ),
                    None => "no supply value suffices (no case finished ok)".to_string(),
                };
                (true, note)
            }
        };
        rows.push(FrontierRow {
            group,
            demand: d.0,
            supply: least,
            supply_values_tested: by_supply.len(),
            cases,
            monotone,
            note,
        });
    }
    Ok(rows)
}

/// Writes a table of text cells (the printed frontier) as CSV or Parquet.
pub fn write_string_table(
    path: &std::path::Path,
    header: &[String],
    rows: &[Vec<String>],
    format: armsweep_study::TableFormat,
) -> Result<(), ReportError> {
    use std::sync::Arc;
    let fields: Vec<arrow::datatypes::Field> = header
        .iter()
        .map(|h| arrow::datatypes::Field::new(h, arrow::datatypes::DataType::Utf8, false))
        .collect();
    let cols: Vec<arrow::array::ArrayRef> = (0..header.len())
        .map(|c| {
            Arc::new(arrow::array::StringArray::from_iter_values(
                rows.iter().map(|r| r[c].as_str()),
            )) as arrow::array::ArrayRef
        })
        .collect();
    let batch = arrow::record_batch::RecordBatch::try_new(
        Arc::new(arrow::datatypes::Schema::new(fields)),
        cols,
    )
    .expect("one text column per header cell");
    Ok(armsweep_study::write_table(path, &batch, format)?)
}
