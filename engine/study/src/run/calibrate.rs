//! The run's estimate: windows of cases timed on every worker of the run's
//! pool at once, so that the time per case already holds how much of the
//! processor the process gets (a machine shared with another busy process
//! gives the workers less than a core each; timed one at a time on an idle
//! worker, a run on a shared 2-core VM took 2.6–3.6× its estimate).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Barrier;
use std::time::Instant;

use armsweep_core::ScheduleCache;

use super::{chunk_size, Cases};
use crate::exec::{time_block, Workspaces, BLOCK_CASES};
use crate::file::Study;

/// What a calibration measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Expected wall time per case [s] with every worker running at once:
    /// one over the sum of the workers' rates [cases/s], each timed while
    /// all of them ran.
    pub per_case: f64,
    /// Its relative standard error (0.3 = ±30 %), from the spread of the
    /// windows' times.
    pub relative: f64,
    /// The workers timed at once.
    pub threads: usize,
    /// The processor the workers got while they were timed [cores]: their
    /// CPU time over the wall time (`None` where the system does not say).
    pub cores: Option<f64>,
}

/// Windows of consecutive cases timed for the estimate, and their length:
/// one block of the run (64 cases), so that lane batching and the block's
/// shared work count as in the run (windows of one batch of 8 cost 1.8× the
/// run per case, and the estimate came out about twice the run). A small
/// study gets shorter windows: the calibration (warm-ups included) runs at
/// most an eighth of the pending cases, whose results it discards.
const CALIBRATION_WINDOWS: u64 = 4;
const WINDOW_CASES: u64 = BLOCK_CASES as u64;
const MIN_WINDOW_CASES: u64 = 8;

/// The least time the windows are timed for [s]: a processor shared with
/// another busy process is handed out in slices of a few milliseconds, and
/// four windows of a short study's cases took about 10 ms in all (the
/// workers' share of the processor came out anywhere between nothing and
/// all of it). A quarter of a second is 1 % of a run of 25 s; a study whose
/// eighth takes less stops at its eighth.
const MIN_CALIBRATION_SECONDS: f64 = 0.25;

/// The pending chunk (its index in the pending list of `len`) window `s`
/// is drawn from: the first `windows` evenly across the list, the later
/// ones (a calibration made longer by [`MIN_CALIBRATION_SECONDS`]) at
/// golden-ratio steps, which stay spread evenly however many there are.
fn window_chunk(s: u64, windows: u64, len: u64) -> u64 {
    if s < windows {
        s * len / windows
    } else {
        (((s as f64 * 0.618_033_988_749_895).fract() * len as f64) as u64).min(len - 1)
    }
}

/// One worker's timed windows: the time per case of each [s], and the wall
/// and CPU time of all of them together [s].
#[derive(Clone, Debug, PartialEq)]
pub(super) struct WorkerTiming {
    pub per_case: Vec<f64>,
    pub wall: f64,
    pub cpu: Option<f64>,
}

/// The estimate from the workers' timings, all taken at once: each window's
/// time per case was measured while every worker ran, so a worker that got
/// half a core shows twice the time, and the pool's wall time per case is
/// one over the sum of the workers' rates.
pub(super) fn combine(workers: &[WorkerTiming]) -> Estimate {
    let times: Vec<f64> = workers
        .iter()
        .flat_map(|w| w.per_case.iter().copied())
        .collect();
    let count = times.len().max(1) as f64;
    let mean = times.iter().sum::<f64>() / count;
    let var = times.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (count - 1.0).max(1.0);
    let relative = if mean > 0.0 {
        var.sqrt() / count.sqrt() / mean
    } else {
        0.0
    };
    let cores = workers
        .iter()
        .map(|w| w.cpu.filter(|_| w.wall > 0.0).map(|c| c / w.wall))
        .sum::<Option<f64>>();
    // The pool's throughput is the sum of its workers' [cases/s]: a worker
    // that got less of the processor (and so timed fewer windows) counts as
    // much as the others.
    let throughput: f64 = workers
        .iter()
        .filter(|w| !w.per_case.is_empty())
        .map(|w| w.per_case.len() as f64 / w.per_case.iter().sum::<f64>())
        .sum();
    Estimate {
        per_case: if throughput > 0.0 {
            1.0 / throughput
        } else {
            mean
        },
        relative,
        threads: workers.len(),
        cores,
    }
}

