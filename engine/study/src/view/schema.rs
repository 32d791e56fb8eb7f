//! Machine-readable descriptions generated from the code: the JSON Schema of
//! study files (for editors such as Even Better TOML / taplo and VS Code) and
//! the markdown list of results columns. Both are checked in under
//! `schemas/` and a test fails when they are stale.

use serde_json::{json, Map, Value as Json};

use crate::params::PARAMS;
use crate::params::{DefaultValue, Kind, ParamSpec};
use crate::results::Results;

/// The schema of one parameter's value.
fn value_schema(p: &ParamSpec) -> Json {
    let mut number = Map::new();
    number.insert("type".into(), json!("number"));
    if let Some((m, inclusive)) = p.range.min {
        number.insert(
            if inclusive {
                "minimum"
            } else {
                "exclusiveMinimum"
            }
            .into(),
            json!(m),
        );
    }
    if let Some((m, inclusive)) = p.range.max {
        number.insert(
            if inclusive {
                "maximum"
            } else {
                "exclusiveMaximum"
            }
            .into(),
            json!(m),
        );
    }
    let number = Json::Object(number);
    let mut s = match p.kind {
        Kind::Float => number,
        Kind::PerJoint => {
            json!({ "anyOf": [number, { "type": "array", "items": number, "minItems": 1 }] })
        }
        Kind::Int => {
            let mut i = number;
            i["type"] = json!("integer");
            i
        }
        Kind::Bool => json!({ "type": "boolean" }),
        Kind::Choice(options) => json!({ "type": "string", "enum": options }),
        Kind::Robot(names) => json!({
            "type": "string",
            "anyOf": [{ "enum": names }, { "pattern": "\\.[Uu][Rr][Dd][Ff]$" }]
        }),
        Kind::Link => json!({ "type": "string", "minLength": 1 }),
        Kind::Catalog => json!({ "type": "string", "pattern": "\\.csv$" }),
        Kind::MotorModel => json!({
            "anyOf": [
                { "type": "string", "minLength": 1 },
                { "type": "array", "items": { "type": "string", "minLength": 1 }, "minItems": 1 }
            ]
        }),
    };
    s["description"] = json!(describe(p));
    if let Some(d) = default_json(p) {
        s["default"] = d;
    }
    s
}

fn default_json(p: &ParamSpec) -> Option<Json> {
    match p.default {
        DefaultValue::Float(v) | DefaultValue::PerJoint(v) => Some(json!(v)),
        DefaultValue::Int(v) => Some(json!(v)),
        DefaultValue::Bool(v) => Some(json!(v)),
        DefaultValue::Text(v) => Some(json!(v)),
        _ => None,
    }
}

fn describe(p: &ParamSpec) -> String {
    format!("{} [{}]; default {}", p.doc, p.unit, p.default_text())
}

/// An axis: a list of values or a range.
fn axis_schema(p: &ParamSpec) -> Json {
    let list = json!({ "type": "array", "items": value_schema(p), "minItems": 1 });
    let description = format!("axis of {}: a list of values, or a range", describe(p));
    match p.kind {
        Kind::Float | Kind::Int | Kind::PerJoint => json!({
            "description": description,
            "anyOf": [list, { "$ref": "#/$defs/range" }]
        }),
        _ => {
            let mut l = list;
            l["description"] = json!(description);
            l
        }
    }
}

fn sample_schema(p: &ParamSpec) -> Option<Json> {
    matches!(p.kind, Kind::Float | Kind::PerJoint).then(|| {
        json!({
            "description": format!("sampled {}", describe(p)),
            "type": "object",
            "properties": { "min": { "type": "number" }, "max": { "type": "number" }, "scale": { "enum": ["linear", "log"] } },
            "required": ["min", "max"],
            "additionalProperties": false
        })
    })
}

