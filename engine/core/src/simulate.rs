//! One case's closed-loop simulation (docs/model.md sections 6, 7, 9): the plant
//! integrated by RK4 at T1 under a zero-order-held command, the controller
//! acting once per period T from the design [`Schedule`].
//!
//! Pinocchio's split: the [`CaseModel`] and [`Schedule`] are read-only; all
//! mutable state lives in a per-thread [`Workspace`]. The per-period and
//! per-step loops allocate nothing.

use crate::actuator::Motor;
use crate::case::{CaseModel, PredictionMethod, Strategy};
use crate::dynamics::crba;
use crate::dynamics::MAX_DOF;
use crate::integrate::Rk4;
use crate::metrics::{CaseOutcome, ErrorAccumulator, Status};
use crate::model::SingularMass;
use crate::schedule::{design, desired_state, DesignError, DesignWorkspace, Schedule};

/// Cases with more control periods than this are simulated with their
/// controller designed window by window ([`simulate_long`]): per-case memory
/// then stays bounded whatever the case's length.
pub const LONG_CASE_PERIODS: usize = 8192;

/// Periods per window of a long case.
const WINDOW_PERIODS: usize = 1024;

/// Where the simulation finds period k's control law.
trait Periods {
    /// The schedule holding period `k` (the case's index).
    fn at(&mut self, k: usize) -> Result<&Schedule, DesignError>;
}

/// A whole designed schedule (shared, usually from the cache).
struct Whole<'a>(&'a Schedule);

impl Periods for Whole<'_> {
    #[inline(always)]
    fn at(&mut self, _k: usize) -> Result<&Schedule, DesignError> {
        Ok(self.0)
    }
}

/// Windows of a long case's schedule, designed as the simulation reaches
/// them; tracks the largest RK4 growth for `prediction_amplification`.
struct Windows<'a> {
    case: &'a CaseModel,
    design: &'a mut DesignWorkspace,
    window: Schedule,
    designed: bool,
    growth: f64,
}

impl Periods for Windows<'_> {
    fn at(&mut self, k: usize) -> Result<&Schedule, DesignError> {
        if !self.designed || !self.window.holds(k) {
            let first = k / WINDOW_PERIODS * WINDOW_PERIODS;
            let len = WINDOW_PERIODS.min(self.case.periods - first);
            self.window.move_to(first, len);
            design(self.case, self.design, &mut self.window)?;
            self.designed = true;
            if self.case.predicts_with_rk4() {
                let g = self
                    .window
                    .largest_rk4_growth(self.case.control.prediction_step, self.case.periods - 1);
                self.growth = if g.is_nan() || self.growth.is_nan() {
                    f64::NAN
                } else {
                    self.growth.max(g)
                };
            }
        }
        Ok(&self.window)
    }
}

/// A state element beyond this magnitude counts as diverged.
pub const DIVERGENCE_LIMIT: f64 = 1e8;

/// Receives the time series of a traced case, one call per integration sample.
pub trait TraceSink {
    /// `t` [s]; joint-space `q`, `qd` (actual) and `q_d`, `qd_d` (desired);
    /// `u` the applied (clipped) command.
    fn record(&mut self, t: f64, q: &[f64], qd: &[f64], q_d: &[f64], qd_d: &[f64], u: &[f64]);
}

/// Per-thread mutable buffers for [`simulate`].
pub struct Workspace {
    n: usize,
    plant_state: Vec<f64>,
    measured: Vec<f64>,
    predicted: Vec<f64>,
    command: Vec<f64>,
    applied: Vec<f64>,
    peak: Vec<f64>,
    plant_rk: Rk4,
    predict_rk: Rk4,
    samples: SampleBuffers,
}

impl Workspace {
    /// Buffers for cases of up to `n` joints.
    pub fn new(n: usize) -> Self {
        Workspace {
            n,
            plant_state: vec![0.0; 3 * n],
            measured: vec![0.0; 2 * n],
            predicted: vec![0.0; 2 * n],
            command: vec![0.0; n],
            applied: vec![0.0; n],
            peak: vec![0.0; n],
            plant_rk: Rk4::new(3 * n),
            predict_rk: Rk4::new(2 * n),
            samples: SampleBuffers::new(n),
        }
    }
}

