//! The `[report]` table of a study file: the figures and the comparison
//! table `armsweep report` draws for the study (docs/results.md, "Reports a
//! study declares").
//!
//! ```toml
//! [[report.figure]]
//! name = "msqerr1"                     # file stem (default: y)
//! x = "payload_error"                  # parameter name or results column
//! y = "msqerr1"
//! by = ["actuator", "control.period"]  # one line per combination
//! facet = ["payload_error"]            # one panel per combination (small multiples)
//! log_x = false                        # default: log when positive and spanning 20x
//! title = "MSQERR1 against payload error"
//!
//! [report.comparison]                  # ours beside values printed elsewhere
//! name = "table1"                      # writes table1.md
//! title = "Table 1: ours beside the paper's"
//! keys = ["payload_error", "control.period"]   # numeric parameters naming a row
//! metrics = ["msqerr1", "msqerr2"]
//! by = "actuator"                      # one "ours" column per value
//! reference = "paper"                  # header of the given values' columns
//! note = "..."
//! rows = [{ payload_error = 0.05, "control.period" = 0.05, msqerr1 = 1.2e-5, msqerr2 = 4.47e-4 }]
//! ```

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use super::load::{convert, table, Ctx};
use super::StudyError;
use crate::params::{hint_among, Value};

/// What `armsweep report` draws for a study.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReportDecl {
    pub figures: Vec<FigureDecl>,
    pub comparison: Option<ComparisonDecl>,
}

/// One declared figure: its file stem and what it plots, with names as
/// written (parameter names or results columns); the report resolves them
/// to columns.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureDecl {
    /// File stem of the SVG and PNG.
    pub name: String,
    pub plot: PlotSpec,
}

/// What a figure plots: `y` against `x`, one line per combination of `by`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSpec {
    pub x: String,
    pub y: String,
    pub by: Vec<String>,
    /// One panel per combination of these (small multiples sharing axes
    /// and legend); empty: one panel.
    pub facet: Vec<String>,
    /// `None`: decide from the data (log when positive and spanning ≥ 20×).
    pub log_x: Option<bool>,
    pub log_y: Option<bool>,
    /// `None`: "<study>: <y> vs <x>".
    pub title: Option<String>,
}

/// A table of our figures beside reference values given in the study file.
#[derive(Clone, Debug, PartialEq)]
pub struct ComparisonDecl {
    /// File stem of the markdown table.
    pub name: String,
    pub title: String,
    /// Numeric parameters whose values name a row.
    pub keys: Vec<String>,
    /// Figures compared, each as a reference column and our column(s).
    pub metrics: Vec<String>,
    /// A parameter with one "ours" column per value (optional).
    pub by: Option<String>,
    /// What the reference values are, for the column headers ("paper").
    pub reference: String,
    pub rows: Vec<ComparisonRow>,
    /// Printed under the table.
    pub note: String,
}

/// One row: its key values (in `keys` order) and the reference value of
/// each metric (in `metrics` order; `None` where the reference has none).
#[derive(Clone, Debug, PartialEq)]
pub struct ComparisonRow {
    pub keys: Vec<f64>,
    pub reference: Vec<Option<f64>>,
}

/// A name the report will look up in the results, with where it was written.
pub(super) struct NameRef {
    pub name: String,
    pub offset: usize,
}

const REPORT_KEYS: &[&str] = &["figure", "comparison"];
const FIGURE_KEYS: &[&str] = &["name", "x", "y", "by", "facet", "log_x", "log_y", "title"];
const COMPARISON_KEYS: &[&str] = &[
    "name",
    "title",
    "keys",
    "metrics",
    "by",
    "reference",
    "note",
    "rows",
];

pub(super) fn unknown_key(
    cx: &Ctx,
    k: &Spanned<std::borrow::Cow<str>>,
    place: &str,
    allowed: &[&str],
) -> StudyError {
    let hint = hint_among(k.get_ref(), allowed.iter().copied());
    cx.err(
        k.span().start,
        format!(
            "unknown key `{}` in {place}{hint} (allowed: {})",
            k.get_ref(),
            allowed.join(", ")
        ),
    )
}

fn text(cx: &Ctx, v: &Spanned<DeValue>, what: &str) -> Result<String, StudyError> {
    match v.get_ref() {
        DeValue::String(s) if !s.trim().is_empty() => Ok(s.to_string()),
        DeValue::String(_) => Err(cx.err(v.span().start, format!("`{what}` is empty"))),
        other => Err(cx.err(
            v.span().start,
            format!("`{what}` must be a string, got a {}", other.type_str()),
        )),
    }
}

