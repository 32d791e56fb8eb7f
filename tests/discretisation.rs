//! The structured exponential of the augmented matrix (docs/model.md section
//! 5; docs/performance.md, "Designs") against the dense Padé-13 exponential
//! of the whole (nx+nu+1)² matrix with Higham's 2005 norm-based scaling, on
//! the linearisations the designs actually exponentiate, and on matrices
//! chosen to exercise each branch of the scaling choice.

mod common;
use common::case;

use armsweep_core::{
    desired_state, expm, expm_augmented, linearise, AffineModel, AugmentedExpm, CaseModel,
    Discretiser, ExpmError, ExpmWorkspace, Isa,
};
use armsweep_core::{expm_augmented_lanes, ExpmPath, Lanes, LANES};
use faer::Mat;

/// Top rows `[Φ, Γ, d]` by the dense exponential of `[[A, B, w], [0, 0, 0]] T`.
fn dense(a: &[f64], b: &[f64], w: &[f64], nx: usize, nu: usize, t: f64) -> Mat<f64> {
    let dim = nx + nu + 1;
    let m = Mat::from_fn(dim, dim, |i, j| {
        if i >= nx {
            0.0
        } else if j < nx {
            a[i * nx + j] * t
        } else if j < nx + nu {
            b[i * nu + j - nx] * t
        } else {
            w[i] * t
        }
    });
    let mut out = Mat::zeros(dim, dim);
    expm(m.as_ref(), out.as_mut(), &mut ExpmWorkspace::new(dim)).unwrap();
    out
}

/// The largest difference between the Discretiser's blocks and the dense
/// exponential's, entry by entry relative to the largest entry of the same
/// block column (Φ's column, Γ's column, d): the 1e-12 budget of issue 13.
fn worst_relative_difference(c: &CaseModel, periods: usize) -> f64 {
    let n = c.dof();
    let nx = 2 * n;
    let t_period = c.control.period;
    let (mut x, mut acc) = (vec![0.0; nx], vec![0.0; n]);
    let mut lin = AffineModel::zeros(n);
    let mut z = Discretiser::new(nx, n);
    let mut worst: f64 = 0.0;
    for k in 0..periods {
        let t = k as f64 * t_period;
        desired_state(&c.controller, &c.trajectory, t, &mut x, &mut acc);
        linearise(&c.controller, &x, &acc, &mut lin).unwrap();
        z.discretise(&lin.a, &lin.b, &lin.w, t_period).unwrap();
        let e = dense(&lin.a, &lin.b, &lin.w, nx, n, t_period);
        let ours = |i: usize, j: usize| match j {
            j if j < nx => z.phi(i, j),
            j if j < nx + n => z.gamma(i, j - nx),
            _ => z.d(i),
        };
        for j in 0..nx + n + 1 {
            let scale = (0..nx).map(|i| e[(i, j)].abs()).fold(0.0, f64::max);
            for i in 0..nx {
                let diff = (ours(i, j) - e[(i, j)]).abs();
                worst = worst.max(if scale > 0.0 { diff / scale } else { diff });
            }
        }
    }
    worst
}

#[test]
fn designs_exponentiate_as_the_dense_exponential_does() {
    for sets in [
        &["control.period=0.05"][..],
        &["control.period=0.02", "motor.gear_ratio=24"],
        &["control.period=0.1", "motor.gear_ratio=60"],
        &["robot=planar3r", "control.period=0.025"],
        &[
            "robot=planar3r",
            "trajectory.kind=tip",
            "trajectory.tip_radius=0.6",
        ],
        &["robot=puma560", "control.period=0.01"],
        &["actuator=ideal"],
        &["trajectory.kind=joint", "motor.gear_ratio=120"],
    ] {
        let c = case(sets);
        let worst = worst_relative_difference(&c, c.periods.min(80));
        eprintln!("{sets:?}: worst relative difference {worst:.2e}");
        assert!(worst < 1e-13, "{sets:?}: {worst:e}");
    }
}

