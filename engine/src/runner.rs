//! Running a study: chunks of case ids simulated on a rayon pool, each chunk
//! written as one Parquet part (`part-NNNNN.parquet`, chunk k = case ids
//! `[k·C, (k+1)·C)`) by a writer thread. A part exists only once complete, so
//! resuming reruns exactly the chunks without a part: every case appears
//! once, whatever was killed. Per-thread workspaces follow Pinocchio's split.

use std::collections::{BTreeSet, HashMap};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::sync_channel;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::case::CaseModel;
use crate::metrics::CaseOutcome;
use crate::metrics::Status;
use crate::results::manifest::{now, Manifest, MANIFEST_FILE, STUDY_COPY_FILE};
use crate::results::{ResultRow, Results};
use crate::schedule::DesignWorkspace;
use crate::schedule_cache::ScheduleCache;
use crate::simulate::{design_failure, simulate, Workspace};
use crate::study::Study;

/// Cases per part file for a study of `total` cases: a power of two near
/// `total / 1024`, between 64 and 4096 (so a study has at most ~2,500 parts
/// and enough chunks to keep every thread busy). Derived from the study alone,
/// so a resumed run finds the same layout.
pub fn chunk_size(total: u64) -> u64 {
    (total / 1024).next_power_of_two().clamp(64, 4096)
}

pub struct RunOptions {
    pub out_dir: PathBuf,
    pub threads: usize,
    pub resume: bool,
    pub force: bool,
    pub quiet: bool,
}

/// Why a run could not start (input: exit 2) or failed (runtime: exit 1).
#[derive(Debug)]
pub enum RunError {
    Input(String),
    Runtime(String),
}

pub struct RunSummary {
    pub rows: u64,
    pub ran: u64,
    pub skipped_done: u64,
    pub ok: u64,
    pub diverged: u64,
    pub error: u64,
    pub wall: Duration,
}

