//! The one table of every case parameter: canonical dotted name, type, unit,
//! default, allowed range and meaning. `--set`, `armsweep params`,
//! validation and the study-file schema are all driven from [`PARAMS`].

use super::value::Value;
use crate::robots::{RobotDef, BUILTIN_ROBOTS};
use armsweep_core::Motor;

/// The type of a parameter's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A finite number.
    Float,
    /// A number for every joint, or a list with one entry per joint.
    PerJoint,
    /// An integer among the allowed range.
    Int,
    Bool,
    /// One of a fixed set of names.
    Choice(&'static [&'static str]),
    /// A built-in robot's name (one of these) or the path of a URDF file
    /// (any text ending in `.urdf`).
    Robot(&'static [&'static str]),
    /// The name of a link of the robot's URDF file (any non-empty text
    /// without control characters; the file decides whether it exists).
    Link,
    /// A motor catalogue: the path of a CSV file (ending in `.csv`).
    Catalog,
    /// Motors of the catalogue: one name for every joint, or one per joint
    /// separated by commas (the catalogue decides whether they exist).
    MotorModel,
}

/// Where a parameter's default comes from.
#[derive(Clone, Copy, Debug)]
pub enum DefaultValue {
    Float(f64),
    Int(i64),
    Bool(bool),
    Text(&'static str),
    /// The same number for every joint.
    PerJoint(f64),
    /// The robot definition's own value, as this function reads it.
    FromRobot(fn(&RobotDef) -> Value),
    /// The resolved value of another parameter.
    SameAs(&'static str),
    /// The resolved value of another (number) parameter divided by this
    /// whole number: `control.prediction_step` is `control.period / 10`.
    DividedFrom(&'static str, u32),
    /// Unset unless given (the parameter is optional).
    Unset,
}

impl DefaultValue {
    /// The value of a default that is a plain constant; `None` for a
    /// robot's own value, another parameter's, or none.
    pub fn plain(self) -> Option<Value> {
        match self {
            DefaultValue::Float(v) | DefaultValue::PerJoint(v) => Some(Value::Float(v)),
            DefaultValue::Int(v) => Some(Value::Int(v)),
            DefaultValue::Bool(v) => Some(Value::Bool(v)),
            DefaultValue::Text(v) => Some(Value::Text(v.into())),
            DefaultValue::FromRobot(_)
            | DefaultValue::SameAs(_)
            | DefaultValue::DividedFrom(..)
            | DefaultValue::Unset => None,
        }
    }
}

/// A robot's value of one motor constant, one per joint.
/// A robot's default velocity amplitude as a parameter value: one number
/// when every joint shares it (as for every built-in robot, so their
/// studies read as before), a list otherwise (a URDF arm whose limits
/// lower some joints').
fn default_velocity_amplitude(r: &RobotDef) -> Value {
    match r.velocity_amplitude.split_first() {
        Some((first, rest)) if rest.iter().all(|a| a == first) => Value::Float(*first),
        _ => Value::List(r.velocity_amplitude.clone()),
    }
}

fn per_motor(robot: &RobotDef, of: fn(&Motor) -> f64) -> Value {
    Value::List(robot.motors.iter().map(of).collect())
}

/// An allowed interval; `None` ends are open to ±infinity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Lower bound and whether it is allowed itself.
    pub min: Option<(f64, bool)>,
    pub max: Option<(f64, bool)>,
}

impl Range {
    pub const ANY: Range = Range {
        min: None,
        max: None,
    };
    pub const POSITIVE: Range = Range {
        min: Some((0.0, false)),
        max: None,
    };
    pub const NON_NEGATIVE: Range = Range {
        min: Some((0.0, true)),
        max: None,
    };
    pub const ABOVE_MINUS_ONE: Range = Range {
        min: Some((-1.0, false)),
        max: None,
    };
    pub const ZERO_OR_ONE: Range = Range {
        min: Some((0.0, true)),
        max: Some((1.0, true)),
    };

    pub fn contains(&self, v: f64) -> bool {
        let lo = match self.min {
            None => true,
            Some((m, true)) => v >= m,
            Some((m, false)) => v > m,
        };
        let hi = match self.max {
            None => true,
            Some((m, true)) => v <= m,
            Some((m, false)) => v < m,
        };
        lo && hi
    }

    /// Human-readable form, e.g. `> 0` or `0 ..= 1`.
    pub fn describe(&self) -> String {
        match (self.min, self.max) {
            (None, None) => "any finite number".into(),
            (Some((m, inc)), None) => format!("{} {}", if inc { ">=" } else { ">" }, m),
            (None, Some((m, inc))) => format!("{} {}", if inc { "<=" } else { "<" }, m),
            (Some((a, _)), Some((b, _))) => format!("{a} ..= {b}"),
        }
    }
}

/// One parameter.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// Canonical dotted name, e.g. `control.period`.
    pub name: &'static str,
    pub kind: Kind,
    /// SI unit, or `-` when dimensionless.
    pub unit: &'static str,
    pub default: DefaultValue,
    pub range: Range,
    /// One-line meaning.
    pub doc: &'static str,
}

impl ParamSpec {
    /// The snake_case column name stem (`control.period` → `control_period`).
    pub fn column(&self) -> String {
        self.name.replace('.', "_")
    }

