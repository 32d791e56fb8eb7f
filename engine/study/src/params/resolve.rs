//! Resolution of explicit settings plus defaults into a validated
//! [`CaseModel`], with every resolved value listed for reporting.

use std::collections::BTreeMap;

use super::table::{DefaultValue, Kind, PARAMS};
use super::value::{ParamError, Value};
use crate::robots::{self, RobotDef};
use armsweep_core::Motor;
use armsweep_core::{Actuation, DynModel};
use armsweep_core::{CaseModel, ControlSettings, PredictionMethod, Strategy};
use armsweep_core::{Elbow, JointMove, Sinusoid, TipMove, TipPathError, Trajectory};

/// Explicitly set parameters, by canonical name.
pub type Settings = BTreeMap<&'static str, Value>;

/// A validated case and the resolved value of every parameter.
#[derive(Clone, Debug)]
pub struct Resolved {
    pub case: CaseModel,
    /// Every parameter in table order; per-joint values as lists of n.
    pub values: Vec<(&'static str, Value)>,
    /// Derivations worth telling the user (e.g. Jm from the bandwidth).
    pub notes: Vec<String>,
    /// Link lengths [m] when the arm is planar (its tip is traced).
    pub planar_lengths: Option<Vec<f64>>,
}

/// Relative tolerance for "T is a multiple of T1" and "T2 divides T".
const RATIO_TOLERANCE: f64 = 1e-9;

/// `a / b` as an integer, if it is one (within rounding).
pub fn integer_ratio(a: f64, b: f64) -> Option<usize> {
    let r = a / b;
    let k = r.round();
    (k >= 1.0 && (r - k).abs() <= RATIO_TOLERANCE * k).then_some(k as usize)
}

struct Resolver<'a> {
    settings: &'a Settings,
    robot: RobotDef,
    n: usize,
    values: BTreeMap<&'static str, Value>,
}

impl Resolver<'_> {
    fn robot_value(&self, name: &str) -> Value {
        let m = &self.robot.motors;
        let per = |f: fn(&Motor) -> f64| Value::List(m.iter().map(f).collect());
        match name {
            "robot.payload" => Value::Float(self.robot.payload),
            "trajectory.velocity_amplitude" => Value::Float(self.robot.velocity_amplitude),
            "trajectory.start" => Value::List(self.robot.default_start()),
            "trajectory.target" => Value::List(self.robot.default_target()),
            "motor.ra" => per(|m| m.ra),
            "motor.la" => per(|m| m.la),
            "motor.ki" => per(|m| m.ki),
            "motor.kb" => per(|m| m.kb),
            "motor.jm" => per(|m| m.jm),
            "motor.bm" => per(|m| m.bm),
            "motor.gear_ratio" => per(|m| m.kg),
            "motor.vmax" => per(|m| m.vmax),
            other => unreachable!("no robot default for {other}"),
        }
    }

    /// Resolves one parameter (defaults may refer to earlier ones).
    fn resolve(&mut self, name: &'static str) -> Result<Option<Value>, ParamError> {
        if let Some(v) = self.values.get(name) {
            return Ok(Some(v.clone()));
        }
        let spec = super::table::find(name).expect("resolver asks only for table names");
        let raw = match self.settings.get(name) {
            Some(v) => Some(v.clone()),
            None => match spec.default {
                DefaultValue::Float(v) => Some(Value::Float(v)),
                DefaultValue::Int(v) => Some(Value::Int(v)),
                DefaultValue::Bool(v) => Some(Value::Bool(v)),
                DefaultValue::Text(v) => Some(Value::Text(v.into())),
                DefaultValue::PerJoint(v) => Some(Value::Float(v)),
                DefaultValue::FromRobot => Some(self.robot_value(name)),
                DefaultValue::SameAs(other) => self.resolve(other)?,
                DefaultValue::Unset => None,
            },
        };
        let value = match (spec.kind, raw) {
            (_, None) => return Ok(None),
            (Kind::PerJoint, Some(Value::Float(x))) => Value::List(vec![x; self.n]),
            (Kind::PerJoint, Some(Value::List(v))) => {
                if v.len() != self.n {
                    return Err(ParamError::new(
                        name,
                        format!("got {} value{}; `{}` has {} joints: give one number for every joint or a list of {}", v.len(), if v.len() == 1 { "" } else { "s" }, self.robot.name, self.n, self.n),
                    ));
                }
                Value::List(v)
            }
            (_, Some(v)) => v,
        };
        self.values.insert(name, value.clone());
        Ok(Some(value))
    }

    fn float(&mut self, name: &'static str) -> Result<f64, ParamError> {
        match self.resolve(name)? {
            Some(Value::Float(x)) => Ok(x),
            other => unreachable!("{name} resolved to {other:?}"),
        }
    }

    fn joints(&mut self, name: &'static str) -> Result<Vec<f64>, ParamError> {
        match self.resolve(name)? {
            Some(Value::List(v)) => Ok(v),
            other => unreachable!("{name} resolved to {other:?}"),
        }
    }

    /// The motors from `motor.*` (`plant == false`) or the plant-side
    /// `plant.motor.*` overrides (which default to the `motor.*` values).
    fn motors(&mut self, plant: bool) -> Result<Vec<Motor>, ParamError> {
        let [ra, ki, kb, jm, bm] = if plant {
            [
                "plant.motor.ra",
                "plant.motor.ki",
                "plant.motor.kb",
                "plant.motor.jm",
                "plant.motor.bm",
            ]
        } else {
            ["motor.ra", "motor.ki", "motor.kb", "motor.jm", "motor.bm"]
        };
        let (ra, ki, kb, jm, bm) = (
            self.joints(ra)?,
            self.joints(ki)?,
            self.joints(kb)?,
            self.joints(jm)?,
            self.joints(bm)?,
        );
        let la = self.joints("motor.la")?;
        let kg = self.joints("motor.gear_ratio")?;
        let vmax = self.joints("motor.vmax")?;
        Ok((0..self.n)
            .map(|j| Motor {
                ra: ra[j],
                la: la[j],
                ki: ki[j],
                kb: kb[j],
                jm: jm[j],
                bm: bm[j],
                kg: kg[j],
                vmax: vmax[j],
            })
            .collect())
    }
}

