//! Linearisation, discretisation, the control law and how each parameter
//! changes a whole case (issue 2).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;
use common::resolved;

use armsweep_core::CaseModel;
use armsweep_core::Discretiser;
use armsweep_core::{design, desired_state, weights, DesignWorkspace, Schedule};
use armsweep_core::{linearise, linearise_each_direction, AffineModel};
use armsweep_core::{CaseOutcome, Status};

fn run(sets: &[&str]) -> CaseOutcome {
    armsweep_core::run_case(&resolved(sets).case, None)
}

#[test]
fn dual_number_jacobians_match_finite_differences() {
    for sets in [
        &["robot=planar2r"][..],
        &["robot=planar3r", "actuator=ideal"],
        &["robot=puma560"],
        &["robot=puma560", "actuator=ideal"],
        // 7 joints: the Panda from URDF.
        &[concat!(
            "robot=",
            env!("CARGO_MANIFEST_DIR"),
            "/robots/panda/panda.urdf"
        )],
    ] {
        let case = resolved(sets).case;
        let model = &case.controller;
        let n = model.dof();
        let (mut x0, mut acc0) = (vec![0.0; 2 * n], vec![0.0; n]);
        desired_state(model, &case.trajectory, 0.37, &mut x0, &mut acc0);
        let mut lin = AffineModel::zeros(n);
        linearise(model, &x0, &acc0, &mut lin).unwrap();
        let f = |x: &[f64], u: &[f64]| {
            let mut d = vec![0.0; 2 * n];
            model.forward(x, u, &mut d).unwrap();
            d
        };
        // f(x0, u0) reproduces the nominal acceleration.
        let f0 = f(&x0, &lin.u0);
        for i in 0..n {
            assert!(
                (f0[n + i] - acc0[i]).abs() < 1e-8 * (1.0 + acc0[i].abs()),
                "{sets:?}: nominal acc"
            );
        }
        // The fourth-order central difference (-f(+2h) + 8 f(+h) - 8 f(-h)
        // + f(-2h)) / 12h at h = 1e-3 (1 + |x|): truncation ~h^4 |f^(5)| / 30,
        // about 1e-13 here, and rounding ~eps |f| / h, about 1e-13 |f|. The
        // dual numbers are exact to rounding, so they agree to the
        // difference's own error: 1e-9 relative to the derivative and the
        // function's scale leaves orders of margin (the worst seen is printed).
        let mut worst: f64 = 0.0;
        let mut check = |what: String, exact: f64, fd: f64, scale: f64| {
            let err = (exact - fd).abs() / (1.0 + fd.abs() + scale);
            worst = worst.max(err);
            assert!(err < 1e-9, "{sets:?} {what}: {exact} vs {fd} ({err:.1e})");
        };
        let scale = f0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let stencil = |g: &dyn Fn(f64) -> Vec<f64>, h: f64| -> Vec<f64> {
            let (p2, p1, m1, m2) = (g(2.0 * h), g(h), g(-h), g(-2.0 * h));
            (0..2 * n)
                .map(|i| (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h))
                .collect()
        };
        for k in 0..2 * n {
            let h = 1e-3 * (1.0 + x0[k].abs());
            let along = |d: f64| {
                let mut x = x0.clone();
                x[k] += d;
                f(&x, &lin.u0)
            };
            let fd = stencil(&along, h);
            for i in 0..2 * n {
                check(format!("A[{i},{k}]"), lin.a[i * 2 * n + k], fd[i], scale);
            }
        }
        for k in 0..n {
            let h = 1e-3 * (1.0 + lin.u0[k].abs());
            let along = |d: f64| {
                let mut u = lin.u0.clone();
                u[k] += d;
                f(&x0, &u)
            };
            let fd = stencil(&along, h);
            for i in 0..2 * n {
                check(format!("B[{i},{k}]"), lin.b[i * n + k], fd[i], scale);
            }
        }
        eprintln!("{sets:?}: worst Jacobian difference {worst:.1e}");
    }
}