#[test]
fn arms_of_seven_to_twelve_joints_exponentiate_as_the_dense_exponential_does() {
    // nx = 14 to 24 (7 to 12 joints, the runtime-sized copies): a
    // discretisation-like M = [[0, I, 0, 0], [-K, -D, B, w]] T with
    // deterministic pseudo-random stiffness, damping and inputs, against the
    // dense exponential of the whole (nx + m)×(nx + m) matrix.
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut draw = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for joints in [1, 2, 4, 6, 7, 9, 12] {
        let nx = 2 * joints;
        let m = joints + 1;
        let dim = nx + m;
        for period in [0.002, 0.02, 0.1] {
            let mut a = vec![0.0; nx * nx];
            let mut b = vec![0.0; nx * joints];
            let mut w = vec![0.0; nx];
            for i in 0..joints {
                a[i * nx + joints + i] = 1.0;
                for j in 0..joints {
                    let r = i + joints;
                    a[r * nx + j] = -20.0 * draw() - if i == j { 60.0 } else { 0.0 };
                    a[r * nx + joints + j] = -3.0 * draw() - if i == j { 15.0 } else { 0.0 };
                    b[r * joints + j] = 40.0 * draw();
                }
                w[i + joints] = 9.81 * draw();
            }
            let e = dense(&a, &b, &w, nx, joints, period);
            let mut top = vec![0.0; nx * dim];
            for i in 0..nx {
                for j in 0..nx {
                    top[i * dim + j] = a[i * nx + j] * period;
                }
                for j in 0..joints {
                    top[i * dim + nx + j] = b[i * joints + j] * period;
                }
                top[i * dim + nx + joints] = w[i] * period;
            }
            // Every path: the fixed-size copy where there is one, the
            // runtime-sized one, and faer; the hand paths on every
            // instruction set.
            let paths = [ExpmPath::FixedSize, ExpmPath::RuntimeSized, ExpmPath::Faer];
            for (isa, path) in [Isa::Baseline, Isa::Avx2, Isa::Avx512]
                .into_iter()
                .flat_map(|isa| paths.map(|p| (isa, p)))
            {
                if !isa.available()
                    || path == ExpmPath::FixedSize && !ExpmPath::has_fixed_size(nx, m)
                {
                    continue;
                }
                let mut ws = AugmentedExpm::with_path(nx, m, isa, path);
                assert_eq!(ws.kernel().path, path);
                let mut out = vec![0.0; nx * dim];
                expm_augmented(&top, &mut out, &mut ws).unwrap();
                for j in 0..dim {
                    let scale = (0..nx).map(|i| e[(i, j)].abs()).fold(0.0, f64::max);
                    for i in 0..nx {
                        let diff = (out[i * dim + j] - e[(i, j)]).abs();
                        assert!(
                            diff <= 1e-13 * scale,
                            "{joints} joints, T={period}, {isa:?} {path:?}, ({i}, {j}): {} vs {}",
                            out[i * dim + j],
                            e[(i, j)]
                        );
                    }
                }
            }
        }
    }
}

/// `exp([[a, b], [0, 0]])` top row `[e^a, b (e^a - 1) / a]` for one state.
fn scalar_closed_form(a: f64, b: f64) -> (f64, f64) {
    (a.exp(), b * a.exp_m1() / a)
}

#[test]
fn scaling_branches_all_match_closed_forms() {
    // One state, one input column: no squaring (small a), squarings for a
    // large |a| (the d_k bound), and an input column so large that the
    // 1-norm alone would ask for 38 squarings where d8 asks for 4.
    let mut ws = AugmentedExpm::new(1, 1);
    let mut out = [0.0; 2];
    for (a, b, squarings) in [
        (-0.5, 2.0, 0),
        (-30.0, 1.0, 3),
        (12.0, -3.0, 2),
        (-2.0, 1e12, 4),
    ] {
        expm_augmented(&[a, b], &mut out, &mut ws).unwrap();
        assert_eq!(ws.squarings(), squarings, "a={a}, b={b}");
        let (e, g) = scalar_closed_form(a, b);
        assert!((out[0] - e).abs() <= 1e-14 * e, "a={a}: {} vs {e}", out[0]);
        assert!(
            (out[1] - g).abs() <= 1e-14 * g.abs(),
            "a={a}: {} vs {g}",
            out[1]
        );
    }
}

