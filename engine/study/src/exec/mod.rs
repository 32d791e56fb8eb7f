//! Executing cases: designs from the shared schedule cache (eight at once
//! where they share a shape), simulation alone or in batches of lanes, and
//! the block of rows [`run`](crate::run) writes; a panicking batch is rerun
//! case by case. Per-thread buffers follow Pinocchio's split: the study and
//! the cache are shared, [`Workspaces`] are each thread's own.

use crate::params::{undersampled, Value};
use std::collections::HashMap;
use std::time::Instant;

use std::sync::Arc;

use armsweep_core::{
    design_failure, simulate, simulate_batch, BatchWorkspace, CaseModel, CaseOutcome,
    DesignBatchWorkspace, DesignWorkspace, FailureKind, Isa, Schedule, ScheduleCache, Workspace,
    LANES,
};

use crate::file::Study;
use crate::results::{ResultRow, ROBOT_FILE};

mod timing;
pub use timing::time_block;

/// Per-thread buffers, one set per joint count.
#[derive(Default)]
pub struct Workspaces {
    by_dof: HashMap<usize, (DesignWorkspace, Workspace)>,
    batches: HashMap<usize, BatchWorkspace>,
    design_batches: HashMap<usize, DesignBatchWorkspace>,
}

/// Cases resolved and simulated together by [`run`]: batches form among them.
pub const BLOCK_CASES: usize = 64;

/// Designs (or takes from `cache`) and simulates `cases`, batching those
/// that share a loop shape ([`armsweep_core::batchable`]) [`LANES`] at a time
/// (docs/performance.md, "Lanes"); the rest, and batches of one, take the
/// scalar path. Each outcome is bit for bit what [`execute`] gives the case
/// alone. Never panics: a panicking batch is rerun case by case.
pub fn execute_many(
    cases: &[&CaseModel],
    ws: &mut Workspaces,
    cache: &ScheduleCache,
) -> Vec<CaseOutcome> {
    let mut out: Vec<Option<CaseOutcome>> = vec![None; cases.len()];
    // Schedules, designed LANES at a time per joint count where missing.
    let mut schedules: Vec<Option<Arc<Schedule>>> = vec![None; cases.len()];
    let mut by_dof: Vec<(usize, Vec<usize>)> = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        if case.periods > armsweep_core::LONG_CASE_PERIODS {
            out[i] = Some(execute(case, ws, cache));
            continue;
        }
        match by_dof.iter_mut().find(|(n, _)| *n == case.dof()) {
            Some((_, members)) => members.push(i),
            None => by_dof.push((case.dof(), vec![i])),
        }
    }
    for (n, members) in &by_dof {
        let n = *n;
        let dws = &mut ws
            .by_dof
            .entry(n)
            .or_insert_with(|| (DesignWorkspace::new(n), Workspace::new(n)))
            .0;
        let bws = ws
            .design_batches
            .entry(n)
            .or_insert_with(|| DesignBatchWorkspace::new(n));
        let refs: Vec<&CaseModel> = members.iter().map(|&i| cases[i]).collect();
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            cache.get_or_design_many(&refs, dws, bws)
        })) {
            Ok(found) => {
                for (&i, r) in members.iter().zip(found) {
                    if let Ok(s) = r {
                        schedules[i] = Some(s);
                    }
                }
            }
            Err(_) => {
                ws.by_dof.remove(&n);
                ws.design_batches.remove(&n);
            }
        }
    }
    // Groups by loop shape (`armsweep_core::batchable`); each case keeps its schedule.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        if out[i].is_some() {
            continue;
        }
        if schedules[i].is_none() {
            // Failed designs and panics: the scalar path says what happened.
            out[i] = Some(execute(case, ws, cache));
            continue;
        }
        match groups
            .iter_mut()
            .find(|members| armsweep_core::batchable(cases[members[0]], case))
        {
            Some(members) => members.push(i),
            None => groups.push(vec![i]),
        }
    }
    for members in &groups {
        for batch in members.chunks(LANES) {
            let schedule_of = |i: usize| schedules[i].clone().expect("designed above");
            if batch.len() == 1 {
                let schedule = schedule_of(batch[0]);
                out[batch[0]] = Some(simulate_alone(cases[batch[0]], &schedule, ws));
                continue;
            }
            let n = cases[batch[0]].dof();
            let bws = ws
                .batches
                .entry(n)
                .or_insert_with(|| BatchWorkspace::new(n));
            let refs: Vec<&CaseModel> = batch.iter().map(|&i| cases[i]).collect();
            let held: Vec<Arc<Schedule>> = batch.iter().map(|&i| schedule_of(i)).collect();
            let lane_schedules: Vec<&Schedule> = held.iter().map(|s| s.as_ref()).collect();
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                simulate_batch(&refs, &lane_schedules, bws)
            })) {
                Ok(outcomes) => {
                    for (&i, o) in batch.iter().zip(outcomes) {
                        out[i] = Some(o);
                    }
                }
                Err(_) => {
                    ws.batches.remove(&n);
                    for &i in batch {
                        out[i] = Some(execute(cases[i], ws, cache));
                    }
                }
            }
        }
    }
    out.into_iter()
        .map(|o| o.expect("every case simulated"))
        .collect()
}

