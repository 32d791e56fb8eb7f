//! A tip move of a planar 2R or 3R arm (docs/model.md section 8): the tip
//! goes from the start pose's tip to a target point along the straight line
//! in (radius, angle) about the base, with quintic timing, then holds; for
//! three links the last link's absolute orientation moves with the same
//! timing. Joint angles come from closed-form inverse kinematics, joint
//! rates from `qd = J^-1 xd` and `qdd = J^-1 (xdd - Jd qd)`.

use std::f64::consts::TAU;

use super::planar_ik::{planar_tip, wrap, Elbow, PlanarArm};
use super::quintic::quintic;
use crate::num::trig::sin_cos;
use crate::num::{rounded, shown};

/// Poses with `|sin q_2|` below this are treated as singular: the Jacobian's
/// determinant is `l_1 l_2 sin q_2`, and joint rates grow as its inverse.
pub const SINGULAR_SIN: f64 = 0.01;

/// Path samples checked for reach and singularity, over the move.
const CHECKS: usize = 2000;

/// Why a tip path cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TipPathError {
    #[error("tip paths need a planar arm of 2 or 3 joints; this arm has {0}")]
    Arm(usize),
    #[error("link {link} has length {} m: a tip path needs every link of positive, finite length (the inverse kinematics divides by them)", shown(*length))]
    DegenerateLink { link: usize, length: f64 },
    #[error("the start pose is singular: q2 = {} rad (sin q2 = {:.2e}) leaves the arm straight or folded, where the inverse kinematics has no unique branch; start with the elbow bent (|sin q2| >= {SINGULAR_SIN})", shown(*q2), q2.sin())]
    StartSingular { q2: f64 },
    #[error("the start pose has its elbow {} (q2 = {} rad) but the elbow asked for is {}: the path would jump at t = 0; start from an elbow-{} pose or leave trajectory.elbow unset", start.as_str(), shown(*q2), asked.as_str(), asked.as_str())]
    Elbow { start: Elbow, asked: Elbow, q2: f64 },
    #[error("the target (radius {} m, angle {} rad{}) is outside the workspace: its wrist would be {} m from the shoulder, and links 1-2 reach strictly between {} and {} m{} (at either bound the arm is straight or folded, a singularity, so the bounds themselves are excluded)", shown(*radius), shown(*angle), orientation.map_or(String::new(), |o| format!(", tool orientation {} rad", shown(o))), rounded(*distance), rounded(reach.0), rounded(reach.1), tip_reach.map_or(String::new(), |(a, b)| format!("; with the tool pointing outward the tip reaches radii strictly between {} and {} m", rounded(a), rounded(b))))]
    TargetOutside {
        radius: f64,
        angle: f64,
        orientation: Option<f64>,
        distance: f64,
        reach: (f64, f64),
        tip_reach: Option<(f64, f64)>,
    },
    #[error("the path leaves the workspace at t = {} s: the wrist would be {} m from the shoulder, and links 1-2 reach between {} and {} m; choose a target or tool orientation that keeps the wrist in reach", rounded(*t), rounded(*distance), rounded(reach.0), rounded(reach.1))]
    LeavesWorkspace {
        t: f64,
        distance: f64,
        reach: (f64, f64),
    },
    #[error("the path passes through a singularity at t = {t:.4} s: joint 2 (the elbow) reaches q2 = {q2:.4} rad (sin q2 = {:.2e}), where the arm is straight or folded and the joint rates are unbounded; keep the target inside the reach or change the tool orientation", q2.sin())]
    Singular { t: f64, q2: f64 },
}

/// See the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct TipMove {
    arm: PlanarArm,
    start: Vec<f64>,
    /// (start, end) radius of the tip about the base [m].
    radius: (f64, f64),
    /// (start, end) angle of the tip about the base [rad]; the start in
    /// `[-pi, pi)`, the end as given (not wrapped).
    angle: (f64, f64),
    /// (start, end) orientation of the last link [rad] (three links only).
    orientation: (f64, f64),
    elbow: Elbow,
    /// Multiples of 2 pi that make the inverse kinematics at t = 0 return
    /// the start pose itself.
    offsets: [f64; 3],
    move_time: f64,
}

fn lerp(ends: (f64, f64), s: (f64, f64, f64)) -> (f64, f64, f64) {
    let d = ends.1 - ends.0;
    (ends.0 + d * s.0, d * s.1, d * s.2)
}

