//! Each joint's motor as a case uses it, for people: its name (the
//! catalogue row, or "generic" / the robot's own), its constants in SI with
//! the catalogue's own units beside them where the catalogue gave units,
//! the gear ratio and supply, and the current ratings. `simulate` prints
//! these lines, and its JSON and the GUI carry them (`motors`).

use armsweep_core::Actuation;

use crate::params::{Resolved, Value};
use crate::robots::catalog::{self, ColumnUnit};

/// One line per joint (none with ideal actuators), to six significant
/// digits, e.g.
/// `j1 M-60: Ra 3 ohm (3000 mOhm), La 0.003 H (3 mH), …, i_cont 2.5 A, i_peak 20 A`.
pub fn motor_lines(r: &Resolved) -> Vec<String> {
    if matches!(r.case.controller.actuation(), Actuation::Ideal) {
        return Vec::new();
    }
    let value = |key: &str| r.values.iter().find(|(k, _)| *k == key).map(|(_, v)| v);
    let text = |key: &str| match value(key) {
        Some(Value::Text(t)) => Some(t.clone()),
        _ => None,
    };
    let list = |key: &str| match value(key) {
        Some(Value::List(v)) => Some(v.clone()),
        Some(Value::Float(x)) => Some(vec![*x; r.joint_names.len()]),
        _ => None,
    };
    let units: Vec<ColumnUnit> = text("motor.catalog")
        .and_then(|c| catalog::cached(std::path::Path::new(&c)).ok())
        .map(|c| c.column_units.clone())
        .unwrap_or_default();
    let models: Option<Vec<String>> =
        text("motor.model").map(|m| m.split(',').map(|s| s.trim().to_string()).collect());
    let (i_cont, i_peak) = (list("motor.i_cont"), list("motor.i_peak"));
    r.case
        .motors
        .iter()
        .enumerate()
        .map(|(j, m)| {
            let name = match &models {
                Some(names) => names[if names.len() == 1 { 0 } else { j }].clone(),
                None => "(not from a catalogue)".to_string(),
            };
            let constant = |label: &str, column: &str, si: f64, si_unit: &str| {
                let beside = units
                    .iter()
                    // A unit that is SI's own adds nothing beside it.
                    .find(|u| u.column == column && models.is_some() && u.unit.factor() != 1.0)
                    .map(|u| format!(" ({} {})", shown(u.unit.from_si(si)), u.text))
                    .unwrap_or_default();
                format!("{label} {} {si_unit}{beside}", shown(si))
            };
            // A speed constant in the catalogue is shown as the catalogue wrote it.
            let kn = units
                .iter()
                .find(|u| u.column == "kn" && models.is_some())
                .map(|u| format!(" (kn {} {})", shown(u.unit.from_si(1.0 / m.kb)), u.text))
                .unwrap_or_default();
            let k_column = if units.iter().any(|u| u.column == "k") {
                "k"
            } else {
                "ki"
            };
            let rating = |label: &str, v: &Option<Vec<f64>>| match v.as_ref().and_then(|v| v.get(j))
            {
                Some(x) if x.is_finite() => format!(", {label} {} A", shown(*x)),
                _ => format!(", {label} not rated"),
            };
            let kb = if kn.is_empty() {
                constant(
                    "Kb",
                    if k_column == "k" { "k" } else { "kb" },
                    m.kb,
                    "V s/rad",
                )
            } else {
                format!("Kb {} V s/rad{kn}", shown(m.kb))
            };
            // What the motor gives at the joint, whatever the defaults assumed.
            let stall = m.ki * m.kg * m.vmax / m.ra;
            let no_load_speed = m.vmax / (m.kb * m.kg);
            format!(
                "{} {name}: {}, {}, {}, {kb}, {}, {}, gear ratio {}, supply {} V (at the joint: stall torque {} N m, no-load speed {} rad/s){}{}",
                r.joint_names[j],
                constant("Ra", "ra", m.ra, "ohm"),
                constant("La", "la", m.la, "H"),
                constant("Ki", k_column, m.ki, "N m/A"),
                constant("Jm", "jm", m.jm, "kg m^2"),
                constant("Bm", "bm", m.bm, "N m s/rad"),
                shown(m.kg),
                shown(m.vmax),
                shown(stall),
                shown(no_load_speed),
                rating("i_cont", &i_cont),
                rating("i_peak", &i_peak),
            )
        })
        .collect()
}

/// Six significant digits, for people (the exact values are the case's
/// parameters).
fn shown(x: f64) -> String {
    let rounded: f64 = format!("{x:.5e}").parse().unwrap_or(x);
    armsweep_core::shown(rounded)
}
