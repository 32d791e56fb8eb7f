//! Two reference figures pinned to a relative 1e-6, with the defaults of
//! docs/model.md (planar2r, T = 0.05 s, T1 = 1 ms, t_f = pi, delay 1 with
//! prediction) but the paper's T2 = T (the values were computed with it;
//! the default is T/10), and a 10 % payload error.
//!
//! Provenance: the values came with the project's second issue, computed
//! outside this repository; that computation is not here to be rerun, so
//! these are a regression pin (a change of model or numerics shows here
//! first), not an independent check. The independent checks of the same
//! physics are elsewhere: tests/dynamics.rs holds the dynamics to
//! Pinocchio's values, tests/controller.rs the control law to its one-step
//! optimum and the Jacobians to finite differences, tests/discretisation.rs
//! the design's exponentials to the dense one and to closed forms.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;

use armsweep_core::Status;

/// The paper's T2 = T at the default T = 0.05 s.
const PAPER_T2: &str = "control.prediction_step=0.05";

fn run(sets: &[&str]) -> armsweep_core::CaseOutcome {
    armsweep_core::run_case(&common::case(sets), None)
}

fn assert_rel(name: &str, got: f64, want: f64, tol: f64) {
    let rel = (got - want).abs() / want.abs();
    assert!(
        rel <= tol,
        "{name}: got {got:.6e}, want {want:.6e} (relative error {rel:.2e} > {tol:.0e})"
    );
}

#[test]
fn dc_motor_case_with_ten_percent_payload_error() {
    let o = run(&["payload_error=0.1", PAPER_T2]);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    assert_rel("msqerr1", o.msqerr1, 2.0821277715e-5, 1e-6);
    assert_rel("msqerr2", o.msqerr2, 1.0114162118e-3, 1e-6);
    assert_eq!(o.saturated_periods, 0);
}

#[test]
fn ideal_actuator_case_with_ten_percent_payload_error() {
    let o = run(&["payload_error=0.1", "actuator=ideal", PAPER_T2]);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    assert_rel("msqerr1", o.msqerr1, 5.3413288962e-4, 1e-6);
    assert_rel("msqerr2", o.msqerr2, 1.7635234005e-2, 1e-6);
}
