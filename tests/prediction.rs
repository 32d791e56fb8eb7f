//! The controller's prediction across the computation delay (docs/model.md
//! section 6): the `prediction_amplification` figure of the RK4 predictor and
//! the linear predictor `X_p = Φ_k X + Γ_k u + d_k` (issue 8, part 3).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;
use common::case;

use armsweep_core::{desired_state, linearise, weights, AffineModel, Discretiser};
use armsweep_core::{CaseModel, ScheduleCache, Status, TraceSink};
use faer::linalg::solvers::Solve;
use faer::Mat;

/// The paper's T2 = T at the default T = 0.05 s (the default T2 is T/10).
const PAPER_T2: &str = "control.prediction_step=0.05";

/// |R(z)| of the RK4 polynomial, written out term by term in complex
/// arithmetic (independent of the Horner form in the core).
fn rk4_modulus(z: faer::c64) -> f64 {
    let one = faer::c64::new(1.0, 0.0);
    let z2 = z * z;
    let z3 = z2 * z;
    let z4 = z3 * z;
    let r = one + z + z2 * 0.5 + z3 * (1.0 / 6.0) + z4 * (1.0 / 24.0);
    r.norm()
}

/// `max_k |R(λ_max(A_k) T2)|^(T/T2) / max(1, e^(Re λ_max T))` from faer's
/// general eigenvalue solver on A_k re-linearised here, over every period but
/// the last.
fn amplification_by_faer(c: &CaseModel) -> f64 {
    (0..c.periods - 1)
        .map(|k| {
            let lambda = fastest_mode_by_faer(c, k);
            let own = (lambda.re * c.control.period).exp().max(1.0);
            rk4_modulus(lambda * c.control.prediction_step).powi(c.prediction_steps as i32) / own
        })
        .fold(0.0, f64::max)
}

fn amplification(sets: &[&str]) -> (f64, f64) {
    let c = case(sets);
    let o = armsweep_core::run_case(&c, None);
    (
        o.prediction_amplification
            .unwrap_or_else(|| panic!("{sets:?}: no figure")),
        amplification_by_faer(&c),
    )
}

#[test]
fn amplification_agrees_with_an_independent_eigen_solver_to_1_percent() {
    for sets in [
        &[][..],
        &[PAPER_T2],
        &["motor.bandwidth=1000", PAPER_T2],
        &["control.prediction_step=0.0125"],
        &["actuator=ideal", PAPER_T2],
        &["robot=planar3r", PAPER_T2],
        &["robot=puma560", "duration=0.5", PAPER_T2],
    ] {
        let (ours, reference) = amplification(sets);
        assert!(
            (ours - reference).abs() <= 0.01 * reference,
            "{sets:?}: {ours} vs {reference}"
        );
    }
    // Torque sources leave the arm's own growing mode (it falls under
    // gravity between commands), which the prediction resolves: measured
    // against its own growth it does not count as amplified. The motors'
    // fast mode at T2 = T does; at the default T2 = T/10 it does not.
    let (ideal, _) = amplification(&["actuator=ideal", PAPER_T2]);
    assert!(ideal < armsweep_core::AMPLIFYING, "{ideal}");
    let (motors, _) = amplification(&[PAPER_T2]);
    assert!(motors > 10.0, "{motors}");
    let (default, _) = amplification(&[]);
    assert!(default < 1.0, "{default}");
}

/// The fastest mode of A_k (largest modulus) by faer's general eigenvalue
/// solver, with A_k re-linearised here.
fn fastest_mode_by_faer(c: &CaseModel, k: usize) -> faer::c64 {
    let n = c.dof();
    let (mut x, mut acc) = (vec![0.0; 2 * n], vec![0.0; n]);
    let mut lin = AffineModel::zeros(n);
    desired_state(
        &c.controller,
        &c.trajectory,
        k as f64 * c.control.period,
        &mut x,
        &mut acc,
    );
    linearise(&c.controller, &x, &acc, &mut lin).unwrap();
    let a = Mat::from_fn(2 * n, 2 * n, |i, j| lin.a[i * 2 * n + j]);
    a.eigenvalues()
        .unwrap()
        .into_iter()
        .max_by(|p, q| p.norm().total_cmp(&q.norm()))
        .unwrap()
}

