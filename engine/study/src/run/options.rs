//! What a run is asked to do, what it tells its observer, and what it did.

use std::path::PathBuf;
use std::time::Duration;

use crate::results::Shard;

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
    /// Expected wall time of the pending cases [s], from the calibration:
    /// windows of cases timed on every worker of the run's pool at once, so
    /// it assumes the workers keep getting the processor they got then
    /// ([`RunPlan::estimate_cores`]).
    pub estimate_seconds: Option<f64>,
    /// The estimate's relative standard error (0.3 = ±30 %), from the spread
    /// of the calibration's case times. It leaves out the writer's share of
    /// the processor, which schedules a sweep shares, and a machine whose
    /// load changes after the calibration, so the CLI shows at least the
    /// error measured against whole runs (docs/performance.md).
    pub estimate_uncertainty: Option<f64>,
    /// The processor the workers got while calibrating [cores] (their CPU
    /// time over the wall time; `None` where the system does not say).
    pub estimate_cores: Option<f64>,
    /// The `[search]` round these cases are (0 the coarse one); `None`
    /// outside a search. A search starts once per round it runs.
    pub search_round: Option<u32>,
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
