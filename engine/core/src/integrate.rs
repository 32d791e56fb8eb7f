//! Classic fixed-step fourth-order Runge–Kutta with caller-owned stage buffers.

/// Stage buffers for RK4 on states up to `capacity` long.
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    pub fn new(capacity: usize) -> Self {
        let z = || vec![0.0; capacity];
        Rk4 {
            k1: z(),
            k2: z(),
            k3: z(),
            k4: z(),
            tmp: z(),
        }
    }

    /// Advances `x` by one step `h` of `xdot = f(x)`. No allocation.
    #[inline]
    pub fn step<E>(
        &mut self,
        x: &mut [f64],
        h: f64,
        mut f: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        let n = x.len();
        let (k1, k2, k3, k4, tmp) = (
            &mut self.k1[..n],
            &mut self.k2[..n],
            &mut self.k3[..n],
            &mut self.k4[..n],
            &mut self.tmp[..n],
        );
        f(x, k1)?;
        for i in 0..n {
            tmp[i] = x[i] + 0.5 * h * k1[i];
        }
        f(tmp, k2)?;
        for i in 0..n {
            tmp[i] = x[i] + 0.5 * h * k2[i];
        }
        f(tmp, k3)?;
        for i in 0..n {
            tmp[i] = x[i] + h * k3[i];
        }
        f(tmp, k4)?;
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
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
            let mut rk = Rk4::new(2);
            for _ in 0..steps {
                rk.step::<()>(&mut x, h, |s, d| {
                    d[0] = s[1];
                    d[1] = -s[0];
                    Ok(())
                })
                .unwrap();
            }
            (x[0] - 1f64.cos()).abs()
        };
        let ratio = err(20) / err(40);
        assert!(ratio > 14.0 && ratio < 18.0, "ratio {ratio}");
    }
}