#[test]
fn one_jet_pass_gives_the_bits_of_one_dual_pass_per_direction() {
    for sets in [
        &["robot=planar2r"][..],
        &["robot=planar2r", "actuator=ideal", "payload_error=0.2"],
        &["robot=planar3r"],
        &["robot=planar3r", "trajectory.kind=tip"],
        &["robot=puma560"],
        &["robot=puma560", "actuator=ideal"],
        // 7 joints: the Panda from URDF.
        &[concat!(
            "robot=",
            env!("CARGO_MANIFEST_DIR"),
            "/robots/panda/panda.urdf"
        )],
    ] {
        let case = resolved(sets).case;
        let model = &case.controller;
        let n = model.dof();
        for t in [0.0, 0.37, 1.1, 2.9] {
            let (mut x0, mut acc0) = (vec![0.0; 2 * n], vec![0.0; n]);
            desired_state(model, &case.trajectory, t, &mut x0, &mut acc0);
            let (mut jet, mut each) = (AffineModel::zeros(n), AffineModel::zeros(n));
            linearise(model, &x0, &acc0, &mut jet).unwrap();
            linearise_each_direction(model, &x0, &acc0, &mut each).unwrap();
            for (name, a, b) in [
                ("A", &jet.a, &each.a),
                ("B", &jet.b, &each.b),
                ("w", &jet.w, &each.w),
                ("u0", &jet.u0, &each.u0),
            ] {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(a), bits(b), "{sets:?} t={t}: {name}");
            }
        }
    }
}

/// The designed command satisfies the one-step optimality condition
/// `Γᵀ Q1 (Φ X + Γ u + d - X_d(k+1)) + Q2 u = 0` for any state X.
fn check_optimality(case: &CaseModel) {
    let n = case.dof();
    let nx = 2 * n;
    let mut schedule = Schedule::for_case(case);
    design(case, &mut DesignWorkspace::new(n), &mut schedule).unwrap();
    let (q1p, q1v) = weights(&case.controller, &case.control);
    let mut lin = AffineModel::zeros(n);
    let mut z = Discretiser::new(nx, n);
    for k in [0, 7, case.periods - 1] {
        let t = k as f64 * case.control.period;
        let (mut x0, mut acc0, mut xn, mut accn) =
            (vec![0.0; nx], vec![0.0; n], vec![0.0; nx], vec![0.0; n]);
        desired_state(&case.controller, &case.trajectory, t, &mut x0, &mut acc0);
        desired_state(
            &case.controller,
            &case.trajectory,
            t + case.control.period,
            &mut xn,
            &mut accn,
        );
        linearise(&case.controller, &x0, &acc0, &mut lin).unwrap();
        z.discretise(&lin.a, &lin.b, &lin.w, case.control.period)
            .unwrap();
        // A perturbed state, off the nominal.
        let x: Vec<f64> = x0
            .iter()
            .enumerate()
            .map(|(i, v)| v * (1.0 + 0.01 * (i as f64 + 1.0)) + 0.001)
            .collect();
        let mut u = vec![0.0; n];
        schedule.command(k, &x, &mut u);
        let mut resid = vec![0.0; nx];
        for r in 0..nx {
            resid[r] = z.d(r) - xn[r]
                + (0..nx).map(|j| z.phi(r, j) * x[j]).sum::<f64>()
                + (0..n).map(|j| z.gamma(r, j) * u[j]).sum::<f64>();
        }
        for i in 0..n {
            let g: f64 = (0..nx)
                .map(|r| z.gamma(r, i) * if r < n { q1p[r] } else { q1v[r - n] } * resid[r])
                .sum::<f64>()
                + case.control.q2[i] * u[i];
            let scale: f64 = (0..nx)
                .map(|r| (z.gamma(r, i) * if r < n { q1p[r] } else { q1v[r - n] } * resid[r]).abs())
                .sum::<f64>()
                + (case.control.q2[i] * u[i]).abs()
                + 1e-300;
            assert!(
                g.abs() <= 1e-9 * scale.max(1e-12),
                "period {k} joint {i}: gradient {g} (scale {scale})"
            );
        }
    }
}

#[test]
fn control_law_is_the_one_step_optimum() {
    check_optimality(&resolved::<&str>(&[]).case);
    check_optimality(&resolved(&["actuator=ideal", "robot=planar3r"]).case);
    check_optimality(&resolved(&["control.q2=0.001", "control.q1_velocity=3"]).case);
}

#[test]
fn exact_model_tracks_better_than_a_wrong_one() {
    // With no model error only linearisation and prediction error remain.
    let exact = run(&[]);
    let wrong = run(&["payload_error=0.2"]);
    assert_eq!(exact.status, Status::Ok);
    assert!(
        exact.msqerr1 < wrong.msqerr1 / 4.0,
        "{} vs {}",
        exact.msqerr1,
        wrong.msqerr1
    );
}

