//! Running a study: chunks of case ids simulated on a rayon pool, each chunk
//! written as one Parquet part (`part-NNNNN.parquet`, chunk k = case ids
//! `[k·C, (k+1)·C)`) by a writer thread. A part exists only once complete, so
//! resuming reruns exactly the chunks without a part: every case appears
//! once, whatever was killed. Per-thread workspaces follow Pinocchio's split.

use std::collections::{BTreeSet, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::sync_channel;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use std::sync::Arc;

use armsweep_core::{
    design_failure, simulate, simulate_batch, BatchWorkspace, CaseModel, CaseOutcome,
    DesignBatchWorkspace, DesignWorkspace, Isa, Schedule, ScheduleCache, Status, Workspace, LANES,
};

use crate::file::Study;
use crate::folder::{self, part_name, Entry, FolderLock, LockError};
use crate::output::{write_atomically, WriteError};
use crate::results::part::{check_identity, read_footer, PartIdentity, PartProblem};
use crate::results::{
    is_manifest_file, now, Manifest, ResultRow, Results, Shard, SCHEMA_VERSION, STUDY_COPY_FILE,
};

/// Cases per part file for a study of `total` cases: a power of two near
/// `total / 1024` between 64 and 4,096 (small parts for small studies, and
/// enough chunks to keep every thread and shard busy), raised for very large
/// studies so that a study makes at most about 16,384 parts, and capped at
/// 65,536 cases so that memory per task stays bounded. Up to 67 million cases
/// nothing changes; 10^9 cases make 15,259 parts of 65,536. Derived from the
/// study alone; a resumed run reuses the layout its folder's manifests
/// record.
pub fn chunk_size(total: u64) -> u64 {
    let near = (total / 1024).next_power_of_two().clamp(64, 4096);
    let bounded = total.div_ceil(16_384).next_power_of_two();
    near.max(bounded).min(65_536)
}

/// How to run a study.
pub struct RunOptions {
    /// The results folder.
    pub out_dir: PathBuf,
    /// Worker threads (at least 1).
    pub threads: usize,
    /// Continue the results already in `out_dir`.
    pub resume: bool,
    /// Delete the results already in `out_dir` first.
    pub force: bool,
    /// Time a few cases first so that [`RunPlan::estimate_seconds`] is known.
    pub calibrate: bool,
    /// The share of the chunks to run ([`Shard::WHOLE`] for all of them).
    pub shard: Shard,
    /// Set from outside (a signal handler) to stop taking chunks: chunks in
    /// flight finish, the manifest is written, and the run returns with
    /// [`RunSummary::interrupted`].
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// What a run is about to do, given to [`Progress::start`].
#[derive(Clone, Debug, PartialEq)]
pub struct RunPlan {
    pub study_name: String,
    /// Cases in the study (before `where`).
    pub total: u64,
    /// Cases this run will simulate.
    pub pending: u64,
    /// Parts found complete in the folder (a resume).
    pub parts_done: u64,
    pub threads: usize,
    /// Expected wall time of the pending cases [s], from the calibration.
    pub estimate_seconds: Option<f64>,
}

/// Cases finished so far, by status.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StatusCounts {
    pub ok: u64,
    pub diverged: u64,
    pub error: u64,
}

/// Receives a run's progress. Called from worker threads; implementations
/// decide how (and whether) to show it. The library itself never prints.
pub trait Progress: Sync {
    /// Before the first case runs.
    fn start(&self, _plan: &RunPlan) {}
    /// After every case; `done` counts the cases this run has simulated.
    fn case_done(&self, _done: u64, _counts: StatusCounts) {}
    /// After the last case, before the manifest is finished.
    fn finish(&self) {}
}

/// A [`Progress`] that ignores everything.
pub struct Silent;
impl Progress for Silent {}

/// Why a run could not start (the input is to blame) or failed while working.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{} holds results of {} study `{their_name}` (hash {their_hash}, this file {our_hash}){}",
        dir.display(),
        if *same_name { "a different version of" } else { "another" },
        if *resume { "; they cannot be continued with a changed study file" } else { "" })]
    ForeignResults {
        dir: PathBuf,
        their_name: String,
        their_hash: String,
        our_hash: String,
        same_name: bool,
        resume: bool,
    },
    #[error("{} already holds results of this study", dir.display())]
    AlreadyThere { dir: PathBuf },
    #[error("{} holds shards of a run split {theirs} ways; this run is {}, and chunks would be owned twice", dir.display(), if *ours == 1 { "not split".to_string() } else { format!("split {ours} ways") })]
    OtherShardCount {
        dir: PathBuf,
        theirs: u64,
        ours: u64,
    },
    #[error("starting {} afresh from one shard would delete the other shards' parts", dir.display())]
    ForceWithShard { dir: PathBuf },
    #[error("{} holds results in column layout {theirs}; this armsweep writes layout {ours}, and one folder cannot mix them", dir.display())]
    OtherSchema {
        dir: PathBuf,
        theirs: u32,
        ours: u32,
    },
    #[error("{} holds files armsweep did not write and no armsweep manifest ({}): armsweep writes only into empty folders or its own results; choose another folder", dir.display(), list_names(names))]
    NotEmpty { dir: PathBuf, names: Vec<String> },
    #[error("{} holds {} that {} not part of this study's results: {}; delete {} or move {} aside (nothing was changed)", dir.display(), if names.len() == 1 { "a file" } else { "files" }, if names.len() == 1 { "is" } else { "are" }, list_names(names), if names.len() == 1 { "it" } else { "them" }, if names.len() == 1 { "it" } else { "them" })]
    ForeignFiles { dir: PathBuf, names: Vec<String> },
    #[error("{} {why}; delete it (its cases run again when resumed) or move it aside (nothing was changed)", path.display())]
    BadPart { path: PathBuf, why: String },
    #[error("{}: {why}; restore it, or start the folder afresh", path.display())]
    BadManifest { path: PathBuf, why: String },
    #[error("{} is in use by {what}{}: wait for it to finish, or stop it first", dir.display(), holder.map(|p| format!(" (pid {p})")).unwrap_or_default())]
    Locked {
        dir: PathBuf,
        what: String,
        holder: Option<u32>,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error("{}: cannot read the part back: {source}; delete it (its cases run again when resumed)", path.display())]
    PartUnreadable {
        path: PathBuf,
        source: parquet::errors::ParquetError,
    },
    #[error("cannot start {threads} worker threads: {source}")]
    Threads {
        threads: usize,
        source: rayon::ThreadPoolBuildError,
    },
}