/// The scalar path with a schedule in hand (a panic becomes an `error`).
fn simulate_alone(case: &CaseModel, schedule: &Schedule, ws: &mut Workspaces) -> CaseOutcome {
    let n = case.dof();
    let sws = &mut ws
        .by_dof
        .entry(n)
        .or_insert_with(|| (DesignWorkspace::new(n), Workspace::new(n)))
        .1;
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        simulate(case, schedule, sws, None)
    }))
    .unwrap_or_else(|p| {
        ws.by_dof.remove(&n);
        CaseOutcome::failed(
            FailureKind::Panic,
            format!("panic inside the case: {}", panic_text(p.as_ref())),
        )
    })
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}

/// The instruction set and lane width batches run with on this machine.
pub fn batch_isa() -> (Isa, usize) {
    (Isa::detect(), LANES)
}

/// Designs (or takes from `cache`) and simulates one resolved case, never
/// panicking: a panic inside becomes an `error` outcome.
pub fn execute(case: &CaseModel, ws: &mut Workspaces, cache: &ScheduleCache) -> CaseOutcome {
    let n = case.dof();
    let (dws, sws) = ws
        .by_dof
        .entry(n)
        .or_insert_with(|| (DesignWorkspace::new(n), Workspace::new(n)));
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // A long case's schedule is designed window by window (bounded
        // memory) and not cached; the figures are the same either way.
        if case.periods > armsweep_core::LONG_CASE_PERIODS {
            return armsweep_core::simulate_long(case, dws, sws, None);
        }
        match cache.get_or_design(case, dws) {
            Ok(schedule) => simulate(case, &schedule, sws, None),
            Err(e) => design_failure(case, &e),
        }
    }))
    .unwrap_or_else(|p| {
        // The workspace may be half-updated: start afresh.
        ws.by_dof.remove(&n);
        CaseOutcome::failed(
            FailureKind::Panic,
            format!("panic inside the case: {}", panic_text(p.as_ref())),
        )
    })
}

