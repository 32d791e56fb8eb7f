//! armsweep-core: one case of an armsweep study, from the arm's description
//! to its figures of merit. Depends on faer (and thiserror) only.
//!
//! A case (docs/model.md) is a rigid serial linkage driven by DC motors or
//! ideal torque sources, a controller that linearises its model about the
//! desired trajectory once per sampling period, discretises it exactly
//! (zero-order hold) and applies the one-step optimal law with
//! state-and-control prediction across one period of computation delay, and
//! the plant integrated by classic RK4.
//!
//! The split follows Pinocchio's: an immutable [`CaseModel`] (arm, motors,
//! controller settings) and its designed [`Schedule`] are shared read-only by
//! every thread; mutable buffers live in per-thread workspaces
//! ([`DesignWorkspace`], [`Workspace`]) passed to free functions
//! ([`design`], [`simulate`]). Neither the design loop nor the simulation
//! loop allocates.
//!
//! ```no_run
//! # fn case() -> armsweep_core::CaseModel { unimplemented!() }
//! let case: armsweep_core::CaseModel = case(); // built by armsweep-study from parameters
//! let outcome = armsweep_core::run_case(&case, None);
//! println!("MSQERR1 = {:e} rad^2", outcome.msqerr1);
//! ```

// Numerical kernels: index loops mirror the formulas (and the fixed-size
// kernels' unrolling), `!(x > 0.0)` deliberately rejects NaN, and the fdlibm
// constants in `num/trig.rs` are kept digit for digit as published.
#![allow(
    clippy::needless_range_loop,
    clippy::neg_cmp_op_on_partial_ord,
    clippy::excessive_precision
)]

// The layers (docs/architecture.md), bottom to top: num, linalg, dynamics,
// trajectory, model, design, sim; each imports only those before it
// (tests/layers.rs checks). The declarations below are in rustfmt's order.
mod design;
pub mod dynamics;
mod linalg;
mod model;
mod num;
mod sim;
mod trajectory;

/// The largest number of joints an arm may have (the fixed-size buffers of
/// the dynamics, the design and the simulation hold this many).
pub const MAX_DOF: usize = 12;

// The public surface: what the other crates, the tests and the examples use,
// and the types those items' signatures name.

pub use design::batch::{design_batch, DesignBatchWorkspace};
pub use design::cache::{ScheduleCache, ScheduleKey};
pub use design::discretise::Discretiser;
pub use design::linearise::{linearise, linearise_each_direction, AffineModel};
pub use design::schedule::{
    design, desired_state, rk4_growth, weights, DesignError, DesignWorkspace, Schedule,
};
pub use linalg::cholesky::{cholesky_in_place, cholesky_solve, NotPositiveDefinite};
pub use linalg::eigen::{largest_eigenvalue, EigenWorkspace, NoConvergence};
pub use linalg::expm::{expm, ExpmError, ExpmWorkspace};
pub use linalg::expm_augmented::{
    expm_augmented, expm_augmented_lanes, AugmentedExpm, ExpmKernel, ExpmPath, LaneFailures,
};
pub use model::actuator::Motor;
pub use model::case::{CaseModel, ControlSettings, JointLimits, PredictionMethod, Strategy};
pub use model::dyn_model::{Actuation, DynModel, SingularMass};
pub use num::{rounded, shown, Isa, Lane, Lanes, LANES};
pub use sim::integrate::{Derivative, Rk4};
pub use sim::metrics::{desired_extent, CaseOutcome, FailureKind, JointExtent, Status};
pub use sim::{
    bandwidths, batchable, design_failure, prediction_amplification, simulate, simulate_batch,
    simulate_lanes, simulate_long, BatchWorkspace, TraceSink, Workspace, AMPLIFYING,
    LONG_CASE_PERIODS,
};
pub use trajectory::{
    planar_tip, quintic, Elbow, JointMove, Sinusoid, TipMove, TipPathError, Trajectory,
};

/// Designs and simulates one case from scratch (allocating its buffers); the
/// convenience entry point for single runs. Sweeps use [`ScheduleCache`] and
/// reuse workspaces instead. Cases longer than [`LONG_CASE_PERIODS`] are
/// designed window by window ([`simulate_long`]).
pub fn run_case(case: &CaseModel, trace: Option<&mut dyn TraceSink>) -> CaseOutcome {
    let n = case.dof();
    let mut dws = DesignWorkspace::new(n);
    let mut ws = Workspace::new(n);
    if case.periods > LONG_CASE_PERIODS {
        return simulate_long(case, &mut dws, &mut ws, trace);
    }
    let mut schedule = Schedule::for_case(case);
    match design(case, &mut dws, &mut schedule) {
        Ok(()) => simulate(case, &schedule, &mut ws, trace),
        Err(e) => design_failure(case, &e),
    }
}
