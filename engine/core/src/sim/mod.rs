//! One case's closed-loop simulation (docs/model.md sections 6, 7, 9): the plant
//! integrated by RK4 at T1 under a zero-order-held command, the controller
//! acting once per period T from the design [`Schedule`].
//!
//! Pinocchio's split: the [`CaseModel`] and [`Schedule`] are read-only; all
//! mutable state lives in a per-thread [`Workspace`]. The per-period and
//! per-step loops allocate nothing.
//!
//! The folder's files: [`periods`](self) finds each period's law (a whole
//! schedule or windows of a long case), `dispatch` picks the instruction set
//! of a batch, `evaluate` computes the plant's and the controller's forward
//! dynamics, and `control_loop` is the loop itself; `integrate` (RK4) and
//! `metrics` (error sums, the outcome) are its tools.

mod control_loop;
mod dispatch;
mod evaluate;
pub(crate) mod integrate;
pub(crate) mod metrics;
mod periods;

use crate::design::schedule::{DesignError, DesignWorkspace, Schedule};
use crate::dynamics::crba;
use crate::model::actuator::Motor;
use crate::model::case::CaseModel;
use crate::num::{Lane, Lanes};
use crate::sim::integrate::Rk4;
use crate::sim::metrics::{CaseOutcome, FailureKind};
use crate::MAX_DOF;
use control_loop::{simulate_with, SampleBuffers};
use dispatch::{Baseline, KernelIsa};
use periods::{Whole, Windows};

pub use dispatch::{simulate_batch, BatchWorkspace};

/// Cases with more control periods than this are simulated with their
/// controller designed window by window ([`simulate_long`]): per-case memory
/// then stays bounded whatever the case's length.
pub const LONG_CASE_PERIODS: usize = 8192;

/// A state element beyond this magnitude counts as diverged.
pub const DIVERGENCE_LIMIT: f64 = 1e8;

/// Receives the time series of a traced case, one call per integration sample.
pub trait TraceSink {
    /// `t` [s]; joint-space `q`, `qd` (actual) and `q_d`, `qd_d` (desired);
    /// `u` the applied (clipped) command.
    fn record(&mut self, t: f64, q: &[f64], qd: &[f64], q_d: &[f64], qd_d: &[f64], u: &[f64]);

    /// DC motors: the armature currents [A] of the sample the next
    /// [`record`](Self::record) reports (called just before it). The
    /// default ignores them.
    fn record_current(&mut self, _current: &[f64]) {}

    /// Asked once per control period: `true` stops the case there with
    /// status `error` and the message [`CANCELLED`] (a GUI whose client
    /// has gone). The default never cancels.
    fn cancelled(&self) -> bool {
        false
    }
}

/// The message of a case its trace sink cancelled ([`TraceSink::cancelled`]).
pub const CANCELLED: &str = "cancelled: the trace's reader stopped listening";

/// Per-thread mutable buffers for [`simulate`] (`T = f64`) and for the
/// batched loop (`T` = [`crate::Lanes`], one case per lane).
pub struct Workspace<T: Lane = f64> {
    n: usize,
    plant_state: Vec<T>,
    measured: Vec<T>,
    predicted: Vec<T>,
    command: Vec<T>,
    applied: Vec<T>,
    peak: Vec<T>,
    plant_rk: Rk4<T>,
    predict_rk: Rk4<T>,
    samples: SampleBuffers<T>,
}

impl<T: Lane> Workspace<T> {
    /// Buffers for cases of up to `n` joints.
    pub fn new(n: usize) -> Self {
        let z = |len: usize| vec![T::zero(); len];
        Workspace {
            n,
            plant_state: z(3 * n),
            measured: z(2 * n),
            predicted: z(2 * n),
            command: z(n),
            applied: z(n),
            peak: z(n),
            plant_rk: Rk4::new(3 * n),
            predict_rk: Rk4::new(2 * n),
            samples: SampleBuffers::new(n),
        }
    }
}

/// Simulates `case` with the designed `schedule`; returns its figures.
pub fn simulate(
    case: &CaseModel,
    schedule: &Schedule,
    ws: &mut Workspace,
    trace: Option<&mut dyn TraceSink>,
) -> CaseOutcome {
    let amplification = prediction_amplification(case, schedule);
    simulate_with::<_, _, Baseline>(&[case], &mut Whole(schedule), None, ws, trace, |_, _| {
        amplification
    })
    .pop()
    .expect("one outcome per case")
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
    let mut windows = Windows::new(case, dws);
    simulate_with::<_, _, Baseline>(&[case], &mut windows, None, ws, trace, |w: &Windows, _| {
        w.amplification()
    })
    .pop()
    .expect("one outcome per case")
}