#[test]
fn amplification_tells_the_predictor_apart() {
    // Every figure against its definition, computed here with faer's
    // eigenvalues and R(z) written out: the paper's case amplifies (the
    // worst period's fastest mode grows under RK4 at T2 = T), light rotors
    // amplify far more (a faster mode), and four RK4 steps per period
    // resolve the mode (no amplification). The core's power iteration and
    // faer's QR agree to ~1e-12 on these 4×4 matrices; 1e-9 leaves room for
    // the accumulated rounding of |R|^(T/T2) and nothing more.
    let (default, default_ref) = amplification(&[PAPER_T2]);
    let (light, light_ref) = amplification(&["motor.bandwidth=1000", PAPER_T2]);
    let (fine, fine_ref) = amplification(&["control.prediction_step=0.0125"]);
    for (what, ours, reference) in [
        ("the paper's T2 = T", default, default_ref),
        ("light rotors", light, light_ref),
        ("T2 = T/4", fine, fine_ref),
    ] {
        assert!(
            (ours - reference).abs() <= 1e-9 * reference,
            "{what}: {ours} vs {reference} from faer"
        );
    }
    assert!(
        default_ref > 1.0,
        "the paper's case amplifies: {default_ref}"
    );
    assert!(
        light_ref > 10.0 * default_ref,
        "{light_ref} vs {default_ref}"
    );
    assert!(
        fine_ref < 1.0,
        "four steps per period resolve the mode: {fine_ref}"
    );
    // examples/poles.rs's case at t = 0.3 s (period 6): the schedule's
    // fastest mode is faer's, and `rk4_growth` is |R(λT)| written out.
    let c = case(&[
        "payload_error=0.1",
        "motor.gear_ratio=30",
        "trajectory.omega=0.7349",
    ]);
    let mut dws = armsweep_core::DesignWorkspace::new(2);
    let schedule = ScheduleCache::default()
        .get_or_design(&c, &mut dws)
        .unwrap();
    let (re, im) = schedule.fastest_mode(6);
    let reference = fastest_mode_by_faer(&c, 6);
    assert!(
        (re - reference.re).abs() <= 1e-9 * reference.norm()
            && (im.abs() - reference.im.abs()).abs() <= 1e-9 * reference.norm(),
        "({re}, {im}) vs faer's {reference:?}"
    );
    assert!(re < 0.0 && im == 0.0, "a real, stable mode: {re} {im}");
    let t = c.control.period;
    let growth = armsweep_core::rk4_growth(re * t, im * t);
    let written_out = rk4_modulus(faer::c64::new(re * t, im * t));
    assert!(
        (growth - written_out).abs() <= 1e-14 * written_out,
        "{growth} vs {written_out}"
    );
    assert!(
        growth > 1.0,
        "one RK4 step of T amplifies this mode: {growth}"
    );
}

#[test]
fn only_rk4_predictions_have_an_amplification() {
    for sets in [
        &["control.prediction_method=linear"][..],
        &["control.prediction=false"],
        &["control.delay=0"],
    ] {
        let o = armsweep_core::run_case(&case(sets), None);
        assert_eq!(o.status, Status::Ok, "{sets:?}");
        assert_eq!(o.prediction_amplification, None, "{sets:?}");
    }
}

/// Records the applied command at every sample.
#[derive(Default)]
struct Commands(Vec<(f64, Vec<f64>)>);

impl TraceSink for Commands {
    fn record(&mut self, t: f64, _: &[f64], _: &[f64], _: &[f64], _: &[f64], u: &[f64]) {
        self.0.push((t, u.to_vec()));
    }
}

