//! Batched simulation (docs/performance.md, "Lanes"): a case's outcome is
//! bit for bit the same alone or in a batch, whichever cases share the
//! batch, whatever the lane width or the instruction set, in full and ragged
//! batches, with lanes that saturate, diverge or succeed side by side.

mod common;
use common::case;

use armsweep_core::{
    batchable, simulate, simulate_batch, simulate_lanes, BatchWorkspace, CaseModel, CaseOutcome,
    DesignWorkspace, Isa, Lanes, Schedule, ScheduleCache, Workspace, LANES,
};
use armsweep_core::{design, design_batch, DesignBatchWorkspace};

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
        "{:?}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}",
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
        o.message.len(),
        bits(&o.rms_current),
        bits(&o.peak_current),
        bits(&o.final_current),
        // The Panda's limits: the extents' min and max are exact in lanes.
        bits(&o.position_limit_ratio),
        bits(&o.velocity_limit_ratio)
    )
}

/// A family of cases sharing one controller: only plant-side settings and
/// the supply differ. Some saturate (heavy payloads, low Vmax), one diverges
/// (a plant armature resistance of 0.01 ohm).
fn family(base: &[&str]) -> Vec<CaseModel> {
    family_sides()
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

/// The plant-side settings of [`family`].
fn family_sides() -> [&'static [&'static str]; 11] {
    [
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
    ]
}

fn alone(c: &CaseModel, schedule: &Schedule) -> String {
    let mut ws = Workspace::new(c.dof());
    fingerprint(&simulate(c, schedule, &mut ws, None))
}

fn check_family(base: &[&str]) {
    check_cases(base, family(base), true);
}

