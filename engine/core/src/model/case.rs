//! The immutable description of one case (Pinocchio's "model" half): the
//! controller's model, the plant, the trajectory and the numerical settings.
//! Built once, shared read-only by every thread that simulates it.

use crate::model::actuator::Motor;
use crate::model::dyn_model::{Actuation, DynModel};
use crate::trajectory::Trajectory;

/// Which state the controller uses for the next command (docs/model.md section 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// `delay = 0`: `u(k)` from the measured `X(t_k)`, instantly.
    NoDelay,
    /// `delay = 1` with prediction: `u(k+1)` from `X_p(t_{k+1})`, integrated by
    /// RK4 on the controller's model from `X(t_k)` under `u(k)`.
    Predict,
    /// `delay = 1` without prediction: `u(k+1)` from the stale `X(t_k)`.
    Stale,
}

/// How the controller predicts `X_p(t_{k+1})` under [`Strategy::Predict`]
/// (docs/model.md section 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PredictionMethod {
    /// The paper's: RK4 on the controller's nonlinear model with step T2.
    Rk4,
    /// Period k's own exact discretisation,
    /// `X_p(t_{k+1}) = Φ_k X(t_k) + Γ_k u(k) + d_k` (no T2; always stable).
    Linear,
}

impl PredictionMethod {
    /// Every method's name, in the order of [`PredictionMethod::as_str`].
    pub const NAMES: [&'static str; 2] = ["rk4", "linear"];

    /// The method of a name (`rk4`, `linear`).
    pub fn from_name(name: &str) -> Option<Self> {
        [PredictionMethod::Rk4, PredictionMethod::Linear]
            .into_iter()
            .find(|m| m.as_str() == name)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            PredictionMethod::Rk4 => "rk4",
            PredictionMethod::Linear => "linear",
        }
    }
}

/// Controller settings.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlSettings {
    /// Sampling period T [s].
    pub period: f64,
    /// Prediction step T2 [s] (divides T).
    pub prediction_step: f64,
    pub strategy: Strategy,
    /// How `Strategy::Predict` predicts (ignored by the other strategies).
    pub prediction_method: PredictionMethod,
    /// Position weight wp (joint space, per rad^2).
    pub q1_position: f64,
    /// Velocity weight wv (joint space, scaled by T^2).
    pub q1_velocity: f64,
    /// Diagonal of Q2 per joint [1/V^2 or 1/(N m)^2].
    pub q2: Vec<f64>,
}

/// One joint's limits (docs/model.md section 9): the positions it may take
/// and the speed it may reach. Either may be absent; the simulation only
/// measures against them, it never enforces them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lowest position [rad] (`-inf`: none).
    pub lower: f64,
    /// Highest position [rad] (`inf`: none).
    pub upper: f64,
    /// Largest |velocity| [rad/s] (`inf`: none).
    pub velocity: f64,
}

impl JointLimits {
    /// No limit at all.
    pub const NONE: JointLimits = JointLimits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        velocity: f64::INFINITY,
    };

    /// The middle of the position limits, when the joint has a range: both
    /// ends finite and the middle strictly between them (a zero range, as
    /// a `<limit>` without `lower`/`upper` gives, is none).
    fn middle(&self) -> Option<f64> {
        let mid = 0.5 * self.lower + 0.5 * self.upper;
        (self.lower.is_finite() && self.upper.is_finite() && self.lower < mid && mid < self.upper)
            .then_some(mid)
    }

    /// Whether the joint has a position range.
    pub fn has_position(&self) -> bool {
        self.middle().is_some()
    }

    /// Whether the joint has a velocity limit (finite and positive).
    pub fn has_velocity(&self) -> bool {
        self.velocity > 0.0 && self.velocity.is_finite()
    }

    /// How far positions from `lowest` to `highest` reach from the middle
    /// of the range, as a fraction of the half range on that side:
    /// `max((highest - mid) / (upper - mid), (mid - lowest) / (mid - lower))`.
    /// 0 stays at the middle, exactly 1 touches a limit, above 1 goes
    /// beyond. NaN without a position range.
    pub fn position_ratio(&self, lowest: f64, highest: f64) -> f64 {
        match self.middle() {
            Some(mid) => f64::max(
                (highest - mid) / (self.upper - mid),
                (mid - lowest) / (mid - self.lower),
            ),
            None => f64::NAN,
        }
    }

    /// `peak_speed / velocity`: 1 at the limit. NaN without a velocity limit.
    pub fn velocity_ratio(&self, peak_speed: f64) -> f64 {
        if self.has_velocity() {
            peak_speed / self.velocity
        } else {
            f64::NAN
        }
    }
}

