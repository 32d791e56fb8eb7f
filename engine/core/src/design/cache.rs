//! A shared cache of designed schedules (Φ, Γ, d, K along the trajectory).
//!
//! A schedule depends only on the controller's model, the trajectory, the
//! period and weights, and the number of periods — never on the plant. Cases
//! that differ only plant-side (payload error, inductance, plant-side
//! overrides, delay and RK4 prediction step) therefore share one design.
//! Schedules for the linear prediction method keep Φ, Γ, d as well and are
//! keyed apart.
//!
//! The key is the exact bit pattern of every input the design reads, so a
//! cached schedule is bit-identical to a fresh one. Memory is bounded: when a
//! new schedule would exceed the budget the cache is emptied (cheap, and it
//! changes no result).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use crate::design::batch::{design_batch, DesignBatchWorkspace};
use crate::design::schedule::{design, DesignError, DesignWorkspace, Schedule};
use crate::model::case::CaseModel;
use crate::model::dyn_model::Actuation;
use crate::num::LANES;

/// The exact inputs of a design, as bits.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ScheduleKey(Vec<u64>);

impl ScheduleKey {
    pub fn of(case: &CaseModel) -> Self {
        let mut k: Vec<u64> = Vec::with_capacity(64);
        let mut f = |x: f64| k.push(x.to_bits());
        let c = &case.controller;
        for (j, b) in c.chain().joints.iter().zip(&c.chain().bodies) {
            j.rotation.iter().flatten().for_each(|v| f(*v));
            j.origin.iter().for_each(|v| f(*v));
            f(b.mass);
            b.com.iter().for_each(|v| f(*v));
            b.inertia.iter().flatten().for_each(|v| f(*v));
        }
        c.chain().friction.iter().for_each(|v| f(*v));
        c.chain().gravity.iter().for_each(|v| f(*v));
        match c.actuation() {
            Actuation::Ideal => f(0.0),
            Actuation::DcMotor(motors) => {
                f(1.0);
                for m in motors {
                    // La and Vmax do not enter the design.
                    for v in [m.ra, m.ki, m.kb, m.jm, m.bm, m.kg] {
                        f(v);
                    }
                }
            }
        }
        case.trajectory.key_values(&mut f);
        let ctl = &case.control;
        for v in [ctl.period, ctl.q1_position, ctl.q1_velocity] {
            f(v);
        }
        ctl.q2.iter().for_each(|v| f(*v));
        k.push(case.periods as u64);
        // A schedule for the linear prediction also keeps Φ, Γ, d.
        k.push(case.predicts_linearly() as u64);
        k.push(c.dof() as u64);
        ScheduleKey(k)
    }
}

/// Designed schedules shared by all threads of a run.
pub struct ScheduleCache {
    inner: Mutex<Inner>,
    budget_bytes: usize,
}

struct Inner {
    map: HashMap<ScheduleKey, Arc<Schedule>>,
    bytes: usize,
    hits: u64,
    misses: u64,
}

/// The default memory budget of a cache [bytes].
pub const DEFAULT_BUDGET: usize = 256 << 20;

impl Default for ScheduleCache {
    fn default() -> Self {
        ScheduleCache::with_budget(DEFAULT_BUDGET)
    }
}

impl ScheduleCache {
    pub fn with_budget(budget_bytes: usize) -> Self {
        ScheduleCache {
            inner: Mutex::new(Inner {
                map: HashMap::new(),
                bytes: 0,
                hits: 0,
                misses: 0,
            }),
            budget_bytes,
        }
    }

    /// The schedule of `case`: cached, or designed now (outside the lock) and
    /// remembered. Design failures are not cached.
    pub fn get_or_design(
        &self,
        case: &CaseModel,
        ws: &mut DesignWorkspace,
    ) -> Result<Arc<Schedule>, DesignError> {
        let key = ScheduleKey::of(case);
        {
            let mut inner = self.inner.lock().unwrap();
            if let Some(s) = inner.map.get(&key).cloned() {
                inner.hits += 1;
                return Ok(s);
            }
            inner.misses += 1;
        }
        let mut schedule = Schedule::for_case(case);
        design(case, ws, &mut schedule)?;
        Ok(self.remember(key, schedule))
    }

