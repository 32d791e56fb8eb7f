//! The exponential of an augmented matrix `M = [[A, N], [0, 0]]` (A nx×nx,
//! N nx×m), the shape zero-order-hold discretisation exponentiates
//! (docs/model.md section 5), by scaling and squaring with the degree-13
//! Padé approximant, computing only what the structure leaves unknown.
//!
//! Every power `M^k` (k ≥ 1) keeps zero lower rows, `M^k = [[A^k, A^(k-1) N],
//! [0, 0]]`, so a product of two such matrices is the nx×nx block of the
//! first times the nx×(nx+m) top rows of the second. The Padé denominator
//! `V - U` is block upper triangular with `b0 I` in its lower-right block,
//! which makes the solution's lower rows `[0, I]` exactly and leaves one
//! nx×nx LU factorisation; a squaring maps the top rows `[R11, R12]` to
//! `[R11 R11, R11 R12 + R12]`. Against a dense (nx+m)×(nx+m) exponential
//! that is about `(nx+m)/nx` times fewer products and a smaller solve.
//!
//! **Scaling.** The 1-norm of `M` is dominated by N's columns (the input
//! and drift columns of a discretisation, often 50–100× the norm of A's),
//! yet they do not affect how fast the Taylor/Padé terms decay: that is set
//! by `||M^k||^(1/k)`, which tends to the spectral radius of A. The number
//! of squarings follows Al-Mohy and Higham (2009, "A new scaling and
//! squaring algorithm for the matrix exponential", Algorithm 5.1 at m = 13):
//! `s = ⌈log2(η/θ13)⌉` with `η = min(max(d6, d8), max(d8, d10))`,
//! `d_k = ||M^k||_1^(1/k)` (computed exactly here, not estimated), plus
//! their correction `ℓ` for a non-normal M from `|| |M|^27 ||_1`. That
//! choice never exceeds the 2005 norm-based one, which caps it.
//!
//! Row-major slices throughout; [`AugmentedExpm`] holds every buffer, so a
//! call allocates nothing.
//!
//! **Paths.** The products and the solve come from one of two places: the
//! hand-written loops below (compiled with the sizes as constants for the
//! common shapes, at runtime sizes otherwise, once per instruction set), or
//! faer's `matmul` and partial-pivoting LU on the same top-row blocks
//! ([`ExpmPath`]). Which shape takes which is decided by measurement
//! (docs/performance.md, "faer and the hand kernels"); everything else (the
//! scaling decision, the Padé sums) is the same code on both.
//!
//! **Lanes.** The code is generic over [`Lane`]: `f64` is one matrix,
//! `Lanes<8>` eight of one shape at once (the designs of eight cases,
//! docs/performance.md, "Designs"). Each lane takes its own number of
//! squarings and its own pivots, decided from its own values by the scalar
//! rules, and every arithmetic operation is the scalar one per lane, so a
//! lane's result is bit for bit the matrix's exponential computed alone.

use crate::linalg::expm::{ExpmError, B13, THETA13};
use crate::num::{per_isa, Isa, Lane, Lanes, LANES};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::linalg::matmul::matmul;
use faer::reborrow::ReborrowMut;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// θ13 of Al-Mohy and Higham (2009) for the `d_k` bound.
const THETA13_2009: f64 = 4.25;
/// θ13 of Higham (2005) for the 1-norm bound (the cap on the squarings).
const THETA13_2005: f64 = THETA13;
/// `1 / |c_27|`, the reciprocal of the leading coefficient of the Padé-13
/// backward error series (as tabulated by Al-Mohy and Higham).
const ABS_C27_RECIP: f64 = 1.1325077560602111e35;

/// How the exponential of a shape is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExpmPath {
    /// The hand loops compiled with the sizes as constants (nx = 4, 6 and 12
    /// with m = nx/2 + 1: planar 2R and 3R arms and 6-joint arms).
    FixedSize,
    /// The hand loops at runtime sizes.
    RuntimeSized,
    /// faer's `matmul` and partial-pivoting LU (`Par::Seq`, scratch
    /// reused) on the top-row blocks, one matrix at a time: lanes go one by
    /// one through it.
    Faer,
}

impl ExpmPath {
    /// The shapes with a fixed-size copy.
    pub fn has_fixed_size(nx: usize, m: usize) -> bool {
        matches!((nx, nx + m), (4, 7) | (6, 10) | (12, 19))
    }

