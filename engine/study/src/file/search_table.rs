//! `[search]` in a study file: its keys read and checked, located at
//! `file:line:column`. The plan it makes is [`super::search::SupplyGrid`];
//! its metric and requirements are checked against the results' columns
//! once the study (and so its columns) is known ([`resolve`]).

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use super::criterion::Criterion;
use super::load::{non_negative_int, number_field, string, table, Ctx};
use super::report::{resolve_column, unknown_key};
use super::requirement::Requirement;
use super::search::SupplyGrid;
use super::StudyError;
use crate::names::hint_among;
use crate::params::{check, did_you_mean, find, Kind, ParamSpec, Value};

const KEYS: &[&str] = &[
    "supply",
    "range",
    "metric",
    "threshold",
    "allow_saturation",
    "require",
    "tolerance",
    "initial",
    "demand",
];

/// Coarse points per cell when `initial` is not given.
pub const DEFAULT_INITIAL: u64 = 16;
/// The tolerance on a log scale when `tolerance` is not given (1 %).
pub const DEFAULT_TOLERANCE: f64 = 0.01;
/// The metric when `metric` is not given.
pub const DEFAULT_METRIC: &str = "msqerr1";

/// A `[search]`: per cell (each combination of the `[grid]` and `[[zip]]`
/// axes), the passing band of one supply parameter, found by bisection
/// (docs/paper.md, "Band search").
#[derive(Clone, Debug)]
pub struct Search {
    /// The parameter searched (a number, or a per-joint one set for every joint).
    pub supply: &'static ParamSpec,
    /// The supply values a search can evaluate, and their positions.
    pub grid: SupplyGrid,
    /// The tolerance as given: relative on a log scale, absolute on a linear one.
    pub tolerance: f64,
    /// What a passing case meets (metric, threshold, saturation, requirements).
    pub criterion: Criterion,
    /// The demand `match` reads the bands against (`demand = "…"`); `None`
    /// for the default, the grid axis with the most values.
    pub demand: Option<&'static ParamSpec>,
}

/// A `[search]` read, its names not yet checked against the columns.
pub(super) struct SearchDecl {
    pub search: Search,
    /// The metric as written and where.
    metric: (String, usize),
    /// Each requirement as written and where.
    require: Vec<(String, usize)>,
}

