//! Matrix exponential by scaling and squaring with the degree-13 Padé
//! approximant (Higham 2005, "The scaling and squaring method for the matrix
//! exponential revisited", Algorithm 2.3 with m = 13 throughout), on faer
//! matrices held in a reusable [`ExpmWorkspace`], for any square matrix.
//!
//! The designs use `expm_augmented` (expm_augmented.rs), which exploits the augmented
//! matrix's structure and scales by Al-Mohy and Higham (2009); this dense
//! exponential is the reference `tests/discretisation.rs` holds it to.
//!
//! Always using m = 13 (rather than picking 3…9 for small norms) keeps one code
//! path; it is at least as accurate, only a few products slower.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::linalg::matmul::matmul;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Padé-13 coefficients b_0 … b_13.
pub(crate) const B13: [f64; 14] = [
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
/// Largest 1-norm for which Padé-13 without scaling meets unit roundoff.
pub(crate) const THETA13: f64 = 5.371920351148152;

/// Why a matrix exponential could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ExpmError {
    #[error("the matrix holds non-finite values")]
    NonFinite,
    #[error("the Padé denominator is singular")]
    SingularDenominator,
}

/// Preallocated buffers for `expm` of one matrix size.
pub struct ExpmWorkspace {
    dim: usize,
    a: Mat<f64>,
    a2: Mat<f64>,
    a4: Mat<f64>,
    a6: Mat<f64>,
    u: Mat<f64>,
    v: Mat<f64>,
    tmp: Mat<f64>,
    tmp2: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    stack: MemBuffer,
}

impl ExpmWorkspace {
    pub fn new(dim: usize) -> Self {
        let req =
            factor::lu_in_place_scratch::<usize, f64>(dim, dim, Par::Seq, Default::default()).or(
                solve::solve_in_place_scratch::<usize, f64>(dim, dim, Par::Seq),
            );
        let z = || Mat::<f64>::zeros(dim, dim);
        ExpmWorkspace {
            dim,
            a: z(),
            a2: z(),
            a4: z(),
            a6: z(),
            u: z(),
            v: z(),
            tmp: z(),
            tmp2: z(),
            perm: vec![0; dim],
            perm_inv: vec![0; dim],
            stack: MemBuffer::new(req),
        }
    }

    pub fn dim(&self) -> usize {
        self.dim
    }
}

/// The 1-norm (largest column sum of magnitudes); NaN if any entry is NaN
/// (`f64::max` alone would drop it).
fn one_norm(m: MatRef<'_, f64>) -> f64 {
    (0..m.ncols())
        .map(|j| (0..m.nrows()).map(|i| m[(i, j)].abs()).sum::<f64>())
        .fold(0.0, |a: f64, s| {
            if a.is_nan() || s.is_nan() {
                f64::NAN
            } else {
                a.max(s)
            }
        })
}

/// `dst = Σ c_k M_k + c_I I` for matrices of one size (the sums in the
/// terms' order, column by column over contiguous storage).
fn lin_comb(mut dst: MatMut<'_, f64>, terms: &[(f64, MatRef<'_, f64>)], identity: f64) {
    let n = dst.nrows();
    for j in 0..n {
        let out = column_mut(&mut dst, j);
        for (i, o) in out.iter_mut().enumerate() {
            *o = if i == j { identity } else { 0.0 };
        }
        for (c, m) in terms {
            let col = column(m, j);
            for i in 0..n {
                out[i] += c * col[i];
            }
        }
    }
}

/// Column `j` of a column-major matrix as a slice.
#[inline(always)]
fn column<'a>(m: &MatRef<'a, f64>, j: usize) -> &'a [f64] {
    m.col(j)
        .try_as_col_major()
        .expect("workspace matrices are column-major")
        .as_slice()
}

#[inline(always)]
fn column_mut<'a>(m: &'a mut MatMut<'_, f64>, j: usize) -> &'a mut [f64] {
    m.rb_mut()
        .col_mut(j)
        .try_as_col_major_mut()
        .expect("workspace matrices are column-major")
        .as_slice_mut()
}

