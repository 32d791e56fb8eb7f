//! One side's dynamic model (the controller's belief or the plant's truth):
//! the rigid linkage plus its actuation, in the model's own state coordinates.
//!
//! - Ideal actuators: state `[q; qd]` [rad, rad/s], control `tau` [N m] (eq. 1).
//! - DC motors: state `[theta_m; thd_m]` (motor side), control `ea` [V] (eq. 13):
//!   `ea = Ra/Ki (Jm thdd_m + Kg^-1 tau_rnea(q, qd, qdd) + Bm thd_m) + Kb thd_m`
//!   with `q = theta_m / Kg`.
//!
//! "Position" and "velocity" below mean the first and second halves of the
//! model state, whichever coordinates those are.

use crate::actuator::Motor;
use crate::dynamics::crba;
use crate::dynamics::planar_path as planar;
use crate::dynamics::Real;
use crate::dynamics::{rnea, Gravity};
use crate::dynamics::{Chain, MAX_DOF};
use crate::dynamics::{FixedPlanar, Planar};
use crate::small_linalg::solve_spd;

/// How the joints are driven.
#[derive(Clone, Debug, PartialEq)]
pub enum Actuation {
    /// Torque sources.
    Ideal,
    /// One DC motor per joint.
    DcMotor(Vec<Motor>),
}

/// A dynamic model: linkage and actuation. Its fields are private: the fast
/// paths derived from them at construction must stay in step.
#[derive(Clone, Debug, PartialEq)]
pub struct DynModel {
    chain: Chain,
    actuation: Actuation,
    /// The chain's planar fast path, when it is planar (derived from `chain`).
    planar: Option<Planar>,
    /// Fixed-size forward dynamics for planar models of 2 or 3 joints.
    fixed: Fixed,
}

/// The fixed-size kernels (derived from the model).
#[derive(Clone, Debug, PartialEq)]
enum Fixed {
    None,
    Two(Box<FixedPlanar<2>>),
    Three(Box<FixedPlanar<3>>),
}

/// The mass matrix of the model state failed to factor (not positive definite).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the mass matrix is not positive definite")]
pub struct SingularMass;

impl From<crate::small_linalg::NotPositiveDefinite> for SingularMass {
    fn from(_: crate::small_linalg::NotPositiveDefinite) -> Self {
        SingularMass
    }
}

impl DynModel {
    /// A model of `chain` driven by `actuation` (detects the planar fast path).
    pub fn new(chain: Chain, actuation: Actuation) -> Self {
        let planar = Planar::of(&chain);
        let motors = match &actuation {
            Actuation::Ideal => None,
            Actuation::DcMotor(m) => Some(m.as_slice()),
        };
        let fixed =
            match &planar {
                Some(pl) if pl.dof() == 2 => FixedPlanar::<2>::new(pl, motors)
                    .map_or(Fixed::None, |f| Fixed::Two(Box::new(f))),
                Some(pl) if pl.dof() == 3 => FixedPlanar::<3>::new(pl, motors)
                    .map_or(Fixed::None, |f| Fixed::Three(Box::new(f))),
                _ => Fixed::None,
            };
        DynModel {
            chain,
            actuation,
            planar,
            fixed,
        }
    }

    /// The same model on the general spatial algorithms (for cross-checks).
    pub fn without_fast_path(mut self) -> Self {
        self.planar = None;
        self.fixed = Fixed::None;
        self
    }

    /// The rigid linkage.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// How the joints are driven.
    pub fn actuation(&self) -> &Actuation {
        &self.actuation
    }

    /// Whether the planar fast path is in use.
    pub fn is_planar(&self) -> bool {
        self.planar.is_some()
    }

