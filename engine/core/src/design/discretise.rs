//! Exact zero-order-hold discretisation of `Xdot = A X + B u + w` over T
//! (docs/model.md section 5): `X(k+1) = Φ X(k) + Γ u(k) + d` with `Φ = e^{AT}`,
//! `Γ = Ψ B`, `d = Ψ w`, `Ψ = ∫_0^T e^{As} ds`, read off the top block row of
//! `exp([[A, B, w], [0, 0, 0]] T)`, which is all
//! [`expm_augmented`](crate::expm_augmented) computes.

use crate::linalg::expm::ExpmError;
use crate::linalg::expm_augmented::{expm_augmented, AugmentedExpm};
use crate::num::Lane;

/// Buffers for one (state, input) size; after [`discretise`] the results are
/// read with [`phi`](Self::phi), [`gamma`](Self::gamma), [`d`](Self::d).
pub struct Discretiser {
    nx: usize,
    nu: usize,
    /// Columns of the augmented matrix, nx + nu + 1.
    dim: usize,
    /// The augmented matrix's top rows `[A, B, w] T` (nx×dim, row-major).
    augmented: Vec<f64>,
    /// The exponential's top rows `[Φ, Γ, d]` (nx×dim, row-major).
    exponential: Vec<f64>,
    expm: AugmentedExpm,
}

impl Discretiser {
    pub fn new(nx: usize, nu: usize) -> Self {
        let dim = nx + nu + 1;
        Discretiser {
            nx,
            nu,
            dim,
            augmented: vec![0.0; nx * dim],
            exponential: vec![0.0; nx * dim],
            expm: AugmentedExpm::new(nx, nu + 1),
        }
    }

    /// Φ(i, j).
    #[inline]
    pub fn phi(&self, i: usize, j: usize) -> f64 {
        self.exponential[i * self.dim + j]
    }

    /// Γ(i, j).
    #[inline]
    pub fn gamma(&self, i: usize, j: usize) -> f64 {
        self.exponential[i * self.dim + self.nx + j]
    }

    /// The exponential's top rows `[Φ, Γ, d]` (nx×(nx+nu+1), row-major).
    pub fn top_rows(&self) -> &[f64] {
        &self.exponential
    }

    /// d(i).
    #[inline]
    pub fn d(&self, i: usize) -> f64 {
        self.exponential[i * self.dim + self.nx + self.nu]
    }

    /// Discretises row-major `a` (nx×nx), `b` (nx×nu), `w` (nx) over `period`
    /// [s]. Fails if the exponential failed. No allocation.
    pub fn discretise(
        &mut self,
        a: &[f64],
        b: &[f64],
        w: &[f64],
        period: f64,
    ) -> Result<(), ExpmError> {
        augmented_top(self.nx, self.nu, a, b, w, period, &mut self.augmented);
        expm_augmented(&self.augmented, &mut self.exponential, &mut self.expm)
    }
}

/// The augmented matrix's top rows `[A, B, w] T` (nx×(nx+nu+1),
/// row-major) from row-major `a` (nx×nx), `b` (nx×nu), `w` (nx); one matrix,
/// or one per lane.
pub fn augmented_top<T: Lane>(
    nx: usize,
    nu: usize,
    a: &[T],
    b: &[T],
    w: &[T],
    period: T,
    top: &mut [T],
) {
    let dim = nx + nu + 1;
    for i in 0..nx {
        let row = &mut top[i * dim..(i + 1) * dim];
        for j in 0..nx {
            row[j] = a[i * nx + j] * period;
        }
        for j in 0..nu {
            row[nx + j] = b[i * nu + j] * period;
        }
        row[nx + nu] = w[i] * period;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_integrator_matches_closed_form() {
        // x'' = u + w: Φ = [[1, T], [0, 1]], Γ = [T^2/2, T], d = w [T^2/2, T].
        let t = 0.05;
        let w = 0.7;
        let mut z = Discretiser::new(2, 1);
        z.discretise(&[0.0, 1.0, 0.0, 0.0], &[0.0, 1.0], &[0.0, w], t)
            .unwrap();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        assert!(
            close(z.phi(0, 0), 1.0)
                && close(z.phi(0, 1), t)
                && close(z.phi(1, 0), 0.0)
                && close(z.phi(1, 1), 1.0)
        );
        assert!(close(z.gamma(0, 0), t * t / 2.0) && close(z.gamma(1, 0), t));
        assert!(close(z.d(0), w * t * t / 2.0) && close(z.d(1), w * t));
    }

    #[test]
    fn first_order_lag_matches_closed_form() {
        // x' = -a x + b u + w: Φ = e^{-aT}, Γ = b (1 - e^{-aT}) / a, d = w (1 - e^{-aT}) / a.
        for (a, t) in [(3.0, 0.05), (400.0, 0.05), (1e-3, 0.1)] {
            let (b, w) = (2.5, -0.4);
            let mut z = Discretiser::new(1, 1);
            z.discretise(&[-a], &[b], &[w], t).unwrap();
            let e = (-a * t).exp();
            let psi = -(-a * t).exp_m1() / a;
            assert!(
                (z.phi(0, 0) - e).abs() < 1e-14 * e.max(1e-300) + 1e-16,
                "a={a}"
            );
            assert!(
                (z.gamma(0, 0) - b * psi).abs() < 1e-13 * (b * psi).abs(),
                "a={a}"
            );
            assert!((z.d(0) - w * psi).abs() < 1e-13 * (w * psi).abs(), "a={a}");
        }
    }
}