struct Failure {
    status: Status,
    message: String,
}

fn diverged(x: &[f64]) -> bool {
    x.iter().any(|v| !(v.abs() <= DIVERGENCE_LIMIT))
}

/// Simulates `case` with the designed `schedule`; returns its figures.
pub fn simulate(
    case: &CaseModel,
    schedule: &Schedule,
    ws: &mut Workspace,
    trace: Option<&mut dyn TraceSink>,
) -> CaseOutcome {
    let amplification = prediction_amplification(case, schedule);
    simulate_with(case, &mut Whole(schedule), ws, trace, |_| amplification)
}

/// Simulates a case of any length, designing its controller window by window
/// as the simulation reaches each (1,024 periods at a time), so memory does
/// not grow with the case. The figures are identical to [`simulate`] with the
/// whole schedule: a period's design depends on that period alone.
pub fn simulate_long(
    case: &CaseModel,
    dws: &mut DesignWorkspace,
    ws: &mut Workspace,
    trace: Option<&mut dyn TraceSink>,
) -> CaseOutcome {
    let mut windows = Windows {
        case,
        design: dws,
        window: Schedule::window(case, 0, WINDOW_PERIODS.min(case.periods)),
        designed: false,
        growth: 0.0,
    };
    let steps = case.prediction_steps as i32;
    simulate_with(case, &mut windows, ws, trace, |w: &Windows| {
        (w.case.predicts_with_rk4() && w.case.periods >= 2).then(|| w.growth.powi(steps))
    })
}

fn simulate_with<P: Periods>(
    case: &CaseModel,
    periods: &mut P,
    ws: &mut Workspace,
    mut trace: Option<&mut dyn TraceSink>,
    amplification: impl FnOnce(&P) -> Option<f64>,
) -> CaseOutcome {
    let n = case.dof();
    assert!(ws.n >= n, "workspace for {} joints used for {}", ws.n, n);
    let mut errors = ErrorAccumulator::default();
    let mut saturated = 0u32;
    ws.peak[..n].iter_mut().for_each(|p| *p = 0.0);
    let result = run(case, periods, ws, &mut errors, &mut saturated, &mut trace);
    let (status, message, m1, m2, maxe) = match &result {
        Ok(()) => (
            Status::Ok,
            String::new(),
            errors.msqerr1(),
            errors.msqerr2(),
            errors.max_position_error,
        ),
        Err(f) => (f.status, f.message.clone(), f64::NAN, f64::NAN, f64::NAN),
    };
    let (final_tip_error, final_position_error) = if result.is_ok() {
        let mut q = [0.0; MAX_DOF];
        for j in 0..n {
            q[j] = ws.plant_state[j] * ws.samples.inv_scale[j];
        }
        case.trajectory.final_errors(&q[..n])
    } else {
        case.trajectory.failed_final_errors()
    };
    let (electrical, no_load, loaded) = bandwidths(case);
    CaseOutcome {
        prediction_amplification: amplification(periods),
        status,
        message,
        msqerr1: m1,
        msqerr2: m2,
        max_position_error: maxe,
        final_tip_error,
        final_position_error,
        peak_command: ws.peak[..n].to_vec(),
        saturated_periods: saturated,
        bandwidth_electrical: electrical,
        bandwidth_no_load: no_load,
        bandwidth_loaded: loaded,
    }
}

/// The case's `prediction_amplification` (docs/model.md section 6): the
/// growth of the controller's fastest linearised mode over one RK4 prediction
/// of T = steps·T2; `None` unless the controller predicts with RK4.
pub fn prediction_amplification(case: &CaseModel, schedule: &Schedule) -> Option<f64> {
    if !case.predicts_with_rk4() {
        return None;
    }
    schedule.prediction_amplification(case.control.prediction_step, case.prediction_steps)
}