    /// Joint-space inverse dynamics (RNEA, or its planar form).
    #[inline]
    fn joint_torques<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T], tau: &mut [T]) {
        match &self.planar {
            Some(pl) => planar::rnea(pl, q, qd, qdd, true, tau),
            None => rnea(&self.chain, q, qd, qdd, Gravity::On, tau),
        }
    }

    /// Joint-space `M(q)` (CRBA, or its planar form).
    #[inline]
    fn joint_mass(&self, q: &[f64], m: &mut [f64]) {
        match &self.planar {
            Some(pl) => planar::mass(pl, q, m),
            None => crba(&self.chain, q, m),
        }
    }

    /// Joint-space `C(q, qd)` and `M(q)` together (one pass of trigonometry
    /// on the planar path).
    #[inline]
    fn joint_terms(&self, q: &[f64], qd: &[f64], bias: &mut [f64], m: &mut [f64]) {
        match &self.planar {
            Some(pl) => planar::bias_and_mass(pl, q, qd, bias, m),
            None => {
                let n = self.dof();
                rnea(&self.chain, q, qd, &[0.0; MAX_DOF][..n], Gravity::On, bias);
                crba(&self.chain, q, m);
            }
        }
    }

    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// The scale from joint to model coordinates per joint: `Kg` for DC motors, 1 for ideal.
    #[inline]
    pub fn scale(&self, j: usize) -> f64 {
        match &self.actuation {
            Actuation::Ideal => 1.0,
            Actuation::DcMotor(m) => m[j].kg,
        }
    }

    /// The control from model position, velocity and acceleration (the model's
    /// inverse dynamics). Generic so that dual numbers differentiate it.
    pub fn inverse<T: Real>(&self, pos: &[T], vel: &[T], acc: &[T], u: &mut [T]) {
        let n = self.dof();
        match &self.actuation {
            Actuation::Ideal => self.joint_torques(pos, vel, acc, u),
            Actuation::DcMotor(motors) => {
                let z = T::zero();
                let (mut q, mut qd, mut qdd) = ([z; MAX_DOF], [z; MAX_DOF], [z; MAX_DOF]);
                for j in 0..n {
                    let inv = 1.0 / motors[j].kg;
                    q[j] = pos[j].scale(inv);
                    qd[j] = vel[j].scale(inv);
                    qdd[j] = acc[j].scale(inv);
                }
                let mut tau = [z; MAX_DOF];
                self.joint_torques(&q[..n], &qd[..n], &qdd[..n], &mut tau[..n]);
                for j in 0..n {
                    let m = &motors[j];
                    let load = acc[j].scale(m.jm) + tau[j].scale(1.0 / m.kg) + vel[j].scale(m.bm);
                    u[j] = load.scale(m.ra / m.ki) + vel[j].scale(m.kb);
                }
            }
        }
    }

    /// The symmetric positive-definite part `Ms` of `∂u/∂acc = diag(1/g) Ms`
    /// (n×n row-major) at `pos`, `g` the [`input_gain`](Self::input_gain).
    /// Ideal: `M(q)`; DC motors: `M' = Jm + Kg^-1 M(q) Kg^-1` (so that
    /// `M'' = Ra Ki^-1 M'`, which is not symmetric when Ra/Ki differs by joint).
    pub fn mass(&self, pos: &[f64], out: &mut [f64]) {
        let n = self.dof();
        match &self.actuation {
            Actuation::Ideal => self.joint_mass(pos, out),
            Actuation::DcMotor(motors) => {
                let mut q = [0.0; MAX_DOF];
                for j in 0..n {
                    q[j] = pos[j] / motors[j].kg;
                }
                self.joint_mass(&q[..n], out);
                for i in 0..n {
                    for j in 0..n {
                        out[i * n + j] /= motors[i].kg * motors[j].kg;
                    }
                    out[i * n + i] += motors[i].jm;
                }
            }
        }
    }

    /// Per-joint gain from the control to the generalised force of
    /// [`mass`](Self::mass): `Ms acc = g ⊙ (u - bias)`. 1 for ideal, `Ki/Ra` for DC motors.
    #[inline]
    pub fn input_gain(&self, j: usize) -> f64 {
        match &self.actuation {
            Actuation::Ideal => 1.0,
            Actuation::DcMotor(m) => m[j].ki / m[j].ra,
        }
    }

    /// The model's state derivative `Xdot = f(X, u)` (2n). No allocation.
    ///
    /// One evaluation of the joint-space `C` and `M` (fused on the planar
    /// path), then the actuation: `Ms acc = g ⊙ (u − bias)` with the same
    /// `bias` and `Ms` as [`inverse`](Self::inverse) and [`mass`](Self::mass).
    pub fn forward(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> Result<(), SingularMass> {
        match &self.fixed {
            Fixed::Two(k) => return k.forward(x, u, xdot),
            Fixed::Three(k) => return k.forward(x, u, xdot),
            Fixed::None => {}
        }
        let n = self.dof();
        let (pos, vel) = x.split_at(n);
        let mut bias = [0.0; MAX_DOF];
        let mut mass = [0.0; MAX_DOF * MAX_DOF];
        let mut acc = [0.0; MAX_DOF];
        match &self.actuation {
            Actuation::Ideal => {
                self.joint_terms(pos, vel, &mut bias[..n], &mut mass[..n * n]);
                for j in 0..n {
                    acc[j] = u[j] - bias[j];
                }
            }
            Actuation::DcMotor(motors) => {
                let (mut q, mut qd) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
                for j in 0..n {
                    let inv = 1.0 / motors[j].kg;
                    q[j] = pos[j] * inv;
                    qd[j] = vel[j] * inv;
                }
                self.joint_terms(&q[..n], &qd[..n], &mut bias[..n], &mut mass[..n * n]);
                for i in 0..n {
                    let m = &motors[i];
                    for j in 0..n {
                        mass[i * n + j] /= m.kg * motors[j].kg;
                    }
                    mass[i * n + i] += m.jm;
                    // The voltage that holds acceleration at zero, as in `inverse`.
                    let load = bias[i] * (1.0 / m.kg) + vel[i] * m.bm;
                    let hold = load * (m.ra / m.ki) + vel[i] * m.kb;
                    acc[i] = (m.ki / m.ra) * (u[i] - hold);
                }
            }
        }
        solve_spd(n, &mut mass[..n * n], &mut acc[..n])?;
        xdot[..n].copy_from_slice(vel);
        xdot[n..2 * n].copy_from_slice(&acc[..n]);
        Ok(())
    }

    /// Plant with armature inductance (eqs. 2–3): state
    /// `[theta_m; thd_m; ia]` (3n), control `ea` [V]. DC motors only.
    pub fn forward_with_current(
        &self,
        x: &[f64],
        ea: &[f64],
        xdot: &mut [f64],
    ) -> Result<(), SingularMass> {
        let n = self.dof();
        let Actuation::DcMotor(motors) = &self.actuation else {
            unreachable!("inductance is only modelled for DC motors");
        };
        let (pos, rest) = x.split_at(n);
        let (vel, current) = rest.split_at(n);
        let (mut q, mut qd) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        for j in 0..n {
            q[j] = pos[j] / motors[j].kg;
            qd[j] = vel[j] / motors[j].kg;
        }
        // (Jm + Kg^-1 M Kg^-1) thdd = Ki ia - Bm thd - Kg^-1 C
        let mut c = [0.0; MAX_DOF];
        let mut mass = [0.0; MAX_DOF * MAX_DOF];
        self.joint_terms(&q[..n], &qd[..n], &mut c[..n], &mut mass[..n * n]);
        let mut acc = [0.0; MAX_DOF];
        for i in 0..n {
            let m = &motors[i];
            for j in 0..n {
                mass[i * n + j] /= m.kg * motors[j].kg;
            }
            mass[i * n + i] += m.jm;
            acc[i] = m.ki * current[i] - m.bm * vel[i] - c[i] / m.kg;
            xdot[2 * n + i] = (ea[i] - m.ra * current[i] - m.kb * vel[i]) / m.la;
        }
        solve_spd(n, &mut mass[..n * n], &mut acc[..n])?;
        xdot[..n].copy_from_slice(vel);
        xdot[n..2 * n].copy_from_slice(&acc[..n]);
        Ok(())
    }

    /// Voltage limits (clipping), if any.
    pub fn limit(&self, j: usize) -> Option<f64> {
        match &self.actuation {
            Actuation::Ideal => None,
            Actuation::DcMotor(m) => Some(m[j].vmax),
        }
    }
}
