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

use crate::dynamics::crba;
use crate::dynamics::planar_path as planar;
use crate::dynamics::Chain;
use crate::dynamics::Planar;
use crate::dynamics::{planar_two_link, with_joints, PlanarKinematics};
use crate::dynamics::{rnea, Gravity};
use crate::dynamics::{spatial_bias_and_mass, Spatial};
use crate::model::actuator::Motor;
use crate::num::Real;
use crate::MAX_DOF;

use crate::linalg::cholesky::{solve_spd, solve_spd_lanes};
use crate::num::Lane;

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
    /// The fused spatial fast path, for every other chain (derived from
    /// `chain`; `None` only after [`DynModel::without_fast_path`]).
    spatial: Option<Spatial>,
    /// The actuation's constants in the form the hot loop uses (derived from
    /// `actuation`).
    side: ModelSide,
}

/// The map between joint space and the model state, precomputed once per
/// model so that no evaluation divides: the one place the motor-side mass
/// transform lives. With `s_j` the joint → model scale (Kg, or 1):
///
/// - joint coordinates: `q = pos ⊙ inv_scale`, `qd = vel ⊙ inv_scale`;
/// - `Ms = M(q) ⊙ mass_scale + diag(rotor)`, `mass_scale_ij = 1 / (s_i s_j)`;
/// - `Ms acc = gain ⊙ u − inv_scale ⊙ C(q, qd) − damping ⊙ vel`.
///
/// DC motors: `rotor = Jm`, `gain = Ki/Ra`, `damping = Bm + Ki Kb/Ra` (eq. 13
/// solved for the acceleration); ideal actuators: 1, 0, 1, 0 (so every
/// product is exact and eq. 1 comes out unchanged).
///
/// Generic over the lane type: `f64` for one model, [`crate::Lanes`] for a
/// batch of plants ([`ModelSide::lanes`]).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ModelSide<T = f64> {
    pub(crate) inv_scale: [T; MAX_DOF],
    /// Row-major n×n.
    mass_scale: [T; MAX_DOF * MAX_DOF],
    rotor: [T; MAX_DOF],
    pub(crate) gain: [T; MAX_DOF],
    damping: [T; MAX_DOF],
}

impl ModelSide {
    /// One model side per lane (`each[l]`, the last repeated into unused lanes).
    pub(crate) fn lanes<L: Lane>(each: &[&ModelSide]) -> ModelSide<L> {
        let at = |l: usize| each[l.min(each.len() - 1)];
        let per = |f: &dyn Fn(&ModelSide) -> &[f64], i: usize| L::gather(|l| f(at(l))[i]);
        ModelSide {
            inv_scale: std::array::from_fn(|i| per(&|m| &m.inv_scale, i)),
            mass_scale: std::array::from_fn(|i| per(&|m| &m.mass_scale, i)),
            rotor: std::array::from_fn(|i| per(&|m| &m.rotor, i)),
            gain: std::array::from_fn(|i| per(&|m| &m.gain, i)),
            damping: std::array::from_fn(|i| per(&|m| &m.damping, i)),
        }
    }

    fn of(actuation: &Actuation, n: usize) -> Self {
        let mut side = ModelSide {
            inv_scale: [1.0; MAX_DOF],
            mass_scale: [1.0; MAX_DOF * MAX_DOF],
            rotor: [0.0; MAX_DOF],
            gain: [1.0; MAX_DOF],
            damping: [0.0; MAX_DOF],
        };
        if let Actuation::DcMotor(m) = actuation {
            for i in 0..n {
                side.inv_scale[i] = 1.0 / m[i].kg;
                for j in 0..n {
                    side.mass_scale[i * n + j] = 1.0 / (m[i].kg * m[j].kg);
                }
                side.rotor[i] = m[i].jm;
                side.gain[i] = m[i].ki / m[i].ra;
                side.damping[i] = m[i].bm + m[i].ki * m[i].kb / m[i].ra;
            }
        }
        side
    }
}

impl<T: Lane> ModelSide<T> {
    /// Joint-space `M` (n×n, in place) → the model state's `Ms`.
    #[inline(always)]
    pub(crate) fn mass(&self, n: usize, m: &mut [T]) {
        for i in 0..n {
            for j in 0..n {
                m[i * n + j] = m[i * n + j] * self.mass_scale[i * n + j];
            }
            m[i * n + i] += self.rotor[i];
        }
    }

    /// The right-hand side `gain u − inv_scale C − damping vel` of joint `j`.
    #[inline(always)]
    fn rhs(&self, j: usize, u: T, bias: T, vel: T) -> T {
        self.gain[j] * u - bias * self.inv_scale[j] - self.damping[j] * vel
    }
}