/// Writes `exp(m)` into `out` (both dim×dim). No allocation. Fails if `m`
/// holds non-finite values or the Padé denominator is singular.
pub fn expm(
    m: MatRef<'_, f64>,
    mut out: MatMut<'_, f64>,
    ws: &mut ExpmWorkspace,
) -> Result<(), ExpmError> {
    let n = ws.dim;
    debug_assert!(m.nrows() == n && m.ncols() == n);
    let norm = one_norm(m);
    if !norm.is_finite() {
        return Err(ExpmError::NonFinite);
    }
    let s = if norm > THETA13 {
        (norm / THETA13).log2().ceil() as i32
    } else {
        0
    };
    let scale = 0.5f64.powi(s);
    for j in 0..n {
        for i in 0..n {
            ws.a[(i, j)] = m[(i, j)] * scale;
        }
    }
    let b = &B13;
    matmul(
        ws.a2.as_mut(),
        Accum::Replace,
        ws.a.as_ref(),
        ws.a.as_ref(),
        1.0,
        Par::Seq,
    );
    matmul(
        ws.a4.as_mut(),
        Accum::Replace,
        ws.a2.as_ref(),
        ws.a2.as_ref(),
        1.0,
        Par::Seq,
    );
    matmul(
        ws.a6.as_mut(),
        Accum::Replace,
        ws.a4.as_ref(),
        ws.a2.as_ref(),
        1.0,
        Par::Seq,
    );
    // U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I]
    lin_comb(
        ws.tmp.as_mut(),
        &[
            (b[13], ws.a6.as_ref()),
            (b[11], ws.a4.as_ref()),
            (b[9], ws.a2.as_ref()),
        ],
        0.0,
    );
    lin_comb(
        ws.tmp2.as_mut(),
        &[
            (b[7], ws.a6.as_ref()),
            (b[5], ws.a4.as_ref()),
            (b[3], ws.a2.as_ref()),
        ],
        b[1],
    );
    matmul(
        ws.tmp2.as_mut(),
        Accum::Add,
        ws.a6.as_ref(),
        ws.tmp.as_ref(),
        1.0,
        Par::Seq,
    );
    matmul(
        ws.u.as_mut(),
        Accum::Replace,
        ws.a.as_ref(),
        ws.tmp2.as_ref(),
        1.0,
        Par::Seq,
    );
    // V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I
    lin_comb(
        ws.tmp.as_mut(),
        &[
            (b[12], ws.a6.as_ref()),
            (b[10], ws.a4.as_ref()),
            (b[8], ws.a2.as_ref()),
        ],
        0.0,
    );
    lin_comb(
        ws.v.as_mut(),
        &[
            (b[6], ws.a6.as_ref()),
            (b[4], ws.a4.as_ref()),
            (b[2], ws.a2.as_ref()),
        ],
        b[0],
    );
    matmul(
        ws.v.as_mut(),
        Accum::Add,
        ws.a6.as_ref(),
        ws.tmp.as_ref(),
        1.0,
        Par::Seq,
    );
    // (V - U) R = (V + U)
    lin_comb(
        ws.tmp.as_mut(),
        &[(1.0, ws.v.as_ref()), (-1.0, ws.u.as_ref())],
        0.0,
    );
    lin_comb(
        out.rb_mut(),
        &[(1.0, ws.v.as_ref()), (1.0, ws.u.as_ref())],
        0.0,
    );
    let stack = MemStack::new(&mut ws.stack);
    let (_, perm) = factor::lu_in_place(
        ws.tmp.as_mut(),
        &mut ws.perm,
        &mut ws.perm_inv,
        Par::Seq,
        stack,
        Default::default(),
    );
    for i in 0..n {
        if ws.tmp[(i, i)] == 0.0 || !ws.tmp[(i, i)].is_finite() {
            return Err(ExpmError::SingularDenominator);
        }
    }
    let stack = MemStack::new(&mut ws.stack);
    solve::solve_in_place(
        ws.tmp.as_ref(),
        ws.tmp.as_ref(),
        perm,
        out.rb_mut(),
        Par::Seq,
        stack,
    );
    for _ in 0..s {
        matmul(
            ws.tmp2.as_mut(),
            Accum::Replace,
            out.rb(),
            out.rb(),
            1.0,
            Par::Seq,
        );
        out.copy_from(ws.tmp2.as_ref());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn expm_of(rows: &[&[f64]]) -> Mat<f64> {
        let n = rows.len();
        let m = Mat::from_fn(n, n, |i, j| rows[i][j]);
        let mut out = Mat::zeros(n, n);
        let mut ws = ExpmWorkspace::new(n);
        expm(m.as_ref(), out.as_mut(), &mut ws).unwrap();
        out
    }

    /// Truncated Taylor series Σ M^k / k! (converges fast for a small norm).
    fn taylor(rows: &[&[f64]], terms: usize) -> Mat<f64> {
        let n = rows.len();
        let m = Mat::from_fn(n, n, |i, j| rows[i][j]);
        let mut term = Mat::<f64>::identity(n, n);
        let mut sum = term.clone();
        for k in 1..terms {
            term = &term * &m * (1.0 / k as f64);
            sum = &sum + &term;
        }
        sum
    }

    #[test]
    fn matches_taylor_series_on_a_small_norm_matrix() {
        let rows: [&[f64]; 4] = [
            &[0.1, -0.3, 0.05, 0.0],
            &[0.2, -0.1, 0.0, 0.4],
            &[0.0, 0.1, 0.3, -0.2],
            &[0.05, 0.0, -0.1, 0.0],
        ];
        let e = expm_of(&rows);
        let t = taylor(&rows, 30);
        for i in 0..4 {
            for j in 0..4 {
                assert!(
                    (e[(i, j)] - t[(i, j)]).abs() < 1e-15,
                    "({i},{j}) {} vs {}",
                    e[(i, j)],
                    t[(i, j)]
                );
            }
        }
    }

    #[test]
    fn rotation_generator_with_large_norm_needs_scaling() {
        // exp([[0, w], [-w, 0]]) = [[cos w, sin w], [-sin w, cos w]], norm 40 forces s > 0.
        let w = 40.0;
        let e = expm_of(&[&[0.0, w], &[-w, 0.0]]);
        assert!((e[(0, 0)] - w.cos()).abs() < 1e-12);
        assert!((e[(0, 1)] - w.sin()).abs() < 1e-12);
        assert!((e[(1, 0)] + w.sin()).abs() < 1e-12);
    }

    #[test]
    fn rejects_non_finite_input() {
        let n = 2;
        let m = Mat::from_fn(n, n, |i, j| if i == j { f64::NAN } else { 0.0 });
        let mut out = Mat::zeros(n, n);
        assert_eq!(
            expm(m.as_ref(), out.as_mut(), &mut ExpmWorkspace::new(n)),
            Err(ExpmError::NonFinite)
        );
    }
}
