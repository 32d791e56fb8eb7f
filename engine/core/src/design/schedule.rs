//! The controller's design along the nominal trajectory (docs/model.md sections
//! 5–6): for every control period k, linearise at `X_d(t_k)`, discretise
//! exactly (Φ, Γ, d) and form the one-step optimal gain
//! `K = -(Γᵀ Q1 Γ + Q2)^-1 Γᵀ Q1`. The law
//! `u(k) = K (Φ X + d - X_d(k+1))` is stored as feedback `K Φ` plus
//! feedforward `K (d - X_d(k+1))`.
//!
//! Alongside the law, every period keeps the largest-modulus eigenvalue of
//! `A_k` (the controller's fastest linearised mode), from which
//! [`Schedule::prediction_amplification`] rates an RK4 prediction of any
//! step T2, and, for the linear prediction method, Φ, Γ and d themselves.
//!
//! Depends only on the controller's model, the trajectory and the control
//! settings — never on the plant — so cases that differ only plant-side can
//! share one schedule. [`design`] designs one schedule;
//! [`design_batch`](crate::design_batch) up to eight at once in lanes, each
//! the bits [`design`] gives it.

use crate::design::discretise::Discretiser;
use crate::design::linearise::{linearise, AffineModel};
use crate::linalg::cholesky::{cholesky_in_place, cholesky_solve};
use crate::linalg::eigen::{largest_eigenvalue, EigenWorkspace};
use crate::model::case::{CaseModel, ControlSettings};
use crate::model::dyn_model::DynModel;
use crate::num::Lane;
use crate::trajectory::Trajectory;
use crate::MAX_DOF;

/// Per-period feedback and feedforward terms of the control law.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    n: usize,
    /// The case's period index of the first stored period (0 for a whole
    /// schedule; a window of a long case starts later).
    pub(crate) first: usize,
    /// Periods stored.
    pub(crate) periods: usize,
    /// `K Φ` per period, n×2n row-major each.
    feedback: Vec<f64>,
    /// `K (d - X_d(k+1))` per period, n each.
    feedforward: Vec<f64>,
    /// The nominal control `u0` at t = 0 (inverse dynamics of the trajectory).
    pub(crate) u0_at_start: Vec<f64>,
    /// Largest-modulus eigenvalue of `A_k` per period, (re, im ≥ 0) [1/s];
    /// NaN where the eigenvalue iteration failed.
    pub(crate) fastest_mode: Vec<(f64, f64)>,
    /// Per period `[Φ (2n×2n) | Γ (2n×n) | d (2n)]`, row-major blocks; empty
    /// unless the schedule was designed for the linear prediction method.
    discrete: Vec<f64>,
}

/// The RK4 stability polynomial `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24` at the
/// complex `z = (re, im)`, as its modulus |R(z)|.
pub fn rk4_growth(re: f64, im: f64) -> f64 {
    // Horner: R = 1 + z (1 + z/2 (1 + z/3 (1 + z/4))).
    let (mut pr, mut pi) = (1.0, 0.0);
    for c in [4.0, 3.0, 2.0, 1.0] {
        let (zr, zi) = (re / c, im / c);
        let (nr, ni) = (pr * zr - pi * zi, pr * zi + pi * zr);
        pr = 1.0 + nr;
        pi = ni;
    }
    (pr * pr + pi * pi).sqrt()
}

/// Why a schedule could not be designed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignError {
    #[error("the controller's mass matrix is not positive definite at t = {t} s")]
    SingularMass { t: f64 },
    #[error(
        "the matrix exponential failed (non-finite or singular Padé denominator) at t = {t} s"
    )]
    Expm { t: f64 },
    #[error("Γ'Q1Γ + Q2 is singular at t = {t} s: raise control.q1_position/q1_velocity or set control.q2 > 0")]
    SingularGain { t: f64 },
}