    /// The path production takes for `nx` states and `m` input and drift
    /// columns: the fixed-size copy where there is one, faer otherwise. faer
    /// measured faster than the runtime-sized loops at every state count
    /// from 4 to 24 and level at 2; the fixed-size copies are faster at 4
    /// and 6 states, and at 12 they are kept although faer measured faster,
    /// so that 6-joint arms keep their numbers (docs/performance.md, "faer
    /// and the hand kernels").
    pub fn production(nx: usize, m: usize) -> Self {
        if Self::has_fixed_size(nx, m) {
            ExpmPath::FixedSize
        } else {
            ExpmPath::Faer
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            ExpmPath::FixedSize => "fixed-size top-row Padé-13",
            ExpmPath::RuntimeSized => "runtime-sized top-row Padé-13",
            ExpmPath::Faer => "faer top-row Padé-13",
        }
    }
}

/// The intermediate top-row blocks of one exponential, one matrix per lane
/// of `T`.
struct Buffers<T> {
    /// The scaled top rows of M, nx×dim; then the powers' top rows.
    a: Vec<T>,
    a2: Vec<T>,
    a4: Vec<T>,
    a6: Vec<T>,
    t1: Vec<T>,
    t2: Vec<T>,
    u: Vec<T>,
    v: Vec<T>,
    /// The nx×nx LU factors of the denominator's top-left block.
    lu: Vec<T>,
    /// The row swaps of the LU, as lane masks (see `lu_in_place`).
    pivots: Vec<u32>,
    /// Two row vectors of length dim for `|| |M|^27 ||_1`.
    row: Vec<T>,
    row_next: Vec<T>,
}

impl<T: Lane> Buffers<T> {
    fn new(nx: usize, dim: usize) -> Self {
        let top = || vec![T::zero(); nx * dim];
        Buffers {
            a: top(),
            a2: top(),
            a4: top(),
            a6: top(),
            t1: top(),
            t2: top(),
            u: top(),
            v: top(),
            lu: vec![T::zero(); nx * nx],
            pivots: vec![0; nx * nx],
            row: vec![T::zero(); dim],
            row_next: vec![T::zero(); dim],
        }
    }
}

/// faer's scratch and one matrix's buffers, for the [`ExpmPath::Faer`] path.
struct FaerPath {
    bufs: Buffers<f64>,
    ops: FaerOps,
    /// One lane's input and output top rows.
    m_in: Vec<f64>,
    m_out: Vec<f64>,
}

/// Buffers for the exponential of one (nx, m) shape, one matrix per lane of
/// `T`.
pub struct AugmentedExpm<T: Lane = f64> {
    nx: usize,
    dim: usize,
    /// The hand paths' buffers (empty on the faer path).
    bufs: Buffers<T>,
    /// Squarings the last call took, per lane.
    squarings: [i32; LANES],
    /// The instruction set the hand copies run with.
    isa: Isa,
    path: ExpmPath,
    /// `Some` exactly on the faer path.
    faer: Option<Box<FaerPath>>,
}

impl<T: Lane> AugmentedExpm<T> {
    /// Buffers for `A` of nx×nx and `N` of nx×m, computing with the best
    /// instruction set this processor has, on the production path.
    pub fn new(nx: usize, m: usize) -> Self {
        Self::with_isa(nx, m, Isa::detect())
    }

    /// As [`new`](Self::new) on a chosen instruction set (the hand paths give
    /// the same bits on every one). Panics if the processor lacks it.
    pub fn with_isa(nx: usize, m: usize, isa: Isa) -> Self {
        Self::with_path(nx, m, isa, ExpmPath::production(nx, m))
    }

    /// As [`with_isa`](Self::with_isa) on a chosen path (for measurements
    /// and tests). Panics if the processor lacks `isa`, or for
    /// [`ExpmPath::FixedSize`] on a shape without a fixed-size copy.
    pub fn with_path(nx: usize, m: usize, isa: Isa, path: ExpmPath) -> Self {
        assert!(isa.available(), "this processor has no {}", isa.as_str());
        assert!(T::WIDTH <= LANES);
        assert!(
            path != ExpmPath::FixedSize || ExpmPath::has_fixed_size(nx, m),
            "no fixed-size copy for nx = {nx}, m = {m}"
        );
        let dim = nx + m;
        let faer = (path == ExpmPath::Faer).then(|| {
            Box::new(FaerPath {
                bufs: Buffers::new(nx, dim),
                ops: FaerOps::new(nx, dim),
                m_in: vec![0.0; nx * dim],
                m_out: vec![0.0; nx * dim],
            })
        });
        let hand = if faer.is_some() { (0, 0) } else { (nx, dim) };
        AugmentedExpm {
            nx,
            dim,
            bufs: Buffers::new(hand.0, hand.1),
            squarings: [0; LANES],
            isa,
            path,
            faer,
        }
    }

