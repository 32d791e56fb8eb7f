//! [`linearise`](crate::linearise) for a batch of designs at once: one
//! controller model and one nominal point per lane of [`Lanes`], planar arms
//! of one geometry and one kind of actuation (docs/performance.md,
//! "Designs"). Every Jacobian column comes from one inverse-dynamics pass of
//! `Jet<2n, Lanes>` numbers, and each lane performs exactly the operations
//! the scalar one-pass linearisation performs for its model, so each lane's
//! A, B, w and u0 are the bits of its linearisation alone.

use crate::design::linearise::assemble_from_mass;
use crate::dynamics::{Planar, PlanarKinematics};
use crate::model::dyn_model::{Actuation, DynModel, ModelSide};
use crate::num::{per_isa, Isa, Lane, Lanes, LANES};
use crate::num::{Jet, Real, Scale};
use crate::MAX_DOF;

type L = Lanes<LANES>;

/// The controller models of a batch, lane by lane.
pub(crate) struct ModelLanes {
    n: usize,
    planar: Planar<L>,
    side: ModelSide<L>,
    /// Per joint `[Jm, Bm, Ra / Ki, Kb]` per lane; `None` for ideal actuators.
    motors: Option<[[L; 4]; MAX_DOF]>,
    /// The instruction set the linearisation runs with.
    isa: Isa,
}

impl ModelLanes {
    /// The lanes of `models` (the last repeated into unused lanes), or `None`
    /// unless they are planar arms of 2, 3 or 6 joints with one geometry and
    /// one kind of actuation. Panics unless this processor has `isa`: the
    /// linearisation runs code compiled for it.
    pub(crate) fn of(models: &[&DynModel], isa: Isa) -> Option<Self> {
        assert!(isa.available(), "this processor has no {}", isa.as_str());
        let first = models.first()?;
        let n = first.dof();
        if !matches!(n, 2 | 3 | 6) || models.len() > LANES {
            return None;
        }
        let ideal = matches!(first.actuation(), Actuation::Ideal);
        let mut planars = [first.planar()?; LANES];
        let mut sides = [first.side(); LANES];
        for (l, m) in models.iter().enumerate() {
            if m.dof() != n || matches!(m.actuation(), Actuation::Ideal) != ideal {
                return None;
            }
            planars[l] = m.planar()?;
            sides[l] = m.side();
        }
        let len = models.len();
        let planar = Planar::lanes::<L>(&planars[..len])?;
        let motors = if ideal {
            None
        } else {
            let at = |l: usize| models[l.min(len - 1)];
            let motor = |l: usize, j: usize| match at(l).actuation() {
                Actuation::DcMotor(m) => m[j],
                Actuation::Ideal => unreachable!("one kind of actuation"),
            };
            Some(std::array::from_fn(|j| {
                if j >= n {
                    return [L::zero(); 4];
                }
                [
                    L::gather(|l| motor(l, j).jm),
                    L::gather(|l| motor(l, j).bm),
                    L::gather(|l| motor(l, j).ra / motor(l, j).ki),
                    L::gather(|l| motor(l, j).kb),
                ]
            }))
        };
        Some(ModelLanes {
            n,
            planar,
            side: ModelSide::lanes(&sides[..len]),
            motors,
            isa,
        })
    }
}

/// A, B, w and u0 per lane (row-major as in `AffineModel`).
pub(crate) struct AffineLanes {
    pub(crate) a: Vec<L>,
    pub(crate) b: Vec<L>,
    pub(crate) w: Vec<L>,
    pub(crate) u0: Vec<L>,
}

impl AffineLanes {
    pub(crate) fn zeros(n: usize) -> Self {
        AffineLanes {
            a: vec![L::zero(); 4 * n * n],
            b: vec![L::zero(); 2 * n * n],
            w: vec![L::zero(); 2 * n],
            u0: vec![L::zero(); n],
        }
    }
}