/// An object accepting every parameter both as a quoted dotted key
/// (`"robot.payload"`) and as nested tables (`control.period` → `control: {period}`).
fn params_object(leaf: &dyn Fn(&ParamSpec) -> Option<Json>, extra: Map<String, Json>) -> Json {
    #[derive(Default)]
    struct Node {
        leaf: Option<Json>,
        children: std::collections::BTreeMap<String, Node>,
    }
    let mut root = Node::default();
    let mut flat = extra;
    for p in PARAMS {
        let Some(schema) = leaf(p) else { continue };
        if p.name.contains('.') {
            flat.insert(p.name.to_string(), schema.clone());
        }
        let mut node = &mut root;
        for part in p.name.split('.') {
            node = node.children.entry(part.to_string()).or_default();
        }
        node.leaf = Some(schema);
    }
    fn render(node: &Node, flat: Option<Map<String, Json>>) -> Json {
        let mut props = flat.unwrap_or_default();
        for (k, child) in &node.children {
            let s = if child.children.is_empty() {
                child.leaf.clone().unwrap()
            } else {
                let table = render(child, None);
                match &child.leaf {
                    Some(l) => json!({ "anyOf": [l, table] }),
                    None => table,
                }
            };
            props.insert(k.clone(), s);
        }
        json!({ "type": "object", "properties": props, "additionalProperties": false })
    }
    render(&root, Some(flat))
}

/// The JSON Schema (draft 2020-12) of a study file.
pub fn study_schema() -> Json {
    let values = params_object(&|p| Some(value_schema(p)), Map::new());
    let axes = params_object(&|p| Some(axis_schema(p)), Map::new());
    let mut sample_extra = Map::new();
    sample_extra.insert("method".into(), json!({ "enum": ["lhs", "random"], "default": "lhs", "description": "lhs: Latin hypercube; random: independent uniform draws" }));
    sample_extra.insert("count".into(), json!({ "type": "integer", "minimum": 1, "description": "number of samples, crossed with the grid and zips" }));
    let sample = params_object(&sample_schema, sample_extra);
    let derive = params_object(
        &|p| {
            Some(
                json!({ "type": "string", "description": format!("expression for {}, e.g. \"control.period / 2\"", p.name) }),
            )
        },
        Map::new(),
    );
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "armsweep-study.schema.json",
        "title": "armsweep study file",
        "description": "Generated by `armsweep schema` from the parameter table; do not edit.",
        "type": "object",
        "required": ["study"],
        "additionalProperties": false,
        "properties": {
            "study": {
                "type": "object",
                "required": ["name"],
                "additionalProperties": false,
                "properties": {
                    "name": { "type": "string", "pattern": "^[A-Za-z0-9_][A-Za-z0-9_-]*$", "description": "plain identifier; names the output folder results/<name>/" },
                    "description": { "type": "string" },
                    "seed": { "type": "integer", "minimum": 0, "default": 0, "description": "seed of the sampled axes" },
                    "max_cases": { "type": "integer", "minimum": 1, "default": crate::file::DEFAULT_MAX_CASES, "description": "refuse studies larger than this" },
                    "where": { "type": "array", "items": { "type": "string" }, "description": "keep a case only when every expression is true" }
                }
            },
            "base": values,
            "grid": axes,
            "zip": { "type": "array", "items": axes, "description": "groups of axes of equal length that advance together" },
            "sample": sample,
            "search": crate::file::search_schema(),
            "derive": derive,
            "robot": { "$ref": "#/$defs/robot" },
            "motors": { "$ref": "#/$defs/motors" },
            "report": crate::file::report_schema()
        },
        "$defs": {
            "range": {
                "type": "object",
                "properties": {
                    "start": { "type": "number" }, "stop": { "type": "number" },
                    "num": { "type": "integer", "minimum": 1 }, "step": { "type": "number" },
                    "scale": { "enum": ["linear", "log"] }
                },
                "required": ["start", "stop"],
                "oneOf": [{ "required": ["num"] }, { "required": ["step"] }],
                "additionalProperties": false
            },
            "robot": crate::file::robot_schema(),
            "motors": crate::file::motors_schema()
        }
    })
}

