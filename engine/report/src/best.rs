//! `armsweep best`: for each demand value (and `--by` group), the passing
//! case that minimises a column — the designer's answer ("for a 0.8 s move,
//! the cheapest motor that passes is X at gear ratio Y").
//!
//! - A case passes when its status is ok, it never saturated (unless
//!   allowed), its metric (when one is given) is at most the threshold, every
//!   requirement holds, and the column to minimise has a value.
//! - Each case stands alone: the parameters that vary besides the demand and
//!   the groups are the design choices. A condition the design must survive
//!   (a payload error) belongs in `--by`, or in `match`, which asks every
//!   case of a cell to pass.
//! - Several columns to minimise are taken in order (lexicographic: the
//!   cheapest motor, then the smallest gear ratio among the cheapest);
//!   remaining ties go to the lowest `case_id`.

use std::collections::HashMap;

use super::report::label_order;
use super::table::{Projection, ResultsTable};
use crate::ReportError;
use armsweep_study::params::{Kind, Settings, Value, PARAMS};
use armsweep_study::read::{Cell, ColumnKind, OwnedCell, Rows};
use armsweep_study::text::shell_word;
use armsweep_study::{CellValue, Outcome, Requirement, Study};

/// What `best` looks for (column names, already resolved).
#[derive(Clone, Debug)]
pub struct BestSpec {
    pub demand: String,
    /// The columns whose smallest values win, in order of precedence.
    pub minimise: Vec<String>,
    pub by: Vec<String>,
    /// `(metric column, largest acceptable value)`, when given.
    pub metric: Option<(String, f64)>,
    pub require: Vec<Requirement>,
    pub allow_saturation: bool,
}

/// One (group, demand) answer.
#[derive(Clone, Debug, PartialEq)]
pub struct BestRow {
    /// `--by` values, in order.
    pub group: Vec<String>,
    pub demand: f64,
    /// The winning case's values of [`Best::columns`]; `None` when no
    /// case passes.
    pub winner: Option<Vec<OwnedCell>>,
    /// Cases that pass, of `cases`.
    pub passing: usize,
    pub cases: usize,
}

/// Every answer of a `best`, and what each winner carries.
#[derive(Clone, Debug, PartialEq)]
pub struct Best {
    pub rows: Vec<BestRow>,
    /// The columns each winner's values are of.
    pub columns: Vec<String>,
    /// The columns a table of answers shows after the group, the demand,
    /// the case id and the minimised columns ([`shown_columns`]).
    pub shown: Vec<String>,
}

impl Best {
    /// The winner of `row`'s value of column `name` (null when it has no
    /// winner or does not carry the column).
    pub fn cell<'a>(&self, row: &'a BestRow, name: &str) -> Cell<'a> {
        match (&row.winner, self.columns.iter().position(|c| c == name)) {
            (Some(w), Some(k)) => w[k].as_cell(),
            _ => Cell::Null,
        }
    }
}

/// A group's state while streaming: the best key so far and where its row is.
struct Entry {
    row: BestRow,
    /// The minimised values and the case id of the best so far.
    key: Vec<f64>,
    /// The best so far is row `k` of the batch being folded (its values
    /// not copied yet).
    pending: Option<usize>,
}

/// The columns a winner carries: what the table shows, what reruns it.
fn carried(t: &ResultsTable, spec: &BestSpec) -> Vec<String> {
    let variation = t.swept_variation();
    let mut out: Vec<String> = vec!["case_id".into()];
    let mut add = |c: &str| {
        if t.has(c) && !out.iter().any(|o| o == c) {
            out.push(c.to_string());
        }
    };
    for c in &spec.minimise {
        add(c);
    }
    for c in variation.columns() {
        add(c);
    }
    if let Some((m, _)) = &spec.metric {
        add(m);
    }
    for r in &spec.require {
        for c in r.columns() {
            add(c);
        }
    }
    for c in ["msqerr1", "max_position_error", "saturated_periods"] {
        add(c);
    }
    // What a rerun command and a GUI link read.
    for c in ["robot", armsweep_study::ROBOT_FILE, "trajectory_kind"] {
        add(c);
    }
    for spec in PARAMS.iter().filter(|p| matches!(p.kind, Kind::Catalog)) {
        add(&spec.column());
    }
    out
}

