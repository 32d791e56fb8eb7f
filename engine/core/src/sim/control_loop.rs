//! The control loop, period by period: sample, predict, command, integrate
//! the plant by RK4 at T1, accumulate the errors; lanes that fail or diverge
//! leave the batch alone.

use super::dispatch::KernelIsa;
use super::evaluate::{Eval, Rhs};
use super::periods::Periods;
use super::{bandwidths, TraceSink, Workspace, CANCELLED, DIVERGENCE_LIMIT};
use crate::design::schedule::{DesignError, Schedule};
use crate::model::case::{CaseModel, PredictionMethod, Strategy};
use crate::model::dyn_model::Actuation;
use crate::num::{Lane, MASK_LANES};
use crate::sim::metrics::{CaseOutcome, ErrorAccumulator, FailureKind, Status};
use crate::MAX_DOF;

#[derive(Clone, Debug)]
pub(super) struct Failure {
    kind: FailureKind,
    message: String,
}

/// Lanes with a state element beyond [`DIVERGENCE_LIMIT`] (or not a number).
#[inline(always)]
pub(super) fn diverged<T: Lane>(x: &[T]) -> u32 {
    let mut m = 0;
    for v in x {
        m |= v.beyond(DIVERGENCE_LIMIT);
    }
    m
}

#[inline(always)]
pub(super) fn simulate_with<T: Lane, P: Periods, I: KernelIsa>(
    cases: &[&CaseModel],
    periods: &mut P,
    per_lane: Option<&[&Schedule]>,
    ws: &mut Workspace<T>,
    mut trace: Option<&mut dyn TraceSink>,
    amplification: impl Fn(&P, usize) -> Option<f64>,
) -> Vec<CaseOutcome> {
    let case = cases[0];
    let n = case.dof();
    assert!(ws.n >= n, "workspace for {} joints used for {}", ws.n, n);
    let mut tallies = Tallies::<T> {
        errors: ErrorAccumulator::default(),
        saturated: [0; MASK_LANES],
        failures: [const { None }; MASK_LANES],
    };
    ws.peak[..n].iter_mut().for_each(|p| *p = T::zero());
    run::<T, P, I>(cases, periods, per_lane, ws, &mut tallies, &mut trace);
    let Tallies {
        errors,
        saturated,
        failures,
    } = tallies;
    cases
        .iter()
        .enumerate()
        .map(|(l, c)| {
            let amplification = amplification(periods, l);
            let (electrical, no_load, loaded) = bandwidths(c);
            let lane_errors = errors.lane(l);
            let (failure, message, m1, m2, maxe) = match &failures[l] {
                None => (
                    None,
                    String::new(),
                    lane_errors.msqerr1(),
                    lane_errors.msqerr2(),
                    lane_errors.max_position_error,
                ),
                Some(f) => (
                    Some(f.kind),
                    f.message.clone(),
                    f64::NAN,
                    f64::NAN,
                    f64::NAN,
                ),
            };
            let (final_tip_error, final_position_error) = if failures[l].is_none() {
                let mut q = [0.0; MAX_DOF];
                for j in 0..n {
                    q[j] = ws.plant_state[j].lane(l) * ws.samples.inv_scale[j].lane(l);
                }
                c.trajectory.final_errors(&q[..n])
            } else {
                c.trajectory.failed_final_errors()
            };
            // DC motors: each joint's armature current over the samples.
            let dc = matches!(c.plant.actuation(), Actuation::DcMotor(_));
            let (rms_current, peak_current, final_current) = match (dc, failure) {
                (false, _) => (Vec::new(), Vec::new(), Vec::new()),
                (true, None) => (
                    (0..n).map(|j| lane_errors.rms_current(j)).collect(),
                    lane_errors.peak_current[..n].to_vec(),
                    lane_errors.final_current[..n].to_vec(),
                ),
                (true, Some(_)) => (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]),
            };
            // The joints' limits against the desired and the actual motion.
            let (position_limit_ratio, velocity_limit_ratio) = if c.joint_limits.is_empty() {
                (Vec::new(), Vec::new())
            } else if failure.is_some() {
                (vec![f64::NAN; n], vec![f64::NAN; n])
            } else {
                (0..n)
                    .map(|j| {
                        let (e, lim) = (lane_errors.extent(j), c.joint_limit(j));
                        (e.position_ratio(&lim), e.velocity_ratio(&lim))
                    })
                    .unzip()
            };
            CaseOutcome {
                rms_current,
                peak_current,
                final_current,
                prediction_amplification: amplification,
                status: failure.map_or(Status::Ok, FailureKind::status),
                failure,
                message,
                msqerr1: m1,
                msqerr2: m2,
                max_position_error: maxe,
                final_tip_error,
                final_position_error,
                peak_command: ws.peak[..n].iter().map(|p| p.lane(l)).collect(),
                saturated_periods: saturated[l],
                position_limit_ratio,
                velocity_limit_ratio,
                bandwidth_electrical: electrical,
                bandwidth_no_load: no_load,
                bandwidth_loaded: loaded,
            }
        })
        .collect()
}

