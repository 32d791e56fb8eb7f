//! Desired joint trajectories (docs/model.md section 8): position, velocity and
//! acceleration at any time, in joint space [rad, rad/s, rad/s^2].

/// The paper's sinusoid, per joint j:
/// `qd_j(t) = A_j sin(w t + phi_j)`, `q_j(t) = c_j - (A_j / w) cos(w t + phi_j)`,
/// `qdd_j(t) = A_j w cos(w t + phi_j)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sinusoid {
    /// Velocity amplitude A_j [rad/s].
    pub amplitude: Vec<f64>,
    /// Angular frequency w [rad/s].
    pub omega: f64,
    /// Centre c_j [rad].
    pub centre: Vec<f64>,
    /// Phase phi_j [rad].
    pub phase: Vec<f64>,
}

impl Sinusoid {
    /// Writes the desired state at time `t` [s].
    #[inline]
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let (mut s, mut c) = (0.0, 0.0);
        for j in 0..self.amplitude.len() {
            // Joints sharing a phase share one sin_cos (the paper's case: all of them).
            if j == 0 || self.phase[j] != self.phase[j - 1] {
                (s, c) = crate::num::trig::sin_cos(self.omega * t + self.phase[j]);
            }
            let a = self.amplitude[j];
            q[j] = self.centre[j] - a / self.omega * c;
            qd[j] = a * s;
            qdd[j] = a * self.omega * c;
        }
    }

    /// The centre `c_j` (`q_ref` of the loaded bandwidth).
    pub fn centre(&self) -> &[f64] {
        &self.centre
    }
}
