//! A fused fast path for planar chains (every joint axis parallel to the base
//! z axis, gravity in the x–y plane): joint-space dynamics in 2D, with one
//! sine/cosine per joint shared by `M(q)` and `C(q, qd)`.
//!
//! Same physics as the spatial RNEA/CRBA (tests hold them equal to 1e-12);
//! about an order of magnitude less arithmetic for n = 2 or 3.
//!
//! One kernel ([`Kinematics`] with its `rnea` and `mass`), generic over the
//! scalar (values or dual numbers) and over the joint count as a constant, so
//! that every size gets fixed-size arrays and unrolled loops; run-time joint
//! counts dispatch to it through `with_joints!`.
//!
//! World-frame formulation. Joint i sits at `p_i`; body i has absolute angle
//! `th_i = q_1 + … + q_i`, centre of mass `c_i`, mass `m_i`, inertia `I_i`
//! about `c_i`. Then
//! - `M_ij = Σ_{k ≥ max(i,j)} m_k (c_k − p_i)·(c_k − p_j) + I_k`
//! - RNEA with accelerations `a(p) = a(p_i) + α_i ⊥(p − p_i) − ω_i² (p − p_i)`.

use super::chain::{Chain, MAX_DOF};
use crate::num::Lane;
use crate::num::{Real, Scale};

/// The planar description of a chain, when it is one. Fixed-capacity
/// arrays (entries past `dof()` are zero), so the kernel's loads need no
/// pointer chase and no bounds check. The inertial parameters are of type
/// `P`: `f64`, or one value per lane for a batch of plants
/// ([`Planar::lanes`]); the geometry is shared.
#[derive(Clone, Debug, PartialEq)]
pub struct Planar<P = f64> {
    n: usize,
    /// Joint i's origin in body i−1's frame (x, y) [m].
    pub origin: [[f64; 2]; MAX_DOF],
    /// Body i's centre of mass in its frame (x, y) [m].
    pub com: [[P; 2]; MAX_DOF],
    pub mass: [P; MAX_DOF],
    /// Inertia about the centre of mass, about z [kg m^2].
    pub inertia: [P; MAX_DOF],
    pub friction: [P; MAX_DOF],
    /// Gravity (x, y) [m/s^2].
    pub gravity: [f64; 2],
}

impl<P> Planar<P> {
    pub fn dof(&self) -> usize {
        self.n
    }
}

impl Planar {
    /// One planar chain per lane (`each[l]`, the last repeated into unused
    /// lanes), all of the same geometry: `None` if their joint counts,
    /// origins or gravity differ.
    pub fn lanes<L: Lane>(each: &[&Planar]) -> Option<Planar<L>> {
        let first = each.first()?;
        if each
            .iter()
            .any(|p| p.n != first.n || p.origin != first.origin || p.gravity != first.gravity)
        {
            return None;
        }
        let at = |l: usize| each[l.min(each.len() - 1)];
        let z = L::default();
        let mut out = Planar {
            n: first.n,
            origin: first.origin,
            com: [[z; 2]; MAX_DOF],
            mass: [z; MAX_DOF],
            inertia: [z; MAX_DOF],
            friction: [z; MAX_DOF],
            gravity: first.gravity,
        };
        for i in 0..first.n {
            out.com[i] = [
                L::gather(|l| at(l).com[i][0]),
                L::gather(|l| at(l).com[i][1]),
            ];
            out.mass[i] = L::gather(|l| at(l).mass[i]);
            out.inertia[i] = L::gather(|l| at(l).inertia[i]);
            out.friction[i] = L::gather(|l| at(l).friction[i]);
        }
        Some(out)
    }

    /// The planar form of `chain`, if every joint frame is unrotated
    /// (axes parallel to base z) and gravity has no z component.
    pub fn of(chain: &Chain) -> Option<Planar> {
        let identity = |r: &[[f64; 3]; 3]| {
            (0..3).all(|i| (0..3).all(|j| r[i][j] == if i == j { 1.0 } else { 0.0 }))
        };
        if chain.gravity[2] != 0.0 || !chain.joints.iter().all(|j| identity(&j.rotation)) {
            return None;
        }
        let n = chain.dof();
        let mut pl = Planar {
            n,
            origin: [[0.0; 2]; MAX_DOF],
            com: [[0.0; 2]; MAX_DOF],
            mass: [0.0; MAX_DOF],
            inertia: [0.0; MAX_DOF],
            friction: [0.0; MAX_DOF],
            gravity: [chain.gravity[0], chain.gravity[1]],
        };
        for (i, (j, b)) in chain.joints.iter().zip(&chain.bodies).enumerate() {
            pl.origin[i] = [j.origin[0], j.origin[1]];
            pl.com[i] = [b.com[0], b.com[1]];
            pl.mass[i] = b.mass;
            pl.inertia[i] = b.inertia[2][2];
            pl.friction[i] = chain.friction.get(i).copied().unwrap_or(0.0);
        }
        Some(pl)
    }
}

