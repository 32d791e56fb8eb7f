//! Figures of merit of one case (docs/model.md section 9).

use crate::design::schedule::DesignError;
use crate::model::case::{CaseModel, JointLimits};
use crate::num::Lane;
use crate::MAX_DOF;

/// How a case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Ok,
    Diverged,
    Error,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged => "diverged",
            Status::Error => "error",
        }
    }
}

/// What stopped a case that did not finish, as a value a program can match
/// on (the outcome's message says when, with the numbers).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FailureKind {
    /// The controller's mass matrix is not positive definite at a design
    /// point of the nominal trajectory.
    DesignSingularMass,
    /// The matrix exponential of a period's linearisation failed.
    DesignExpm,
    /// `Γ'Q1Γ + Q2` is singular at a period (the gain cannot be formed).
    DesignSingularGain,
    /// The controller's mass matrix is not positive definite while it
    /// predicts the next state.
    PredictionSingularMass,
    /// The controller's prediction left [`DIVERGENCE_LIMIT`](crate::sim::DIVERGENCE_LIMIT).
    PredictionDiverged,
    /// The plant's mass matrix is not positive definite.
    PlantSingularMass,
    /// The plant's state left [`DIVERGENCE_LIMIT`](crate::sim::DIVERGENCE_LIMIT) or became non-finite.
    PlantDiverged,
    /// The trace's reader stopped listening.
    Cancelled,
    /// The case's parameters do not describe a case that can run (set by
    /// the study layer, which resolves them).
    InvalidCase,
    /// A panic inside the case (a defect; set by the study layer, which
    /// catches it).
    Panic,
}

impl FailureKind {
    /// Every kind, in declaration order.
    pub const ALL: [FailureKind; 10] = [
        FailureKind::DesignSingularMass,
        FailureKind::DesignExpm,
        FailureKind::DesignSingularGain,
        FailureKind::PredictionSingularMass,
        FailureKind::PredictionDiverged,
        FailureKind::PlantSingularMass,
        FailureKind::PlantDiverged,
        FailureKind::Cancelled,
        FailureKind::InvalidCase,
        FailureKind::Panic,
    ];

    /// The snake_case name (`plant_diverged`).
    pub fn as_str(self) -> &'static str {
        match self {
            FailureKind::DesignSingularMass => "design_singular_mass",
            FailureKind::DesignExpm => "design_expm",
            FailureKind::DesignSingularGain => "design_singular_gain",
            FailureKind::PredictionSingularMass => "prediction_singular_mass",
            FailureKind::PredictionDiverged => "prediction_diverged",
            FailureKind::PlantSingularMass => "plant_singular_mass",
            FailureKind::PlantDiverged => "plant_diverged",
            FailureKind::Cancelled => "cancelled",
            FailureKind::InvalidCase => "invalid_case",
            FailureKind::Panic => "panic",
        }
    }

    /// The status a case failing this way reports: `diverged` for a state
    /// that left the limit, `error` otherwise.
    pub fn status(self) -> Status {
        match self {
            FailureKind::PredictionDiverged | FailureKind::PlantDiverged => Status::Diverged,
            _ => Status::Error,
        }
    }
}

impl From<&DesignError> for FailureKind {
    fn from(e: &DesignError) -> Self {
        match e {
            DesignError::SingularMass { .. } => FailureKind::DesignSingularMass,
            DesignError::Expm { .. } => FailureKind::DesignExpm,
            DesignError::SingularGain { .. } => FailureKind::DesignSingularGain,
        }
    }
}

/// How far one joint moved over a case's samples: its lowest and highest
/// position [rad] and its largest |velocity| [rad/s]. Starts
/// [`EMPTY`](Self::EMPTY) (`+inf`, `-inf`, 0), so the first sample sets it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointExtent {
    pub lowest: f64,
    pub highest: f64,
    pub peak_speed: f64,
}

impl JointExtent {
    /// No sample yet.
    pub const EMPTY: JointExtent = JointExtent {
        lowest: f64::INFINITY,
        highest: f64::NEG_INFINITY,
        peak_speed: 0.0,
    };

