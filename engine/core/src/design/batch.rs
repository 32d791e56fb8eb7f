//! Up to eight designs at once (docs/performance.md, "Designs"): the
//! periods of several schedules in lockstep, with a period's linearisations,
//! fastest modes and matrix exponentials side by side in [`Lanes`], each
//! schedule bit for bit what [`design`](crate::design) gives it alone.

use crate::design::discretise::augmented_top;
use crate::design::linearise::AffineModel;
use crate::design::linearise_lanes::{linearise_lanes, AffineLanes, ModelLanes};
use crate::design::schedule::{
    desired_state, linearise_period, store_law, DesignError, LawScratch, Schedule,
};
use crate::linalg::eigen::{largest_eigenvalue_lanes, EigenLanesWorkspace, NoConvergence};
use crate::linalg::expm::ExpmError;
use crate::linalg::expm_augmented::{
    expm_augmented, expm_augmented_lanes, AugmentedExpm, LaneFailures,
};
use crate::model::case::CaseModel;
use crate::num::{Isa, Lane, Lanes, LANES};
use crate::MAX_DOF;

/// Buffers for [`design_batch`]: one design per lane.
pub struct DesignBatchWorkspace {
    n: usize,
    /// The instruction set the lanes run with.
    isa: Isa,
    affine: AffineModel,
    /// Each lane's nominal point and linearisation.
    x0: Vec<Lanes<LANES>>,
    acc0: Vec<Lanes<LANES>>,
    lin: AffineLanes,
    modes: [Result<(f64, f64), NoConvergence>; LANES],
    eigen: EigenLanesWorkspace,
    /// One lane's top rows `[A, B, w] T` or `[Φ, Γ, d]` (nx×dim).
    top: Vec<f64>,
    input: Vec<Lanes<LANES>>,
    output: Vec<Lanes<LANES>>,
    /// The exponentials in lanes, up to `LANE_EXPM_STATES` states only.
    expm: Option<AugmentedExpm<Lanes<LANES>>>,
    /// One lane's input and its exponential, above `LANE_EXPM_STATES`.
    top_in: Vec<f64>,
    scalar_expm: AugmentedExpm<f64>,
    law: LawScratch,
}

/// The largest state count whose exponentials run in lanes (planar 2R and
/// 3R); 6-joint arms (12 states) take them lane by lane, which measured
/// faster (puma560 distinct mix 184 against 219 cases/s).
const LANE_EXPM_STATES: usize = 6;

impl DesignBatchWorkspace {
    /// Buffers for `n` joints, on the best instruction set this processor has.
    pub fn new(n: usize) -> Self {
        Self::with_isa(n, Isa::detect())
    }

    /// As [`new`](Self::new) on a chosen instruction set (the designs are
    /// the same bits on every one). Panics if the processor lacks it.
    pub fn with_isa(n: usize, isa: Isa) -> Self {
        let nx = 2 * n;
        let dim = nx + n + 1;
        DesignBatchWorkspace {
            n,
            isa,
            affine: AffineModel::zeros(n),
            x0: vec![Lanes::default(); nx],
            acc0: vec![Lanes::default(); n],
            lin: AffineLanes::zeros(n),
            modes: [Ok((0.0, 0.0)); LANES],
            eigen: EigenLanesWorkspace::with_isa(nx, isa),
            top: vec![0.0; nx * dim],
            input: vec![Lanes::default(); nx * dim],
            output: vec![Lanes::default(); nx * dim],
            expm: (nx <= LANE_EXPM_STATES).then(|| AugmentedExpm::with_isa(nx, n + 1, isa)),
            top_in: vec![0.0; nx * dim],
            scalar_expm: AugmentedExpm::with_isa(nx, n + 1, isa),
            law: LawScratch::new(n),
        }
    }
}

/// The lanes still being designed, and where each failed one's error goes:
/// the one place the bitmask is kept.
struct Live<'a> {
    /// Bit `l` set while lane `l` is being designed.
    mask: u32,
    errors: &'a mut [Option<DesignError>],
}

