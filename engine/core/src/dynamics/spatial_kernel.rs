//! A fused fast path for spatial chains of 1 to 12 joints (docs/performance.md,
//! "URDF arms, and any joint count"):
//! one `sin_cos` per joint, the joint rotations computed once and shared by
//! the bias forces (RNEA with zero joint accelerations) and the mass matrix
//! (CRBA), fixed-size arrays at the joint count `N`, and the inertial
//! parameters in the lane type so that a batch of plants runs in lockstep.
//! When every joint's fixed rotation is a signed permutation (DH twists of 0
//! and ±90°, as puma560's and Panda's; [`SignedPerm`]) the joint rotations
//! are applied as `Rz(q)` and a relabelling of axes rather than as full 3×3
//! products (puma560 1.38× faster, docs/performance.md); with some joints of
//! each kind (UR5) each joint takes its own way.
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
    /// Which joints' fixed rotations are signed permutations.
    frames: FrameKinds,
}

/// Which joints' fixed rotations are signed permutations ([`SignedPerm::of`]):
/// those the kernel rotates by `Rz(q)` and a relabelling of axes, the
/// others by a full 3×3 product.
#[derive(Clone, Debug, PartialEq)]
enum FrameKinds {
    /// None of them.
    Full,
    /// All of them.
    Permuted([SignedPerm; MAX_DOF]),
    /// Some, joint by joint.
    Mixed([Option<SignedPerm>; MAX_DOF]),
}

/// A rotation whose matrix holds one ±1 per row and column and zeros
/// elsewhere: row `a` is `sign[a]` times unit vector `col[a]`. Every DH
/// twist of 0 or ±90° and every URDF `rpy` of multiples of π/2 is one (up to
/// the rounding of cos(π/2) = 6e-17).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SignedPerm {
    col: [usize; 3],
    sign: [f64; 3],
}

impl SignedPerm {
    const IDENTITY: SignedPerm = SignedPerm {
        col: [0, 1, 2],
        sign: [1.0; 3],
    };

    /// Largest deviation of an entry from 0 or ±1 still taken as exact: far
    /// below any rotation a robot description means (1e-12 rad), far above
    /// the rounding of trigonometry at multiples of π/2.
    const TOLERANCE: f64 = 1e-12;

    /// `f` as a signed permutation, if each of its entries is within
    /// [`TOLERANCE`](Self::TOLERANCE) of one.
    pub(crate) fn of(f: &Mat3) -> Option<Self> {
        let mut out = SignedPerm {
            col: [0; 3],
            sign: [0.0; 3],
        };
        let mut used = [false; 3];
        for a in 0..3 {
            let mut found = None;
            for b in 0..3 {
                let v = f[a][b];
                if (v.abs() - 1.0).abs() <= Self::TOLERANCE {
                    if found.is_some() {
                        return None;
                    }
                    found = Some((b, v.signum()));
                } else if v.abs() > Self::TOLERANCE {
                    return None;
                }
            }
            let (b, sign) = found?;
            if used[b] {
                return None;
            }
            used[b] = true;
            out.col[a] = b;
            out.sign[a] = sign;
        }
        Some(out)
    }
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
            frames: FrameKinds::Full,
        };
        let mut each = [None; MAX_DOF];
        for (p, joint) in each.iter_mut().zip(&first.joints[..n]) {
            *p = SignedPerm::of(&joint.rotation);
        }
        let found = each[..n].iter().filter(|p| p.is_some()).count();
        out.frames = if found == n {
            FrameKinds::Permuted(each.map(|p| p.unwrap_or(SignedPerm::IDENTITY)))
        } else if found > 0 {
            FrameKinds::Mixed(each)
        } else {
            FrameKinds::Full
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

/// The joints' rotations `R_i = F_i Rz(q_i)` (body i's frame in its
/// parent's, `F_i` the fixed part), as the kernel applies them.
trait Frames<T: Lane> {
    /// `R_i v`.
    fn apply(&self, i: usize, v: V3<T>) -> V3<T>;
    /// `R_iᵀ v`.
    fn apply_t(&self, i: usize, v: V3<T>) -> V3<T>;
}

/// Any fixed rotations: every `R_i` formed in full.
struct Full<T, const N: usize> {
    r: [[[T; 3]; 3]; N],
}

impl<T: Lane, const N: usize> Full<T, N> {
    #[inline(always)]
    fn new(sp: &Spatial<T>, q: &[T]) -> Self {
        let z = T::zero();
        let mut r = [[[z; 3]; 3]; N];
        for i in 0..N {
            r[i] = Self::rotation(sp, i, q[i].sin_cos());
        }
        Full { r }
    }

    /// `R_i = F_i Rz(q_i)` in full, from `(sin q_i, cos q_i)`.
    #[inline(always)]
    fn rotation(sp: &Spatial<T>, i: usize, (s, c): (T, T)) -> [[T; 3]; 3] {
        let f = &sp.rotation[i];
        let row = |a: usize| {
            [
                c.scale(f[a][0]) + s.scale(f[a][1]),
                c.scale(f[a][1]) - s.scale(f[a][0]),
                T::cst(f[a][2]),
            ]
        };
        [row(0), row(1), row(2)]
    }
}

impl<T: Lane, const N: usize> Frames<T> for Full<T, N> {
    #[inline(always)]
    fn apply(&self, i: usize, v: V3<T>) -> V3<T> {
        mat_vec(&self.r[i], v)
    }
    #[inline(always)]
    fn apply_t(&self, i: usize, v: V3<T>) -> V3<T> {
        mat_t_vec(&self.r[i], v)
    }
}

/// Fixed rotations that are signed permutations: `Rz(q_i)` (two products
/// per component) and a relabelling of axes, about a third of the
/// arithmetic of a full 3×3 product.
struct Permuted<'a, T, const N: usize> {
    /// `(sin q_i, cos q_i)`.
    sin_cos: [(T, T); N],
    perm: &'a [SignedPerm; MAX_DOF],
}