    /// Adds a sample: position `q` [rad], velocity `qd` [rad/s].
    #[inline(always)]
    pub fn add(&mut self, q: f64, qd: f64) {
        self.lowest = self.lowest.min(q);
        self.highest = self.highest.max(q);
        self.peak_speed = self.peak_speed.max(qd.abs());
    }

    /// The extent of both sample sets.
    pub fn union(self, o: JointExtent) -> JointExtent {
        JointExtent {
            lowest: self.lowest.min(o.lowest),
            highest: self.highest.max(o.highest),
            peak_speed: self.peak_speed.max(o.peak_speed),
        }
    }

    /// `limits.position_ratio` of this extent (NaN without a range).
    pub fn position_ratio(&self, limits: &JointLimits) -> f64 {
        limits.position_ratio(self.lowest, self.highest)
    }

    /// `limits.velocity_ratio` of this extent (NaN without a limit).
    pub fn velocity_ratio(&self, limits: &JointLimits) -> f64 {
        limits.velocity_ratio(self.peak_speed)
    }
}

/// The desired motion's [`JointExtent`] per joint over the samples the
/// simulation takes (every integration step `t = i T1`, `i = 0 … N_f T/T1`):
/// what the trajectory alone asks of the joints, before any tracking error.
pub fn desired_extent(case: &CaseModel) -> Vec<JointExtent> {
    let n = case.dof();
    let mut out = vec![JointExtent::EMPTY; n];
    let (mut q, mut qd, mut qdd) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
    let steps = case.periods * case.steps_per_period;
    for i in 0..=steps {
        // The loop's sample times: step index times T1.
        let t = i as f64 * case.step;
        case.trajectory
            .eval(t, &mut q[..n], &mut qd[..n], &mut qdd[..n]);
        for (j, e) in out.iter_mut().enumerate() {
            e.add(q[j], qd[j]);
        }
    }
    out
}

/// Running sums of the tracking errors and the armature currents, and the
/// joints' extents, sampled at every integration step (per lane of a batch
/// when `T` is [`crate::num::Lanes`]).
#[derive(Clone, Copy, Debug)]
pub struct ErrorAccumulator<T = f64> {
    pub samples: u64,
    pub sum_position_sq: T,
    pub sum_velocity_sq: T,
    pub max_position_error: T,
    /// Per joint: the sum of the squared armature currents [A^2] and the
    /// largest |current| [A] (DC motors; zero for ideal actuators).
    pub sum_current_sq: [T; MAX_DOF],
    pub peak_current: [T; MAX_DOF],
    /// Per joint, the armature current of the latest sample [A] (the last
    /// sample's once the case has run).
    pub final_current: [T; MAX_DOF],
    /// Per joint, the actual motion: the lowest and highest position [rad]
    /// (starting at `+inf` and `-inf`) and the largest |velocity| [rad/s].
    pub lowest: [T; MAX_DOF],
    pub highest: [T; MAX_DOF],
    pub peak_speed: [T; MAX_DOF],
    /// The desired motion's extent per joint (one for the batch: its lanes
    /// share the desired state).
    pub desired: [JointExtent; MAX_DOF],
}

impl<T: Lane> Default for ErrorAccumulator<T> {
    /// No sample: zero sums, and extents that the first sample sets.
    fn default() -> Self {
        ErrorAccumulator {
            samples: 0,
            sum_position_sq: T::zero(),
            sum_velocity_sq: T::zero(),
            max_position_error: T::zero(),
            sum_current_sq: [T::zero(); MAX_DOF],
            peak_current: [T::zero(); MAX_DOF],
            final_current: [T::zero(); MAX_DOF],
            lowest: [T::cst(f64::INFINITY); MAX_DOF],
            highest: [T::cst(f64::NEG_INFINITY); MAX_DOF],
            peak_speed: [T::zero(); MAX_DOF],
            desired: [JointExtent::EMPTY; MAX_DOF],
        }
    }
}

