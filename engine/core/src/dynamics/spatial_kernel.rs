//! A fused fast path for spatial chains of 1 to 12 joints (docs/performance.md,
//! "URDF arms, and any joint count"):
//! one `sin_cos` per joint, the joint rotations computed once and shared by
//! the bias forces (RNEA with zero joint accelerations) and the mass matrix
//! (CRBA), fixed-size arrays at the joint count `N`, and the inertial
//! parameters in the lane type so that a batch of plants runs in lockstep.
//!
//! Same physics as [`super::rnea`] and [`super::crba`] (tests hold them
//! equal to 1e-12); the arithmetic is arranged differently, so the last
//! bits differ from theirs.

use super::chain::{Chain, MAX_DOF};
use super::spatial::Mat3;
use crate::num::Lane;

/// A chain's parameters in the form the kernel reads: joint frames shared,
/// inertial parameters of lane type `T` (one value per lane of a batch).
#[derive(Clone, Debug, PartialEq)]
pub struct Spatial<T = f64> {
    n: usize,
    rotation: [Mat3; MAX_DOF],
    origin: [[f64; 3]; MAX_DOF],
    mass: [T; MAX_DOF],
    com: [[T; 3]; MAX_DOF],
    /// First moment `m c`.
    first_moment: [[T; 3]; MAX_DOF],
    /// Inertia about the centre of mass.
    inertia: [[[T; 3]; 3]; MAX_DOF],
    /// Inertia about the joint frame's origin, `I_c + m (|c|² 1 − c cᵀ)`.
    inertia_origin: [[[T; 3]; 3]; MAX_DOF],
    friction: [T; MAX_DOF],
    gravity: [f64; 3],
}

impl<T> Spatial<T> {
    pub fn dof(&self) -> usize {
        self.n
    }
}

impl Spatial {
    /// One chain per lane (`each[l]`, the last repeated into unused lanes):
    /// `None` unless they share joint frames and gravity.
    pub fn lanes<L: Lane>(each: &[&Chain]) -> Option<Spatial<L>> {
        let first = each.first()?;
        let n = first.dof();
        if each
            .iter()
            .any(|c| c.dof() != n || c.joints != first.joints || c.gravity != first.gravity)
        {
            return None;
        }
        let at = |l: usize| each[l.min(each.len() - 1)];
        let z = L::default();
        let mut out = Spatial {
            n,
            rotation: [[[0.0; 3]; 3]; MAX_DOF],
            origin: [[0.0; 3]; MAX_DOF],
            mass: [z; MAX_DOF],
            com: [[z; 3]; MAX_DOF],
            first_moment: [[z; 3]; MAX_DOF],
            inertia: [[[z; 3]; 3]; MAX_DOF],
            inertia_origin: [[[z; 3]; 3]; MAX_DOF],
            friction: [z; MAX_DOF],
            gravity: first.gravity,
        };
        for i in 0..n {
            out.rotation[i] = first.joints[i].rotation;
            out.origin[i] = first.joints[i].origin;
            out.mass[i] = L::gather(|l| at(l).bodies[i].mass);
            out.friction[i] = L::gather(|l| at(l).friction.get(i).copied().unwrap_or(0.0));
            for a in 0..3 {
                out.com[i][a] = L::gather(|l| at(l).bodies[i].com[a]);
                out.first_moment[i][a] =
                    L::gather(|l| at(l).bodies[i].mass * at(l).bodies[i].com[a]);
                for b in 0..3 {
                    out.inertia[i][a][b] = L::gather(|l| at(l).bodies[i].inertia[a][b]);
                    out.inertia_origin[i][a][b] = L::gather(|l| {
                        let body = &at(l).bodies[i];
                        let mut io = body.inertia;
                        super::chain::add_point_inertia(&mut io, body.mass, body.com);
                        io[a][b]
                    });
                }
            }
        }
        Some(out)
    }
}

type V3<T> = [T; 3];