/// Φ, Γ, d and the gain K of period `k`, built here from the linearisation
/// and one exact discretisation (not through the schedule).
struct Period {
    phi: Mat<f64>,
    gamma: Mat<f64>,
    d: Mat<f64>,
    gain: Mat<f64>,
    x_next: Mat<f64>,
}

fn period(c: &CaseModel, k: usize) -> Period {
    let n = c.dof();
    let nx = 2 * n;
    let t = k as f64 * c.control.period;
    let (mut x, mut acc) = (vec![0.0; nx], vec![0.0; n]);
    desired_state(&c.controller, &c.trajectory, t, &mut x, &mut acc);
    let mut lin = AffineModel::zeros(n);
    linearise(&c.controller, &x, &acc, &mut lin).unwrap();
    let mut z = Discretiser::new(nx, n);
    z.discretise(&lin.a, &lin.b, &lin.w, c.control.period)
        .unwrap();
    let phi = Mat::from_fn(nx, nx, |i, j| z.phi(i, j));
    let gamma = Mat::from_fn(nx, n, |i, j| z.gamma(i, j));
    let d = Mat::from_fn(nx, 1, |i, _| z.d(i));
    let (qp, qv) = weights(&c.controller, &c.control);
    let q1 = Mat::from_fn(nx, nx, |i, j| match (i == j, i < n) {
        (true, true) => qp[i],
        (true, false) => qv[i - n],
        _ => 0.0,
    });
    let q2 = Mat::from_fn(n, n, |i, j| if i == j { c.control.q2[i] } else { 0.0 });
    let g = gamma.transpose() * &q1 * &gamma + q2;
    let rhs = gamma.transpose() * &q1;
    let gain = -g.partial_piv_lu().solve(&rhs);
    desired_state(
        &c.controller,
        &c.trajectory,
        t + c.control.period,
        &mut x,
        &mut acc,
    );
    let x_next = Mat::from_fn(nx, 1, |i, _| x[i]);
    Period {
        phi,
        gamma,
        d,
        gain,
        x_next,
    }
}

#[test]
fn linear_prediction_matches_a_hand_computed_two_period_case() {
    // Two periods: u(0) from X(0) = X_d(0); during period 0 the controller
    // predicts X_p(t_1) = Φ_0 X(0) + Γ_0 u(0) + d_0 and commands
    // u(1) = K_1 (Φ_1 X_p + d_1 - X_d(t_2)), applied through period 1.
    for sets in [
        &["control.prediction_method=linear", "duration=0.1"][..],
        &[
            "control.prediction_method=linear",
            "duration=0.1",
            "actuator=ideal",
            "control.q2=1e-6",
        ],
    ] {
        let c = case(sets);
        assert_eq!(c.periods, 2);
        let n = c.dof();
        let (p0, p1) = (period(&c, 0), period(&c, 1));
        let (mut x, mut acc) = (vec![0.0; 2 * n], vec![0.0; n]);
        desired_state(&c.controller, &c.trajectory, 0.0, &mut x, &mut acc);
        let x0 = Mat::from_fn(2 * n, 1, |i, _| x[i]);
        let u0 = &p0.gain * (&p0.phi * &x0 + &p0.d - &p0.x_next);
        let x_p = &p0.phi * &x0 + &p0.gamma * &u0 + &p0.d;
        let u1 = &p1.gain * (&p1.phi * &x_p + &p1.d - &p1.x_next);

        let mut trace = Commands::default();
        let o = armsweep_core::run_case(&c, Some(&mut trace));
        assert_eq!(o.status, Status::Ok);
        let t = c.control.period;
        for (time, u) in &trace.0 {
            let expected = if *time <= t * (1.0 + 1e-12) { &u0 } else { &u1 };
            for j in 0..n {
                let e = expected[(j, 0)];
                assert!(
                    (u[j] - e).abs() <= 1e-9 * (1.0 + e.abs()),
                    "{sets:?} t = {time}: joint {j} applies {} but the hand computation gives {e}",
                    u[j]
                );
            }
        }
        // The second command really differs from the first (the check can fail).
        assert!((u1[(0, 0)] - u0[(0, 0)]).abs() > 1e-6);
    }
}

