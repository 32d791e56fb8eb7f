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

use std::collections::BTreeMap;

use super::frontier::cell_value;
use super::report::{label_order, Key};
use super::table::{Column, ResultsTable};
use crate::ReportError;
use armsweep_study::params::{Kind, Settings, Value, PARAMS};
use armsweep_study::text::shell_word;
use armsweep_study::{Outcome, Requirement, Study};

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
    /// The winning case's row in the table; `None` when no case passes.
    pub row: Option<usize>,
    /// Cases that pass, of `cases`.
    pub passing: usize,
    pub cases: usize,
}

/// Whether row `i` passes `spec`: the one pass rule
/// ([`armsweep_study::judge`], as `match` and `[search]` apply it), and
/// every column to minimise has a value.
pub fn passes(t: &ResultsTable, i: usize, spec: &BestSpec) -> Result<bool, ReportError> {
    let num = |c: &str| t.num(c).map_or(f64::NAN, |v| v[i]);
    let status = match t.columns.get("status") {
        Some(Column::Text(s)) if !s[i].is_empty() => Some(s[i].as_str()),
        _ => None,
    };
    let outcome = armsweep_study::judge(
        status,
        Some(num("saturated_periods")),
        spec.allow_saturation,
        spec.metric
            .as_ref()
            .map(|(m, threshold)| (num(m), *threshold)),
        &spec.require,
        &|c| cell_value(t, c, i),
    )?;
    Ok(outcome == Outcome::Pass && !spec.minimise.iter().any(|c| num(c).is_nan()))
}

/// The best passing case of every (group, demand), groups and demands in
/// ascending order (numbers as numbers).
pub fn best(t: &ResultsTable, spec: &BestSpec) -> Result<Vec<BestRow>, ReportError> {
    let demand = t
        .num(&spec.demand)
        .ok_or_else(|| ReportError::not_numeric(&spec.demand, " (the demand)"))?;
    let minimise: Vec<&[f64]> = spec
        .minimise
        .iter()
        .map(|c| {
            t.num(c)
                .ok_or_else(|| ReportError::not_numeric(c, " (a column to minimise)"))
        })
        .collect::<Result<_, _>>()?;
    if spec.minimise.is_empty() {
        return Err(ReportError::NoColumn {
            key: String::new(),
            hint: ": give a column to minimise".into(),
        });
    }
    if let Some((metric, _)) = &spec.metric {
        t.num(metric)
            .ok_or_else(|| ReportError::not_numeric(metric, " (the metric)"))?;
    }
    let case_id = t.num("case_id").unwrap_or(&[]);
    let mut rows: BTreeMap<(Vec<String>, Key), BestRow> = BTreeMap::new();
    for (i, &d) in demand.iter().enumerate() {
        if !d.is_finite() {
            continue;
        }
        let group: Vec<String> = spec.by.iter().map(|b| t.column(b).label(i)).collect();
        let entry = rows.entry((group.clone(), Key(d))).or_insert(BestRow {
            group,
            demand: d,
            row: None,
            passing: 0,
            cases: 0,
        });
        entry.cases += 1;
        if !passes(t, i, spec)? {
            continue;
        }
        entry.passing += 1;
        let id = |k: usize| case_id.get(k).copied().unwrap_or(k as f64);
        let key = |k: usize| {
            minimise
                .iter()
                .map(|c| c[k])
                .chain([id(k)])
                .collect::<Vec<f64>>()
        };
        let better = match entry.row {
            None => true,
            Some(b) => key(i) < key(b),
        };
        if better {
            entry.row = Some(i);
        }
    }
    let mut out: Vec<BestRow> = rows.into_values().collect();
    out.sort_by(|a, b| {
        label_order(&a.group.join(", "), &b.group.join(", ")).then(a.demand.total_cmp(&b.demand))
    });
    Ok(out)
}

