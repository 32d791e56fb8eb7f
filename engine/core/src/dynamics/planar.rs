//! A fused fast path for planar chains (every joint axis parallel to the base
//! z axis, gravity in the x–y plane): joint-space dynamics in 2D, with one
//! sine/cosine per joint shared by `M(q)` and `C(q, qd)`.
//!
//! Same physics as the spatial RNEA/CRBA (tests hold them equal to 1e-12);
//! about an order of magnitude less arithmetic for n = 2 or 3.
//!
//! World-frame formulation. Joint i sits at `p_i`; body i has absolute angle
//! `th_i = q_1 + … + q_i`, centre of mass `c_i`, mass `m_i`, inertia `I_i`
//! about `c_i`. Then
//! - `M_ij = Σ_{k ≥ max(i,j)} m_k (c_k − p_i)·(c_k − p_j) + I_k`
//! - RNEA with accelerations `a(p) = a(p_i) + α_i ⊥(p − p_i) − ω_i² (p − p_i)`.

use super::chain::{Chain, MAX_DOF};
use super::scalar::Real;

/// The planar description of a chain, when it is one.
#[derive(Clone, Debug, PartialEq)]
pub struct Planar {
    /// Joint i's origin in body i−1's frame (x, y) [m].
    pub origin: Vec<[f64; 2]>,
    /// Body i's centre of mass in its frame (x, y) [m].
    pub com: Vec<[f64; 2]>,
    pub mass: Vec<f64>,
    /// Inertia about the centre of mass, about z [kg m^2].
    pub inertia: Vec<f64>,
    pub friction: Vec<f64>,
    /// Gravity (x, y) [m/s^2].
    pub gravity: [f64; 2],
}

impl Planar {
    /// The planar form of `chain`, if every joint frame is unrotated
    /// (axes parallel to base z) and gravity has no z component.
    pub fn of(chain: &Chain) -> Option<Planar> {
        let identity = |r: &[[f64; 3]; 3]| {
            (0..3).all(|i| (0..3).all(|j| r[i][j] == if i == j { 1.0 } else { 0.0 }))
        };
        if chain.gravity[2] != 0.0 || !chain.joints.iter().all(|j| identity(&j.rotation)) {
            return None;
        }
        Some(Planar {
            origin: chain
                .joints
                .iter()
                .map(|j| [j.origin[0], j.origin[1]])
                .collect(),
            com: chain.bodies.iter().map(|b| [b.com[0], b.com[1]]).collect(),
            mass: chain.bodies.iter().map(|b| b.mass).collect(),
            inertia: chain.bodies.iter().map(|b| b.inertia[2][2]).collect(),
            friction: (0..chain.dof())
                .map(|i| chain.friction.get(i).copied().unwrap_or(0.0))
                .collect(),
            gravity: [chain.gravity[0], chain.gravity[1]],
        })
    }

    pub fn dof(&self) -> usize {
        self.mass.len()
    }
}

/// Positions of joints and centres of mass for angles `q`.
struct Kinematics<T> {
    /// Joint origins.
    p: [[T; 2]; MAX_DOF],
    /// Centres of mass.
    c: [[T; 2]; MAX_DOF],
    /// Next joint's origin (the tool point for the last body is unused).
    next: [[T; 2]; MAX_DOF],
}

impl<T: Real> Kinematics<T> {
    #[inline(always)]
    fn new() -> Self {
        let z = T::zero();
        Kinematics {
            p: [[z; 2]; MAX_DOF],
            c: [[z; 2]; MAX_DOF],
            next: [[z; 2]; MAX_DOF],
        }
    }
}

/// Fills `k` for angles `q` (in place: no copy of the buffers).
#[inline(always)]
fn kinematics<T: Real>(pl: &Planar, q: &[T], k: &mut Kinematics<T>) {
    let n = pl.dof();
    let z = T::zero();
    let (mut cos, mut sin) = (T::cst(1.0), T::zero());
    let mut p = [z, z];
    for i in 0..n {
        // Joint i's origin, in the world: p_{i-1} + R(th_{i-1}) o_i.
        let o = pl.origin[i];
        p = [
            p[0] + cos.scale(o[0]) - sin.scale(o[1]),
            p[1] + sin.scale(o[0]) + cos.scale(o[1]),
        ];
        k.p[i] = p;
        let (ci, si) = (q[i].cos(), q[i].sin());
        (cos, sin) = (cos * ci - sin * si, sin * ci + cos * si);
        let com = pl.com[i];
        k.c[i] = [
            p[0] + cos.scale(com[0]) - sin.scale(com[1]),
            p[1] + sin.scale(com[0]) + cos.scale(com[1]),
        ];
        if i + 1 < n {
            let o = pl.origin[i + 1];
            k.next[i] = [
                p[0] + cos.scale(o[0]) - sin.scale(o[1]),
                p[1] + sin.scale(o[0]) + cos.scale(o[1]),
            ];
        }
    }
}

#[inline(always)]
fn cross<T: Real>(a: [T; 2], b: [T; 2]) -> T {
    a[0] * b[1] - a[1] * b[0]
}