#[inline(always)]
fn cross<T: Lane>(a: V3<T>, b: V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `a × p` for a constant `p`.
#[inline(always)]
fn cross_c<T: Lane>(a: V3<T>, p: [f64; 3]) -> V3<T> {
    [
        a[1].scale(p[2]) - a[2].scale(p[1]),
        a[2].scale(p[0]) - a[0].scale(p[2]),
        a[0].scale(p[1]) - a[1].scale(p[0]),
    ]
}

/// `p × a` for a constant `p`.
#[inline(always)]
fn c_cross<T: Lane>(p: [f64; 3], a: V3<T>) -> V3<T> {
    [
        a[2].scale(p[1]) - a[1].scale(p[2]),
        a[0].scale(p[2]) - a[2].scale(p[0]),
        a[1].scale(p[0]) - a[0].scale(p[1]),
    ]
}

#[inline(always)]
fn add<T: Lane>(a: V3<T>, b: V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn mat_vec<T: Lane>(m: &[[T; 3]; 3], v: V3<T>) -> V3<T> {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

#[inline(always)]
fn mat_t_vec<T: Lane>(m: &[[T; 3]; 3], v: V3<T>) -> V3<T> {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// `C(q, qd)` (gravity and friction included) and `M(q)` (row-major N×N)
/// of an `N`-joint chain, on every lane, from one pass of trigonometry.
#[inline(always)]
pub(crate) fn bias_and_mass_lanes<T: Lane, const N: usize>(
    sp: &Spatial<T>,
    q: &[T],
    qd: &[T],
    bias: &mut [T],
    m: &mut [T],
) {
    let z = T::zero();
    // R_i = R_fix,i Rz(q_i): body i's frame in its parent's.
    let mut r = [[[z; 3]; 3]; N];
    for i in 0..N {
        let (s, c) = q[i].sin_cos();
        let f = &sp.rotation[i];
        for a in 0..3 {
            r[i][a] = [
                c.scale(f[a][0]) + s.scale(f[a][1]),
                c.scale(f[a][1]) - s.scale(f[a][0]),
                T::cst(f[a][2]),
            ];
        }
    }

    // RNEA with qdd = 0: body velocities and accelerations in their frames.
    let g = sp.gravity;
    let (mut w, mut wd) = ([z; 3], [z; 3]);
    let mut a = [T::cst(-g[0]), T::cst(-g[1]), T::cst(-g[2])];
    let (mut force, mut moment) = ([[z; 3]; N], [[z; 3]; N]);
    for i in 0..N {
        let p = sp.origin[i];
        let a_origin = add(a, add(cross_c(wd, p), cross(w, cross_c(w, p))));
        let w_parent = mat_t_vec(&r[i], w);
        let wd_parent = mat_t_vec(&r[i], wd);
        a = mat_t_vec(&r[i], a_origin);
        w = [w_parent[0], w_parent[1], w_parent[2] + qd[i]];
        wd = [
            wd_parent[0] + w_parent[1] * qd[i],
            wd_parent[1] - w_parent[0] * qd[i],
            wd_parent[2],
        ];
        let com = sp.com[i];
        let a_com = add(a, add(cross(wd, com), cross(w, cross(w, com))));
        let mass = sp.mass[i];
        force[i] = [a_com[0] * mass, a_com[1] * mass, a_com[2] * mass];
        let inertia = &sp.inertia[i];
        moment[i] = add(mat_vec(inertia, wd), cross(w, mat_vec(inertia, w)));
    }
    let (mut f_child, mut n_child) = ([z; 3], [z; 3]);
    for i in (0..N).rev() {
        let mut f = force[i];
        let mut n = add(moment[i], cross(sp.com[i], force[i]));
        if i + 1 < N {
            let fc = mat_vec(&r[i + 1], f_child);
            let nc = mat_vec(&r[i + 1], n_child);
            f = add(f, fc);
            n = add(n, add(nc, c_cross(sp.origin[i + 1], fc)));
        }
        bias[i] = n[2] + qd[i] * sp.friction[i];
        (f_child, n_child) = (f, n);
    }

    // CRBA: composite bodies from the tip, then the columns of M.
    let mut cm = [z; N];
    let mut ch = [[z; 3]; N];
    let mut ci = [[[z; 3]; 3]; N];
    for i in (0..N).rev() {
        let (mut mass, mut h, mut io) = (sp.mass[i], sp.first_moment[i], sp.inertia_origin[i]);
        if i + 1 < N {
            let (rc, p) = (&r[i + 1], sp.origin[i + 1]);
            let rh = mat_vec(rc, ch[i + 1]);
            // R I Rᵀ of the child's composite inertia.
            let mut ri = [[z; 3]; 3];
            let child = &ci[i + 1];
            let mut tmp = [[z; 3]; 3];
            for a in 0..3 {
                for b in 0..3 {
                    tmp[a][b] =
                        rc[a][0] * child[0][b] + rc[a][1] * child[1][b] + rc[a][2] * child[2][b];
                }
            }
            for a in 0..3 {
                for b in 0..3 {
                    ri[a][b] = tmp[a][0] * rc[b][0] + tmp[a][1] * rc[b][1] + tmp[a][2] * rc[b][2];
                }
            }
            let m_child = cm[i + 1];
            let pg = rh[0].scale(p[0]) + rh[1].scale(p[1]) + rh[2].scale(p[2]);
            let pp = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
            for a in 0..3 {
                for b in 0..3 {
                    let delta = if a == b { 1.0 } else { 0.0 };
                    io[a][b] +=
                        ri[a][b] + m_child.scale(pp * delta - p[a] * p[b]) + pg.scale(2.0 * delta)
                            - rh[a].scale(p[b])
                            - rh[b].scale(p[a]);
                }
                h[a] += m_child.scale(p[a]) + rh[a];
            }
            mass += m_child;
        }
        (cm[i], ch[i], ci[i]) = (mass, h, io);
    }
    for i in 0..N {
        let io = &ci[i];
        let mut mom = [io[0][2], io[1][2], io[2][2]];
        let mut frc = [-ch[i][1], ch[i][0], z];
        m[i * N + i] = mom[2];
        let mut j = i;
        while j > 0 {
            frc = mat_vec(&r[j], frc);
            let rm = mat_vec(&r[j], mom);
            let pf = c_cross(sp.origin[j], frc);
            mom = add(rm, pf);
            j -= 1;
            m[i * N + j] = mom[2];
            m[j * N + i] = mom[2];
        }
    }
}