impl RunError {
    /// Whether the user's input is to blame (a folder that cannot be used as
    /// asked), rather than a failure while working.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            RunError::ForeignResults { .. }
                | RunError::AlreadyThere { .. }
                | RunError::NotEmpty { .. }
                | RunError::OtherSchema { .. }
                | RunError::OtherShardCount { .. }
                | RunError::ForceWithShard { .. }
                | RunError::ForeignFiles { .. }
                | RunError::BadPart { .. }
                | RunError::BadManifest { .. }
                | RunError::Locked { .. }
        )
    }
}

/// Up to 8 names, then how many more.
fn list_names(names: &[String]) -> String {
    let shown: Vec<&str> = names.iter().take(8).map(|s| s.as_str()).collect();
    if names.len() > 8 {
        format!("{} and {} more", shown.join(", "), names.len() - 8)
    } else {
        shown.join(", ")
    }
}

/// What a finished run did.
pub struct RunSummary {
    /// Rows in this shard's parts (every part of the folder for a whole
    /// run), this run's and earlier ones.
    pub rows: u64,
    /// Chunks of the study this shard owns (all of them for a whole run);
    /// 0 for a shard beyond the study's chunk count, which has nothing to do.
    pub owned_chunks: u64,
    /// Chunks in the study.
    pub total_chunks: u64,
    /// Cases this run simulated.
    pub ran: u64,
    /// Cases of this shard already done before this run.
    pub skipped_done: u64,
    pub counts: StatusCounts,
    /// Cases this run simulated whose RK4 prediction amplifies the
    /// controller's fastest mode (`prediction_amplification > 1`).
    pub amplifying: u64,
    /// Cases this run simulated whose trajectory frequency is above pi/T.
    pub undersampled: u64,
    /// The run was stopped (a signal) before all its chunks ran: resume it.
    pub interrupted: bool,
    pub wall: Duration,
}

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
        CaseOutcome::failed(format!("panic inside the case: {}", panic_text(p.as_ref())))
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
            Err(e) => design_failure(case, e.to_string()),
        }
    }))
    .unwrap_or_else(|p| {
        // The workspace may be half-updated: start afresh.
        ws.by_dof.remove(&n);
        CaseOutcome::failed(format!("panic inside the case: {}", panic_text(p.as_ref())))
    })
}