/// The columns a table of answers shows after the group, the demand, the
/// case id and the minimised columns: the design (the parameters the study
/// sweeps, other than those), then the figures (the metric, the requirements'
/// columns, msqerr1, max_position_error, saturated_periods), each once.
pub fn shown_columns(t: &ResultsTable, spec: &BestSpec) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut add = |c: &str| {
        let taken = c == spec.demand
            || spec.minimise.iter().any(|m| m == c)
            || spec.by.iter().any(|b| b == c);
        if !taken && t.columns.contains_key(c) && !out.iter().any(|o| o == c) {
            out.push(c.to_string());
        }
    };
    for c in t.swept_columns() {
        add(&c);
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
/// (null when nothing passes), the minimised column and [`shown_columns`]
/// (numbers as float64, integer columns as int64, text as strings, nulls
/// where no case passes),
/// `passing` and `cases`, then `command` and `gui_url` when given (one per
/// row).
pub fn best_batch(
    t: &ResultsTable,
    rows: &[BestRow],
    spec: &BestSpec,
    commands: &[Option<String>],
    urls: &[Option<String>],
) -> arrow::record_batch::RecordBatch {
    use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
    use arrow::datatypes::{DataType, Field, Schema};
    use std::collections::HashMap;
    use std::sync::Arc;
    let mut fields = Vec::new();
    let mut cols: Vec<ArrayRef> = Vec::new();
    let unit = |c: &str| {
        HashMap::from([(
            "unit".to_string(),
            t.units.get(c).cloned().unwrap_or_else(|| "-".into()),
        )])
    };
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
    let case_id = t.num("case_id");
    fields.push(Field::new("case_id", DataType::UInt64, true));
    cols.push(Arc::new(UInt64Array::from_iter(rows.iter().map(|r| {
        r.row.map(|i| case_id.map_or(i as u64, |c| c[i] as u64))
    }))));
    let shown: Vec<String> = spec
        .minimise
        .iter()
        .cloned()
        .chain(shown_columns(t, spec))
        .collect();
    for c in &shown {
        match t.column(c) {
            Column::Num(v) if t.integers.contains(c) => {
                fields.push(Field::new(c, DataType::Int64, true).with_metadata(unit(c)));
                cols.push(Arc::new(arrow::array::Int64Array::from_iter(
                    rows.iter()
                        .map(|r| r.row.map(|i| v[i]).filter(|x| x.is_finite()))
                        .map(|x| x.map(|x| x as i64)),
                )));
            }
            Column::Num(v) => {
                fields.push(Field::new(c, DataType::Float64, true).with_metadata(unit(c)));
                cols.push(Arc::new(Float64Array::from_iter(
                    rows.iter()
                        .map(|r| r.row.map(|i| v[i]).filter(|x| !x.is_nan())),
                )));
            }
            Column::Text(v) => {
                fields.push(Field::new(c, DataType::Utf8, true).with_metadata(unit(c)));
                cols.push(Arc::new(StringArray::from_iter(
                    rows.iter()
                        .map(|r| r.row.map(|i| v[i].as_str()).filter(|s| !s.is_empty())),
                )));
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

/// The settings that rerun row `i` of the results: the study's own for its
/// case (`study.case`), with file paths taken from the row, where the run
/// recorded them absolute: a motor catalogue's from `motor_catalog`, a URDF
/// arm's from `robot_file` (the `robot` column holds the file's `<robot
/// name>`). `None` when the case cannot be named by settings alone (the
/// study defines its own robot, or the row does not record its URDF file).
pub fn rerun_settings(t: &ResultsTable, study: &Study, i: usize) -> Option<Settings> {
    if study.robot.is_some() {
        return None;
    }
    let id = t.num("case_id")?[i];
    let mut settings = study.case(id as u64).ok()??;
    let recorded = |column: &str| match t.columns.get(column) {
        Some(Column::Text(v)) if !v[i].is_empty() => Some(v[i].clone()),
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