/// Calls `$f::<G.., N>(args)` (`$f[G..](args)`) for the joint count `$n` (1 to `MAX_DOF`): the
/// one planar kernel, instantiated at the size the model has.
macro_rules! with_joints {
    ($n:expr, $f:ident($($arg:expr),*)) => {
        $crate::dynamics::with_joints!($n, $f[]($($arg),*))
    };
    ($n:expr, $f:ident[$($g:ty),*]($($arg:expr),*)) => {
        match $n {
            1 => $f::<$($g,)* 1>($($arg),*),
            2 => $f::<$($g,)* 2>($($arg),*),
            3 => $f::<$($g,)* 3>($($arg),*),
            4 => $f::<$($g,)* 4>($($arg),*),
            5 => $f::<$($g,)* 5>($($arg),*),
            6 => $f::<$($g,)* 6>($($arg),*),
            7 => $f::<$($g,)* 7>($($arg),*),
            8 => $f::<$($g,)* 8>($($arg),*),
            9 => $f::<$($g,)* 9>($($arg),*),
            10 => $f::<$($g,)* 10>($($arg),*),
            11 => $f::<$($g,)* 11>($($arg),*),
            12 => $f::<$($g,)* 12>($($arg),*),
            n => unreachable!("planar chains have 1 to {} joints, not {n}", $crate::dynamics::MAX_DOF),
        }
    };
}
pub(crate) use with_joints;

/// Positions of the joints and centres of mass of an `N`-joint planar chain
/// at angles `q`: the one place planar kinematics is computed.
pub(crate) struct Kinematics<T, const N: usize> {
    /// Joint origins `p_i`; `p[i + 1]` is where body i carries the next joint.
    p: [[T; 2]; N],
    /// Centres of mass `c_i`.
    c: [[T; 2]; N],
}

impl<T: Real, const N: usize> Kinematics<T, N> {
    /// Forward kinematics, one `sin_cos` per joint.
    #[inline(always)]
    pub(crate) fn of<P: Copy>(pl: &Planar<P>, q: &[T]) -> Self
    where
        T: Scale<P>,
    {
        let z = T::zero();
        let (origin, com) = (&pl.origin, &pl.com);
        let (mut p, mut c) = ([[z; 2]; N], [[z; 2]; N]);
        let (mut cos, mut sin, mut at) = (T::cst(1.0), z, [z, z]);
        for i in 0..N {
            // Joint i's origin, in the world: p_{i-1} + R(th_{i-1}) o_i.
            let o = origin[i];
            at = [
                at[0] + cos.scale(o[0]) - sin.scale(o[1]),
                at[1] + sin.scale(o[0]) + cos.scale(o[1]),
            ];
            p[i] = at;
            let (si, ci) = q[i].sin_cos();
            (cos, sin) = (cos * ci - sin * si, sin * ci + cos * si);
            let m = com[i];
            c[i] = [
                at[0] + cos.scale_by(m[0]) - sin.scale_by(m[1]),
                at[1] + sin.scale_by(m[0]) + cos.scale_by(m[1]),
            ];
        }
        Kinematics { p, c }
    }

    /// RNEA in the world frame: `tau = M qdd + C` (gravity and friction
    /// included when `gravity`), with accelerations
    /// `a(r) = a(p_i) + α_i ⊥(r − p_i) − ω_i² (r − p_i)`. `qdd = None` means
    /// zero joint accelerations (the bias `C` alone, without the α terms'
    /// arithmetic; the same bits as zeros).
    #[inline(always)]
    pub(crate) fn rnea<P: Copy>(
        &self,
        pl: &Planar<P>,
        qd: &[T],
        qdd: Option<&[T]>,
        gravity: bool,
        tau: &mut [T],
    ) where
        T: Scale<P>,
    {
        let z = T::zero();
        let (p, c) = (&self.p, &self.c);
        let mut force = [[z; 2]; N];
        let mut alpha = [z; N];
        let (mut w, mut al) = (z, z);
        let g = if gravity { pl.gravity } else { [0.0, 0.0] };
        let mut a = [T::cst(-g[0]), T::cst(-g[1])];
        let with_alpha = qdd.is_some();
        for i in 0..N {
            w += qd[i];
            if let Some(qdd) = qdd {
                al += qdd[i];
                alpha[i] = al;
            }
            let w2 = w * w;
            let ac = accel_at(with_alpha, a, al, w2, sub(c[i], p[i]));
            force[i] = [ac[0].scale_by(pl.mass[i]), ac[1].scale_by(pl.mass[i])];
            if i + 1 < N {
                a = accel_at(with_alpha, a, al, w2, sub(p[i + 1], p[i]));
            }
        }
        let (mut f, mut m) = ([z, z], z);
        for i in (0..N).rev() {
            // Moment about p_i: I α + (c − p) × F + n_{i+1} + (p_{i+1} − p_i) × f_{i+1}.
            let rc = sub(c[i], p[i]);
            let lever = rc[0] * force[i][1] - rc[1] * force[i][0];
            let mut mi = match qdd {
                Some(_) => alpha[i].scale_by(pl.inertia[i]) + lever,
                None => lever,
            };
            if i + 1 < N {
                let rn = sub(p[i + 1], p[i]);
                mi += m + rn[0] * f[1] - rn[1] * f[0];
            }
            f = [force[i][0] + f[0], force[i][1] + f[1]];
            m = mi;
            tau[i] = mi + qd[i].scale_by(pl.friction[i]);
        }
    }
}