impl<'a> Live<'a> {
    fn all(errors: &'a mut [Option<DesignError>]) -> Self {
        errors.iter_mut().for_each(|e| *e = None);
        Live {
            mask: (1 << errors.len()) - 1,
            errors,
        }
    }

    fn has(&self, l: usize) -> bool {
        self.mask >> l & 1 == 1
    }

    /// The live lanes, in order.
    fn lanes(&self) -> impl Iterator<Item = usize> + use<> {
        let mask = self.mask;
        (0..LANES).filter(move |&l| mask >> l & 1 == 1)
    }

    /// Lane `l` stops here with `error`.
    fn fail(&mut self, l: usize, error: DesignError) {
        self.errors[l] = Some(error);
        self.mask &= !(1 << l);
    }
}

/// Designs up to [`LANES`] schedules at once: a period's linearisations
/// (planar controllers of one geometry and actuation; others case by case),
/// fastest modes and matrix exponentials ([`expm_augmented_lanes`]; 6-joint
/// arms case by case) run side by side in lanes, the gain case by case.
/// `cases` must share their joint count, and
/// `out[l]` (sized for `cases[l]`) their first period and period count;
/// periods, weights, models and trajectories may differ. Each schedule, and
/// each failure, is bit for bit what [`design`](crate::design) gives the case alone; a
/// failing lane stops there and the others go on. Allocates nothing.
pub fn design_batch(
    cases: &[&CaseModel],
    ws: &mut DesignBatchWorkspace,
    out: &mut [Schedule],
    errors: &mut [Option<DesignError>],
) {
    let lanes = cases.len();
    assert!(lanes <= LANES && out.len() == lanes && errors.len() == lanes);
    if lanes == 0 {
        return;
    }
    let (first, periods) = (out[0].first, out[0].periods);
    for (c, s) in cases.iter().zip(out.iter()) {
        assert!(c.dof() == ws.n && s.first == first && s.periods == periods);
    }
    let mut live = Live::all(errors);
    // Planar controllers of one geometry and actuation linearise in lanes;
    // others lane by lane.
    let mut controllers = [&cases[0].controller; LANES];
    for (c, case) in controllers.iter_mut().zip(cases) {
        *c = &case.controller;
    }
    let in_lanes = ModelLanes::of(&controllers[..lanes], ws.isa);
    let period = Lanes::<LANES>::gather(|l| cases[l.min(lanes - 1)].control.period);
    for i in 0..periods {
        let k = first + i;
        match &in_lanes {
            Some(models) => linearise_in_lanes(models, cases, k, ws, out, i, &mut live),
            None => linearise_lane_by_lane(cases, k, ws, out, i, &mut live),
        }
        // Idle and failed lanes exponentiate zero (the identity; it cannot
        // fail).
        let lin = &mut ws.lin;
        for v in lin
            .a
            .iter_mut()
            .chain(lin.b.iter_mut())
            .chain(lin.w.iter_mut())
        {
            *v = Lanes::select(live.mask, *v, Lanes::default());
        }
        let (nx, nu) = (2 * ws.n, ws.n);
        augmented_top(nx, nu, &lin.a, &lin.b, &lin.w, period, &mut ws.input);
        if live.mask == 0 {
            return;
        }
        largest_eigenvalue_lanes(nx, &ws.lin.a, lanes, &mut ws.eigen, &mut ws.modes);
        for l in live.lanes() {
            out[l].fastest_mode[i] = ws.modes[l].unwrap_or((f64::NAN, f64::NAN));
        }
        let failed = exponentiate(ws, lanes);
        for l in live.lanes() {
            let case = cases[l];
            let t = k as f64 * case.control.period;
            if failed.of(l).is_some() {
                live.fail(l, DesignError::Expm { t });
                continue;
            }
            take_lane(&ws.output, l, &mut ws.top);
            if let Err(e) = store_law(case, t, &ws.top, &mut ws.law, &mut out[l], i) {
                live.fail(l, e);
            }
        }
    }
}