/// A row's parameter values: resolved (table order), or for a case that
/// failed to resolve, its settings and plain defaults.
type RowValues = Option<Vec<(&'static str, Value)>>;

/// Case `id` of a study resolved: `None` when a `where` filter drops it;
/// otherwise its row's values and either the case or the outcome of its
/// failure to expand or resolve (the row keeps what is known, the settings
/// that caused the error among them, so it can be filtered and understood).
fn resolve_case(study: &Study, id: u64) -> Option<(RowValues, Result<CaseModel, CaseOutcome>)> {
    match study.case(id) {
        Ok(None) => None,
        Err(e) => Some((None, Err(invalid(e.to_string())))),
        Ok(Some(settings)) => {
            let (mut values, case) = match study.resolve(&settings) {
                Err(e) => (
                    crate::params::known_values(&settings),
                    Err(invalid(e.to_string())),
                ),
                Ok(resolved) => (resolved.values, Ok(resolved.case)),
            };
            if let Some(file) = robot_file(&settings) {
                values.push((ROBOT_FILE, Value::Text(file)));
            }
            Some((Some(values), case))
        }
    }
}

/// The URDF file `settings` name as the arm, absolute where it resolves
/// (as the manifest's `robot_files`): the row's [`ROBOT_FILE`], which tells
/// two files with one `<robot name>` apart and reruns the case. The path
/// as given when the absolute one is not text `--set` takes (not UTF-8, a
/// control character through a symlink). `None` for a built-in robot.
fn robot_file(settings: &crate::params::Settings) -> Option<String> {
    let Some(Value::Text(p)) = settings.get("robot") else {
        return None;
    };
    if !crate::robots::is_urdf(p) {
        return None;
    }
    let absolute = crate::robots::canonical(std::path::Path::new(p))
        .into_os_string()
        .into_string()
        .ok()
        .filter(|a| crate::names::text::forbidden_char(a).is_none());
    Some(absolute.unwrap_or_else(|| p.clone()))
}

/// The outcome of a case whose parameters do not describe one that runs.
fn invalid(message: String) -> CaseOutcome {
    CaseOutcome::failed(FailureKind::InvalidCase, message)
}

/// The row of a case: its values, its outcome, and whether its trajectory
/// is undersampled (`armsweep_study::params::undersampled`).
fn row(id: u64, values: RowValues, outcome: CaseOutcome, undersampled: bool) -> ResultRow {
    ResultRow {
        case_id: id,
        values,
        outcome,
        wall_time_us: 0,
        search_round: None,
        undersampled,
    }
}

/// Cases `ids` of a study, start to finish: the rows to write (cases a
/// `where` filter drops have none), simulated with [`execute_many`]. A
/// batched case's `wall_time_us` is its batch's time shared equally.
pub fn run_block(
    study: &Study,
    ids: impl Iterator<Item = u64>,
    ws: &mut Workspaces,
    cache: &ScheduleCache,
) -> Vec<ResultRow> {
    let start = Instant::now();
    let resolved: Vec<_> = ids
        .filter_map(|id| resolve_case(study, id).map(|(values, case)| (id, values, case)))
        .collect();
    let outcomes = {
        let refs: Vec<&CaseModel> = resolved
            .iter()
            .filter_map(|(_, _, case)| case.as_ref().ok())
            .collect();
        execute_many(&refs, ws, cache)
    };
    let mut outcomes = outcomes.into_iter();
    let mut rows: Vec<ResultRow> = resolved
        .into_iter()
        .map(|(id, values, case)| match case {
            Ok(c) => {
                let outcome = outcomes.next().expect("one outcome per resolved case");
                row(id, values, outcome, undersampled(&c))
            }
            Err(failed) => row(id, values, failed, false),
        })
        .collect();
    let each = start.elapsed().as_micros() as u64 / rows.len().max(1) as u64;
    for r in &mut rows {
        r.wall_time_us = each;
    }
    rows
}

/// One case of a study, start to finish: the row to write, or `None` when a
/// `where` filter drops it.
pub fn run_one(
    study: &Study,
    id: u64,
    ws: &mut Workspaces,
    cache: &ScheduleCache,
) -> Option<ResultRow> {
    let start = Instant::now();
    let (values, case) = resolve_case(study, id)?;
    let mut out = match case {
        Ok(c) => row(id, values, execute(&c, ws, cache), undersampled(&c)),
        Err(failed) => row(id, values, failed, false),
    };
    out.wall_time_us = start.elapsed().as_micros() as u64;
    Some(out)
}
