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
use crate::dynamics::Spatial;
use crate::dynamics::{Planar, MAX_DOF};
use crate::integrate::{Derivative, Rk4};
use crate::lanes::{Isa, Lane, Lanes, LANES};
use crate::metrics::{CaseOutcome, ErrorAccumulator, Status};
use crate::model::{forward_lanes, DynModel, JointTerms, ModelSide};
use crate::schedule::{design, DesignError, DesignWorkspace, Schedule};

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

#[derive(Clone, Debug)]
struct Failure {
    status: Status,
    message: String,
}

/// Lanes with a state element beyond [`DIVERGENCE_LIMIT`] (or not a number).
#[inline(always)]
fn diverged<T: Lane>(x: &[T]) -> u32 {
    let mut m = 0;
    for v in x {
        m |= v.beyond(DIVERGENCE_LIMIT);
    }
    m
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
    let mut windows = Windows {
        case,
        design: dws,
        window: Schedule::window(case, 0, WINDOW_PERIODS.min(case.periods)),
        designed: false,
        growth: 0.0,
    };
    let steps = case.prediction_steps as i32;
    simulate_with::<_, _, Baseline>(&[case], &mut windows, None, ws, trace, |w: &Windows, _| {
        (w.case.predicts_with_rk4() && w.case.periods >= 2).then(|| w.growth.powi(steps))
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

/// Where the fixed-size kernels of a batch are compiled: one out-of-line
/// copy per kernel and instruction set, called from the loop (the loop
/// itself is compiled for the same instruction set).
trait KernelIsa {
    fn forward<T: Lane, K: JointTerms<T, N>, const N: usize>(
        side: &ModelSide<T>,
        kernel: &K,
        x: &[T],
        u: &[T],
        xdot: &mut [T],
    ) -> u32;
}

/// The build's baseline instruction set.
struct Baseline;

impl KernelIsa for Baseline {
    #[inline(always)]
    fn forward<T: Lane, K: JointTerms<T, N>, const N: usize>(
        side: &ModelSide<T>,
        kernel: &K,
        x: &[T],
        u: &[T],
        xdot: &mut [T],
    ) -> u32 {
        forward_baseline::<T, K, N>(side, kernel, x, u, xdot)
    }
}

#[inline(never)]
fn forward_baseline<T: Lane, K: JointTerms<T, N>, const N: usize>(
    side: &ModelSide<T>,
    kernel: &K,
    x: &[T],
    u: &[T],
    xdot: &mut [T],
) -> u32 {
    forward_lanes::<T, K, N>(side, kernel, x, u, xdot)
}

/// An instruction set's marker, its out-of-line kernel and its batch entry:
/// the loop and every fixed-size kernel compiled with `$features`.
macro_rules! instruction_set {
    ($marker:ident, $kernel:ident, $batch:ident, $features:literal, $what:literal) => {
        #[doc = concat!("Kernels compiled for ", $what, "; instantiated only under [`", stringify!($batch), "`].")]
        #[cfg(target_arch = "x86_64")]
        struct $marker;

        #[cfg(target_arch = "x86_64")]
        impl KernelIsa for $marker {
            #[inline(always)]
            fn forward<T: Lane, K: JointTerms<T, N>, const N: usize>(
                side: &ModelSide<T>,
                kernel: &K,
                x: &[T],
                u: &[T],
                xdot: &mut [T],
            ) -> u32 {
                // SAFETY: this marker is used only by its batch entry, which
                // `simulate_batch` calls only where the processor has
                // these features (`Isa::available`).
                unsafe { $kernel::<T, K, N>(side, kernel, x, u, xdot) }
            }
        }

        #[doc = concat!("The plant's forward dynamics compiled for ", $what, ".")]
        ///
        /// # Safety
        ///
        /// The processor must have the instruction set the function is
        /// compiled for (check with [`Isa::available`]).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $kernel<T: Lane, K: JointTerms<T, N>, const N: usize>(
            side: &ModelSide<T>,
            kernel: &K,
            x: &[T],
            u: &[T],
            xdot: &mut [T],
        ) -> u32 {
            forward_lanes::<T, K, N>(side, kernel, x, u, xdot)
        }

        #[doc = concat!("[`simulate_lanes`] compiled for ", $what, ".")]
        ///
        /// # Safety
        ///
        /// The processor must have the instruction set the function is
        /// compiled for (check with [`Isa::available`]).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $batch(
            cases: &[&CaseModel],
            schedules: &[&Schedule],
            ws: &mut Workspace<Lanes<LANES>>,
        ) -> Vec<CaseOutcome> {
            simulate_lanes_on::<LANES, $marker>(cases, schedules, ws)
        }
    };
}

instruction_set!(OnAvx2, forward_avx2, batch_avx2, "avx2", "AVX2");
instruction_set!(
    OnAvx512,
    forward_avx512,
    batch_avx512,
    "avx512f,avx512dq,avx512vl,avx2",
    "AVX-512 F, DQ and VL"
);

/// A per-thread workspace for batches of [`LANES`] cases, with the
/// instruction set its loop is dispatched to.
pub struct BatchWorkspace {
    isa: Isa,
    lanes: Workspace<Lanes<LANES>>,
}

impl BatchWorkspace {
    /// Buffers for batches of cases of up to `n` joints, on the best
    /// instruction set this processor has.
    pub fn new(n: usize) -> Self {
        Self::with_isa(n, Isa::detect())
    }

    /// As [`BatchWorkspace::new`] on `isa`, or on the best available one if
    /// this processor lacks `isa` (the results are the same on every one).
    pub fn with_isa(n: usize, isa: Isa) -> Self {
        BatchWorkspace {
            isa: if isa.available() { isa } else { Isa::detect() },
            lanes: Workspace::new(n),
        }
    }

    pub fn isa(&self) -> Isa {
        self.isa
    }
}

/// [`simulate_lanes`] with [`LANES`] lanes, compiled for the workspace's
/// instruction set.
pub fn simulate_batch(
    cases: &[&CaseModel],
    schedules: &[&Schedule],
    ws: &mut BatchWorkspace,
) -> Vec<CaseOutcome> {
    let lanes = &mut ws.lanes;
    match ws.isa {
        // SAFETY: `BatchWorkspace` holds only instruction sets
        // `Isa::available` confirmed on this processor.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { batch_avx512(cases, schedules, lanes) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { batch_avx2(cases, schedules, lanes) },
        _ => simulate_lanes(cases, schedules, lanes),
    }
}

#[inline(always)]
fn simulate_with<T: Lane, P: Periods, I: KernelIsa>(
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
        saturated: [0; 32],
        failures: [const { None }; 32],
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
            let (status, message, m1, m2, maxe) = match &failures[l] {
                None => (
                    Status::Ok,
                    String::new(),
                    lane_errors.msqerr1(),
                    lane_errors.msqerr2(),
                    lane_errors.max_position_error,
                ),
                Some(f) => (f.status, f.message.clone(), f64::NAN, f64::NAN, f64::NAN),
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
            CaseOutcome {
                prediction_amplification: amplification,
                status,
                message,
                msqerr1: m1,
                msqerr2: m2,
                max_position_error: maxe,
                final_tip_error,
                final_position_error,
                peak_command: ws.peak[..n].iter().map(|p| p.lane(l)).collect(),
                saturated_periods: saturated[l],
                bandwidth_electrical: electrical,
                bandwidth_no_load: no_load,
                bandwidth_loaded: loaded,
            }
        })
        .collect()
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

/// How one side (plant or controller) of a batch is evaluated. Built once
/// per batch and read in the hot loop: kept inline rather than boxed.
#[allow(clippy::large_enum_variant)]
enum Eval<T: Lane> {
    /// The planar kernel on every lane at once (no inductance, up to
    /// [`LANE_KERNEL_JOINTS`] joints).
    Planar {
        n: usize,
        planar: Planar<T>,
        side: ModelSide<T>,
    },
    /// The fused spatial kernel on every lane at once (6 joints).
    Spatial {
        spatial: Spatial<T>,
        side: ModelSide<T>,
    },
    /// Each lane by its own model's `forward` (inductance, or more joints
    /// than the fixed-size kernels take).
    PerLane,
}

const LANE_KERNEL_JOINTS: usize = crate::model::FUSED_JOINTS;

impl<T: Lane> Eval<T> {
    fn of(models: &[&DynModel], inductance: bool) -> Self {
        let n = models[0].dof();
        // One lane: the model's own `forward` runs the same kernels.
        if T::WIDTH == 1 || inductance || n > LANE_KERNEL_JOINTS {
            return Eval::PerLane;
        }
        let mut sides = [models[0].side(); 32];
        for (l, m) in models.iter().enumerate() {
            sides[l] = m.side();
        }
        let len = models.len();
        // The fused spatial kernel is batched at 6 joints (the arms it is
        // for); other spatial joint counts take their lanes one by one.
        if models[0].spatial().is_some() && n == 6 {
            let mut chains = [models[0].chain(); 32];
            for (l, m) in models.iter().enumerate() {
                if m.spatial().is_none() {
                    return Eval::PerLane;
                }
                chains[l] = m.chain();
            }
            return match Spatial::lanes::<T>(&chains[..len]) {
                Some(spatial) => Eval::Spatial {
                    spatial,
                    side: ModelSide::lanes(&sides[..len]),
                },
                None => Eval::PerLane,
            };
        }
        let Some(first) = models[0].planar() else {
            return Eval::PerLane;
        };
        let mut planars = [first; 32];
        for (l, m) in models.iter().enumerate() {
            match m.planar() {
                Some(p) => planars[l] = p,
                None => return Eval::PerLane,
            }
        }
        match Planar::lanes::<T>(&planars[..len]) {
            Some(planar) => Eval::Planar {
                n,
                planar,
                side: ModelSide::lanes(&sides[..len]),
            },
            None => Eval::PerLane,
        }
    }

    /// `xdot = f(x, u)` on every lane; returns the lanes whose mass matrix
    /// was not positive definite.
    #[inline(always)]
    fn forward<I: KernelIsa>(
        &self,
        models: &[&DynModel],
        inductance: bool,
        x: &[T],
        u: &[T],
        xdot: &mut [T],
    ) -> u32 {
        match self {
            Eval::Planar { n, planar, side } => match n {
                1 => I::forward::<T, _, 1>(side, planar, x, u, xdot),
                2 => I::forward::<T, _, 2>(side, planar, x, u, xdot),
                3 => I::forward::<T, _, 3>(side, planar, x, u, xdot),
                4 => I::forward::<T, _, 4>(side, planar, x, u, xdot),
                5 => I::forward::<T, _, 5>(side, planar, x, u, xdot),
                _ => I::forward::<T, _, 6>(side, planar, x, u, xdot),
            },
            Eval::Spatial { spatial, side } => I::forward::<T, _, 6>(side, spatial, x, u, xdot),
            Eval::PerLane => per_lane(models, inductance, x, u, xdot),
        }
    }
}

/// One side's `xdot = f(x, u)` under the held command `u`, for [`Rk4`].
struct Rhs<'a, T: Lane, I> {
    eval: &'a Eval<T>,
    models: &'a [&'a DynModel],
    inductance: bool,
    u: &'a [T],
    isa: std::marker::PhantomData<I>,
}