impl Schedule {
    /// An empty schedule of `n` joints and `periods` periods; with
    /// `keep_discretisation` it also holds Φ, Γ, d (the linear prediction).
    pub fn new(n: usize, periods: usize, keep_discretisation: bool) -> Self {
        Schedule {
            n,
            first: 0,
            periods,
            feedback: vec![0.0; periods * 2 * n * n],
            feedforward: vec![0.0; periods * n],
            u0_at_start: vec![0.0; n],
            fastest_mode: vec![(0.0, 0.0); periods],
            discrete: if keep_discretisation {
                vec![0.0; periods * discrete_len(n)]
            } else {
                Vec::new()
            },
        }
    }

    /// An empty schedule sized for `case` (keeping Φ, Γ, d when the case
    /// predicts linearly).
    pub fn for_case(case: &CaseModel) -> Self {
        Schedule::new(case.dof(), case.periods, case.predicts_linearly())
    }

    /// An empty window of `len` periods of `case`, to be designed from
    /// period `first` on ([`design`] fills it; [`Schedule::move_to`] moves it).
    pub fn window(case: &CaseModel, first: usize, len: usize) -> Self {
        let mut s = Schedule::new(case.dof(), len, case.predicts_linearly());
        s.first = first;
        s
    }

    /// Re-aims a window at periods `[first, first + len)` (`len` at most its
    /// size), to be designed again. No allocation.
    pub fn move_to(&mut self, first: usize, len: usize) {
        assert!(len <= self.fastest_mode.len());
        self.first = first;
        self.periods = len;
    }

    /// The case's period index of the first stored period.
    pub fn first(&self) -> usize {
        self.first
    }

    /// Whether period `k` (the case's index) is stored.
    #[inline]
    pub fn holds(&self, k: usize) -> bool {
        k >= self.first && k < self.first + self.periods
    }

    /// The largest growth of the fastest mode over one RK4 prediction of
    /// `steps` steps of `h2` beyond the mode's own growth,
    /// `|R(λ_k h2)|^steps / max(1, e^{Re λ_k · steps·h2})`, over the stored
    /// periods `k < before` (the case's indices), R the RK4 stability
    /// polynomial; NaN if an eigenvalue is missing, 0 if no stored period
    /// qualifies. Windows of a long case take the largest of theirs.
    pub fn largest_prediction_growth(&self, h2: f64, steps: usize, before: usize) -> f64 {
        let end = before.saturating_sub(self.first).min(self.periods);
        let period = h2 * steps as f64;
        let mut worst: f64 = 0.0;
        for &(re, im) in &self.fastest_mode[..end] {
            let g = rk4_growth(re * h2, im * h2);
            if g.is_nan() {
                return f64::NAN;
            }
            let own = (re * period).exp().max(1.0);
            worst = worst.max(g.powi(steps as i32) / own);
        }
        worst
    }

    /// Whether the schedule holds Φ, Γ, d for the linear prediction.
    pub fn keeps_discretisation(&self) -> bool {
        !self.discrete.is_empty()
    }

    /// The largest-modulus eigenvalue of `A_k`, (re, im ≥ 0) [1/s].
    pub fn fastest_mode(&self, k: usize) -> (f64, f64) {
        self.fastest_mode[k - self.first]
    }

    /// The largest growth over one period T of the controller's fastest
    /// linearised mode under an RK4 prediction of `steps` steps of `h2`
    /// (T = steps·h2), beyond the mode's own growth: `max_k |R(λ_k h2)|^steps
    /// / max(1, e^{Re λ_k T})` over the periods at which the controller
    /// predicts (all but the last). Above 1 the prediction amplifies that
    /// mode more than the model itself does (a decaying or neutral mode is
    /// divided by 1; a genuinely growing one, an arm falling under gravity
    /// with torque sources, by its exact growth, so that a well-resolved
    /// growing mode stays below 1). `None` with fewer than two periods; NaN
    /// if an eigenvalue could not be computed.
    pub fn prediction_amplification(&self, h2: f64, steps: usize) -> Option<f64> {
        debug_assert_eq!(self.first, 0, "a whole schedule");
        if self.periods < 2 {
            return None;
        }
        Some(self.largest_prediction_growth(h2, steps, self.periods - 1))
    }