/// Computes the command for period `k` from `state` on every lane, records
/// its peak on the live lanes and clips it into `applied`; returns the lanes
/// clipped.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // the loop's buffers, passed apart to be borrowed apart
pub(super) fn command_for<T: Lane>(
    schedule: &Schedule,
    per_lane: Option<&[&Schedule]>,
    limit: Option<&[T]>,
    k: usize,
    state: &[T],
    command: &mut [T],
    applied: &mut [T],
    peak: &mut [T],
    live: u32,
) -> u32 {
    match per_lane {
        None => schedule.command(k, state, command),
        Some(schedules) => each_lane(schedules, state, command, |s, x, u| s.command(k, x, u)),
    }
    let mut clipped = 0;
    for j in 0..command.len() {
        let c = command[j];
        let mut p = peak[j].max(c.abs());
        if live != full_mask::<T>() {
            for l in 0..T::WIDTH {
                if live & (1 << l) == 0 {
                    p.set_lane(l, peak[j].lane(l));
                }
            }
        }
        peak[j] = p;
        applied[j] = match limit {
            Some(v) => {
                let (a, m) = c.clip(v[j]);
                clipped |= m;
                a
            }
            None => c,
        };
    }
    clipped & live
}

/// `f(schedule_l, x_l, out_l)` for every lane `l` on plain `f64`s: the
/// scalar operations of a case alone, lane by lane (batches whose lanes
/// follow different schedules).
#[inline(always)]
pub(super) fn each_lane<T: Lane>(
    schedules: &[&Schedule],
    x: &[T],
    out: &mut [T],
    f: impl Fn(&Schedule, &[f64], &mut [f64]),
) {
    let (nx, nu) = (x.len(), out.len());
    for l in 0..T::WIDTH {
        let (mut xl, mut ol) = ([0.0; 3 * MAX_DOF], [0.0; 2 * MAX_DOF]);
        for i in 0..nx {
            xl[i] = x[i].lane(l);
        }
        f(
            schedules[l.min(schedules.len() - 1)],
            &xl[..nx],
            &mut ol[..nu],
        );
        for i in 0..nu {
            out[i].set_lane(l, ol[i]);
        }
    }
}

/// The linear prediction `Φ_k X + Γ_k u + d_k` on every lane.
#[inline(always)]
pub(super) fn predict_linear<T: Lane>(
    schedule: &Schedule,
    per_lane: Option<&[&Schedule]>,
    k: usize,
    measured: &[T],
    applied: &[T],
    predicted: &mut [T],
) {
    match per_lane {
        None => schedule.predict_linear(k, measured, applied, predicted),
        Some(schedules) => {
            let (nx, n) = (measured.len(), applied.len());
            for l in 0..T::WIDTH {
                let (mut xl, mut ul, mut pl) =
                    ([0.0; 2 * MAX_DOF], [0.0; MAX_DOF], [0.0; 2 * MAX_DOF]);
                for i in 0..nx {
                    xl[i] = measured[i].lane(l);
                }
                for i in 0..n {
                    ul[i] = applied[i].lane(l);
                }
                schedules[l.min(schedules.len() - 1)].predict_linear(
                    k,
                    &xl[..nx],
                    &ul[..n],
                    &mut pl[..nx],
                );
                for i in 0..nx {
                    predicted[i].set_lane(l, pl[i]);
                }
            }
        }
    }
}

#[inline(always)]
pub(super) fn full_mask<T: Lane>() -> u32 {
    if T::WIDTH >= MASK_LANES {
        u32::MAX
    } else {
        (1u32 << T::WIDTH) - 1
    }
}