#[test]
fn linear_prediction_wins_where_rk4_amplifies_and_both_agree_where_it_does_not() {
    let light = |method: &str| {
        armsweep_core::run_case(
            &case(&[
                "motor.bandwidth=1000",
                PAPER_T2,
                &format!("control.prediction_method={method}"),
            ]),
            None,
        )
    };
    let (rk4, linear) = (light("rk4"), light("linear"));
    assert_eq!(linear.status, Status::Ok);
    assert!(
        rk4.status != Status::Ok || rk4.msqerr1 > 10.0 * linear.msqerr1,
        "light rotors: rk4 {:?} {} vs linear {}",
        rk4.status,
        rk4.msqerr1,
        linear.msqerr1
    );
    // With T2 = T/8 the RK4 prediction resolves the mode and is the better
    // predictor (it keeps the nonlinearity the linear one drops).
    let fine = armsweep_core::run_case(&case(&["control.prediction_step=0.00625"]), None);
    let lin = armsweep_core::run_case(&case(&["control.prediction_method=linear"]), None);
    assert!(fine.prediction_amplification.unwrap() < 1.0);
    assert!(
        (fine.msqerr1 - lin.msqerr1).abs() < 0.5 * lin.msqerr1,
        "{} vs {}",
        fine.msqerr1,
        lin.msqerr1
    );
}

#[test]
fn rk4_and_linear_cases_sharing_a_cache_match_their_fresh_runs() {
    let cache = ScheduleCache::default();
    let mut dws = armsweep_core::DesignWorkspace::new(2);
    let mut ws = armsweep_core::Workspace::new(2);
    for sets in [
        &["control.prediction_method=rk4"][..],
        &["control.prediction_method=linear"],
        &[
            "control.prediction_method=rk4",
            "control.prediction_step=0.025",
        ],
        &["control.prediction_method=linear", "payload_error=0.2"],
    ] {
        let c = case(sets);
        let s = cache.get_or_design(&c, &mut dws).unwrap();
        let cached = armsweep_core::simulate(&c, &s, &mut ws, None);
        let fresh = armsweep_core::run_case(&c, None);
        assert_eq!(cached, fresh, "{sets:?}");
    }
    // Linear schedules are keyed apart from RK4 ones: two designs, two reuses.
    assert_eq!(cache.stats(), (2, 2));
}

#[test]
fn long_cases_designed_window_by_window_match_the_whole_schedule_bit_for_bit() {
    use armsweep_core::{design, simulate, simulate_long, DesignWorkspace, Schedule, Workspace};
    for sets in [
        // 3,000 periods: three windows of 1,024 and a partial one.
        &["control.period=0.01", "duration=30"][..],
        &[
            "control.period=0.01",
            "duration=30",
            "control.prediction_method=linear",
        ],
        &[
            "control.period=0.01",
            "duration=30",
            "plant.inductance=true",
            "control.prediction_step=0.005",
        ],
        &["control.period=0.01", "duration=20.48", "actuator=ideal"],
        &["control.period=0.01", "duration=10", "control.delay=0"],
    ] {
        let c = case(sets);
        let n = c.dof();
        let mut whole = Schedule::for_case(&c);
        design(&c, &mut DesignWorkspace::new(n), &mut whole).unwrap();
        let a = simulate(&c, &whole, &mut Workspace::new(n), None);
        let b = simulate_long(
            &c,
            &mut DesignWorkspace::new(n),
            &mut Workspace::new(n),
            None,
        );
        assert_eq!(a.status, Status::Ok, "{sets:?}");
        assert_eq!(a, b, "{sets:?}");
    }
}
