//! Where the loop finds period k's control law: one whole designed
//! [`Schedule`], or the windows of a long case designed as the loop reaches them.

use crate::design::schedule::{design, DesignError, DesignWorkspace, Schedule};
use crate::model::case::CaseModel;

/// Periods per window of a long case.
const WINDOW_PERIODS: usize = 1024;

/// Where the simulation finds period k's control law.
pub(super) trait Periods {
    /// The schedule holding period `k` (the case's index).
    fn at(&mut self, k: usize) -> Result<&Schedule, DesignError>;
}

/// A whole designed schedule (shared, usually from the cache).
pub(super) struct Whole<'a>(pub(super) &'a Schedule);

impl Periods for Whole<'_> {
    #[inline(always)]
    fn at(&mut self, _k: usize) -> Result<&Schedule, DesignError> {
        Ok(self.0)
    }
}

/// Windows of a long case's schedule, designed as the simulation reaches
/// them; tracks the largest RK4 growth for `prediction_amplification`.
pub(super) struct Windows<'a> {
    case: &'a CaseModel,
    design: &'a mut DesignWorkspace,
    window: Schedule,
    designed: bool,
    growth: f64,
}

impl<'a> Windows<'a> {
    /// No window designed yet.
    pub(super) fn new(case: &'a CaseModel, design: &'a mut DesignWorkspace) -> Self {
        Windows {
            case,
            design,
            window: Schedule::window(case, 0, WINDOW_PERIODS.min(case.periods)),
            designed: false,
            growth: 0.0,
        }
    }

    /// The case's `prediction_amplification` over the windows designed so
    /// far (all of them once the loop has run): the largest RK4 growth to
    /// the power of the prediction steps; `None` without RK4 prediction.
    pub(super) fn amplification(&self) -> Option<f64> {
        (self.case.predicts_with_rk4() && self.case.periods >= 2).then_some(self.growth)
    }
}

impl Periods for Windows<'_> {
    fn at(&mut self, k: usize) -> Result<&Schedule, DesignError> {
        if !self.designed || !self.window.holds(k) {
            let first = k / WINDOW_PERIODS * WINDOW_PERIODS;
            let len = WINDOW_PERIODS.min(self.case.periods - first);
            self.window.move_to(first, len);
            design(self.case, self.design, &mut self.window)?;
            self.designed = true;
            if self.case.predicts_with_rk4() {
                let g = self.window.largest_prediction_growth(
                    self.case.control.prediction_step,
                    self.case.prediction_steps,
                    self.case.periods - 1,
                );
                self.growth = if g.is_nan() || self.growth.is_nan() {
                    f64::NAN
                } else {
                    self.growth.max(g)
                };
            }
        }
        Ok(&self.window)
    }
}
