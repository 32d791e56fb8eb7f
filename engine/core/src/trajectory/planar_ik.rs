//! Closed-form kinematics of planar 2R and 3R arms (docs/model.md section 8):
//! the tip's position from the joint angles, the joint angles from the tip's
//! task coordinates, and the task Jacobian `J` with its `Jd qd` term.
//!
//! Conventions: `q_1` from +x, `q_i` relative to the previous link,
//! `th_i = q_1 + … + q_i` the absolute angle of link i; the tip is the end of
//! the last link. The task is `(x, y)` for two joints and `(x, y, phi)` for
//! three, `phi = th_3` the last link's absolute orientation.

use crate::num::trig::sin_cos;

/// Which of the two inverse-kinematics branches: `Up` is `q_2` in `(-pi, 0)`
/// (the elbow on the counter-clockwise side of the line from the shoulder to
/// the wrist), `Down` is `q_2` in `(0, pi)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Elbow {
    Up,
    Down,
}

impl Elbow {
    /// The branch a pose is on (`None` when `sin q_2 = 0`: a straight or
    /// folded arm is on neither).
    pub fn of(q2: f64) -> Option<Elbow> {
        let s = q2.sin();
        (s != 0.0).then_some(if s < 0.0 { Elbow::Up } else { Elbow::Down })
    }

    /// Every branch's name, in the order of [`Elbow::as_str`].
    pub const NAMES: [&'static str; 2] = ["up", "down"];

    /// The branch of a name (`up`, `down`).
    pub fn from_name(name: &str) -> Option<Self> {
        [Elbow::Up, Elbow::Down]
            .into_iter()
            .find(|e| e.as_str() == name)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Elbow::Up => "up",
            Elbow::Down => "down",
        }
    }
}

/// The tip position `(x, y)` [m] of a planar chain with link lengths
/// `lengths` [m] at joint angles `q` [rad].
pub fn planar_tip(lengths: &[f64], q: &[f64]) -> (f64, f64) {
    let (mut th, mut x, mut y) = (0.0, 0.0, 0.0);
    for (l, qi) in lengths.iter().zip(q) {
        th += qi;
        let (s, c) = sin_cos(th);
        x += l * c;
        y += l * s;
    }
    (x, y)
}

/// `((x + pi) mod 2 pi) - pi`, into `[-pi, pi)`.
pub(crate) fn wrap(x: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (x + PI).rem_euclid(TAU) - PI
}

/// A planar arm of 2 or 3 links.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PlanarArm {
    /// Link lengths [m]; `l[2]` is 0 for two links.
    pub l: [f64; 3],
    /// 2 or 3.
    pub n: usize,
}

/// The wrist (end of link 2) is `distance` [m] from the shoulder, outside
/// what links 1–2 reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Unreachable {
    pub distance: f64,
}

impl PlanarArm {
    pub fn new(lengths: &[f64]) -> Self {
        assert!(
            matches!(lengths.len(), 2 | 3),
            "planar IK is for 2 or 3 links"
        );
        let mut l = [0.0; 3];
        l[..lengths.len()].copy_from_slice(lengths);
        PlanarArm {
            l,
            n: lengths.len(),
        }
    }

    /// The range `[|l1 - l2|, l1 + l2]` [m] of wrist distances links 1–2 reach.
    pub fn wrist_reach(&self) -> (f64, f64) {
        ((self.l[0] - self.l[1]).abs(), self.l[0] + self.l[1])
    }

    /// The wrist point for the tip at `(x, y)` with orientation `phi`.
    pub fn wrist(&self, x: f64, y: f64, phi: f64) -> (f64, f64) {
        if self.n == 3 {
            let (s, c) = sin_cos(phi);
            (x - self.l[2] * c, y - self.l[2] * s)
        } else {
            (x, y)
        }
    }

