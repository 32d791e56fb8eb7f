//! The thermal check's duty cycle (`trajectory.cycle_time`): the rms
//! armature current over one whole cycle, the time after the simulated end
//! spent holding the final pose at the final current (docs/model.md
//! section 9, "Armature current").

use armsweep_core::{CaseOutcome, Status};

use crate::params::{simulated_time, Value};

/// A case's simulated time t_sim and its cycle [s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleTimes {
    pub simulated: f64,
    pub cycle: f64,
}

impl CycleTimes {
    /// From a case's resolved values (`duration`, `control.period`,
    /// `trajectory.cycle_time`, as `get` gives them); `None` when one is
    /// missing (a case that did not resolve).
    pub fn of<'v>(get: impl Fn(&str) -> Option<&'v Value>) -> Option<CycleTimes> {
        let num = |k: &str| match get(k) {
            Some(Value::Float(x)) => Some(*x),
            _ => None,
        };
        Some(CycleTimes {
            simulated: simulated_time(num("duration")?, num("control.period")?),
            cycle: num("trajectory.cycle_time")?,
        })
    }

    /// Whether the cycle is longer than t_sim beyond 1e-9 (relative): a
    /// hold after the simulated end. The default cycle, t_sim, has none.
    pub fn holds(&self) -> bool {
        self.cycle - self.simulated > 1e-9 * self.simulated
    }

    /// From a resolved value list.
    pub fn of_values(values: &[(&'static str, Value)]) -> Option<CycleTimes> {
        CycleTimes::of(|k| values.iter().find(|(n, _)| *n == k).map(|(_, v)| v))
    }
}

/// The rms current over one cycle: `sqrt((rms_sim^2 t_sim + (cycle -
/// t_sim) i_final^2) / cycle)`. A cycle within 1e-9 (relative) of t_sim,
/// the default, has no hold: `rms_sim` itself, bit for bit.
pub fn cycle_rms(rms_sim: f64, final_current: f64, t: CycleTimes) -> f64 {
    if !t.holds() {
        return rms_sim;
    }
    let hold = t.cycle - t.simulated;
    ((rms_sim * rms_sim * t.simulated + hold * final_current * final_current) / t.cycle).sqrt()
}

/// Each joint's rms current over the cycle [A]: empty for ideal actuators
/// (no current), NaN per joint unless the case is ok or without `times`.
pub fn rms_current_cycle(o: &CaseOutcome, times: Option<CycleTimes>) -> Vec<f64> {
    o.rms_current
        .iter()
        .enumerate()
        .map(|(j, &rms)| match (times, o.final_current.get(j)) {
            (Some(t), Some(&last)) if o.status == Status::Ok => cycle_rms(rms, last, t),
            _ => f64::NAN,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hold_adds_the_final_current_for_the_rest_of_the_cycle() {
        let t = CycleTimes {
            simulated: 2.0,
            cycle: 8.0,
        };
        // (3^2 2 + 6 1^2) / 8 = 3.
        assert_eq!(cycle_rms(3.0, -1.0, t), 3f64.sqrt());
        // No hold: the simulated rms, whatever the final current.
        let same = CycleTimes {
            simulated: 1.5000000000000002,
            cycle: 1.5,
        };
        assert_eq!(cycle_rms(0.1 + 0.2, 7.0, same), 0.1 + 0.2);
        // A longer cycle at a zero final current lowers the rms by sqrt(t/cycle).
        assert_eq!(cycle_rms(2.0, 0.0, t), 1.0);
    }
}