impl<T: Lane, I: KernelIsa> Derivative<T> for Rhs<'_, T, I> {
    #[inline(always)]
    fn eval(&mut self, x: &[T], xdot: &mut [T]) -> u32 {
        self.eval
            .forward::<I>(self.models, self.inductance, x, self.u, xdot)
    }
}

/// Each lane through its own model (the scalar `forward`).
fn per_lane<T: Lane>(
    models: &[&DynModel],
    inductance: bool,
    x: &[T],
    u: &[T],
    xdot: &mut [T],
) -> u32 {
    if let (Some(x), Some(u), Some(xdot)) =
        (T::as_scalars(x), T::as_scalars(u), T::as_scalars_mut(xdot))
    {
        let r = if inductance {
            models[0].forward_with_current(x, u, xdot)
        } else {
            models[0].forward(x, u, xdot)
        };
        return u32::from(r.is_err());
    }
    let (len, nu) = (x.len(), u.len());
    let mut bad = 0;
    for l in 0..T::WIDTH {
        let model = models[l.min(models.len() - 1)];
        let (mut xl, mut ul, mut dl) = ([0.0; 3 * MAX_DOF], [0.0; MAX_DOF], [0.0; 3 * MAX_DOF]);
        for i in 0..len {
            xl[i] = x[i].lane(l);
        }
        for i in 0..nu {
            ul[i] = u[i].lane(l);
        }
        let r = if inductance {
            model.forward_with_current(&xl[..len], &ul[..nu], &mut dl[..len])
        } else {
            model.forward(&xl[..len], &ul[..nu], &mut dl[..len])
        };
        if r.is_err() {
            bad |= 1 << l;
        }
        for i in 0..len {
            xdot[i].set_lane(l, dl[i]);
        }
    }
    bad
}

