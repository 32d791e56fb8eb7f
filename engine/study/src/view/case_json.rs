//! The JSON object of one simulated case: what `armsweep simulate --json`
//! prints and what `armsweep gui`'s `POST /api/simulate` answers (with the
//! trace added), built in one place so the two cannot disagree.

use serde_json::{json, Map, Value as Json};

use armsweep_core::CaseOutcome;

use crate::params::Resolved;
use crate::view::trace::Trace;

/// A finite number, or null (NaN figures of a case that is not ok).
fn num(x: f64) -> Json {
    if x.is_finite() {
        json!(x)
    } else {
        Json::Null
    }
}

/// What may make a case's figures misleading, in words: the supply clipped
/// in most periods, a path above the sampling's Nyquist frequency, an RK4
/// prediction that amplifies the controller's fastest mode, a desired path
/// beyond the joints' limits ([`limit_warnings`]). `simulate`
/// prints each as a warning, its JSON and the GUI show the same text.
pub fn case_warnings(r: &Resolved, o: &CaseOutcome) -> Vec<String> {
    let mut out = Vec::new();
    let c = &r.case;
    if o.saturated_periods as usize * 2 > c.periods {
        out.push(format!(
            "the command was clipped to the supply in {} of {} periods: the motors cannot follow this \
             path, and the errors measure the saturation. Raise motor.vmax, change motor.gear_ratio, or slow the \
             trajectory.",
            o.saturated_periods, c.periods
        ));
    }
    if crate::params::undersampled(c) {
        out.push(format!(
            "trajectory.omega = {} rad/s is above pi/T = {:.4} rad/s: the controller samples the path \
             too coarsely to follow it, so these figures describe aliasing, not tracking. Shorten control.period \
             or lower the frequency.",
            c.trajectory.omega().unwrap_or(f64::NAN),
            std::f64::consts::PI / c.control.period
        ));
    }
    if let Some(a) = o
        .prediction_amplification
        .filter(|a| *a > armsweep_core::AMPLIFYING)
    {
        out.push(format!(
            "prediction_amplification = {a:.3}: the RK4 prediction (T2 = {} s) amplifies the controller's \
             fastest linearised mode instead of damping it, so the errors may measure the predictor rather than \
             the arm. A smaller control.prediction_step or control.prediction_method = \"linear\" avoids it \
             (docs/model.md section 6).",
            c.control.prediction_step
        ));
    }
    out.extend(limit_warnings(r));
    out
}

/// How far past a limit, relative to the range (or the velocity limit), a
/// desired path must go to be warned of: rounding is not.
const LIMIT_TOLERANCE: f64 = 1e-9;

/// Where the desired path alone leaves a joint's limits (a URDF arm's
/// `<limit>`; the case runs regardless, measured by its
/// `position_limit_ratio_jN` and `velocity_limit_ratio_jN`): per joint, the
/// limit passed, how far the path goes, and what to change.
pub fn limit_warnings(r: &Resolved) -> Vec<String> {
    let c = &r.case;
    if c.joint_limits.is_empty() {
        return Vec::new();
    }
    use armsweep_core::{rounded, shown, Trajectory};
    let (position_fix, velocity_fix) = match &c.trajectory {
        Trajectory::Sinusoid(_) => (
            "move trajectory.centre, or lower the swing trajectory.velocity_amplitude / trajectory.omega",
            "lower trajectory.velocity_amplitude",
        ),
        Trajectory::Joint(_) => (
            "keep trajectory.start and trajectory.target within the range",
            "lengthen trajectory.move_time",
        ),
        Trajectory::Tip(_) => (
            "choose a tip target (trajectory.tip_radius, trajectory.tip_angle, trajectory.elbow) the joints reach within their limits",
            "lengthen trajectory.move_time",
        ),
    };
    let mut out = Vec::new();
    let extent = armsweep_core::desired_extent(c);
    for (j, e) in extent.iter().enumerate() {
        let lim = c.joint_limit(j);
        let name = r.joint_names.get(j).map_or("?", String::as_str);
        let column = j + 1;
        if lim.has_position() {
            // Beyond rounding: a path that ends on a limit touches it.
            let tolerance = LIMIT_TOLERANCE * (lim.upper - lim.lower);
            for (side, reached, limit, beyond) in [
                (
                    "upper",
                    e.highest,
                    lim.upper,
                    e.highest > lim.upper + tolerance,
                ),
                (
                    "lower",
                    e.lowest,
                    lim.lower,
                    e.lowest < lim.lower - tolerance,
                ),
            ] {
                if beyond {
                    out.push(format!(
                        "{name} (j{column}): the desired path reaches {} rad, beyond its {side} limit {} rad \
                         (range [{}, {}] rad, desired position_limit_ratio_j{column} = {}): {position_fix}.",
                        rounded(reached),
                        shown(limit),
                        shown(lim.lower),
                        shown(lim.upper),
                        rounded(e.position_ratio(&lim)),
                    ));
                }
            }
        }
        if lim.has_velocity() && e.peak_speed > lim.velocity * (1.0 + LIMIT_TOLERANCE) {
            out.push(format!(
                "{name} (j{column}): the desired path reaches {} rad/s, beyond its velocity limit {} rad/s \
                 (desired velocity_limit_ratio_j{column} = {}): {velocity_fix}.",
                rounded(e.peak_speed),
                shown(lim.velocity),
                rounded(e.velocity_ratio(&lim)),
            ));
        }
    }
    out
}

