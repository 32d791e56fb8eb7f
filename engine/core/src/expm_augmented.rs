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

use crate::expm::ExpmError;
use crate::lanes::Isa;

/// Padé-13 coefficients b_0 … b_13 (Higham 2005).
const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];
/// θ13 of Al-Mohy and Higham (2009) for the `d_k` bound.
const THETA13_2009: f64 = 4.25;
/// θ13 of Higham (2005) for the 1-norm bound (the cap on the squarings).
const THETA13_2005: f64 = 5.371920351148152;
/// `1 / |c_27|`, the reciprocal of the leading coefficient of the Padé-13
/// backward error series (as tabulated by Al-Mohy and Higham).
const ABS_C27_RECIP: f64 = 1.1325077560602111e35;

/// Buffers for the exponential of one (nx, m) shape.
pub struct AugmentedExpm {
    nx: usize,
    dim: usize,
    /// The scaled top rows of M, nx×dim; then the powers' top rows.
    a: Vec<f64>,
    a2: Vec<f64>,
    a4: Vec<f64>,
    a6: Vec<f64>,
    t1: Vec<f64>,
    t2: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    /// The nx×nx LU factors of the denominator's top-left block.
    lu: Vec<f64>,
    pivots: Vec<usize>,
    /// Two row vectors of length dim for `|| |M|^27 ||_1`.
    row: Vec<f64>,
    row_next: Vec<f64>,
    /// Squarings the last call took.
    squarings: i32,
    /// The instruction set the fixed-size copies run with.
    isa: Isa,
}

impl AugmentedExpm {
    /// Buffers for `A` of nx×nx and `N` of nx×m, computing with the best
    /// instruction set this processor has.
    pub fn new(nx: usize, m: usize) -> Self {
        Self::with_isa(nx, m, Isa::detect())
    }

    /// As [`new`](Self::new) on a chosen instruction set (the results are
    /// the same bits on every one). Panics if the processor lacks it.
    pub fn with_isa(nx: usize, m: usize, isa: Isa) -> Self {
        assert!(isa.available(), "this processor has no {}", isa.as_str());
        let dim = nx + m;
        let top = || vec![0.0; nx * dim];
        AugmentedExpm {
            nx,
            dim,
            a: top(),
            a2: top(),
            a4: top(),
            a6: top(),
            t1: top(),
            t2: top(),
            u: top(),
            v: top(),
            lu: vec![0.0; nx * nx],
            pivots: vec![0; nx],
            row: vec![0.0; dim],
            row_next: vec![0.0; dim],
            squarings: 0,
            isa,
        }
    }

    /// How many squarings the last [`expm_augmented`] took (the scaling
    /// choice, for tests and diagnostics).
    pub fn squarings(&self) -> i32 {
        self.squarings
    }

    /// The number of columns, nx + m.
    pub fn dim(&self) -> usize {
        self.dim
    }
}

/// `z = x[:, :nx] · y` for top-row blocks (nx×dim, row-major): the top rows
/// of the product of two matrices with zero lower rows. Sums over k in
/// ascending order.
#[inline(always)]
fn mul_top(nx: usize, dim: usize, x: &[f64], y: &[f64], z: &mut [f64]) {
    for (z_row, x_row) in z.chunks_exact_mut(dim).zip(x.chunks_exact(dim)) {
        z_row.fill(0.0);
        for (xk, y_row) in x_row[..nx].iter().zip(y.chunks_exact(dim)) {
            for (zj, yj) in z_row.iter_mut().zip(y_row) {
                *zj += xk * yj;
            }
        }
    }
}

/// The 1-norm of a matrix given by its top rows (the lower rows zero); NaN
/// if an entry is NaN.
#[inline(always)]
fn one_norm_top(dim: usize, x: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for j in 0..dim {
        let s: f64 = x.iter().skip(j).step_by(dim).map(|v| v.abs()).sum();
        if s.is_nan() {
            return f64::NAN;
        }
        worst = worst.max(s);
    }
    worst
}

