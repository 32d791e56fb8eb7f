//! Criterion benchmarks of the engine's pieces (`cargo bench`).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

use armsweep_core::dynamics::crba;
use armsweep_core::dynamics::{planar_path as planar, Planar};
use armsweep_core::dynamics::{rnea, Gravity};
use armsweep_core::Discretiser;
use armsweep_core::{
    design, design_batch, desired_state, DesignBatchWorkspace, DesignWorkspace, Schedule,
};
use armsweep_core::{expm_augmented_lanes, AugmentedExpm, Lanes, LANES};
use armsweep_core::{largest_eigenvalue, EigenWorkspace};
use armsweep_core::{linearise, AffineModel};
use armsweep_core::{simulate, Workspace};
// The throughput harness `armsweep bench` runs, shared as source (the
// binary is not a library).
#[path = "../engine/cli/bench.rs"]
#[allow(dead_code)]
mod sweep;
use armsweep_study::params::{resolve, Settings, Value};
use armsweep_study::robots::builtin;
use sweep::Mix;

fn settings(pairs: &[(&'static str, Value)]) -> Settings {
    pairs.iter().cloned().collect()
}

fn dynamics(c: &mut Criterion) {
    let mut g = c.benchmark_group("dynamics");
    for name in ["planar2r", "planar3r", "puma560"] {
        let r = builtin(name).unwrap();
        let n = r.dof();
        let chain = r.chain(r.payload, &vec![0.0; n], &vec![0.0; n]);
        let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.2 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 1.0 - 0.3 * i as f64).collect();
        let (mut m, mut bias) = (vec![0.0; n * n], vec![0.0; n]);
        g.bench_function(format!("{name}/M+C spatial (CRBA+RNEA)"), |b| {
            b.iter(|| {
                crba(&chain, black_box(&q), &mut m);
                rnea(
                    &chain,
                    black_box(&q),
                    black_box(&qd),
                    &vec![0.0; n],
                    Gravity::On,
                    &mut bias,
                );
            })
        });
        if let Some(pl) = Planar::of(&chain) {
            g.bench_function(format!("{name}/M+C planar fused"), |b| {
                b.iter(|| {
                    planar::bias_and_mass(&pl, black_box(&q), black_box(&qd), &mut bias, &mut m)
                })
            });
        }
        let plant = resolve(&settings(&[("robot", Value::Text(name.into()))]))
            .unwrap()
            .case
            .plant;
        let x: Vec<f64> = q.iter().chain(&qd).map(|v| v * plant.scale(0)).collect();
        let u = vec![5.0; n];
        let mut xdot = vec![0.0; 2 * n];
        g.bench_function(format!("{name}/plant forward (motors, eq. 13)"), |b| {
            b.iter(|| {
                plant
                    .forward(black_box(&x), black_box(&u), &mut xdot)
                    .unwrap()
            })
        });
        if name == "puma560" {
            // Beside Pinocchio's aba, rnea and crba (benches/pinocchio/run.sh).
            let ideal = resolve(&settings(&[
                ("robot", Value::Text(name.into())),
                ("actuator", Value::Text("ideal".into())),
            ]))
            .unwrap()
            .case
            .plant;
            let x: Vec<f64> = q.iter().chain(&qd).copied().collect();
            g.bench_function(
                format!("{name}/forward dynamics, ideal actuators (as aba)"),
                |b| {
                    b.iter(|| {
                        ideal
                            .forward(black_box(&x), black_box(&u), &mut xdot)
                            .unwrap()
                    })
                },
            );
            let qdd: Vec<f64> = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();
            g.bench_function(format!("{name}/rnea (as Pinocchio's)"), |b| {
                b.iter(|| {
                    rnea(
                        &chain,
                        black_box(&q),
                        black_box(&qd),
                        black_box(&qdd),
                        Gravity::On,
                        &mut bias,
                    )
                })
            });
            g.bench_function(format!("{name}/crba (as Pinocchio's)"), |b| {
                b.iter(|| crba(&chain, black_box(&q), &mut m))
            });
        }
    }
    g.finish();
}

fn design_parts(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    let case = resolve(&settings(&[])).unwrap().case;
    let (mut x0, mut acc0) = (vec![0.0; 4], vec![0.0; 2]);
    desired_state(&case.controller, &case.trajectory, 0.3, &mut x0, &mut acc0);
    let mut lin = AffineModel::zeros(2);
    g.bench_function("planar2r/linearise (dual-number Jacobians)", |b| {
        b.iter(|| linearise(&case.controller, black_box(&x0), black_box(&acc0), &mut lin).unwrap())
    });
    linearise(&case.controller, &x0, &acc0, &mut lin).unwrap();
    let mut z = Discretiser::new(4, 2);
    g.bench_function(
        "planar2r/expm of the 7x7 augmented matrix (Phi, Gamma, d)",
        |b| b.iter(|| z.discretise(black_box(&lin.a), &lin.b, &lin.w, 0.05)),
    );
    {
        // The same matrix in 8 lanes (per-lane squarings coincide here).
        let dim = 7;
        let mut top = [0.0; 28];
        for i in 0..4 {
            for j in 0..4 {
                top[i * dim + j] = lin.a[i * 4 + j] * 0.05;
            }
            for j in 0..2 {
                top[i * dim + 4 + j] = lin.b[i * 2 + j] * 0.05;
            }
            top[i * dim + 6] = lin.w[i] * 0.05;
        }
        let input: Vec<Lanes<LANES>> = top.iter().map(|&v| Lanes([v; LANES])).collect();
        let mut out = input.clone();
        let mut ws = AugmentedExpm::<Lanes<LANES>>::new(4, 3);
        g.bench_function("planar2r/expm of 8 augmented matrices as lanes", |b| {
            b.iter(|| expm_augmented_lanes(black_box(&input), &mut out, &mut ws))
        });
    }
    let mut eig = EigenWorkspace::new(4);
    g.bench_function("planar2r/fastest mode (largest eigenvalue of A_k)", |b| {
        b.iter(|| largest_eigenvalue(4, black_box(&lin.a), &mut eig).unwrap())
    });
    let mut dws = DesignWorkspace::new(2);
    let mut schedule = Schedule::for_case(&case);
    g.bench_function("planar2r/design the whole schedule (63 periods)", |b| {
        b.iter(|| design(&case, &mut dws, &mut schedule).unwrap())
    });
    // Eight controllers (gear ratios 24..38) designed side by side.
    let eight: Vec<_> = (0..LANES)
        .map(|l| {
            resolve(&settings(&[(
                "motor.gear_ratio",
                Value::Float(24.0 + 2.0 * l as f64),
            )]))
            .unwrap()
            .case
        })
        .collect();
    let refs: Vec<_> = eight.iter().collect();
    let mut schedules: Vec<Schedule> = eight.iter().map(Schedule::for_case).collect();
    let mut errors = vec![None; LANES];
    let mut bws = DesignBatchWorkspace::new(2);
    g.bench_function(
        "planar2r/design 8 schedules in lanes (63 periods each)",
        |b| b.iter(|| design_batch(&refs, &mut bws, &mut schedules, &mut errors)),
    );
    g.finish();
}

fn cases(c: &mut Criterion) {
    let mut g = c.benchmark_group("case");
    g.sample_size(20).measurement_time(Duration::from_secs(4));
    let one_period = resolve(&settings(&[
        ("duration", Value::Float(0.05)),
        ("payload_error", Value::Float(0.1)),
    ]))
    .unwrap()
    .case;
    let mut schedule = Schedule::for_case(&one_period);
    design(&one_period, &mut DesignWorkspace::new(2), &mut schedule).unwrap();
    let mut ws = Workspace::new(2);
    g.bench_function(
        "planar2r/one control period (50 RK4 steps + command)",
        |b| b.iter(|| simulate(&one_period, &schedule, &mut ws, None)),
    );
    // Eight default cases sharing a schedule: one by one on the scalar path,
    // then as one batch of 8 lanes (docs/performance.md, "Lanes").
    for robot in ["planar2r", "planar3r", "puma560"] {
        let eight: Vec<armsweep_core::CaseModel> = (0..8)
            .map(|i| {
                resolve(&settings(&[
                    ("robot", Value::Text(robot.into())),
                    ("payload_error", Value::Float(0.025 * i as f64)),
                ]))
                .unwrap()
                .case
            })
            .collect();
        let n = eight[0].dof();
        let mut full = Schedule::for_case(&eight[0]);
        design(&eight[0], &mut DesignWorkspace::new(n), &mut full).unwrap();
        let mut ws = Workspace::new(n);
        g.bench_function(
            format!("{robot}/8 default cases one by one (scalar)"),
            |b| {
                b.iter(|| {
                    for c in &eight {
                        black_box(simulate(c, &full, &mut ws, None));
                    }
                })
            },
        );
        let mut bws = armsweep_core::BatchWorkspace::new(n);
        let refs: Vec<&armsweep_core::CaseModel> = eight.iter().collect();
        let schedules = vec![&full; 8];
        g.bench_function(
            format!(
                "{robot}/8 default cases as one batch ({} x 8 lanes)",
                bws.isa().as_str()
            ),
            |b| b.iter(|| black_box(armsweep_core::simulate_batch(&refs, &schedules, &mut bws))),
        );
    }
    let r = resolve(&settings(&[("payload_error", Value::Float(0.1))])).unwrap();
    g.bench_function("planar2r/whole default case (design + simulate)", |b| {
        b.iter(|| armsweep_core::run_case(&r.case, None))
    });
    g.finish();
    let mut g = c.benchmark_group("study");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.bench_function(
        "planar2r/1000-case sweep end to end (2 threads, shared schedules)",
        |b| b.iter(|| sweep::run("planar2r", Mix::Shared, 1000, 2).unwrap()),
    );
    g.finish();
}

/// The top-row exponential of a discretisation's shape (nx states, nx/2
/// inputs and a drift column) three ways: the fixed-size hand kernel where
/// it exists, the runtime-sized hand kernel, and faer's matmul and LU
/// (docs/performance.md, "faer and the hand kernels"). The matrix: a
/// damped chain of masses and springs times a 5 ms period, with inputs and
/// drift 50x the state block's norm, as a motor-side design has.
fn expm_paths(c: &mut Criterion) {
    use armsweep_core::{expm_augmented, ExpmPath, Isa};
    let mut g = c.benchmark_group("expm top rows");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for nx in [2, 4, 6, 8, 10, 12, 14, 16, 20, 24] {
        let (n, m) = (nx / 2, nx / 2 + 1);
        let dim = nx + m;
        let period = 0.005;
        let mut top = vec![0.0; nx * dim];
        for i in 0..n {
            top[i * dim + n + i] = period;
            let row = (n + i) * dim;
            top[row + i] = -400.0 * period;
            if i > 0 {
                top[row + i - 1] = 200.0 * period;
            }
            if i + 1 < n {
                top[row + i + 1] = 200.0 * period;
            }
            top[row + n + i] = -30.0 * period;
            for j in 0..m {
                top[row + nx + j] = 50.0 * (1.0 + 0.1 * j as f64) * period;
            }
        }
        let mut out = vec![0.0; nx * dim];
        for path in [ExpmPath::FixedSize, ExpmPath::RuntimeSized, ExpmPath::Faer] {
            if path == ExpmPath::FixedSize && !ExpmPath::has_fixed_size(nx, m) {
                continue;
            }
            let mut ws = AugmentedExpm::<f64>::with_path(nx, m, Isa::detect(), path);
            g.bench_function(format!("nx={nx:02}/{}", path.as_str()), |b| {
                b.iter(|| expm_augmented(black_box(&top), &mut out, &mut ws).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, dynamics, design_parts, cases, expm_paths);
criterion_main!(benches);