    /// How many squarings the last call took in lane `l` (the scaling
    /// choice, for tests and diagnostics).
    pub fn squarings_of(&self, l: usize) -> i32 {
        self.squarings[l]
    }

    /// The number of columns, nx + m.
    pub fn dim(&self) -> usize {
        self.dim
    }
}

impl AugmentedExpm<f64> {
    /// How many squarings the last [`expm_augmented`] took.
    pub fn squarings(&self) -> i32 {
        self.squarings[0]
    }
}

/// Why each lane's exponential failed: bit sets, bit l for lane l.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LaneFailures {
    pub non_finite: u32,
    pub singular: u32,
}

impl LaneFailures {
    /// Lane `l`'s error, if it failed.
    pub fn of(&self, l: usize) -> Option<ExpmError> {
        if self.non_finite >> l & 1 == 1 {
            Some(ExpmError::NonFinite)
        } else if self.singular >> l & 1 == 1 {
            Some(ExpmError::SingularDenominator)
        } else {
            None
        }
    }
}

/// `z = x[:, :nx] · y` for top-row blocks (nx×dim, row-major): the top rows
/// of the product of two matrices with zero lower rows. Sums over k in
/// ascending order.
#[inline(always)]
fn mul_top<T: Lane>(nx: usize, dim: usize, x: &[T], y: &[T], z: &mut [T]) {
    for (z_row, x_row) in z.chunks_exact_mut(dim).zip(x.chunks_exact(dim)) {
        z_row.fill(T::zero());
        for (&xk, y_row) in x_row[..nx].iter().zip(y.chunks_exact(dim)) {
            for (zj, &yj) in z_row.iter_mut().zip(y_row) {
                *zj += xk * yj;
            }
        }
    }
}

/// The products and the solve an exponential is built from.
trait TopRowOps<T: Lane> {
    /// `z = x[:, :nx] · y` for top-row blocks (nx×dim, row-major).
    fn mul_top(&mut self, nx: usize, dim: usize, x: &[T], y: &[T], z: &mut [T]);
    /// Factors the n×n row-major `lu` (in place) and solves `lu · X = b`
    /// for the n×cols row-major `b` in place; returns the lanes whose
    /// pivot was zero or non-finite (their `b` is meaningless).
    fn factor_solve(
        &mut self,
        n: usize,
        cols: usize,
        lu: &mut [T],
        pivots: &mut [u32],
        b: &mut [T],
    ) -> u32;
}

/// The hand-written loops (any lane type).
struct Hand;

impl<T: Lane> TopRowOps<T> for Hand {
    #[inline(always)]
    fn mul_top(&mut self, nx: usize, dim: usize, x: &[T], y: &[T], z: &mut [T]) {
        mul_top(nx, dim, x, y, z)
    }
    #[inline(always)]
    fn factor_solve(
        &mut self,
        n: usize,
        cols: usize,
        lu: &mut [T],
        pivots: &mut [u32],
        b: &mut [T],
    ) -> u32 {
        let singular = lu_in_place(n, lu, pivots);
        lu_solve(n, cols, lu, pivots, b);
        singular
    }
}

/// faer's kernels and their scratch (one matrix).
struct FaerOps {
    /// The LU factors, column-major (faer's preferred layout).
    lu: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    stack: MemBuffer,
}

impl FaerOps {
    fn new(nx: usize, dim: usize) -> Self {
        let req =
            factor::lu_in_place_scratch::<usize, f64>(nx, nx, Par::Seq, Default::default()).or(
                solve::solve_in_place_scratch::<usize, f64>(nx, dim, Par::Seq),
            );
        let mut ops = FaerOps {
            lu: Mat::zeros(nx, nx),
            perm: vec![0; nx],
            perm_inv: vec![0; nx],
            stack: MemBuffer::new(req),
        };
        // faer's x86 kernels allocate a packing buffer per thread on their
        // first product; one product of this shape now keeps the hot loop
        // free of allocation on the thread that builds the workspace (a
        // workspace is built by the thread that uses it).
        let zeros = vec![0.0; nx * dim];
        ops.mul_top(nx, dim, &zeros, &zeros, &mut vec![0.0; nx * dim]);
        ops
    }
}