/// Everything one case needs, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseModel {
    /// What the controller believes (always eq. 13 or eq. 1, no inductance).
    pub controller: DynModel,
    /// What is simulated.
    pub plant: DynModel,
    /// Whether the plant integrates the armature current (eqs. 2–3, 3n states).
    pub plant_inductance: bool,
    pub trajectory: Trajectory,
    pub control: ControlSettings,
    /// Plant integration step T1 [s].
    pub step: f64,
    /// Number of control periods N_f = round(t_f / T).
    pub periods: usize,
    /// T / T1 (integer).
    pub steps_per_period: usize,
    /// T / T2 (integer).
    pub prediction_steps: usize,
    /// The configured (nominal) motors: the reported bandwidths describe
    /// them, and they drive the models when actuation is DC motors.
    pub motors: Vec<Motor>,
    /// Each joint's limits, measured against but never enforced (the
    /// outcome's `position_limit_ratio`, `velocity_limit_ratio`); empty
    /// when the arm has none (built-in arms, `[robot]` tables).
    pub joint_limits: Vec<JointLimits>,
}

impl CaseModel {
    pub fn dof(&self) -> usize {
        self.controller.dof()
    }

    /// Joint `j`'s limits ([`JointLimits::NONE`] when the case has none).
    pub fn joint_limit(&self, j: usize) -> JointLimits {
        self.joint_limits
            .get(j)
            .copied()
            .unwrap_or(JointLimits::NONE)
    }

    /// Whether the controller predicts with RK4 (the case has a
    /// `prediction_amplification`).
    pub fn predicts_with_rk4(&self) -> bool {
        self.control.strategy == Strategy::Predict
            && self.control.prediction_method == PredictionMethod::Rk4
    }

    /// Whether the controller predicts with the exact discretisation (its
    /// schedule must keep Φ, Γ, d).
    pub fn predicts_linearly(&self) -> bool {
        self.control.strategy == Strategy::Predict
            && self.control.prediction_method == PredictionMethod::Linear
    }

    /// The plant's motors (the configured ones unless overridden plant-side).
    pub fn plant_motors(&self) -> &[Motor] {
        match self.plant.actuation() {
            Actuation::DcMotor(m) => m,
            Actuation::Ideal => &self.motors,
        }
    }

    /// The steps this case takes, the unit of `integration.max_steps`:
    /// plant RK4 steps (t_f / T1), plus the prediction's RK4 steps
    /// (t_f / T2, when it predicts with RK4), plus one per control period
    /// (its design). Saturates instead of overflowing.
    pub fn work_steps(&self) -> u64 {
        let periods = self.periods as u64;
        let plant = periods.saturating_mul(self.steps_per_period as u64);
        let prediction = if self.predicts_with_rk4() {
            periods.saturating_mul(self.prediction_steps as u64)
        } else {
            0
        };
        plant.saturating_add(prediction).saturating_add(periods)
    }

    /// Length of the plant's state vector (2n, or 3n with inductance).
    pub fn plant_state_len(&self) -> usize {
        if self.plant_inductance {
            3 * self.dof()
        } else {
            2 * self.dof()
        }
    }
}