    /// The linear prediction `X_p = Φ_k x + Γ_k u + d_k` for period `k`.
    /// Panics unless the schedule [keeps the discretisation](Self::keeps_discretisation).
    // Out of line: inlined into the simulation loop it changed how the
    // plant's RK4 step was compiled (2 % slower with the RK4 prediction).
    #[inline(never)]
    pub fn predict_linear<T: Lane>(&self, k: usize, x: &[T], u: &[T], out: &mut [T]) {
        let n = self.n;
        let nx = 2 * n;
        let (phi, gamma, d) = split_discrete(n, self.discrete_block(k - self.first));
        for r in 0..nx {
            let mut s = T::cst(d[r]);
            for c in 0..nx {
                s += x[c].scale(phi[r * nx + c]);
            }
            for c in 0..n {
                s += u[c].scale(gamma[r * n + c]);
            }
            out[r] = s;
        }
    }

    pub fn periods(&self) -> usize {
        self.periods
    }

    /// Keeps the nominal command `u0(j)` of stored period `i` as
    /// [`u0_at_start`](Self::u0_at_start) when that period is the case's
    /// first (k = 0); any other period leaves it alone.
    pub(crate) fn keep_start_command(&mut self, i: usize, u0: impl Fn(usize) -> f64) {
        if self.first + i == 0 {
            for (j, u) in self.u0_at_start.iter_mut().enumerate() {
                *u = u0(j);
            }
        }
    }

    /// Stored period `i`'s `[Φ | Γ | d]` block.
    fn discrete_block(&self, i: usize) -> &[f64] {
        let len = discrete_len(self.n);
        &self.discrete[i * len..(i + 1) * len]
    }

    fn discrete_block_mut(&mut self, i: usize) -> &mut [f64] {
        let len = discrete_len(self.n);
        &mut self.discrete[i * len..(i + 1) * len]
    }

    /// Heap memory held [bytes].
    pub fn size_bytes(&self) -> usize {
        8 * (self.feedback.len()
            + self.feedforward.len()
            + self.u0_at_start.len()
            + 2 * self.fastest_mode.len()
            + self.discrete.len())
    }

    /// `u = K Φ x + K (d - X_d(k+1))` for period `k` (unclipped command).
    #[inline]
    /// (Generic over the lane type: one state, or one per lane of a batch
    /// sharing this schedule.)
    pub fn command<T: Lane>(&self, k: usize, x: &[T], u: &mut [T]) {
        let n = self.n;
        let nx = 2 * n;
        let k = k - self.first;
        let fb = &self.feedback[k * n * nx..(k + 1) * n * nx];
        let ff = &self.feedforward[k * n..(k + 1) * n];
        for i in 0..n {
            let row = &fb[i * nx..(i + 1) * nx];
            let mut s = T::cst(ff[i]);
            for j in 0..nx {
                s += x[j].scale(row[j]);
            }
            u[i] = s;
        }
    }
}

/// Floats in one period's `[Φ (2n×2n) | Γ (2n×n) | d (2n)]` block: the one
/// statement of the per-period layout.
fn discrete_len(n: usize) -> usize {
    let nx = 2 * n;
    nx * nx + nx * n + nx
}

/// A period's block split into Φ, Γ and d (each row-major).
fn split_discrete(n: usize, block: &[f64]) -> (&[f64], &[f64], &[f64]) {
    let nx = 2 * n;
    let (phi, rest) = block.split_at(nx * nx);
    let (gamma, d) = rest.split_at(nx * n);
    (phi, gamma, d)
}