impl Estimate {
    /// The expected wall time of `cases` cases on the workers timed [s]:
    /// no division by the thread count, which [`Estimate::per_case`]
    /// already holds as the workers got it.
    pub fn seconds(&self, cases: u64) -> f64 {
        self.per_case * cases as f64
    }
}

/// The CPU time this thread has used [s], where the system says.
fn thread_cpu_seconds() -> Option<f64> {
    #[cfg(unix)]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is a valid timespec for the call to fill.
        let ok = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0;
        ok.then_some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// Times windows of up to 64 consecutive cases on every worker of `pool` at
/// once (on this thread alone without one): at least 4 windows in all and
/// at least one on each worker, more until a quarter of a second has been
/// timed ([`MIN_CALIBRATION_SECONDS`]), drawn evenly across the pending chunks (a
/// study's first cases are its first grid values, often much cheaper or
/// dearer than the rest), each run as the run runs a block (batched in lanes
/// where the cases share a shape) and timed, a long case over its first
/// periods only ([`time_block`]: the calibration takes a bounded time however
/// long the cases are). A worker done with its windows keeps running cases
/// untimed until the last one is done, so that no window is timed with fewer
/// workers running than the run has. The results are discarded and the
/// cases run again in order (their designs stay in `cache`).
pub(super) fn calibrate(
    study: &Study,
    cases: Cases,
    pending: &[u64],
    chunk: u64,
    cache: &ScheduleCache,
    pool: Option<&rayon::ThreadPool>,
) -> Estimate {
    let total = cases.len();
    let pending_cases: u64 = pending.iter().map(|k| (total - k * chunk).min(chunk)).sum();
    let threads = pool.map_or(1, |p| p.current_num_threads().max(1)) as u64;
    let per_worker = CALIBRATION_WINDOWS.div_ceil(threads);
    let windows = per_worker * threads;
    // The warm-ups (one a worker) and the windows: at most an eighth of the
    // pending cases.
    let window_cases =
        (pending_cases / 8 / (windows + threads)).clamp(MIN_WINDOW_CASES, WINDOW_CASES);
    // Each worker's share of an eighth of the pending cases.
    let budget = pending_cases / 8 / threads;
    let barrier = Barrier::new(threads as usize);
    let timing = AtomicUsize::new(threads as usize);
    let worker = |w: u64| -> WorkerTiming {
        let block = |first: u64, width: u64, ws: &mut Workspaces, cache: &ScheduleCache| {
            time_block(
                study,
                (first..first + width).map(|p| cases.id(p)),
                ws,
                cache,
            )
        };
        let mut ws = Workspaces::default();
        // A first, untimed block warms the workspaces and the code (its
        // designs go to a cache of their own, so the timed windows design
        // theirs as the run will): without it the first window cost several
        // times the others and the estimate came out about twice the run.
        let k = pending[(w * pending.len() as u64 / threads) as usize];
        let warm_first = k * chunk;
        let warm = window_cases.min(total - warm_first);
        block(warm_first, warm, &mut ws, &ScheduleCache::default());
        barrier.wait();
        let (t0, cpu0) = (Instant::now(), thread_cpu_seconds());
        let mut per_case = Vec::with_capacity(per_worker as usize);
        let mut used = 0;
        let mut j = 0;
        // At least `per_worker` windows, and more while the calibration is
        // shorter than MIN_CALIBRATION_SECONDS and within its share of an
        // eighth of the pending cases.
        while j < per_worker
            || (t0.elapsed().as_secs_f64() < MIN_CALIBRATION_SECONDS
                && used + window_cases <= budget)
        {
            let s = j * threads + w;
            let k = pending[window_chunk(s, windows, pending.len() as u64) as usize];
            let first = k * chunk;
            let len = (total - first).min(chunk);
            let width = window_cases.min(len);
            let start = first + (s * 7919 + 13) % (len - width + 1);
            per_case.push(block(start, width, &mut ws, cache) / width as f64);
            used += width;
            j += 1;
        }
        let wall = t0.elapsed().as_secs_f64();
        let cpu = thread_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
        timing.fetch_sub(1, Ordering::SeqCst);
        // Untimed cases, one at a time, until every worker's windows are timed.
        let scratch = ScheduleCache::default();
        let mut p = 0;
        while timing.load(Ordering::SeqCst) > 0 {
            time_block(
                study,
                std::iter::once(cases.id(warm_first + p)),
                &mut ws,
                &scratch,
            );
            p = (p + 1) % warm;
        }
        WorkerTiming {
            per_case,
            wall,
            cpu,
        }
    };
    let timings = match pool {
        Some(pool) => pool.broadcast(|ctx| worker(ctx.index() as u64)),
        None => vec![worker(0)],
    };
    combine(&timings)
}

/// The most cells of a search whose coarse round [`case_time`] draws from,
/// and the most chunks it lists.
const TIMED_CELLS: u64 = 4096;

/// The cases and chunks an estimate of the whole study draws from.
/// A search's cases are drawn from its coarse round, in at most
/// [`TIMED_CELLS`] cells spread evenly across the study (a raised
/// `max_cases` lets the whole round outgrow memory).
fn whole_study<R>(study: &Study, timed: impl FnOnce(Cases, &[u64], u64) -> R) -> R {
    let every = study.cells().div_ceil(TIMED_CELLS).max(1);
    let coarse: Vec<u64> = study.search_coarse_cases(|c| c % every == 0).collect();
    let cases = match study.search {
        Some(_) => Cases::List(&coarse),
        None => Cases::All(study.total().expect("a loaded study has a size")),
    };
    let chunk = chunk_size(cases.len());
    // The windows come from chunks spread evenly across the study: at most
    // TIMED_CELLS of them are listed (a sample of 10^18 has 10^13).
    let n = cases.len().div_ceil(chunk);
    let chunks: Vec<u64> = if n <= TIMED_CELLS {
        (0..n).collect()
    } else {
        (0..TIMED_CELLS).map(|i| i * n / TIMED_CELLS).collect()
    };
    timed(cases, &chunks, chunk)
}

/// The mean time of one of `study`'s cases on one thread of this machine
/// [s] and its relative standard error, from cases drawn evenly across the
/// whole study, timed on this thread alone (`armsweep slurm` sizes its
/// tasks with it: a task has its cores to itself).
pub fn case_time(study: &Study) -> (f64, f64) {
    let e = whole_study(study, |cases, chunks, chunk| {
        calibrate(study, cases, chunks, chunk, &ScheduleCache::default(), None)
    });
    (e.per_case, e.relative)
}

/// The wall time per case of `study` on `threads` threads of this machine
/// as it is loaded now, from cases drawn evenly across the whole study and
/// timed on all the threads at once (as [`super::run`] estimates before it
/// starts; `armsweep expand --count` says it).
pub fn estimate_time(study: &Study, threads: usize) -> Result<Estimate, super::RunError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| super::RunError::Threads { threads, source })?;
    Ok(whole_study(study, |cases, chunks, chunk| {
        calibrate(
            study,
            cases,
            chunks,
            chunk,
            &ScheduleCache::default(),
            Some(&pool),
        )
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timing(per_case: &[f64], wall: f64, cpu: f64) -> WorkerTiming {
        WorkerTiming {
            per_case: per_case.to_vec(),
            wall,
            cpu: Some(cpu),
        }
    }

    #[test]
    fn two_workers_with_a_core_each_halve_the_time_per_case() {
        let e = combine(&[
            timing(&[1e-3, 1e-3], 0.128, 0.128),
            timing(&[1e-3, 1e-3], 0.128, 0.128),
        ]);
        assert_eq!(e.threads, 2);
        assert!((e.per_case - 0.5e-3).abs() < 1e-12, "{e:?}");
        assert!((e.cores.unwrap() - 2.0).abs() < 1e-12, "{e:?}");
        assert_eq!(e.relative, 0.0);
        assert!((e.seconds(1000) - 0.5).abs() < 1e-9, "{e:?}");
    }

    /// Two workers sharing one core (another process holds the other): each
    /// case took twice as long while both ran, so the pool's time per case
    /// is a whole case's time, not half of it as dividing an idle worker's
    /// time by the thread count would say.
    #[test]
    fn workers_that_share_a_core_get_no_speed_up() {
        let e = combine(&[
            timing(&[2e-3, 2e-3], 0.256, 0.128),
            timing(&[2e-3, 2e-3], 0.256, 0.128),
        ]);
        assert!((e.per_case - 1e-3).abs() < 1e-12, "{e:?}");
        assert!((e.cores.unwrap() - 1.0).abs() < 1e-12, "{e:?}");
        assert!((e.seconds(1000) - 1.0).abs() < 1e-9, "{e:?}");
    }

    /// A worker that got a third of what the other got (and timed fewer
    /// windows) adds a third of its rate, not the mean of the windows.
    #[test]
    fn the_workers_rates_add_up() {
        let e = combine(&[
            timing(&[1e-3, 1e-3, 1e-3], 0.192, 0.192),
            timing(&[3e-3], 0.192, 0.064),
        ]);
        // 1000 + 333 cases/s.
        assert!((e.per_case - 0.75e-3).abs() < 1e-12, "{e:?}");
        assert!((e.cores.unwrap() - 4.0 / 3.0).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn later_windows_stay_among_the_pending_chunks() {
        let firsts: Vec<u64> = (0..4).map(|s| window_chunk(s, 4, 100)).collect();
        assert_eq!(firsts, [0, 25, 50, 75]);
        let later: std::collections::BTreeSet<u64> =
            (4..400).map(|s| window_chunk(s, 4, 100)).collect();
        assert!(later.iter().all(|k| *k < 100));
        // Spread across the list: every tenth of it is drawn from.
        assert_eq!(
            later
                .iter()
                .map(|k| k / 10)
                .collect::<std::collections::BTreeSet<_>>()
                .len(),
            10
        );
        assert_eq!(window_chunk(9, 4, 1), 0);
    }

    #[test]
    fn the_spread_of_the_windows_is_the_uncertainty() {
        let e = combine(&[timing(&[1.0, 3.0], 4.0, 4.0)]);
        // mean 2, sample standard deviation √2, standard error 1: 50 %.
        assert!((e.per_case - 2.0).abs() < 1e-12);
        assert!((e.relative - 0.5).abs() < 1e-12, "{e:?}");
        let unknown = combine(&[WorkerTiming {
            per_case: vec![1.0],
            wall: 1.0,
            cpu: None,
        }]);
        assert_eq!(unknown.cores, None);
    }

    /// The calibration times windows on every worker of the pool, each
    /// timed while the others ran (a pool of 3 yields 3 workers' timings
    /// and at least 4 windows, the same number on each).
    #[test]
    fn every_worker_of_the_pool_is_timed() {
        let study = crate::file::parse(
            std::path::Path::new("t.toml"),
            "[study]\nname = \"t\"\n[base]\nduration = 0.05\n[grid]\npayload_error = { start = 0.0, stop = 0.2, num = 400 }\n",
        )
        .unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let e = whole_study(&study, |cases, chunks, chunk| {
            calibrate(
                &study,
                cases,
                chunks,
                chunk,
                &ScheduleCache::default(),
                Some(&pool),
            )
        });
        assert_eq!(e.threads, 3);
        assert!(e.per_case > 0.0 && e.per_case.is_finite(), "{e:?}");
        let alone = case_time(&study);
        assert!(alone.0 > 0.0 && alone.0.is_finite());
    }
}
