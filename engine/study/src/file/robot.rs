//! A study's own robot: `[robot]` (links, payload) and `[motors]` (per-joint
//! constants), so a user's arm needs no code.
//!
//! ```toml
//! [robot]
//! name = "myarm"            # the value of the `robot` column
//! kind = "planar"           # planar | dh_standard | dh_modified
//! payload = 1.0             # kg at the tool point (default 0)
//! links = [
//!   { length = 0.5, mass = 6.0, com = 0.25, inertia = 0.125 },          # planar
//! # { a = 0.43, alpha = 0.0, d = 0.0, mass = 17.4, com = [-0.36, 0.006, 0.23],
//! #   inertia = [0.13, 0.524, 0.539] },                                 # DH: diagonal or 3x3
//! ]
//! [motors]                  # one number for every joint, or one per joint
//! ra = [1.0, 1.5]
//! la = 2e-3
//! ki = [0.25, 0.15]
//! kb = [0.25, 0.15]
//! jm = [2e-4, 1e-4]
//! bm = [1e-4, 5e-5]
//! gear_ratio = 30
//! vmax = 48
//! ```

use serde_json::{json, Value as Json};
use toml::de::{DeTable, DeValue};
use toml::Spanned;

use super::load::{convert, Ctx};
use super::StudyError;
use crate::names::shown;
use crate::params::Value;
use crate::robots::{Kinematics, RobotDef, BUILTIN_ROBOTS};
use armsweep_core::dynamics::{DhConvention, DhLink, PlanarLink, MAX_DOF};
use armsweep_core::Motor;

const KINDS: &[&str] = &["planar", "dh_standard", "dh_modified"];
const MOTOR_KEYS: &[&str] = &["ra", "la", "ki", "kb", "jm", "bm", "gear_ratio", "vmax"];

fn number(
    cx: &Ctx,
    v: &Spanned<DeValue>,
    what: &str,
    non_negative: bool,
) -> Result<f64, StudyError> {
    let x = match convert(cx, v)? {
        Value::Int(i) => i as f64,
        Value::Float(f) => f,
        other => {
            return Err(cx.err(
                v.span().start,
                format!("`{what}` must be a number, got {other}"),
            ))
        }
    };
    if !x.is_finite() || (non_negative && x < 0.0) {
        return Err(cx.err(
            v.span().start,
            format!(
                "`{what}` must be a finite{} number, got {}",
                if non_negative { ", non-negative" } else { "" },
                shown(x)
            ),
        ));
    }
    Ok(x)
}

fn field<'a, 'i>(
    cx: &Ctx,
    t: &'a DeTable<'i>,
    key: &str,
    at: usize,
    what: &str,
) -> Result<&'a Spanned<DeValue<'i>>, StudyError> {
    t.get(key)
        .ok_or_else(|| cx.err(at, format!("{what} needs `{key}`")))
}