/// Validates `settings` and builds the case.
pub fn resolve(settings: &Settings) -> Result<Resolved, ParamError> {
    resolve_with(settings, None)
}

/// Like [`resolve`], with a study's own robot: used when `robot` is unset.
pub fn resolve_with(
    settings: &Settings,
    custom: Option<&RobotDef>,
) -> Result<Resolved, ParamError> {
    let robot = match (settings.get("robot"), custom) {
        (Some(Value::Text(name)), _) => robots::builtin(name).ok_or_else(|| {
            ParamError::new(
                "robot",
                format!(
                    "unknown robot `{name}`; built in: {}",
                    robots::BUILTIN_ROBOTS.join(", ")
                ),
            )
        })?,
        (_, Some(def)) => def.clone(),
        _ => robots::builtin("planar2r").expect("built in"),
    };
    let n = robot.dof();
    let mut values = BTreeMap::new();
    values.insert("robot", Value::Text(robot.name.clone()));
    let mut r = Resolver {
        settings,
        robot,
        n,
        values,
    };
    let mut notes = Vec::new();

    // Motor inertia from the bandwidth, when given.
    if let Some(Value::List(bw)) = r.resolve("motor.bandwidth")? {
        if settings.contains_key("motor.jm") {
            return Err(ParamError::new("motor.bandwidth", "set together with `motor.jm`; give one of them (the bandwidth derives Jm = (Bm + Ki Kb / Ra) / bandwidth)"));
        }
        let nominal = r.motors(false)?;
        let jm: Vec<f64> = nominal
            .iter()
            .zip(&bw)
            .map(|(m, b)| m.jm_for_bandwidth(*b))
            .collect();
        notes.push(format!(
            "motor.jm = {} derived from motor.bandwidth",
            Value::List(jm.clone())
        ));
        r.values.insert("motor.jm", Value::List(jm));
    }
    let motors = r.motors(false)?;
    let plant_motors = r.motors(true)?;

    let payload = r.float("robot.payload")?;
    let payload_error = r.float("payload_error")?;
    let friction = r.joints("robot.friction")?;
    let plant_friction = r.joints("plant.friction")?;
    let mass_error = r.joints("plant.link_mass_error")?;
    let ideal = matches!(r.resolve("actuator")?, Some(Value::Text(ref s)) if s == "ideal");
    let inductance = matches!(r.resolve("plant.inductance")?, Some(Value::Bool(true)));
    if inductance && ideal {
        return Err(ParamError::new(
            "plant.inductance",
            "is only meaningful with `actuator = dc_motor` (ideal actuators have no armature)",
        ));
    }

    let kind = match r.resolve("trajectory.kind")? {
        Some(Value::Text(k)) => k,
        _ => unreachable!("trajectory.kind has a default"),
    };
    for name in settings.keys() {
        if let Some(owner) = trajectory_owner(name) {
            if !owner.contains(&kind.as_str()) || (*name == "trajectory.tool_orientation" && n != 3)
            {
                let why = if *name == "trajectory.tool_orientation" && kind == "tip" {
                    format!("is for 3-joint arms, whose last link's orientation is free; `{}` has {n} joints", r.robot.name)
                } else {
                    format!("belongs to trajectory.kind = {}; this case's trajectory.kind is {kind} (its keys: {})", owner.join(" or "), trajectory_keys(&kind, n).join(", "))
                };
                return Err(ParamError::new(*name, why));
            }
        }
    }
    if kind != "sinusoid" && !settings.contains_key("duration") {
        let t = r.float("trajectory.move_time")? + r.float("trajectory.settle_time")?;
        r.values.insert("duration", Value::Float(t));
    }
    let period = r.float("control.period")?;
    let prediction_step = r.float("control.prediction_step")?;
    let step = r.float("integration.step")?;
    let duration = r.float("duration")?;
    let delay = match r.resolve("control.delay")? {
        Some(Value::Int(d)) => d,
        _ => unreachable!(),
    };
    let prediction = matches!(r.resolve("control.prediction")?, Some(Value::Bool(true)));
    let steps_per_period = integer_ratio(period, step).ok_or_else(|| {
        ParamError::new("control.period", format!("T = {period} s is not a whole multiple of integration.step T1 = {step} s (T / T1 = {})", period / step))
    })?;
    let prediction_steps = integer_ratio(period, prediction_step).ok_or_else(|| {
        ParamError::new("control.prediction_step", format!("T2 = {prediction_step} s does not divide control.period T = {period} s (T / T2 = {})", period / prediction_step))
    })?;
    let max_steps = match r.resolve("integration.max_steps")? {
        Some(Value::Int(m)) => m as f64,
        _ => unreachable!("integration.max_steps has a default"),
    };
    let prediction_method = named(
        "control.prediction_method",
        r.resolve("control.prediction_method")?,
        PredictionMethod::from_name,
    )?
    .unwrap_or(PredictionMethod::Rk4);
    let rk4_prediction = delay > 0 && prediction && prediction_method == PredictionMethod::Rk4;
    // Every step the case will take (CaseModel::work_steps), counted in
    // floating point before anything is sized by it.
    let periods_f = (duration / period).round();
    let plant_steps = periods_f * steps_per_period as f64;
    let prediction_total = if rk4_prediction {
        periods_f * prediction_steps as f64
    } else {
        0.0
    };
    let steps = plant_steps + prediction_total + periods_f;
    if steps.is_nan() || steps > max_steps {
        let (key, fix) = if prediction_total > plant_steps {
            (
                "control.prediction_step",
                "lengthen control.prediction_step, use control.prediction_method = \"linear\"",
            )
        } else {
            (
                "duration",
                "shorten the duration, lengthen integration.step",
            )
        };
        return Err(ParamError::too_much_work(
            key,
            format!("this case takes {steps:.3e} steps ({plant_steps:.3e} plant RK4 steps of T1 = {step} s, {prediction_total:.3e} prediction RK4 steps of T2 = {prediction_step} s and {periods_f:.3e} control periods of T = {period} s over t_f = {duration} s), more than integration.max_steps = {max_steps:.0}: {fix}, or raise integration.max_steps"),
        ));
    }
    let periods = (duration / period).round() as usize;
    if periods < 1 {
        return Err(ParamError::new("duration", format!("t_f = {duration} s is shorter than half a control period (T = {period} s): no period to run")));
    }

    let trajectory = trajectory(&mut r, &kind, step, duration)?;
    let control = ControlSettings {
        period,
        prediction_step,
        strategy: match (delay, prediction) {
            (0, _) => Strategy::NoDelay,
            (_, true) => Strategy::Predict,
            (_, false) => Strategy::Stale,
        },
        prediction_method,
        q1_position: r.float("control.q1_position")?,
        q1_velocity: r.float("control.q1_velocity")?,
        q2: r.joints("control.q2")?,
    };
    let no_error = vec![0.0; n];
    let (controller_act, plant_act) = if ideal {
        (Actuation::Ideal, Actuation::Ideal)
    } else {
        (
            Actuation::DcMotor(motors.clone()),
            Actuation::DcMotor(plant_motors),
        )
    };
    let controller = DynModel::new(r.robot.chain(payload, &friction, &no_error), controller_act);
    let plant = DynModel::new(
        r.robot.chain(
            payload * (1.0 + payload_error),
            &plant_friction,
            &mass_error,
        ),
        plant_act,
    );
    let case = CaseModel {
        controller,
        plant,
        plant_inductance: inductance,
        trajectory,
        control,
        step,
        periods,
        steps_per_period,
        prediction_steps,
        motors,
    };
    // Every parameter, in table order (derived and defaulted ones included),
    // but only the trajectory keys of the case's own kind.
    let mut values = Vec::with_capacity(PARAMS.len());
    let own = trajectory_keys(&kind, n);
    for spec in PARAMS {
        if trajectory_owner(spec.name).is_some() && !own.contains(&spec.name) {
            continue;
        }
        if let Some(v) = r.resolve(spec.name)? {
            values.push((spec.name, v));
        }
    }
    Ok(Resolved {
        case,
        values,
        notes,
        planar_lengths: r.robot.planar_lengths(),
    })
}

