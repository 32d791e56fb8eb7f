//! The supply grid of an adaptive band search (issue 23's `[search]`): per
//! cell, the passing band of one supply parameter found by bisection rather
//! than read off a grid. This module is the plan alone (which supply values
//! a search evaluates, and their deterministic positions); `run/search.rs`
//! drives it round by round, and a study file asks for it with `[search]`
//! (docs/paper.md, "Band search").
//!
//! Every value a search can evaluate lies on one fine grid per cell: `P =
//! (initial − 1)·2^levels + 1` points spread evenly over `[min, max]` (in
//! log space for a log scale). The coarse round takes every `2^levels`-th
//! point (`initial` of them); each later round takes the midpoint of every
//! pair of neighbouring evaluated points whose outcomes differ, until the
//! pair is adjacent on the fine grid. `levels` is the smallest number of
//! halvings that brings a bracket within the tolerance. A point's index on
//! the fine grid is its identity: case id = cell · P + index, whatever the
//! round, thread count or shard that evaluates it.
//!
//! A band narrower than the coarse spacing that falls between two coarse
//! points with the same outcome is not seen: bisection only refines where
//! the outcome changes. A larger `initial` is the remedy.

use crate::names::shown;

/// One cell's fine grid of supply values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupplyGrid {
    pub min: f64,
    pub max: f64,
    /// Points evenly spaced in ln(supply) rather than in supply.
    pub log: bool,
    /// Points of the coarse round, ≥ 2.
    pub initial: u64,
    /// Halvings of the coarse spacing that meet the tolerance.
    pub levels: u32,
}

/// Why a supply grid cannot be made (the message says what would be right).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct GridError(pub String);

/// Most halvings taken: 2^40 fine points per coarse interval is far below
/// any tolerance a double resolves, and keeps case ids within u64.
pub const MAX_LEVELS: u32 = 40;

/// Most coarse points per cell: a cell's points are held in memory while it
/// is searched, and a band search needs a handful (the default is 16).
pub const MAX_INITIAL: u64 = 1_000_000;