/// The three bandwidths of docs/model.md section 2, per joint, of the configured
/// motors (`loaded` uses the controller's `M(q_ref)`, `q_ref` the trajectory's
/// [`crate::Trajectory::reference_pose`]).
pub fn bandwidths(case: &CaseModel) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = case.dof();
    let mut m = [0.0; MAX_DOF * MAX_DOF];
    crba(
        case.controller.chain(),
        case.trajectory.reference_pose(),
        &mut m[..n * n],
    );
    let motors: &[Motor] = &case.motors;
    (
        motors.iter().map(Motor::bandwidth_electrical).collect(),
        motors.iter().map(Motor::bandwidth_no_load).collect(),
        motors
            .iter()
            .enumerate()
            .map(|(j, mo)| mo.bandwidth_loaded(m[j * n + j]))
            .collect(),
    )
}

/// Computes the command for period `k` from `state`, records its peak and
/// clips it into `applied`; returns whether any joint was clipped.
fn command_for(
    case: &CaseModel,
    schedule: &Schedule,
    k: usize,
    state: &[f64],
    command: &mut [f64],
    applied: &mut [f64],
    peak: &mut [f64],
) -> bool {
    schedule.command(k, state, command);
    let mut clipped = false;
    for j in 0..command.len() {
        let c = command[j];
        peak[j] = peak[j].max(c.abs());
        applied[j] = match case.controller.limit(j) {
            Some(v) if c > v => {
                clipped = true;
                v
            }
            Some(v) if c < -v => {
                clipped = true;
                -v
            }
            _ => c,
        };
    }
    clipped
}

fn run<P: Periods>(
    case: &CaseModel,
    periods: &mut P,
    ws: &mut Workspace,
    errors: &mut ErrorAccumulator,
    saturated: &mut u32,
    trace: &mut Option<&mut dyn TraceSink>,
) -> Result<(), Failure> {
    let n = case.dof();
    let nx = 2 * n;
    let plant = &case.plant;
    let controller = &case.controller;
    let h = case.step;
    let sx = case.plant_state_len();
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
    let mut acc = [0.0; MAX_DOF];
    desired_state(plant, &case.trajectory, 0.0, &mut x[..nx], &mut acc[..n]);
    let designed = |e: DesignError| Failure {
        status: Status::Error,
        message: e.to_string(),
    };
    if case.plant_inductance {
        let motors = &case.plant_motors();
        let u0 = &periods.at(0).map_err(designed)?.u0_at_start;
        for j in 0..n {
            x[nx + j] = (u0[j] - motors[j].kb * x[n + j]) / motors[j].ra;
        }
    }
    measured.copy_from_slice(&x[..nx]);
    if command_for(
        case,
        periods.at(0).map_err(designed)?,
        0,
        measured,
        command,
        applied,
        peak,
    ) {
        *saturated += 1;
    }
    for j in 0..n {
        samples.inv_scale[j] = 1.0 / case.plant.scale(j);
    }
    sample(case, x, applied, 0.0, errors, trace, samples);

    let singular = |t: f64| Failure {
        status: Status::Error,
        message: format!("the plant's mass matrix is not positive definite at t = {t} s"),
    };
    for k in 0..case.periods {
        let last = k + 1 == case.periods;
        // Delay 1: during period k the controller computes u(k+1) from X(t_k).
        if !last {
            match case.control.strategy {
                Strategy::Predict => {
                    match case.control.prediction_method {
                        PredictionMethod::Rk4 => {
                            predicted.copy_from_slice(measured);
                            let h2 = case.control.prediction_step;
                            for _ in 0..case.prediction_steps {
                                predict_rk
                                    .step(predicted, h2, |s, d| controller.forward(s, applied, d))
                                    .map_err(|_: SingularMass| Failure { status: Status::Error, message: format!("the controller's mass matrix is not positive definite while predicting at t = {} s", k as f64 * case.control.period) })?;
                            }
                        }
                        PredictionMethod::Linear => periods
                            .at(k)
                            .map_err(designed)?
                            .predict_linear(k, measured, applied, predicted),
                    }
                    if diverged(predicted) {
                        return Err(Failure {
                            status: Status::Diverged,
                            message: format!(
                                "the controller's prediction diverged at t = {} s",
                                k as f64 * case.control.period
                            ),
                        });
                    }
                }
                Strategy::Stale => predicted.copy_from_slice(measured),
                Strategy::NoDelay => {}
            }
        }
        // The plant runs period k under the held command.
        for i in 0..case.steps_per_period {
            let step_index = k * case.steps_per_period + i + 1;
            let t = step_index as f64 * h;
            let r = if case.plant_inductance {
                plant_rk.step(x, h, |s, d| plant.forward_with_current(s, applied, d))
            } else {
                plant_rk.step(x, h, |s, d| plant.forward(s, applied, d))
            };
            r.map_err(|_| singular(t))?;
            if diverged(x) {
                return Err(Failure { status: Status::Diverged, message: format!("the plant's state diverged (non-finite or beyond {DIVERGENCE_LIMIT:e}) at t = {t} s") });
            }
            sample(case, x, applied, t, errors, trace, samples);
        }
        measured.copy_from_slice(&x[..nx]);
        if last {
            break;
        }
        let source: &[f64] = match case.control.strategy {
            Strategy::NoDelay => measured,
            Strategy::Predict | Strategy::Stale => predicted,
        };
        if command_for(
            case,
            periods.at(k + 1).map_err(designed)?,
            k + 1,
            source,
            command,
            applied,
            peak,
        ) {
            *saturated += 1;
        }
    }
    Ok(())
}

