//! Tiny dense solvers for the n×n (n ≤ 12) symmetric positive-definite systems
//! of the integration hot loop, on caller-provided row-major slices.
//!
//! faer handles the larger design-time algebra (matrix exponential); at
//! n = 2…6 its general machinery costs more than the arithmetic, so the
//! mass-matrix solves that run four times per RK4 step live here.

/// In-place Cholesky `A = L Lᵀ` of the n×n row-major `a` (lower triangle
/// written with `L`). Fails with the index of the first non-positive pivot.
pub fn cholesky_in_place(n: usize, a: &mut [f64]) -> Result<(), usize> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0) || !d.is_finite() {
            return Err(j);
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place, `l` from [`cholesky_in_place`].
pub fn cholesky_solve(n: usize, l: &[f64], b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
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
    fn rejects_an_indefinite_matrix() {
        let mut a = [1.0, 2.0, 2.0, 1.0];
        assert_eq!(cholesky_in_place(2, &mut a), Err(1));
    }
}