    /// The default as text for `armsweep params`.
    pub fn default_text(&self) -> String {
        match self.default {
            DefaultValue::Float(v) if (v - std::f64::consts::PI).abs() < 1e-15 => "pi".into(),
            DefaultValue::Float(v) => format!("{v}"),
            DefaultValue::Int(v) => format!("{v}"),
            DefaultValue::Bool(v) => format!("{v}"),
            DefaultValue::Text(v) => v.into(),
            DefaultValue::PerJoint(v) => format!("{v} (every joint)"),
            DefaultValue::FromRobot(_) => "robot's own".into(),
            DefaultValue::SameAs(k) => format!("= {k}"),
            DefaultValue::DividedFrom(k, d) => format!("= {k} / {d}"),
            DefaultValue::Unset => "unset".into(),
        }
    }

    /// The type as text.
    pub fn kind_text(&self) -> String {
        match self.kind {
            Kind::Float => "number".into(),
            Kind::PerJoint => "number or per-joint list".into(),
            Kind::Int => "integer".into(),
            Kind::Bool => "true | false".into(),
            Kind::Choice(c) => c.join(" | "),
            Kind::Robot(c) => format!("{} | FILE.urdf", c.join(" | ")),
            Kind::Link => "link name".into(),
            Kind::Catalog => "FILE.csv".into(),
            Kind::MotorModel => "NAME | NAME1,NAME2,...".into(),
        }
    }

    /// The values it allows: the range of a number, the names of a choice.
    pub fn allowed_text(&self) -> String {
        match self.kind {
            Kind::Float | Kind::PerJoint | Kind::Int => self.range.describe(),
            Kind::Bool => "true or false".into(),
            Kind::Choice(c) => format!("one of {}", c.join(", ")),
            Kind::Robot(c) => format!(
                "one of {}, or a URDF file's path (ending in .urdf)",
                c.join(", ")
            ),
            Kind::Link => "a link of the robot's URDF file".into(),
            Kind::Catalog => "a CSV file's path (ending in .csv)".into(),
            Kind::MotorModel => "names of motor.catalog's motors".into(),
        }
    }
}

const fn p(
    name: &'static str,
    kind: Kind,
    unit: &'static str,
    default: DefaultValue,
    range: Range,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        kind,
        unit,
        default,
        range,
        doc,
    }
}

use DefaultValue as D;
use Kind as K;
use Range as R;