/// Cases `ids` of a study, start to finish: the rows to write (cases a
/// `where` filter drops have none), simulated with [`execute_many`]. A
/// batched case's `wall_time_us` is its batch's time shared equally.
pub fn run_block(
    study: &Study,
    ids: std::ops::Range<u64>,
    ws: &mut Workspaces,
    cache: &ScheduleCache,
) -> Vec<ResultRow> {
    let start = Instant::now();
    let mut rows = Vec::with_capacity((ids.end - ids.start) as usize);
    let mut cases = Vec::new();
    for id in ids {
        let (values, outcome, case) = match study.case(id) {
            Ok(None) => continue,
            Err(e) => (None, CaseOutcome::failed(e.to_string()), None),
            Ok(Some(settings)) => match study.resolve(&settings) {
                Err(e) => (
                    Some(crate::params::known_values(&settings)),
                    CaseOutcome::failed(e.to_string()),
                    None,
                ),
                Ok(resolved) => (
                    Some(resolved.values),
                    CaseOutcome::failed(String::new()),
                    Some(resolved.case),
                ),
            },
        };
        if let Some(c) = case {
            cases.push((rows.len(), c));
        }
        rows.push(ResultRow {
            case_id: id,
            values,
            outcome,
            wall_time_us: 0,
        });
    }
    let refs: Vec<&CaseModel> = cases.iter().map(|(_, c)| c).collect();
    let outcomes = execute_many(&refs, ws, cache);
    for ((row, _), o) in cases.iter().zip(outcomes) {
        rows[*row].outcome = o;
    }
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
    let (values, outcome) = match study.case(id) {
        Ok(None) => return None,
        Err(e) => (None, CaseOutcome::failed(e.to_string())),
        Ok(Some(settings)) => match study.resolve(&settings) {
            // The row keeps what is known (the settings that caused the
            // error among them), so it can be filtered and understood.
            Err(e) => (
                Some(crate::params::known_values(&settings)),
                CaseOutcome::failed(e.to_string()),
            ),
            Ok(resolved) => {
                let outcome = execute(&resolved.case, ws, cache);
                (Some(resolved.values), outcome)
            }
        },
    };
    Some(ResultRow {
        case_id: id,
        values,
        outcome,
        wall_time_us: start.elapsed().as_micros() as u64,
    })
}

/// Whether a result row's trajectory frequency is above pi/T.
fn row_undersampled(row: &ResultRow) -> bool {
    let get = |name: &str| {
        row.values.as_ref().and_then(|v| {
            v.iter()
                .find(|(k, _)| *k == name)
                .and_then(|(_, v)| match v {
                    crate::params::Value::Float(x) => Some(*x),
                    _ => None,
                })
        })
    };
    matches!(
        (get("trajectory.omega"), get("control.period")),
        (Some(w), Some(t)) if w > std::f64::consts::PI / t
    )
}

/// Prepares the output folder: refuses another study's results, cleans
/// temporary files, and returns the chunks already done.
/// The manifests in `dir` (a whole run's and every shard's).
pub fn read_manifests(dir: &Path) -> Vec<Manifest> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        let mut names: Vec<String> = entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| is_manifest_file(n))
            .collect();
        names.sort();
        for n in names {
            if let Some(m) = std::fs::read_to_string(dir.join(&n))
                .ok()
                .and_then(|t| serde_json::from_str::<Manifest>(&t).ok())
            {
                out.push(m);
            }
        }
    }
    out
}

