//! Several cases in lockstep (docs/performance.md, "Lanes"): [`Lanes`] holds
//! one `f64` per case, and every operation on it is the scalar operation
//! applied to each lane, in the same order, with no reassociation and no
//! fused multiply-add. The simulation loop, the planar kernel, the small SPD
//! solve and RK4 are written once, generic over [`Lane`]; `f64` is the
//! one-lane instance, so a case's numbers cannot depend on which cases share
//! its batch, on the lane width or on the instruction set the loop was
//! compiled for.
//!
//! Masks are `u32` bit sets, bit `l` for lane `l`.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

use super::trig;
use crate::num::{Real, Scale};

/// Lanes per batch: 8 `f64` fill one AVX-512 register (two AVX2 ones).
pub const LANES: usize = 8;

/// The most lanes a mask can name: masks are `u32` bit sets, bit `l` for
/// lane `l`, so per-lane tables of the loop are this long whatever the
/// lane width in use.
pub const MASK_LANES: usize = u32::BITS as usize;

/// A number per lane, for the generic hot loop.
pub trait Lane: Real + Scale<Self> + Scale<f64> + Default + Send + Sync + 'static {
    /// Lanes held.
    const WIDTH: usize;
    /// The value of lane `l`.
    fn lane(self, l: usize) -> f64;
    /// Sets lane `l`.
    fn set_lane(&mut self, l: usize, v: f64);
    /// Lanes from a function of the lane index.
    fn gather(f: impl FnMut(usize) -> f64) -> Self;
    /// Lanes where `!(|self| <= limit)`: beyond `limit` or not a number.
    fn beyond(self, limit: f64) -> u32;
    /// Lanes where `!(self > 0) || !self.is_finite()`.
    fn not_positive_finite(self) -> u32;
    fn abs(self) -> Self;
    /// `f64::max` per lane.
    fn max(self, o: Self) -> Self;
    /// `f64::min` per lane.
    fn min(self, o: Self) -> Self;
    fn sqrt(self) -> Self;
    /// Clips to `[-limit, limit]` as the command clip does (`> limit` gives
    /// `limit`, `< -limit` gives `-limit`); returns the lanes clipped.
    fn clip(self, limit: Self) -> (Self, u32);
    /// Lanes where `self > o`.
    fn greater(self, o: Self) -> u32;
    /// Lane by lane, `a` where `mask` has the lane, else `b`.
    fn select(mask: u32, a: Self, b: Self) -> Self;
    /// The values as plain `f64`s, for one lane (`None` for several).
    fn as_scalars(v: &[Self]) -> Option<&[f64]>;
    fn as_scalars_mut(v: &mut [Self]) -> Option<&mut [f64]>;
}

impl Lane for f64 {
    const WIDTH: usize = 1;
    #[inline(always)]
    fn greater(self, o: Self) -> u32 {
        u32::from(self > o)
    }
    #[inline(always)]
    fn select(mask: u32, a: Self, b: Self) -> Self {
        if mask & 1 == 1 {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn as_scalars(v: &[Self]) -> Option<&[f64]> {
        Some(v)
    }
    #[inline(always)]
    fn as_scalars_mut(v: &mut [Self]) -> Option<&mut [f64]> {
        Some(v)
    }
    #[inline(always)]
    fn lane(self, _l: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn set_lane(&mut self, _l: usize, v: f64) {
        *self = v;
    }
    #[inline(always)]
    fn gather(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn beyond(self, limit: f64) -> u32 {
        u32::from(!(self.abs() <= limit))
    }
    #[inline(always)]
    fn not_positive_finite(self) -> u32 {
        // 0 < v < ∞ is "positive and finite" (NaN fails both comparisons).
        u32::from(!(self > 0.0 && self < f64::INFINITY))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn clip(self, limit: Self) -> (Self, u32) {
        if self > limit {
            (limit, 1)
        } else if self < -limit {
            (-limit, 1)
        } else {
            (self, 0)
        }
    }
}

/// `W` values, one per lane; see the module documentation. Aligned to 64
/// bytes, so that 8 lanes are one aligned AVX-512 register wherever they are
/// stored (unaligned buffers made the batched loop 20 % slower, depending on
/// where the allocator put them).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<const W: usize>(pub [f64; W]);

impl<const W: usize> Default for Lanes<W> {
    fn default() -> Self {
        Lanes([0.0; W])
    }
}

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const W: usize> $tr for Lanes<W> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for l in 0..W {
                    r[l] = self.0[l] $op o.0[l];
                }
                Lanes(r)
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl<const W: usize> Neg for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut r = self.0;
        for v in &mut r {
            *v = -*v;
        }
        Lanes(r)
    }
}

impl<const W: usize> AddAssign for Lanes<W> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        for l in 0..W {
            self.0[l] += o.0[l];
        }
    }
}

impl<const W: usize> Scale<Lanes<W>> for Lanes<W> {
    #[inline(always)]
    fn scale_by(self, k: Lanes<W>) -> Self {
        self * k
    }
}

impl<const W: usize> Real for Lanes<W> {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Lanes([x; W])
    }
    fn sin(self) -> Self {
        Lanes(self.0.map(f64::sin))
    }
    fn cos(self) -> Self {
        Lanes(self.0.map(f64::cos))
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = trig::sin_cos_lanes(self.0);
        (Lanes(s), Lanes(c))
    }
    /// Lane 0 (the single-lane view).
    fn value(self) -> f64 {
        self.0[0]
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        let mut r = self.0;
        for v in &mut r {
            *v *= k;
        }
        Lanes(r)
    }
}