/// Whether two cases can share a batch: the same loop shape (integration
/// step, periods, control period, prediction step and strategy, plant state
/// length, joint count), the same desired trajectory and the same kind of
/// actuation. Their controllers (and so their schedules), plants and
/// supplies may differ.
pub fn batchable(a: &CaseModel, b: &CaseModel) -> bool {
    a.dof() == b.dof()
        && a.step.to_bits() == b.step.to_bits()
        && a.periods == b.periods
        && a.steps_per_period == b.steps_per_period
        && a.prediction_steps == b.prediction_steps
        && a.control.prediction_step.to_bits() == b.control.prediction_step.to_bits()
        && a.control.period.to_bits() == b.control.period.to_bits()
        && a.control.strategy == b.control.strategy
        && a.control.prediction_method == b.control.prediction_method
        && a.plant_inductance == b.plant_inductance
        && a.periods <= LONG_CASE_PERIODS
        && a.controller.limit(0).is_some() == b.controller.limit(0).is_some()
        && a.trajectory == b.trajectory
}

/// Simulates up to `W` cases (checked with [`batchable`]) in lockstep, one
/// per lane of `ws`, case `i` under its designed `schedules[i]`; returns
/// their outcomes in order. Each outcome is bit for bit what [`simulate`]
/// gives the case alone: a lane that fails is masked and the others go on.
/// (The baseline instruction set; [`simulate_batch`] dispatches.)
pub fn simulate_lanes<const W: usize>(
    cases: &[&CaseModel],
    schedules: &[&Schedule],
    ws: &mut Workspace<Lanes<W>>,
) -> Vec<CaseOutcome> {
    simulate_lanes_on::<W, Baseline>(cases, schedules, ws)
}

#[inline(always)]
fn simulate_lanes_on<const W: usize, I: KernelIsa>(
    cases: &[&CaseModel],
    schedules: &[&Schedule],
    ws: &mut Workspace<Lanes<W>>,
) -> Vec<CaseOutcome> {
    assert!(!cases.is_empty() && cases.len() <= W && W <= 32);
    assert_eq!(cases.len(), schedules.len(), "one schedule per case");
    debug_assert!(cases.iter().all(|c| batchable(cases[0], c)));
    let shared = schedules.iter().all(|s| std::ptr::eq(*s, schedules[0]));
    let per_lane = (!shared).then_some(schedules);
    simulate_with::<_, _, I>(
        cases,
        &mut Whole(schedules[0]),
        per_lane,
        ws,
        None,
        |_, l| prediction_amplification(cases[l], schedules[l]),
    )
}

/// Where `prediction_amplification` counts as amplifying: above 1 beyond
/// rounding (an undamped mode computes to 1 ± 1e-9).
pub const AMPLIFYING: f64 = 1.0 + 1e-6;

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

/// The limit ratios of a case that did not finish: NaN per joint, none
/// when the case has no limits.
fn limit_ratios_of_failure(case: &CaseModel) -> Vec<f64> {
    if case.joint_limits.is_empty() {
        Vec::new()
    } else {
        vec![f64::NAN; case.dof()]
    }
}

/// The outcome of a case whose controller could not be designed.
pub fn design_failure(case: &CaseModel, error: &DesignError) -> CaseOutcome {
    let (electrical, no_load, loaded) = bandwidths(case);
    CaseOutcome {
        peak_command: vec![f64::NAN; case.dof()],
        rms_current: match case.plant.actuation() {
            crate::model::dyn_model::Actuation::DcMotor(_) => vec![f64::NAN; case.dof()],
            crate::model::dyn_model::Actuation::Ideal => Vec::new(),
        },
        peak_current: match case.plant.actuation() {
            crate::model::dyn_model::Actuation::DcMotor(_) => vec![f64::NAN; case.dof()],
            crate::model::dyn_model::Actuation::Ideal => Vec::new(),
        },
        final_current: match case.plant.actuation() {
            crate::model::dyn_model::Actuation::DcMotor(_) => vec![f64::NAN; case.dof()],
            crate::model::dyn_model::Actuation::Ideal => Vec::new(),
        },
        position_limit_ratio: limit_ratios_of_failure(case),
        velocity_limit_ratio: limit_ratios_of_failure(case),
        prediction_amplification: None,
        final_tip_error: case.trajectory.failed_final_errors().0,
        final_position_error: case.trajectory.failed_final_errors().1,
        bandwidth_electrical: electrical,
        bandwidth_no_load: no_load,
        bandwidth_loaded: loaded,
        ..CaseOutcome::failed(FailureKind::from(error), error.to_string())
    }
}