#[test]
fn a_jordan_block_takes_fewer_squarings_than_its_norm_asks() {
    // A = [[λ, c], [0, λ]]: exp(A) = e^λ [[1, c], [0, 1]]. ||M||_1 = 3001.5
    // asks Higham 2005 for 10 squarings; d8 = ||M^8||^(1/8) ≈ 5 asks for 1.
    let (lam, c) = (-1.5, 3.0e3);
    let mut ws = AugmentedExpm::new(2, 1);
    let m = [lam, c, 1.0, 0.0, lam, 2.0];
    let mut out = [0.0; 6];
    expm_augmented(&m, &mut out, &mut ws).unwrap();
    assert_eq!(ws.squarings(), 1);
    let e = lam.exp();
    let want_phi = [e, c * e, 0.0, e];
    for (k, w) in want_phi.iter().enumerate() {
        let (i, j) = (k / 2, k % 2);
        let got = out[i * 3 + j];
        assert!(
            (got - w).abs() <= 1e-13 * (c * e),
            "Φ({i},{j}) {got} vs {w}"
        );
    }
    let d = dense(&[lam, c, 0.0, lam], &[1.0, 2.0], &[0.0, 0.0], 2, 1, 1.0);
    for i in 0..2 {
        let got = out[i * 3 + 2];
        assert!(
            (got - d[(i, 2)]).abs() <= 1e-13 * d[(0, 2)].abs(),
            "Γ({i}) {got} vs {}",
            d[(i, 2)]
        );
    }
}

#[test]
fn cancellation_in_the_powers_gets_the_extra_squarings_of_ell() {
    // A = 10 [[1, 1], [-1, -1]] is nilpotent (A² = 0), so every d_k is 0,
    // but |A|^27 is huge: Al-Mohy and Higham's ℓ adds 2 squarings. Exactly,
    // exp(A) = I + A and ∫_0^1 e^{As} ds N = (I + A/2) N.
    let mut ws = AugmentedExpm::new(2, 1);
    let m = [10.0, 10.0, 1000.0, -10.0, -10.0, 0.0];
    let mut out = [0.0; 6];
    expm_augmented(&m, &mut out, &mut ws).unwrap();
    assert_eq!(ws.squarings(), 2);
    let want = [11.0, 10.0, 6000.0, -10.0, -9.0, -5000.0];
    for (got, w) in out.iter().zip(want) {
        assert!((got - w).abs() <= 1e-12 * 6000.0, "{out:?} vs {want:?}");
    }
}

#[test]
fn non_finite_input_is_refused() {
    let mut ws = AugmentedExpm::new(2, 1);
    let mut out = [0.0; 6];
    assert_eq!(
        expm_augmented(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 1.0], &mut out, &mut ws),
        Err(ExpmError::NonFinite)
    );
    assert_eq!(
        expm_augmented(&[0.0, 1.0, 0.0, 0.0, 0.0, f64::INFINITY], &mut out, &mut ws),
        Err(ExpmError::NonFinite)
    );
}