impl<const W: usize> Lane for Lanes<W> {
    const WIDTH: usize = W;
    #[inline(always)]
    fn greater(self, o: Self) -> u32 {
        let mut m = 0;
        for l in 0..W {
            m |= u32::from(self.0[l] > o.0[l]) << l;
        }
        m
    }
    #[inline(always)]
    fn select(mask: u32, a: Self, b: Self) -> Self {
        let mut r = b.0;
        for l in 0..W {
            if mask >> l & 1 == 1 {
                r[l] = a.0[l];
            }
        }
        Lanes(r)
    }
    #[inline(always)]
    fn as_scalars(_v: &[Self]) -> Option<&[f64]> {
        None
    }
    #[inline(always)]
    fn as_scalars_mut(_v: &mut [Self]) -> Option<&mut [f64]> {
        None
    }
    #[inline(always)]
    fn lane(self, l: usize) -> f64 {
        self.0[l]
    }
    #[inline(always)]
    fn set_lane(&mut self, l: usize, v: f64) {
        self.0[l] = v;
    }
    #[inline(always)]
    fn gather(f: impl FnMut(usize) -> f64) -> Self {
        Lanes(std::array::from_fn(f))
    }
    #[inline(always)]
    fn beyond(self, limit: f64) -> u32 {
        let mut m = 0;
        for l in 0..W {
            m |= u32::from(!(self.0[l].abs() <= limit)) << l;
        }
        m
    }
    #[inline(always)]
    fn not_positive_finite(self) -> u32 {
        // Two masks of plain comparisons, which vectorise: `is_finite` (or
        // `v < ∞`, which LLVM turns into the same class test) is integer
        // arithmetic on the bits and took the lanes apart one by one.
        // `v · 0 == 0` holds exactly for finite v (∞ · 0 and NaN are NaN).
        let (mut positive, mut finite) = (0u32, 0u32);
        for l in 0..W {
            positive |= u32::from(self.0[l] > 0.0) << l;
        }
        for l in 0..W {
            finite |= u32::from(self.0[l] * 0.0 == 0.0) << l;
        }
        !(positive & finite) & (u32::MAX >> (32 - W))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        let mut r = self.0;
        for v in &mut r {
            *v = v.abs();
        }
        Lanes(r)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        let mut r = self.0;
        for l in 0..W {
            r[l] = f64::max(self.0[l], o.0[l]);
        }
        Lanes(r)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        let mut r = self.0;
        for l in 0..W {
            r[l] = f64::min(self.0[l], o.0[l]);
        }
        Lanes(r)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let mut r = self.0;
        for v in &mut r {
            *v = v.sqrt();
        }
        Lanes(r)
    }
    #[inline(always)]
    fn clip(self, limit: Self) -> (Self, u32) {
        let (mut r, mut m) = (self.0, 0);
        for l in 0..W {
            let (v, c) = f64::clip(self.0[l], limit.0[l]);
            r[l] = v;
            m |= c << l;
        }
        (Lanes(r), m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn not_positive_finite_is_the_scalar_test_on_every_lane() {
        let values = [
            1.0,
            0.0,
            -0.0,
            -1.0,
            f64::MIN_POSITIVE / 4.0,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            1e-300,
            -1e300,
        ];
        for chunk in values.windows(8).chain(values.windows(4)) {
            let mut lanes = Lanes::<8>([2.0; 8]);
            for (l, v) in chunk.iter().enumerate() {
                lanes.0[l] = *v;
            }
            let mut expected = 0;
            for l in 0..8 {
                let v = lanes.0[l];
                expected |= u32::from(!(v > 0.0) || !v.is_finite()) << l;
                assert_eq!(
                    v.not_positive_finite(),
                    u32::from(!(v > 0.0) || !v.is_finite())
                );
            }
            assert_eq!(lanes.not_positive_finite(), expected, "{chunk:?}");
        }
        let four = Lanes::<4>([1.0, f64::NAN, 0.0, 3.0]);
        assert_eq!(four.not_positive_finite(), 0b0110);
    }
}