    /// Joint angles for the tip at `(x, y)` (and orientation `phi` for three
    /// links) on branch `elbow`. `heading` [rad] is an angle close to the
    /// wrist's direction (the path's own, unwrapped): `q_1` is taken
    /// continuous with it rather than in `(-pi, pi]`.
    pub fn inverse(
        &self,
        x: f64,
        y: f64,
        phi: f64,
        elbow: Elbow,
        heading: f64,
    ) -> Result<[f64; 3], Unreachable> {
        let (wx, wy) = self.wrist(x, y, phi);
        let d2 = wx * wx + wy * wy;
        let c2 = self.elbow_cosine(d2);
        if !(c2.abs() <= 1.0) {
            return Err(Unreachable {
                distance: d2.sqrt(),
            });
        }
        Ok(self.branch(wx, wy, c2, phi, elbow, heading))
    }

    /// [`PlanarArm::inverse`] with `cos q_2` clamped into `[-1, 1]`: the
    /// nearest pose when the wrist is (by rounding) just out of reach.
    pub fn inverse_clamped(
        &self,
        x: f64,
        y: f64,
        phi: f64,
        elbow: Elbow,
        heading: f64,
    ) -> [f64; 3] {
        let (wx, wy) = self.wrist(x, y, phi);
        let c2 = self.elbow_cosine(wx * wx + wy * wy).clamp(-1.0, 1.0);
        self.branch(wx, wy, c2, phi, elbow, heading)
    }

    /// `cos q_2` for the wrist at squared distance `d2` from the shoulder.
    fn elbow_cosine(&self, d2: f64) -> f64 {
        let [l1, l2, _] = self.l;
        (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    }

    fn branch(&self, wx: f64, wy: f64, c2: f64, phi: f64, elbow: Elbow, heading: f64) -> [f64; 3] {
        let [l1, l2, _] = self.l;
        let s2 = match elbow {
            Elbow::Up => -(1.0 - c2 * c2).sqrt(),
            Elbow::Down => (1.0 - c2 * c2).sqrt(),
        };
        let q2 = s2.atan2(c2);
        let alpha = heading + wrap(wy.atan2(wx) - heading);
        let q1 = alpha - (l2 * s2).atan2(l1 + l2 * c2);
        let q3 = if self.n == 3 { phi - q1 - q2 } else { 0.0 };
        [q1, q2, q3]
    }

    /// The task Jacobian at `q`, rows x, y (and phi), one column per joint.
    fn jacobian(&self, q: &[f64; 3]) -> [[f64; 3]; 3] {
        let (mut th, mut sc) = (0.0, [(0.0, 0.0); 3]);
        for i in 0..self.n {
            th += q[i];
            sc[i] = sin_cos(th);
        }
        let mut j = [[0.0; 3]; 3];
        for i in 0..self.n {
            for k in i..self.n {
                j[0][i] -= self.l[k] * sc[k].0;
                j[1][i] += self.l[k] * sc[k].1;
            }
            if self.n == 3 {
                j[2][i] = 1.0;
            }
        }
        j
    }

    /// `J(q)^-1 v` by Cramer's rule; `v` has `n` entries.
    pub fn solve(&self, q: &[f64; 3], v: [f64; 3]) -> [f64; 3] {
        let j = self.jacobian(q);
        if self.n == 2 {
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            return [
                (v[0] * j[1][1] - j[0][1] * v[1]) / det,
                (j[0][0] * v[1] - v[0] * j[1][0]) / det,
                0.0,
            ];
        }
        let det3 = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let det = det3(&j);
        let mut out = [0.0; 3];
        for c in 0..3 {
            let mut m = j;
            for r in 0..3 {
                m[r][c] = v[r];
            }
            out[c] = det3(&m) / det;
        }
        out
    }

    /// `Jd(q, qd) qd`: the task acceleration at zero joint acceleration.
    pub fn jdot_qd(&self, q: &[f64; 3], qd: &[f64; 3]) -> [f64; 3] {
        let (mut th, mut thd) = (0.0, 0.0);
        let mut out = [0.0; 3];
        for i in 0..self.n {
            th += q[i];
            thd += qd[i];
            let (s, c) = sin_cos(th);
            out[0] -= self.l[i] * c * thd * thd;
            out[1] -= self.l[i] * s * thd * thd;
        }
        out
    }
}