impl<T: Lane, const N: usize> Kinematics<T, N> {
    /// `M_ij = Σ_{k ≥ max(i,j)} m_k (c_k − p_i)·(c_k − p_j) + I_k`, row-major N×N.
    #[inline(always)]
    pub(crate) fn mass(&self, pl: &Planar<T>, m: &mut [T]) {
        let (p, c) = (&self.p, &self.c);
        for i in 0..N {
            for j in i..N {
                let mut s = T::zero();
                for b in j..N {
                    let (ri, rj) = (sub(c[b], p[i]), sub(c[b], p[j]));
                    s += pl.mass[b] * (ri[0] * rj[0] + ri[1] * rj[1]) + pl.inertia[b];
                }
                m[i * N + j] = s;
                m[j * N + i] = s;
            }
        }
    }
}

/// `a(r) = a + α ⊥r − ω² r` for the lever `r` (without the α term when the
/// joint accelerations are zero).
#[inline(always)]
fn accel_at<T: Real>(with_alpha: bool, a: [T; 2], al: T, w2: T, r: [T; 2]) -> [T; 2] {
    if with_alpha {
        [a[0] - al * r[1] - w2 * r[0], a[1] + al * r[0] - w2 * r[1]]
    } else {
        [a[0] - w2 * r[0], a[1] - w2 * r[1]]
    }
}