impl<'a, T: Lane, const N: usize> Permuted<'a, T, N> {
    #[inline(always)]
    fn new(perm: &'a [SignedPerm; MAX_DOF], q: &[T]) -> Self {
        let z = T::zero();
        let mut sin_cos = [(z, z); N];
        for i in 0..N {
            sin_cos[i] = q[i].sin_cos();
        }
        Permuted { sin_cos, perm }
    }
}

impl<T: Lane, const N: usize> Frames<T> for Permuted<'_, T, N> {
    #[inline(always)]
    fn apply(&self, i: usize, v: V3<T>) -> V3<T> {
        perm_apply(&self.perm[i], self.sin_cos[i], v)
    }
    #[inline(always)]
    fn apply_t(&self, i: usize, v: V3<T>) -> V3<T> {
        perm_apply_t(&self.perm[i], self.sin_cos[i], v)
    }
}

/// `F Rz(q) v` for a signed permutation `F`, from `(sin q, cos q)`.
#[inline(always)]
fn perm_apply<T: Lane>(p: &SignedPerm, (s, c): (T, T), v: V3<T>) -> V3<T> {
    let z = [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]];
    [
        z[p.col[0]].scale(p.sign[0]),
        z[p.col[1]].scale(p.sign[1]),
        z[p.col[2]].scale(p.sign[2]),
    ]
}

/// `(F Rz(q))ᵀ v` for a signed permutation `F`, from `(sin q, cos q)`.
#[inline(always)]
fn perm_apply_t<T: Lane>(p: &SignedPerm, (s, c): (T, T), v: V3<T>) -> V3<T> {
    let mut u = [T::zero(); 3];
    for a in 0..3 {
        u[p.col[a]] = v[a].scale(p.sign[a]);
    }
    [c * u[0] + s * u[1], c * u[1] - s * u[0], u[2]]
}

/// Some fixed rotations signed permutations, the others not: each joint
/// takes its own way (a branch per joint, the same every call).
struct Mixed<'a, T, const N: usize> {
    full: Full<T, N>,
    sin_cos: [(T, T); N],
    perm: &'a [Option<SignedPerm>; MAX_DOF],
}