/// The figures, then every resolved parameter and the resolution notes.
pub fn case_json(r: &Resolved, o: &CaseOutcome) -> Json {
    let list = |v: &[f64]| Json::Array(v.iter().map(|x| num(*x)).collect());
    let optional = |x: Option<f64>| x.map_or(Json::Null, num);
    let mut obj = Map::new();
    obj.insert("status".into(), json!(o.status.as_str()));
    obj.insert("warnings".into(), json!(case_warnings(r, o)));
    obj.insert("failure".into(), json!(o.failure.map(|f| f.as_str())));
    obj.insert("joints".into(), json!(r.joint_names));
    // Null what does not exist (docs/cli.md, `simulate --json`).
    obj.insert(
        "message".into(),
        if o.message.is_empty() {
            Json::Null
        } else {
            json!(o.message)
        },
    );
    obj.insert("msqerr1".into(), num(o.msqerr1));
    obj.insert("msqerr2".into(), num(o.msqerr2));
    obj.insert("max_position_error".into(), num(o.max_position_error));
    obj.insert("final_tip_error".into(), optional(o.final_tip_error));
    obj.insert(
        "final_position_error".into(),
        optional(o.final_position_error),
    );
    // The peak command is a voltage with DC motors, a torque with ideal
    // actuators: one key each, null for the other.
    let ideal = matches!(r.case.plant.actuation(), armsweep_core::Actuation::Ideal);
    let only = |yes: bool, v: &[f64]| if yes { list(v) } else { Json::Null };
    obj.insert("peak_voltage".into(), only(!ideal, &o.peak_command));
    obj.insert("peak_torque".into(), only(ideal, &o.peak_command));
    // Armature currents [A]: null for ideal actuators.
    let currents = |v: &[f64]| if v.is_empty() { Json::Null } else { list(v) };
    obj.insert("rms_current".into(), currents(&o.rms_current));
    obj.insert("peak_current".into(), currents(&o.peak_current));
    // The thermal check's duty cycle: the simulated time, the last
    // sample's current and the rms over the cycle (params/cycle.rs).
    let times = crate::params::CycleTimes::of_values(&r.values);
    obj.insert("final_current".into(), currents(&o.final_current));
    obj.insert(
        "rms_current_cycle".into(),
        currents(&crate::params::rms_current_cycle(o, times)),
    );
    obj.insert(
        "simulated_time".into(),
        times.map_or(Json::Null, |t| num(t.simulated)),
    );
    // The motion against the joints' limits: null for an arm without any.
    let limits = |v: &[f64]| if v.is_empty() { Json::Null } else { list(v) };
    obj.insert(
        "position_limit_ratio".into(),
        limits(&o.position_limit_ratio),
    );
    obj.insert(
        "velocity_limit_ratio".into(),
        limits(&o.velocity_limit_ratio),
    );
    obj.insert("saturated_periods".into(), json!(o.saturated_periods));
    obj.insert("periods".into(), json!(r.case.periods));
    obj.insert(
        "prediction_amplification".into(),
        optional(o.prediction_amplification),
    );
    obj.insert(
        "bandwidth_electrical".into(),
        only(!ideal, &o.bandwidth_electrical),
    );
    obj.insert(
        "bandwidth_no_load".into(),
        only(!ideal, &o.bandwidth_no_load),
    );
    obj.insert("bandwidth_loaded".into(), only(!ideal, &o.bandwidth_loaded));
    let params: Map<String, Json> = r
        .values
        .iter()
        .map(|(k, v)| {
            (
                k.to_string(),
                serde_json::to_value(v).expect("plain values"),
            )
        })
        .collect();
    obj.insert("parameters".into(), Json::Object(params));
    obj.insert("notes".into(), json!(r.notes));
    obj.insert("motors".into(), json!(crate::view::motors::motor_lines(r)));
    Json::Object(obj)
}

/// The trace as `{column: [values…]}` (non-finite values as null), with
/// the link lengths of a planar arm under `links` [m].
pub fn trace_json(trace: &Trace, planar_lengths: Option<&[f64]>) -> Json {
    let mut columns = Map::new();
    for name in trace.names() {
        let values = trace.column(name).expect("listed column");
        columns.insert(
            name.clone(),
            Json::Array(values.iter().map(|x| num(*x)).collect()),
        );
    }
    json!({ "columns": columns, "links": planar_lengths })
}