#[test]
fn errors_grow_with_payload_error_and_shrink_with_the_period() {
    let e = |p: &str, t: &str| run(&[p, t]).msqerr1;
    let (a, b, c) = (
        e("payload_error=0.05", "control.period=0.05"),
        e("payload_error=0.1", "control.period=0.05"),
        e("payload_error=0.2", "control.period=0.05"),
    );
    assert!(a < b && b < c, "{a} {b} {c}");
    let half = e("payload_error=0.1", "control.period=0.025");
    assert!(half < b / 2.0, "T/2: {half} vs {b}");
}

#[test]
fn prediction_beats_a_stale_state_and_no_delay_beats_both() {
    let predict = run(&["payload_error=0.1"]);
    let stale = run(&["payload_error=0.1", "control.prediction=false"]);
    let instant = run(&["payload_error=0.1", "control.delay=0"]);
    assert_eq!(predict.status, Status::Ok);
    assert!(
        predict.msqerr1 < stale.msqerr1 || stale.status != Status::Ok,
        "{} vs {}",
        predict.msqerr1,
        stale.msqerr1
    );
    assert!(
        instant.msqerr1 < predict.msqerr1,
        "{} vs {}",
        instant.msqerr1,
        predict.msqerr1
    );
    // Another prediction step (the paper's T2 = T against the default T/10)
    // changes the figure (it is really used).
    let coarse = run(&["payload_error=0.1", "control.prediction_step=0.05"]);
    assert!((coarse.msqerr1 - predict.msqerr1).abs() > 1e-3 * predict.msqerr1);
}

#[test]
fn small_inductance_barely_changes_the_result() {
    let without = run(&["payload_error=0.1"]);
    let with = run(&["payload_error=0.1", "plant.inductance=true"]);
    assert_eq!(with.status, Status::Ok, "{}", with.message);
    let rel = (with.msqerr1 - without.msqerr1).abs() / without.msqerr1;
    assert!(rel < 0.2 && rel > 0.0, "relative change {rel}");
    // A large inductance (electrical bandwidth near the loop's) hurts tracking.
    let slow = run(&[
        "payload_error=0.1",
        "plant.inductance=true",
        "motor.la=0.05",
    ]);
    assert!(slow.status != Status::Ok || slow.msqerr1 > with.msqerr1);
}

#[test]
fn bandwidth_sets_the_rotor_inertia_and_is_reported() {
    let r = resolved(&["motor.bandwidth=100,80"]);
    let m = &r.case.motors;
    for (j, bw) in [100.0, 80.0].into_iter().enumerate() {
        assert!((m[j].bandwidth_no_load() - bw).abs() < 1e-9 * bw);
        assert!((m[j].jm - (m[j].bm + m[j].ki * m[j].kb / m[j].ra) / bw).abs() < 1e-15);
    }
    let o = armsweep_core::run_case(&r.case, None);
    assert!((o.bandwidth_no_load[0] - 100.0).abs() < 1e-9);
    assert!(o.bandwidth_loaded[0] < o.bandwidth_no_load[0]);
    assert!(!r.notes.is_empty(), "the derivation is reported");
}

#[test]
fn loaded_bandwidth_follows_its_definition() {
    let r = resolved::<&str>(&[]);
    let o = armsweep_core::run_case(&r.case, None);
    let mut mm = vec![0.0; 4];
    armsweep_core::dynamics::crba(r.case.controller.chain(), &[0.0, 0.0], &mut mm);
    let m = &r.case.motors[1];
    let expect = (m.bm + m.ki * m.kb / m.ra) / (m.jm + mm[3] / (m.kg * m.kg));
    assert!((o.bandwidth_loaded[1] - expect).abs() < 1e-12 * expect);
    assert!((o.bandwidth_electrical[0] - 1.0 / 2e-3).abs() < 1e-9);
}

#[test]
fn a_low_supply_voltage_saturates_and_peaks_are_before_clipping() {
    let o = run(&["payload_error=0.1", "motor.vmax=20"]);
    assert!(o.saturated_periods > 0);
    assert!(
        o.peak_command[0] > 20.0,
        "peak {} is the unclipped command",
        o.peak_command[0]
    );
    let free = run(&["payload_error=0.1"]);
    assert_eq!(free.saturated_periods, 0);
    assert!(free.peak_command[0] < 48.0);
}

#[test]
fn an_unstable_case_is_reported_as_diverged_not_a_panic() {
    // A huge period (predicted in one RK4 step) with a grossly wrong payload
    // drives the loop unstable.
    let o = run(&[
        "actuator=ideal",
        "control.period=0.5",
        "control.prediction_step=0.5",
        "duration=20",
        "payload_error=30",
        "robot.payload=3",
    ]);
    assert_eq!(o.status, Status::Diverged, "{:?}", o);
    assert!(o.msqerr1.is_nan());
    assert!(o.message.contains("diverged"));
}

