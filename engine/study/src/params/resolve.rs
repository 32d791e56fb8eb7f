//! Resolution of explicit settings plus defaults into a validated
//! [`CaseModel`], with every resolved value listed for reporting.

use std::collections::BTreeMap;

use super::key::{FromValue, Key};
use super::table::{find, DefaultValue, Kind, ParamSpec, PARAMS};
use super::value::{ParamError, Value};
use crate::names::shown;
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
    /// The joints' names, root to tip (a URDF's own; `j1`, `j2`, … else).
    pub joint_names: Vec<String>,
}

// The parameters resolution reads, checked against the table when compiled.
const ACTUATOR: Key<String> = Key::choice("actuator");
const CONTROL_DELAY: Key<i64> = Key::int("control.delay");
const CONTROL_PERIOD: Key<f64> = Key::float("control.period");
const CONTROL_PREDICTION: Key<bool> = Key::flag("control.prediction");
const CONTROL_PREDICTION_METHOD: Key<String> = Key::choice("control.prediction_method");
const CONTROL_PREDICTION_STEP: Key<f64> = Key::float("control.prediction_step");
const CONTROL_Q1_POSITION: Key<f64> = Key::float("control.q1_position");
const CONTROL_Q1_VELOCITY: Key<f64> = Key::float("control.q1_velocity");
const CONTROL_Q2: Key<Vec<f64>> = Key::joints("control.q2");
const DURATION: Key<f64> = Key::float("duration");
const INTEGRATION_MAX_STEPS: Key<i64> = Key::int("integration.max_steps");
const INTEGRATION_STEP: Key<f64> = Key::float("integration.step");
const MOTOR_BANDWIDTH: Key<Vec<f64>> = Key::joints("motor.bandwidth");
const MOTOR_CATALOG: Key<String> = Key::choice("motor.catalog");
const MOTOR_I_CONT: Key<Vec<f64>> = Key::joints("motor.i_cont");
const MOTOR_I_PEAK: Key<Vec<f64>> = Key::joints("motor.i_peak");
const MOTOR_MODEL: Key<String> = Key::choice("motor.model");
const MOTOR_BM: Key<Vec<f64>> = Key::joints("motor.bm");
const MOTOR_GEAR_RATIO: Key<Vec<f64>> = Key::joints("motor.gear_ratio");
const MOTOR_JM: Key<Vec<f64>> = Key::joints("motor.jm");
const MOTOR_KB: Key<Vec<f64>> = Key::joints("motor.kb");
const MOTOR_KI: Key<Vec<f64>> = Key::joints("motor.ki");
const MOTOR_LA: Key<Vec<f64>> = Key::joints("motor.la");
const MOTOR_RA: Key<Vec<f64>> = Key::joints("motor.ra");
const MOTOR_VMAX: Key<Vec<f64>> = Key::joints("motor.vmax");
const PAYLOAD_ERROR: Key<f64> = Key::float("payload_error");
const PLANT_FRICTION: Key<Vec<f64>> = Key::joints("plant.friction");
const PLANT_INDUCTANCE: Key<bool> = Key::flag("plant.inductance");
const PLANT_LINK_MASS_ERROR: Key<Vec<f64>> = Key::joints("plant.link_mass_error");
const PLANT_MOTOR_BM: Key<Vec<f64>> = Key::joints("plant.motor.bm");
const PLANT_MOTOR_JM: Key<Vec<f64>> = Key::joints("plant.motor.jm");
const PLANT_MOTOR_KB: Key<Vec<f64>> = Key::joints("plant.motor.kb");
const PLANT_MOTOR_KI: Key<Vec<f64>> = Key::joints("plant.motor.ki");
const PLANT_MOTOR_RA: Key<Vec<f64>> = Key::joints("plant.motor.ra");
const ROBOT: Key<String> = Key::choice("robot");
const ROBOT_FRICTION: Key<Vec<f64>> = Key::joints("robot.friction");
const ROBOT_PAYLOAD: Key<f64> = Key::float("robot.payload");
const ROBOT_TIP_LINK: Key<String> = Key::choice("robot.tip_link");
const TRAJECTORY_CYCLE_TIME: Key<f64> = Key::float("trajectory.cycle_time");
const TRAJECTORY_CENTRE: Key<Vec<f64>> = Key::joints("trajectory.centre");
const TRAJECTORY_ELBOW: Key<String> = Key::choice("trajectory.elbow");
const TRAJECTORY_KIND: Key<String> = Key::choice("trajectory.kind");
const TRAJECTORY_MOVE_TIME: Key<f64> = Key::float("trajectory.move_time");
const TRAJECTORY_OMEGA: Key<f64> = Key::float("trajectory.omega");
const TRAJECTORY_PHASE: Key<Vec<f64>> = Key::joints("trajectory.phase");
const TRAJECTORY_SETTLE_TIME: Key<f64> = Key::float("trajectory.settle_time");
const TRAJECTORY_START: Key<Vec<f64>> = Key::joints("trajectory.start");
const TRAJECTORY_TARGET: Key<Vec<f64>> = Key::joints("trajectory.target");
const TRAJECTORY_TIP_ANGLE: Key<f64> = Key::float("trajectory.tip_angle");
const TRAJECTORY_TIP_RADIUS: Key<f64> = Key::float("trajectory.tip_radius");
const TRAJECTORY_TOOL_ORIENTATION: Key<f64> = Key::float("trajectory.tool_orientation");
const TRAJECTORY_VELOCITY_AMPLITUDE: Key<Vec<f64>> = Key::joints("trajectory.velocity_amplitude");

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
    /// Resolves one parameter (defaults may refer to earlier ones); `None`
    /// when it is unset and has no default.
    fn value(&mut self, spec: &'static ParamSpec) -> Result<Option<Value>, ParamError> {
        let name = spec.name;
        if let Some(v) = self.values.get(name) {
            return Ok(Some(v.clone()));
        }
        let raw = match self.settings.get(name) {
            Some(v) => Some(v.clone()),
            None => match spec.default {
                DefaultValue::FromRobot(of) => Some(of(&self.robot)),
                DefaultValue::SameAs(other) => self.value(same_as(other))?,
                DefaultValue::DividedFrom(other, divisor) => match self.value(same_as(other))? {
                    Some(Value::Float(x)) => Some(Value::Float(x / f64::from(divisor))),
                    other => other,
                },
                plain => plain.plain(),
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

    /// The value of `key`; `None` when it is unset (an optional parameter).
    fn optional<T: FromValue>(&mut self, key: Key<T>) -> Result<Option<T>, ParamError> {
        match self.value(key.spec())? {
            None => Ok(None),
            Some(v) => T::from_value(v.clone()).map(Some).ok_or_else(|| {
                let expected = key.spec().kind_text();
                ParamError::new(key.name(), format!("expected {expected}, not {v}"))
            }),
        }
    }

    /// The value of `key`, a parameter with a default.
    fn get<T: FromValue>(&mut self, key: Key<T>) -> Result<T, ParamError> {
        self.optional(key)?
            .ok_or_else(|| ParamError::new(key.name(), "has no value: set it"))
    }

    /// The motors from `motor.*` (`plant == false`) or the plant-side
    /// `plant.motor.*` overrides (which default to the `motor.*` values).
    fn motors(&mut self, plant: bool) -> Result<Vec<Motor>, ParamError> {
        let [ra, ki, kb, jm, bm] = if plant {
            [
                PLANT_MOTOR_RA,
                PLANT_MOTOR_KI,
                PLANT_MOTOR_KB,
                PLANT_MOTOR_JM,
                PLANT_MOTOR_BM,
            ]
        } else {
            [MOTOR_RA, MOTOR_KI, MOTOR_KB, MOTOR_JM, MOTOR_BM]
        };
        let (ra, ki, kb, jm, bm) = (
            self.get(ra)?,
            self.get(ki)?,
            self.get(kb)?,
            self.get(jm)?,
            self.get(bm)?,
        );
        let la = self.get(MOTOR_LA)?;
        let kg = self.get(MOTOR_GEAR_RATIO)?;
        let vmax = self.get(MOTOR_VMAX)?;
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

/// `motor.model` from `motor.catalog`: the named motors' constants become
/// the robot's own motors (so every motor default, and the plant's, reads
/// them); gear ratio and supply stay the robot's. Returns the two values
/// for the results.
fn catalogue_motors(
    settings: &Settings,
    robot: &mut RobotDef,
) -> Result<Vec<(&'static str, Value)>, ParamError> {
    let text = |key: &Key<String>| match settings.get(key.name()) {
        Some(Value::Text(t)) => Some(t.clone()),
        _ => None,
    };
    let (catalog, model) = match (text(&MOTOR_CATALOG), text(&MOTOR_MODEL)) {
        (None, None) => return Ok(Vec::new()),
        (Some(_), None) => {
            return Err(ParamError::new(
                MOTOR_CATALOG.name(),
                "names a catalogue, and no motor.model picks from it: set motor.model = \"NAME\" (or remove motor.catalog)",
            ))
        }
        (None, Some(_)) => {
            return Err(ParamError::new(
                MOTOR_MODEL.name(),
                "names catalogue motors: set motor.catalog = \"FILE.csv\" too",
            ))
        }
        (Some(c), Some(m)) => (c, m),
    };
    for key in [
        MOTOR_RA,
        MOTOR_LA,
        MOTOR_KI,
        MOTOR_KB,
        MOTOR_JM,
        MOTOR_BM,
        MOTOR_BANDWIDTH,
    ] {
        if settings.contains_key(key.name()) {
            return Err(ParamError::new(
                key.name(),
                "set together with motor.model: the catalogue gives ra, la, ki, kb, jm and bm (and so the bandwidth); remove one (plant.motor.* may still change the plant's)",
            ));
        }
    }
    let cat = robots::catalog::cached(std::path::Path::new(&catalog))
        .map_err(|e| ParamError::new(MOTOR_CATALOG.name(), e.to_string()))?;
    let names: Vec<&str> = model.split(',').collect();
    let n = robot.dof();
    if names.len() != 1 && names.len() != n {
        return Err(ParamError::new(
            MOTOR_MODEL.name(),
            format!(
                "{} names for {n} joints: give one name for every joint, or one per joint",
                names.len()
            ),
        ));
    }
    let (mut i_cont, mut i_peak) = (Vec::new(), Vec::new());
    for (j, motor) in robot.motors.iter_mut().enumerate() {
        let m = cat
            .motor(names[if names.len() == 1 { 0 } else { j }])
            .map_err(|e| ParamError::new(MOTOR_MODEL.name(), e.to_string()))?;
        (motor.ra, motor.la, motor.ki, motor.kb, motor.jm, motor.bm) =
            (m.ra, m.la, m.ki, m.kb, m.jm, m.bm);
        // A rating the row leaves empty is NaN here and null in the results.
        i_cont.push(m.i_cont.unwrap_or(f64::NAN));
        i_peak.push(m.i_peak.unwrap_or(f64::NAN));
    }
    let mut out = vec![
        (MOTOR_CATALOG.name(), Value::Text(catalog)),
        (MOTOR_MODEL.name(), Value::Text(model)),
    ];
    // The catalogue's ratings, unless given by hand.
    for (key, rating) in [(MOTOR_I_CONT, i_cont), (MOTOR_I_PEAK, i_peak)] {
        if !settings.contains_key(key.name()) && rating.iter().any(|r| !r.is_nan()) {
            out.push((key.name(), Value::List(rating)));
        }
    }
    Ok(out)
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
    let tip_link = match settings.get(ROBOT_TIP_LINK.name()) {
        Some(Value::Text(t)) => Some(t.as_str()),
        _ => None,
    };
    let robot = match (settings.get(ROBOT.name()), custom) {
        (Some(Value::Text(path)), _) if robots::is_urdf(path) => {
            robots::urdf_robot(std::path::Path::new(path), tip_link).map_err(|e| {
                // A link the file lacks is the tip's fault; anything else the file's.
                let key = if tip_link.is_some() && e.message.contains("robot.tip_link") {
                    ROBOT_TIP_LINK.name()
                } else {
                    ROBOT.name()
                };
                ParamError::new(key, e.to_string())
            })?
        }
        _ if tip_link.is_some() => {
            return Err(ParamError::new(
                ROBOT_TIP_LINK.name(),
                "picks the chain of a URDF arm; `robot` is not a URDF file here (set robot = \"FILE.urdf\", or remove robot.tip_link)",
            ));
        }
        (Some(Value::Text(name)), _) => robots::builtin(name).ok_or_else(|| {
            ParamError::new(
                ROBOT.name(),
                format!(
                    "unknown robot `{name}`; built in: {}",
                    robots::BUILTIN_ROBOTS.join(", ")
                ),
            )
        })?,
        (_, Some(def)) => def.clone(),
        _ => robots::builtin("planar2r").expect("built in"),
    };
    let mut robot = robot;
    let n = robot.dof();
    let mut values = BTreeMap::new();
    values.insert(ROBOT.name(), Value::Text(robot.name.clone()));
    if let Some(t) = tip_link {
        values.insert(ROBOT_TIP_LINK.name(), Value::Text(t.to_string()));
    }
    let assumed = super::assumptions::case_assumptions(settings, &robot);
    for (key, value) in catalogue_motors(settings, &mut robot)? {
        values.insert(key, value);
    }
    let mut r = Resolver {
        settings,
        robot,
        n,
        values,
    };
    let mut notes = assumed;

    // Motor inertia from the bandwidth, when given.
    // The current ratings (the catalogue's, or given): read for the results.
    r.optional(MOTOR_I_CONT)?;
    r.optional(MOTOR_I_PEAK)?;
    if let Some(bw) = r.optional(MOTOR_BANDWIDTH)? {
        if settings.contains_key(MOTOR_JM.name()) {
            return Err(ParamError::new(MOTOR_BANDWIDTH.name(), "set together with `motor.jm`; give one of them (the bandwidth derives Jm = (Bm + Ki Kb / Ra) / bandwidth)"));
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
        r.values.insert(MOTOR_JM.name(), Value::List(jm));
    }
    let motors = r.motors(false)?;
    let plant_motors = r.motors(true)?;

    let payload = r.get(ROBOT_PAYLOAD)?;
    let payload_error = r.get(PAYLOAD_ERROR)?;
    let friction = r.get(ROBOT_FRICTION)?;
    let plant_friction = r.get(PLANT_FRICTION)?;
    let mass_error = r.get(PLANT_LINK_MASS_ERROR)?;
    let ideal = r.get(ACTUATOR)? == "ideal";
    let inductance = r.get(PLANT_INDUCTANCE)?;
    if inductance && ideal {
        return Err(ParamError::new(
            PLANT_INDUCTANCE.name(),
            "is only meaningful with `actuator = dc_motor` (ideal actuators have no armature)",
        ));
    }

    let kind = r.get(TRAJECTORY_KIND)?;
    for name in settings.keys() {
        if let Some(owner) = trajectory_owner(name) {
            let orientation = *name == TRAJECTORY_TOOL_ORIENTATION.name();
            if !owner.contains(&kind.as_str()) || (orientation && n != 3) {
                let why = if orientation && kind == "tip" {
                    format!("is for 3-joint arms, whose last link's orientation is free; `{}` has {n} joints", r.robot.name)
                } else {
                    format!("belongs to trajectory.kind = {}; this case's trajectory.kind is {kind} (its keys: {})", owner.join(" or "), trajectory_keys(&kind, n).join(", "))
                };
                return Err(ParamError::new(*name, why));
            }
        }
    }
    if kind != "sinusoid" && !settings.contains_key(DURATION.name()) {
        let t = r.get(TRAJECTORY_MOVE_TIME)? + r.get(TRAJECTORY_SETTLE_TIME)?;
        r.values.insert(DURATION.name(), Value::Float(t));
    }
    let period = r.get(CONTROL_PERIOD)?;
    let prediction_step = r.get(CONTROL_PREDICTION_STEP)?;
    let step = r.get(INTEGRATION_STEP)?;
    let duration = r.get(DURATION)?;
    let delay = r.get(CONTROL_DELAY)?;
    let prediction = r.get(CONTROL_PREDICTION)?;
    let steps_per_period = integer_ratio(period, step).ok_or_else(|| {
        ParamError::new(CONTROL_PERIOD.name(), format!("T = {period} s is not a whole multiple of integration.step T1 = {step} s (T / T1 = {})", shown(period / step), period = shown(period), step = shown(step)))
    })?;
    let prediction_steps = integer_ratio(period, prediction_step).ok_or_else(|| {
        ParamError::new(CONTROL_PREDICTION_STEP.name(), format!("T2 = {prediction_step} s does not divide control.period T = {period} s (T / T2 = {})", shown(period / prediction_step), prediction_step = shown(prediction_step), period = shown(period)))
    })?;
    let max_steps = r.get(INTEGRATION_MAX_STEPS)? as f64;
    let prediction_method = named(
        CONTROL_PREDICTION_METHOD,
        r.optional(CONTROL_PREDICTION_METHOD)?,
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
                CONTROL_PREDICTION_STEP.name(),
                "lengthen control.prediction_step, use control.prediction_method = \"linear\"",
            )
        } else {
            (
                DURATION.name(),
                "shorten the duration, lengthen integration.step",
            )
        };
        return Err(ParamError::too_much_work(
            key,
            format!("this case takes {steps:.3e} steps ({plant_steps:.3e} plant RK4 steps of T1 = {step} s, {prediction_total:.3e} prediction RK4 steps of T2 = {prediction_step} s and {periods_f:.3e} control periods of T = {period} s over t_f = {duration} s), more than integration.max_steps = {max_steps:.0}: {fix}, or raise integration.max_steps", step = shown(step), prediction_step = shown(prediction_step), period = shown(period), duration = shown(duration)),
        ));
    }
    let periods = (duration / period).round() as usize;
    if periods < 1 {
        return Err(ParamError::new(DURATION.name(), format!("t_f = {duration} s is shorter than half a control period (T = {period} s): no period to run", duration = shown(duration), period = shown(period))));
    }

    cycle_time(&mut r, periods, period)?;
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
        q1_position: r.get(CONTROL_Q1_POSITION)?,
        q1_velocity: r.get(CONTROL_Q1_VELOCITY)?,
        q2: r.get(CONTROL_Q2)?,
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
        // A URDF arm's <limit>s, measured against in the results.
        joint_limits: match &r.robot.kinematics {
            robots::Kinematics::Urdf(arm) => arm.joint_limits(),
            _ => Vec::new(),
        },
    };
    // Every parameter, in table order (derived and defaulted ones included),
    // but only the trajectory keys of the case's own kind.
    let mut values = Vec::with_capacity(PARAMS.len());
    let own = trajectory_keys(&kind, n);
    for spec in PARAMS {
        if trajectory_owner(spec.name).is_some() && !own.contains(&spec.name) {
            continue;
        }
        if let Some(v) = r.value(spec)? {
            values.push((spec.name, v));
        }
    }
    Ok(Resolved {
        case,
        values,
        notes,
        planar_lengths: r.robot.planar_lengths(),
        joint_names: r.robot.joint_names(),
    })
}

/// The simulated time t_sim [s] of a case of duration `duration` and
/// control period `period`: its `round(t_f / T)` periods of T, over which
/// the samples `t = i T1, i = 0 … N_f T / T1` are taken.
pub fn simulated_time(duration: f64, period: f64) -> f64 {
    (duration / period).round() * period
}

/// Checks `trajectory.cycle_time` against the simulated time of `periods`
/// periods of T = `period` (a cycle holds the whole motion), or sets it
/// to that time when unset. Within [`RATIO_TOLERANCE`] of it is the
/// simulated time itself (no hold).
fn cycle_time(r: &mut Resolver, periods: usize, period: f64) -> Result<(), ParamError> {
    let simulated = periods as f64 * period;
    match r.optional(TRAJECTORY_CYCLE_TIME)? {
        None => {
            r.values
                .insert(TRAJECTORY_CYCLE_TIME.name(), Value::Float(simulated));
        }
        Some(cycle) if cycle < simulated * (1.0 - RATIO_TOLERANCE) => {
            return Err(ParamError::new(
                TRAJECTORY_CYCLE_TIME.name(),
                format!("{cycle} s is shorter than the simulated time t_sim = {simulated} s ({periods} control periods of T = {period} s, from duration t_f): a cycle holds the whole simulated motion; set trajectory.cycle_time to at least {simulated} s, shorten the duration (or trajectory.move_time/settle_time), or leave cycle_time unset (t_sim)", cycle = shown(cycle), simulated = shown(format!("{simulated:.12e}").parse().unwrap_or(simulated)), period = shown(period)),
            ));
        }
        Some(_) => {}
    }
    Ok(())
}

/// The trajectory kinds each kind-specific `trajectory.*` key belongs to.
const TRAJECTORY_OWNERS: &[(&str, &[&str])] = &[
    (TRAJECTORY_VELOCITY_AMPLITUDE.name(), &["sinusoid"]),
    (TRAJECTORY_OMEGA.name(), &["sinusoid"]),
    (TRAJECTORY_CENTRE.name(), &["sinusoid"]),
    (TRAJECTORY_PHASE.name(), &["sinusoid"]),
    (TRAJECTORY_START.name(), &["joint", "tip"]),
    (TRAJECTORY_MOVE_TIME.name(), &["joint", "tip"]),
    (TRAJECTORY_SETTLE_TIME.name(), &["joint", "tip"]),
    (TRAJECTORY_TARGET.name(), &["joint"]),
    (TRAJECTORY_TIP_RADIUS.name(), &["tip"]),
    (TRAJECTORY_TIP_ANGLE.name(), &["tip"]),
    (TRAJECTORY_TOOL_ORIENTATION.name(), &["tip"]),
    (TRAJECTORY_ELBOW.name(), &["tip"]),
];

// Every owner named above is one of `trajectory.kind`'s names.
const _: () = {
    let Kind::Choice(kinds) = TRAJECTORY_KIND.spec().kind else {
        panic!("trajectory.kind is a choice")
    };
    let mut i = 0;
    while i < TRAJECTORY_OWNERS.len() {
        let owners = TRAJECTORY_OWNERS[i].1;
        let mut j = 0;
        while j < owners.len() {
            assert!(super::key::among(owners[j], kinds), "not a trajectory.kind");
            j += 1;
        }
        i += 1;
    }
};

/// The trajectory kinds a `trajectory.*` key belongs to (`None` for
/// `trajectory.kind` itself and every other key).
fn trajectory_owner(name: &str) -> Option<&'static [&'static str]> {
    TRAJECTORY_OWNERS
        .iter()
        .find(|(key, _)| *key == name)
        .map(|(_, kinds)| *kinds)
}

/// The `trajectory.*` keys a case of `kind` with `n` joints uses.
fn trajectory_keys(kind: &str, n: usize) -> Vec<&'static str> {
    PARAMS
        .iter()
        .map(|p| p.name)
        .filter(|name| {
            trajectory_owner(name).is_some_and(|o| o.contains(&kind))
                && (*name != TRAJECTORY_TOOL_ORIENTATION.name() || n == 3)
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
            amplitude: r.get(TRAJECTORY_VELOCITY_AMPLITUDE)?,
            omega: r.get(TRAJECTORY_OMEGA)?,
            centre: r.get(TRAJECTORY_CENTRE)?,
            phase: r.get(TRAJECTORY_PHASE)?,
        };
        // Above pi/T1 the plant's own sampling cannot represent the path: no
        // figure could mean anything. (Above pi/T the controller under-samples
        // it: allowed, and flagged by `undersampled`.)
        if trajectory.omega > std::f64::consts::PI / step {
            return Err(ParamError::new(
                TRAJECTORY_OMEGA.name(),
                format!("w = {} rad/s is above pi/T1 = {} rad/s: the plant's integration step cannot resolve the trajectory, so no figure would mean anything; lower the frequency or integration.step", shown(trajectory.omega), shown(std::f64::consts::PI / step)),
            ));
        }
        return Ok(Trajectory::Sinusoid(trajectory));
    }
    let start = r.get(TRAJECTORY_START)?;
    let move_time = r.get(TRAJECTORY_MOVE_TIME)?;
    if duration < move_time {
        return Err(ParamError::new(
            DURATION.name(),
            format!("t_f = {duration} s ends before the move does (trajectory.move_time = {move_time} s): lengthen the duration or leave it unset (move time plus trajectory.settle_time)", duration = shown(duration), move_time = shown(move_time)),
        ));
    }
    if kind == "joint" {
        let target = r.get(TRAJECTORY_TARGET)?;
        return Ok(Trajectory::Joint(JointMove {
            start,
            target,
            move_time,
        }));
    }
    let robot = r.robot.name.clone();
    let lengths = r.robot.planar_lengths().ok_or_else(|| {
        ParamError::new(
            TRAJECTORY_KIND.name(),
            format!("tip paths need a planar arm of 2 or 3 joints; `{robot}` is a spatial (DH) arm: use trajectory.kind = \"joint\""),
        )
    })?;
    if !matches!(lengths.len(), 2 | 3) {
        return Err(ParamError::new(
            TRAJECTORY_KIND.name(),
            format!("tip paths need a planar arm of 2 or 3 joints; `{robot}` has {}: use trajectory.kind = \"joint\"", lengths.len()),
        ));
    }
    let radius = r.get(TRAJECTORY_TIP_RADIUS)?;
    let angle = r.get(TRAJECTORY_TIP_ANGLE)?;
    let orientation = if lengths.len() == 3 {
        Some(r.get(TRAJECTORY_TOOL_ORIENTATION)?)
    } else {
        None
    };
    let elbow = named(
        TRAJECTORY_ELBOW,
        r.optional(TRAJECTORY_ELBOW)?,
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
            TipPathError::Arm(_) | TipPathError::DegenerateLink { .. } => TRAJECTORY_KIND.name(),
            TipPathError::StartSingular { .. } => TRAJECTORY_START.name(),
            TipPathError::Elbow { .. } => TRAJECTORY_ELBOW.name(),
            _ => TRAJECTORY_TIP_RADIUS.name(),
        };
        ParamError::new(key, e.to_string())
    })?;
    if !r.values.contains_key(TRAJECTORY_ELBOW.name()) {
        let e = Elbow::of(start[1]).expect("TipMove refuses singular starts");
        r.values
            .insert(TRAJECTORY_ELBOW.name(), Value::Text(e.as_str().into()));
    }
    Ok(Trajectory::Tip(path))
}