impl TipMove {
    /// The move from `start` [rad] to the point at `radius` [m] and `angle`
    /// [rad] about the base over `move_time` [s]. `orientation` [rad] is the
    /// last link's final absolute angle (three links; `None`: `angle`, the
    /// tool pointing outward). `elbow` defaults to the start pose's branch.
    /// Checks the whole path for reach and singularities.
    pub fn new(
        lengths: &[f64],
        start: &[f64],
        radius: f64,
        angle: f64,
        orientation: Option<f64>,
        elbow: Option<Elbow>,
        move_time: f64,
    ) -> Result<TipMove, TipPathError> {
        let n = lengths.len();
        if !matches!(n, 2 | 3) {
            return Err(TipPathError::Arm(n));
        }
        if let Some((j, &l)) = lengths
            .iter()
            .enumerate()
            .find(|(_, l)| !(l.is_finite() && **l > 0.0))
        {
            return Err(TipPathError::DegenerateLink {
                link: j + 1,
                length: l,
            });
        }
        let arm = PlanarArm::new(lengths);
        let q2 = start[1];
        if !(q2.sin().abs() >= SINGULAR_SIN) {
            return Err(TipPathError::StartSingular { q2 });
        }
        let start_elbow = Elbow::of(q2).expect("not singular");
        let elbow = elbow.unwrap_or(start_elbow);
        if elbow != start_elbow {
            return Err(TipPathError::Elbow {
                start: start_elbow,
                asked: elbow,
                q2,
            });
        }
        let (x0, y0) = planar_tip(lengths, start);
        let phi0 = if n == 3 {
            wrap(start.iter().sum())
        } else {
            0.0
        };
        let phi1 = if n == 3 {
            orientation.unwrap_or(angle)
        } else {
            0.0
        };
        let mut path = TipMove {
            arm,
            start: start.to_vec(),
            radius: ((x0 * x0 + y0 * y0).sqrt(), radius),
            angle: (y0.atan2(x0), angle),
            orientation: (phi0, phi1),
            elbow,
            offsets: [0.0; 3],
            move_time,
        };
        let at_start = path.pose(0.0).map_err(|u| TipPathError::LeavesWorkspace {
            t: 0.0,
            distance: u.distance,
            reach: path.arm.wrist_reach(),
        })?;
        for j in 0..n {
            path.offsets[j] = ((start[j] - at_start[j]) / TAU).round() * TAU;
        }
        let reach = path.arm.wrist_reach();
        if let Err(u) = path.pose(1.0) {
            let l3 = path.arm.l[2];
            return Err(TipPathError::TargetOutside {
                radius,
                angle,
                orientation: (n == 3).then_some(phi1),
                distance: u.distance,
                reach,
                tip_reach: (n == 3).then_some((reach.0 + l3, reach.1 + l3)),
            });
        }
        for i in 0..=CHECKS {
            let t = move_time * i as f64 / CHECKS as f64;
            match path.pose(quintic(t, move_time).0) {
                Err(u) => {
                    return Err(TipPathError::LeavesWorkspace {
                        t,
                        distance: u.distance,
                        reach,
                    })
                }
                Ok(q) if !(q[1].sin().abs() >= SINGULAR_SIN) => {
                    return Err(TipPathError::Singular { t, q2: q[1] })
                }
                Ok(_) => {}
            }
        }
        Ok(path)
    }

    /// The start pose [rad].
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// The target point `(x, y)` [m].
    pub fn target(&self) -> (f64, f64) {
        let (s, c) = sin_cos(self.angle.1);
        (self.radius.1 * c, self.radius.1 * s)
    }

    /// The joint angles at path parameter `s` (0 at the start, 1 at the
    /// target), with the 2 pi offsets fixed at construction.
    fn pose(&self, s: f64) -> Result<[f64; 3], super::planar_ik::Unreachable> {
        let r = self.radius.0 + (self.radius.1 - self.radius.0) * s;
        let a = self.angle.0 + (self.angle.1 - self.angle.0) * s;
        let phi = self.orientation.0 + (self.orientation.1 - self.orientation.0) * s;
        let (sa, ca) = sin_cos(a);
        let mut q = self.arm.inverse(r * ca, r * sa, phi, self.elbow, a)?;
        for j in 0..self.arm.n {
            q[j] += self.offsets[j];
        }
        Ok(q)
    }

    /// Writes the desired state at time `t` [s]. Allocates nothing.
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let n = self.arm.n;
        let timing = quintic(t, self.move_time);
        let (r, rd, rdd) = lerp(self.radius, timing);
        let (a, ad, add) = lerp(self.angle, timing);
        let (phi, phid, phidd) = lerp(self.orientation, timing);
        let (sa, ca) = sin_cos(a);
        let x = [r * ca, r * sa];
        let xd = [rd * ca - r * ad * sa, rd * sa + r * ad * ca];
        let xdd = [
            rdd * ca - 2.0 * rd * ad * sa - r * add * sa - r * ad * ad * ca,
            rdd * sa + 2.0 * rd * ad * ca + r * add * ca - r * ad * ad * sa,
        ];
        // The path was checked on a fine grid when built; between its
        // samples the wrist can only graze the reach's boundary, so the
        // branch is clamped there rather than failed.
        let mut p = match self.arm.inverse(x[0], x[1], phi, self.elbow, a) {
            Ok(p) => p,
            Err(_) => self.arm.inverse_clamped(x[0], x[1], phi, self.elbow, a),
        };
        for j in 0..n {
            p[j] += self.offsets[j];
        }
        let v = self.arm.solve(&p, [xd[0], xd[1], phid]);
        let jd = self.arm.jdot_qd(&p, &v);
        let acc = self
            .arm
            .solve(&p, [xdd[0] - jd[0], xdd[1] - jd[1], phidd - jd[2]]);
        q[..n].copy_from_slice(&p[..n]);
        qd[..n].copy_from_slice(&v[..n]);
        qdd[..n].copy_from_slice(&acc[..n]);
    }

    /// Distance [m] from the tip at joint angles `q` to the target point.
    pub fn final_error(&self, q: &[f64]) -> f64 {
        let (x, y) = planar_tip(&self.arm.l[..self.arm.n], q);
        let (tx, ty) = self.target();
        (x - tx).hypot(y - ty)
    }

    pub(crate) fn key_values(&self, f: &mut impl FnMut(f64)) {
        self.arm.l.iter().chain(&self.start).for_each(|v| f(*v));
        for (a, b) in [self.radius, self.angle, self.orientation] {
            f(a);
            f(b);
        }
        f(if self.elbow == Elbow::Up { 1.0 } else { 0.0 });
        f(self.move_time);
    }
}