#[inline(always)]
fn sub<T: Real>(a: [T; 2], b: [T; 2]) -> [T; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn rnea_with<T: Real>(
    pl: &Planar,
    k: &Kinematics<T>,
    qd: &[T],
    qdd: &[T],
    gravity: bool,
    tau: &mut [T],
) {
    let n = pl.dof();
    let z = T::zero();
    let mut force = [[z; 2]; MAX_DOF];
    let (mut w, mut al) = (z, z);
    let g = if gravity { pl.gravity } else { [0.0, 0.0] };
    let mut a = [T::cst(-g[0]), T::cst(-g[1])];
    let mut alpha = [z; MAX_DOF];
    for i in 0..n {
        w += qd[i];
        al += qdd[i];
        alpha[i] = al;
        let acc = |r: [T; 2]| {
            [
                a[0] - al * r[1] - w * w * r[0],
                a[1] + al * r[0] - w * w * r[1],
            ]
        };
        let ac = acc(sub(k.c[i], k.p[i]));
        force[i] = [ac[0].scale(pl.mass[i]), ac[1].scale(pl.mass[i])];
        if i + 1 < n {
            a = acc(sub(k.next[i], k.p[i]));
        }
    }
    let (mut f, mut m) = ([z, z], z);
    for i in (0..n).rev() {
        // Moment about p_i: I α + (c − p) × F + n_{i+1} + (p_{i+1} − p_i) × f_{i+1}.
        let mut mi = alpha[i].scale(pl.inertia[i]) + cross(sub(k.c[i], k.p[i]), force[i]);
        if i + 1 < n {
            mi += m + cross(sub(k.next[i], k.p[i]), f);
        }
        f = [force[i][0] + f[0], force[i][1] + f[1]];
        m = mi;
        tau[i] = mi + qd[i].scale(pl.friction[i]);
    }
}

/// Inverse dynamics `tau = M qdd + C` (gravity optional). Generic over [`Real`].
pub fn rnea<T: Real>(pl: &Planar, q: &[T], qd: &[T], qdd: &[T], gravity: bool, tau: &mut [T]) {
    let mut k = Kinematics::new();
    kinematics(pl, q, &mut k);
    rnea_with(pl, &k, qd, qdd, gravity, tau);
}

fn mass_with(pl: &Planar, k: &Kinematics<f64>, m: &mut [f64]) {
    let n = pl.dof();
    for i in 0..n {
        for j in i..n {
            let mut s = 0.0;
            for b in j..n {
                let (ri, rj) = (sub(k.c[b], k.p[i]), sub(k.c[b], k.p[j]));
                s += pl.mass[b] * (ri[0] * rj[0] + ri[1] * rj[1]) + pl.inertia[b];
            }
            m[i * n + j] = s;
            m[j * n + i] = s;
        }
    }
}

/// `M(q)` (n×n row-major).
pub fn mass(pl: &Planar, q: &[f64], m: &mut [f64]) {
    let mut k = Kinematics::new();
    kinematics(pl, q, &mut k);
    mass_with(pl, &k, m);
}

/// `C(q, qd)` (gravity and friction included) and `M(q)` from one pass of
/// trigonometry.
pub fn bias_and_mass(pl: &Planar, q: &[f64], qd: &[f64], bias: &mut [f64], m: &mut [f64]) {
    let mut k = Kinematics::new();
    kinematics(pl, q, &mut k);
    rnea_with(pl, &k, qd, &[0.0; MAX_DOF][..pl.dof()], true, bias);
    mass_with(pl, &k, m);
}

/// Everything one plant/prediction evaluation of a planar model with `N`
/// joints needs, precomputed once per model (no division in the hot loop):
/// geometry, and the actuation as `Ms acc = gain ⊙ u − bias ⊙ inv_scale −
/// damping ⊙ vel` with `Ms = M ⊙ mass_scale + diag(rotor)`.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedPlanar<const N: usize> {
    origin: [[f64; 2]; N],
    com: [[f64; 2]; N],
    mass: [f64; N],
    inertia: [f64; N],
    friction: [f64; N],
    gravity: [f64; 2],
    /// Model coordinate → joint coordinate (1/Kg, or 1).
    inv_scale: [f64; N],
    /// `1 / (s_i s_j)`.
    mass_scale: [[f64; N]; N],
    /// Rotor inertia Jm (0 for ideal actuators).
    rotor: [f64; N],
    /// `Ki / Ra` (1 for ideal).
    gain: [f64; N],
    /// `Bm + Ki Kb / Ra` (0 for ideal).
    damping: [f64; N],
}