/// Computes the command for period `k` from `state` on every lane, records
/// its peak on the live lanes and clips it into `applied`; returns the lanes
/// clipped.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // the loop's buffers, passed apart to be borrowed apart
fn command_for<T: Lane>(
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
fn each_lane<T: Lane>(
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
fn predict_linear<T: Lane>(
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
fn full_mask<T: Lane>() -> u32 {
    if T::WIDTH >= 32 {
        u32::MAX
    } else {
        (1u32 << T::WIDTH) - 1
    }
}

/// Records `failure` for the live lanes in `lanes`; returns them.
fn fail(
    failures: &mut [Option<Failure>],
    live: &mut u32,
    lanes: u32,
    status: Status,
    message: impl Fn() -> String,
) {
    let lanes = lanes & *live;
    if lanes == 0 {
        return;
    }
    let message = message();
    for (l, f) in failures.iter_mut().enumerate().take(32) {
        if lanes & (1 << l) != 0 {
            *f = Some(Failure {
                status,
                message: message.clone(),
            });
        }
    }
    *live &= !lanes;
}

/// The one simulation loop: a single case when `T = f64`, a batch of cases
/// sharing one schedule, one per lane, when `T` is [`Lanes`]. Lanes past
/// `cases.len()` repeat the last case and are never reported.
#[inline(always)]
fn run<T: Lane, P: Periods, I: KernelIsa>(
    cases: &[&CaseModel],
    periods: &mut P,
    per_lane: Option<&[&Schedule]>,
    ws: &mut Workspace<T>,
    tallies: &mut Tallies<T>,
    trace: &mut Option<&mut dyn TraceSink>,
) {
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
    let (mut plants, mut controllers) = ([&case.plant; 32], [&case.controller; 32]);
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
    let mut live: u32 = full_mask::<T>() & ((1u64 << cases.len()) - 1) as u32;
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
    for j in 0..n {
        samples.inv_scale[j] = T::gather(|l| 1.0 / lane_case(l).plant.scale(j));
        x[j] = T::gather(|l| lane_case(l).plant.scale(j) * q0[j]);
        x[n + j] = T::gather(|l| lane_case(l).plant.scale(j) * qd0[j]);
    }
    // A design failure is the whole batch's: every lane shares the schedule.
    macro_rules! designed {
        ($e:expr) => {
            match $e {
                Ok(s) => s,
                Err(e) => {
                    let e: DesignError = e;
                    let all = live;
                    fail(failures, &mut live, all, Status::Error, || e.to_string());
                    return;
                }
            }
        };
    }
    if inductance {
        let shared_u0 = designed!(periods.at(0));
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
        designed!(periods.at(0)),
        per_lane,
        limit,
        0,
        measured,
        command,
        applied,
        peak,
        live,
    );
    count(saturated, clipped);
    sample(case, x, applied, 0.0, errors, trace, samples);

    for k in 0..case.periods {
        if trace.as_ref().is_some_and(|t| t.cancelled()) {
            let all = live;
            fail(failures, &mut live, all, Status::Error, || CANCELLED.into());
            return;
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
                            fail(failures, &mut live, bad, Status::Error, || {
                                format!("the controller's mass matrix is not positive definite while predicting at t = {} s", k as f64 * case.control.period)
                            });
                        }
                        PredictionMethod::Linear => predict_linear(
                            designed!(periods.at(k)),
                            per_lane,
                            k,
                            measured,
                            applied,
                            predicted,
                        ),
                    }
                    fail(
                        failures,
                        &mut live,
                        diverged(predicted),
                        Status::Diverged,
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
            fail(failures, &mut live, bad, Status::Error, || {
                format!("the plant's mass matrix is not positive definite at t = {t} s")
            });
            fail(failures, &mut live, diverged(x), Status::Diverged, || {
                format!("the plant's state diverged (non-finite or beyond {DIVERGENCE_LIMIT:e}) at t = {t} s")
            });
            if live == 0 {
                return;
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
            designed!(periods.at(k + 1)),
            per_lane,
            limit,
            k + 1,
            source,
            command,
            applied,
            peak,
            live,
        );
        count(saturated, clipped);
    }
}

/// What the loop accumulates per lane: the error sums, the saturated
/// periods and the first failure.
struct Tallies<T> {
    errors: ErrorAccumulator<T>,
    saturated: [u32; 32],
    failures: [Option<Failure>; 32],
}

#[inline(always)]
fn count(saturated: &mut [u32; 32], clipped: u32) {
    if clipped != 0 {
        for (l, s) in saturated.iter_mut().enumerate() {
            *s += (clipped >> l) & 1;
        }
    }
}

/// Scratch for [`sample`], preallocated in the [`Workspace`].
struct SampleBuffers<T> {
    /// 1 / (joint → model scale) per joint.
    inv_scale: Vec<T>,
    q: Vec<T>,
    qd: Vec<T>,
    dq: Vec<T>,
    dqd: Vec<T>,
}

impl<T: Lane> SampleBuffers<T> {
    fn new(n: usize) -> Self {
        let z = || vec![T::zero(); n];
        SampleBuffers {
            inv_scale: z(),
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
fn sample<T: Lane>(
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
    if let Some(sink) = trace.as_deref_mut() {
        assert_eq!(T::WIDTH, 1, "traces are of single cases");
        let lane0 = |v: &[T]| -> [f64; MAX_DOF] {
            std::array::from_fn(|j| v.get(j).map_or(0.0, |x| x.lane(0)))
        };
        let (q, qd, u) = (lane0(&b.q[..n]), lane0(&b.qd[..n]), lane0(&applied[..n]));
        sink.record(t, &q[..n], &qd[..n], &q_d[..n], &qd_d[..n], &u[..n]);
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
