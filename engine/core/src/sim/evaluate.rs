//! The forward dynamics of one side (plant or controller) of a batch: the
//! fused fixed-size kernel for lanes of one geometry, or each lane through
//! its own model.

use super::dispatch::KernelIsa;
use crate::dynamics::with_joints;
use crate::dynamics::Planar;
use crate::dynamics::Spatial;
use crate::model::dyn_model::{DynModel, JointTerms, ModelSide};
use crate::num::{Lane, MASK_LANES};
use crate::sim::integrate::Derivative;
use crate::MAX_DOF;

/// How one side (plant or controller) of a batch is evaluated. Built once
/// per batch and read in the hot loop: kept inline rather than boxed.
#[allow(clippy::large_enum_variant)]
pub(super) enum Eval<T: Lane> {
    /// The planar kernel on every lane at once (no inductance).
    Planar {
        n: usize,
        planar: Planar<T>,
        side: ModelSide<T>,
    },
    /// The fused spatial kernel on every lane at once (no inductance).
    Spatial {
        n: usize,
        spatial: Spatial<T>,
        side: ModelSide<T>,
    },
    /// Each lane by its own model's `forward` (inductance, lanes of
    /// different geometry, or the general path).
    PerLane,
}

impl<T: Lane> Eval<T> {
    pub(super) fn of(models: &[&DynModel], inductance: bool) -> Self {
        let n = models[0].dof();
        // One lane: the model's own `forward` runs the same kernels.
        if T::WIDTH == 1 || inductance {
            return Eval::PerLane;
        }
        let mut sides = [models[0].side(); MASK_LANES];
        for (l, m) in models.iter().enumerate() {
            sides[l] = m.side();
        }
        let len = models.len();
        if models[0].spatial().is_some() {
            let mut chains = [models[0].chain(); MASK_LANES];
            for (l, m) in models.iter().enumerate() {
                if m.spatial().is_none() {
                    return Eval::PerLane;
                }
                chains[l] = m.chain();
            }
            return match Spatial::lanes::<T>(&chains[..len]) {
                Some(spatial) => Eval::Spatial {
                    n,
                    spatial,
                    side: ModelSide::lanes(&sides[..len]),
                },
                None => Eval::PerLane,
            };
        }
        let Some(first) = models[0].planar() else {
            return Eval::PerLane;
        };
        let mut planars = [first; MASK_LANES];
        for (l, m) in models.iter().enumerate() {
            match m.planar() {
                Some(p) => planars[l] = p,
                None => return Eval::PerLane,
            }
        }
        match Planar::lanes::<T>(&planars[..len]) {
            Some(planar) => Eval::Planar {
                n,
                planar,
                side: ModelSide::lanes(&sides[..len]),
            },
            None => Eval::PerLane,
        }
    }

    /// `xdot = f(x, u)` on every lane; returns the lanes whose mass matrix
    /// was not positive definite.
    #[inline(always)]
    fn forward<I: KernelIsa>(
        &self,
        models: &[&DynModel],
        inductance: bool,
        x: &[T],
        u: &[T],
        xdot: &mut [T],
    ) -> u32 {
        match self {
            Eval::Planar { n, planar, side } => {
                with_joints!(*n, kernel_forward[I, T, Planar<T>](side, planar, x, u, xdot))
            }
            Eval::Spatial { n, spatial, side } => {
                with_joints!(*n, kernel_forward[I, T, Spatial<T>](side, spatial, x, u, xdot))
            }
            Eval::PerLane => per_lane(models, inductance, x, u, xdot),
        }
    }
}

/// `I::forward` at the joint count `N` (the shape `with_joints!` calls).
#[inline(always)]
fn kernel_forward<I: KernelIsa, T: Lane, K: JointTerms<T, N>, const N: usize>(
    side: &ModelSide<T>,
    kernel: &K,
    x: &[T],
    u: &[T],
    xdot: &mut [T],
) -> u32 {
    I::forward::<T, K, N>(side, kernel, x, u, xdot)
}

/// One side's `xdot = f(x, u)` under the held command `u`, for [`Rk4`].
pub(super) struct Rhs<'a, T: Lane, I> {
    pub(super) eval: &'a Eval<T>,
    pub(super) models: &'a [&'a DynModel],
    pub(super) inductance: bool,
    pub(super) u: &'a [T],
    pub(super) isa: std::marker::PhantomData<I>,
}

impl<T: Lane, I: KernelIsa> Derivative<T> for Rhs<'_, T, I> {
    #[inline(always)]
    fn eval(&mut self, x: &[T], xdot: &mut [T]) -> u32 {
        self.eval
            .forward::<I>(self.models, self.inductance, x, self.u, xdot)
    }
}

/// Each lane through its own model (the scalar `forward`).
pub(super) fn per_lane<T: Lane>(
    models: &[&DynModel],
    inductance: bool,
    x: &[T],
    u: &[T],
    xdot: &mut [T],
) -> u32 {
    if let (Some(x), Some(u), Some(xdot)) =
        (T::as_scalars(x), T::as_scalars(u), T::as_scalars_mut(xdot))
    {
        let r = if inductance {
            models[0].forward_with_current(x, u, xdot)
        } else {
            models[0].forward(x, u, xdot)
        };
        return u32::from(r.is_err());
    }
    let (len, nu) = (x.len(), u.len());
    let mut bad = 0;
    for l in 0..T::WIDTH {
        let model = models[l.min(models.len() - 1)];
        let (mut xl, mut ul, mut dl) = ([0.0; 3 * MAX_DOF], [0.0; MAX_DOF], [0.0; 3 * MAX_DOF]);
        for i in 0..len {
            xl[i] = x[i].lane(l);
        }
        for i in 0..nu {
            ul[i] = u[i].lane(l);
        }
        let r = if inductance {
            model.forward_with_current(&xl[..len], &ul[..nu], &mut dl[..len])
        } else {
            model.forward(&xl[..len], &ul[..nu], &mut dl[..len])
        };
        if r.is_err() {
            bad |= 1 << l;
        }
        for i in 0..len {
            xdot[i].set_lane(l, dl[i]);
        }
    }
    bad
}