fn boolean(cx: &Ctx, v: &Spanned<DeValue>, what: &str) -> Result<bool, StudyError> {
    match v.get_ref() {
        DeValue::Boolean(b) => Ok(*b),
        other => Err(cx.err(
            v.span().start,
            format!("`{what}` must be true or false, got a {}", other.type_str()),
        )),
    }
}

/// A string or a list of strings, each with its offset.
fn names(cx: &Ctx, v: &Spanned<DeValue>, what: &str) -> Result<Vec<NameRef>, StudyError> {
    let items: Vec<&Spanned<DeValue>> = match v.get_ref() {
        DeValue::String(_) => vec![v],
        DeValue::Array(a) => a.iter().collect(),
        other => {
            return Err(cx.err(
                v.span().start,
                format!(
                    "`{what}` must be a name or a list of names, got a {}",
                    other.type_str()
                ),
            ))
        }
    };
    items
        .into_iter()
        .map(|i| {
            Ok(NameRef {
                name: text(cx, i, what)?,
                offset: i.span().start,
            })
        })
        .collect()
}

/// Parses `[report]`; returns the declaration and every name it refers to.
pub(super) fn parse(
    cx: &Ctx,
    v: &Spanned<DeValue>,
) -> Result<(ReportDecl, Vec<NameRef>), StudyError> {
    let t = table(cx, v, "[report]")?;
    let mut refs = Vec::new();
    let mut decl = ReportDecl::default();
    for (k, _) in t.iter() {
        if !REPORT_KEYS.contains(&k.get_ref().as_ref()) {
            return Err(unknown_key(cx, k, "[report]", REPORT_KEYS));
        }
    }
    if let Some(f) = t.get("figure") {
        let figs: Vec<&Spanned<DeValue>> = match f.get_ref() {
            DeValue::Array(a) => a.iter().collect(),
            DeValue::Table(_) => vec![f],
            _ => return Err(cx.err(
                f.span().start,
                "`report.figure` must be tables: write `[[report.figure]]` with x = ..., y = ...",
            )),
        };
        for fig in figs {
            let ft = table(cx, fig, "[[report.figure]]")?;
            for (k, _) in ft.iter() {
                if !FIGURE_KEYS.contains(&k.get_ref().as_ref()) {
                    return Err(unknown_key(cx, k, "[[report.figure]]", FIGURE_KEYS));
                }
            }
            let one = |key: &str| -> Result<NameRef, StudyError> {
                let v = ft.get(key).ok_or_else(|| {
                    cx.err(fig.span().start, format!("a `[[report.figure]]` needs `{key} = \"...\"` (a parameter name or results column)"))
                })?;
                Ok(NameRef {
                    name: text(cx, v, key)?,
                    offset: v.span().start,
                })
            };
            let (x, y) = (one("x")?, one("y")?);
            let by = match ft.get("by") {
                Some(v) => names(cx, v, "by")?,
                None => Vec::new(),
            };
            let facet = match ft.get("facet") {
                Some(v) => names(cx, v, "facet")?,
                None => Vec::new(),
            };
            let name = match ft.get("name") {
                Some(v) => {
                    let n = text(cx, v, "name")?;
                    if !n
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
                    {
                        return Err(cx.err(v.span().start, format!("figure name `{n}` is a file stem: use letters, digits, - and _ only")));
                    }
                    if decl.figures.iter().any(|f: &FigureDecl| f.name == n) {
                        return Err(cx.err(
                            v.span().start,
                            format!("two figures are named `{n}`: give each its own `name`"),
                        ));
                    }
                    n
                }
                None => y.name.replace('.', "_"),
            };
            let opt_bool = |key: &str| ft.get(key).map(|v| boolean(cx, v, key)).transpose();
            decl.figures.push(FigureDecl {
                name,
                plot: PlotSpec {
                    x: x.name.clone(),
                    y: y.name.clone(),
                    by: by.iter().map(|b| b.name.clone()).collect(),
                    facet: facet.iter().map(|b| b.name.clone()).collect(),
                    log_x: opt_bool("log_x")?,
                    log_y: opt_bool("log_y")?,
                    title: ft.get("title").map(|v| text(cx, v, "title")).transpose()?,
                },
            });
            refs.push(x);
            refs.push(y);
            refs.extend(by);
            refs.extend(facet);
        }
    }
    if let Some(c) = t.get("comparison") {
        let (comparison, more) = comparison(cx, c)?;
        decl.comparison = Some(comparison);
        refs.extend(more);
    }
    Ok((decl, refs))
}