impl<T: Lane> ErrorAccumulator<T> {
    /// Adds one sample: joint-space position and velocity errors.
    #[inline(always)]
    pub fn add(&mut self, dq: &[T], dqd: &[T]) {
        let mut p = T::zero();
        let mut v = T::zero();
        for j in 0..dq.len() {
            p += dq[j] * dq[j];
            v += dqd[j] * dqd[j];
            self.max_position_error = self.max_position_error.max(dq[j].abs());
        }
        self.sum_position_sq += p;
        self.sum_velocity_sq += v;
        self.samples += 1;
    }

    /// Adds the armature currents of the sample just added (DC motors).
    #[inline(always)]
    pub fn add_currents(&mut self, current: &[T]) {
        for (j, &i) in current.iter().enumerate() {
            self.sum_current_sq[j] += i * i;
            self.peak_current[j] = self.peak_current[j].max(i.abs());
            self.final_current[j] = i;
        }
    }

    /// Adds the sample's joint positions and velocities, actual (`q`,
    /// `qd`, per lane) and desired (`q_d`, `qd_d`, the batch's), to the
    /// extents.
    #[inline(always)]
    pub fn add_extent(&mut self, q: &[T], qd: &[T], q_d: &[f64], qd_d: &[f64]) {
        for j in 0..q.len() {
            self.lowest[j] = self.lowest[j].min(q[j]);
            self.highest[j] = self.highest[j].max(q[j]);
            self.peak_speed[j] = self.peak_speed[j].max(qd[j].abs());
            self.desired[j].add(q_d[j], qd_d[j]);
        }
    }

    /// Lane `l`'s sums.
    pub fn lane(&self, l: usize) -> ErrorAccumulator {
        ErrorAccumulator {
            samples: self.samples,
            sum_position_sq: self.sum_position_sq.lane(l),
            sum_velocity_sq: self.sum_velocity_sq.lane(l),
            max_position_error: self.max_position_error.lane(l),
            sum_current_sq: self.sum_current_sq.map(|v| v.lane(l)),
            peak_current: self.peak_current.map(|v| v.lane(l)),
            final_current: self.final_current.map(|v| v.lane(l)),
            lowest: self.lowest.map(|v| v.lane(l)),
            highest: self.highest.map(|v| v.lane(l)),
            peak_speed: self.peak_speed.map(|v| v.lane(l)),
            desired: self.desired,
        }
    }
}

impl ErrorAccumulator {
    /// MSQERR1 [rad^2].
    pub fn msqerr1(&self) -> f64 {
        self.sum_position_sq / self.samples as f64
    }

    /// MSQERR2 [(rad/s)^2].
    pub fn msqerr2(&self) -> f64 {
        self.sum_velocity_sq / self.samples as f64
    }

    /// The RMS armature current of joint `j` [A], over the same samples as
    /// MSQERR.
    pub fn rms_current(&self, j: usize) -> f64 {
        (self.sum_current_sq[j] / self.samples as f64).sqrt()
    }

    /// Joint `j`'s extent over the desired and the actual motion together.
    pub fn extent(&self, j: usize) -> JointExtent {
        JointExtent {
            lowest: self.lowest[j],
            highest: self.highest[j],
            peak_speed: self.peak_speed[j],
        }
        .union(self.desired[j])
    }
}

