//! armsweep: design-space studies of robot manipulators driven by DC motors.
//!
//! One case (see `docs/model.md`): a rigid serial linkage with DC motors (or
//! ideal torque sources), a controller that linearises its model about the
//! desired trajectory once per period, discretises it exactly (zero-order
//! hold) and applies the one-step optimal law, with state-and-control
//! prediction across one period of computation delay; the plant integrated by
//! RK4. Module map:
//!
//! - [`dynamics`]: linkage description, RNEA, CRBA, kinematics, dual numbers.
//! - [`actuator`], [`model`]: DC motors and a model's state equations.
//! - [`linearise`], [`expm`], [`schedule`]: the controller's design per period.
//! - [`trajectory`], [`integrate`], [`simulate`], [`metrics`]: one case's run.
//! - [`params`], [`robots`], [`case`]: the parameter table and case building.

pub mod actuator;
pub mod analysis;
pub mod bench;
pub mod case;
pub mod discretise;
pub mod dynamics;
pub mod expm;
pub mod integrate;
pub mod linearise;
pub mod metrics;
pub mod model;
pub mod params;
pub mod results;
pub mod robots;
pub mod runner;
pub mod schedule;
pub mod schedule_cache;
pub mod schema;
pub mod simulate;
pub mod small_linalg;
pub mod study;
pub mod trace;
pub mod trajectory;

use metrics::CaseOutcome;
use params::Resolved;
use schedule::{design, DesignWorkspace, Schedule};
use simulate::{simulate, TraceSink, Workspace};

/// Designs and simulates one resolved case from scratch (allocating its
/// buffers); the convenience entry point for single runs.
pub fn run_case(resolved: &Resolved, trace: Option<&mut dyn TraceSink>) -> CaseOutcome {
    let case = &resolved.case;
    let n = case.dof();
    let mut schedule = Schedule::new(n, case.periods);
    let mut dws = DesignWorkspace::new(n);
    let mut ws = Workspace::new(n);
    match design(case, &mut dws, &mut schedule) {
        Ok(()) => simulate(case, &schedule, &mut ws, trace),
        Err(e) => simulate::design_failure(case, e.to_string()),
    }
}