fn only(cx: &Ctx, t: &DeTable, allowed: &[&str], what: &str) -> Result<(), StudyError> {
    for (k, _) in t.iter() {
        if !allowed.contains(&k.get_ref().as_ref()) {
            return Err(cx.err(
                k.span().start,
                format!(
                    "unknown key `{}` in {what} (allowed: {})",
                    k.get_ref(),
                    allowed.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

fn vec3(cx: &Ctx, v: &Spanned<DeValue>, what: &str) -> Result<[f64; 3], StudyError> {
    match convert(cx, v)? {
        Value::List(l) if l.len() == 3 && l.iter().all(|x| x.is_finite()) => Ok([l[0], l[1], l[2]]),
        _ => Err(cx.err(
            v.span().start,
            format!("`{what}` must be three finite numbers [x, y, z]"),
        )),
    }
}

/// `[ixx, iyy, izz]` or a symmetric `[[...], [...], [...]]`.
fn inertia(cx: &Ctx, v: &Spanned<DeValue>) -> Result<[[f64; 3]; 3], StudyError> {
    let at = v.span().start;
    let bad = || {
        cx.err(at, "`inertia` must be [ixx, iyy, izz] (diagonal) or a symmetric 3x3 [[..], [..], [..]] about the centre of mass")
    };
    let m = match v.get_ref() {
        DeValue::Array(rows)
            if rows
                .iter()
                .all(|r| matches!(r.get_ref(), DeValue::Array(_))) =>
        {
            if rows.len() != 3 {
                return Err(bad());
            }
            let mut m = [[0.0; 3]; 3];
            for (i, r) in rows.iter().enumerate() {
                m[i] = vec3(cx, r, "inertia row").map_err(|_| bad())?;
            }
            m
        }
        _ => {
            let d = vec3(cx, v, "inertia").map_err(|_| bad())?;
            [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]]
        }
    };
    let symmetric =
        (0..3).all(|i| (0..3).all(|j| (m[i][j] - m[j][i]).abs() <= 1e-12 * (1.0 + m[i][j].abs())));
    if !symmetric {
        return Err(bad());
    }
    if let Some(why) = crate::robots::inertia::impossible_inertia(&m, true) {
        return Err(cx.err(at, format!("`inertia` {why}")));
    }
    Ok(m)
}

/// Parses `[robot]` and `[motors]` into a robot definition.
pub(super) fn parse(
    cx: &Ctx,
    robot: &Spanned<DeValue>,
    motors: Option<&Spanned<DeValue>>,
) -> Result<RobotDef, StudyError> {
    let at = robot.span().start;
    let DeValue::Table(t) = robot.get_ref() else {
        return Err(cx.err(at, "`robot` at the top level: a built-in robot is chosen in `[base]` (robot = \"puma560\"); a robot of your own is a `[robot]` table with `[motors]`"));
    };
    only(cx, t, &["name", "kind", "payload", "links"], "[robot]")?;
    let name = match field(cx, t, "name", at, "[robot]")?.get_ref() {
        DeValue::String(s) => s.to_string(),
        _ => {
            return Err(cx.err(
                t.get("name").unwrap().span().start,
                "`[robot] name` must be a string",
            ))
        }
    };
    let name_at = t.get("name").unwrap().span().start;
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(cx.err(
            name_at,
            format!("[robot] name `{name}` must be a plain identifier (letters, digits, - and _)"),
        ));
    }
    if BUILTIN_ROBOTS.contains(&name.as_str()) {
        return Err(cx.err(
            name_at,
            format!("[robot] name `{name}` is a built-in robot's name: choose another"),
        ));
    }
    let kind_v = field(cx, t, "kind", at, "[robot]")?;
    let kind = match kind_v.get_ref() {
        DeValue::String(s) if KINDS.contains(&s.as_ref()) => s.to_string(),
        _ => {
            return Err(cx.err(
                kind_v.span().start,
                format!("`[robot] kind` must be one of {}", KINDS.join(", ")),
            ))
        }
    };
    let payload = match t.get("payload") {
        Some(v) => number(cx, v, "[robot] payload", true)?,
        None => 0.0,
    };
    let links_v = field(cx, t, "links", at, "[robot]")?;
    let DeValue::Array(links) = links_v.get_ref() else {
        return Err(cx.err(
            links_v.span().start,
            "`links` must be a list of inline tables, one per link",
        ));
    };
    if links.is_empty() || links.len() > MAX_DOF {
        return Err(cx.err(
            links_v.span().start,
            format!("a robot has 1 to {MAX_DOF} links, got {}", links.len()),
        ));
    }
    let tables: Vec<(&DeTable, usize)> = links
        .iter()
        .map(|l| match l.get_ref() {
            DeValue::Table(lt) => Ok((lt, l.span().start)),
            _ => Err(cx.err(l.span().start, "each link is an inline table { ... }")),
        })
        .collect::<Result<_, _>>()?;
    let kinematics = if kind == "planar" {
        let mut out = Vec::new();
        for (lt, lat) in tables {
            only(
                cx,
                lt,
                &["length", "mass", "com", "inertia"],
                "a planar link",
            )?;
            let g = |k: &str| -> Result<f64, StudyError> {
                number(cx, field(cx, lt, k, lat, "a planar link")?, k, true)
            };
            out.push(PlanarLink {
                length: g("length")?,
                mass: g("mass")?,
                com: g("com")?,
                inertia: g("inertia")?,
            });
        }
        Kinematics::Planar(out)
    } else {
        let mut out = Vec::new();
        for (link, (lt, lat)) in tables.into_iter().enumerate() {
            only(
                cx,
                lt,
                &["a", "alpha", "d", "offset", "mass", "com", "inertia"],
                "a DH link",
            )?;
            let g = |k: &str, nn: bool| -> Result<f64, StudyError> {
                number(cx, field(cx, lt, k, lat, "a DH link")?, k, nn)
            };
            out.push(DhLink {
                a: g("a", false)?,
                alpha: g("alpha", false)?,
                d: g("d", false)?,
                offset: match lt.get("offset") {
                    Some(v) => number(cx, v, "offset", false)?,
                    None => 0.0,
                },
                mass: g("mass", true)?,
                com: vec3(cx, field(cx, lt, "com", lat, "a DH link")?, "com")?,
                inertia: inertia(cx, field(cx, lt, "inertia", lat, "a DH link")?).map_err(|e| {
                    StudyError {
                        message: format!("link {}: {}", link + 1, e.message),
                        ..e
                    }
                })?,
            });
        }
        Kinematics::Dh(
            if kind == "dh_standard" {
                DhConvention::Standard
            } else {
                DhConvention::Modified
            },
            out,
        )
    };
    let n = match &kinematics {
        Kinematics::Planar(l) => l.len(),
        Kinematics::Dh(_, l) => l.len(),
        Kinematics::Urdf(arm) => arm.chain.dof(),
    };
    let Some(mv) = motors else {
        return Err(cx.err(
            at,
            format!(
                "[robot] needs a [motors] table with {} (one number or {n} values each)",
                MOTOR_KEYS.join(", ")
            ),
        ));
    };
    let DeValue::Table(mt) = mv.get_ref() else {
        return Err(cx.err(mv.span().start, "`motors` must be a table: [motors]"));
    };
    only(cx, mt, MOTOR_KEYS, "[motors]")?;
    let mut cols: Vec<Vec<f64>> = Vec::new();
    for key in MOTOR_KEYS {
        let v = field(cx, mt, key, mv.span().start, "[motors]")?;
        let values = match convert(cx, v)? {
            Value::Int(i) => vec![i as f64; n],
            Value::Float(f) => vec![f; n],
            Value::List(l) if l.len() == n => l,
            Value::List(l) => {
                return Err(cx.err(
                    v.span().start,
                    format!("`{key}` has {} values; the robot has {n} joints", l.len()),
                ))
            }
            other => {
                return Err(cx.err(
                    v.span().start,
                    format!("`{key}` must be a number or a list of {n}, got {other}"),
                ))
            }
        };
        let positive = *key != "bm";
        if let Some(x) = values
            .iter()
            .find(|x| !x.is_finite() || if positive { **x <= 0.0 } else { **x < 0.0 })
        {
            return Err(cx.err(
                v.span().start,
                format!(
                    "`{key}` must be finite and {}, got {}",
                    if positive { "> 0" } else { ">= 0" },
                    shown(*x)
                ),
            ));
        }
        cols.push(values);
    }
    let motors = (0..n)
        .map(|j| Motor {
            ra: cols[0][j],
            la: cols[1][j],
            ki: cols[2][j],
            kb: cols[3][j],
            jm: cols[4][j],
            bm: cols[5][j],
            kg: cols[6][j],
            vmax: cols[7][j],
        })
        .collect();
    let def = RobotDef {
        name,
        kinematics,
        payload,
        motors,
        motor_origins: vec!["the study's [motors] table".to_string(); n],
        velocity_amplitude: vec![4.0; n],
    };
    // The linkage must have a positive-definite inertia matrix.
    let chain = def.chain(payload, &vec![0.0; n], &vec![0.0; n]);
    if let Some(j) = crate::robots::inertia::singular_joint(&chain, &vec![0.0; n]) {
        return Err(cx.err(links_v.span().start, format!("the robot's mass matrix is not positive definite (singular) at q = 0: joint {} moves no mass or inertia of its own (give link {} or a link after it mass and inertia about that joint's axis)", j + 1, j + 1)));
    }
    Ok(def)
}

/// The JSON Schema of `[robot]`.
pub fn robot_schema() -> Json {
    let num = json!({ "type": "number" });
    let nn = json!({ "type": "number", "minimum": 0 });
    let v3 = json!({ "type": "array", "items": num, "minItems": 3, "maxItems": 3 });
    let urdf = json!({
        "type": "object",
        "description": "a URDF arm: the table form of robot = \"FILE.urdf\" (with robot.tip_link and robot.payload)",
        "required": ["urdf"],
        "additionalProperties": false,
        "properties": {
            "urdf": { "type": "string", "pattern": "\\.[Uu][Rr][Dd][Ff]$", "description": "the URDF file, relative to the study file (`.urdf` in any case)" },
            "tip_link": { "type": "string", "minLength": 1, "description": "the link the chain ends at, when the moving joints branch" },
            "payload": { "type": "number", "minimum": 0, "description": "point mass at the tool point [kg]" }
        }
    });
    let links = json!({
        "type": "object",
        "description": "a robot defined in the study; its name becomes the `robot` value",
        "required": ["name", "kind", "links"],
        "additionalProperties": false,
        "properties": {
            "name": { "type": "string", "pattern": "^[A-Za-z0-9_-]+$" },
            "kind": { "enum": KINDS },
            "payload": { "type": "number", "minimum": 0, "default": 0, "description": "point mass at the tool point [kg]" },
            "links": {
                "type": "array", "minItems": 1, "maxItems": MAX_DOF,
                "items": { "anyOf": [
                    { "type": "object", "description": "planar link", "required": ["length", "mass", "com", "inertia"], "additionalProperties": false,
                      "properties": { "length": nn, "mass": nn, "com": nn, "inertia": nn } },
                    { "type": "object", "description": "DH link (com in link frame i, inertia about the centre of mass)", "required": ["a", "alpha", "d", "mass", "com", "inertia"], "additionalProperties": false,
                      "properties": { "a": num, "alpha": num, "d": num, "offset": num, "mass": nn, "com": v3,
                                      "inertia": { "anyOf": [v3, { "type": "array", "items": v3, "minItems": 3, "maxItems": 3 }] } } }
                ] }
            }
        }
    });
    json!({ "anyOf": [links, urdf] })
}

/// The JSON Schema of `[motors]`.
pub fn motors_schema() -> Json {
    let per = json!({ "anyOf": [{ "type": "number" }, { "type": "array", "items": { "type": "number" } }] });
    let props: serde_json::Map<String, Json> = MOTOR_KEYS
        .iter()
        .map(|k| (k.to_string(), per.clone()))
        .collect();
    json!({ "type": "object", "description": "motors of the study's [robot], per joint", "required": MOTOR_KEYS, "additionalProperties": false, "properties": props })
}