/// `cases` alone against every batching of them; `shared`: they must share
/// one schedule (otherwise each lane follows its own).
fn check_cases(base: &[&str], cases: Vec<CaseModel>, shared: bool) {
    let cache = ScheduleCache::default();
    let mut dws = DesignWorkspace::new(cases[0].dof());
    let schedules: Vec<_> = cases
        .iter()
        .map(|c| cache.get_or_design(c, &mut dws).unwrap())
        .collect();
    for (c, s) in cases.iter().zip(&schedules) {
        assert!(
            batchable(&cases[0], c),
            "{base:?}: the family shares a batch"
        );
        if shared {
            assert!(
                std::sync::Arc::ptr_eq(&schedules[0], s),
                "{base:?}: and a schedule"
            );
        }
    }
    if !shared {
        assert!(
            !std::sync::Arc::ptr_eq(&schedules[0], &schedules[1]),
            "{base:?}: own schedules"
        );
    }
    let want: Vec<String> = cases
        .iter()
        .zip(&schedules)
        .map(|(c, s)| alone(c, s))
        .collect();
    let fallback = !shared
        || base
            .iter()
            .any(|s| s.contains("inductance") || s.contains("puma"));
    assert!(
        fallback || want.iter().any(|f| f.starts_with("Diverged")),
        "{base:?}: a lane diverges"
    );
    assert!(
        want.iter().any(|f| f.starts_with("Ok")),
        "{base:?}: lanes succeed"
    );
    if shared {
        assert!(
            want.iter().any(|f| f.split('|').nth(6) != Some("0")),
            "{base:?}: some lanes saturate"
        );
    }
    let refs: Vec<&CaseModel> = cases.iter().collect();
    let n = cases[0].dof();
    let lane_schedules =
        |chunk: &[usize]| -> Vec<&Schedule> { chunk.iter().map(|&i| &*schedules[i]).collect() };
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
                let got = simulate_batch(&batch, &lane_schedules(chunk), &mut ws);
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
    for i in 0..cases.len() {
        let got = simulate_lanes(&[refs[i]], &lane_schedules(&[i]), &mut w1);
        assert_eq!(fingerprint(&got[0]), want[i], "width 1, case {i}");
    }
    for chunk in (0..cases.len()).collect::<Vec<_>>().chunks(4) {
        let batch: Vec<&CaseModel> = chunk.iter().map(|&i| refs[i]).collect();
        let got = simulate_lanes(&batch, &lane_schedules(chunk), &mut w4);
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
fn batched_per_lane_fallbacks_and_puma_are_bit_identical_to_alone() {
    // Inductance takes each lane through its own model; puma560 (6 joints)
    // and the Panda (7 joints, from URDF) the fused spatial kernel in lanes.
    check_family(&["duration=0.3", "plant.inductance=true"]);
    check_family(&["robot=puma560", "duration=0.2"]);
    let panda = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/panda/panda.urdf");
    check_family(&[&format!("robot={panda}"), "duration=0.2"]);
    // Its outcome measures the motion against the joints' limits.
    assert_eq!(case(&[format!("robot={panda}")]).joint_limits.len(), 7);
}

#[test]
fn lanes_with_their_own_controllers_are_bit_identical_to_alone() {
    // Gear ratios and weights differ: every lane follows its own schedule.
    for (robot, extra) in [
        ("planar2r", "duration=1"),
        ("planar3r", "duration=1"),
        ("planar2r", "control.prediction_method=linear"),
        ("puma560", "duration=0.3"),
    ] {
        let cases: Vec<CaseModel> = (0..11)
            .map(|i| {
                let kg = [
                    10.0, 20.0, 30.0, 40.0, 60.0, 15.0, 25.0, 35.0, 45.0, 50.0, 70.0,
                ][i];
                case(&[
                    format!("robot={robot}"),
                    format!(
                        "motor.gear_ratio={}",
                        if robot == "puma560" { 2.0 * kg } else { kg }
                    ),
                    format!("control.q1_velocity={}", 0.5 + 0.1 * i as f64),
                    format!("payload_error={}", 0.02 * i as f64),
                    extra.to_string(),
                ])
            })
            .collect();
        check_cases(&[robot, extra], cases, false);
    }
}

#[test]
fn designs_in_lanes_are_bit_identical_to_designs_alone() {
    // Eleven designs of one period count with their own periods (so their
    // own squarings), gear ratios, weights, prediction methods and
    // trajectories; one lane fails (no weights at all) and the others go on.
    // Planar batches linearise in lanes (DC motors, ideal actuators); a
    // batch mixing the two, and puma560, lane by lane.
    let planar = [
        10.0, 20.0, 30.0, 40.0, 60.0, 15.0, 25.0, 35.0, 45.0, 50.0, 70.0,
    ];
    let puma = [
        40.0, 60.0, 80.0, 100.0, 120.0, 50.0, 70.0, 90.0, 110.0, 65.0, 75.0,
    ];
    // Which cases have ideal actuators: none, all, or the even ones.
    for (robot, kgs, ideal) in [
        ("planar2r", planar, "none"),
        ("planar3r", planar, "none"),
        ("planar3r", planar, "all"),
        ("planar2r", planar, "even"),
        ("puma560", puma, "none"),
    ] {
        let cases: Vec<CaseModel> = (0..11)
            .map(|i| {
                let period = [
                    0.05, 0.02, 0.01, 0.1, 0.04, 0.025, 0.2, 0.05, 0.03, 0.08, 0.06,
                ][i];
                let mut sets = vec![
                    format!("robot={robot}"),
                    format!("motor.gear_ratio={}", kgs[i]),
                    format!("control.period={period}"),
                    format!("duration={}", 40.0 * period),
                    format!("control.q1_velocity={}", 0.5 + 0.1 * i as f64),
                ];
                if i % 3 == 1 {
                    sets.push("control.prediction_method=linear".into());
                }
                if ideal == "all" || (ideal == "even" && i % 2 == 0) {
                    sets.push("actuator=ideal".into());
                }
                if i == 4 {
                    sets.extend(
                        [
                            "control.q1_position=0",
                            "control.q1_velocity=0",
                            "control.q2=0",
                        ]
                        .map(String::from),
                    );
                }
                if i == 7 && robot != "puma560" {
                    sets.extend(
                        ["trajectory.kind=joint", "trajectory.move_time=1"].map(String::from),
                    );
                }
                case(&sets)
            })
            .collect();
        let n = cases[0].dof();
        let print = |r: &Option<String>, s: &Schedule| format!("{r:?} {s:?}");
        let alone: Vec<String> = cases
            .iter()
            .map(|c| {
                let mut s = Schedule::for_case(c);
                let r = design(c, &mut DesignWorkspace::new(n), &mut s).err();
                print(&r.map(|e| e.to_string()), &s)
            })
            .collect();
        assert!(
            alone[4].starts_with("Some(\"Γ'Q1Γ"),
            "{robot}: lane 4 fails alone"
        );
        for (isa, width) in [
            (Isa::detect(), LANES),
            (Isa::detect(), 3),
            (Isa::Avx2, LANES),
            (Isa::Baseline, LANES),
        ] {
            if !isa.available() {
                continue;
            }
            let mut ws = DesignBatchWorkspace::with_isa(n, isa);
            for (b, chunk) in cases.chunks(width).enumerate() {
                let refs: Vec<&CaseModel> = chunk.iter().collect();
                let mut out: Vec<Schedule> = refs.iter().map(|c| Schedule::for_case(c)).collect();
                let mut errors = vec![None; refs.len()];
                design_batch(&refs, &mut ws, &mut out, &mut errors);
                for (l, (s, e)) in out.iter().zip(&errors).enumerate() {
                    let r = e.as_ref().map(|e| e.to_string());
                    assert!(
                        print(&r, s) == alone[b * width + l],
                        "{robot}, width {width}, {isa:?}: case {} differs in a batch",
                        b * width + l
                    );
                }
            }
        }
    }
}

#[test]
fn cases_that_cannot_share_a_batch_are_told_apart() {
    let a = case(&["payload_error=0.1"]);
    for other in [
        "control.period=0.025",
        "integration.step=0.0005",
        "trajectory.omega=3",
        "control.delay=0",
        "duration=2",
        "actuator=ideal",
        "control.prediction_step=0.025",
    ] {
        assert!(!batchable(&a, &case(&[other.to_string()])), "{other}");
    }
    assert!(batchable(
        &a,
        &case(&["payload_error=0.3", "motor.vmax=20"])
    ));
    assert!(
        batchable(&a, &case(&["motor.gear_ratio=20", "control.q2=1e-4"])),
        "controllers may differ"
    );
}

#[test]
fn batched_planar_arms_of_eight_joints_are_bit_identical_to_alone() {
    // The planar kernel in lanes beyond 6 joints: planar3r extended to 8
    // links, the family's plant sides.
    use armsweep_core::dynamics::PlanarLink;
    use armsweep_study::params::resolve_with;
    use armsweep_study::robots::{builtin, Kinematics};
    let mut def = builtin("planar3r").unwrap();
    let Kinematics::Planar(links) = &mut def.kinematics else {
        unreachable!("planar3r is planar")
    };
    while links.len() < 8 {
        let last = links[links.len() - 1].clone();
        links.push(PlanarLink {
            length: last.length * 0.8,
            mass: last.mass * 0.7,
            com: last.com * 0.8,
            inertia: last.inertia * 0.5,
        });
        def.motors.push(def.motors[2]);
    }
    def.name = "planar8r".into();
    let base = ["duration=0.3"];
    let cases: Vec<CaseModel> = family_sides()
        .iter()
        .map(|extra| {
            let sets: Vec<&str> = base.iter().chain(extra.iter()).copied().collect();
            resolve_with(&common::settings(&sets), Some(&def))
                .unwrap_or_else(|e| panic!("{sets:?}: {e}"))
                .case
        })
        .collect();
    assert_eq!(cases[0].dof(), 8);
    check_cases(&["planar8r"], cases, true);
}