/// Scratch for [`sample`], preallocated in the [`Workspace`].
struct SampleBuffers {
    /// 1 / (joint → model scale) per joint.
    inv_scale: Vec<f64>,
    q_d: Vec<f64>,
    qd_d: Vec<f64>,
    qdd_d: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    dq: Vec<f64>,
    dqd: Vec<f64>,
}

impl SampleBuffers {
    fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        SampleBuffers {
            inv_scale: z(),
            q_d: z(),
            qd_d: z(),
            qdd_d: z(),
            q: z(),
            qd: z(),
            dq: z(),
            dqd: z(),
        }
    }
}

/// Adds the tracking error at time `t` to the sums (and the trace).
#[inline]
fn sample(
    case: &CaseModel,
    x: &[f64],
    applied: &[f64],
    t: f64,
    errors: &mut ErrorAccumulator,
    trace: &mut Option<&mut dyn TraceSink>,
    b: &mut SampleBuffers,
) {
    let n = case.dof();
    case.trajectory
        .eval(t, &mut b.q_d[..n], &mut b.qd_d[..n], &mut b.qdd_d[..n]);
    for j in 0..n {
        let inv = b.inv_scale[j];
        b.q[j] = x[j] * inv;
        b.qd[j] = x[n + j] * inv;
        b.dq[j] = b.q[j] - b.q_d[j];
        b.dqd[j] = b.qd[j] - b.qd_d[j];
    }
    errors.add(&b.dq[..n], &b.dqd[..n]);
    if let Some(sink) = trace.as_deref_mut() {
        sink.record(t, &b.q[..n], &b.qd[..n], &b.q_d[..n], &b.qd_d[..n], applied);
    }
}

/// The outcome of a case whose controller could not be designed.
pub fn design_failure(case: &CaseModel, message: String) -> CaseOutcome {
    let (electrical, no_load, loaded) = bandwidths(case);
    CaseOutcome {
        peak_command: vec![f64::NAN; case.dof()],
        prediction_amplification: None,
        final_tip_error: case.trajectory.failed_final_errors().0,
        final_position_error: case.trajectory.failed_final_errors().1,
        bandwidth_electrical: electrical,
        bandwidth_no_load: no_load,
        bandwidth_loaded: loaded,
        ..CaseOutcome::failed(message)
    }
}
