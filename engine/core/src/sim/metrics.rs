//! Figures of merit of one case (docs/model.md section 9).

use crate::design::schedule::DesignError;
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

/// Running sums of the tracking errors and the armature currents, sampled
/// at every integration step (per lane of a batch when `T` is
/// [`crate::Lanes`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct ErrorAccumulator<T = f64> {
    pub samples: u64,
    pub sum_position_sq: T,
    pub sum_velocity_sq: T,
    pub max_position_error: T,
    /// Per joint: the sum of the squared armature currents [A^2] and the
    /// largest |current| [A] (DC motors; zero for ideal actuators).
    pub sum_current_sq: [T; MAX_DOF],
    pub peak_current: [T; MAX_DOF],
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
    /// Control periods in which any joint's command was clipped.
    pub saturated_periods: u32,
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
            saturated_periods: 0,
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