fn comparison(
    cx: &Ctx,
    v: &Spanned<DeValue>,
) -> Result<(ComparisonDecl, Vec<NameRef>), StudyError> {
    let ct = table(cx, v, "[report.comparison]")?;
    for (k, _) in ct.iter() {
        if !COMPARISON_KEYS.contains(&k.get_ref().as_ref()) {
            return Err(unknown_key(cx, k, "[report.comparison]", COMPARISON_KEYS));
        }
    }
    let need = |key: &str, example: &str| {
        ct.get(key).ok_or_else(|| {
            cx.err(
                v.span().start,
                format!("`[report.comparison]` needs `{key}`, e.g. {example}"),
            )
        })
    };
    let keys = names(cx, need("keys", "keys = [\"payload_error\"]")?, "keys")?;
    let metrics = names(cx, need("metrics", "metrics = [\"msqerr1\"]")?, "metrics")?;
    if keys.is_empty() || metrics.is_empty() {
        return Err(cx.err(
            v.span().start,
            "`keys` and `metrics` of `[report.comparison]` need at least one name each",
        ));
    }
    let by = match ct.get("by") {
        Some(b) => Some(NameRef {
            name: text(cx, b, "by")?,
            offset: b.span().start,
        }),
        None => None,
    };
    let rows_v = need("rows", "rows = [{ payload_error = 0.1, msqerr1 = 3.1e-5 }]")?;
    let DeValue::Array(rows_a) = rows_v.get_ref() else {
        return Err(cx.err(rows_v.span().start, "`rows` must be a list of tables, e.g. rows = [{ payload_error = 0.1, msqerr1 = 3.1e-5 }]"));
    };
    let mut rows = Vec::new();
    for r in rows_a.iter() {
        let rt = table(cx, r, "a row of `rows`")?;
        let mut entries = Vec::new();
        flatten_row(rt, "", &mut entries);
        for (name, at, _) in &entries {
            if !keys.iter().chain(&metrics).any(|k| &k.name == name) {
                let allowed: Vec<&str> = keys
                    .iter()
                    .chain(&metrics)
                    .map(|k| k.name.as_str())
                    .collect();
                let hint = hint_among(name, allowed.iter().copied());
                return Err(cx.err(*at, format!("`{name}` is neither a key nor a metric of this comparison{hint} (allowed: {})", allowed.join(", "))));
            }
        }
        let number = |name: &str| -> Result<Option<f64>, StudyError> {
            match entries.iter().find(|(n, _, _)| n == name) {
                None => Ok(None),
                Some((_, _, v)) => match convert(cx, v)? {
                    Value::Float(x) if x.is_finite() => Ok(Some(x)),
                    Value::Int(i) => Ok(Some(i as f64)),
                    other => Err(cx.err(
                        v.span().start,
                        format!("`{name}` must be a finite number, got {other}"),
                    )),
                },
            }
        };
        let mut key_values = Vec::new();
        for k in &keys {
            match number(&k.name)? {
                Some(x) => key_values.push(x),
                None => {
                    return Err(cx.err(
                        r.span().start,
                        format!(
                            "this row has no `{}`: every row gives each key ({})",
                            k.name,
                            keys.iter()
                                .map(|k| k.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ))
                }
            }
        }
        let reference = metrics
            .iter()
            .map(|m| number(&m.name))
            .collect::<Result<_, _>>()?;
        rows.push(ComparisonRow {
            keys: key_values,
            reference,
        });
    }
    if rows.is_empty() {
        return Err(cx.err(
            rows_v.span().start,
            "`rows` is empty: give one table per row of the comparison",
        ));
    }
    let opt_text = |key: &str| ct.get(key).map(|v| text(cx, v, key)).transpose();
    let decl = ComparisonDecl {
        name: opt_text("name")?.unwrap_or_else(|| "comparison".into()),
        title: opt_text("title")?.unwrap_or_else(|| "Ours beside the reference".into()),
        keys: keys.iter().map(|k| k.name.clone()).collect(),
        metrics: metrics.iter().map(|k| k.name.clone()).collect(),
        by: by.as_ref().map(|b| b.name.clone()),
        reference: opt_text("reference")?.unwrap_or_else(|| "reference".into()),
        rows,
        note: opt_text("note")?.unwrap_or_default(),
    };
    if !decl
        .name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(cx.err(
            v.span().start,
            format!(
                "comparison name `{}` is a file stem: use letters, digits, - and _ only",
                decl.name
            ),
        ));
    }
    let mut refs = keys;
    refs.extend(metrics);
    refs.extend(by);
    Ok((decl, refs))
}

/// A row's entries with dotted names (`control.period = 0.05` written
/// unquoted nests a table).
fn flatten_row<'a, 'i>(
    t: &'a DeTable<'i>,
    prefix: &str,
    out: &mut Vec<(String, usize, &'a Spanned<DeValue<'i>>)>,
) {
    for (k, v) in t.iter() {
        let name = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        match v.get_ref() {
            DeValue::Table(inner) => flatten_row(inner, &name, out),
            _ => out.push((name, k.span().start, v)),
        }
    }
}

/// The results column a name refers to among `columns`: the name itself, its
/// snake_case form (`control.period` → `control_period`), or joint 1 of a
/// per-joint one (`motor.bandwidth` → `motor_bandwidth_j1`).
pub fn resolve_column<'c>(name: &str, columns: &'c [String]) -> Option<&'c str> {
    let snake = name.replace('.', "_");
    [name.to_string(), snake.clone(), format!("{snake}_j1")]
        .into_iter()
        .find_map(|c| columns.iter().find(|k| **k == c))
        .map(String::as_str)
}