#[test]
fn every_instruction_set_computes_the_same_bits() {
    // The fixed-size copies (2R, 3R, 6 joints) and the runtime-sized one
    // (5 states), on each instruction set this processor has. (faer, the
    // production path of other shapes, picks its own instruction set: see
    // `the_faer_path_is_reproducible_on_one_machine`.)
    for sets in [
        &["control.period=0.05"][..],
        &["robot=planar3r", "control.period=0.025"],
        &["robot=puma560", "control.period=0.01"],
    ] {
        let c = case(sets);
        let n = c.dof();
        let nx = 2 * n;
        let dim = nx + n + 1;
        let (mut x, mut acc) = (vec![0.0; nx], vec![0.0; n]);
        let mut lin = AffineModel::zeros(n);
        for k in 0..20 {
            let t = k as f64 * 0.13;
            desired_state(&c.controller, &c.trajectory, t, &mut x, &mut acc);
            linearise(&c.controller, &x, &acc, &mut lin).unwrap();
            let mut top = vec![0.0; nx * dim];
            for i in 0..nx {
                for j in 0..nx {
                    top[i * dim + j] = lin.a[i * nx + j] * c.control.period;
                }
                for j in 0..n {
                    top[i * dim + nx + j] = lin.b[i * n + j] * c.control.period;
                }
                top[i * dim + nx + n] = lin.w[i] * c.control.period;
            }
            let run = |isa: Isa, top: &[f64], nx: usize, m: usize| {
                let path = if ExpmPath::has_fixed_size(nx, m) {
                    ExpmPath::FixedSize
                } else {
                    ExpmPath::RuntimeSized
                };
                let mut ws = AugmentedExpm::with_path(nx, m, isa, path);
                let mut out = vec![0.0; top.len()];
                expm_augmented(top, &mut out, &mut ws).unwrap();
                out.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            };
            // A 5-state matrix (no fixed-size copy) takes the runtime-sized one.
            let five: Vec<f64> = (0..30)
                .map(|idx| (0.37 * idx as f64 + t).sin() * if idx % 6 == 5 { 40.0 } else { 2.0 })
                .collect();
            let base = run(Isa::Baseline, &top, nx, n + 1);
            let base5 = run(Isa::Baseline, &five, 5, 1);
            for isa in [Isa::Avx2, Isa::Avx512] {
                if !isa.available() {
                    if k == 0 {
                        eprintln!("skipping {}: this processor lacks it", isa.as_str());
                    }
                    continue;
                }
                assert_eq!(run(isa, &top, nx, n + 1), base, "{sets:?} t={t} {isa:?}");
                assert_eq!(run(isa, &five, 5, 1), base5, "{sets:?} t={t} {isa:?}");
            }
        }
    }
}

#[test]
fn every_shape_runs_the_path_production_chose() {
    // The copies compute the same bits, so the comparisons above cannot see
    // which one ran; this checks the routing: the fixed-size copy of the
    // workspace's instruction set for 2, 3 and 6 joints, faer for every
    // other joint count (docs/performance.md, "faer and the hand kernels").
    for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512] {
        if !isa.available() {
            eprintln!("skipping {}: this processor lacks it", isa.as_str());
            continue;
        }
        for joints in 1..=12 {
            let nx = 2 * joints;
            let want = if matches!(joints, 2 | 3 | 6) {
                ExpmPath::FixedSize
            } else {
                ExpmPath::Faer
            };
            let one = AugmentedExpm::<f64>::with_isa(nx, joints + 1, isa);
            let lanes = AugmentedExpm::<Lanes<LANES>>::with_isa(nx, joints + 1, isa);
            for kernel in [one.kernel(), lanes.kernel()] {
                assert_eq!(kernel.isa, isa, "{joints} joints");
                assert_eq!(kernel.path, want, "{joints} joints");
            }
        }
    }
}

/// Top rows `[A, B, w] T` of period k's augmented matrix for `c`.
fn augmented_top(c: &CaseModel, k: usize) -> Vec<f64> {
    let n = c.dof();
    let nx = 2 * n;
    let dim = nx + n + 1;
    let t_period = c.control.period;
    let (mut x, mut acc) = (vec![0.0; nx], vec![0.0; n]);
    let mut lin = AffineModel::zeros(n);
    desired_state(
        &c.controller,
        &c.trajectory,
        k as f64 * t_period,
        &mut x,
        &mut acc,
    );
    linearise(&c.controller, &x, &acc, &mut lin).unwrap();
    let mut top = vec![0.0; nx * dim];
    for i in 0..nx {
        for j in 0..nx {
            top[i * dim + j] = lin.a[i * nx + j] * t_period;
        }
        for j in 0..n {
            top[i * dim + nx + j] = lin.b[i * n + j] * t_period;
        }
        top[i * dim + nx + n] = lin.w[i] * t_period;
    }
    top
}