/// The best passing case of every (group, demand), groups and demands in
/// ascending order (numbers as numbers), streamed: memory holds one entry
/// per (group, demand), never the rows.
///
/// A case passes by the one pass rule ([`armsweep_study::judge`], as
/// `match` and `[search]` apply it) when every column to minimise has a
/// value.
pub fn best(t: &ResultsTable, spec: &BestSpec) -> Result<Best, ReportError> {
    if !t.is_numeric(&spec.demand) {
        return Err(ReportError::not_numeric(&spec.demand, " (the demand)"));
    }
    if let Some(c) = spec.minimise.iter().find(|c| !t.is_numeric(c)) {
        return Err(ReportError::not_numeric(c, " (a column to minimise)"));
    }
    if spec.minimise.is_empty() {
        return Err(ReportError::NoColumn {
            key: String::new(),
            hint: ": give a column to minimise".into(),
        });
    }
    if let Some((metric, _)) = &spec.metric {
        if !t.is_numeric(metric) {
            return Err(ReportError::not_numeric(metric, " (the metric)"));
        }
    }
    let columns = carried(t, spec);
    let mut variation = t.swept_variation();
    let wanted: Vec<String> = [
        spec.demand.clone(),
        "status".into(),
        "saturated_periods".into(),
    ]
    .into_iter()
    .chain(spec.by.iter().cloned())
    .chain(spec.metric.iter().map(|(m, _)| m.clone()))
    .chain(
        spec.require
            .iter()
            .flat_map(|r| r.read_columns().map(String::from)),
    )
    .chain(columns.iter().cloned())
    .chain(variation.columns().map(String::from))
    .collect();
    let p = Projection::new(t, wanted.iter().map(String::as_str));
    let at = |c: &str| p.index(c);
    let (demand, status, saturated) = (at(&spec.demand), at("status"), at("saturated_periods"));
    let by: Vec<usize> = spec.by.iter().map(|c| at(c)).collect();
    let minimise: Vec<usize> = spec.minimise.iter().map(|c| at(c)).collect();
    let metric = spec.metric.as_ref().map(|(m, x)| (at(m), *x));
    let carry: Vec<usize> = columns.iter().map(|c| at(c)).collect();
    let case_id = at("case_id");
    let mut entries: Vec<Entry> = Vec::new();
    let mut index: HashMap<(Vec<String>, u64), usize> = HashMap::new();
    let mut dirty: Vec<usize> = Vec::new();
    t.scan(&p, |rows: &Rows| {
        variation.observe(&p, rows);
        for i in 0..rows.len() {
            let Some(d) = rows.num(demand, i).filter(|d| d.is_finite()) else {
                continue;
            };
            let group: Vec<String> = by.iter().map(|&b| t.label(&p, rows, b, i)).collect();
            let k = *index
                .entry((group, d.to_bits()))
                .or_insert_with_key(|(group, _)| {
                    entries.push(Entry {
                        row: BestRow {
                            group: group.clone(),
                            demand: d,
                            winner: None,
                            passing: 0,
                            cases: 0,
                        },
                        key: Vec::new(),
                        pending: None,
                    });
                    entries.len() - 1
                });
            let e = &mut entries[k];
            e.row.cases += 1;
            let value = |c: &str| -> CellValue<'_> {
                p.names()
                    .iter()
                    .position(|n| n == c)
                    .map_or(CellValue::Null, |k| CellValue::from(rows.get(k, i)))
            };
            let outcome = armsweep_study::judge(
                rows.text(status, i).filter(|s| !s.is_empty()),
                rows.num(saturated, i),
                spec.allow_saturation,
                metric.map(|(m, x)| (rows.num(m, i), x)),
                &spec.require,
                &value,
            )?;
            let key: Option<Vec<f64>> = minimise
                .iter()
                .map(|&c| rows.num(c, i).filter(|x| !x.is_nan()))
                .collect();
            let (Outcome::Pass, Some(mut key)) = (outcome, key) else {
                continue;
            };
            e.row.passing += 1;
            key.push(rows.num(case_id, i).unwrap_or(f64::NAN));
            let better = e.key.is_empty() || key < e.key;
            if better {
                e.key = key;
                if e.pending.replace(i).is_none() {
                    dirty.push(k);
                }
            }
        }
        // The winners found in this batch keep their values past it.
        for k in dirty.drain(..) {
            let e = &mut entries[k];
            if let Some(i) = e.pending.take() {
                e.row.winner = Some(carry.iter().map(|&c| t.owned(&p, rows, c, i)).collect());
            }
        }
        Ok(())
    })?;
    let mut out: Vec<BestRow> = entries.into_iter().map(|e| e.row).collect();
    out.sort_by(|a, b| a.group.cmp(&b.group).then(a.demand.total_cmp(&b.demand)));
    out.sort_by(|a, b| {
        label_order(&a.group.join(", "), &b.group.join(", ")).then(a.demand.total_cmp(&b.demand))
    });
    let shown = shown_columns(&variation.swept_columns(t), t, spec);
    Ok(Best {
        rows: out,
        columns,
        shown,
    })
}

