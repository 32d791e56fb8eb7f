//! Speed must not change results: a case run with a schedule from the shared
//! cache (designed for another case) equals the same case designed afresh,
//! bit for bit; and the cache key separates exactly what the design reads.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use armsweep_core::{ScheduleCache, ScheduleKey};
use armsweep_study::params::{parse_assignment, resolve, Resolved, Settings};
use armsweep_study::{execute, Workspaces};

fn resolved(sets: &[&str]) -> Resolved {
    let mut s = Settings::new();
    for a in sets {
        let (spec, v) = parse_assignment(a).unwrap();
        s.insert(spec.name, v);
    }
    resolve(&s).unwrap()
}

#[test]
fn cached_schedule_gives_bit_identical_results() {
    let cache = ScheduleCache::default();
    let mut ws = Workspaces::default();
    // Designs the schedule for the nominal plant...
    let first = resolved(&["payload_error=0"]);
    execute(&first.case, &mut ws, &cache);
    // ...which these plant-side variants reuse.
    for sets in [
        &["payload_error=0.1"][..],
        &["payload_error=0.2", "plant.inductance=true"],
        &["payload_error=0.1", "control.delay=0"],
        &["payload_error=0.1", "control.prediction=false"],
        &["plant.friction=0.3", "plant.motor.ra=1.2"],
    ] {
        let r = resolved(sets);
        assert_eq!(
            ScheduleKey::of(&r.case),
            ScheduleKey::of(&first.case),
            "{sets:?} shares the design"
        );
        let cached = execute(&r.case, &mut ws, &cache);
        let fresh = armsweep_core::run_case(&r.case, None);
        assert_eq!(cached, fresh, "{sets:?}");
        assert_eq!(cached.msqerr1.to_bits(), fresh.msqerr1.to_bits());
    }
    let (hits, misses) = cache.stats();
    assert_eq!((hits, misses), (5, 1));
}

#[test]
fn the_key_separates_controller_side_parameters() {
    let base = ScheduleKey::of(&resolved(&[]).case);
    for sets in [
        &["motor.gear_ratio=31"][..],
        &["control.period=0.025"],
        &["robot.payload=2"],
        &["trajectory.omega=2.5"],
        &["trajectory.phase=0,0.1"],
        &["control.q2=0.001"],
        &["actuator=ideal"],
        &["motor.bandwidth=200"],
        &["duration=3"],
        &["robot=planar3r"],
    ] {
        assert_ne!(
            ScheduleKey::of(&resolved(sets).case),
            base,
            "{sets:?} must not share the design"
        );
    }
    // Parameters the design never reads do not split the cache.
    for sets in [
        &["motor.vmax=30"][..],
        &["motor.la=0.01"],
        &["integration.step=0.0005"],
        &["control.prediction_step=0.01"],
    ] {
        assert_eq!(ScheduleKey::of(&resolved(sets).case), base, "{sets:?}");
    }
}

#[test]
fn a_small_budget_evicts_without_changing_results() {
    let tiny = ScheduleCache::with_budget(1);
    let big = ScheduleCache::default();
    let (mut w1, mut w2) = (Workspaces::default(), Workspaces::default());
    for g in [20.0, 30.0, 20.0] {
        let r = resolved(&[&format!("motor.gear_ratio={g}"), "payload_error=0.1"]);
        assert_eq!(
            execute(&r.case, &mut w1, &tiny),
            execute(&r.case, &mut w2, &big)
        );
    }
    assert_eq!(tiny.stats(), (0, 3), "nothing fits the tiny budget");
    assert_eq!(big.stats(), (1, 2));
}