/// Every parameter of a case.
pub static PARAMS: &[ParamSpec] = &[
    p(
        "robot",
        K::Robot(BUILTIN_ROBOTS),
        "-",
        D::Text("planar2r"),
        R::ANY,
        "which arm: a built-in robot, or a URDF file (a path ending in .urdf, in any case; in a study file, relative to the study file); a study may define its own in [robot] instead",
    ),
    p(
        "robot.tip_link",
        K::Link,
        "-",
        D::Unset,
        R::ANY,
        "URDF arms: the link the chain ends at, when the moving joints branch (a gripper's fingers, a dual arm); joints off the chain are locked at 0 and merged. Unset (null in the results): the one leaf every moving joint leads to",
    ),
    p(
        "robot.payload",
        K::Float,
        "kg",
        D::FromRobot(|r| Value::Float(r.payload)),
        R::NON_NEGATIVE,
        "payload the controller's model believes, a point mass at the tool point",
    ),
    p(
        "robot.friction",
        K::PerJoint,
        "N m s/rad",
        D::PerJoint(0.0),
        R::NON_NEGATIVE,
        "link-side viscous friction b_j, in both models",
    ),
    p(
        "actuator",
        K::Choice(&["dc_motor", "ideal"]),
        "-",
        D::Text("dc_motor"),
        R::ANY,
        "dc_motor: voltage-driven motors (eq. 13); ideal: torque sources (eq. 1)",
    ),
    p(
        "payload_error",
        K::Float,
        "-",
        D::Float(0.0),
        R::ABOVE_MINUS_ONE,
        "relative payload error: the plant carries (1 + e) * robot.payload",
    ),
    p(
        "duration",
        K::Float,
        "s",
        D::Float(std::f64::consts::PI),
        R::POSITIVE,
        "simulated time t_f; the case runs round(t_f / T) control periods (default pi for sinusoids; trajectory.move_time + trajectory.settle_time for joint and tip moves)",
    ),
    p(
        "trajectory.kind",
        K::Choice(&["sinusoid", "joint", "tip"]),
        "-",
        D::Text("sinusoid"),
        R::ANY,
        "sinusoid: the paper's periodic joint path; joint: quintic move from trajectory.start to trajectory.target, then held; tip: the tip of a planar 2R/3R arm moves to (tip_radius, tip_angle), then holds",
    ),
    p(
        "trajectory.velocity_amplitude",
        K::PerJoint,
        "rad/s",
        D::FromRobot(default_velocity_amplitude),
        R::ANY,
        "A_v: qd_j(t) = A_v sin(w t + phi_j); default one the robot's motors follow: 4 for planar2r, planar3r and [robot] tables, 1 for puma560",
    ),
    p(
        "trajectory.omega",
        K::Float,
        "rad/s",
        D::Float(2.0),
        R::POSITIVE,
        "w, the trajectory's angular frequency",
    ),
    p(
        "trajectory.centre",
        K::PerJoint,
        "rad",
        D::FromRobot(|r| Value::List(r.default_centre())),
        R::ANY,
        "c_j: q_j(t) = c_j - (A_v / w) cos(w t + phi_j); also q_ref of the loaded bandwidth; default 0, for a URDF arm the middle of each joint's limits",
    ),
    p(
        "trajectory.phase",
        K::PerJoint,
        "rad",
        D::PerJoint(0.0),
        R::ANY,
        "phi_j, the per-joint phase",
    ),
    p(
        "trajectory.start",
        K::PerJoint,
        "rad",
        D::FromRobot(|r| Value::List(r.default_start())),
        R::ANY,
        "joint and tip moves: the start pose, also q_ref of the loaded bandwidth; default [0.5, -1, 0.5] (first joints) for planar arms (elbow up, not singular), zeros for DH arms",
    ),
    p(
        "trajectory.target",
        K::PerJoint,
        "rad",
        D::FromRobot(|r| Value::List(r.default_target())),
        R::ANY,
        "joint moves: the target pose; default [1.2, -0.6, -0.6] (first joints) for planar arms, 0.5 for every joint of DH arms",
    ),
    p(
        "trajectory.move_time",
        K::Float,
        "s",
        D::Float(1.0),
        R::POSITIVE,
        "joint and tip moves: duration of the quintic move (zero velocity and acceleration at both ends)",
    ),
    p(
        "trajectory.settle_time",
        K::Float,
        "s",
        D::Float(0.5),
        R::NON_NEGATIVE,
        "joint and tip moves: time held at the target after the move when duration is not set",
    ),
    p(
        "trajectory.cycle_time",
        K::Float,
        "s",
        D::Unset,
        R::POSITIVE,
        "the duty cycle of the thermal check: the case repeats every cycle_time, the time after the simulated end t_sim (round(t_f / T) periods of T) held at the final pose and final current, so rms_current_cycle_jN^2 cycle = rms_current_jN^2 t_sim + (cycle - t_sim) i_final^2 and current_ratio_rms_jN = rms_current_cycle_jN / i_cont; default (unset): t_sim, as if the motion repeated without a pause; shorter than t_sim is refused",
    ),
    p(
        "trajectory.tip_radius",
        K::Float,
        "m",
        D::Float(0.6),
        R::POSITIVE,
        "tip moves: the target point's distance from the base",
    ),
    p(
        "trajectory.tip_angle",
        K::Float,
        "rad",
        D::Float(1.0),
        R::ANY,
        "tip moves: the target point's angle about the base, from +x (not wrapped: the tip turns from the start's angle in [-pi, pi) to this one)",
    ),
    p(
        "trajectory.tool_orientation",
        K::Float,
        "rad",
        D::SameAs("trajectory.tip_angle"),
        R::ANY,
        "tip moves of 3-joint arms: the last link's final absolute angle (default: pointing outward, the tip angle); it moves from the start's in [-pi, pi) with the tip",
    ),
    p(
        "trajectory.elbow",
        K::Choice(&armsweep_core::Elbow::NAMES),
        "-",
        D::Unset,
        R::ANY,
        "tip moves: inverse-kinematics branch, up: q2 in (-pi, 0), down: q2 in (0, pi); unset: the start pose's (which must then agree)",
    ),
    p(
        "control.period",
        K::Float,
        "s",
        D::Float(0.05),
        R::POSITIVE,
        "sampling period T (a multiple of integration.step)",
    ),
    p(
        "control.prediction_step",
        K::Float,
        "s",
        D::DividedFrom("control.period", 10),
        R::POSITIVE,
        "T2, RK4 step of the controller's prediction (must divide T); the default, ten steps per period, keeps the prediction from amplifying the motors' fast mode on the built-in robots (prediction_amplification, docs/model.md section 6); the paper's T2 = T must be set (the shipped paper studies set it)",
    ),
    p(
        "control.delay",
        K::Int,
        "periods",
        D::Int(1),
        R::ZERO_OR_ONE,
        "computation delay: 0 = command from X(t_k) at once, 1 = ready one period later",
    ),
    p(
        "control.prediction",
        K::Bool,
        "-",
        D::Bool(true),
        R::ANY,
        "with delay 1: predict X(t_k+1) with the model (true) or use the stale X(t_k) (false)",
    ),
    p(
        "control.prediction_method",
        K::Choice(&armsweep_core::PredictionMethod::NAMES),
        "-",
        D::Text("rk4"),
        R::ANY,
        "how the prediction is made: rk4 = RK4 with step T2 on the nonlinear model (the paper's); linear = X_p = Phi_k X + Gamma_k u + d_k (exact, no T2)",
    ),
    p(
        "control.q1_position",
        K::Float,
        "-",
        D::Float(1.0),
        R::NON_NEGATIVE,
        "wp, joint-space position weight of Q1",
    ),
    p(
        "control.q1_velocity",
        K::Float,
        "-",
        D::Float(1.0),
        R::NON_NEGATIVE,
        "wv, joint-space velocity weight of Q1 (applied as wv T^2)",
    ),
    p(
        "control.q2",
        K::PerJoint,
        "1/u^2",
        D::PerJoint(0.0),
        R::NON_NEGATIVE,
        "diagonal of Q2, the weight on the command (V or N m)",
    ),
    p(
        "integration.step",
        K::Float,
        "s",
        D::Float(0.001),
        R::POSITIVE,
        "T1, the plant's RK4 step; errors are sampled at every step",
    ),
    p(
        "integration.max_steps",
        K::Int,
        "steps",
        D::Int(10_000_000),
        R::POSITIVE,
        "most steps one case may take: plant RK4 steps (t_f / T1) plus prediction RK4 steps (t_f / T2, when predicting with RK4) plus control periods (t_f / T, one design each); a bound on its run time (about 0.2 us per step for planar2r), checked before any work or allocation; memory does not grow with the case",
    ),
    p(
        "plant.inductance",
        K::Bool,
        "-",
        D::Bool(false),
        R::ANY,
        "integrate the armature current in the plant (eqs. 2-3, 3n states)",
    ),
    p(
        "plant.friction",
        K::PerJoint,
        "N m s/rad",
        D::SameAs("robot.friction"),
        R::NON_NEGATIVE,
        "plant-side link friction (model error if it differs from robot.friction)",
    ),
    p(
        "plant.link_mass_error",
        K::PerJoint,
        "-",
        D::PerJoint(0.0),
        R::ABOVE_MINUS_ONE,
        "plant-side relative error of each link's mass and inertia",
    ),
    p(
        "plant.motor.ra",
        K::PerJoint,
        "ohm",
        D::SameAs("motor.ra"),
        R::POSITIVE,
        "plant-side armature resistance",
    ),
    p(
        "plant.motor.ki",
        K::PerJoint,
        "N m/A",
        D::SameAs("motor.ki"),
        R::POSITIVE,
        "plant-side torque constant",
    ),
    p(
        "plant.motor.kb",
        K::PerJoint,
        "V s/rad",
        D::SameAs("motor.kb"),
        R::POSITIVE,
        "plant-side back-EMF constant",
    ),
    p(
        "plant.motor.jm",
        K::PerJoint,
        "kg m^2",
        D::SameAs("motor.jm"),
        R::POSITIVE,
        "plant-side rotor inertia",
    ),
    p(
        "plant.motor.bm",
        K::PerJoint,
        "N m s/rad",
        D::SameAs("motor.bm"),
        R::NON_NEGATIVE,
        "plant-side motor viscous friction",
    ),
    p(
        "motor.catalog",
        K::Catalog,
        "-",
        D::Unset,
        R::ANY,
        "a motor catalogue, a CSV file of real motors (columns name, ra, la, ki, kb, jm, bm, i_cont, i_peak; in a study file, relative to the study file); motor.model picks from it",
    ),
    p(
        "motor.model",
        K::MotorModel,
        "-",
        D::Unset,
        R::ANY,
        "catalogue motors: one name for every joint, or one per joint (NAME1,NAME2,...; in a study file's [base] a list of names); sets ra, la, ki, kb, jm and bm of the controller's model and the plant (plant.motor.* still override the plant); gear ratio and supply stay motor.gear_ratio and motor.vmax",
    ),
    p(
        "motor.ra",
        K::PerJoint,
        "ohm",
        D::FromRobot(|r| per_motor(r, |m| m.ra)),
        R::POSITIVE,
        "armature resistance Ra",
    ),
    p(
        "motor.la",
        K::PerJoint,
        "H",
        D::FromRobot(|r| per_motor(r, |m| m.la)),
        R::POSITIVE,
        "armature inductance La (plant only, with plant.inductance)",
    ),
    p(
        "motor.ki",
        K::PerJoint,
        "N m/A",
        D::FromRobot(|r| per_motor(r, |m| m.ki)),
        R::POSITIVE,
        "torque constant Ki",
    ),
    p(
        "motor.kb",
        K::PerJoint,
        "V s/rad",
        D::FromRobot(|r| per_motor(r, |m| m.kb)),
        R::POSITIVE,
        "back-EMF constant Kb",
    ),
    p(
        "motor.jm",
        K::PerJoint,
        "kg m^2",
        D::FromRobot(|r| per_motor(r, |m| m.jm)),
        R::POSITIVE,
        "rotor inertia Jm (derived instead when motor.bandwidth is set)",
    ),
    p(
        "motor.bm",
        K::PerJoint,
        "N m s/rad",
        D::FromRobot(|r| per_motor(r, |m| m.bm)),
        R::NON_NEGATIVE,
        "motor-side viscous friction Bm",
    ),
    p(
        "motor.gear_ratio",
        K::PerJoint,
        "-",
        D::FromRobot(|r| per_motor(r, |m| m.kg)),
        R::POSITIVE,
        "gear ratio Kg: theta_m = Kg q",
    ),
    p(
        "motor.vmax",
        K::PerJoint,
        "V",
        D::FromRobot(|r| per_motor(r, |m| m.vmax)),
        R::POSITIVE,
        "supply limit: commands are clipped to +-Vmax",
    ),
    p(
        "motor.bandwidth",
        K::PerJoint,
        "rad/s",
        D::Unset,
        R::POSITIVE,
        "no-load mechanical bandwidth; sets Jm = (Bm + Ki Kb / Ra) / bandwidth",
    ),
    p(
        "motor.i_cont",
        K::PerJoint,
        "A",
        D::Unset,
        R::POSITIVE,
        "the motors' continuous current rating (from motor.model's catalogue row when it has one); gives the results' current_ratio_rms_jN = rms_current_jN / i_cont",
    ),
    p(
        "motor.i_peak",
        K::PerJoint,
        "A",
        D::Unset,
        R::POSITIVE,
        "the motors' peak current rating (from motor.model's catalogue row when it has one); gives current_ratio_peak_jN = peak_current_jN / i_peak",
    ),
];

