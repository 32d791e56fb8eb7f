//! `armsweep bench`: end-to-end throughput of default-parameter cases (with
//! the paper's T2 = T), through
//! the same per-case path as `armsweep run` (resolve, shared schedule cache,
//! simulate; no file output). The criterion benchmarks include this file
//! too (`benches/engine.rs`), so both measure the same path.

use std::time::{Duration, Instant};

use rayon::prelude::*;

use armsweep_core::Status;
use armsweep_core::{ScheduleCache, LANES};
use armsweep_study::params::{resolve, Settings, Value};
use armsweep_study::{execute, execute_many, Workspaces, BLOCK_CASES};

/// Which cases the benchmark runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mix {
    /// As a real sweep: only the payload error and plant-side parameters vary,
    /// so cases share controller schedules.
    Shared,
    /// Every case has its own controller (gear ratio and period vary): no
    /// schedule can be shared. The honest worst case.
    Distinct,
}

/// The settings of benchmark case `i` of `m`.
pub fn case_settings(robot: &str, mix: Mix, i: usize, m: usize) -> Settings {
    let mut s = Settings::new();
    s.insert("robot", Value::Text(robot.to_string()));
    // Payload error 0…20 % in 50 steps, and every third case a plant-side
    // friction error: the plant varies, the controller does not.
    s.insert("payload_error", Value::Float(0.2 * (i % 50) as f64 / 49.0));
    if i % 3 == 2 {
        s.insert("plant.friction", Value::Float(0.05));
    }
    // The table's default period, or in the distinct mix one of four.
    let mut period =
        match armsweep_study::params::find("control.period").and_then(|p| p.default.plain()) {
            Some(Value::Float(t)) => t,
            _ => unreachable!("control.period has a number default (params/table.rs)"),
        };
    if mix == Mix::Distinct {
        let def = if armsweep_study::robots::is_urdf(robot) {
            armsweep_study::robots::urdf_robot(std::path::Path::new(robot), None).ok()
        } else {
            armsweep_study::robots::builtin(robot)
        };
        let base_ratio = def.map(|r| r.motors[0].kg).unwrap_or(30.0);
        s.insert(
            "motor.gear_ratio",
            Value::Float(base_ratio * (0.8 + 0.4 * i as f64 / m.max(1) as f64)),
        );
        period = [0.05, 0.04, 0.025, 0.02][i % 4];
        s.insert("control.period", Value::Float(period));
    }
    // The paper's T2 = T (one RK4 prediction step per period), as every
    // round's figures in docs/performance.md were measured, not the
    // parameter table's default T/10.
    s.insert("control.prediction_step", Value::Float(period));
    s
}

/// One measurement.
#[derive(Clone, Debug)]
pub struct BenchResult {
    pub threads: usize,
    pub cases: usize,
    pub wall: Duration,
    pub not_ok: usize,
    /// Schedule cache (hits, misses).
    pub cache: (u64, u64),
}

impl BenchResult {
    pub fn rate(&self) -> f64 {
        self.cases as f64 / self.wall.as_secs_f64()
    }
}

/// Runs `cases` benchmark cases on `threads` threads (a fresh cache each time).
pub fn run(robot: &str, mix: Mix, cases: usize, threads: usize) -> Result<BenchResult, String> {
    resolve(&case_settings(robot, mix, 0, cases)).map_err(|e| e.to_string())?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    // Warm-up (untimed): page in code and data, start the pool's threads.
    pool.install(|| {
        (0..(4 * threads).min(cases))
            .into_par_iter()
            .for_each_init(Workspaces::default, |ws, i| {
                let r = resolve(&case_settings(robot, mix, i, cases))
                    .expect("benchmark settings are valid");
                execute(&r.case, ws, &ScheduleCache::default());
            })
    });
    let cache = ScheduleCache::default();
    let start = Instant::now();
    // Blocks of cases as `run` takes them (batches form within a block),
    // smaller when there are too few cases to keep every thread busy.
    let block = (cases / (threads * 8)).clamp(LANES, BLOCK_CASES);
    let blocks: Vec<std::ops::Range<usize>> = (0..cases)
        .step_by(block)
        .map(|b| b..(b + block).min(cases))
        .collect();
    let not_ok: usize = pool.install(|| {
        blocks
            .into_par_iter()
            .map_init(Workspaces::default, |ws, block| {
                let resolved: Vec<_> = block
                    .map(|i| {
                        resolve(&case_settings(robot, mix, i, cases))
                            .expect("benchmark settings are valid")
                            .case
                    })
                    .collect();
                let refs: Vec<&armsweep_core::CaseModel> = resolved.iter().collect();
                execute_many(&refs, ws, &cache)
                    .iter()
                    .filter(|o| o.status != Status::Ok)
                    .count()
            })
            .sum()
    });
    Ok(BenchResult {
        threads,
        cases,
        wall: start.elapsed(),
        not_ok,
        cache: cache.stats(),
    })
}

#[cfg(test)]
mod tests {
    // Full paths, no `use`: benches/engine.rs includes this file, and its
    // harness-free build drops the test but would keep (unused) imports.

    /// Every benchmark case predicts in one RK4 step per period (the
    /// paper's T2 = T), whatever the mix, so figures compare across rounds.
    #[test]
    fn benchmark_cases_keep_the_papers_prediction_step() {
        for mix in [super::Mix::Shared, super::Mix::Distinct] {
            for i in 0..8 {
                let c = super::resolve(&super::case_settings("planar2r", mix, i, 8))
                    .unwrap()
                    .case;
                assert_eq!(c.control.prediction_step, c.control.period, "{mix:?} {i}");
                assert_eq!(c.prediction_steps, 1);
            }
        }
    }
}