/// The columns a table of answers shows after the group, the demand, the
/// case id and the minimised columns: the design (the parameters the study
/// sweeps, `swept`, other than those), then the figures (the metric, the
/// requirements' columns, msqerr1, max_position_error, saturated_periods),
/// each once.
pub fn shown_columns(swept: &[String], t: &ResultsTable, spec: &BestSpec) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut add = |c: &str| {
        let taken = c == spec.demand
            || spec.minimise.iter().any(|m| m == c)
            || spec.by.iter().any(|b| b == c);
        if !taken && t.has(c) && !out.iter().any(|o| o == c) {
            out.push(c.to_string());
        }
    };
    for c in swept {
        add(c);
    }
    if let Some((metric, _)) = &spec.metric {
        add(metric);
    }
    for r in &spec.require {
        for c in r.columns() {
            add(c);
        }
    }
    for c in ["msqerr1", "max_position_error", "saturated_periods"] {
        add(c);
    }
    out
}

/// The typed table of answers: the `--by` columns, the demand, `case_id`
/// (null when nothing passes), the minimised column and [`Best::shown`]
/// (numbers as float64, integer columns as int64, text as strings, nulls
/// where no case passes), `passing` and `cases`, then `command` and
/// `gui_url` when given (one per row).
pub fn best_batch(
    t: &ResultsTable,
    answer: &Best,
    spec: &BestSpec,
    commands: &[Option<String>],
    urls: &[Option<String>],
) -> arrow::record_batch::RecordBatch {
    use arrow::array::{ArrayRef, Float64Array, Int64Array, StringArray, UInt64Array};
    use arrow::datatypes::{DataType, Field, Schema};
    use std::sync::Arc;
    let rows = &answer.rows;
    let mut fields = Vec::new();
    let mut cols: Vec<ArrayRef> = Vec::new();
    let unit = |c: &str| HashMap::from([("unit".to_string(), t.stored_unit(c))]);
    for (g, name) in spec.by.iter().enumerate() {
        let numbers: Option<Vec<f64>> = rows.iter().map(|r| r.group[g].parse().ok()).collect();
        match numbers {
            Some(v) if !v.is_empty() => {
                fields.push(Field::new(name, DataType::Float64, false).with_metadata(unit(name)));
                cols.push(Arc::new(Float64Array::from_iter_values(v)));
            }
            _ => {
                fields.push(Field::new(name, DataType::Utf8, false).with_metadata(unit(name)));
                cols.push(Arc::new(StringArray::from_iter_values(
                    rows.iter().map(|r| r.group[g].as_str()),
                )));
            }
        }
    }
    fields
        .push(Field::new(&spec.demand, DataType::Float64, false).with_metadata(unit(&spec.demand)));
    cols.push(Arc::new(Float64Array::from_iter_values(
        rows.iter().map(|r| r.demand),
    )));
    fields.push(Field::new("case_id", DataType::UInt64, true));
    cols.push(Arc::new(UInt64Array::from_iter(rows.iter().map(
        |r| match answer.cell(r, "case_id") {
            Cell::Int(id) => Some(id as u64),
            _ => None,
        },
    ))));
    let shown: Vec<&String> = spec.minimise.iter().chain(&answer.shown).collect();
    for c in shown {
        let cells = || rows.iter().map(|r| answer.cell(r, c));
        match t.kind(c) {
            Some(ColumnKind::Int) => {
                fields.push(Field::new(c, DataType::Int64, true).with_metadata(unit(c)));
                cols.push(Arc::new(Int64Array::from_iter(cells().map(|v| match v {
                    Cell::Int(i) => Some(i),
                    _ => None,
                }))));
            }
            Some(ColumnKind::Float) => {
                fields.push(Field::new(c, DataType::Float64, true).with_metadata(unit(c)));
                cols.push(Arc::new(Float64Array::from_iter(
                    cells().map(|v| v.as_f64().filter(|x| !x.is_nan())),
                )));
            }
            _ => {
                fields.push(Field::new(c, DataType::Utf8, true).with_metadata(unit(c)));
                cols.push(Arc::new(StringArray::from_iter(cells().map(|v| match v {
                    Cell::Text(s) if !s.is_empty() => Some(s.to_string()),
                    Cell::Bool(b) => Some(b.to_string()),
                    _ => None,
                }))));
            }
        }
    }
    for (name, f) in [
        (
            "passing",
            (|r: &BestRow| r.passing) as fn(&BestRow) -> usize,
        ),
        ("cases", |r: &BestRow| r.cases),
    ] {
        fields.push(Field::new(name, DataType::UInt64, false));
        cols.push(Arc::new(UInt64Array::from_iter_values(
            rows.iter().map(|r| f(r) as u64),
        )));
    }
    for (name, values) in [("command", commands), ("gui_url", urls)] {
        if !values.is_empty() {
            fields.push(Field::new(name, DataType::Utf8, true));
            cols.push(Arc::new(StringArray::from_iter(values.iter().cloned())));
        }
    }
    arrow::record_batch::RecordBatch::try_new(Arc::new(Schema::new(fields)), cols)
        .expect("one column per field")
}