/// `schemas/results.md`: every column of a results file for up to `joints` joints.
pub fn results_markdown() -> String {
    let r = Results::new(2);
    let mut out = String::from(
        "# Results columns\n\nGenerated by `armsweep schema --results`; do not edit. One row per case in\n`results/<study>/part-NNNNN.parquet`. Per-joint columns end in `_jN` (1-based);\nthe table shows a 2-joint study (a 6-joint study has `_j1` … `_j6`). Units are\nalso in each field's metadata (`unit`) and in the file's key-value metadata\n`armsweep.units` (JSON: column → unit).\n\nA figure that does not exist is null, never NaN: the errors and currents of a\ncase whose status is not ok, the motor parameters, bandwidths and voltages of an\nideal-actuator case (its torques are in `peak_torque_jN`), a DC-motor case's\ntorque column, the message of an ok case. NaN does not occur in these files: an\nok case's figures are finite (a non-finite state makes the case diverged).\n`avg(msqerr1)` in DuckDB or `mean()` in polars therefore averages the cases that\nfinished.\n\n| column | type | unit | meaning |\n|---|---|---|---|\n",
    );
    for f in r.schema().fields() {
        let name = f.name();
        let unit = f.metadata().get("unit").cloned().unwrap_or_default();
        let ty = match f.data_type() {
            arrow::datatypes::DataType::Dictionary(_, _) => "string (dictionary)".to_string(),
            t => format!("{t}").to_lowercase(),
        };
        let meaning = column_meaning(name);
        out.push_str(&format!(
            "| `{name}` | {ty}{} | {unit} | {meaning} |\n",
            if f.is_nullable() { ", nullable" } else { "" }
        ));
    }
    out.push_str("| `motor_<column>_jN` | float64 or utf8, nullable | the catalogue header's unit | a study whose `motor.catalog` has columns beyond the known ones (price, mass, part number) gets one column per such column and joint, after every column above: the joint's catalogue motor's value (`price [EUR]` → `motor_price_j1`, unit EUR; float64 when every value is a number, else text); null when the case names no catalogue motor or the row leaves it empty |\n");
    out
}

