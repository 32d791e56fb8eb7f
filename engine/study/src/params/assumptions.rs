//! What a case assumed for the user, in sentences: per joint, where its
//! motor came from (a catalogue row, `motor.*` settings, or the robot's
//! default motor and what that was sized from), and for a URDF arm the tool
//! point. `simulate` prints them as notes, its JSON and the GUI carry them
//! (`notes`), and a run records the robots' in its manifest.

use crate::params::{Settings, Value};
use crate::robots::RobotDef;

/// The motor constants a setting can give, in the order they are named.
const MOTOR_SETTINGS: [&str; 11] = [
    "motor.ra",
    "motor.la",
    "motor.ki",
    "motor.kb",
    "motor.jm",
    "motor.bm",
    "motor.bandwidth",
    "motor.gear_ratio",
    "motor.vmax",
    "motor.i_cont",
    "motor.i_peak",
];

/// The sentences for a case of `robot` (its defaults, before a catalogue
/// replaced any motor) under `settings`.
pub fn case_assumptions(settings: &Settings, robot: &RobotDef) -> Vec<String> {
    let ideal = matches!(settings.get("actuator"), Some(Value::Text(a)) if a == "ideal");
    let mut out = Vec::new();
    if ideal {
        out.push("actuator = \"ideal\": torque sources, no motor".to_string());
    } else {
        let given: Vec<&str> = MOTOR_SETTINGS
            .iter()
            .copied()
            .filter(|k| settings.contains_key(k))
            .collect();
        let text = |k: &str| match settings.get(k) {
            Some(Value::Text(t)) => Some(t.as_str()),
            _ => None,
        };
        let models: Option<Vec<&str>> = text("motor.model").map(|m| m.split(',').collect());
        let joints = robot.joint_names();
        let mut sentences = Vec::with_capacity(joints.len());
        for j in 0..joints.len() {
            // A robot built by hand may say less than one per joint.
            let default = robot
                .motor_origins
                .get(j)
                .map_or("the robot's own motor", String::as_str);
            let sentence = match (&models, text("motor.catalog")) {
                (Some(names), Some(catalog)) => {
                    let name = names[if names.len() == 1 { 0 } else { j }].trim();
                    let rest = if given.is_empty() {
                        String::new()
                    } else {
                        format!("; given: {}", given.join(", "))
                    };
                    format!("`{name}` of the catalogue {catalog} (its ra, la, ki, kb, jm, bm){rest}; gear ratio and supply from {default} (what the motor gives at the joint is on its `motor:` line)")
                }
                _ if given.is_empty() => default.to_string(),
                _ => format!("given: {}; the rest from {default} (what the motor gives at the joint is on its `motor:` line)", given.join(", ")),
            };
            sentences.push(sentence);
        }
        out.extend(crate::robots::motor_sentences(&joints, &sentences));
    }
    out.extend(robot.chain_assumptions());
    out
}