impl TopRowOps<f64> for FaerOps {
    fn mul_top(&mut self, nx: usize, dim: usize, x: &[f64], y: &[f64], z: &mut [f64]) {
        let x = MatRef::from_row_major_slice(x, nx, dim).subcols(0, nx);
        let y = MatRef::from_row_major_slice(y, nx, dim);
        let z = MatMut::from_row_major_slice_mut(z, nx, dim);
        matmul(z, Accum::Replace, x, y, 1.0, Par::Seq);
    }
    fn factor_solve(
        &mut self,
        n: usize,
        cols: usize,
        lu: &mut [f64],
        _: &mut [u32],
        b: &mut [f64],
    ) -> u32 {
        for i in 0..n {
            for j in 0..n {
                self.lu[(i, j)] = lu[i * n + j];
            }
        }
        let (_, perm) = factor::lu_in_place(
            self.lu.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(&mut self.stack),
            Default::default(),
        );
        if (0..n).any(|i| {
            let d = self.lu[(i, i)];
            d == 0.0 || !d.is_finite()
        }) {
            return 1;
        }
        solve::solve_in_place(
            self.lu.as_ref(),
            self.lu.as_ref(),
            perm,
            MatMut::from_row_major_slice_mut(b, n, cols).rb_mut(),
            Par::Seq,
            MemStack::new(&mut self.stack),
        );
        0
    }
}

/// The largest of column sums `sums` per lane (0 if none); NaN in a lane if
/// a sum is NaN there.
#[inline(always)]
fn largest<T: Lane>(sums: impl Iterator<Item = T>) -> T {
    let mut worst = T::zero();
    let mut nan = 0u32;
    for s in sums {
        for l in 0..T::WIDTH {
            if s.lane(l).is_nan() {
                nan |= 1 << l;
            }
        }
        worst = worst.max(s);
    }
    if nan != 0 {
        for l in 0..T::WIDTH {
            if nan >> l & 1 == 1 {
                worst.set_lane(l, f64::NAN);
            }
        }
    }
    worst
}

/// The 1-norm of a matrix given by its top rows (the lower rows zero); NaN
/// if an entry is NaN.
#[inline(always)]
fn one_norm_top<T: Lane>(dim: usize, x: &[T]) -> T {
    largest((0..dim).map(|j| {
        let mut s = T::zero();
        for v in x.iter().skip(j).step_by(dim) {
            s += v.abs();
        }
        s
    }))
}

/// `|| |M|^p ||_1` (p ≥ 1) for M given by its top rows: the largest entry
/// of `1ᵀ |M|^p`, the column sums of a non-negative matrix power. Since
/// |M|'s lower rows are zero, `1ᵀ |M|^p = w |M_top|` with
/// `w = 1ᵀ |A|^(p-1)` (length nx), which is what is iterated.
#[inline(always)]
fn abs_power_norm<T: Lane>(
    nx: usize,
    dim: usize,
    x: &[T],
    p: usize,
    w: &mut [T],
    next: &mut [T],
) -> T {
    let (w, next) = (&mut w[..nx], &mut next[..nx]);
    w.fill(T::cst(1.0));
    for _ in 1..p {
        next.fill(T::zero());
        for (&wi, x_row) in w.iter().zip(x.chunks_exact(dim)) {
            for (nj, xj) in next.iter_mut().zip(&x_row[..nx]) {
                *nj += wi * xj.abs();
            }
        }
        w.copy_from_slice(next);
    }
    (0..dim)
        .map(|j| {
            let mut s = T::zero();
            for (&wi, x_row) in w.iter().zip(x.chunks_exact(dim)) {
                s += wi * x_row[j].abs();
            }
            s
        })
        .fold(T::zero(), |a, s| a.max(s))
}

/// `dst = Σ c_k X_k + c_I [I 0]` over top-row blocks (nx×dim), the sums in
/// the terms' order; with `add`, `dst += ` that sum instead.
#[inline(always)]
fn lin_comb<T: Lane>(dim: usize, dst: &mut [T], terms: &[(f64, &[T])], identity: f64, add: bool) {
    for (idx, o) in dst.iter_mut().enumerate() {
        let (i, j) = (idx / dim, idx % dim);
        let mut s = T::cst(if i == j { identity } else { 0.0 });
        for (c, x) in terms {
            s += x[idx].scale(*c);
        }
        if add {
            *o += s;
        } else {
            *o = s;
        }
    }
}