/// Looks a parameter up by canonical name.
pub fn find(name: &str) -> Option<&'static ParamSpec> {
    PARAMS.iter().find(|p| p.name == name)
}

/// Up to three parameter names closest to `name` (edit distance), best first.
pub fn closest(name: &str) -> Vec<&'static str> {
    closest_among(name, PARAMS.iter().map(|p| p.name))
}

/// `; did you mean `a` or `b`?` for an unknown parameter name (empty if none is close).
pub fn did_you_mean(name: &str) -> String {
    let close = closest(name);
    if close.is_empty() {
        String::new()
    } else {
        format!(
            "; did you mean {}?",
            close
                .iter()
                .map(|c| format!("`{c}`"))
                .collect::<Vec<_>>()
                .join(" or ")
        )
    }
}

pub use crate::names::{closest_among, hint_among};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_defaults_in_range() {
        for (i, a) in PARAMS.iter().enumerate() {
            assert!(
                PARAMS[i + 1..].iter().all(|b| b.name != a.name),
                "duplicate {}",
                a.name
            );
            let d = match a.default {
                DefaultValue::Float(v) | DefaultValue::PerJoint(v) => Some(v),
                DefaultValue::Int(v) => Some(v as f64),
                _ => None,
            };
            if let Some(v) = d {
                assert!(
                    a.range.contains(v),
                    "{} default {v} outside {}",
                    a.name,
                    a.range.describe()
                );
            }
            if let DefaultValue::SameAs(k) | DefaultValue::DividedFrom(k, _) = a.default {
                assert!(find(k).is_some(), "{} defaults to unknown {k}", a.name);
            }
        }
    }

    #[test]
    fn typo_suggestions_find_the_intended_key() {
        assert_eq!(closest("control.perid")[0], "control.period");
        assert_eq!(closest("motor.gear_ration")[0], "motor.gear_ratio");
        assert_eq!(closest("period")[0], "control.period");
        assert!(closest("zzzzzzzzzzzzzzzzzz").is_empty());
    }
}
