//! `armsweep params`: the parameter table.

use serde_json::json;

use super::CliError;
use armsweep_study::params::{Kind, PARAMS};

pub fn run(as_json: bool) -> Result<(), CliError> {
    if as_json {
        let rows: Vec<_> = PARAMS
            .iter()
            .map(|p| json!({ "name": p.name, "type": p.kind_text(), "unit": p.unit, "default": p.default_text(), "allowed": p.allowed_text(), "meaning": p.doc }))
            .collect();
        println!("{}", serde_json::to_string_pretty(&rows).unwrap());
        return Ok(());
    }
    println!(
        "Parameters (set with --set KEY=VALUE; per-joint: one number or a comma-separated list)\n"
    );
    for p in PARAMS {
        let allowed = match p.kind {
            Kind::Float | Kind::PerJoint | Kind::Int => format!(", {}", p.range.describe()),
            _ => String::new(),
        };
        println!(
            "{}\n    {} [{}], default {}{}\n    {}",
            p.name,
            p.kind_text(),
            p.unit,
            p.default_text(),
            allowed,
            p.doc
        );
    }
    Ok(())
}