fn split_discrete_mut(n: usize, block: &mut [f64]) -> (&mut [f64], &mut [f64], &mut [f64]) {
    let nx = 2 * n;
    let (phi, rest) = block.split_at_mut(nx * nx);
    let (gamma, d) = rest.split_at_mut(nx * n);
    (phi, gamma, d)
}

/// Buffers for [`design`].
pub struct DesignWorkspace {
    n: usize,
    affine: AffineModel,
    discretiser: Discretiser,
    eigen: EigenWorkspace,
    law: LawScratch,
}

impl DesignWorkspace {
    pub fn new(n: usize) -> Self {
        DesignWorkspace {
            n,
            affine: AffineModel::zeros(n),
            discretiser: Discretiser::new(2 * n, n),
            eigen: EigenWorkspace::new(2 * n),
            law: LawScratch::new(n),
        }
    }
}

/// Desired model state `X_d(t)` and model acceleration (joint values times
/// the model's scale: `Kg` for DC motors).
pub fn desired_state(model: &DynModel, traj: &Trajectory, t: f64, x: &mut [f64], acc: &mut [f64]) {
    let n = model.dof();
    let (mut q, mut qd, mut qdd) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
    traj.eval(t, &mut q[..n], &mut qd[..n], &mut qdd[..n]);
    for j in 0..n {
        let s = model.scale(j);
        x[j] = s * q[j];
        x[n + j] = s * qd[j];
        acc[j] = s * qdd[j];
    }
}

/// Designs the periods `out` holds: the whole schedule (from
/// [`Schedule::for_case`]) or one window of a long case (from
/// [`Schedule::window`]). Period k's design depends on k alone, so a window
/// holds exactly what the whole schedule would. Allocates nothing.
pub fn design(
    case: &CaseModel,
    ws: &mut DesignWorkspace,
    out: &mut Schedule,
) -> Result<(), DesignError> {
    debug_assert_eq!(ws.n, case.dof());
    for i in 0..out.periods {
        // k: the case's period index; i: where the window stores it.
        let k = out.first + i;
        let t = k as f64 * case.control.period;
        linearise_period(case, t, &mut ws.affine, out, i)?;
        out.fastest_mode[i] = largest_eigenvalue(2 * ws.n, &ws.affine.a, &mut ws.eigen)
            .unwrap_or((f64::NAN, f64::NAN));
        let aff = &ws.affine;
        ws.discretiser
            .discretise(&aff.a, &aff.b, &aff.w, case.control.period)
            .map_err(|_| DesignError::Expm { t })?;
        store_law(case, t, ws.discretiser.top_rows(), &mut ws.law, out, i)?;
    }
    Ok(())
}

/// Period `i` (at time `t`) of `out`: linearises the controller at the
/// desired state into `affine` and keeps `u0` at t = 0.
pub(crate) fn linearise_period(
    case: &CaseModel,
    t: f64,
    affine: &mut AffineModel,
    out: &mut Schedule,
    i: usize,
) -> Result<(), DesignError> {
    let model = &case.controller;
    let n = model.dof();
    let nx = 2 * n;
    let (mut x0, mut acc0) = ([0.0; 2 * MAX_DOF], [0.0; MAX_DOF]);
    desired_state(model, &case.trajectory, t, &mut x0[..nx], &mut acc0[..n]);
    linearise(model, &x0[..nx], &acc0[..n], affine).map_err(|_| DesignError::SingularMass { t })?;
    out.keep_start_command(i, |j| affine.u0[j]);
    Ok(())
}

/// Scratch of the gain computation: `G` (n×n, then its Cholesky factor),
/// `H = Γᵀ Q1` and `K` (n×2n), every entry written before it is read.
pub(crate) struct LawScratch {
    g: Vec<f64>,
    h: Vec<f64>,
    gain: Vec<f64>,
}

impl LawScratch {
    pub(crate) fn new(n: usize) -> Self {
        LawScratch {
            g: vec![0.0; n * n],
            h: vec![0.0; 2 * n * n],
            gain: vec![0.0; 2 * n * n],
        }
    }
}