#[test]
fn eight_lanes_give_each_matrix_its_own_bits() {
    // Eight designs' matrices side by side, with different squarings per
    // lane (periods 0.01 to 0.2 s, so 0 to several), one lane far from
    // normal, and one non-finite lane, which fails alone.
    let panda = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/panda/panda.urdf");
    for robot in ["planar2r", "planar3r", "puma560", panda] {
        let periods = [0.01, 0.2, 0.05, 0.1, 0.02, 0.15, 0.03, 0.08];
        let mut mats: Vec<Vec<f64>> = periods
            .iter()
            .enumerate()
            .map(|(l, t)| {
                let c = case(&[
                    &format!("robot={robot}"),
                    &format!("control.period={t}"),
                    &format!("motor.gear_ratio={}", 10 + 7 * l),
                ]);
                augmented_top(&c, 3 + l)
            })
            .collect();
        let len = mats[0].len();
        let nx = (0..).find(|nx| nx * (nx + nx / 2 + 1) == len).unwrap();
        let m = len / nx - nx;
        mats[5][1] *= 1e4;
        mats[6][2] = f64::NAN;
        for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512] {
            if !isa.available() {
                continue;
            }
            let input: Vec<Lanes<LANES>> = (0..len)
                .map(|idx| Lanes(std::array::from_fn(|l| mats[l][idx])))
                .collect();
            let mut out = vec![Lanes([0.0; LANES]); len];
            let mut ws = AugmentedExpm::<Lanes<LANES>>::with_isa(nx, m, isa);
            let failed = expm_augmented_lanes(&input, &mut out, &mut ws);
            let mut squarings = std::collections::BTreeSet::new();
            for (l, mat) in mats.iter().enumerate() {
                let mut alone = vec![0.0; len];
                let mut sws = AugmentedExpm::<f64>::with_isa(nx, m, isa);
                let r = expm_augmented(mat, &mut alone, &mut sws);
                assert_eq!(failed.of(l), r.err(), "{robot} {isa:?} lane {l}");
                if r.is_ok() {
                    squarings.insert(sws.squarings());
                    assert_eq!(ws.squarings_of(l), sws.squarings(), "{robot} lane {l}");
                    for idx in 0..len {
                        assert_eq!(
                            out[idx].0[l].to_bits(),
                            alone[idx].to_bits(),
                            "{robot} {isa:?} lane {l} entry {idx}"
                        );
                    }
                }
            }
            assert!(squarings.len() >= 3, "{robot}: squarings {squarings:?}");
        }
    }
}

#[test]
fn the_faer_path_is_reproducible_on_one_machine() {
    // faer's kernels may use FMA where the processor has it, so their last
    // bits can differ between processors; on one machine they must not
    // differ between calls, workspaces, interleaved shapes or threads.
    let c = case(&[&format!(
        "robot={}/robots/panda/panda.urdf",
        env!("CARGO_MANIFEST_DIR")
    )]);
    let tops: Vec<Vec<f64>> = (0..6).map(|k| augmented_top(&c, 7 * k)).collect();
    let (nx, m) = (14, 8);
    let bits = |ws: &mut AugmentedExpm, top: &[f64]| {
        let mut out = vec![0.0; top.len()];
        expm_augmented(top, &mut out, ws).unwrap();
        out.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    };
    let mut ws = AugmentedExpm::new(nx, m);
    assert_eq!(ws.kernel().path, ExpmPath::Faer);
    let first: Vec<_> = tops.iter().map(|t| bits(&mut ws, t)).collect();
    // Again, in reverse, between exponentials of another shape on faer.
    let mut other = AugmentedExpm::new(16, 9);
    let noise: Vec<f64> = (0..16 * 25).map(|i| (i as f64 * 0.1).sin() * 0.3).collect();
    for (k, t) in tops.iter().enumerate().rev() {
        bits(&mut other, &noise);
        assert_eq!(bits(&mut ws, t), first[k], "period {k}, again");
        assert_eq!(
            bits(&mut AugmentedExpm::new(nx, m), t),
            first[k],
            "period {k}, fresh"
        );
    }
    // On two threads at once.
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                let mut ws = AugmentedExpm::new(nx, m);
                for _ in 0..20 {
                    for (k, t) in tops.iter().enumerate() {
                        assert_eq!(bits(&mut ws, t), first[k], "period {k}, threaded");
                    }
                }
            });
        }
    });
}