/// One half of the Padé-13 numerator over top-row blocks:
/// `dst = A6 (h0 A6 + h1 A4 + h2 A2) + l0 A6 + l1 A4 + l2 A2 + c_I [I 0]`
/// (`scratch` holds the bracket).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pade_half<T: Lane>(
    ops: &mut impl TopRowOps<T>,
    nx: usize,
    dim: usize,
    (a2, a4, a6): (&[T], &[T], &[T]),
    high: [f64; 3],
    low: [f64; 3],
    identity: f64,
    scratch: &mut [T],
    dst: &mut [T],
) {
    lin_comb(
        dim,
        scratch,
        &[(high[0], a6), (high[1], a4), (high[2], a2)],
        0.0,
        false,
    );
    ops.mul_top(nx, dim, a6, scratch, dst);
    lin_comb(
        dim,
        dst,
        &[(low[0], a6), (low[1], a4), (low[2], a2)],
        identity,
        true,
    );
}

/// Squarings for each lane of the top rows `a` (nx×dim) of M: Al-Mohy and
/// Higham's choice from `d6, d8, d10` and `ℓ`, capped by Higham 2005's from
/// `||M||_1`. `a4, a6` hold the unscaled powers; `spare` is scratch of
/// nx×dim. Products are formed only when some lane needs them; each lane's
/// decision reads only its own values.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn squarings<T: Lane>(
    ops: &mut impl TopRowOps<T>,
    nx: usize,
    dim: usize,
    a: &[T],
    a4: &[T],
    a6: &[T],
    spare: &mut [T],
    row: &mut [T],
    next: &mut [T],
    s_out: &mut [i32; LANES],
) {
    let w = T::WIDTH;
    let norm = one_norm_top(dim, a);
    // Lanes still deciding, and each lane's cap.
    let mut open = 0u32;
    let mut cap = [0i32; LANES];
    for l in 0..w {
        s_out[l] = 0;
        let nl = norm.lane(l);
        // Higham 2005 needs no squaring when ||M||_1 ≤ θ13: the cap is 0.
        if nl > THETA13_2005 {
            cap[l] = (nl / THETA13_2005).log2().ceil() as i32;
            open |= 1 << l;
        }
    }
    if open == 0 {
        return;
    }
    let n6 = one_norm_top(dim, a6);
    ops.mul_top(nx, dim, a4, a4, spare);
    let n8 = one_norm_top(dim, spare);
    // η3 = max(d6, d8) ≤ θ13, compared without the roots.
    let mut rooted = 0u32;
    for l in 0..w {
        if open >> l & 1 == 1
            && !(n6.lane(l) <= THETA13_2009.powi(6) && n8.lane(l) <= THETA13_2009.powi(8))
        {
            rooted |= 1 << l;
        }
    }
    if rooted != 0 {
        ops.mul_top(nx, dim, a4, a6, spare);
        let n10 = one_norm_top(dim, spare);
        for l in 0..w {
            if rooted >> l & 1 == 1 {
                let (d6, d8) = (n6.lane(l).powf(1.0 / 6.0), n8.lane(l).powf(1.0 / 8.0));
                let d10 = n10.lane(l).powf(1.0 / 10.0);
                let eta = d6.max(d8).min(d8.max(d10));
                if eta > THETA13_2009 {
                    s_out[l] = (eta / THETA13_2009).log2().ceil() as i32;
                }
            }
        }
    }
    // ℓ(2^-s M, 13): extra squarings when M is far from normal, from
    // α = || |2^-s M|^27 ||_1 / (||2^-s M||_1 / |c27|). Since
    // || |M|^27 ||_1 ≤ ||A||_1^26 ||M||_1, ℓ = 0 without computing the
    // power when (2^-s ||A||_1)^26 ≤ u / |c27|.
    let u = f64::EPSILON / 2.0;
    let a_norm = largest((0..nx).map(|j| {
        let mut s = T::zero();
        for i in 0..nx {
            s += a[i * dim + j].abs();
        }
        s
    }));
    let mut bounded = 0u32;
    for l in 0..w {
        if open >> l & 1 == 1 {
            if s_out[l] >= cap[l] {
                s_out[l] = cap[l];
                open &= !(1 << l);
            } else if (a_norm.lane(l) * 0.5f64.powi(s_out[l])).powi(26) > u * ABS_C27_RECIP {
                bounded |= 1 << l;
            }
        }
    }
    if bounded != 0 {
        let abs27 = abs_power_norm(nx, dim, a, 27, row, next);
        for l in 0..w {
            if bounded >> l & 1 == 1 {
                let scale = 0.5f64.powi(s_out[l]);
                let alpha = abs27.lane(l) * scale.powi(27) / (norm.lane(l) * scale * ABS_C27_RECIP);
                if !alpha.is_finite() {
                    s_out[l] = cap[l];
                    continue;
                }
                if alpha > 0.0 {
                    let ell = ((alpha / u).log2() / 26.0).ceil();
                    if ell > 0.0 {
                        s_out[l] = s_out[l].saturating_add(ell.min(1e6) as i32);
                    }
                }
            }
        }
    }
    for l in 0..w {
        s_out[l] = s_out[l].min(cap[l]);
    }
}