/// The trajectory kinds a `trajectory.*` key belongs to (`None` for
/// `trajectory.kind` itself and every other key).
fn trajectory_owner(name: &str) -> Option<&'static [&'static str]> {
    Some(match name {
        "trajectory.velocity_amplitude"
        | "trajectory.omega"
        | "trajectory.centre"
        | "trajectory.phase" => &["sinusoid"],
        "trajectory.start" | "trajectory.move_time" | "trajectory.settle_time" => &["joint", "tip"],
        "trajectory.target" => &["joint"],
        "trajectory.tip_radius"
        | "trajectory.tip_angle"
        | "trajectory.tool_orientation"
        | "trajectory.elbow" => &["tip"],
        _ => return None,
    })
}

/// The `trajectory.*` keys a case of `kind` with `n` joints uses.
fn trajectory_keys(kind: &str, n: usize) -> Vec<&'static str> {
    PARAMS
        .iter()
        .map(|p| p.name)
        .filter(|name| {
            trajectory_owner(name).is_some_and(|o| o.contains(&kind))
                && (*name != "trajectory.tool_orientation" || n == 3)
        })
        .collect()
}

/// Builds the case's trajectory of `kind` (`step` is T1, `duration` t_f).
fn trajectory(
    r: &mut Resolver,
    kind: &str,
    step: f64,
    duration: f64,
) -> Result<Trajectory, ParamError> {
    if kind == "sinusoid" {
        let trajectory = Sinusoid {
            amplitude: r.joints("trajectory.velocity_amplitude")?,
            omega: r.float("trajectory.omega")?,
            centre: r.joints("trajectory.centre")?,
            phase: r.joints("trajectory.phase")?,
        };
        // Above pi/T1 the plant's own sampling cannot represent the path: no
        // figure could mean anything. (Above pi/T the controller under-samples
        // it: allowed, and flagged by `undersampled`.)
        if trajectory.omega > std::f64::consts::PI / step {
            return Err(ParamError::new(
                "trajectory.omega",
                format!("w = {} rad/s is above pi/T1 = {:.4} rad/s: the plant's integration step cannot resolve the trajectory, so no figure would mean anything; lower the frequency or integration.step", trajectory.omega, std::f64::consts::PI / step),
            ));
        }
        return Ok(Trajectory::Sinusoid(trajectory));
    }
    let start = r.joints("trajectory.start")?;
    let move_time = r.float("trajectory.move_time")?;
    if duration < move_time {
        return Err(ParamError::new(
            "duration",
            format!("t_f = {duration} s ends before the move does (trajectory.move_time = {move_time} s): lengthen the duration or leave it unset (move time plus trajectory.settle_time)"),
        ));
    }
    if kind == "joint" {
        let target = r.joints("trajectory.target")?;
        return Ok(Trajectory::Joint(JointMove {
            start,
            target,
            move_time,
        }));
    }
    let robot = r.robot.name.clone();
    let lengths = r.robot.planar_lengths().ok_or_else(|| {
        ParamError::new(
            "trajectory.kind",
            format!("tip paths need a planar arm of 2 or 3 joints; `{robot}` is a spatial (DH) arm: use trajectory.kind = \"joint\""),
        )
    })?;
    if !matches!(lengths.len(), 2 | 3) {
        return Err(ParamError::new(
            "trajectory.kind",
            format!("tip paths need a planar arm of 2 or 3 joints; `{robot}` has {}: use trajectory.kind = \"joint\"", lengths.len()),
        ));
    }
    let radius = r.float("trajectory.tip_radius")?;
    let angle = r.float("trajectory.tip_angle")?;
    let orientation = if lengths.len() == 3 {
        Some(r.float("trajectory.tool_orientation")?)
    } else {
        None
    };
    let elbow = named(
        "trajectory.elbow",
        r.resolve("trajectory.elbow")?,
        Elbow::from_name,
    )?;
    let path = TipMove::new(
        &lengths,
        &start,
        radius,
        angle,
        orientation,
        elbow,
        move_time,
    )
    .map_err(|e| {
        let key = match e {
            TipPathError::Arm(_) | TipPathError::DegenerateLink { .. } => "trajectory.kind",
            TipPathError::StartSingular { .. } => "trajectory.start",
            TipPathError::Elbow { .. } => "trajectory.elbow",
            _ => "trajectory.tip_radius",
        };
        ParamError::new(key, e.to_string())
    })?;
    if !r.values.contains_key("trajectory.elbow") {
        let e = Elbow::of(start[1]).expect("TipMove refuses singular starts");
        r.values
            .insert("trajectory.elbow", Value::Text(e.as_str().into()));
    }
    Ok(Trajectory::Tip(path))
}