/// The reported result of one case.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseOutcome {
    pub status: Status,
    /// `None` when ok; otherwise what stopped the case (its status is
    /// [`FailureKind::status`]).
    pub failure: Option<FailureKind>,
    /// Empty when ok; otherwise what happened and when.
    pub message: String,
    /// Mean squared joint position error [rad^2] (NaN unless ok).
    pub msqerr1: f64,
    /// Mean squared joint velocity error [(rad/s)^2] (NaN unless ok).
    pub msqerr2: f64,
    /// Largest |q_j - q_d,j| over all samples and joints [rad] (NaN unless ok).
    pub max_position_error: f64,
    /// Tip moves: distance from the tip to the target point at the end of
    /// the case [m] (NaN unless ok); `None` for other trajectories.
    pub final_tip_error: Option<f64>,
    /// Joint moves: largest `|q_j - target_j|` at the end of the case [rad]
    /// (NaN unless ok); `None` for other trajectories.
    pub final_position_error: Option<f64>,
    /// Peak |command| per joint before clipping [V or N m].
    pub peak_command: Vec<f64>,
    /// DC motors: the RMS armature current per joint [A], over the same
    /// samples as MSQERR (NaN unless ok); empty for ideal actuators.
    pub rms_current: Vec<f64>,
    /// DC motors: the largest |armature current| per joint [A] (NaN unless
    /// ok); empty for ideal actuators.
    pub peak_current: Vec<f64>,
    /// DC motors: each joint's armature current at the last sample (t = N_f
    /// T) [A], signed (NaN unless ok); empty for ideal actuators. The
    /// current a cycle's hold after the simulated end is taken at.
    pub final_current: Vec<f64>,
    /// Control periods in which any joint's command was clipped.
    pub saturated_periods: u32,
    /// Per joint: how far the desired and the actual motion together reached
    /// from the middle of the joint's position limits, as a fraction of the
    /// half range ([`JointLimits::position_ratio`]: 1 at a limit, above 1
    /// beyond); NaN where the joint has no range or the case is not ok.
    /// Empty when the case has no limits.
    pub position_limit_ratio: Vec<f64>,
    /// Per joint: the largest |velocity| of the desired and the actual motion
    /// over the joint's velocity limit; NaN where the joint has none or the
    /// case is not ok. Empty when the case has no limits.
    pub velocity_limit_ratio: Vec<f64>,
    /// `max_k |R(λ_max(A_k) T2)|^(T/T2)`: the growth of the controller's
    /// fastest linearised mode over one RK4 prediction (docs/model.md
    /// section 6); above 1 the prediction amplifies it. `None` unless the
    /// controller predicts with RK4 (and for failed designs).
    pub prediction_amplification: Option<f64>,
    /// Ra/La per joint [rad/s].
    pub bandwidth_electrical: Vec<f64>,
    /// (Bm + Ki Kb/Ra)/Jm per joint [rad/s].
    pub bandwidth_no_load: Vec<f64>,
    /// (Bm + Ki Kb/Ra)/(Jm + M_jj(q_ref)/Kg^2) per joint [rad/s].
    pub bandwidth_loaded: Vec<f64>,
}

