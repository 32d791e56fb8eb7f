//! A batch's instruction set: the loop and its fixed-size kernels compiled
//! once per instruction set, chosen at run time.

use super::{simulate_lanes, simulate_lanes_on, Workspace};
use crate::design::schedule::Schedule;
use crate::model::case::CaseModel;
use crate::model::dyn_model::{forward_lanes, JointTerms, ModelSide};
use crate::num::{Isa, Lane, Lanes, LANES};
use crate::sim::metrics::CaseOutcome;

/// Where the fixed-size kernels of a batch are compiled: one out-of-line
/// copy per kernel and instruction set, called from the loop (the loop
/// itself is compiled for the same instruction set).
pub(super) trait KernelIsa {
    fn forward<T: Lane, K: JointTerms<T, N>, const N: usize>(
        side: &ModelSide<T>,
        kernel: &K,
        x: &[T],
        u: &[T],
        xdot: &mut [T],
    ) -> u32;
}

/// The build's baseline instruction set.
pub(super) struct Baseline;

impl KernelIsa for Baseline {
    #[inline(always)]
    fn forward<T: Lane, K: JointTerms<T, N>, const N: usize>(
        side: &ModelSide<T>,
        kernel: &K,
        x: &[T],
        u: &[T],
        xdot: &mut [T],
    ) -> u32 {
        forward_baseline::<T, K, N>(side, kernel, x, u, xdot)
    }
}

#[inline(never)]
pub(super) fn forward_baseline<T: Lane, K: JointTerms<T, N>, const N: usize>(
    side: &ModelSide<T>,
    kernel: &K,
    x: &[T],
    u: &[T],
    xdot: &mut [T],
) -> u32 {
    forward_lanes::<T, K, N>(side, kernel, x, u, xdot)
}

/// An instruction set's marker, its out-of-line kernel and its batch entry:
/// the loop and every fixed-size kernel compiled with `$features`.
macro_rules! instruction_set {
    ($marker:ident, $kernel:ident, $batch:ident, $features:literal, $what:literal) => {
        #[doc = concat!("Kernels compiled for ", $what, "; instantiated only under [`", stringify!($batch), "`].")]
        #[cfg(target_arch = "x86_64")]
        struct $marker;

        #[cfg(target_arch = "x86_64")]
        impl KernelIsa for $marker {
            #[inline(always)]
            fn forward<T: Lane, K: JointTerms<T, N>, const N: usize>(
                side: &ModelSide<T>,
                kernel: &K,
                x: &[T],
                u: &[T],
                xdot: &mut [T],
            ) -> u32 {
                // SAFETY: this marker is used only by its batch entry, which
                // `simulate_batch` calls only where the processor has
                // these features (`Isa::available`).
                unsafe { $kernel::<T, K, N>(side, kernel, x, u, xdot) }
            }
        }

        #[doc = concat!("The plant's forward dynamics compiled for ", $what, ".")]
        ///
        /// # Safety
        ///
        /// The processor must have the instruction set the function is
        /// compiled for (check with [`Isa::available`]).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $kernel<T: Lane, K: JointTerms<T, N>, const N: usize>(
            side: &ModelSide<T>,
            kernel: &K,
            x: &[T],
            u: &[T],
            xdot: &mut [T],
        ) -> u32 {
            forward_lanes::<T, K, N>(side, kernel, x, u, xdot)
        }

        #[doc = concat!("[`simulate_lanes`] compiled for ", $what, ".")]
        ///
        /// # Safety
        ///
        /// The processor must have the instruction set the function is
        /// compiled for (check with [`Isa::available`]).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $batch(
            cases: &[&CaseModel],
            schedules: &[&Schedule],
            ws: &mut Workspace<Lanes<LANES>>,
        ) -> Vec<CaseOutcome> {
            simulate_lanes_on::<LANES, $marker>(cases, schedules, ws)
        }
    };
}

instruction_set!(OnAvx2, forward_avx2, batch_avx2, "avx2", "AVX2");
instruction_set!(
    OnAvx512,
    forward_avx512,
    batch_avx512,
    "avx512f,avx512dq,avx512vl,avx2",
    "AVX-512 F, DQ and VL"
);

/// A per-thread workspace for batches of [`LANES`] cases, with the
/// instruction set its loop is dispatched to.
pub struct BatchWorkspace {
    isa: Isa,
    lanes: Workspace<Lanes<LANES>>,
}

impl BatchWorkspace {
    /// Buffers for batches of cases of up to `n` joints, on the best
    /// instruction set this processor has.
    pub fn new(n: usize) -> Self {
        Self::with_isa(n, Isa::detect())
    }

    /// As [`BatchWorkspace::new`] on `isa`, or on the best available one if
    /// this processor lacks `isa` (the results are the same on every one).
    pub fn with_isa(n: usize, isa: Isa) -> Self {
        BatchWorkspace {
            isa: if isa.available() { isa } else { Isa::detect() },
            lanes: Workspace::new(n),
        }
    }

    pub fn isa(&self) -> Isa {
        self.isa
    }
}

/// [`simulate_lanes`] with [`LANES`] lanes, compiled for the workspace's
/// instruction set.
pub fn simulate_batch(
    cases: &[&CaseModel],
    schedules: &[&Schedule],
    ws: &mut BatchWorkspace,
) -> Vec<CaseOutcome> {
    let lanes = &mut ws.lanes;
    match ws.isa {
        // SAFETY: `BatchWorkspace` holds only instruction sets
        // `Isa::available` confirmed on this processor.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { batch_avx512(cases, schedules, lanes) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { batch_avx2(cases, schedules, lanes) },
        _ => simulate_lanes(cases, schedules, lanes),
    }
}