/// What can be said of a case's parameters without resolving it: each
/// parameter's explicit setting, or else its plain default (following
/// "same as" defaults). Robot-dependent defaults are left out. Error rows
/// carry these, so that a user can filter on the values that caused the
/// error.
pub fn known_values(settings: &Settings) -> Vec<(&'static str, Value)> {
    let kind = match settings.get("trajectory.kind") {
        Some(Value::Text(k)) => k.as_str(),
        _ => "sinusoid",
    };
    let mut out = Vec::new();
    for spec in PARAMS {
        let mut name = spec.name;
        // As `resolve` lists them: another kind's trajectory keys only when
        // set, and a move's duration from its move and settle times.
        if !settings.contains_key(name) {
            if trajectory_owner(name).is_some_and(|o| !o.contains(&kind)) {
                continue;
            }
            if name == "duration" && kind != "sinusoid" {
                let time = |k: &'static str| match settings.get(k) {
                    Some(Value::Float(x)) => Some(*x),
                    Some(_) => None,
                    None => match super::find(k).map(|s| s.default) {
                        Some(DefaultValue::Float(x)) => Some(x),
                        _ => None,
                    },
                };
                if let (Some(m), Some(t)) =
                    (time("trajectory.move_time"), time("trajectory.settle_time"))
                {
                    out.push((spec.name, Value::Float(m + t)));
                }
                continue;
            }
        }
        let value = loop {
            if let Some(v) = settings.get(name) {
                break Some(v.clone());
            }
            match super::find(name).map(|s| s.default) {
                Some(DefaultValue::Float(x)) => break Some(Value::Float(x)),
                Some(DefaultValue::PerJoint(x)) => break Some(Value::Float(x)),
                Some(DefaultValue::Int(x)) => break Some(Value::Int(x)),
                Some(DefaultValue::Bool(x)) => break Some(Value::Bool(x)),
                Some(DefaultValue::Text(x)) => break Some(Value::Text(x.into())),
                Some(DefaultValue::SameAs(other)) => name = other,
                _ => break None,
            }
        };
        if let Some(v) = value {
            out.push((spec.name, v));
        }
    }
    out
}

/// Whether the case's trajectory frequency is above what its control period
/// can resolve (`w > pi/T`): the controller then samples the path too
/// coarsely to follow it, and its figures describe aliasing.
pub fn undersampled(case: &CaseModel) -> bool {
    case.trajectory
        .omega()
        .is_some_and(|w| w > std::f64::consts::PI / case.control.period)
}

/// A choice parameter's value as its type: `None` when unset, an error
/// (never a silent fallback) for a name the type does not know.
fn named<T>(
    name: &'static str,
    value: Option<Value>,
    parse: fn(&str) -> Option<T>,
) -> Result<Option<T>, ParamError> {
    match value {
        None => Ok(None),
        Some(Value::Text(t)) => parse(&t)
            .map(Some)
            .ok_or_else(|| ParamError::new(name, format!("`{t}` is none of its names"))),
        Some(other) => Err(ParamError::new(
            name,
            format!("expected a name, not {other:?}"),
        )),
    }
}