impl<'a, T: Lane, const N: usize> Mixed<'a, T, N> {
    #[inline(always)]
    fn new(sp: &Spatial<T>, perm: &'a [Option<SignedPerm>; MAX_DOF], q: &[T]) -> Self {
        let z = T::zero();
        let mut sin_cos = [(z, z); N];
        let mut full = Full {
            r: [[[z; 3]; 3]; N],
        };
        for i in 0..N {
            sin_cos[i] = q[i].sin_cos();
            if perm[i].is_none() {
                full.r[i] = Full::<T, N>::rotation(sp, i, sin_cos[i]);
            }
        }
        Mixed {
            full,
            sin_cos,
            perm,
        }
    }
}

impl<T: Lane, const N: usize> Frames<T> for Mixed<'_, T, N> {
    #[inline(always)]
    fn apply(&self, i: usize, v: V3<T>) -> V3<T> {
        match &self.perm[i] {
            Some(p) => perm_apply(p, self.sin_cos[i], v),
            None => self.full.apply(i, v),
        }
    }
    #[inline(always)]
    fn apply_t(&self, i: usize, v: V3<T>) -> V3<T> {
        match &self.perm[i] {
            Some(p) => perm_apply_t(p, self.sin_cos[i], v),
            None => self.full.apply_t(i, v),
        }
    }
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
    match &sp.frames {
        FrameKinds::Permuted(perm) => {
            kernel::<T, N, _>(sp, &Permuted::<T, N>::new(perm, q), qd, bias, m)
        }
        FrameKinds::Mixed(each) => {
            kernel::<T, N, _>(sp, &Mixed::<T, N>::new(sp, each, q), qd, bias, m)
        }
        FrameKinds::Full => kernel::<T, N, _>(sp, &Full::<T, N>::new(sp, q), qd, bias, m),
    }
}