/// What can be said of a case's parameters without resolving it: each
/// parameter's explicit setting, or else its plain default (following
/// "same as" defaults). Robot-dependent defaults are left out. Error rows
/// carry these, so that a user can filter on the values that caused the
/// error.
pub fn known_values(settings: &Settings) -> Vec<(&'static str, Value)> {
    let kind = match setting_or_plain_default(settings, TRAJECTORY_KIND.spec()) {
        Some(Value::Text(k)) => k,
        _ => "sinusoid".into(),
    };
    let mut out = Vec::new();
    for spec in PARAMS {
        // As `resolve` lists them: another kind's trajectory keys only when
        // set, and a move's duration from its move and settle times.
        if !settings.contains_key(spec.name) {
            if trajectory_owner(spec.name).is_some_and(|o| !o.contains(&kind.as_str())) {
                continue;
            }
            if spec.name == DURATION.name() && kind != "sinusoid" {
                let time = |k: Key<f64>| match setting_or_plain_default(settings, k.spec()) {
                    Some(Value::Float(x)) => Some(x),
                    _ => None,
                };
                if let (Some(m), Some(t)) =
                    (time(TRAJECTORY_MOVE_TIME), time(TRAJECTORY_SETTLE_TIME))
                {
                    out.push((spec.name, Value::Float(m + t)));
                }
                continue;
            }
        }
        if let Some(v) = setting_or_plain_default(settings, spec) {
            out.push((spec.name, v));
        }
    }
    out
}