fn column_meaning(name: &str) -> String {
    let stem = name
        .rsplit_once("_j")
        .filter(|(_, j)| j.parse::<usize>().is_ok())
        .map(|(s, _)| s)
        .unwrap_or(name);
    if let Some(p) = PARAMS.iter().find(|p| p.column() == stem) {
        let ideal = if p.name.starts_with("motor.") || p.name.starts_with("plant.motor.") {
            " (null with ideal actuators, where no motor plays a part)"
        } else {
            ""
        };
        return format!("parameter `{}`: {}{ideal}", p.name, p.doc);
    }
    match stem {
        "case_id" => "index of the case in the study's full expansion (before `where`); stable across runs and thread counts",
        "msqerr1" => "MSQERR1: mean of \\|q − q_d\\|² over every integration step (null unless status is ok)",
        "msqerr2" => "MSQERR2: mean of \\|qd − qd_d\\|² over every integration step (null unless status is ok)",
        "max_position_error" => "largest \\|q_j − q_d,j\\| over samples and joints (null unless ok)",
        "final_tip_error" => "tip moves: distance from the tip to the target point at the end of the case (null unless ok, and for other paths)",
        "final_position_error" => "joint moves: largest \\|q_j − target_j\\| at the end of the case (null unless ok, and for other paths)",
        "peak_voltage" => "DC motors: peak \\|voltage command\\| of the joint before clipping (null with ideal actuators, and when the case failed before its first command)",
        "peak_torque" => "ideal actuators: peak \\|torque command\\| of the joint (null with DC motors, and when the case failed before its first command)",
        "bandwidth_no_load" => "(Bm + Ki Kb / Ra) / Jm of the configured motor (null with ideal actuators)",
        "bandwidth_loaded" => "(Bm + Ki Kb / Ra) / (Jm + M_jj(q_ref) / Kg²), q_ref = the sinusoid's centre or the move's start pose (null with ideal actuators)",
        "bandwidth_electrical" => "Ra / La of the configured motor (null with ideal actuators, and without inductance, where it would be infinite)",
        "rms_current" => "RMS armature current of the plant's motor over every integration step (the state with plant.inductance, otherwise (ea − Kb Kg qd) / Ra); null unless ok, and with ideal actuators",
        "peak_current" => "largest \\|armature current\\| of the plant's motor over every integration step; null unless ok, and with ideal actuators",
        "rms_current_cycle" => "RMS armature current over one duty cycle (trajectory.cycle_time): the simulated samples' rms_current over t_sim, then the final pose held at the last sample's current for cycle − t_sim, sqrt((rms_current² t_sim + (cycle − t_sim) i_final²) / cycle); rms_current itself when the cycle is left unset (t_sim); null unless ok, and with ideal actuators",
        "current_ratio_rms" => "rms_current_cycle / motor.i_cont: above 1 the motor overheats over the duty cycle (null without a rating or a current)",
        "current_ratio_peak" => "peak_current / motor.i_peak: above 1 the motor's peak rating is exceeded (null without a rating or a current)",
        "position_limit_ratio" => "how far the joint went from the middle of its URDF `<limit lower upper>`, desired and actual motion together over every integration step, as a fraction of half the range on that side: 0 stayed at the middle, 1 reached a limit, above 1 went beyond it (docs/model.md section 9); null where the joint has no position limits (built-in arms, `[robot]` tables, continuous joints) or the case is not ok",
        "velocity_limit_ratio" => "largest \\|qd\\| of the joint, desired and actual motion together over every integration step, over its URDF `<limit velocity>`: above 1 the path is faster than the joint may move; null where the joint has no velocity limit (built-in arms, `[robot]` tables, `velocity` 0 or absent) or the case is not ok",
        "saturated_periods" => "control periods in which any joint's command was clipped to ±Vmax",
        "prediction_amplification" => "max over periods of \\|R(λ_max(A_k) T2)\\|^(T/T2) / max(1, e^(Re λ_max T)), R the RK4 stability polynomial: growth of the controller's fastest linearised mode over one prediction beyond the mode's own; above 1 (beyond rounding) the prediction amplifies it (null unless the controller predicts with RK4; docs/model.md section 6)",
        "status" => "ok, diverged or error",
        "message" => "null when ok; otherwise what happened and when",
        "search_round" => "the `[search]` round that evaluated the case: 0 the coarse round, k the k-th round of bisection (docs/paper.md, \"Band search\"); null outside a search",
        "robot_file" => "URDF arms: the file the case's arm came from, its absolute path as the run read it (the manifest's `robot_files`); the `robot` column holds the file's `<robot name>`, which two files can share, and `report`, `match` and `best` then label each such arm `name (file)` (docs/results.md). Null for a built-in robot and a study's own `[robot]` table of links",
        "wall_time_us" => "time spent on the case: its block of up to 64 cases (resolution, design and simulation, batched in SIMD lanes where cases share a loop shape) divided evenly among them",
        _ => "",
    }
    .to_string()
}

/// The parameter table as markdown (`schemas/parameters.md`, generated by
/// `armsweep schema --params`): every parameter's name, type, unit, default,
/// allowed values and meaning, in table order.
pub fn parameters_markdown() -> String {
    let cell = |t: &str| t.replace('|', "\\|");
    let mut md = String::from(
        "# Parameters\n\nGenerated by `armsweep schema --params` from the parameter table; do not edit.\n\
         Every key of a study file's `[base]`, `[grid]`, `[[zip]]`, `[sample]` and `[derive]`, and of\n\
         `--set KEY=VALUE`, is one of these. Per-joint parameters take one number for every joint or a\n\
         list with one entry per joint (a comma-separated list with `--set`).\n\n\
         | parameter | type | unit | default | allowed | meaning |\n|---|---|---|---|---|---|\n",
    );
    for p in crate::params::PARAMS {
        md.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} |\n",
            p.name,
            cell(&p.kind_text()),
            cell(p.unit),
            cell(&p.default_text()),
            cell(&p.allowed_text()),
            cell(p.doc)
        ));
    }
    md
}