/// Records `failure` for the live lanes in `lanes` and takes them out of `live`.
pub(super) fn fail(
    failures: &mut [Option<Failure>],
    live: &mut u32,
    lanes: u32,
    kind: FailureKind,
    message: impl Fn() -> String,
) {
    let lanes = lanes & *live;
    if lanes == 0 {
        return;
    }
    let message = message();
    for (l, f) in failures.iter_mut().enumerate().take(MASK_LANES) {
        if lanes & (1 << l) != 0 {
            *f = Some(Failure {
                kind,
                message: message.clone(),
            });
        }
    }
    *live &= !lanes;
}

/// Why the loop stopped before its last period.
enum Halt {
    /// The shared schedule could not be designed for a period: every live
    /// lane fails with this error.
    Design(DesignError),
    /// The trace's consumer went away: every live lane is cancelled.
    Cancelled,
    /// Every lane has failed already.
    NoneLive,
}

impl From<DesignError> for Halt {
    fn from(e: DesignError) -> Self {
        Halt::Design(e)
    }
}

/// The one simulation loop: a single case when `T = f64`, a batch of cases
/// sharing one schedule, one per lane, when `T` is [`Lanes`]. Lanes past
/// `cases.len()` repeat the last case and are never reported.
#[inline(always)]
pub(super) fn run<T: Lane, P: Periods, I: KernelIsa>(
    cases: &[&CaseModel],
    periods: &mut P,
    per_lane: Option<&[&Schedule]>,
    ws: &mut Workspace<T>,
    tallies: &mut Tallies<T>,
    trace: &mut Option<&mut dyn TraceSink>,
) {
    let mut live: u32 = full_mask::<T>() & ((1u64 << cases.len()) - 1) as u32;
    let halt = run_periods::<T, P, I>(cases, periods, per_lane, ws, tallies, trace, &mut live);
    let (kind, message) = match halt {
        Ok(()) | Err(Halt::NoneLive) => return,
        // A design failure is the whole batch's: every lane shares the schedule.
        Err(Halt::Design(e)) => (FailureKind::from(&e), e.to_string()),
        Err(Halt::Cancelled) => (FailureKind::Cancelled, CANCELLED.to_string()),
    };
    let all = live;
    fail(&mut tallies.failures, &mut live, all, kind, || {
        message.clone()
    });
}