/// A parameter's explicit setting, or else its plain default, following
/// "same as" defaults to the parameter they name; `None` for a robot's own
/// default or an unset optional parameter.
pub fn setting_or_plain_default(settings: &Settings, spec: &'static ParamSpec) -> Option<Value> {
    let mut spec = spec;
    loop {
        if let Some(v) = settings.get(spec.name) {
            return Some(v.clone());
        }
        match spec.default {
            DefaultValue::SameAs(other) => spec = same_as(other),
            DefaultValue::DividedFrom(other, divisor) => {
                return match setting_or_plain_default(settings, same_as(other)) {
                    Some(Value::Float(x)) => Some(Value::Float(x / f64::from(divisor))),
                    other => other,
                }
            }
            plain => return plain.plain(),
        }
    }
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
    key: Key<String>,
    value: Option<String>,
    parse: fn(&str) -> Option<T>,
) -> Result<Option<T>, ParamError> {
    match value {
        None => Ok(None),
        Some(t) => parse(&t)
            .map(Some)
            .ok_or_else(|| ParamError::new(key.name(), format!("`{t}` is none of its names"))),
    }
}

/// The row a "same as" default names (checked when compiled, params/key.rs).
fn same_as(name: &str) -> &'static ParamSpec {
    find(name).expect("\"same as\" defaults are checked when the crate is compiled")
}