#[inline(always)]
fn sub<T: Real>(a: [T; 2], b: [T; 2]) -> [T; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn rnea_n<T: Real, const N: usize>(
    pl: &Planar,
    q: &[T],
    qd: &[T],
    qdd: &[T],
    gravity: bool,
    tau: &mut [T],
) {
    Kinematics::<T, N>::of(pl, q).rnea(pl, qd, Some(qdd), gravity, tau)
}

fn mass_n<const N: usize>(pl: &Planar, q: &[f64], m: &mut [f64]) {
    Kinematics::<f64, N>::of(pl, q).mass(pl, m)
}

fn bias_and_mass_n<const N: usize>(
    pl: &Planar,
    q: &[f64],
    qd: &[f64],
    bias: &mut [f64],
    m: &mut [f64],
) {
    let k = Kinematics::<f64, N>::of(pl, q);
    k.rnea(pl, qd, None, true, bias);
    k.mass(pl, m);
}

/// Inverse dynamics `tau = M qdd + C` (gravity optional). Generic over [`Real`].
pub fn rnea<T: Real>(pl: &Planar, q: &[T], qd: &[T], qdd: &[T], gravity: bool, tau: &mut [T]) {
    with_joints!(pl.dof(), rnea_n[T](pl, q, qd, qdd, gravity, tau))
}

/// `M(q)` (n×n row-major).
pub fn mass(pl: &Planar, q: &[f64], m: &mut [f64]) {
    with_joints!(pl.dof(), mass_n(pl, q, m))
}

/// `C(q, qd)` (gravity and friction included) and `M(q)` from one pass of
/// trigonometry.
pub fn bias_and_mass(pl: &Planar, q: &[f64], qd: &[f64], bias: &mut [f64], m: &mut [f64]) {
    with_joints!(pl.dof(), bias_and_mass_n(pl, q, qd, bias, m))
}

/// `C(q, qd)` (gravity and friction included) and `M(q)` of a 2-joint
/// planar chain in closed form, on every lane: the Lagrangian terms of the
/// world-frame formulation above written out for N = 2 (the yardstick's
/// form), with general origins and centres of mass. With `o` joint 2's
/// origin in body 1, `k_i` body i's centre of mass and `e = o·R(q2) k_2`:
/// `M11 = I1 + m1|k1|² + I2 + m2 (|o|² + |k2|² + 2e)`,
/// `M12 = I2 + m2 (|k2|² + e)`, `M22 = I2 + m2 |k2|²`; with
/// `D = m2 ∂e/∂q2`, Coriolis `(2D q̇1 q̇2 + D q̇2², −D q̇1²)`; gravity
/// `G_i = −Σ_k m_k (C_k − p_i) × g`. The same physics as the general kernel
/// (tests hold them equal to 1e-12) in about half the arithmetic.
#[inline(always)]
pub(crate) fn bias_and_mass_two<T: Lane>(
    pl: &Planar<T>,
    q: &[T],
    qd: &[T],
    bias: &mut [T],
    m: &mut [T],
) {
    let (s1, c1) = q[0].sin_cos();
    let (s2, c2) = q[1].sin_cos();
    // Body 2's absolute angle q1 + q2.
    let (s12, c12) = (s1 * c2 + c1 * s2, c1 * c2 - s1 * s2);
    let o = pl.origin[1];
    let (k1, k2) = (pl.com[0], pl.com[1]);
    let (m1, m2) = (pl.mass[0], pl.mass[1]);
    let (i1, i2) = (pl.inertia[0], pl.inertia[1]);
    let k1k1 = k1[0] * k1[0] + k1[1] * k1[1];
    let k2k2 = k2[0] * k2[0] + k2[1] * k2[1];
    // o·R(q2) k2 = a cos q2 + b sin q2.
    let a = k2[0].scale(o[0]) + k2[1].scale(o[1]);
    let b = k2[0].scale(o[1]) - k2[1].scale(o[0]);
    let e = a * c2 + b * s2;
    let d = m2 * (b * c2 - a * s2);
    let m22 = i2 + m2 * k2k2;
    let m12 = i2 + m2 * (k2k2 + e);
    let m11 = i1 + m1 * k1k1 + i2 + m2 * ((k2k2 + T::cst(o[0] * o[0] + o[1] * o[1])) + (e + e));
    m[0] = m11;
    m[1] = m12;
    m[2] = m12;
    m[3] = m22;
    // Levers from joint 1 and joint 2 to the centres of mass, in the world.
    let body1 = [c1 * k1[0] - s1 * k1[1], s1 * k1[0] + c1 * k1[1]];
    let body2 = [c12 * k2[0] - s12 * k2[1], s12 * k2[0] + c12 * k2[1]];
    let joint2 = [
        c1.scale(o[0]) - s1.scale(o[1]),
        s1.scale(o[0]) + c1.scale(o[1]),
    ];
    let g = pl.gravity;
    let cross_g = |r: [T; 2]| r[0].scale(g[1]) - r[1].scale(g[0]);
    let g2 = -(m2 * cross_g(body2));
    let g1 = -(m1 * cross_g(body1)) - m2 * cross_g([joint2[0] + body2[0], joint2[1] + body2[1]]);
    let (w1, w2) = (qd[0], qd[1]);
    bias[0] = (d * (w1 * w2 + w1 * w2) + d * (w2 * w2)) + g1 + w1 * pl.friction[0];
    bias[1] = -(d * (w1 * w1)) + g2 + w2 * pl.friction[1];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_link_closed_form_is_the_general_kernel() {
        // Off-axis origins and centres of mass, sideways gravity, friction.
        let mut pl = Planar {
            n: 2,
            origin: [[0.0; 2]; MAX_DOF],
            com: [[0.0; 2]; MAX_DOF],
            mass: [0.0; MAX_DOF],
            inertia: [0.0; MAX_DOF],
            friction: [0.0; MAX_DOF],
            gravity: [1.3, -9.81],
        };
        pl.origin[0] = [0.1, -0.2];
        pl.origin[1] = [0.5, 0.07];
        pl.com[0] = [0.25, 0.03];
        pl.com[1] = [0.2, -0.05];
        pl.mass[..2].copy_from_slice(&[6.0, 3.5]);
        pl.inertia[..2].copy_from_slice(&[0.125, 0.04]);
        pl.friction[..2].copy_from_slice(&[0.3, 0.1]);
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            let x = k as f64 * 0.37;
            let (q, qd) = (
                [x.sin() * 3.0, (1.7 * x).cos() * 2.5],
                [x.cos() * 4.0, -(0.3 * x).sin() * 6.0],
            );
            let (mut b0, mut m0) = ([0.0; 2], [0.0; 4]);
            let kin = Kinematics::<f64, 2>::of(&pl, &q);
            kin.rnea(&pl, &qd, None, true, &mut b0);
            kin.mass(&pl, &mut m0);
            let (mut b1, mut m1) = ([0.0; 2], [0.0; 4]);
            bias_and_mass_two(&pl, &q, &qd, &mut b1, &mut m1);
            for (a, b) in b0.iter().chain(&m0).zip(b1.iter().chain(&m1)) {
                worst = worst.max((a - b).abs() / a.abs().max(1.0));
            }
        }
        assert!(
            worst < 1e-12,
            "closed form against the general kernel: {worst:e}"
        );
    }
}
