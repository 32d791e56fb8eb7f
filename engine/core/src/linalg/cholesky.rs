//! Tiny dense solvers for the n×n (n ≤ 12) symmetric positive-definite systems
//! of the integration hot loop, on caller-provided row-major slices.
//!
//! At n = 2…6 a general library's machinery costs more than the
//! arithmetic, so the mass-matrix solves that run four times per RK4 step,
//! and those of the linearisation, live here, for one case (`f64`) or one
//! per lane.

use crate::num::Lane;

/// A matrix that should be symmetric positive definite is not: the first
/// non-positive (or non-finite) pivot of its factorisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the matrix is not positive definite (pivot {pivot} is not positive)")]
pub struct NotPositiveDefinite {
    /// Row of the failing pivot (0-based).
    pub pivot: usize,
}

/// In-place Cholesky `A = L Lᵀ` of the n×n row-major `a` (lower triangle
/// written with `L`). Fails with the index of the first non-positive pivot.
/// The one-lane instance of [`cholesky_lanes`]: the same operations.
#[inline]
pub fn cholesky_in_place(n: usize, a: &mut [f64]) -> Result<(), NotPositiveDefinite> {
    match cholesky_lanes(n, a) {
        0 => Ok(()),
        _ => Err(NotPositiveDefinite {
            pivot: first_bad_pivot(n, a),
        }),
    }
}

/// Solves `L Lᵀ x = b` in place, `l` from [`cholesky_in_place`] (the
/// one-lane instance of [`cholesky_solve_lanes`]).
#[inline]
pub fn cholesky_solve(n: usize, l: &[f64], b: &mut [f64]) {
    cholesky_solve_lanes(n, l, b)
}

/// The first diagonal entry of a factor that is not a positive finite
/// number: the failed pivot (the factorisation runs to the end, so every
/// later diagonal entry is NaN or meaningless, every earlier one positive).
fn first_bad_pivot(n: usize, a: &[f64]) -> usize {
    (0..n)
        .find(|&j| !(a[j * n + j] > 0.0) || !a[j * n + j].is_finite())
        .unwrap_or(n - 1)
}

/// Solves the SPD system `A x = b` in place (`a` is overwritten), failing
/// with the index of the first non-positive pivot. n = 1 and 2 take closed
/// forms (the hot path of planar arms; n = 2 by the determinant, one
/// division); larger n use [`cholesky_in_place`] and [`cholesky_solve`].
#[inline]
pub fn solve_spd(n: usize, a: &mut [f64], b: &mut [f64]) -> Result<(), NotPositiveDefinite> {
    match solve_spd_lanes(n, a, b) {
        0 => Ok(()),
        _ => {
            // Which pivot failed (the lane form only says that one did).
            let pivot = match n {
                1 => 0,
                2 if !(a[0] > 0.0) || !a[0].is_finite() => 0,
                2 => 1,
                _ => first_bad_pivot(n, a),
            };
            Err(NotPositiveDefinite { pivot })
        }
    }
}

/// [`solve_spd`] on every lane at once: the same operations per lane, run
/// to the end whatever a lane's pivots; returns the lanes whose matrix was
/// not positive definite (their `b` is meaningless).
#[inline(always)]
pub fn solve_spd_lanes<T: Lane>(n: usize, a: &mut [T], b: &mut [T]) -> u32 {
    match n {
        1 => {
            let bad = a[0].not_positive_finite();
            b[0] = b[0] / a[0];
            bad
        }
        2 => {
            // Symmetric 2×2 by its determinant: one division on the critical path.
            let det = a[0] * a[3] - a[1] * a[2];
            let bad = a[0].not_positive_finite() | det.not_positive_finite();
            let inv = T::cst(1.0) / det;
            let (b0, b1) = (b[0], b[1]);
            b[0] = (a[3] * b0 - a[1] * b1) * inv;
            b[1] = (a[0] * b1 - a[2] * b0) * inv;
            bad
        }
        _ => {
            let bad = cholesky_lanes(n, a);
            cholesky_solve_lanes(n, a, b);
            bad
        }
    }
}

/// [`cholesky_in_place`] on every lane, run to the end whatever a lane's
/// pivots; returns the lanes with a non-positive or non-finite pivot (their
/// factors are meaningless).
#[inline(always)]
pub fn cholesky_lanes<T: Lane>(n: usize, a: &mut [T]) -> u32 {
    let mut bad = 0;
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d = d - a[j * n + k] * a[j * n + k];
        }
        bad |= d.not_positive_finite();
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s = s - a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    bad
}

/// [`cholesky_solve`] on every lane.
#[inline(always)]
pub fn cholesky_solve_lanes<T: Lane>(n: usize, l: &[T], b: &mut [T]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s = s - l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s = s - l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_spd_system() {
        let a0 = [4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let x_true = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        for i in 0..3 {
            b[i] = (0..3).map(|j| a0[i * 3 + j] * x_true[j]).sum();
        }
        let mut l = a0;
        cholesky_in_place(3, &mut l).unwrap();
        cholesky_solve(3, &l, &mut b);
        for i in 0..3 {
            assert!((b[i] - x_true[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn solve_spd_agrees_with_cholesky_for_every_size() {
        for n in 1..=4 {
            // A = L Lᵀ + I with a fixed L: SPD.
            let mut a0 = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    a0[i * n + j] = (0..n)
                        .map(|k| {
                            (0.3 + i as f64 * 0.7 - k as f64 * 0.2)
                                * (0.3 + j as f64 * 0.7 - k as f64 * 0.2)
                        })
                        .sum::<f64>()
                        + if i == j { 1.0 } else { 0.0 };
                }
            }
            let b0: Vec<f64> = (0..n).map(|i| 1.0 - 0.5 * i as f64).collect();
            let (mut a, mut b) = (a0.clone(), b0.clone());
            solve_spd(n, &mut a, &mut b).unwrap();
            for i in 0..n {
                let r: f64 = (0..n).map(|j| a0[i * n + j] * b[j]).sum::<f64>() - b0[i];
                assert!(r.abs() < 1e-13, "n = {n}: residual {r}");
            }
        }
        assert_eq!(
            solve_spd(2, &mut [1.0, 2.0, 2.0, 1.0], &mut [1.0, 1.0]),
            Err(NotPositiveDefinite { pivot: 1 })
        );
        assert_eq!(
            solve_spd(1, &mut [0.0], &mut [1.0]),
            Err(NotPositiveDefinite { pivot: 0 })
        );
    }

    #[test]
    fn rejects_an_indefinite_matrix() {
        let mut a = [1.0, 2.0, 2.0, 1.0];
        assert_eq!(
            cholesky_in_place(2, &mut a),
            Err(NotPositiveDefinite { pivot: 1 })
        );
    }
}