impl CaseOutcome {
    /// A case that produced no figures (the kind's status): NaN errors, no
    /// per-joint values, zero saturated periods.
    pub fn failed(kind: FailureKind, message: String) -> Self {
        CaseOutcome {
            status: kind.status(),
            failure: Some(kind),
            message,
            msqerr1: f64::NAN,
            msqerr2: f64::NAN,
            max_position_error: f64::NAN,
            final_tip_error: None,
            final_position_error: None,
            peak_command: Vec::new(),
            rms_current: Vec::new(),
            peak_current: Vec::new(),
            final_current: Vec::new(),
            saturated_periods: 0,
            position_limit_ratio: Vec::new(),
            velocity_limit_ratio: Vec::new(),
            prediction_amplification: None,
            bandwidth_electrical: Vec::new(),
            bandwidth_no_load: Vec::new(),
            bandwidth_loaded: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(lower: f64, upper: f64, velocity: f64) -> JointLimits {
        JointLimits {
            lower,
            upper,
            velocity,
        }
    }

    #[test]
    fn a_path_that_touches_a_limit_has_a_ratio_of_exactly_one() {
        // The Panda's joint 4: a range off centre, whose half ranges round
        // differently on the two sides.
        let lim = limits(-3.0718, -0.0698, 2.175);
        for (lowest, highest) in [(-1.0, -0.0698), (-3.0718, -1.0), (-3.0718, -0.0698)] {
            assert_eq!(
                lim.position_ratio(lowest, highest),
                1.0,
                "{lowest}..{highest}"
            );
        }
        assert_eq!(lim.velocity_ratio(2.175), 1.0);
        // Inside: below 1; at the middle: 0; beyond either side: above 1.
        let mid = 0.5 * -3.0718 + 0.5 * -0.0698;
        assert_eq!(lim.position_ratio(mid, mid), 0.0);
        assert!(lim.position_ratio(-2.0, -1.0) < 1.0);
        let beyond = lim.position_ratio(-1.0, 3.0);
        assert!(
            (beyond - (3.0 - mid) / (-0.0698 - mid)).abs() < 1e-15,
            "{beyond}"
        );
        assert!(beyond > 3.0);
        assert!(lim.position_ratio(-4.0, -1.0) > 1.0);
        assert_eq!(lim.velocity_ratio(4.35), 2.0);
    }

    #[test]
    fn a_joint_without_a_limit_has_no_ratio() {
        // A continuous joint (±inf), a zero range (a <limit> without
        // lower/upper), no velocity given (inf) or a zero one.
        for lim in [
            JointLimits::NONE,
            limits(f64::NEG_INFINITY, f64::INFINITY, 1.0),
            limits(0.0, 0.0, 1.0),
            limits(-1.0, f64::INFINITY, 1.0),
        ] {
            assert!(!lim.has_position(), "{lim:?}");
            assert!(lim.position_ratio(-0.5, 0.5).is_nan(), "{lim:?}");
        }
        for v in [f64::INFINITY, 0.0, -1.0, f64::NAN] {
            let lim = limits(-1.0, 1.0, v);
            assert!(
                !lim.has_velocity() && lim.velocity_ratio(0.5).is_nan(),
                "{v}"
            );
            assert!(lim.has_position());
        }
    }

    #[test]
    fn extents_start_empty_and_take_the_desired_and_actual_motion_together() {
        let mut acc = ErrorAccumulator::<f64>::default();
        // Zeros would be a sample at 0 rad: the extent must start empty.
        assert_eq!(acc.extent(0), JointExtent::EMPTY);
        acc.add_extent(&[0.5, -2.0], &[1.0, -0.25], &[0.4, -1.0], &[-1.5, 0.0]);
        acc.add_extent(&[0.7, -2.5], &[0.2, 3.0], &[0.9, -1.0], &[0.0, 0.0]);
        let e = acc.extent(0);
        assert_eq!((e.lowest, e.highest, e.peak_speed), (0.4, 0.9, 1.5));
        let e = acc.extent(1);
        assert_eq!((e.lowest, e.highest, e.peak_speed), (-2.5, -1.0, 3.0));
        assert_eq!(acc.desired[1].lowest, -1.0);
        // Lanes: each lane its own actual motion, the desired one shared.
        let mut lanes = ErrorAccumulator::<crate::num::Lanes<2>>::default();
        lanes.add_extent(
            &[crate::num::Lanes([0.5, -3.0])],
            &[crate::num::Lanes([1.0, -4.0])],
            &[0.0],
            &[2.0],
        );
        let (a, b) = (lanes.lane(0).extent(0), lanes.lane(1).extent(0));
        assert_eq!((a.lowest, a.highest, a.peak_speed), (0.0, 0.5, 2.0));
        assert_eq!((b.lowest, b.highest, b.peak_speed), (-3.0, 0.0, 4.0));
    }

    #[test]
    fn failure_kinds_have_distinct_snake_case_names_and_their_status() {
        let names: std::collections::BTreeSet<_> =
            FailureKind::ALL.iter().map(|k| k.as_str()).collect();
        assert_eq!(names.len(), FailureKind::ALL.len());
        for k in FailureKind::ALL {
            let name = k.as_str();
            assert!(
                name.bytes().all(|b| b.is_ascii_lowercase() || b == b'_'),
                "{name}"
            );
            let diverged = name.ends_with("_diverged");
            assert_eq!(k.status() == Status::Diverged, diverged, "{name}");
        }
    }
}
