//! Classic fixed-step fourth-order Runge–Kutta with caller-owned stage
//! buffers, generic over the lane type ([`crate::Lane`]): one state, or one
//! state per lane of a batch, with the same operations either way.

use crate::num::Lane;

/// A right-hand side `xdot = f(x)` for [`Rk4::step`]; returns the lanes
/// (bit set, [`crate::Lane`]) where it failed, 0 when none did. A trait
/// rather than a closure so that it is inlined into the batched loop and
/// compiled for its instruction set.
pub trait Derivative<T> {
    fn eval(&mut self, x: &[T], xdot: &mut [T]) -> u32;
}

/// Any `FnMut(x, xdot) -> failed lanes` is a right-hand side (for one-off
/// uses; the hot loop's are structs, inlined for certain).
impl<T, F: FnMut(&[T], &mut [T]) -> u32> Derivative<T> for F {
    #[inline(always)]
    fn eval(&mut self, x: &[T], xdot: &mut [T]) -> u32 {
        self(x, xdot)
    }
}

/// Stage buffers for RK4 on states up to `capacity` long.
pub struct Rk4<T = f64> {
    k1: Vec<T>,
    k2: Vec<T>,
    k3: Vec<T>,
    k4: Vec<T>,
    tmp: Vec<T>,
}

impl<T: Lane> Rk4<T> {
    pub fn new(capacity: usize) -> Self {
        let z = || vec![T::zero(); capacity];
        Rk4 {
            k1: z(),
            k2: z(),
            k3: z(),
            k4: z(),
            tmp: z(),
        }
    }

    /// Advances `x` by one step `h` of `xdot = f(x)`; returns the lanes
    /// where a stage failed (every stage runs). No allocation. The stages
    /// are a loop around one call of `f`, so that `f` is inlined once.
    #[inline(always)]
    pub fn step<F: Derivative<T>>(&mut self, x: &mut [T], h: f64, f: &mut F) -> u32 {
        let n = x.len();
        let (k1, k2, k3, k4, tmp) = (
            &mut self.k1[..n],
            &mut self.k2[..n],
            &mut self.k3[..n],
            &mut self.k4[..n],
            &mut self.tmp[..n],
        );
        // `0.5 * h * k` is `(0.5 h) k`: the products below keep that order.
        let half = 0.5 * h;
        let mut bad = 0;
        for stage in 0..4 {
            let (input, out): (&[T], &mut [T]) = match stage {
                0 => (x, &mut *k1),
                1 => (tmp, &mut *k2),
                2 => (tmp, &mut *k3),
                _ => (tmp, &mut *k4),
            };
            bad |= f.eval(input, out);
            let (k, w): (&[T], f64) = match stage {
                0 => (k1, half),
                1 => (k2, half),
                2 => (k3, h),
                _ => break,
            };
            for i in 0..n {
                tmp[i] = x[i] + k[i].scale(w);
            }
        }
        let sixth = h / 6.0;
        for i in 0..n {
            x[i] += (k1[i] + k2[i].scale(2.0) + k3[i].scale(2.0) + k4[i]).scale(sixth);
        }
        bad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourth_order_convergence_on_a_harmonic_oscillator() {
        // x'' = -x from (1, 0): error at t = 1 shrinks ~16× per halving of h.
        let err = |steps: usize| {
            let h = 1.0 / steps as f64;
            let mut x = [1.0, 0.0];
            struct Oscillator;
            impl Derivative<f64> for Oscillator {
                fn eval(&mut self, s: &[f64], d: &mut [f64]) -> u32 {
                    d[0] = s[1];
                    d[1] = -s[0];
                    0
                }
            }
            let mut rk = Rk4::<f64>::new(2);
            for _ in 0..steps {
                assert_eq!(rk.step(&mut x, h, &mut Oscillator), 0);
            }
            (x[0] - 1f64.cos()).abs()
        };
        let ratio = err(20) / err(40);
        assert!(ratio > 14.0 && ratio < 18.0, "ratio {ratio}");
    }
}
