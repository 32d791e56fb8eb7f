//! The scalar type the dynamics are generic over: `f64` for simulation and
//! [`Dual`] (forward-mode automatic differentiation, one derivative direction)
//! for the exact linearisation Jacobians.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// Arithmetic the rigid-body and actuator code needs.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + std::fmt::Debug
{
    /// A constant (zero derivative).
    fn cst(x: f64) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// `(sin, cos)` together, by the inlined kernel of `trig::sin_cos` (the
    /// planar kernel's trigonometry, for values and dual numbers alike).
    fn sin_cos(self) -> (Self, Self);
    /// The value part (for a `Dual`, drops the derivative).
    fn value(self) -> f64;
    /// `self * k` for a plain constant `k` (cheaper than promoting `k`).
    fn scale(self, k: f64) -> Self;
    #[inline(always)]
    fn zero() -> Self {
        Self::cst(0.0)
    }
}

/// Multiplication by a model parameter of type `P`: a plain `f64` shared by
/// every lane, or one value per lane (a batch whose plants differ).
pub trait Scale<P> {
    fn scale_by(self, k: P) -> Self;
}

impl<T: Real> Scale<f64> for T {
    #[inline(always)]
    fn scale_by(self, k: f64) -> Self {
        self.scale(k)
    }
}

impl Real for f64 {
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        super::trig::sin_cos(self)
    }
    #[inline(always)]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self * k
    }
}

/// A dual number `re + eps·ε` with `ε² = 0`: evaluating `f(x + ε)` gives
/// `f(x) + f'(x) ε`, an exact directional derivative.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Dual {
    pub re: f64,
    pub eps: f64,
}

impl Dual {
    /// A variable seeded with derivative `eps`.
    pub fn new(re: f64, eps: f64) -> Self {
        Dual { re, eps }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline(always)]
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.re + o.re, self.eps + o.eps)
    }
}
impl Sub for Dual {
    type Output = Dual;
    #[inline(always)]
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.re - o.re, self.eps - o.eps)
    }
}
impl Mul for Dual {
    type Output = Dual;
    #[inline(always)]
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.re * o.re, self.re * o.eps + self.eps * o.re)
    }
}
impl Div for Dual {
    type Output = Dual;
    #[inline(always)]
    fn div(self, o: Dual) -> Dual {
        let inv = 1.0 / o.re;
        Dual::new(
            self.re * inv,
            (self.eps * o.re - self.re * o.eps) * inv * inv,
        )
    }
}
impl Neg for Dual {
    type Output = Dual;
    #[inline(always)]
    fn neg(self) -> Dual {
        Dual::new(-self.re, -self.eps)
    }
}
impl AddAssign for Dual {
    #[inline(always)]
    fn add_assign(&mut self, o: Dual) {
        self.re += o.re;
        self.eps += o.eps;
    }
}

impl Real for Dual {
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = super::trig::sin_cos(self.re);
        (Dual::new(s, c * self.eps), Dual::new(c, -s * self.eps))
    }
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Dual::new(x, 0.0)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        Dual::new(s, c * self.eps)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        Dual::new(c, -s * self.eps)
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        Dual::new(self.re * k, self.eps * k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_derivatives_match_calculus() {
        // f(x) = sin(x) * x / cos(x) + 3 ; f'(x) = tan x + x sec^2 x
        let x = 0.7;
        let d = Dual::new(x, 1.0);
        let f = d.sin() * d / d.cos() + Dual::cst(3.0);
        assert!((f.re - (x.tan() * x + 3.0)).abs() < 1e-14);
        let expected = x.tan() + x / (x.cos() * x.cos());
        assert!(
            (f.eps - expected).abs() < 1e-13,
            "{} vs {}",
            f.eps,
            expected
        );
    }
}