/// [`bias_and_mass_lanes`] with the joints' rotations `fr`.
#[inline(always)]
fn kernel<T: Lane, const N: usize, F: Frames<T>>(
    sp: &Spatial<T>,
    fr: &F,
    qd: &[T],
    bias: &mut [T],
    m: &mut [T],
) {
    let z = T::zero();
    // RNEA with qdd = 0: body velocities and accelerations in their frames.
    let g = sp.gravity;
    let (mut w, mut wd) = ([z; 3], [z; 3]);
    let mut a = [T::cst(-g[0]), T::cst(-g[1]), T::cst(-g[2])];
    let (mut force, mut moment) = ([[z; 3]; N], [[z; 3]; N]);
    for i in 0..N {
        let p = sp.origin[i];
        let a_origin = add(a, add(cross_c(wd, p), cross(w, cross_c(w, p))));
        let w_parent = fr.apply_t(i, w);
        let wd_parent = fr.apply_t(i, wd);
        a = fr.apply_t(i, a_origin);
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
            let fc = fr.apply(i + 1, f_child);
            let nc = fr.apply(i + 1, n_child);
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
            let p = sp.origin[i + 1];
            let rh = fr.apply(i + 1, ch[i + 1]);
            // R I Rᵀ of the child's composite inertia: R applied to each
            // column of I, then to each row of R I.
            let child = &ci[i + 1];
            let mut tmp = [[z; 3]; 3];
            for b in 0..3 {
                let col = fr.apply(i + 1, [child[0][b], child[1][b], child[2][b]]);
                for a in 0..3 {
                    tmp[a][b] = col[a];
                }
            }
            let ri = [
                fr.apply(i + 1, tmp[0]),
                fr.apply(i + 1, tmp[1]),
                fr.apply(i + 1, tmp[2]),
            ];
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
            frc = fr.apply(j, frc);
            let rm = fr.apply(j, mom);
            let pf = c_cross(sp.origin[j], frc);
            mom = add(rm, pf);
            j -= 1;
            m[i * N + j] = mom[2];
            m[j * N + i] = mom[2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::chain::{dh_chain, DhConvention, DhLink};
    use crate::dynamics::spatial::{matmul3, rot_x, rot_z};

    #[test]
    fn signed_permutations_are_recognised_and_nothing_else() {
        use std::f64::consts::{FRAC_PI_2, PI};
        // cos(π/2) rounds to 6e-17: still the exact quarter turn.
        let p = SignedPerm::of(&rot_x(FRAC_PI_2)).unwrap();
        assert_eq!((p.col, p.sign), ([0, 2, 1], [1.0, -1.0, 1.0]));
        let p = SignedPerm::of(&matmul3(&rot_z(PI), &rot_x(-FRAC_PI_2))).unwrap();
        assert_eq!((p.col, p.sign), ([0, 2, 1], [-1.0, -1.0, -1.0]));
        for not in [
            rot_x(0.5),
            // A truncated π/2 (as some URDFs write it) is 5e-12 rad off.
            rot_x(FRAC_PI_2 - 5e-12),
            [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
            [[1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ] {
            assert!(SignedPerm::of(&not).is_none(), "{not:?}");
        }
    }

    /// A 7-joint DH arm with twists of 0 and ±90° (signed-permutation
    /// frames; a joint offset other than a quarter turn would not be one)
    /// and off-axis centres of mass and inertias; with `skew`, DH rows 2
    /// and 4 are twisted by 0.3 rad instead (joints 3 and 5 then have
    /// frames that are not).
    fn quarter_turn_arm(skew: bool) -> Chain {
        use std::f64::consts::FRAC_PI_2;
        let links: Vec<DhLink> = (0..7)
            .map(|i| {
                let x = i as f64;
                DhLink {
                    a: [0.0, 0.43, 0.02, 0.0, 0.1, 0.0, 0.05][i],
                    alpha: if skew && (i == 2 || i == 4) {
                        0.3
                    } else {
                        [
                            FRAC_PI_2, 0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, 0.0,
                        ][i]
                    },
                    d: [0.67, 0.0, 0.15, 0.43, 0.0, 0.1, 0.08][i],
                    offset: 0.0,
                    mass: 5.0 - 0.6 * x,
                    com: [0.02 * x - 0.05, 0.01 * (x - 3.0), 0.03],
                    inertia: [
                        [0.1 + 0.01 * x, 0.002, -0.001],
                        [0.002, 0.08, 0.003],
                        [-0.001, 0.003, 0.05],
                    ],
                }
            })
            .collect();
        dh_chain(DhConvention::Standard, &links, &[0.1; 7])
    }

    #[test]
    fn permuted_frames_give_the_full_rotations_terms() {
        for skew in [false, true] {
            let chain = quarter_turn_arm(skew);
            let fast = Spatial::lanes::<f64>(&[&chain]).unwrap();
            // Every twist a quarter turn: all joints relabel; two skewed
            // twists: the joints they lead to take the full product, the
            // others relabel.
            assert_eq!(
                (
                    matches!(fast.frames, FrameKinds::Permuted(_)),
                    matches!(fast.frames, FrameKinds::Mixed(_))
                ),
                (!skew, skew)
            );
            if let FrameKinds::Mixed(each) = &fast.frames {
                let full_joints: Vec<usize> = (0..7).filter(|&i| each[i].is_none()).collect();
                assert_eq!(full_joints, [3, 5], "a DH twist is the next joint's frame");
            }
            let mut full = fast.clone();
            full.frames = FrameKinds::Full;
            let mut worst: f64 = 0.0;
            for k in 0..100 {
                let x = k as f64 * 0.41;
                let q: [f64; 7] = std::array::from_fn(|j| (x * (1.0 + 0.3 * j as f64)).sin() * 2.5);
                let qd: [f64; 7] =
                    std::array::from_fn(|j| (x * (0.7 + 0.2 * j as f64)).cos() * 3.0);
                let (mut b0, mut m0) = ([0.0; 7], [0.0; 49]);
                let (mut b1, mut m1) = ([0.0; 7], [0.0; 49]);
                bias_and_mass_lanes::<f64, 7>(&full, &q, &qd, &mut b0, &mut m0);
                bias_and_mass_lanes::<f64, 7>(&fast, &q, &qd, &mut b1, &mut m1);
                for (a, b) in b0.iter().chain(&m0).zip(b1.iter().chain(&m1)) {
                    worst = worst.max((a - b).abs() / a.abs().max(1.0));
                }
            }
            // The frames differ by the rounding of cos(±π/2) = 6e-17 only.
            assert!(
                worst < 1e-12,
                "skew {skew}: relabelled against full rotations: {worst:e}"
            );
        }
    }
}