/// The settings that rerun a case whose values `cell` gives: the study's
/// own for its case (`study.case`), with file paths taken from the row,
/// where the run recorded them absolute: a motor catalogue's from
/// `motor_catalog`, a URDF arm's from `robot_file` (the `robot` column holds
/// the file's `<robot name>`). `None` when the case cannot be named by
/// settings alone (the study defines its own robot, or the row does not
/// record its URDF file).
pub fn rerun_settings<'a>(study: &Study, cell: &dyn Fn(&str) -> Cell<'a>) -> Option<Settings> {
    if study.robot.is_some() {
        return None;
    }
    let Cell::Int(id) = cell("case_id") else {
        return None;
    };
    let mut settings = study.case(id as u64).ok()??;
    let recorded = |column: &str| match cell(column) {
        Cell::Text(v) if !v.is_empty() => Some(v.to_string()),
        _ => None,
    };
    for (name, value) in settings.iter_mut() {
        let spec = PARAMS.iter().find(|p| p.name == *name)?;
        let urdf = matches!(spec.kind, Kind::Robot(_))
            && matches!(value, Value::Text(p) if armsweep_study::robots::is_urdf(p));
        if urdf {
            // The copy's path is relative to the results folder: never it.
            *value = Value::Text(recorded(armsweep_study::ROBOT_FILE)?);
        } else if matches!(spec.kind, Kind::Catalog) {
            if let Some(path) = recorded(&spec.column()) {
                *value = Value::Text(path);
            }
        }
    }
    Some(settings)
}

/// A setting as `--set` takes it: per-joint lists comma-separated.
pub fn setting_text(v: &Value) -> String {
    match v {
        Value::List(l) => l
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(","),
        other => other.to_string(),
    }
}

/// `armsweep simulate --set K=V …` for `settings`, each word quoted for a
/// POSIX shell where it needs to be ([`shell_word`]: a control character
/// keeps the command on one line, exactly).
pub fn rerun_command(settings: &Settings) -> String {
    let mut cmd = String::from("armsweep simulate");
    for (k, v) in settings {
        cmd.push_str(" --set ");
        cmd.push_str(&shell_word(&format!("{k}={}", setting_text(v))));
    }
    cmd
}

/// The GUI page that opens with `settings` (`?set=K=V&set=…`), on `port`
/// of 127.0.0.1.
pub fn gui_url(settings: &Settings, port: u16) -> String {
    let query: Vec<String> = settings
        .iter()
        .map(|(k, v)| {
            format!(
                "set={}",
                percent_encode(&format!("{k}={}", setting_text(v)))
            )
        })
        .collect();
    format!("http://127.0.0.1:{port}/?{}", query.join("&"))
}

/// Percent-encoding of a query value: unreserved characters (RFC 3986)
/// and `=` `,` kept, everything else as `%XX` bytes.
fn percent_encode(s: &str) -> String {
    let mut out = String::new();
    for b in s.bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'=' | b',' => {
                out.push(b as char)
            }
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_and_urls_quote_what_needs_quoting() {
        let mut s = Settings::new();
        s.insert("motor.gear_ratio", Value::List(vec![30.0, 50.0]));
        s.insert("motor.model", Value::Text("M 120's".into()));
        s.insert("payload_error", Value::Float(0.1));
        assert_eq!(
            rerun_command(&s),
            "armsweep simulate --set motor.gear_ratio=30,50 --set 'motor.model=M 120'\\''s' --set payload_error=0.1"
        );
        assert_eq!(
            gui_url(&s, 8765),
            "http://127.0.0.1:8765/?set=motor.gear_ratio=30,50&set=motor.model=M%20120%27s&set=payload_error=0.1"
        );
        // A control character keeps the command on one line, exactly.
        let mut s = Settings::new();
        s.insert("robot", Value::Text("arms/a\nb's.urdf".into()));
        assert_eq!(
            rerun_command(&s),
            "armsweep simulate --set $'robot=arms/a\\x0ab\\'s.urdf'"
        );
        assert_eq!(
            gui_url(&s, 1),
            "http://127.0.0.1:1/?set=robot=arms%2Fa%0Ab%27s.urdf"
        );
    }
}