/// Per-thread buffers, one set per joint count.
#[derive(Default)]
pub struct Workspaces {
    by_dof: HashMap<usize, (DesignWorkspace, Workspace)>,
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
        match cache.get_or_design(case, dws) {
            Ok(schedule) => simulate(case, &schedule, sws, None),
            Err(e) => design_failure(case, e.to_string()),
        }
    }))
    .unwrap_or_else(|p| {
        let what = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        // The workspace may be half-updated: start afresh.
        ws.by_dof.remove(&n);
        CaseOutcome::failed(format!("panic inside the case: {what}"))
    })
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
        Err(e) => (None, CaseOutcome::failed(e)),
        Ok(Some(settings)) => match study.resolve(&settings) {
            Err(e) => (None, CaseOutcome::failed(e.to_string())),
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

/// The most joints any case of the study can have (for the column layout).
pub fn max_joints(study: &Study) -> usize {
    let mut robots: BTreeSet<String> = BTreeSet::new();
    if let Some(crate::params::Value::Text(r)) = study.base.get("robot") {
        robots.insert(r.clone());
    }
    for a in study.grid.iter().chain(study.zips.iter().flatten()) {
        if a.spec.name == "robot" {
            for v in &a.values {
                robots.insert(v.to_string());
            }
        }
    }
    if robots.is_empty() {
        robots.insert("planar2r".into());
    }
    robots
        .iter()
        .filter_map(|r| crate::robots::builtin(r))
        .map(|r| r.dof())
        .max()
        .unwrap_or(2)
}

fn part_name(chunk: u64) -> String {
    format!("part-{chunk:05}.parquet")
}

/// Prepares the output folder: refuses another study's results, cleans
/// temporary files, and returns the chunks already done.
fn prepare(study: &Study, opts: &RunOptions, total_chunks: u64) -> Result<BTreeSet<u64>, RunError> {
    let dir = &opts.out_dir;
    let manifest_path = dir.join(MANIFEST_FILE);
    let io = |e: std::io::Error| RunError::Runtime(format!("{}: {e}", dir.display()));
    if dir.exists() {
        let existing: Option<Manifest> = std::fs::read_to_string(&manifest_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let has_files = std::fs::read_dir(dir).map_err(io)?.next().is_some();
        match existing {
            _ if opts.force => {
                for e in std::fs::read_dir(dir).map_err(io)?.flatten() {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if name.starts_with("part-")
                        || name.starts_with(".part-")
                        || name == MANIFEST_FILE
                        || name == STUDY_COPY_FILE
                    {
                        std::fs::remove_file(e.path()).map_err(io)?;
                    }
                }
            }
            Some(m) if m.study_hash != study.hash => {
                return Err(RunError::Input(format!(
                    "{} holds results of {} study `{}` (hash {}, this file {}); {}",
                    dir.display(),
                    if m.study_name == study.name {
                        "a different version of"
                    } else {
                        "another"
                    },
                    m.study_name,
                    m.study_hash,
                    study.hash,
                    if opts.resume {
                        "cannot resume with a changed study file: restore it, or start afresh with --force or another --out"
                    } else {
                        "use --force to overwrite it or --out for another folder"
                    }
                )))
            }
            Some(_) if !opts.resume => {
                return Err(RunError::Input(format!("{} already holds results of this study: add --resume to continue it, or --force to start again", dir.display())));
            }
            None if has_files && !opts.resume => {
                return Err(RunError::Input(format!("{} is not empty and holds no armsweep manifest: choose another --out, or --force", dir.display())));
            }
            _ => {}
        }
    }
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut done = BTreeSet::new();
    for e in std::fs::read_dir(dir).map_err(io)?.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(".part-") {
            std::fs::remove_file(e.path()).map_err(io)?;
        } else if let Some(k) = name
            .strip_prefix("part-")
            .and_then(|s| s.strip_suffix(".parquet"))
            .and_then(|s| s.parse::<u64>().ok())
        {
            if k < total_chunks {
                done.insert(k);
            }
        }
    }
    Ok(done)
}

fn write_manifest(dir: &Path, m: &Manifest) -> std::io::Result<()> {
    let path = dir.join(MANIFEST_FILE);
    let tmp = crate::trace::temporary_sibling(&path);
    std::fs::write(&tmp, serde_json::to_string_pretty(m).unwrap())?;
    std::fs::rename(tmp, path)
}

/// Runs `study` into `opts.out_dir`.
pub fn run(study: &Study, opts: &RunOptions) -> Result<RunSummary, RunError> {
    let total = study.total().expect("validated");
    let chunk = chunk_size(total);
    let total_chunks = total.div_ceil(chunk);
    let done = prepare(study, opts, total_chunks)?;
    let pending: Vec<u64> = (0..total_chunks).filter(|k| !done.contains(k)).collect();
    let started = now();
    let mut manifest = Manifest {
        armsweep_version: env!("CARGO_PKG_VERSION").into(),
        study_name: study.name.clone(),
        study_hash: study.hash.clone(),
        total_cases: total,
        chunk_size: chunk,
        schema_version: crate::results::columns::SCHEMA_VERSION,
        parts: vec![],
        rows: None,
        started,
        finished: None,
    };
    let rt = |e: std::io::Error| RunError::Runtime(format!("{}: {e}", opts.out_dir.display()));
    write_manifest(&opts.out_dir, &manifest).map_err(rt)?;
    std::fs::write(opts.out_dir.join(STUDY_COPY_FILE), &study.text).map_err(rt)?;

    let pending_cases: u64 = pending.iter().map(|k| (total - k * chunk).min(chunk)).sum();
    let cache = ScheduleCache::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| RunError::Runtime(e.to_string()))?;
    if !opts.quiet {
        if !done.is_empty() {
            eprintln!(
                "resuming: {} of {} cases already done ({} parts), {} to run",
                total - pending_cases,
                total,
                done.len(),
                pending_cases
            );
        }
        // Calibration on a few cases (results discarded; they rerun in order).
        let probe = pending.first().map(|k| k * chunk).unwrap_or(0);
        let n = pending_cases.min(8);
        let t0 = Instant::now();
        let mut ws = Workspaces::default();
        for id in probe..(probe + n).min(total) {
            run_one(study, id, &mut ws, &cache);
        }
        let per_case = t0.elapsed().as_secs_f64() / n.max(1) as f64;
        let estimate = per_case * pending_cases as f64 / opts.threads as f64;
        eprintln!(
            "study `{}`: {total} cases, {pending_cases} to run on {} threads, estimated {}",
            study.name,
            opts.threads,
            human(estimate)
        );
    }

    let results = Results::new(max_joints(study));
    let counts = [AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0)];
    let ran = AtomicU64::new(0);
    let t0 = Instant::now();
    let progress = Progress::new(pending_cases, opts.quiet);
    let (tx, rx) = sync_channel::<(u64, Vec<ResultRow>)>(opts.threads * 2);
    let writer = {
        let dir = opts.out_dir.clone();
        let results = &results;
        move || -> std::io::Result<u64> {
            let mut rows = 0;
            for (k, part) in rx {
                results.write_part(&dir.join(part_name(k)), &part)?;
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
                    let mut part = Vec::new();
                    for id in k * chunk..((k + 1) * chunk).min(total) {
                        if let Some(row) = run_one(study, id, ws, &cache) {
                            let idx = match row.outcome.status {
                                Status::Ok => 0,
                                Status::Diverged => 1,
                                Status::Error => 2,
                            };
                            counts[idx].fetch_add(1, Ordering::Relaxed);
                            part.push(row);
                        }
                        let r = ran.fetch_add(1, Ordering::Relaxed) + 1;
                        progress.tick(r, &counts);
                    }
                    // A send fails only if the writer stopped on an I/O error, reported below.
                    let _ = tx.send((k, part));
                });
        });
        drop(tx);
        handle.join().expect("writer thread")
    });
    progress.finish();
    written.map_err(rt)?;
    let wall = t0.elapsed();

    let mut parts: Vec<String> = std::fs::read_dir(&opts.out_dir)
        .map_err(rt)?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("part-") && n.ends_with(".parquet"))
        .collect();
    parts.sort();
    let rows = count_rows(&opts.out_dir, &parts).map_err(rt)?;
    manifest.parts = parts;
    manifest.rows = Some(rows);
    manifest.finished = Some(now());
    write_manifest(&opts.out_dir, &manifest).map_err(rt)?;
    Ok(RunSummary {
        rows,
        ran: ran.load(Ordering::Relaxed),
        skipped_done: total - pending_cases,
        ok: counts[0].load(Ordering::Relaxed),
        diverged: counts[1].load(Ordering::Relaxed),
        error: counts[2].load(Ordering::Relaxed),
        wall,
    })
}