/// A fixed-size kernel for the joint-space bias `C(q, qd)` and mass matrix
/// `M(q)` of `N` joints, on every lane of `T`: the planar one or the fused
/// spatial one.
pub(crate) trait JointTerms<T: Lane, const N: usize> {
    fn bias_and_mass(&self, q: &[T; N], qd: &[T; N], bias: &mut [T; N], m: &mut [T]);
}

impl<T: Lane, const N: usize> JointTerms<T, N> for Planar<T> {
    #[inline(always)]
    fn bias_and_mass(&self, q: &[T; N], qd: &[T; N], bias: &mut [T; N], m: &mut [T]) {
        // Two joints (planar2r, the paper's arm) in closed form; N is a
        // constant, so the branch is resolved at compile time.
        if N == 2 {
            planar_two_link(self, q, qd, bias, m);
            return;
        }
        let k = PlanarKinematics::<T, N>::of(self, q);
        k.rnea(self, qd, None, true, bias);
        k.mass(self, m);
    }
}

impl<T: Lane, const N: usize> JointTerms<T, N> for Spatial<T> {
    #[inline(always)]
    fn bias_and_mass(&self, q: &[T; N], qd: &[T; N], bias: &mut [T; N], m: &mut [T]) {
        spatial_bias_and_mass::<T, N>(self, q, qd, bias, m);
    }
}

/// Forward dynamics of a model of `N` joints on every lane: a fixed-size
/// kernel, then the model side. Returns the lanes whose mass matrix was not
/// positive definite. The one implementation: a single model is the
/// one-lane case.
#[inline(always)]
pub(crate) fn forward_lanes<T: Lane, K: JointTerms<T, N>, const N: usize>(
    side: &ModelSide<T>,
    kernel: &K,
    x: &[T],
    u: &[T],
    xdot: &mut [T],
) -> u32 {
    let (pos, vel) = (&x[..N], &x[N..2 * N]);
    let (mut q, mut qd) = ([T::zero(); N], [T::zero(); N]);
    for i in 0..N {
        q[i] = pos[i] * side.inv_scale[i];
        qd[i] = vel[i] * side.inv_scale[i];
    }
    let mut bias = [T::zero(); N];
    let mut ms = [[T::zero(); N]; N];
    kernel.bias_and_mass(&q, &qd, &mut bias, ms.as_flattened_mut());
    side.mass(N, ms.as_flattened_mut());
    let mut acc = [T::zero(); N];
    for i in 0..N {
        acc[i] = side.rhs(i, u[i], bias[i], vel[i]);
    }
    let bad = solve_spd_lanes(N, ms.as_flattened_mut(), &mut acc);
    xdot[..N].copy_from_slice(vel);
    xdot[N..2 * N].copy_from_slice(&acc);
    bad
}

#[inline]
fn forward_planar<const N: usize>(
    model: &DynModel,
    pl: &Planar,
    x: &[f64],
    u: &[f64],
    xdot: &mut [f64],
) -> Result<(), SingularMass> {
    match forward_lanes::<f64, Planar, N>(&model.side, pl, x, u, xdot) {
        0 => Ok(()),
        _ => Err(SingularMass),
    }
}

#[inline]
fn forward_spatial<const N: usize>(
    model: &DynModel,
    sp: &Spatial,
    x: &[f64],
    u: &[f64],
    xdot: &mut [f64],
) -> Result<(), SingularMass> {
    match forward_lanes::<f64, Spatial, N>(&model.side, sp, x, u, xdot) {
        0 => Ok(()),
        _ => Err(SingularMass),
    }
}

/// The mass matrix of the model state failed to factor (not positive definite).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the mass matrix is not positive definite")]
pub struct SingularMass;

impl From<crate::linalg::cholesky::NotPositiveDefinite> for SingularMass {
    fn from(_: crate::linalg::cholesky::NotPositiveDefinite) -> Self {
        SingularMass
    }
}

impl DynModel {
    /// A model of `chain` driven by `actuation` (detects the planar fast path).
    pub fn new(chain: Chain, actuation: Actuation) -> Self {
        let planar = Planar::of(&chain);
        let spatial = if planar.is_none() {
            Spatial::lanes::<f64>(&[&chain])
        } else {
            None
        };
        let side = ModelSide::of(&actuation, chain.dof());
        DynModel {
            chain,
            actuation,
            planar,
            spatial,
            side,
        }
    }

