//! How `armsweep run` shows a study's progress: a bar on a terminal, a plain
//! line every 10 s on a pipe, or nothing with `--quiet`.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use armsweep_study::{Progress, RunPlan, StatusCounts};

pub struct Shown {
    quiet: bool,
    bar: Mutex<Option<indicatif::ProgressBar>>,
    plain: bool,
    total: Mutex<u64>,
    start: Instant,
    last_line: Mutex<Instant>,
}

impl Shown {
    pub fn new(quiet: bool) -> Self {
        Shown {
            quiet,
            bar: Mutex::new(None),
            plain: !quiet && !std::io::stderr().is_terminal(),
            total: Mutex::new(0),
            start: Instant::now(),
            last_line: Mutex::new(Instant::now()),
        }
    }
}

impl Progress for Shown {
    fn start(&self, plan: &RunPlan) {
        *self.total.lock().unwrap() = plan.pending;
        if self.quiet {
            return;
        }
        if plan.parts_done > 0 {
            eprintln!(
                "resuming: {} of {} cases already done ({} parts), {} to run",
                plan.total - plan.pending,
                plan.total,
                plan.parts_done,
                plan.pending
            );
        }
        let what = match plan.search_round {
            None => format!("study `{}`", plan.study_name),
            Some(0) => format!(
                "study `{}`, search round 0 (coarse points)",
                plan.study_name
            ),
            Some(r) => format!("search round {r} (bisection)"),
        };
        eprintln!(
            "{what}: {} cases, {} to run on {} thread{}{}",
            plan.total,
            plan.pending,
            plan.threads,
            if plan.threads == 1 { "" } else { "s" },
            plan.estimate_seconds
                .map(|s| format!(
                    ", {}",
                    estimate_text(
                        "",
                        s,
                        plan.estimate_uncertainty.unwrap_or(0.0),
                        plan.estimate_cores
                    )
                ))
                .unwrap_or_default()
        );
        if std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(plan.pending);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} cases  {per_sec}  ETA {eta}  {msg}",
                )
                .expect("a valid template"),
            );
            *self.bar.lock().unwrap() = Some(b);
        }
    }

    fn case_done(&self, done: u64, c: StatusCounts) {
        if let Some(b) = self.bar.lock().unwrap().as_ref() {
            b.set_position(done);
            if done.is_multiple_of(64) {
                b.set_message(format!(
                    "ok {} diverged {} error {}",
                    c.ok, c.diverged, c.error
                ));
            }
        } else if self.plain {
            let total = *self.total.lock().unwrap();
            let mut last = self.last_line.lock().unwrap();
            if last.elapsed() >= Duration::from_secs(10) || done == total {
                *last = Instant::now();
                let rate = done as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
                let eta = total.saturating_sub(done) as f64 / rate.max(1e-9);
                eprintln!(
                    "{done}/{total} cases, {rate:.0} cases/s, ETA {}, ok {} diverged {} error {}",
                    human_duration(eta),
                    c.ok,
                    c.diverged,
                    c.error
                );
            }
        }
    }

    fn finish(&self) {
        if let Some(b) = self.bar.lock().unwrap().as_ref() {
            b.finish_and_clear();
        }
    }
}

/// The least uncertainty an estimate is shown with [%]: the error measured
/// against whole runs on a shared 2-core VM, with and without another
/// process holding a core, was 31–58 % low (the writer's share of the
/// processor is not timed; docs/performance.md, "The run's estimate").
pub(crate) const MIN_UNCERTAINTY_PERCENT: f64 = 60.0;

/// An estimate as the CLI says it, with what it assumes: `estimated 25.1 s
/// ± 60 % (if the threads keep the 1.9 cores they got while calibrating)`.
/// `qualifier` ("at most") goes before the duration.
pub(crate) fn estimate_text(
    qualifier: &str,
    seconds: f64,
    relative: f64,
    cores: Option<f64>,
) -> String {
    format!(
        "estimated {qualifier}{}{} ± {:.0} % ({})",
        if qualifier.is_empty() { "" } else { " " },
        human_duration(seconds),
        (100.0 * relative).max(MIN_UNCERTAINTY_PERCENT),
        match cores {
            Some(c) => format!("if the threads keep the {c:.1} cores they got while calibrating"),
            None => "if the machine stays as busy as while calibrating".into(),
        }
    )
}

/// A duration [s] for people: `12.3 s`, `4.5 min`, `2.0 h`, `3.1 days`
/// (`unknown` for a figure that is not a finite, non-negative number).
pub(crate) fn human_duration(seconds: f64) -> String {
    if !seconds.is_finite() || seconds < 0.0 {
        "unknown".into()
    } else if seconds >= 2.0 * 86_400.0 {
        format!("{:.1} days", seconds / 86_400.0)
    } else if seconds < 90.0 {
        format!("{seconds:.1} s")
    } else if seconds < 5400.0 {
        format!("{:.1} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::{estimate_text, human_duration};

    #[test]
    fn an_estimate_says_what_it_assumes() {
        assert_eq!(
            estimate_text("", 25.14, 0.01, Some(1.27)),
            "estimated 25.1 s ± 60 % (if the threads keep the 1.3 cores they got while calibrating)"
        );
        assert_eq!(
            estimate_text("at most", 270.0, 0.7, None),
            "estimated at most 4.5 min ± 70 % (if the machine stays as busy as while calibrating)"
        );
    }

    #[test]
    fn durations_read_as_people_say_them() {
        assert_eq!(human_duration(12.34), "12.3 s");
        assert_eq!(human_duration(270.0), "4.5 min");
        assert_eq!(human_duration(7200.0), "2.0 h");
        assert_eq!(human_duration(3.1 * 86_400.0), "3.1 days");
        assert_eq!(human_duration(f64::NAN), "unknown");
        assert_eq!(human_duration(-1.0), "unknown");
    }
}