/// [`run`]'s periods, from the initial state to the last period or the
/// first [`Halt`]; `live` holds the lanes still running.
#[inline(always)]
fn run_periods<T: Lane, P: Periods, I: KernelIsa>(
    cases: &[&CaseModel],
    periods: &mut P,
    per_lane: Option<&[&Schedule]>,
    ws: &mut Workspace<T>,
    tallies: &mut Tallies<T>,
    trace: &mut Option<&mut dyn TraceSink>,
    live: &mut u32,
) -> Result<(), Halt> {
    let Tallies {
        errors,
        saturated,
        failures,
    } = tallies;
    let case = cases[0];
    let lane_case = |l: usize| cases[l.min(cases.len() - 1)];
    let n = case.dof();
    let nx = 2 * n;
    let h = case.step;
    let sx = case.plant_state_len();
    let inductance = case.plant_inductance;
    let (mut plants, mut controllers) = ([&case.plant; MASK_LANES], [&case.controller; MASK_LANES]);
    for (l, c) in cases.iter().enumerate() {
        (plants[l], controllers[l]) = (&c.plant, &c.controller);
    }
    let (plants, controllers) = (&plants[..cases.len()], &controllers[..cases.len()]);
    let plant = Eval::<T>::of(plants, inductance);
    let controller = Eval::<T>::of(controllers, false);
    let mut limit = [T::zero(); MAX_DOF];
    let has_limit = case.controller.limit(0).is_some();
    for (j, lim) in limit.iter_mut().enumerate().take(n) {
        *lim = T::gather(|l| lane_case(l).controller.limit(j).unwrap_or(f64::INFINITY));
    }
    let limit = has_limit.then_some(&limit[..n]);
    let Workspace {
        plant_state,
        measured,
        predicted,
        command,
        applied,
        peak,
        plant_rk,
        predict_rk,
        samples,
        ..
    } = ws;
    let x = &mut plant_state[..sx];
    let (measured, predicted) = (&mut measured[..nx], &mut predicted[..nx]);
    let (command, applied, peak) = (&mut command[..n], &mut applied[..n], &mut peak[..n]);

    // X(0) = X_d(0); with inductance, ia(0) = (ea0 - Kb thd_m(0)) / Ra.
    // (desired_state's products `s q_d`, with each lane's plant scale s.)
    let (mut q0, mut qd0, mut qdd0) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
    case.trajectory
        .eval(0.0, &mut q0[..n], &mut qd0[..n], &mut qdd0[..n]);
    samples.currents = matches!(case.plant.actuation(), Actuation::DcMotor(_));
    samples.inductance = inductance;
    for j in 0..n {
        samples.inv_scale[j] = T::gather(|l| 1.0 / lane_case(l).plant.scale(j));
        samples.kb[j] = T::gather(|l| lane_case(l).plant_motors()[j].kb);
        samples.ra[j] = T::gather(|l| lane_case(l).plant_motors()[j].ra);
        x[j] = T::gather(|l| lane_case(l).plant.scale(j) * q0[j]);
        x[n + j] = T::gather(|l| lane_case(l).plant.scale(j) * qd0[j]);
    }
    if inductance {
        let shared_u0 = periods.at(0)?;
        for j in 0..n {
            x[nx + j] = T::gather(|l| {
                let u0 = match per_lane {
                    Some(s) => s[l.min(s.len() - 1)].u0_at_start[j],
                    None => shared_u0.u0_at_start[j],
                };
                let m = &lane_case(l).plant_motors()[j];
                (u0 - m.kb * x[n + j].lane(l)) / m.ra
            });
        }
    }
    measured.copy_from_slice(&x[..nx]);
    let clipped = command_for(
        periods.at(0)?,
        per_lane,
        limit,
        0,
        measured,
        command,
        applied,
        peak,
        *live,
    );
    count(saturated, clipped);
    sample(case, x, applied, 0.0, errors, trace, samples);

    for k in 0..case.periods {
        if trace.as_ref().is_some_and(|t| t.cancelled()) {
            return Err(Halt::Cancelled);
        }
        let last = k + 1 == case.periods;
        // Delay 1: during period k the controller computes u(k+1) from X(t_k).
        if !last {
            match case.control.strategy {
                Strategy::Predict => {
                    match case.control.prediction_method {
                        PredictionMethod::Rk4 => {
                            predicted.copy_from_slice(measured);
                            let h2 = case.control.prediction_step;
                            let mut bad = 0;
                            let mut rhs = Rhs {
                                eval: &controller,
                                models: controllers,
                                inductance: false,
                                u: applied,
                                isa: std::marker::PhantomData::<I>,
                            };
                            for _ in 0..case.prediction_steps {
                                bad |= predict_rk.step(predicted, h2, &mut rhs);
                            }
                            fail(
                                failures,
                                live,
                                bad,
                                FailureKind::PredictionSingularMass,
                                || {
                                    format!("the controller's mass matrix is not positive definite while predicting at t = {} s", k as f64 * case.control.period)
                                },
                            );
                        }
                        PredictionMethod::Linear => predict_linear(
                            periods.at(k)?,
                            per_lane,
                            k,
                            measured,
                            applied,
                            predicted,
                        ),
                    }
                    fail(
                        failures,
                        live,
                        diverged(predicted),
                        FailureKind::PredictionDiverged,
                        || {
                            format!(
                                "the controller's prediction diverged at t = {} s",
                                k as f64 * case.control.period
                            )
                        },
                    );
                }
                Strategy::Stale => predicted.copy_from_slice(measured),
                Strategy::NoDelay => {}
            }
        }
        // The plant runs period k under the held command.
        for i in 0..case.steps_per_period {
            let step_index = k * case.steps_per_period + i + 1;
            let t = step_index as f64 * h;
            let mut rhs = Rhs {
                eval: &plant,
                models: plants,
                inductance,
                u: applied,
                isa: std::marker::PhantomData::<I>,
            };
            let bad = plant_rk.step(x, h, &mut rhs);
            fail(failures, live, bad, FailureKind::PlantSingularMass, || {
                format!("the plant's mass matrix is not positive definite at t = {t} s")
            });
            fail(
                failures,
                live,
                diverged(x),
                FailureKind::PlantDiverged,
                || {
                    format!("the plant's state diverged (non-finite or beyond {DIVERGENCE_LIMIT:e}) at t = {t} s")
                },
            );
            if *live == 0 {
                return Err(Halt::NoneLive);
            }
            sample(case, x, applied, t, errors, trace, samples);
        }
        measured.copy_from_slice(&x[..nx]);
        if last {
            break;
        }
        let source: &[T] = match case.control.strategy {
            Strategy::NoDelay => measured,
            Strategy::Predict | Strategy::Stale => predicted,
        };
        let clipped = command_for(
            periods.at(k + 1)?,
            per_lane,
            limit,
            k + 1,
            source,
            command,
            applied,
            peak,
            *live,
        );
        count(saturated, clipped);
    }
    Ok(())
}