/// Prepares the output folder, before any work: locks it for this shard,
/// checks every manifest and every name in it, refuses another study's
/// results, another layout and anything that is not a valid part of this
/// study (naming it), cleans this shard's temporaries, and returns the chunk
/// size, this shard's chunks already done and the lock.
fn prepare(
    study: &Study,
    opts: &RunOptions,
    total: u64,
) -> Result<(u64, BTreeSet<u64>, FolderLock), RunError> {
    let dir = &opts.out_dir;
    let io = |e: std::io::Error| RunError::Io {
        path: dir.clone(),
        source: e,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let lock = folder::lock(dir, opts.shard).map_err(|e| match e {
        LockError::Held { holder, what } => RunError::Locked {
            dir: dir.clone(),
            what,
            holder,
        },
        LockError::Io(e) => io(e),
    })?;
    let chunk = chunk_size(total);
    let total_chunks = total.div_ceil(chunk);
    let entries = folder::list(dir).map_err(io)?;
    let manifests = folder::read_checked_manifests(dir)
        .map_err(|(path, why)| RunError::BadManifest { path, why })?;
    let foreign: Vec<String> = entries
        .iter()
        .filter(|(_, e)| matches!(e, Entry::Foreign | Entry::PartLike))
        .map(|(n, _)| n.clone())
        .collect();
    if opts.force {
        if opts.shard.count > 1 {
            return Err(RunError::ForceWithShard { dir: dir.clone() });
        }
        // Only what armsweep wrote is removed, and only once all of it is known to be.
        if !foreign.is_empty() {
            return Err(RunError::ForeignFiles {
                dir: dir.clone(),
                names: foreign,
            });
        }
        for (name, kind) in &entries {
            if let Entry::Part(_) = kind {
                let theirs = matches!(read_footer(&dir.join(name)), Err(PartProblem::NoIdentity));
                if theirs && manifests.is_empty() {
                    return Err(RunError::ForeignFiles {
                        dir: dir.clone(),
                        names: vec![name.clone()],
                    });
                }
            }
        }
        for (name, kind) in &entries {
            if matches!(
                kind,
                Entry::Part(_) | Entry::Temporary(_) | Entry::Manifest | Entry::StudyCopy
            ) {
                std::fs::remove_file(dir.join(name)).map_err(io)?;
            }
        }
        return Ok((chunk, BTreeSet::new(), lock));
    }
    if manifests.is_empty() {
        // A folder armsweep has not written results into: it may hold side
        // files only (`_slurm/` from `armsweep slurm`, locks), whatever `--resume` says.
        let data: Vec<String> = entries
            .iter()
            .filter(|(_, e)| {
                matches!(
                    e,
                    Entry::Foreign | Entry::PartLike | Entry::Part(_) | Entry::StudyCopy
                )
            })
            .map(|(n, _)| n.clone())
            .collect();
        if !data.is_empty() {
            return Err(RunError::NotEmpty {
                dir: dir.clone(),
                names: data,
            });
        }
    } else {
        if let Some(m) = manifests.iter().find(|m| m.study_hash != study.hash) {
            return Err(RunError::ForeignResults {
                dir: dir.clone(),
                same_name: m.study_name == study.name,
                their_name: m.study_name.clone(),
                their_hash: m.study_hash.clone(),
                our_hash: study.hash.clone(),
                resume: opts.resume,
            });
        }
        if let Some(m) = manifests
            .iter()
            .find(|m| m.schema_version != SCHEMA_VERSION)
        {
            return Err(RunError::OtherSchema {
                dir: dir.clone(),
                theirs: m.schema_version,
                ours: SCHEMA_VERSION,
            });
        }
        if let Some(m) = manifests.iter().find(|m| m.shard.count != opts.shard.count) {
            return Err(RunError::OtherShardCount {
                dir: dir.clone(),
                theirs: m.shard.count,
                ours: opts.shard.count,
            });
        }
        if let Some(m) = manifests.iter().find(|m| m.total_cases != total) {
            return Err(RunError::BadManifest {
                path: dir.join(m.shard.manifest_file()),
                why: format!(
                    "it counts {} cases, but this study has {total}: the manifest was edited",
                    m.total_cases
                ),
            });
        }
        // This shard's own earlier run (or, for a whole run, any run).
        let ours = manifests.iter().any(|e| e.shard == opts.shard);
        if !opts.resume && (ours || opts.shard.count == 1) {
            return Err(RunError::AlreadyThere { dir: dir.clone() });
        }
        if !foreign.is_empty() {
            return Err(RunError::ForeignFiles {
                dir: dir.clone(),
                names: foreign,
            });
        }
    }
    let filtered = !study.filters.is_empty();
    let mut done = BTreeSet::new();
    for (name, kind) in &entries {
        let path = dir.join(name);
        match *kind {
            // Only this shard's temporaries: another shard may be writing its own.
            // (This shard's lock is held: a temporary of its own is a dead run's.)
            Entry::Temporary(Some(k)) if opts.shard.owns(k) => {
                std::fs::remove_file(&path).map_err(io)?
            }
            Entry::Part(k) if k >= total_chunks => {
                return Err(RunError::BadPart {
                    path,
                    why: format!("is chunk {k}, beyond this study's {total_chunks} chunks"),
                })
            }
            Entry::Part(k) if opts.shard.owns(k) => {
                let footer = read_footer(&path).map_err(|p| RunError::BadPart {
                    path: path.clone(),
                    why: p.to_string(),
                })?;
                check_identity(&footer, &study.hash, k, chunk, total, filtered).map_err(|p| {
                    RunError::BadPart {
                        path: path.clone(),
                        why: p.to_string(),
                    }
                })?;
                done.insert(k);
            }
            _ => {}
        }
    }
    Ok((chunk, done, lock))
}

/// Removes this process's temporary part files from `dir` (chunks abandoned
/// when a grace period ran out). Parts are written under a name that starts
/// with `.part-` and ends with this process's id, then renamed.
pub fn remove_own_temporaries(dir: &Path) {
    let mine = format!(".tmp-{}-", std::process::id());
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(".part-") && name.contains(&mine) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

fn write_manifest(dir: &Path, m: &Manifest) -> Result<(), WriteError> {
    let path = dir.join(m.shard.manifest_file());
    let text = serde_json::to_string_pretty(m).expect("a manifest is plain data");
    write_atomically(&path, |f| {
        f.write_all(text.as_bytes())
            .map_err(|e| WriteError::io(&path, e))
    })
}

/// Runs `study` into `opts.out_dir`, telling `progress` how it goes.
pub fn run(
    study: &Study,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunSummary, RunError> {
    let total = study.total().expect("a loaded study has a size");
    let (chunk, done, _lock) = prepare(study, opts, total)?;
    let total_chunks = total.div_ceil(chunk);
    let pending: Vec<u64> = (0..total_chunks)
        .filter(|k| opts.shard.owns(*k) && !done.contains(k))
        .collect();
    let started = now();
    let mut manifest = Manifest {
        armsweep_version: env!("CARGO_PKG_VERSION").into(),
        study_name: study.name.clone(),
        study_hash: study.hash.clone(),
        total_cases: total,
        chunk_size: chunk,
        schema_version: SCHEMA_VERSION,
        parts: vec![],
        rows: None,
        started,
        finished: None,
        shard: opts.shard,
    };
    write_manifest(&opts.out_dir, &manifest)?;
    let copy = opts.out_dir.join(STUDY_COPY_FILE);
    write_atomically(&copy, |f| {
        f.write_all(study.text.as_bytes())
            .map_err(|e| WriteError::io(&copy, e))
    })?;

    let pending_cases: u64 = pending.iter().map(|k| (total - k * chunk).min(chunk)).sum();
    let cache = ScheduleCache::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|source| RunError::Threads {
            threads: opts.threads,
            source,
        })?;
    let estimate_seconds = opts.calibrate.then(|| {
        // A few cases timed (results discarded; they run again in order).
        let probe = pending.first().map(|k| k * chunk).unwrap_or(0);
        let n = pending_cases.min(8);
        let t0 = Instant::now();
        let mut ws = Workspaces::default();
        for id in probe..(probe + n).min(total) {
            run_one(study, id, &mut ws, &cache);
        }
        let per_case = t0.elapsed().as_secs_f64() / n.max(1) as f64;
        per_case * pending_cases as f64 / opts.threads as f64
    });
    progress.start(&RunPlan {
        study_name: study.name.clone(),
        total,
        pending: pending_cases,
        parts_done: done.len() as u64,
        threads: opts.threads,
        estimate_seconds,
    });

    let results = Results::new(study.joint_count());
    let counts = [AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0)];
    let snapshot = || StatusCounts {
        ok: counts[0].load(Ordering::Relaxed),
        diverged: counts[1].load(Ordering::Relaxed),
        error: counts[2].load(Ordering::Relaxed),
    };
    let ran = AtomicU64::new(0);
    let amplifying = AtomicU64::new(0);
    let undersampled = AtomicU64::new(0);
    let t0 = Instant::now();
    let (tx, rx) = sync_channel::<(u64, Vec<ResultRow>)>(opts.threads * 2);
    // Set when a part could not be written (a full disk, say): no new chunk
    // or block starts after it, so the run stops at the first write error.
    let write_failed = AtomicBool::new(false);
    let writer = {
        let dir = opts.out_dir.clone();
        let study_hash = study.hash.clone();
        let results = &results;
        let write_failed = &write_failed;
        move || -> Result<u64, WriteError> {
            let mut rows = 0;
            for (k, part) in rx {
                let first = k * chunk;
                let identity = PartIdentity {
                    study_hash: study_hash.clone(),
                    chunk: k,
                    chunk_size: chunk,
                    first_case: first,
                    end_case: (first + chunk).min(total),
                    rows: part.len() as u64,
                };
                if let Err(e) = results.write_part(&dir.join(part_name(k)), &part, &identity) {
                    write_failed.store(true, Ordering::SeqCst);
                    return Err(e);
                }
                rows += part.len() as u64;
            }
            Ok(rows)
        }
    };
    let written = std::thread::scope(|s| {
        let handle = s.spawn(writer);
        pool.install(|| {
            pending
                .par_iter()
                .for_each_init(Workspaces::default, |ws, &k| {
                    // After a stop request or a write error no new chunk starts.
                    if write_failed.load(Ordering::SeqCst)
                        || opts.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
                    {
                        return;
                    }
                    let mut part = Vec::new();
                    let (first, end) = (k * chunk, ((k + 1) * chunk).min(total));
                    let mut block = first;
                    while block < end {
                        if write_failed.load(Ordering::SeqCst) {
                            return;
                        }
                        let block_end = (block + BLOCK_CASES as u64).min(end);
                        for row in run_block(study, block..block_end, ws, &cache) {
                            let idx = match row.outcome.status {
                                Status::Ok => 0,
                                Status::Diverged => 1,
                                Status::Error => 2,
                            };
                            counts[idx].fetch_add(1, Ordering::Relaxed);
                            if row
                                .outcome
                                .prediction_amplification
                                .is_some_and(|a| a > 1.0)
                            {
                                amplifying.fetch_add(1, Ordering::Relaxed);
                            }
                            if row_undersampled(&row) {
                                undersampled.fetch_add(1, Ordering::Relaxed);
                            }
                            part.push(row);
                        }
                        let r =
                            ran.fetch_add(block_end - block, Ordering::Relaxed) + block_end - block;
                        progress.case_done(r, snapshot());
                        block = block_end;
                    }
                    // A send fails only once the writer has stopped on a
                    // write error (which it flagged, and which is returned below).
                    if tx.send((k, part)).is_err() {
                        write_failed.store(true, Ordering::SeqCst);
                    }
                });
        });
        drop(tx);
        handle.join().expect("writer thread")
    });
    progress.finish();
    written?;
    let wall = t0.elapsed();

    let io = |e: std::io::Error| RunError::Io {
        path: opts.out_dir.clone(),
        source: e,
    };
    // This shard's parts (all of them for a whole run).
    let mut parts: Vec<String> = std::fs::read_dir(&opts.out_dir)
        .map_err(io)?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| matches!(folder::classify(n), Entry::Part(k) if k < total_chunks && opts.shard.owns(k)))
        .collect();
    parts.sort();
    let rows = count_rows(&opts.out_dir, &parts)?;
    let owned = (0..total_chunks).filter(|k| opts.shard.owns(*k)).count();
    let interrupted = parts.len() < owned;
    manifest.parts = parts;
    manifest.rows = Some(rows);
    manifest.finished = (!interrupted).then(now);
    write_manifest(&opts.out_dir, &manifest)?;
    let owned_cases: u64 = (0..total_chunks)
        .filter(|k| opts.shard.owns(*k))
        .map(|k| (total - k * chunk).min(chunk))
        .sum();
    Ok(RunSummary {
        interrupted,
        rows,
        owned_chunks: owned as u64,
        total_chunks,
        ran: ran.load(Ordering::Relaxed),
        skipped_done: owned_cases - pending_cases,
        counts: snapshot(),
        amplifying: amplifying.load(Ordering::Relaxed),
        undersampled: undersampled.load(Ordering::Relaxed),
        wall,
    })
}

fn count_rows(dir: &Path, parts: &[String]) -> Result<u64, RunError> {
    use parquet::file::reader::FileReader;
    let mut rows = 0u64;
    for p in parts {
        let path = dir.join(p);
        let f = std::fs::File::open(&path).map_err(|source| RunError::Io {
            path: path.clone(),
            source,
        })?;
        let reader = parquet::file::serialized_reader::SerializedFileReader::new(f)
            .map_err(|source| RunError::PartUnreadable { path, source })?;
        rows += reader.metadata().file_metadata().num_rows() as u64;
    }
    Ok(rows)
}