/// Period `k` (stored at `i`) linearised for every lane at once into
/// `ws.lin`; idle and failed lanes linearise at rest (and are ignored).
fn linearise_in_lanes(
    models: &ModelLanes,
    cases: &[&CaseModel],
    k: usize,
    ws: &mut DesignBatchWorkspace,
    out: &mut [Schedule],
    i: usize,
    live: &mut Live,
) {
    let n = ws.n;
    let nx = 2 * n;
    let (mut x0, mut acc0) = ([0.0; 2 * MAX_DOF], [0.0; MAX_DOF]);
    for l in 0..LANES {
        x0.iter_mut().for_each(|v| *v = 0.0);
        acc0.iter_mut().for_each(|v| *v = 0.0);
        if live.has(l) {
            let case = cases[l];
            let t = k as f64 * case.control.period;
            desired_state(
                &case.controller,
                &case.trajectory,
                t,
                &mut x0[..nx],
                &mut acc0[..n],
            );
        }
        put_lane(&mut ws.x0, l, &x0[..nx]);
        put_lane(&mut ws.acc0, l, &acc0[..n]);
    }
    let bad = linearise_lanes(models, &ws.x0, &ws.acc0, &mut ws.lin);
    for l in live.lanes() {
        if bad >> l & 1 == 1 {
            let t = k as f64 * cases[l].control.period;
            live.fail(l, DesignError::SingularMass { t });
        } else {
            out[l].keep_start_command(i, |j| ws.lin.u0[j].0[l]);
        }
    }
}

/// Period `k` (stored at `i`) linearised lane by lane, each through the
/// scalar [`linearise_period`], into `ws.lin`.
fn linearise_lane_by_lane(
    cases: &[&CaseModel],
    k: usize,
    ws: &mut DesignBatchWorkspace,
    out: &mut [Schedule],
    i: usize,
    live: &mut Live,
) {
    for l in live.lanes() {
        let case = cases[l];
        let t = k as f64 * case.control.period;
        match linearise_period(case, t, &mut ws.affine, &mut out[l], i) {
            Ok(()) => {
                let (aff, lin) = (&ws.affine, &mut ws.lin);
                put_lane(&mut lin.a, l, &aff.a);
                put_lane(&mut lin.b, l, &aff.b);
                put_lane(&mut lin.w, l, &aff.w);
            }
            Err(e) => live.fail(l, e),
        }
    }
}

/// The exponentials of `ws.input` into `ws.output`: in lanes up to
/// [`LANE_EXPM_STATES`] states, lane by lane above (the same bits: at 12
/// states the lane buffers outgrow the caches and the lanes were slower).
fn exponentiate(ws: &mut DesignBatchWorkspace, lanes: usize) -> LaneFailures {
    if let Some(expm) = ws.expm.as_mut() {
        return expm_augmented_lanes(&ws.input, &mut ws.output, expm);
    }
    let mut failed = LaneFailures::default();
    for l in 0..lanes {
        take_lane(&ws.input, l, &mut ws.top_in);
        if let Err(e) = expm_augmented(&ws.top_in, &mut ws.top, &mut ws.scalar_expm) {
            match e {
                ExpmError::NonFinite => failed.non_finite |= 1 << l,
                ExpmError::SingularDenominator => failed.singular |= 1 << l,
            }
        }
        put_lane(&mut ws.output, l, &ws.top);
    }
    failed
}

/// Writes `values` into lane `l` of `lanes` (element by element).
fn put_lane(lanes: &mut [Lanes<LANES>], l: usize, values: &[f64]) {
    for (v, &x) in lanes.iter_mut().zip(values) {
        v.0[l] = x;
    }
}

/// Reads lane `l` of `lanes` into `values`.
fn take_lane(lanes: &[Lanes<LANES>], l: usize, values: &mut [f64]) {
    for (x, v) in values.iter_mut().zip(lanes) {
        *x = v.0[l];
    }
}