/// Period `i` (at time `t`) of `out` from the exponential's top rows
/// `top = [Φ, Γ, d]` (nx×(nx+n+1), row-major): the gain
/// `K = -(Γᵀ Q1 Γ + Q2)^-1 Γᵀ Q1`, feedback `K Φ`, feedforward
/// `K (d - X_d(t + T))`, and Φ, Γ, d themselves for the linear prediction.
pub(crate) fn store_law(
    case: &CaseModel,
    t: f64,
    top: &[f64],
    scratch: &mut LawScratch,
    out: &mut Schedule,
    i: usize,
) -> Result<(), DesignError> {
    let model = &case.controller;
    let n = model.dof();
    let nx = 2 * n;
    let dim = nx + n + 1;
    let control = &case.control;
    let phi = |r: usize, c: usize| top[r * dim + c];
    let gamma = |r: usize, c: usize| top[r * dim + nx + c];
    let d = |r: usize| top[r * dim + nx + n];
    let (q1_pos, q1_vel) = weights(model, control);
    // G = Γᵀ Q1 Γ + Q2 (n×n), H = Γᵀ Q1 (n×2n)
    let LawScratch { g, h, gain } = scratch;
    for i in 0..n {
        for r in 0..nx {
            let q = if r < n { q1_pos[r] } else { q1_vel[r - n] };
            h[i * nx + r] = gamma(r, i) * q;
        }
    }
    for i in 0..n {
        for j in 0..n {
            g[i * n + j] = (0..nx).map(|r| h[i * nx + r] * gamma(r, j)).sum::<f64>();
        }
        g[i * n + i] += control.q2[i];
    }
    cholesky_in_place(n, &mut g[..n * n]).map_err(|_| DesignError::SingularGain { t })?;
    // K = -G^-1 H, column by column of H.
    let mut col = [0.0; MAX_DOF];
    for r in 0..nx {
        for i in 0..n {
            col[i] = -h[i * nx + r];
        }
        cholesky_solve(n, &g[..n * n], &mut col[..n]);
        for i in 0..n {
            gain[i * nx + r] = col[i];
        }
    }
    // Feedback K Φ and feedforward K (d - X_d(k+1)).
    let (mut x_next, mut acc_next) = ([0.0; 2 * MAX_DOF], [0.0; MAX_DOF]);
    desired_state(
        model,
        &case.trajectory,
        t + control.period,
        &mut x_next[..nx],
        &mut acc_next[..n],
    );
    let fb = &mut out.feedback[i * n * nx..(i + 1) * n * nx];
    let ff = &mut out.feedforward[i * n..(i + 1) * n];
    for i in 0..n {
        let krow = &gain[i * nx..(i + 1) * nx];
        for j in 0..nx {
            fb[i * nx + j] = (0..nx).map(|r| krow[r] * phi(r, j)).sum::<f64>();
        }
        ff[i] = (0..nx).map(|r| krow[r] * (d(r) - x_next[r])).sum::<f64>();
    }
    if out.keeps_discretisation() {
        let (phi_out, gamma_out, d_out) = split_discrete_mut(n, out.discrete_block_mut(i));
        for r in 0..nx {
            for c in 0..nx {
                phi_out[r * nx + c] = phi(r, c);
            }
            for c in 0..n {
                gamma_out[r * n + c] = gamma(r, c);
            }
            d_out[r] = d(r);
        }
    }
    Ok(())
}

/// Diagonal of Q1 in model coordinates: `S^-1 diag(wp I, wv T^2 I) S^-1`.
pub fn weights(model: &DynModel, control: &ControlSettings) -> ([f64; MAX_DOF], [f64; MAX_DOF]) {
    let (mut pos, mut vel) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
    for j in 0..model.dof() {
        let s2 = model.scale(j).powi(2);
        pos[j] = control.q1_position / s2;
        vel[j] = control.q1_velocity * control.period * control.period / s2;
    }
    (pos, vel)
}