/// Writes the top rows `[e^A, ∫_0^1 e^{As} ds N]` (nx×dim, row-major) of
/// `exp(M)` into `out`, given M's top rows `m_top = [A, N]` (nx×dim,
/// row-major). No allocation. Fails if `m_top` holds non-finite values or
/// the Padé denominator is singular.
pub fn expm_augmented(
    m_top: &[f64],
    out: &mut [f64],
    ws: &mut AugmentedExpm<f64>,
) -> Result<(), ExpmError> {
    let failed = dispatch(m_top, out, ws);
    match failed.of(0) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// [`expm_augmented`] of one matrix per lane: lane l of every entry is
/// matrix l. Returns which lanes failed, and why; the others hold exactly
/// what [`expm_augmented`] gives their matrix alone.
pub fn expm_augmented_lanes(
    m_top: &[Lanes<LANES>],
    out: &mut [Lanes<LANES>],
    ws: &mut AugmentedExpm<Lanes<LANES>>,
) -> LaneFailures {
    dispatch(m_top, out, ws)
}

/// Which compiled copy of the exponential a workspace runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExpmKernel {
    /// The instruction set the hand copies are compiled for (faer picks
    /// its own at run time).
    pub isa: Isa,
    /// The path: fixed-size, runtime-sized or faer.
    pub path: ExpmPath,
}

impl<T: Lane> AugmentedExpm<T> {
    /// The copy [`expm_augmented`] and [`expm_augmented_lanes`] run for this
    /// workspace's shape, path and instruction set.
    pub fn kernel(&self) -> ExpmKernel {
        ExpmKernel {
            isa: self.isa,
            path: self.path,
        }
    }
}

fn dispatch<T: Lane>(m_top: &[T], out: &mut [T], ws: &mut AugmentedExpm<T>) -> LaneFailures {
    let (bufs, s) = (&mut ws.bufs, &mut ws.squarings);
    if let Some(f) = ws.faer.as_deref_mut() {
        return faer_lane_by_lane(ws.nx, ws.dim, m_top, out, f, s);
    }
    // The common shapes get their own copy with the sizes as constants,
    // which LLVM unrolls and vectorises; every other shape gets the
    // runtime-sized copy; both once per instruction set. `avx512f` implies
    // FMA, but rustc never contracts `a * b + c` into a fused operation
    // (no fast-math), and nothing is reassociated, so every copy computes
    // the same bits.
    let on_fixed = ws.path == ExpmPath::FixedSize;
    macro_rules! shapes {
        ($fixed:ident, $sized:ident) => {
            match (ws.nx, ws.dim) {
                (4, 7) if on_fixed => $fixed::<T, 4, 7>(m_top, out, bufs, s),
                (6, 10) if on_fixed => $fixed::<T, 6, 10>(m_top, out, bufs, s),
                (12, 19) if on_fixed => $fixed::<T, 12, 19>(m_top, out, bufs, s),
                (nx, dim) => $sized::<T>(nx, dim, m_top, out, bufs, s),
            }
        };
    }
    match ws.isa {
        // SAFETY: `ws.isa` is only ever an instruction set this processor
        // has (`AugmentedExpm::with_path` asserts it).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { shapes!(fixed_avx512, sized_avx512) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { shapes!(fixed_avx2, sized_avx2) },
        _ => shapes!(fixed, sized_baseline),
    }
}

