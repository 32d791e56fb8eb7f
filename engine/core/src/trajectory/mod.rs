//! Desired joint trajectories (docs/model.md section 8): position, velocity
//! and acceleration at any time, in joint space [rad, rad/s, rad/s^2].
//!
//! Three kinds: the paper's [`Sinusoid`], a [`JointMove`] (quintic
//! point-to-point in joint space, then held) and a [`TipMove`] (the tip of a
//! planar 2R/3R arm along a straight line in radius and angle, mapped to
//! joint space by closed-form inverse kinematics).

mod planar_ik;
mod quintic;
mod sinusoid;
mod tip;

pub use planar_ik::{planar_tip, Elbow};
pub use quintic::{quintic, JointMove};
pub use sinusoid::Sinusoid;
pub use tip::{TipMove, TipPathError};

/// A case's desired trajectory.
#[derive(Clone, Debug, PartialEq)]
pub enum Trajectory {
    Sinusoid(Sinusoid),
    Joint(JointMove),
    Tip(TipMove),
}

impl Trajectory {
    /// Writes the desired joint state at time `t` [s]. Allocates nothing.
    #[inline]
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        match self {
            Trajectory::Sinusoid(s) => s.eval(t, q, qd, qdd),
            Trajectory::Joint(m) => m.eval(t, q, qd, qdd),
            Trajectory::Tip(m) => m.eval(t, q, qd, qdd),
        }
    }

    /// `q_ref`, the pose of the loaded bandwidth: the sinusoid's centre, or
    /// a move's start pose [rad].
    pub fn reference_pose(&self) -> &[f64] {
        match self {
            Trajectory::Sinusoid(s) => s.centre(),
            Trajectory::Joint(m) => &m.start,
            Trajectory::Tip(m) => m.start(),
        }
    }

    /// The sinusoid's angular frequency w [rad/s]; `None` for moves.
    pub fn omega(&self) -> Option<f64> {
        match self {
            Trajectory::Sinusoid(s) => Some(s.omega),
            _ => None,
        }
    }

    /// `sinusoid`, `joint` or `tip` (the `trajectory.kind` value).
    pub fn kind(&self) -> &'static str {
        match self {
            Trajectory::Sinusoid(_) => "sinusoid",
            Trajectory::Joint(_) => "joint",
            Trajectory::Tip(_) => "tip",
        }
    }

    /// Feeds every number that determines the path to `f` (the schedule
    /// cache's key).
    pub(crate) fn key_values(&self, f: &mut impl FnMut(f64)) {
        match self {
            Trajectory::Sinusoid(t) => {
                for v in t.amplitude.iter().chain(&t.centre).chain(&t.phase) {
                    f(*v);
                }
                f(t.omega);
            }
            Trajectory::Joint(m) => {
                f(-1.0);
                m.start.iter().chain(&m.target).for_each(|v| f(*v));
                f(m.move_time);
            }
            Trajectory::Tip(m) => {
                f(-2.0);
                m.key_values(f);
            }
        }
    }

    /// The figures a move's end is judged by, from the joint angles `q`
    /// [rad] at the end of the case: `(final_tip_error [m],
    /// final_position_error [rad])`. A tip move has the first (distance from
    /// the tip to the target point), a joint move the second (largest
    /// `|q_j - target_j|`); a sinusoid neither.
    pub fn final_errors(&self, q: &[f64]) -> (Option<f64>, Option<f64>) {
        match self {
            Trajectory::Sinusoid(_) => (None, None),
            Trajectory::Joint(m) => (None, Some(m.final_error(q))),
            Trajectory::Tip(m) => (Some(m.final_error(q)), None),
        }
    }

    /// [`Trajectory::final_errors`] of a case that produced no figures: NaN
    /// where the kind has the figure.
    pub fn failed_final_errors(&self) -> (Option<f64>, Option<f64>) {
        let nan = |has: bool| has.then_some(f64::NAN);
        (
            nan(matches!(self, Trajectory::Tip(_))),
            nan(matches!(self, Trajectory::Joint(_))),
        )
    }
}
