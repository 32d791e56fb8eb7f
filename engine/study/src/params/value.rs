//! Parameter values, their parsing from `KEY=VALUE` text and their checking
//! against the table.

use super::table::{self, Kind, ParamSpec};
use crate::names::shown;
use crate::names::text::{describe, forbidden_char};

/// A parameter's value.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Float(f64),
    /// Per-joint values, one per joint.
    List(Vec<f64>),
    Text(String),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => write!(f, "{}", shown(*x)),
            Value::List(v) => {
                write!(f, "[")?;
                for (i, x) in v.iter().enumerate() {
                    write!(f, "{}{}", if i > 0 { ", " } else { "" }, shown(*x))?;
                }
                write!(f, "]")
            }
            Value::Text(s) => write!(f, "{s}"),
        }
    }
}

/// A bad parameter: which key, and what is wrong and what would be right.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{key}`: {message}")]
pub struct ParamError {
    pub key: String,
    pub message: String,
    /// The case is valid but takes more steps than `integration.max_steps`
    /// allows (the GUI answers 422 rather than 400).
    pub too_much_work: bool,
}

impl ParamError {
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        ParamError {
            key: key.into(),
            message: message.into(),
            too_much_work: false,
        }
    }

    /// A case beyond `integration.max_steps`.
    pub fn too_much_work(key: impl Into<String>, message: impl Into<String>) -> Self {
        ParamError {
            too_much_work: true,
            ..ParamError::new(key, message)
        }
    }

    /// The error for a name that is not in the table, with suggestions.
    pub fn unknown(key: &str) -> Self {
        let hint = table::did_you_mean(key);
        ParamError::new(
            key,
            format!("unknown parameter{hint} (`armsweep params` lists every parameter)"),
        )
    }
}

/// Looks `key` up, or fails with the closest names.
pub fn spec(key: &str) -> Result<&'static ParamSpec, ParamError> {
    table::find(key).ok_or_else(|| ParamError::unknown(key))
}

fn finite(spec: &ParamSpec, text: &str, v: f64) -> Result<f64, ParamError> {
    if !v.is_finite() {
        return Err(ParamError::new(
            spec.name,
            format!(
                "got {text}; must be a finite number ({})",
                spec.range.describe()
            ),
        ));
    }
    if !spec.range.contains(v) {
        return Err(ParamError::new(
            spec.name,
            format!(
                "got {text}; allowed: {} [{}]",
                spec.range.describe(),
                spec.unit
            ),
        ));
    }
    Ok(v)
}

/// Parses `text` as a value of `spec` (as given after `--set KEY=`).
pub fn parse(spec: &ParamSpec, text: &str) -> Result<Value, ParamError> {
    let t = text.trim();
    let number = |s: &str| -> Result<f64, ParamError> {
        let s = s.trim();
        let v: f64 = s.parse().map_err(|_| {
            ParamError::new(
                spec.name,
                format!("got `{s}`; expected a number [{}]", spec.unit),
            )
        })?;
        finite(spec, s, v)
    };
    match spec.kind {
        Kind::Float => Ok(Value::Float(number(t)?)),
        Kind::PerJoint => {
            let inner = t
                .strip_prefix('[')
                .and_then(|s| s.strip_suffix(']'))
                .unwrap_or(t);
            let items: Vec<&str> = inner.split(',').collect();
            if items.len() == 1 {
                Ok(Value::Float(number(items[0])?))
            } else {
                Ok(Value::List(
                    items.into_iter().map(number).collect::<Result<_, _>>()?,
                ))
            }
        }
        Kind::Int => {
            let v: i64 = t.parse().map_err(|_| {
                ParamError::new(
                    spec.name,
                    format!("got `{t}`; expected an integer ({})", spec.range.describe()),
                )
            })?;
            check(spec, Value::Int(v))
        }
        Kind::Bool => match t {
            "true" => Ok(Value::Bool(true)),
            "false" => Ok(Value::Bool(false)),
            _ => Err(ParamError::new(
                spec.name,
                format!("got `{t}`; expected true or false"),
            )),
        },
        Kind::Choice(_) | Kind::Robot(_) | Kind::Link | Kind::Catalog | Kind::MotorModel => {
            check(spec, Value::Text(t.to_string()))
        }
    }
}