/// Checks that every name of the declaration is a column of the study's results.
pub(super) fn check_names(
    cx: &Ctx,
    refs: &[NameRef],
    columns: &[String],
) -> Result<(), StudyError> {
    for r in refs {
        if resolve_column(&r.name, columns).is_none() {
            let snake = r.name.replace('.', "_");
            let hint = hint_among(&snake, columns.iter().map(String::as_str));
            return Err(cx.err(r.offset, format!("`{}` is not a column of this study's results{hint} (a parameter name such as control.period, or a column from schemas/results.md)", r.name)));
        }
    }
    Ok(())
}

/// The JSON Schema of `[report]`.
pub fn report_schema() -> serde_json::Value {
    let name = serde_json::json!({ "type": "string", "description": "a parameter name (control.period; per-joint ones mean joint 1) or a results column (peak_voltage_j2, see schemas/results.md)" });
    let names = serde_json::json!({ "anyOf": [name, { "type": "array", "items": name }] });
    let stem = serde_json::json!({ "type": "string", "pattern": "^[A-Za-z0-9_-]+$" });
    serde_json::json!({
        "type": "object",
        "description": "what `armsweep report` draws for this study",
        "additionalProperties": false,
        "properties": {
            "figure": {
                "type": "array",
                "description": "figures: y against x, one line per combination of by",
                "items": {
                    "type": "object",
                    "required": ["x", "y"],
                    "additionalProperties": false,
                    "properties": {
                        "name": { "allOf": [stem], "description": "file stem of the SVG and PNG (default: y)" },
                        "x": name, "y": name, "by": names,
                        "facet": { "allOf": [names], "description": "one panel per combination of these (small multiples sharing axes and legend)" },
                        "log_x": { "type": "boolean", "description": "default: log when positive and spanning 20x" },
                        "log_y": { "type": "boolean", "description": "default: log when positive and spanning 20x" },
                        "title": { "type": "string" }
                    }
                }
            },
            "comparison": {
                "type": "object",
                "description": "a table of ours beside reference values given here (e.g. a paper's printed table)",
                "required": ["keys", "metrics", "rows"],
                "additionalProperties": false,
                "properties": {
                    "name": { "allOf": [stem], "description": "file stem of the markdown table (default: comparison)" },
                    "title": { "type": "string" },
                    "keys": { "type": "array", "items": name, "minItems": 1, "description": "numeric parameters whose values name a row" },
                    "metrics": { "type": "array", "items": name, "minItems": 1, "description": "figures compared" },
                    "by": { "allOf": [name], "description": "one column of ours per value of this parameter" },
                    "reference": { "type": "string", "default": "reference", "description": "what the given values are, for the headers" },
                    "note": { "type": "string", "description": "printed under the table" },
                    "rows": {
                        "type": "array", "minItems": 1,
                        "items": { "type": "object", "description": "the row's key values and the reference value of each metric", "additionalProperties": { "anyOf": [{ "type": "number" }, { "type": "object" }] } }
                    }
                }
            }
        }
    })
}
