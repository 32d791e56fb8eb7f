//! Quintic point-to-point timing and the joint-space move built on it.

/// The quintic blend `s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5` over a move of
/// `duration` [s] at time `t` [s]: `(s, ds/dt, d2s/dt2)`. `s` rises from 0 to
/// 1 with zero velocity and acceleration at both ends; before 0 it is 0 and
/// after `duration` it is held at 1.
#[inline]
pub fn quintic(t: f64, duration: f64) -> (f64, f64, f64) {
    if t <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if t >= duration {
        return (1.0, 0.0, 0.0);
    }
    let tau = t / duration;
    let (t2, t3) = (tau * tau, tau * tau * tau);
    let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
    let sd = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / duration;
    let sdd = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (duration * duration);
    (s, sd, sdd)
}

/// `q(t) = start + (target - start) s(t)` with the [`quintic`] timing over
/// `move_time`, then held at `target`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointMove {
    /// Start pose [rad].
    pub start: Vec<f64>,
    /// Target pose [rad].
    pub target: Vec<f64>,
    /// Duration of the move [s].
    pub move_time: f64,
}

impl JointMove {
    /// Writes the desired state at time `t` [s].
    #[inline]
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let (s, sd, sdd) = quintic(t, self.move_time);
        for j in 0..self.start.len() {
            let d = self.target[j] - self.start[j];
            // Exactly the target once held.
            q[j] = if s == 1.0 {
                self.target[j]
            } else {
                self.start[j] + d * s
            };
            qd[j] = d * sd;
            qdd[j] = d * sdd;
        }
    }

    /// Largest `|q_j - target_j|` [rad].
    pub fn final_error(&self, q: &[f64]) -> f64 {
        self.target
            .iter()
            .zip(q)
            .map(|(t, q)| (q - t).abs())
            .fold(0.0, f64::max)
    }
}
