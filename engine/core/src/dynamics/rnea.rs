//! Recursive Newton–Euler inverse dynamics: `tau = M(q) qdd + C(q, qd)`,
//! where `C` holds Coriolis, centrifugal, gravity and link-side viscous
//! friction torques. Generic over [`Real`] so that dual numbers give exact
//! derivatives through the same code.

use super::chain::{Chain, MAX_DOF};
use super::spatial::{add, cross, cross_c, cst3, mul_c, mul_ct, rz, rz_t, scale, zero3, Vec3};
use crate::num::Real;

/// Whether the base accelerates against gravity (`tau` includes gravity).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gravity {
    On,
    Off,
}

/// Joint torques [N m] for positions `q` [rad], velocities `qd` [rad/s] and
/// accelerations `qdd` [rad/s^2]; writes `tau` (length n). No allocation.
pub fn rnea<T: Real>(chain: &Chain, q: &[T], qd: &[T], qdd: &[T], gravity: Gravity, tau: &mut [T]) {
    let n = chain.dof();
    debug_assert!(
        n <= MAX_DOF && q.len() == n && qd.len() == n && qdd.len() == n && tau.len() == n
    );
    let z = T::zero();
    let mut cos = [z; MAX_DOF];
    let mut sin = [z; MAX_DOF];
    let mut force = [zero3::<T>(); MAX_DOF];
    let mut moment = [zero3::<T>(); MAX_DOF];

    // Forward pass: velocities and accelerations of each body in its frame.
    let mut w: Vec3<T> = zero3();
    let mut wd: Vec3<T> = zero3();
    let mut a: Vec3<T> = match gravity {
        Gravity::On => cst3([-chain.gravity[0], -chain.gravity[1], -chain.gravity[2]]),
        Gravity::Off => zero3(),
    };
    for i in 0..n {
        let joint = &chain.joints[i];
        let body = &chain.bodies[i];
        let (c, s) = (q[i].cos(), q[i].sin());
        cos[i] = c;
        sin[i] = s;
        // Linear acceleration of this joint's origin, in the parent frame.
        let a_origin = add(
            a,
            add(
                cross_c_rev(wd, joint.origin),
                cross(w, cross_c_rev(w, joint.origin)),
            ),
        );
        // Into the body frame: R = R_fix Rz(q), Rᵀ v = Rz(q)ᵀ (R_fixᵀ v).
        let w_parent = rz_t(c, s, mul_ct(&joint.rotation, w));
        let wd_parent = rz_t(c, s, mul_ct(&joint.rotation, wd));
        a = rz_t(c, s, mul_ct(&joint.rotation, a_origin));
        w = [w_parent[0], w_parent[1], w_parent[2] + qd[i]];
        // wd = Rᵀ wd_parent + (Rᵀ w_parent) × z qd + z qdd
        let wxz = [w_parent[1] * qd[i], -(w_parent[0] * qd[i]), z];
        wd = [
            wd_parent[0] + wxz[0],
            wd_parent[1] + wxz[1],
            wd_parent[2] + qdd[i],
        ];

        let com = body.com;
        let a_com = add(a, add(cross_c_rev(wd, com), cross(w, cross_c_rev(w, com))));
        force[i] = scale(a_com, T::cst(body.mass));
        let iw = mul_c(&body.inertia, w);
        let iwd = mul_c(&body.inertia, wd);
        moment[i] = add(iwd, cross(w, iw));
    }

    // Backward pass: forces transmitted through each joint, torques about z.
    let mut f_child: Vec3<T> = zero3();
    let mut n_child: Vec3<T> = zero3();
    for i in (0..n).rev() {
        let body = &chain.bodies[i];
        let mut f = force[i];
        let mut m = add(moment[i], cross_c(body.com, force[i]));
        if i + 1 < n {
            let child = &chain.joints[i + 1];
            // Child's frame in this one: R = R_fix Rz(q_child).
            let fc = mul_c(&child.rotation, rz(cos[i + 1], sin[i + 1], f_child));
            let nc = mul_c(&child.rotation, rz(cos[i + 1], sin[i + 1], n_child));
            f = add(f, fc);
            m = add(m, add(nc, cross_c(child.origin, fc)));
        }
        tau[i] = m[2] + qd[i].scale(chain.friction.get(i).copied().unwrap_or(0.0));
        f_child = f;
        n_child = m;
    }
}

/// `v × c` for a constant `c`.
#[inline(always)]
fn cross_c_rev<T: Real>(v: Vec3<T>, c: [f64; 3]) -> Vec3<T> {
    let r = cross_c(c, v);
    [-r[0], -r[1], -r[2]]
}
