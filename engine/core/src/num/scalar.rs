//! The scalar type the dynamics are generic over: `f64` for simulation,
//! [`Dual`] (forward-mode automatic differentiation, one derivative direction)
//! and [`Jet`] (K directions in one pass) for the exact linearisation
//! Jacobians.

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

/// A dual number with `K` derivative directions, `re + Σ eps[k] ε_k` with
/// `ε_i ε_j = 0`: one evaluation gives the value and K directional
/// derivatives. Each direction follows exactly the arithmetic a [`Dual`]
/// seeded with it would (the same operations in the same order), and the
/// value exactly that of `f64`, so a Jacobian from one `Jet` pass is bit for
/// bit the one from K `Dual` passes. The base `B` is `f64` for one point, or
/// [`crate::Lanes`] for one point per lane (the linearisations of a batch of
/// designs), each lane computing exactly what `Jet<K>` computes for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet<const K: usize, B = f64> {
    pub re: B,
    pub eps: [B; K],
}

impl<const K: usize, B: Real> Jet<K, B> {
    /// A variable seeded with derivative 1 in direction `k`.
    #[inline(always)]
    pub fn seeded(re: B, k: usize) -> Self {
        let mut eps = [B::zero(); K];
        eps[k] = B::cst(1.0);
        Jet { re, eps }
    }

    #[inline(always)]
    fn map(re: B, f: impl Fn(usize) -> B) -> Self {
        Jet {
            re,
            eps: std::array::from_fn(f),
        }
    }
}

impl<const K: usize, B: Real> Add for Jet<K, B> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Jet::map(self.re + o.re, |k| self.eps[k] + o.eps[k])
    }
}
impl<const K: usize, B: Real> Sub for Jet<K, B> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Jet::map(self.re - o.re, |k| self.eps[k] - o.eps[k])
    }
}
#[allow(clippy::suspicious_arithmetic_impl)] // the product rule
impl<const K: usize, B: Real> Mul for Jet<K, B> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Jet::map(self.re * o.re, |k| self.re * o.eps[k] + self.eps[k] * o.re)
    }
}
#[allow(clippy::suspicious_arithmetic_impl)] // the quotient rule
impl<const K: usize, B: Real> Div for Jet<K, B> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = B::cst(1.0) / o.re;
        Jet::map(self.re * inv, |k| {
            (self.eps[k] * o.re - self.re * o.eps[k]) * inv * inv
        })
    }
}
impl<const K: usize, B: Real> Neg for Jet<K, B> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Jet::map(-self.re, |k| -self.eps[k])
    }
}
impl<const K: usize, B: Real> AddAssign for Jet<K, B> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        self.re += o.re;
        for (e, oe) in self.eps.iter_mut().zip(o.eps) {
            *e += oe;
        }
    }
}

impl<const K: usize, B: Real> Real for Jet<K, B> {
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (
            Jet::map(s, |k| c * self.eps[k]),
            Jet::map(c, |k| -s * self.eps[k]),
        )
    }
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Jet {
            re: B::cst(x),
            eps: [B::zero(); K],
        }
    }
    #[inline(always)]
    fn sin(self) -> Self {
        let (s, c) = (self.re.sin(), self.re.cos());
        Jet::map(s, |k| c * self.eps[k])
    }
    #[inline(always)]
    fn cos(self) -> Self {
        let (s, c) = (self.re.sin(), self.re.cos());
        Jet::map(c, |k| -s * self.eps[k])
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self.re.value()
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        Jet::map(self.re.scale(k), |i| self.eps[i].scale(k))
    }
}

/// Multiplication by a per-lane model parameter.
impl<const K: usize, const W: usize> Scale<super::lanes::Lanes<W>>
    for Jet<K, super::lanes::Lanes<W>>
{
    #[inline(always)]
    fn scale_by(self, k: super::lanes::Lanes<W>) -> Self {
        Jet::map(self.re * k, |i| self.eps[i] * k)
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

    #[test]
    fn a_jet_carries_each_direction_as_its_own_dual_would() {
        // g(x, y) = sin(x) y / cos(y) - x (x + y) / y, by one Jet<2> pass and
        // by two Dual passes: the same bits.
        fn g<T: Real>(x: T, y: T) -> T {
            let (sx, _) = x.sin_cos();
            sx * y / y.cos() - x * (x + y) / y + (-x).scale(0.5)
        }
        let (x, y) = (0.7, -1.3);
        let j = g(Jet::<2>::seeded(x, 0), Jet::<2>::seeded(y, 1));
        let dx = g(Dual::new(x, 1.0), Dual::new(y, 0.0));
        let dy = g(Dual::new(x, 0.0), Dual::new(y, 1.0));
        assert_eq!(j.re.to_bits(), g(x, y).to_bits());
        assert_eq!(j.eps[0].to_bits(), dx.eps.to_bits());
        assert_eq!(j.eps[1].to_bits(), dy.eps.to_bits());
    }
}