impl SupplyGrid {
    /// The grid for `[min, max]` with `initial` coarse points, fine enough
    /// that neighbouring fine points are within `tolerance`: relative
    /// (`b / a ≤ 1 + tolerance`) on a log scale, absolute (`b − a ≤
    /// tolerance`) on a linear one.
    pub fn new(
        min: f64,
        max: f64,
        log: bool,
        initial: u64,
        tolerance: f64,
    ) -> Result<Self, GridError> {
        let err = |m: String| Err(GridError(m));
        if !(min.is_finite() && max.is_finite() && min < max) {
            return err(format!(
                "the range min = {}, max = {} must be finite with min < max",
                shown(min),
                shown(max)
            ));
        }
        if log && min <= 0.0 {
            return err(format!(
                "a log scale needs a positive range: min = {}; give min > 0 or scale = \"linear\"",
                shown(min)
            ));
        }
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return err(format!(
                "tolerance = {}: give a positive number (relative on a log scale, e.g. 0.01; in the supply's unit on a linear one)",
                shown(tolerance)
            ));
        }
        if initial < 2 {
            return err(format!(
                "initial = {initial}: the coarse round needs at least 2 points"
            ));
        }
        if initial > MAX_INITIAL {
            return err(format!(
                "initial = {initial}: at most {MAX_INITIAL} coarse points per cell (they are held in memory); a band needs a handful, and bisection refines where the outcome changes"
            ));
        }
        // The coarse spacing, in the scale's own measure, against the
        // tolerance's.
        let (span, step) = if log {
            ((max / min).ln(), tolerance.ln_1p())
        } else {
            (max - min, tolerance)
        };
        let coarse = span / (initial - 1) as f64;
        let mut levels = 0;
        while coarse / 2f64.powi(levels as i32) > step {
            levels += 1;
            if levels > MAX_LEVELS {
                return err(format!(
                    "tolerance = {} needs more than {MAX_LEVELS} halvings of the coarse spacing: give a larger tolerance or more initial points",
                    shown(tolerance)
                ));
            }
        }
        let grid = SupplyGrid {
            min,
            max,
            log,
            initial,
            levels,
        };
        grid.points()
            .ok_or_else(|| GridError(format!("initial = {initial} is too many points")))?;
        Ok(grid)
    }

    /// Points on the fine grid, `(initial − 1)·2^levels + 1` (`None` past u64).
    pub fn points(&self) -> Option<u64> {
        (self.initial - 1)
            .checked_mul(1u64 << self.levels)?
            .checked_add(1)
    }

    /// The supply value of fine point `j` (0 is `min`, the last is `max`
    /// exactly).
    pub fn value(&self, j: u64) -> f64 {
        let last = self.points().expect("checked when built") - 1;
        if j >= last {
            return self.max;
        }
        let u = j as f64 / last as f64;
        if self.log {
            (self.min.ln() + u * (self.max / self.min).ln()).exp()
        } else {
            self.min + u * (self.max - self.min)
        }
    }

    /// The coarse round's points, ascending.
    pub fn coarse(&self) -> Vec<u64> {
        (0..self.initial).map(|k| k << self.levels).collect()
    }

    /// Most rounds after the coarse one: one per halving.
    pub fn rounds(&self) -> u32 {
        self.levels
    }

    /// The next round's points for one cell: `evaluated` holds every point
    /// evaluated so far with its outcome (any order); each pair of
    /// neighbours whose outcomes differ and that are not adjacent on the
    /// fine grid gets its midpoint. Empty when every edge is bracketed to the
    /// tolerance. Ascending, each once.
    pub fn refine<O: PartialEq>(&self, evaluated: &[(u64, O)]) -> Vec<u64> {
        let mut sorted: Vec<&(u64, O)> = evaluated.iter().collect();
        sorted.sort_by_key(|(j, _)| *j);
        let mut next = Vec::new();
        for pair in sorted.windows(2) {
            let ((a, oa), (b, ob)) = (pair[0], pair[1]);
            if oa != ob && b - a > 1 {
                // Neighbours are always an even number of fine steps apart
                // until adjacent: the coarse spacing is 2^levels.
                next.push(a + (b - a) / 2);
            }
        }
        next.dedup();
        next
    }

    /// The most cases one cell's search can take: the coarse round, then at
    /// most one point per transition per round (`transitions` = outcome
    /// changes along the supply, 2 for a band inside the range).
    pub fn max_cases(&self, transitions: u64) -> u64 {
        self.initial + u64::from(self.levels) * transitions
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs a whole search of one cell against `outcome(supply)`: the points
    /// evaluated, by round.
    fn search<O: PartialEq + Copy>(g: &SupplyGrid, outcome: impl Fn(f64) -> O) -> Vec<Vec<u64>> {
        let mut evaluated: Vec<(u64, O)> = Vec::new();
        let mut rounds = vec![g.coarse()];
        loop {
            let round = rounds.last().unwrap();
            evaluated.extend(round.iter().map(|&j| (j, outcome(g.value(j)))));
            let next = g.refine(&evaluated);
            if next.is_empty() {
                return rounds;
            }
            assert!(
                rounds.len() <= g.rounds() as usize,
                "at most one round per halving"
            );
            rounds.push(next);
        }
    }

    #[test]
    fn a_band_is_bracketed_to_the_tolerance_in_a_handful_of_cases() {
        let g = SupplyGrid::new(0.2, 2000.0, true, 16, 0.01).unwrap();
        // Coarse ratio (10^4)^(1/15) = 1.85; halvings until ≤ 1.01: 6.
        assert_eq!(g.levels, 6);
        assert_eq!(g.points(), Some(15 * 64 + 1));
        assert_eq!((g.value(0), g.value(15 * 64)), (0.2, 2000.0));
        // Passes between 3.7 and 410 (the edges are not grid points).
        let pass = |s: f64| (3.7..=410.0).contains(&s);
        let rounds = search(&g, pass);
        let all: Vec<u64> = rounds.iter().flatten().copied().collect();
        assert_eq!(
            all.len() as u64,
            16 + 6 * 2,
            "two edges, one point each per round"
        );
        assert!(all.len() as u64 <= g.max_cases(2));
        // Each edge's bracket: adjacent fine points with different outcomes,
        // within 1 % of each other.
        let mut seen: Vec<(u64, bool)> = all.iter().map(|&j| (j, pass(g.value(j)))).collect();
        seen.sort();
        let edges: Vec<(f64, f64)> = seen
            .windows(2)
            .filter(|w| w[0].1 != w[1].1)
            .map(|w| (g.value(w[0].0), g.value(w[1].0)))
            .collect();
        assert_eq!(edges.len(), 2);
        for (a, b) in &edges {
            assert!(b / a <= 1.01 + 1e-12, "bracket {a}..{b}");
        }
        assert!(edges[0].0 < 3.7 && 3.7 <= edges[0].1);
        assert!(edges[1].0 <= 410.0 && 410.0 < edges[1].1);
        // The points are positions, not values: the same search again gives
        // the same ids.
        assert_eq!(search(&g, pass), rounds);
    }

    #[test]
    fn censored_bands_no_pass_and_reason_changes() {
        let g = SupplyGrid::new(1.0, 100.0, false, 11, 0.5).unwrap();
        // Coarse step 9.9; halvings until ≤ 0.5: 5 (0.309).
        assert_eq!(g.levels, 5);
        // Censored at the top: one edge, bisected.
        let rounds = search(&g, |s| s >= 42.0);
        assert_eq!(rounds.len(), 6);
        assert!(rounds[1..].iter().all(|r| r.len() == 1));
        // Nothing passes, one reason throughout: the coarse round only.
        assert_eq!(search(&g, |_| "saturation").len(), 1);
        // A change of failure reason is an edge too: saturation below 30,
        // metric above.
        let rounds = search(&g, |s| if s < 30.0 { "saturation" } else { "metric" });
        assert_eq!(rounds.len(), 6);
    }

    #[test]
    fn bad_ranges_and_tolerances_are_refused_with_what_would_be_right() {
        let e = SupplyGrid::new(0.0, 10.0, true, 16, 0.01).unwrap_err();
        assert!(e.0.contains("log scale needs a positive range"), "{e}");
        let e = SupplyGrid::new(1.0, 10.0, true, 16, 0.0).unwrap_err();
        assert!(e.0.contains("positive number"), "{e}");
        assert!(SupplyGrid::new(10.0, 1.0, false, 16, 0.1).is_err());
        assert!(SupplyGrid::new(1.0, 10.0, false, 1, 0.1).is_err());
        let e = SupplyGrid::new(1.0, 10.0, true, 2, 1e-300).unwrap_err();
        assert!(e.0.contains("halvings"), "{e}");
        // A coarse grid already finer than the tolerance needs no halving.
        assert_eq!(SupplyGrid::new(1.0, 2.0, false, 11, 0.5).unwrap().levels, 0);
        let e = SupplyGrid::new(1.0, 10.0, true, MAX_INITIAL + 1, 0.01).unwrap_err();
        assert!(e.0.contains("at most 1000000 coarse points"), "{e}");
        // Numbers as written, not in 309 digits.
        let e = SupplyGrid::new(1e308, -1e308, false, 16, 0.1).unwrap_err();
        assert!(e.0.contains("min = 1e308, max = -1e308"), "{e}");
        let e = SupplyGrid::new(1.0, 10.0, true, 2, 1e-300).unwrap_err();
        assert!(e.0.contains("tolerance = 1e-300 needs"), "{e}");
    }
}
