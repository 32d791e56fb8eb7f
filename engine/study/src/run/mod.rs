//! Running a study: chunks of case ids simulated on a rayon pool, each chunk
//! written as one Parquet part (`part-NNNNN.parquet`, chunk k = case ids
//! `[k·C, (k+1)·C)`) by a writer thread. A part exists only once complete, so
//! resuming reruns exactly the chunks without a part: every case appears
//! once, whatever was killed. Per-thread workspaces follow Pinocchio's split.

//!
//! The folder: `options` (what to do, progress, summary), `error`,
//! `prepare` (the folder before work), `folder` (names, locks, manifests),
//! `status` (how far a folder is), and the run itself here.

mod calibrate;
mod error;
pub mod folder;
mod options;
mod prepare;
pub mod search;
pub(crate) mod status;

use crate::exec::{run_block, Workspaces, BLOCK_CASES};
use calibrate::calibrate;
pub use calibrate::{case_time, estimate_time, Estimate};
pub use error::RunError;
pub use options::{Progress, RunOptions, RunPlan, RunSummary, Silent, StatusCounts};
use prepare::{prepare, write_manifest};
pub use prepare::{read_manifests, remove_own_temporaries};

use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::sync_channel;
use std::time::Instant;

use rayon::prelude::*;

use armsweep_core::{ScheduleCache, Status};

use crate::file::Study;
use crate::results::output::{write_atomically, WriteError};
use crate::results::part::PartIdentity;
use crate::results::{now, Manifest, ResultRow, SCHEMA_VERSION, STUDY_COPY_FILE};
use crate::run::folder::{part_name, Entry};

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

/// Runs `study` into `opts.out_dir`, telling `progress` how it goes: every
/// case of a grid or sample, or a `[search]` round by round
/// ([`search::run_search`]).
pub fn run(
    study: &Study,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunSummary, RunError> {
    if study.search.is_some() {
        return search::run_search(study, opts, progress);
    }
    let total = study.total().expect("a loaded study has a size");
    run_cases(study, Cases::All(total), None, opts, progress)
}

/// The cases one results folder holds: a whole study (case ids `0..n`) or
/// a list of case ids (a search round). Chunks and parts count positions in
/// it; rows carry the case ids.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Cases<'a> {
    All(u64),
    List(&'a [u64]),
}

impl Cases<'_> {
    fn len(&self) -> u64 {
        match self {
            Cases::All(n) => *n,
            Cases::List(ids) => ids.len() as u64,
        }
    }

    /// The case id at position `p`.
    fn id(&self, p: u64) -> u64 {
        match self {
            Cases::All(_) => p,
            Cases::List(ids) => ids[p as usize],
        }
    }
}

/// Runs `cases` of `study` into `opts.out_dir` as one ordinary results
/// folder; `round` is written in every row's `search_round`.
fn run_cases(
    study: &Study,
    cases: Cases,
    round: Option<u32>,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunSummary, RunError> {
    let total = cases.len();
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
        robot_files: study.robot_files(),
        motor_catalogs: study.motor_catalogs(),
        input_hashes: study.inputs.iter().cloned().collect(),
        robot_assumptions: study.robot_assumptions(),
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
    // Timed on the run's own pool, every worker at once: the time per case
    // holds the processor the workers get, on an idle machine or not.
    let calibration = (opts.calibrate && !pending.is_empty())
        .then(|| calibrate(study, cases, &pending, chunk, &cache, Some(&pool)));
    progress.start(&RunPlan {
        study_name: study.name.clone(),
        total,
        pending: pending_cases,
        parts_done: done.len() as u64,
        threads: opts.threads,
        estimate_seconds: calibration.map(|e| e.seconds(pending_cases)),
        estimate_uncertainty: calibration.map(|e| e.relative),
        estimate_cores: calibration.and_then(|e| e.cores),
        search_round: round,
    });

    let results = study.results_layout();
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
    // One finished chunk waiting per worker: each holds up to 65,536 rows,
    // so the bound is what keeps a 10-million-case run's memory flat
    // (docs/studies.md, `run`).
    let (tx, rx) = sync_channel::<(u64, Vec<ResultRow>)>(opts.threads);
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
                        let ids = (block..block_end).map(|p| cases.id(p));
                        for mut row in run_block(study, ids, ws, &cache) {
                            row.search_round = round;
                            let idx = match row.outcome.status {
                                Status::Ok => 0,
                                Status::Diverged => 1,
                                Status::Error => 2,
                            };
                            counts[idx].fetch_add(1, Ordering::Relaxed);
                            if row
                                .outcome
                                .prediction_amplification
                                .is_some_and(|a| a > armsweep_core::AMPLIFYING)
                            {
                                amplifying.fetch_add(1, Ordering::Relaxed);
                            }
                            if row.undersampled {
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
        let f = crate::input::open_regular(&path).map_err(|source| RunError::Io {
            path: path.clone(),
            source,
        })?;
        let reader = parquet::file::serialized_reader::SerializedFileReader::new(f)
            .map_err(|source| RunError::PartUnreadable { path, source })?;
        rows += reader.metadata().file_metadata().num_rows() as u64;
    }
    Ok(rows)
}