#[test]
fn duration_sets_the_number_of_periods_and_samples() {
    let r = resolved(&["duration=1.0", "control.period=0.025"]);
    assert_eq!(r.case.periods, 40);
    assert_eq!(r.case.steps_per_period, 25);
    let r = resolved::<&str>(&[]);
    assert_eq!(r.case.periods, 63, "round(pi / 0.05)");
}

#[test]
fn trajectory_parameters_reach_the_case() {
    let base = run(&["payload_error=0.1"]);
    for s in [
        "trajectory.omega=3",
        "trajectory.velocity_amplitude=2",
        "trajectory.centre=0.5,-0.5",
        "trajectory.phase=0.3,0",
        "control.q1_velocity=0",
        "robot.friction=0.5",
        "plant.friction=0.5",
        "plant.link_mass_error=0.1,0",
        "plant.motor.ra=1.1,1.6",
        "motor.gear_ratio=40",
    ] {
        let o = run(&["payload_error=0.1", s]);
        assert_eq!(o.status, Status::Ok, "{s}: {}", o.message);
        assert!(
            (o.msqerr1 - base.msqerr1).abs() > 1e-6 * base.msqerr1,
            "{s} changed nothing"
        );
    }
}

#[test]
fn numbers_do_not_depend_on_order_threads_or_a_shared_cache() {
    use armsweep_core::ScheduleCache;
    use armsweep_study::{execute, Workspaces};
    // Cases that share designs, and some that do not, on 2 and 3 joints.
    let sets: Vec<Vec<String>> = (0..12)
        .map(|i| {
            vec![
                format!("payload_error={}", 0.05 * (i % 4) as f64),
                format!("motor.gear_ratio={}", [20, 30][i % 2]),
                format!("robot={}", ["planar2r", "planar3r"][(i / 6) % 2]),
                "duration=0.5".to_string(),
            ]
        })
        .collect();
    let cases: Vec<CaseModel> = sets
        .iter()
        .map(|s| resolved(&s.iter().map(String::as_str).collect::<Vec<_>>()).case)
        .collect();
    let fresh: Vec<CaseOutcome> = cases
        .iter()
        .map(|c| armsweep_core::run_case(c, None))
        .collect();
    // Reversed, through one cache and one set of workspaces.
    let (cache, mut ws) = (ScheduleCache::default(), Workspaces::default());
    for i in (0..cases.len()).rev() {
        assert_eq!(
            execute(&cases[i], &mut ws, &cache),
            fresh[i],
            "case {i} reversed"
        );
    }
    // Two threads interleaved on one shared cache.
    let cache = ScheduleCache::default();
    let outcomes: Vec<(usize, CaseOutcome)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|t| {
                let (cases, cache) = (&cases, &cache);
                s.spawn(move || {
                    let mut ws = Workspaces::default();
                    (t..cases.len())
                        .step_by(2)
                        .map(|i| (i, execute(&cases[i], &mut ws, cache)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    assert_eq!(outcomes.len(), cases.len());
    for (i, o) in outcomes {
        assert_eq!(o, fresh[i], "case {i} on two threads");
        assert_eq!(o.msqerr1.to_bits(), fresh[i].msqerr1.to_bits());
    }
}

#[test]
fn puma560_default_case_runs() {
    let o = run(&[
        "robot=puma560",
        "payload_error=0.1",
        "trajectory.velocity_amplitude=1",
    ]);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    // The 6-joint arm follows its path: errors rise with the model's
    // payload error from an exact model's, and the mean squared error stays
    // a small fraction of the path's own mean square ((A_v / w)^2 / 2 =
    // 0.125 rad^2 per joint at A_v = 1 rad/s, w = 2 rad/s).
    let at = |e: &str| {
        let o = run(&[
            "robot=puma560",
            &format!("payload_error={e}"),
            "trajectory.velocity_amplitude=1",
        ]);
        assert_eq!(o.status, Status::Ok, "{}", o.message);
        o.msqerr1
    };
    let (exact, ten, twenty) = (at("0"), o.msqerr1, at("0.2"));
    eprintln!("puma560 msqerr1: exact {exact:e}, 10 % {ten:e}, 20 % {twenty:e}");
    assert!(exact < ten && ten < twenty, "{exact} {ten} {twenty}");
    assert!(ten < 1e-3 * 0.125, "{ten}");
}