impl<const N: usize> FixedPlanar<N> {
    /// From the planar chain and, for DC motors, `(Kg, Jm, Bm, Ki/Ra, Kb)` per joint.
    pub fn new(pl: &Planar, motors: Option<&[crate::Motor]>) -> Option<Self> {
        if pl.dof() != N {
            return None;
        }
        let a2 = |v: &Vec<[f64; 2]>| -> [[f64; 2]; N] { std::array::from_fn(|i| v[i]) };
        let a1 = |v: &Vec<f64>| -> [f64; N] { std::array::from_fn(|i| v[i]) };
        let scale: [f64; N] = std::array::from_fn(|i| motors.map_or(1.0, |m| m[i].kg));
        Some(FixedPlanar {
            origin: a2(&pl.origin),
            com: a2(&pl.com),
            mass: a1(&pl.mass),
            inertia: a1(&pl.inertia),
            friction: a1(&pl.friction),
            gravity: pl.gravity,
            inv_scale: std::array::from_fn(|i| 1.0 / scale[i]),
            mass_scale: std::array::from_fn(|i| {
                std::array::from_fn(|j| 1.0 / (scale[i] * scale[j]))
            }),
            rotor: std::array::from_fn(|i| motors.map_or(0.0, |m| m[i].jm)),
            gain: std::array::from_fn(|i| motors.map_or(1.0, |m| m[i].ki / m[i].ra)),
            damping: std::array::from_fn(|i| {
                motors.map_or(0.0, |m| m[i].bm + m[i].ki * m[i].kb / m[i].ra)
            }),
        })
    }

    /// `Xdot = f(X, u)` for the model state `X = [pos; vel]` (2N). Fails if
    /// the mass matrix is not positive definite.
    #[inline]
    pub fn forward(
        &self,
        x: &[f64],
        u: &[f64],
        xdot: &mut [f64],
    ) -> Result<(), crate::model::SingularMass> {
        let (pos, vel) = (&x[..N], &x[N..2 * N]);
        let q: [f64; N] = std::array::from_fn(|i| pos[i] * self.inv_scale[i]);
        let qd: [f64; N] = std::array::from_fn(|i| vel[i] * self.inv_scale[i]);
        // Kinematics.
        // p[i + 1] is where body i's next joint sits (the same arithmetic as `next`).
        let (mut p, mut c) = ([[0.0; 2]; N], [[0.0; 2]; N]);
        let (mut cos, mut sin, mut at) = (1.0f64, 0.0f64, [0.0f64, 0.0]);
        for i in 0..N {
            let o = self.origin[i];
            at = [
                at[0] + cos * o[0] - sin * o[1],
                at[1] + sin * o[0] + cos * o[1],
            ];
            p[i] = at;
            let (si, ci) = super::trig::sin_cos(q[i]);
            (cos, sin) = (cos * ci - sin * si, sin * ci + cos * si);
            let m = self.com[i];
            c[i] = [
                at[0] + cos * m[0] - sin * m[1],
                at[1] + sin * m[0] + cos * m[1],
            ];
        }
        let next = |i: usize| p[i + 1];
        // Bias C(q, qd): RNEA with qdd = 0.
        let mut force = [[0.0; 2]; N];
        let mut w = 0.0;
        let mut a = [-self.gravity[0], -self.gravity[1]];
        for i in 0..N {
            w += qd[i];
            let w2 = w * w;
            let rc = [c[i][0] - p[i][0], c[i][1] - p[i][1]];
            force[i] = [
                self.mass[i] * (a[0] - w2 * rc[0]),
                self.mass[i] * (a[1] - w2 * rc[1]),
            ];
            if i + 1 < N {
                let nx = next(i);
                let rn = [nx[0] - p[i][0], nx[1] - p[i][1]];
                a = [a[0] - w2 * rn[0], a[1] - w2 * rn[1]];
            }
        }
        let mut bias = [0.0; N];
        let (mut f, mut m) = ([0.0f64, 0.0], 0.0f64);
        for i in (0..N).rev() {
            let rc = [c[i][0] - p[i][0], c[i][1] - p[i][1]];
            let mut mi = rc[0] * force[i][1] - rc[1] * force[i][0];
            if i + 1 < N {
                let nx = next(i);
                let rn = [nx[0] - p[i][0], nx[1] - p[i][1]];
                mi += m + rn[0] * f[1] - rn[1] * f[0];
            }
            f = [force[i][0] + f[0], force[i][1] + f[1]];
            m = mi;
            bias[i] = mi + qd[i] * self.friction[i];
        }
        // Model-state mass matrix and right-hand side.
        let mut ms = [[0.0; N]; N];
        for i in 0..N {
            for j in i..N {
                let mut s = 0.0;
                for b in j..N {
                    let (ri, rj) = (
                        [c[b][0] - p[i][0], c[b][1] - p[i][1]],
                        [c[b][0] - p[j][0], c[b][1] - p[j][1]],
                    );
                    s += self.mass[b] * (ri[0] * rj[0] + ri[1] * rj[1]) + self.inertia[b];
                }
                let v = s * self.mass_scale[i][j];
                ms[i][j] = v;
                ms[j][i] = v;
            }
            ms[i][i] += self.rotor[i];
        }
        let mut acc: [f64; N] = std::array::from_fn(|i| {
            self.gain[i] * u[i] - bias[i] * self.inv_scale[i] - self.damping[i] * vel[i]
        });
        crate::small_linalg::solve_spd(N, ms.as_flattened_mut(), &mut acc)?;
        xdot[..N].copy_from_slice(vel);
        xdot[N..2 * N].copy_from_slice(&acc);
        Ok(())
    }
}
