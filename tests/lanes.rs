//! Batched simulation (docs/performance.md, "Lanes"): a case's outcome is
//! bit for bit the same alone or in a batch, whichever cases share the
//! batch, whatever the lane width or the instruction set, in full and ragged
//! batches, with lanes that saturate, diverge or succeed side by side.

use armsweep_core::{
    batchable, simulate, simulate_batch, simulate_lanes, BatchWorkspace, CaseModel, CaseOutcome,
    DesignWorkspace, Isa, Lanes, Schedule, ScheduleCache, Workspace, LANES,
};
use armsweep_study::params::{parse_assignment, resolve, Settings};

fn case(sets: &[String]) -> CaseModel {
    let mut settings = Settings::new();
    for s in sets {
        let (spec, v) = parse_assignment(s).unwrap();
        settings.insert(spec.name, v);
    }
    resolve(&settings).unwrap().case
}

/// Every field, floats by their bits (NaN included).
fn fingerprint(o: &CaseOutcome) -> String {
    let bits = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{:x}", x.to_bits()))
            .collect::<Vec<_>>()
            .join(",")
    };
    let opt = |x: Option<f64>| x.map_or("none".into(), |v| format!("{:x}", v.to_bits()));
    format!(
        "{:?}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}",
        o.status,
        o.message,
        bits(&[o.msqerr1, o.msqerr2, o.max_position_error]),
        opt(o.final_tip_error),
        opt(o.final_position_error),
        bits(&o.peak_command),
        o.saturated_periods,
        opt(o.prediction_amplification),
        bits(&o.bandwidth_electrical),
        bits(&o.bandwidth_no_load),
        bits(&o.bandwidth_loaded),
        o.peak_command.len(),
        o.message.len()
    )
}

/// A family of cases sharing one controller: only plant-side settings and
/// the supply differ. Some saturate (heavy payloads, low Vmax), one diverges
/// (a plant armature resistance of 0.01 ohm).
fn family(base: &[&str]) -> Vec<CaseModel> {
    let plant_sides: [&[&str]; 11] = [
        &["payload_error=0"],
        &["payload_error=0.1"],
        &["payload_error=0.2", "plant.friction=0.05"],
        &["payload_error=20"],
        &["motor.vmax=12"],
        &["plant.motor.ra=0.01"],
        &["plant.link_mass_error=0.3", "payload_error=-0.5"],
        &["plant.motor.jm=1e-5", "plant.motor.bm=2e-4"],
        &["payload_error=0.05", "motor.vmax=30"],
        &["plant.friction=0.2"],
        &["payload_error=100"],
    ];
    plant_sides
        .iter()
        .map(|extra| {
            case(
                &base
                    .iter()
                    .chain(extra.iter())
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>(),
            )
        })
        .collect()
}

fn alone(c: &CaseModel, schedule: &Schedule) -> String {
    let mut ws = Workspace::new(c.dof());
    fingerprint(&simulate(c, schedule, &mut ws, None))
}

fn check_family(base: &[&str]) {
    let cases = family(base);
    let cache = ScheduleCache::default();
    let mut dws = DesignWorkspace::new(cases[0].dof());
    let schedule = cache.get_or_design(&cases[0], &mut dws).unwrap();
    for c in &cases {
        assert!(
            batchable(&cases[0], c),
            "{base:?}: the family shares a batch"
        );
        assert!(
            std::sync::Arc::ptr_eq(&schedule, &cache.get_or_design(c, &mut dws).unwrap()),
            "and a schedule"
        );
    }
    let want: Vec<String> = cases.iter().map(|c| alone(c, &schedule)).collect();
    let fallback = base
        .iter()
        .any(|s| s.contains("inductance") || s.contains("puma"));
    assert!(
        fallback || want.iter().any(|f| f.starts_with("Diverged")),
        "{base:?}: a lane diverges"
    );
    assert!(
        want.iter().any(|f| f.split('|').nth(6) != Some("0")),
        "{base:?}: some lanes saturate"
    );
    assert!(
        want.iter().any(|f| f.starts_with("Ok")),
        "{base:?}: lanes succeed"
    );
    let refs: Vec<&CaseModel> = cases.iter().collect();
    let n = cases[0].dof();
    // Every instruction set this processor has, full and ragged batches,
    // in two different groupings.
    for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512]
        .into_iter()
        .filter(|i| i.available())
    {
        let mut ws = BatchWorkspace::with_isa(n, isa);
        assert_eq!(ws.isa(), isa);
        for order in [false, true] {
            let mut idx: Vec<usize> = (0..cases.len()).collect();
            if order {
                idx.reverse();
                idx.rotate_left(3);
            }
            for chunk in idx.chunks(LANES) {
                let batch: Vec<&CaseModel> = chunk.iter().map(|&i| refs[i]).collect();
                let got = simulate_batch(&batch, &schedule, &mut ws);
                for (k, &i) in chunk.iter().enumerate() {
                    assert_eq!(
                        fingerprint(&got[k]),
                        want[i],
                        "{base:?} on {isa:?}: case {i} in batch {chunk:?}"
                    );
                }
            }
        }
    }
    // Other lane widths, generic code on the baseline instruction set.
    let mut w1 = Workspace::<Lanes<1>>::new(n);
    let mut w4 = Workspace::<Lanes<4>>::new(n);
    for (i, c) in refs.iter().enumerate() {
        assert_eq!(
            fingerprint(&simulate_lanes(&[c], &schedule, &mut w1)[0]),
            want[i],
            "width 1, case {i}"
        );
    }
    for chunk in (0..cases.len()).collect::<Vec<_>>().chunks(4) {
        let batch: Vec<&CaseModel> = chunk.iter().map(|&i| refs[i]).collect();
        let got = simulate_lanes(&batch, &schedule, &mut w4);
        for (k, &i) in chunk.iter().enumerate() {
            assert_eq!(fingerprint(&got[k]), want[i], "width 4, case {i}");
        }
    }
}

#[test]
fn batched_planar2r_is_bit_identical_to_alone() {
    check_family(&["duration=1"]);
    check_family(&["duration=1", "control.delay=0"]);
    check_family(&["duration=1", "control.prediction_method=linear"]);
    check_family(&["duration=1", "control.prediction=false"]);
}

#[test]
fn batched_planar3r_and_moves_are_bit_identical_to_alone() {
    check_family(&["robot=planar3r", "duration=1"]);
    check_family(&[
        "robot=planar3r",
        "trajectory.kind=tip",
        "trajectory.move_time=0.5",
        "control.period=0.01",
        "control.prediction_step=0.0025",
    ]);
    check_family(&["trajectory.kind=joint", "trajectory.move_time=0.4"]);
}

#[test]
fn batched_per_lane_fallbacks_are_bit_identical_to_alone() {
    // Inductance and the spatial arm take each lane through its own model.
    check_family(&["duration=0.3", "plant.inductance=true"]);
    check_family(&["robot=puma560", "duration=0.2"]);
}

#[test]
fn cases_that_cannot_share_a_batch_are_told_apart() {
    let a = case(&["payload_error=0.1".into()]);
    for other in [
        "control.period=0.025",
        "motor.gear_ratio=20",
        "integration.step=0.0005",
        "trajectory.omega=3",
        "control.delay=0",
        "duration=2",
    ] {
        assert!(!batchable(&a, &case(&[other.to_string()])), "{other}");
    }
    assert!(batchable(
        &a,
        &case(&["payload_error=0.3".into(), "motor.vmax=20".into()])
    ));
}