/// Reads `[search]`. `taken` claims the supply parameter (so that it is on
/// no axis, in no `[base]` and not derived); `axes` are the study's `[grid]`
/// and `[[zip]]` axes, one of which a `demand` must be.
pub(super) fn parse(
    cx: &Ctx,
    v: &Spanned<DeValue>,
    taken: &mut impl FnMut(&Ctx, &'static ParamSpec, usize, &str) -> Result<(), StudyError>,
    axes: &[&'static str],
) -> Result<SearchDecl, StudyError> {
    let t = table(cx, v, "[search]")?;
    let at = v.span().start;
    for (k, _) in t.iter() {
        if !KEYS.contains(&k.get_ref().as_ref()) {
            return Err(unknown_key(cx, k, "[search]", KEYS));
        }
    }
    let param = |key: &str| -> Result<Option<(&'static ParamSpec, usize)>, StudyError> {
        let Some(v) = t.get(key) else {
            return Ok(None);
        };
        let name = string(cx, v, &format!("[search] {key}"))?;
        let spec = find(&name).ok_or_else(|| {
            cx.err(
                v.span().start,
                format!(
                    "[search] {key} = \"{name}\" is not a parameter{} (`armsweep params` lists them)",
                    did_you_mean(&name)
                ),
            )
        })?;
        if !matches!(spec.kind, Kind::Float | Kind::PerJoint) {
            return Err(cx.err(
                v.span().start,
                format!("[search] {key} = \"{}\" is not a number: a search bisects a numeric parameter (a float or a per-joint one)", spec.name),
            ));
        }
        Ok(Some((spec, v.span().start)))
    };
    let Some((supply, supply_at)) = param("supply")? else {
        return Err(cx.err(
            at,
            "`[search]` needs `supply = \"PARAM\"`, the parameter whose passing band is searched, e.g. supply = \"motor.bandwidth\"",
        ));
    };
    taken(cx, supply, supply_at, "[search] supply")?;
    let demand = match param("demand")? {
        Some((spec, off)) => Some(demand_axis(cx, spec, off, axes)?),
        None => None,
    };

    let Some(range_v) = t.get("range") else {
        return Err(cx.err(
            at,
            "`[search]` needs `range = { min = …, max = …, scale = \"log\" }`, the supply values searched",
        ));
    };
    let range_t: &DeTable = table(cx, range_v, "[search] range")?;
    let range_at = range_v.span().start;
    for (k, _) in range_t.iter() {
        if !["min", "max", "scale"].contains(&k.get_ref().as_ref()) {
            return Err(unknown_key(
                cx,
                k,
                "[search] range",
                &["min", "max", "scale"],
            ));
        }
    }
    let (Some(min), Some(max)) = (
        number_field(cx, range_t, "min", range_at)?,
        number_field(cx, range_t, "max", range_at)?,
    ) else {
        return Err(cx.err(range_at, "`[search] range` needs both `min` and `max`"));
    };
    let log = match range_t.get("scale").map(|s| (s, s.get_ref())) {
        None => true,
        Some((_, DeValue::String(s))) if s.as_ref() == "log" => true,
        Some((_, DeValue::String(s))) if s.as_ref() == "linear" => false,
        Some((s, _)) => {
            return Err(cx.err(
                s.span().start,
                "`scale` is \"log\" (the default: points even in ln(supply), tolerance relative) or \"linear\" (tolerance in the supply's unit)",
            ))
        }
    };
    for x in [min, max] {
        check(supply, Value::Float(x)).map_err(|e| cx.err(range_at, e.to_string()))?;
    }
    let tolerance = match t.get("tolerance") {
        Some(v) => number_field(cx, t, "tolerance", v.span().start)?.expect("present"),
        None if log => DEFAULT_TOLERANCE,
        None => {
            return Err(cx.err(
                at,
                "a linear `[search] range` needs `tolerance = …` in the supply's unit (on a log scale it defaults to 0.01, 1 %)",
            ))
        }
    };
    let initial = match t.get("initial") {
        Some(v) => non_negative_int(cx, v, "[search] initial")?,
        None => DEFAULT_INITIAL,
    };
    let grid = SupplyGrid::new(min, max, log, initial, tolerance).map_err(|e| {
        let off = match () {
            _ if e.0.starts_with("tolerance") => t.get("tolerance").map(|v| v.span().start),
            _ if e.0.starts_with("initial") => t.get("initial").map(|v| v.span().start),
            _ => None,
        };
        cx.err(off.unwrap_or(range_at), format!("[search]: {e}"))
    })?;

    let metric = match t.get("metric") {
        Some(v) => (string(cx, v, "[search] metric")?, v.span().start),
        None => (DEFAULT_METRIC.to_string(), at),
    };
    let threshold = match t.get("threshold") {
        Some(v) => number_field(cx, t, "threshold", v.span().start)?.expect("present"),
        None => {
            return Err(cx.err(
                at,
                "`[search]` needs `threshold = …`, the largest acceptable metric (e.g. threshold = 1e-4 with metric = \"msqerr1\")",
            ))
        }
    };
    let allow_saturation = match t.get("allow_saturation") {
        None => false,
        Some(v) => match v.get_ref() {
            DeValue::Boolean(b) => *b,
            _ => return Err(cx.err(v.span().start, "`allow_saturation` is true or false")),
        },
    };
    let mut require = Vec::new();
    if let Some(v) = t.get("require") {
        let items: Vec<&Spanned<DeValue>> = match v.get_ref() {
            DeValue::Array(a) => a.iter().collect(),
            DeValue::String(_) => vec![v],
            _ => {
                return Err(cx.err(
                    v.span().start,
                    "`require` is a list of conditions over result columns, e.g. require = [\"current_ratio_rms_j1 <= 1\"]",
                ))
            }
        };
        for item in items {
            require.push((string(cx, item, "[search] require")?, item.span().start));
        }
    }
    Ok(SearchDecl {
        search: Search {
            supply,
            grid,
            tolerance,
            criterion: Criterion {
                metric: metric.0.clone(),
                threshold,
                allow_saturation,
                require: Vec::new(),
            },
            demand,
        },
        metric,
        require,
    })
}

/// A `demand` checked: `match` reads the bands against it and groups them
/// by the other axes, so it must be one of the cells' axes.
fn demand_axis(
    cx: &Ctx,
    spec: &'static ParamSpec,
    off: usize,
    axes: &[&'static str],
) -> Result<&'static ParamSpec, StudyError> {
    if axes.contains(&spec.name) {
        return Ok(spec);
    }
    let why = if axes.is_empty() {
        "this study has no [grid] or [[zip]] axis, so one cell and no demand to read bands against: put the demand on a [grid] axis, or remove `demand`".to_string()
    } else {
        format!(
            "the demand is one of the cells' axes ([grid] or [[zip]]): {}{}",
            axes.iter()
                .map(|a| format!("`{a}`"))
                .collect::<Vec<_>>()
                .join(", "),
            hint_among(spec.name, axes.iter().copied())
        )
    };
    Err(cx.err(
        off,
        format!(
            "[search] demand = \"{}\" is not an axis of this study; {why}",
            spec.name
        ),
    ))
}

/// The search with its metric and requirements resolved to the results'
/// `columns`; an unknown column is refused at its line with the closest one.
pub(super) fn resolve(
    cx: &Ctx,
    decl: SearchDecl,
    columns: &[String],
) -> Result<Search, StudyError> {
    let mut search = decl.search;
    let (metric, off) = decl.metric;
    search.criterion.metric = resolve_column(&metric, columns)
        .ok_or_else(|| {
            let hint = hint_among(&metric.replace('.', "_"), columns.iter().map(String::as_str));
            cx.err(
                off,
                format!("[search] metric = \"{metric}\" is not a column of this study's results{hint} (see schemas/results.md)"),
            )
        })?
        .to_string();
    for (text, off) in decl.require {
        let r =
            Requirement::parse(&text, columns).map_err(|e| cx.err(off, format!("[search] {e}")))?;
        search.criterion.require.push(r);
    }
    Ok(search)
}

/// The JSON Schema of `[search]`.
pub fn search_schema() -> serde_json::Value {
    let numeric: Vec<&str> = crate::params::PARAMS
        .iter()
        .filter(|p| matches!(p.kind, Kind::Float | Kind::PerJoint))
        .map(|p| p.name)
        .collect();
    serde_json::json!({
        "type": "object",
        "description": "per cell of the grid and zips, the passing band of one supply parameter, found by bisection (docs/paper.md, \"Band search\"); not with [sample]",
        "required": ["supply", "range", "threshold"],
        "additionalProperties": false,
        "properties": {
            "supply": { "enum": numeric, "description": "the numeric parameter searched; on no axis, in no [base] and not derived" },
            "range": {
                "type": "object",
                "required": ["min", "max"],
                "additionalProperties": false,
                "properties": {
                    "min": { "type": "number" },
                    "max": { "type": "number" },
                    "scale": { "enum": ["log", "linear"], "default": "log", "description": "log: points even in ln(supply), tolerance relative; linear: tolerance in the supply's unit" }
                }
            },
            "metric": { "type": "string", "default": DEFAULT_METRIC, "description": "the results column compared with threshold" },
            "threshold": { "type": "number", "description": "the largest acceptable metric" },
            "allow_saturation": { "type": "boolean", "default": false },
            "require": { "type": "array", "items": { "type": "string" }, "description": "conditions over result columns every passing case meets, as `match --require`" },
            "tolerance": { "type": "number", "exclusiveMinimum": 0, "default": DEFAULT_TOLERANCE, "description": "each edge bracketed to this: relative on a log scale (0.01 = 1 %), in the supply's unit on a linear one (required there)" },
            "initial": { "type": "integer", "minimum": 2, "default": DEFAULT_INITIAL, "description": "coarse points per cell before bisection; a band narrower than their spacing may be missed" },
            "demand": { "enum": numeric, "description": "the demand `match` reads the bands against; default the grid axis with the most values" }
        }
    })
}