    /// The schedules of `cases`, as [`get_or_design`](Self::get_or_design)
    /// gives each, designing the missing ones [`LANES`] at a time
    /// ([`design_batch`]) where they share a joint count and a period count.
    /// Cases with the same key are designed once. `scalar` and `batch` must
    /// be sized for the cases' joint count (they all share it).
    pub fn get_or_design_many(
        &self,
        cases: &[&CaseModel],
        scalar: &mut DesignWorkspace,
        batch: &mut DesignBatchWorkspace,
    ) -> Vec<Result<Arc<Schedule>, DesignError>> {
        let keys: Vec<ScheduleKey> = cases.iter().map(|c| ScheduleKey::of(c)).collect();
        let mut found: Vec<Option<Result<Arc<Schedule>, DesignError>>> = vec![None; cases.len()];
        // The first case of each missing key, and where its key recurs.
        let mut missing: Vec<usize> = Vec::new();
        let mut first_of: HashMap<&ScheduleKey, usize> = HashMap::new();
        {
            let mut inner = self.inner.lock().unwrap();
            for (i, key) in keys.iter().enumerate() {
                if let Some(s) = inner.map.get(key).cloned() {
                    inner.hits += 1;
                    found[i] = Some(Ok(s));
                } else if first_of.contains_key(key) {
                    inner.hits += 1;
                } else {
                    inner.misses += 1;
                    first_of.insert(key, i);
                    missing.push(i);
                }
            }
        }
        // Batches of one joint count and one period count.
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for &i in &missing {
            let same =
                |j: usize| cases[j].dof() == cases[i].dof() && cases[j].periods == cases[i].periods;
            match groups.iter_mut().find(|g| same(g[0]) && g.len() < LANES) {
                Some(g) => g.push(i),
                None => groups.push(vec![i]),
            }
        }
        for g in &groups {
            let designed: Vec<(usize, Result<Schedule, DesignError>)> = if g.len() == 1 {
                let mut s = Schedule::for_case(cases[g[0]]);
                let r = design(cases[g[0]], scalar, &mut s).map(|()| s);
                vec![(g[0], r)]
            } else {
                let lane_cases: Vec<&CaseModel> = g.iter().map(|&i| cases[i]).collect();
                let mut out: Vec<Schedule> =
                    lane_cases.iter().map(|c| Schedule::for_case(c)).collect();
                let mut errors = vec![None; g.len()];
                design_batch(&lane_cases, batch, &mut out, &mut errors);
                g.iter()
                    .zip(out)
                    .zip(errors)
                    .map(|((&i, s), e)| (i, e.map_or(Ok(s), Err)))
                    .collect()
            };
            for (i, r) in designed {
                found[i] = Some(r.map(|s| self.remember(keys[i].clone(), s)));
            }
        }
        // Recurring keys take their first case's schedule (or failure).
        for (i, key) in keys.iter().enumerate() {
            if found[i].is_none() {
                found[i] = found[first_of[key]].clone();
            }
        }
        found
            .into_iter()
            .map(|f| f.expect("every case looked up or designed"))
            .collect()
    }

    /// Keeps `schedule` under `key` within the budget.
    fn remember(&self, key: ScheduleKey, schedule: Schedule) -> Arc<Schedule> {
        let schedule = Arc::new(schedule);
        let size = schedule.size_bytes();
        let mut inner = self.inner.lock().unwrap();
        if inner.bytes + size > self.budget_bytes {
            inner.map.clear();
            inner.bytes = 0;
        }
        if size <= self.budget_bytes && inner.map.insert(key, schedule.clone()).is_none() {
            inner.bytes += size;
        }
        schedule
    }

    /// (hits, misses) so far.
    pub fn stats(&self) -> (u64, u64) {
        let inner = self.inner.lock().unwrap();
        (inner.hits, inner.misses)
    }
}