/// The faer path: each lane's matrix alone through faer's kernels (so a
/// lane's result is the bits of its matrix computed alone).
fn faer_lane_by_lane<T: Lane>(
    nx: usize,
    dim: usize,
    m_top: &[T],
    out: &mut [T],
    f: &mut FaerPath,
    squarings: &mut [i32; LANES],
) -> LaneFailures {
    let mut failed = LaneFailures::default();
    for l in 0..T::WIDTH {
        for (x, v) in f.m_in.iter_mut().zip(m_top) {
            *x = v.lane(l);
        }
        let mut s = [0; LANES];
        let r = sized(
            &mut f.ops,
            nx,
            dim,
            &f.m_in,
            &mut f.m_out,
            &mut f.bufs,
            &mut s,
        );
        squarings[l] = s[0];
        failed.non_finite |= (r.non_finite & 1) << l;
        failed.singular |= (r.singular & 1) << l;
        for (o, &x) in out.iter_mut().zip(&f.m_out) {
            o.set_lane(l, x);
        }
    }
    failed
}

per_isa! {
    /// [`sized`] at compile-time sizes: planar 2R and 3R arms and 6-joint arms.
    fn fixed / fixed_avx2 / fixed_avx512 [T: Lane, const NX: usize, const DIM: usize] (
        m_top: &[T],
        out: &mut [T],
        bufs: &mut Buffers<T>,
        s: &mut [i32; LANES],
    ) -> LaneFailures {
        sized(&mut Hand, NX, DIM, m_top, out, bufs, s)
    }
}

per_isa! {
    /// [`sized`] at runtime sizes ([`ExpmPath::RuntimeSized`]: measurements
    /// and tests; production takes faer where there is no fixed copy),
    /// compiled once per instruction set so that the inlined body is
    /// vectorised for it.
    fn sized_baseline / sized_avx2 / sized_avx512 [T: Lane] (
        nx: usize,
        dim: usize,
        m_top: &[T],
        out: &mut [T],
        bufs: &mut Buffers<T>,
        s: &mut [i32; LANES],
    ) -> LaneFailures {
        sized(&mut Hand, nx, dim, m_top, out, bufs, s)
    }
}

/// The exponential for nx×dim top rows, every lane of `T`.
#[inline(always)]
fn sized<T: Lane>(
    ops: &mut impl TopRowOps<T>,
    nx: usize,
    dim: usize,
    m_top: &[T],
    out: &mut [T],
    ws: &mut Buffers<T>,
    s: &mut [i32; LANES],
) -> LaneFailures {
    debug_assert!(m_top.len() == nx * dim && out.len() == nx * dim);
    let mut failed = LaneFailures::default();
    for v in m_top {
        failed.non_finite |= v.beyond(f64::MAX);
    }
    if failed.non_finite == (1u32 << T::WIDTH) - 1 {
        return failed;
    }
    ws.a.copy_from_slice(m_top);
    ops.mul_top(nx, dim, &ws.a, &ws.a, &mut ws.a2);
    ops.mul_top(nx, dim, &ws.a2, &ws.a2, &mut ws.a4);
    ops.mul_top(nx, dim, &ws.a4, &ws.a2, &mut ws.a6);
    squarings(
        ops,
        nx,
        dim,
        &ws.a,
        &ws.a4,
        &ws.a6,
        &mut ws.t1,
        &mut ws.row,
        &mut ws.row_next,
        s,
    );
    let most = s[..T::WIDTH].iter().copied().max().unwrap_or(0);
    if most > 0 {
        let scale = T::gather(|l| 0.5f64.powi(s[l]));
        for (a, &m) in ws.a.iter_mut().zip(m_top) {
            *a = m * scale;
        }
        ops.mul_top(nx, dim, &ws.a, &ws.a, &mut ws.a2);
        ops.mul_top(nx, dim, &ws.a2, &ws.a2, &mut ws.a4);
        ops.mul_top(nx, dim, &ws.a4, &ws.a2, &mut ws.a6);
    }
    let b = &B13;
    let powers = (&ws.a2[..], &ws.a4[..], &ws.a6[..]);
    // U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I].
    // The bracket W has lower rows [0, b1 I], so U's top rows are
    // A[:, :nx] W_top + [0, b1 N].
    pade_half(
        ops,
        nx,
        dim,
        powers,
        [b[13], b[11], b[9]],
        [b[7], b[5], b[3]],
        b[1],
        &mut ws.t1,
        &mut ws.t2,
    );
    ops.mul_top(nx, dim, &ws.a, &ws.t2, &mut ws.u);
    for i in 0..nx {
        for j in nx..dim {
            ws.u[i * dim + j] += ws.a[i * dim + j].scale(b[1]);
        }
    }
    // V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I
    // (lower rows [0, b0 I]).
    pade_half(
        ops,
        nx,
        dim,
        powers,
        [b[12], b[10], b[8]],
        [b[6], b[4], b[2]],
        b[0],
        &mut ws.t1,
        &mut ws.v,
    );
    // (V - U) R = V + U. With R's lower rows [0, I]:
    // P R_top = [V11 + U11, 2 U12], P = V11 - U11.
    for i in 0..nx {
        for j in 0..nx {
            let idx = i * dim + j;
            ws.lu[i * nx + j] = ws.v[idx] - ws.u[idx];
            out[idx] = ws.v[idx] + ws.u[idx];
        }
        for j in nx..dim {
            let idx = i * dim + j;
            out[idx] = ws.u[idx].scale(2.0);
        }
    }
    failed.singular =
        ops.factor_solve(nx, dim, &mut ws.lu, &mut ws.pivots, out) & !failed.non_finite;
    // Squarings: [R11, R12] -> [R11 R11, R11 R12 + R12], lane l s[l] times.
    for round in 0..most {
        ops.mul_top(nx, dim, out, out, &mut ws.t1);
        for i in 0..nx {
            for j in nx..dim {
                ws.t1[i * dim + j] += out[i * dim + j];
            }
        }
        if s[..T::WIDTH].iter().all(|&sl| sl > round) {
            out.copy_from_slice(&ws.t1);
        } else {
            let mut m = 0u32;
            for (l, &sl) in s.iter().enumerate().take(T::WIDTH) {
                m |= u32::from(sl > round) << l;
            }
            for (o, &t) in out.iter_mut().zip(&ws.t1) {
                *o = T::select(m, t, *o);
            }
        }
    }
    failed
}