/// `|| |M|^p ||_1` (p ≥ 1) for M given by its top rows: the largest entry
/// of `1ᵀ |M|^p`, the column sums of a non-negative matrix power. Since
/// |M|'s lower rows are zero, `1ᵀ |M|^p = w |M_top|` with
/// `w = 1ᵀ |A|^(p-1)` (length nx), which is what is iterated.
#[inline(always)]
fn abs_power_norm(
    nx: usize,
    dim: usize,
    x: &[f64],
    p: usize,
    w: &mut [f64],
    next: &mut [f64],
) -> f64 {
    let (w, next) = (&mut w[..nx], &mut next[..nx]);
    w.fill(1.0);
    for _ in 1..p {
        next.fill(0.0);
        for (wi, x_row) in w.iter().zip(x.chunks_exact(dim)) {
            for (nj, xj) in next.iter_mut().zip(&x_row[..nx]) {
                *nj += wi * xj.abs();
            }
        }
        w.copy_from_slice(next);
    }
    (0..dim)
        .map(|j| {
            w.iter()
                .zip(x.chunks_exact(dim))
                .map(|(wi, x_row)| wi * x_row[j].abs())
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

/// `dst = Σ c_k X_k + c_I [I 0]` over top-row blocks, the sums in the
/// terms' order.
#[inline(always)]
fn lin_comb(nx: usize, dim: usize, dst: &mut [f64], terms: &[(f64, &[f64])], identity: f64) {
    for (idx, o) in dst.iter_mut().enumerate() {
        let (i, j) = (idx / dim, idx % dim);
        let mut s = if i == j && i < nx { identity } else { 0.0 };
        for (c, x) in terms {
            s += c * x[idx];
        }
        *o = s;
    }
}

/// Squarings for the top rows `a` (nx×dim) of M: Al-Mohy and Higham's
/// choice from `d6, d8, d10` and `ℓ`, capped by Higham 2005's from `||M||_1`.
/// `a2, a4, a6` hold the unscaled powers; `spare` is scratch of nx×dim.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn squarings(
    nx: usize,
    dim: usize,
    a: &[f64],
    a4: &[f64],
    a6: &[f64],
    spare: &mut [f64],
    row: &mut [f64],
    next: &mut [f64],
) -> i32 {
    let norm = one_norm_top(dim, a);
    if !(norm > THETA13_2005) {
        // Higham 2005 needs no squaring, which caps the count at 0.
        return 0;
    }
    let cap = (norm / THETA13_2005).log2().ceil() as i32;
    let n6 = one_norm_top(dim, a6);
    mul_top(nx, dim, a4, a4, spare);
    let n8 = one_norm_top(dim, spare);
    // η3 = max(d6, d8) ≤ θ13, compared without the roots.
    let mut s = if n6 <= THETA13_2009.powi(6) && n8 <= THETA13_2009.powi(8) {
        0
    } else {
        let (d6, d8) = (n6.powf(1.0 / 6.0), n8.powf(1.0 / 8.0));
        mul_top(nx, dim, a4, a6, spare);
        let d10 = one_norm_top(dim, spare).powf(1.0 / 10.0);
        let eta = d6.max(d8).min(d8.max(d10));
        if eta > THETA13_2009 {
            (eta / THETA13_2009).log2().ceil() as i32
        } else {
            0
        }
    };
    if s >= cap {
        return cap;
    }
    // ℓ(2^-s M, 13): extra squarings when M is far from normal, from
    // α = || |2^-s M|^27 ||_1 / (||2^-s M||_1 / |c27|). Since
    // || |M|^27 ||_1 ≤ ||A||_1^26 ||M||_1, ℓ = 0 without computing the
    // power when (2^-s ||A||_1)^26 ≤ u / |c27|.
    let scale = 0.5f64.powi(s);
    let u = f64::EPSILON / 2.0;
    let a_norm = (0..nx)
        .map(|j| (0..nx).map(|i| a[i * dim + j].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    if (a_norm * scale).powi(26) > u * ABS_C27_RECIP {
        let abs27 = abs_power_norm(nx, dim, a, 27, row, next) * scale.powi(27);
        let alpha = abs27 / (norm * scale * ABS_C27_RECIP);
        if !alpha.is_finite() {
            return cap;
        }
        if alpha > 0.0 {
            let ell = ((alpha / u).log2() / 26.0).ceil();
            if ell > 0.0 {
                s = s.saturating_add(ell.min(1e6) as i32);
            }
        }
    }
    s.min(cap)
}

/// Writes the top rows `[e^A, ∫_0^1 e^{As} ds N]` (nx×dim, row-major) of
/// `exp(M)` into `out`, given M's top rows `m_top = [A, N]` (nx×dim,
/// row-major). No allocation. Fails if `m_top` holds non-finite values or
/// the Padé denominator is singular.
pub fn expm_augmented(
    m_top: &[f64],
    out: &mut [f64],
    ws: &mut AugmentedExpm,
) -> Result<(), ExpmError> {
    // The common shapes get their own copy with the sizes as constants,
    // which LLVM unrolls and vectorises, once per instruction set. No FMA
    // is enabled and nothing is reassociated, so every copy computes the
    // same bits.
    macro_rules! shapes {
        ($f:ident) => {
            match (ws.nx, ws.dim) {
                (4, 7) => $f::<4, 7>(m_top, out, ws),
                (6, 10) => $f::<6, 10>(m_top, out, ws),
                (12, 19) => $f::<12, 19>(m_top, out, ws),
                (nx, dim) => sized(nx, dim, m_top, out, ws),
            }
        };
    }
    match ws.isa {
        // SAFETY: `ws.isa` is only ever an instruction set this processor
        // has (`AugmentedExpm::with_isa` checks).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { shapes!(fixed_avx512) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { shapes!(fixed_avx2) },
        _ => shapes!(fixed),
    }
}

/// [`sized`] at compile-time sizes: planar 2R and 3R arms and 6-joint arms.
fn fixed<const NX: usize, const DIM: usize>(
    m_top: &[f64],
    out: &mut [f64],
    ws: &mut AugmentedExpm,
) -> Result<(), ExpmError> {
    sized(NX, DIM, m_top, out, ws)
}

/// [`fixed`] compiled for AVX2 (without FMA).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn fixed_avx2<const NX: usize, const DIM: usize>(
    m_top: &[f64],
    out: &mut [f64],
    ws: &mut AugmentedExpm,
) -> Result<(), ExpmError> {
    sized(NX, DIM, m_top, out, ws)
}

/// [`fixed`] compiled for AVX-512 (F, DQ, VL; without FMA).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
fn fixed_avx512<const NX: usize, const DIM: usize>(
    m_top: &[f64],
    out: &mut [f64],
    ws: &mut AugmentedExpm,
) -> Result<(), ExpmError> {
    sized(NX, DIM, m_top, out, ws)
}

/// [`expm_augmented`] for nx×dim top rows.
#[inline(always)]
fn sized(
    nx: usize,
    dim: usize,
    m_top: &[f64],
    out: &mut [f64],
    ws: &mut AugmentedExpm,
) -> Result<(), ExpmError> {
    debug_assert!(m_top.len() == nx * dim && out.len() == nx * dim);
    if m_top.iter().any(|v| !v.is_finite()) {
        return Err(ExpmError::NonFinite);
    }
    ws.a.copy_from_slice(m_top);
    mul_top(nx, dim, &ws.a, &ws.a, &mut ws.a2);
    mul_top(nx, dim, &ws.a2, &ws.a2, &mut ws.a4);
    mul_top(nx, dim, &ws.a4, &ws.a2, &mut ws.a6);
    let s = squarings(
        nx,
        dim,
        &ws.a,
        &ws.a4,
        &ws.a6,
        &mut ws.t1,
        &mut ws.row,
        &mut ws.row_next,
    );
    if s > 0 {
        let scale = 0.5f64.powi(s);
        for (a, m) in ws.a.iter_mut().zip(m_top) {
            *a = m * scale;
        }
        mul_top(nx, dim, &ws.a, &ws.a, &mut ws.a2);
        mul_top(nx, dim, &ws.a2, &ws.a2, &mut ws.a4);
        mul_top(nx, dim, &ws.a4, &ws.a2, &mut ws.a6);
    }
    ws.squarings = s;
    let b = &B13;
    // U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I].
    // The bracket W has lower rows [0, b1 I], so U's top rows are
    // A[:, :nx] W_top + [0, b1 N].
    lin_comb(
        nx,
        dim,
        &mut ws.t1,
        &[(b[13], &ws.a6), (b[11], &ws.a4), (b[9], &ws.a2)],
        0.0,
    );
    mul_top(nx, dim, &ws.a6, &ws.t1, &mut ws.t2);
    for (idx, w) in ws.t2.iter_mut().enumerate() {
        let (i, j) = (idx / dim, idx % dim);
        let mut l = if i == j { b[1] } else { 0.0 };
        l += b[7] * ws.a6[idx];
        l += b[5] * ws.a4[idx];
        l += b[3] * ws.a2[idx];
        *w += l;
    }
    mul_top(nx, dim, &ws.a, &ws.t2, &mut ws.u);
    for i in 0..nx {
        for j in nx..dim {
            ws.u[i * dim + j] += b[1] * ws.a[i * dim + j];
        }
    }
    // V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I
    // (lower rows [0, b0 I]).
    lin_comb(
        nx,
        dim,
        &mut ws.t1,
        &[(b[12], &ws.a6), (b[10], &ws.a4), (b[8], &ws.a2)],
        0.0,
    );
    mul_top(nx, dim, &ws.a6, &ws.t1, &mut ws.v);
    for (idx, v) in ws.v.iter_mut().enumerate() {
        let (i, j) = (idx / dim, idx % dim);
        let mut l = if i == j { b[0] } else { 0.0 };
        l += b[6] * ws.a6[idx];
        l += b[4] * ws.a4[idx];
        l += b[2] * ws.a2[idx];
        *v += l;
    }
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
            out[idx] = 2.0 * ws.u[idx];
        }
    }
    lu_in_place(nx, &mut ws.lu, &mut ws.pivots)?;
    lu_solve(nx, dim, &ws.lu, &ws.pivots, out);
    // Squarings: [R11, R12] -> [R11 R11, R11 R12 + R12].
    for _ in 0..s {
        mul_top(nx, dim, out, out, &mut ws.t1);
        for i in 0..nx {
            for j in nx..dim {
                ws.t1[i * dim + j] += out[i * dim + j];
            }
        }
        out.copy_from_slice(&ws.t1);
    }
    Ok(())
}

/// LU with partial pivoting of the n×n row-major `a` in place (unit lower
/// L below the diagonal, U on and above); `pivots[k]` is the row swapped
/// into row k. The pivot is the first entry of largest magnitude.
#[inline(always)]
fn lu_in_place(n: usize, a: &mut [f64], pivots: &mut [usize]) -> Result<(), ExpmError> {
    for k in 0..n {
        let mut p = k;
        for i in k + 1..n {
            if a[i * n + k].abs() > a[p * n + k].abs() {
                p = i;
            }
        }
        pivots[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let d = a[k * n + k];
        if d == 0.0 || !d.is_finite() {
            return Err(ExpmError::SingularDenominator);
        }
        for i in k + 1..n {
            let l = a[i * n + k] / d;
            a[i * n + k] = l;
            for j in k + 1..n {
                a[i * n + j] -= l * a[k * n + j];
            }
        }
    }
    Ok(())
}

/// Solves `(L U) X = P B` in place for the n×cols row-major `b`.
#[inline(always)]
fn lu_solve(n: usize, cols: usize, lu: &[f64], pivots: &[usize], b: &mut [f64]) {
    for k in 0..n {
        let p = pivots[k];
        if p != k {
            for j in 0..cols {
                b.swap(k * cols + j, p * cols + j);
            }
        }
    }
    for i in 0..n {
        for k in 0..i {
            let l = lu[i * n + k];
            for j in 0..cols {
                b[i * cols + j] -= l * b[k * cols + j];
            }
        }
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            let u = lu[i * n + k];
            for j in 0..cols {
                b[i * cols + j] -= u * b[k * cols + j];
            }
        }
        let d = lu[i * n + i];
        for j in 0..cols {
            b[i * cols + j] /= d;
        }
    }
}