/// Linearises every lane's model at its `x0 = [pos; vel]` with nominal
/// model acceleration `acc0` (2n and n entries). Returns the lanes whose
/// mass matrix is not positive definite (their output is meaningless).
pub(crate) fn linearise_lanes(
    models: &ModelLanes,
    x0: &[L],
    acc0: &[L],
    out: &mut AffineLanes,
) -> u32 {
    match models.isa {
        // SAFETY: `models.isa` is an instruction set this processor has
        // (`ModelLanes::of` asserts it, and is the only constructor).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { sizes_avx512(models, x0, acc0, out) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { sizes_avx2(models, x0, acc0, out) },
        _ => sizes(models, x0, acc0, out),
    }
}

per_isa! {
    /// [`one_pass`] at the batch's joint count.
    fn sizes / sizes_avx2 / sizes_avx512 [] (models: &ModelLanes, x0: &[L], acc0: &[L], out: &mut AffineLanes) -> u32 {
        match models.n {
            2 => one_pass::<2, 4>(models, x0, acc0, out),
            3 => one_pass::<3, 6>(models, x0, acc0, out),
            _ => one_pass::<6, 12>(models, x0, acc0, out),
        }
    }
}

#[inline(always)]
fn one_pass<const N: usize, const K: usize>(
    models: &ModelLanes,
    x0: &[L],
    acc0: &[L],
    out: &mut AffineLanes,
) -> u32 {
    let (pos, vel) = x0.split_at(N);
    let (pl, side) = (&models.planar, &models.side);
    let z = Jet::<K, L>::cst(0.0);
    let (mut jp, mut jv, mut ja, mut ju) = ([z; N], [z; N], [z; N], [z; N]);
    for j in 0..N {
        jp[j] = Jet::seeded(pos[j], j);
        jv[j] = Jet::seeded(vel[j], N + j);
        ja[j] = Jet {
            re: acc0[j],
            eps: [L::zero(); K],
        };
    }
    // The inverse dynamics of `DynModel::inverse`, lane by lane.
    match &models.motors {
        None => {
            PlanarKinematics::<Jet<K, L>, N>::of(pl, &jp).rnea(pl, &jv, Some(&ja), true, &mut ju)
        }
        Some(motors) => {
            let (mut q, mut qd, mut qdd) = ([z; N], [z; N], [z; N]);
            for j in 0..N {
                let inv = side.inv_scale[j];
                q[j] = jp[j].scale_by(inv);
                qd[j] = jv[j].scale_by(inv);
                qdd[j] = ja[j].scale_by(inv);
            }
            let mut tau = [z; N];
            PlanarKinematics::<Jet<K, L>, N>::of(pl, &q).rnea(pl, &qd, Some(&qdd), true, &mut tau);
            for j in 0..N {
                let [jm, bm, ra_over_ki, kb] = motors[j];
                let load =
                    ja[j].scale_by(jm) + tau[j].scale_by(side.inv_scale[j]) + jv[j].scale_by(bm);
                ju[j] = load.scale_by(ra_over_ki) + jv[j].scale_by(kb);
            }
        }
    }
    for i in 0..N {
        out.u0[i] = ju[i].re;
    }
    // `DynModel::mass`: M at q = pos · inv_scale, then the model side.
    let mut mass = [L::zero(); MAX_DOF * MAX_DOF];
    let mut q = [L::zero(); N];
    for j in 0..N {
        q[j] = pos[j] * side.inv_scale[j];
    }
    PlanarKinematics::<L, N>::of(pl, &q).mass(pl, &mut mass[..N * N]);
    side.mass(N, &mut mass[..N * N]);
    let AffineLanes { a, b, w, u0 } = out;
    assemble_from_mass(
        N,
        &mut mass[..N * N],
        |i| side.gain[i],
        |i, k| ju[i].eps[k],
        x0,
        acc0,
        u0,
        (a, b, w),
    )
}