/// LU with partial pivoting of the n×n row-major `a` in place, per lane
/// (unit lower L below the diagonal, U on and above); `swaps[k]` holds, for
/// each row i > k, the lanes whose pivot for column k is row i (swapped into
/// row k) at `swaps[k * n + i]`. The pivot is the first entry of largest
/// magnitude. Returns the lanes with a zero or non-finite pivot (singular;
/// their factors are meaningless).
#[inline(always)]
fn lu_in_place<T: Lane>(n: usize, a: &mut [T], swaps: &mut [u32]) -> u32 {
    let mut singular = 0u32;
    for k in 0..n {
        // Lane by lane the first row of largest |a[i][k]|, i ≥ k.
        let mut best = a[k * n + k].abs();
        let mut rows = [k; LANES];
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            let m = v.greater(best);
            best = T::select(m, v, best);
            for (l, r) in rows.iter_mut().enumerate().take(T::WIDTH) {
                if m >> l & 1 == 1 {
                    *r = i;
                }
            }
        }
        for i in k + 1..n {
            let mut m = 0u32;
            for (l, &r) in rows.iter().enumerate().take(T::WIDTH) {
                m |= u32::from(r == i) << l;
            }
            swaps[k * n + i] = m;
            if m != 0 {
                for j in 0..n {
                    let (x, y) = (a[k * n + j], a[i * n + j]);
                    a[k * n + j] = T::select(m, y, x);
                    a[i * n + j] = T::select(m, x, y);
                }
            }
        }
        let d = a[k * n + k];
        singular |= d.not_positive_finite() & (d.scale(-1.0)).not_positive_finite();
        for i in k + 1..n {
            let l = a[i * n + k] / d;
            a[i * n + k] = l;
            for j in k + 1..n {
                a[i * n + j] = a[i * n + j] - l * a[k * n + j];
            }
        }
    }
    singular
}

/// Solves `(L U) X = P B` in place for the n×cols row-major `b`, per lane.
#[inline(always)]
fn lu_solve<T: Lane>(n: usize, cols: usize, lu: &[T], swaps: &[u32], b: &mut [T]) {
    for k in 0..n {
        for i in k + 1..n {
            let m = swaps[k * n + i];
            if m != 0 {
                for j in 0..cols {
                    let (x, y) = (b[k * cols + j], b[i * cols + j]);
                    b[k * cols + j] = T::select(m, y, x);
                    b[i * cols + j] = T::select(m, x, y);
                }
            }
        }
    }
    for i in 0..n {
        for k in 0..i {
            let l = lu[i * n + k];
            for j in 0..cols {
                b[i * cols + j] = b[i * cols + j] - l * b[k * cols + j];
            }
        }
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            let u = lu[i * n + k];
            for j in 0..cols {
                b[i * cols + j] = b[i * cols + j] - u * b[k * cols + j];
            }
        }
        let d = lu[i * n + i];
        for j in 0..cols {
            b[i * cols + j] = b[i * cols + j] / d;
        }
    }
}