fn count_rows(dir: &Path, parts: &[String]) -> std::io::Result<u64> {
    let mut rows = 0u64;
    for p in parts {
        let f = std::fs::File::open(dir.join(p))?;
        let reader = parquet::file::serialized_reader::SerializedFileReader::new(f)
            .map_err(std::io::Error::other)?;
        use parquet::file::reader::FileReader;
        rows += reader.metadata().file_metadata().num_rows() as u64;
    }
    Ok(rows)
}

pub fn human(seconds: f64) -> String {
    if seconds < 90.0 {
        format!("{seconds:.1} s")
    } else if seconds < 5400.0 {
        format!("{:.1} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

/// A progress bar on a terminal, plain periodic lines otherwise, or nothing.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    total: u64,
    start: Instant,
    last_line: std::sync::Mutex<Instant>,
}

impl Progress {
    fn new(total: u64, quiet: bool) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} cases  {per_sec}  ETA {eta}  {msg}",
                )
                .unwrap(),
            );
            b
        });
        Progress {
            bar,
            plain: !quiet && !terminal,
            total,
            start: Instant::now(),
            last_line: std::sync::Mutex::new(Instant::now()),
        }
    }

    fn tick(&self, done: u64, counts: &[AtomicU64; 3]) {
        let c = |i: usize| counts[i].load(Ordering::Relaxed);
        if let Some(b) = &self.bar {
            b.set_position(done);
            if done % 64 == 0 {
                b.set_message(format!("ok {} diverged {} error {}", c(0), c(1), c(2)));
            }
        } else if self.plain {
            let mut last = self.last_line.lock().unwrap();
            if last.elapsed() >= Duration::from_secs(10) || done == self.total {
                *last = Instant::now();
                let rate = done as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
                let eta = (self.total - done) as f64 / rate.max(1e-9);
                eprintln!(
                    "{done}/{} cases, {rate:.0} cases/s, ETA {}, ok {} diverged {} error {}",
                    self.total,
                    human(eta),
                    c(0),
                    c(1),
                    c(2)
                );
            }
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
