//! The numbers issue 2 requires, with the defaults of docs/model.md (planar2r, T = T2 =
//! 0.05 s, T1 = 1 ms, t_f = pi, delay 1 with prediction).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use armsweep_core::Status;
use armsweep_study::params::{parse_assignment, resolve, Settings};

fn run(sets: &[&str]) -> armsweep_core::CaseOutcome {
    let mut settings = Settings::new();
    for s in sets {
        let (spec, v) = parse_assignment(s).unwrap();
        settings.insert(spec.name, v);
    }
    let resolved = resolve(&settings).unwrap();
    armsweep_core::run_case(&resolved.case, None)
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
    let o = run(&["payload_error=0.1"]);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    assert_rel("msqerr1", o.msqerr1, 2.0810e-5, 1e-3);
    assert_rel("msqerr2", o.msqerr2, 1.0110e-3, 1e-3);
    assert_eq!(o.saturated_periods, 0);
}

#[test]
fn ideal_actuator_case_with_ten_percent_payload_error() {
    let o = run(&["payload_error=0.1", "actuator=ideal"]);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    assert_rel("msqerr1", o.msqerr1, 5.3415e-4, 1e-3);
    assert_rel("msqerr2", o.msqerr2, 1.7638e-2, 1e-3);
}