/// What the loop accumulates per lane: the error sums, the saturated
/// periods and the first failure.
pub(super) struct Tallies<T> {
    errors: ErrorAccumulator<T>,
    saturated: [u32; MASK_LANES],
    failures: [Option<Failure>; MASK_LANES],
}

#[inline(always)]
pub(super) fn count(saturated: &mut [u32; MASK_LANES], clipped: u32) {
    if clipped != 0 {
        for (l, s) in saturated.iter_mut().enumerate() {
            *s += (clipped >> l) & 1;
        }
    }
}

/// Scratch for [`sample`], preallocated in the [`Workspace`].
pub(super) struct SampleBuffers<T> {
    /// 1 / (joint → model scale) per joint.
    inv_scale: Vec<T>,
    /// Whether the plant has DC motors (whose armature currents are
    /// sampled), and whether the current is a state (with inductance).
    currents: bool,
    inductance: bool,
    /// The plant motors' Kb [V s/rad] and Ra [ohm] per joint.
    kb: Vec<T>,
    ra: Vec<T>,
    /// This sample's armature currents [A].
    current: Vec<T>,
    q: Vec<T>,
    qd: Vec<T>,
    dq: Vec<T>,
    dqd: Vec<T>,
}

impl<T: Lane> SampleBuffers<T> {
    pub(super) fn new(n: usize) -> Self {
        let z = || vec![T::zero(); n];
        SampleBuffers {
            inv_scale: z(),
            currents: false,
            inductance: false,
            kb: z(),
            ra: z(),
            current: z(),
            q: z(),
            qd: z(),
            dq: z(),
            dqd: z(),
        }
    }
}

/// Adds the tracking error at time `t` to the sums (and the trace, which
/// only a one-lane run has). The desired state is the batch's shared one.
#[inline(always)]
pub(super) fn sample<T: Lane>(
    case: &CaseModel,
    x: &[T],
    applied: &[T],
    t: f64,
    errors: &mut ErrorAccumulator<T>,
    trace: &mut Option<&mut dyn TraceSink>,
    b: &mut SampleBuffers<T>,
) {
    let n = case.dof();
    let (mut q_d, mut qd_d, mut qdd_d) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
    case.trajectory
        .eval(t, &mut q_d[..n], &mut qd_d[..n], &mut qdd_d[..n]);
    for j in 0..n {
        let inv = b.inv_scale[j];
        b.q[j] = x[j] * inv;
        b.qd[j] = x[n + j] * inv;
        b.dq[j] = b.q[j] - T::cst(q_d[j]);
        b.dqd[j] = b.qd[j] - T::cst(qd_d[j]);
    }
    errors.add(&b.dq[..n], &b.dqd[..n]);
    errors.add_extent(&b.q[..n], &b.qd[..n], &q_d[..n], &qd_d[..n]);
    if b.currents {
        // The armature current: the state with inductance, otherwise
        // (ea − Kb thd_m) / Ra under the applied voltage (docs/model.md,
        // section 9).
        for j in 0..n {
            b.current[j] = if b.inductance {
                x[2 * n + j]
            } else {
                (applied[j] - b.kb[j] * x[n + j]) / b.ra[j]
            };
        }
        errors.add_currents(&b.current[..n]);
    }
    if let Some(sink) = trace.as_deref_mut() {
        assert_eq!(T::WIDTH, 1, "traces are of single cases");
        let lane0 = |v: &[T]| -> [f64; MAX_DOF] {
            std::array::from_fn(|j| v.get(j).map_or(0.0, |x| x.lane(0)))
        };
        if b.currents {
            sink.record_current(&lane0(&b.current[..n])[..n]);
        }
        let (q, qd, u) = (lane0(&b.q[..n]), lane0(&b.qd[..n]), lane0(&applied[..n]));
        sink.record(t, &q[..n], &qd[..n], &q_d[..n], &qd_d[..n], &u[..n]);
    }
}