    /// The same model on the general spatial algorithms (for cross-checks).
    pub fn without_fast_path(mut self) -> Self {
        self.planar = None;
        self.spatial = None;
        self
    }

    /// The planar fast path's description, when the chain is planar.
    pub(crate) fn planar(&self) -> Option<&Planar> {
        self.planar.as_ref()
    }

    /// The fused spatial fast path's description, when there is one.
    pub(crate) fn spatial(&self) -> Option<&Spatial> {
        self.spatial.as_ref()
    }

    /// The motor-side constants of the hot loop.
    pub(crate) fn side(&self) -> &ModelSide {
        &self.side
    }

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

    /// Whether the fused spatial kernel is in use (every non-planar chain,
    /// 1 to 12 joints, unless built [`without_fast_path`](Self::without_fast_path)).
    pub fn is_fused_spatial(&self) -> bool {
        self.spatial.is_some()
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
                    let inv = self.side.inv_scale[j];
                    q[j] = pos[j].scale(inv);
                    qd[j] = vel[j].scale(inv);
                    qdd[j] = acc[j].scale(inv);
                }
                let mut tau = [z; MAX_DOF];
                self.joint_torques(&q[..n], &qd[..n], &qdd[..n], &mut tau[..n]);
                for j in 0..n {
                    let m = &motors[j];
                    let load = acc[j].scale(m.jm)
                        + tau[j].scale(self.side.inv_scale[j])
                        + vel[j].scale(m.bm);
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
        let mut q = [0.0; MAX_DOF];
        for j in 0..n {
            q[j] = pos[j] * self.side.inv_scale[j];
        }
        self.joint_mass(&q[..n], out);
        self.side.mass(n, out);
    }

    /// Per-joint gain from the control to the generalised force of
    /// [`mass`](Self::mass): `Ms acc = g ⊙ (u - bias)`. 1 for ideal, `Ki/Ra` for DC motors.
    #[inline]
    pub fn input_gain(&self, j: usize) -> f64 {
        self.side.gain[j]
    }

    /// The model's state derivative `Xdot = f(X, u)` (2n). No allocation.
    ///
    /// One evaluation of the joint-space `C` and `M` (fused on the planar
    /// path), then the actuation: `Ms acc = g ⊙ (u − bias)` with the same
    /// `bias` and `Ms` as [`inverse`](Self::inverse) and [`mass`](Self::mass).
    pub fn forward(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> Result<(), SingularMass> {
        if let Some(pl) = &self.planar {
            return with_joints!(pl.dof(), forward_planar(self, pl, x, u, xdot));
        }
        if let Some(sp) = &self.spatial {
            return with_joints!(sp.dof(), forward_spatial(self, sp, x, u, xdot));
        }
        let n = self.dof();
        let (pos, vel) = x.split_at(n);
        let mut bias = [0.0; MAX_DOF];
        let mut mass = [0.0; MAX_DOF * MAX_DOF];
        self.model_terms(pos, vel, &mut bias[..n], &mut mass[..n * n]);
        let mut acc = [0.0; MAX_DOF];
        for j in 0..n {
            acc[j] = self.side.rhs(j, u[j], bias[j], vel[j]);
        }
        solve_spd(n, &mut mass[..n * n], &mut acc[..n])?;
        xdot[..n].copy_from_slice(vel);
        xdot[n..2 * n].copy_from_slice(&acc[..n]);
        Ok(())
    }

    /// The joint-space bias `C(q, qd)` and the model state's mass matrix
    /// `Ms` at model position and velocity `pos`, `vel` (general path: the
    /// joint coordinates, then `joint_terms`, then the motor side).
    fn model_terms(&self, pos: &[f64], vel: &[f64], bias: &mut [f64], mass: &mut [f64]) {
        let n = self.dof();
        let (mut q, mut qd) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        for j in 0..n {
            q[j] = pos[j] * self.side.inv_scale[j];
            qd[j] = vel[j] * self.side.inv_scale[j];
        }
        self.joint_terms(&q[..n], &qd[..n], bias, mass);
        self.side.mass(n, mass);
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
        // (Jm + Kg^-1 M Kg^-1) thdd = Ki ia - Bm thd - Kg^-1 C
        let mut c = [0.0; MAX_DOF];
        let mut mass = [0.0; MAX_DOF * MAX_DOF];
        self.model_terms(pos, vel, &mut c[..n], &mut mass[..n * n]);
        let mut acc = [0.0; MAX_DOF];
        for i in 0..n {
            let m = &motors[i];
            acc[i] = m.ki * current[i] - m.bm * vel[i] - c[i] * self.side.inv_scale[i];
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