/// Checks an already-typed value (e.g. from TOML) against `spec`, converting
/// integers to floats where a number is expected.
pub fn check(spec: &ParamSpec, value: Value) -> Result<Value, ParamError> {
    let mismatch =
        |v: &Value| ParamError::new(spec.name, format!("got {v}; expected {}", spec.kind_text()));
    match (spec.kind, value) {
        (Kind::Float, Value::Int(i)) => Ok(Value::Float(finite(spec, &i.to_string(), i as f64)?)),
        (Kind::Float, Value::Float(x)) => Ok(Value::Float(finite(spec, &shown(x), x)?)),
        (Kind::PerJoint, Value::Int(i)) => {
            Ok(Value::Float(finite(spec, &i.to_string(), i as f64)?))
        }
        (Kind::PerJoint, Value::Float(x)) => Ok(Value::Float(finite(spec, &shown(x), x)?)),
        (Kind::PerJoint, Value::List(v)) => {
            if v.is_empty() {
                return Err(ParamError::new(
                    spec.name,
                    "got an empty list; expected a number or one per joint",
                ));
            }
            for x in &v {
                finite(spec, &shown(*x), *x)?;
            }
            Ok(Value::List(v))
        }
        (Kind::Int, Value::Int(i)) => {
            if spec.range.contains(i as f64) {
                Ok(Value::Int(i))
            } else {
                Err(ParamError::new(
                    spec.name,
                    format!("got {i}; allowed: {}", spec.range.describe()),
                ))
            }
        }
        (Kind::Bool, Value::Bool(b)) => Ok(Value::Bool(b)),
        (Kind::Choice(options), Value::Text(s)) => {
            if options.contains(&s.as_str()) {
                Ok(Value::Text(s))
            } else {
                let hint = table::hint_among(&s, options.iter().copied());
                Err(ParamError::new(
                    spec.name,
                    format!("got `{s}`; expected one of {}{hint}", options.join(", ")),
                ))
            }
        }
        (Kind::Robot(_), Value::Text(s)) if forbidden_char(&s).is_some() => {
            Err(ParamError::new(
                spec.name,
                format!(
                    "got {s:?}, which holds {}; a robot's name or path has no control characters or invisible formatting characters",
                    describe(forbidden_char(&s).expect("just found"))
                ),
            ))
        }
        (Kind::Robot(names), Value::Text(s)) => {
            if names.contains(&s.as_str()) || crate::robots::is_urdf(&s) {
                Ok(Value::Text(s))
            } else {
                let hint = table::hint_among(&s, names.iter().copied());
                Err(ParamError::new(
                    spec.name,
                    format!("got `{s}`; expected a built-in robot ({}){hint}, or a URDF file's path ending in .urdf", names.join(", ")),
                ))
            }
        }
        (Kind::Catalog | Kind::MotorModel, Value::Text(s))
            if s.trim().is_empty() || forbidden_char(&s).is_some() =>
        {
            let holds = forbidden_char(&s)
                .map(|c| format!(", which holds {}", describe(c)))
                .unwrap_or_default();
            Err(ParamError::new(
                spec.name,
                format!(
                    "got {s:?}{holds}; expected {} (not empty, no control characters or invisible formatting characters)",
                    spec.kind_text()
                ),
            ))
        }
        (Kind::Catalog, Value::Text(s)) => {
            if s.ends_with(".csv") {
                Ok(Value::Text(s))
            } else {
                Err(ParamError::new(
                    spec.name,
                    format!("got `{s}`; expected a CSV file's path ending in .csv"),
                ))
            }
        }
        (Kind::MotorModel, Value::Text(s)) => {
            if s.split(',').any(|n| n.trim().is_empty()) {
                Err(ParamError::new(
                    spec.name,
                    format!("got `{s}`: an empty name; give one name, or one per joint separated by commas"),
                ))
            } else {
                Ok(Value::Text(
                    s.split(',').map(str::trim).collect::<Vec<_>>().join(","),
                ))
            }
        }
        (Kind::Link, Value::Text(s)) => {
            if s.is_empty() || forbidden_char(&s).is_some() {
                Err(ParamError::new(
                    spec.name,
                    format!("got {s:?}; expected a link's name from the URDF file (not empty, no control characters or invisible formatting characters)"),
                ))
            } else {
                Ok(Value::Text(s))
            }
        }
        (_, v) => Err(mismatch(&v)),
    }
}

/// Splits `KEY=VALUE` and parses it.
pub fn parse_assignment(text: &str) -> Result<(&'static ParamSpec, Value), ParamError> {
    let (key, value) = text
        .split_once('=')
        .ok_or_else(|| ParamError::new(text, "expected KEY=VALUE, e.g. control.period=0.025"))?;
    let spec = spec(key.trim())?;
    Ok((spec, parse(spec, value)?))
}
