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
use crate::dynamics::chain::{Chain, MAX_DOF};
use crate::dynamics::crba::crba;
use crate::dynamics::rnea::{rnea, Gravity};
use crate::dynamics::scalar::Real;
use crate::small_linalg::{cholesky_in_place, cholesky_solve};

/// How the joints are driven.
#[derive(Clone, Debug, PartialEq)]
pub enum Actuation {
    /// Torque sources.
    Ideal,
    /// One DC motor per joint.
    DcMotor(Vec<Motor>),
}

/// A dynamic model: linkage and actuation.
#[derive(Clone, Debug, PartialEq)]
pub struct DynModel {
    pub chain: Chain,
    pub actuation: Actuation,
}

/// The mass matrix of the model state failed to factor (not positive definite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularMass;

impl DynModel {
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
            Actuation::Ideal => rnea(&self.chain, pos, vel, acc, Gravity::On, u),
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
                rnea(
                    &self.chain,
                    &q[..n],
                    &qd[..n],
                    &qdd[..n],
                    Gravity::On,
                    &mut tau[..n],
                );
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
            Actuation::Ideal => crba(&self.chain, pos, out),
            Actuation::DcMotor(motors) => {
                let mut q = [0.0; MAX_DOF];
                for j in 0..n {
                    q[j] = pos[j] / motors[j].kg;
                }
                crba(&self.chain, &q[..n], out);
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
    pub fn forward(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> Result<(), SingularMass> {
        let n = self.dof();
        let (pos, vel) = x.split_at(n);
        let zero = [0.0; MAX_DOF];
        // rhs = u - inverse(pos, vel, 0)
        let mut bias = [0.0; MAX_DOF];
        self.inverse(pos, vel, &zero[..n], &mut bias[..n]);
        let mut acc = [0.0; MAX_DOF];
        for j in 0..n {
            acc[j] = self.input_gain(j) * (u[j] - bias[j]);
        }
        let mut mass = [0.0; MAX_DOF * MAX_DOF];
        self.mass(pos, &mut mass[..n * n]);
        cholesky_in_place(n, &mut mass[..n * n]).map_err(|_| SingularMass)?;
        cholesky_solve(n, &mass[..n * n], &mut acc[..n]);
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
        let mut c = [0.0; MAX_DOF];
        rnea(
            &self.chain,
            &q[..n],
            &qd[..n],
            &[0.0; MAX_DOF][..n],
            Gravity::On,
            &mut c[..n],
        );
        // (Jm + Kg^-1 M Kg^-1) thdd = Ki ia - Bm thd - Kg^-1 C
        let mut mass = [0.0; MAX_DOF * MAX_DOF];
        crba(&self.chain, &q[..n], &mut mass[..n * n]);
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
        cholesky_in_place(n, &mut mass[..n * n]).map_err(|_| SingularMass)?;
        cholesky_solve(n, &mass[..n * n], &mut acc[..n]);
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
