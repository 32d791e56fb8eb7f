//! Timing cases for an estimate without running them whole: a case longer
//! than [`TIMED_WORK_STEPS`] is timed over its first periods only and its
//! time scaled by its whole work, so that an estimate (`run`'s calibration,
//! `expand --count`, `slurm`) costs a bounded time however long the cases are.

use std::time::Instant;

use armsweep_core::{CaseModel, ScheduleCache};

use super::{execute, execute_many, resolve_case, Workspaces};
use crate::file::Study;

/// The most work one timed case does [steps of [`CaseModel::work_steps`]]:
/// about 2 ms for planar2r at 0.2 µs a step, more than a default case
/// (t_f = π s at T1 = 1 ms is about 3,800 steps), which is timed whole.
pub const TIMED_WORK_STEPS: u64 = 10_000;

/// `case` cut to its first periods so that it does at most
/// [`TIMED_WORK_STEPS`] (at least one period), with the work of the whole
/// case; `None` when it is short enough to time whole.
fn cut(case: &CaseModel) -> Option<(CaseModel, u64)> {
    let whole = case.work_steps();
    if whole <= TIMED_WORK_STEPS || case.periods <= 1 {
        return None;
    }
    let per_period = whole.div_ceil(case.periods as u64).max(1);
    let periods = (TIMED_WORK_STEPS / per_period).clamp(1, case.periods as u64) as usize;
    let mut short = case.clone();
    short.periods = periods;
    Some((short, whole))
}

/// The wall time [s] cases `ids` of `study` take when run as
/// [`super::run_block`] runs them, on one thread: the short cases are run
/// as the block runs them (resolved, designed through `cache`, batched in
/// lanes), and each long one ([`cut`]) over its first periods, the time
/// scaled by its whole work over the work timed. Long cases run alone as
/// the run runs them (they are designed window by window there), short cut
/// ones batched; their designs go to a cache of their own, not to `cache`,
/// which the run's cases would not find them in. The outcomes are discarded.
pub fn time_block(
    study: &Study,
    ids: impl Iterator<Item = u64>,
    ws: &mut Workspaces,
    cache: &ScheduleCache,
) -> f64 {
    let start = Instant::now();
    let mut whole: Vec<CaseModel> = Vec::new();
    // Cut cases: (the case cut, the whole case's work, whether it is long).
    let mut cuts: Vec<(CaseModel, u64, bool)> = Vec::new();
    for id in ids {
        if let Some((_, Ok(case))) = resolve_case(study, id) {
            match cut(&case) {
                None => whole.push(case),
                Some((short, work)) => {
                    cuts.push((short, work, case.periods > armsweep_core::LONG_CASE_PERIODS))
                }
            }
        }
    }
    execute_many(&whole.iter().collect::<Vec<_>>(), ws, cache);
    let mut seconds = start.elapsed().as_secs_f64();
    let scratch = ScheduleCache::default();
    let scaled = |t0: Instant, cases: &[&(CaseModel, u64, bool)]| {
        let timed: u64 = cases.iter().map(|(c, _, _)| c.work_steps()).sum();
        let work: u64 = cases.iter().map(|(_, w, _)| *w).sum();
        t0.elapsed().as_secs_f64() * work as f64 / timed.max(1) as f64
    };
    let (long, short): (Vec<_>, Vec<_>) = cuts.iter().partition(|(_, _, long)| *long);
    if !short.is_empty() {
        let t0 = Instant::now();
        let refs: Vec<&CaseModel> = short.iter().map(|(c, _, _)| c).collect();
        execute_many(&refs, ws, &scratch);
        seconds += scaled(t0, &short);
    }
    if !long.is_empty() {
        let t0 = Instant::now();
        for (c, _, _) in &long {
            execute(c, ws, &scratch);
        }
        seconds += scaled(t0, &long);
    }
    seconds
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case_of(sets: &[&str]) -> CaseModel {
        let mut settings = crate::params::Settings::new();
        for s in sets {
            let (spec, v) = crate::params::parse_assignment(s).unwrap();
            settings.insert(spec.name, v);
        }
        crate::params::resolve(&settings).unwrap().case
    }

    #[test]
    fn a_default_case_is_timed_whole() {
        let c = case_of(&[]);
        assert!(c.work_steps() <= TIMED_WORK_STEPS);
        assert!(cut(&c).is_none());
    }

    #[test]
    fn a_long_case_is_cut_to_the_bound_and_keeps_its_whole_work() {
        let c = case_of(&["duration=20000", "integration.max_steps=1000000000"]);
        let (short, whole) = cut(&c).expect("cut");
        assert_eq!(whole, c.work_steps());
        assert!(
            short.work_steps() <= TIMED_WORK_STEPS,
            "{}",
            short.work_steps()
        );
        assert!(short.periods >= 1 && short.periods < c.periods);
        // Everything but the length is the case's own.
        assert_eq!(
            CaseModel {
                periods: c.periods,
                ..short
            },
            c
        );
    }

    #[test]
    fn a_case_of_one_long_period_runs_that_period() {
        let c = case_of(&[
            "duration=1",
            "control.period=1",
            "control.prediction_step=1",
            "integration.step=0.00001",
        ]);
        assert!(c.work_steps() > TIMED_WORK_STEPS && c.periods == 1);
        assert!(cut(&c).is_none(), "nothing shorter than one period");
    }
}
