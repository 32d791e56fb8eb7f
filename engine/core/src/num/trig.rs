//! An inlinable `sin_cos` for the integration hot loop.
//!
//! fdlibm's minimax kernels on |r| ≤ π/4 with a two-constant Cody–Waite
//! reduction by π/2 (exact for |x| < 2^20 · π/2), falling back to the
//! library for larger or non-finite arguments. Accuracy within 2 ulp of libm
//! (tested); about three times faster than the libm call here, where two of
//! these are half the cost of a planar plant evaluation.

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;
/// First 33 bits of π/2, and the rest.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;

#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    let z = r * r;
    let s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let c_r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * c_r);
    (s, c)
}

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() < 1.0e6) {
        return x.sin_cos();
    }
    // Round to nearest by the 1.5·2^52 trick (f64::round is a library call on baseline x86-64).
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let k = (x * INV_PIO2 + SHIFT) - SHIFT;
    let r = (x - k * PIO2_1) - k * PIO2_1T;
    let (s, c) = kernel(r);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// [`sin_cos`] of every lane, bit for bit: the reduction and kernel run on
/// all lanes at once when every argument is in the reduced range, and the
/// quadrant is chosen per lane by selects; otherwise each lane takes the
/// scalar function.
#[inline(always)]
pub fn sin_cos_lanes<const W: usize>(x: [f64; W]) -> ([f64; W], [f64; W]) {
    let mut in_range = true;
    for v in x {
        in_range &= v.abs() < 1.0e6;
    }
    if !in_range {
        let mut out = ([0.0; W], [0.0; W]);
        for l in 0..W {
            (out.0[l], out.1[l]) = sin_cos(x[l]);
        }
        return out;
    }
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let (mut sin, mut cos) = ([0.0; W], [0.0; W]);
    for l in 0..W {
        let shifted = x[l] * INV_PIO2 + SHIFT;
        let k = shifted - SHIFT;
        let r = (x[l] - k * PIO2_1) - k * PIO2_1T;
        let (s, c) = kernel(r);
        // `shifted`'s low mantissa bits hold k in two's complement, so this
        // is `(k as i64) & 3` of the scalar function.
        let quadrant = shifted.to_bits() & 3;
        let (a, b) = if quadrant & 1 == 0 { (s, c) } else { (c, s) };
        sin[l] = if quadrant & 2 == 0 { a } else { -a };
        cos[l] = if (quadrant + 1) & 2 == 0 { b } else { -b };
    }
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        let ulp = f64::EPSILON * b.abs().max(f64::MIN_POSITIVE);
        (a - b).abs() / ulp
    }

    #[test]
    fn lanes_are_bit_identical_to_the_scalar_function() {
        let mut x = -2000.0;
        while x < 2000.0 {
            let xs = [x, -x, x * 0.37, x + 1e-3, x * 1e-4, 1e-300, -0.0, x * 3.1];
            let (s, c) = sin_cos_lanes(xs);
            for l in 0..8 {
                let (s0, c0) = sin_cos(xs[l]);
                assert_eq!(
                    (s[l].to_bits(), c[l].to_bits()),
                    (s0.to_bits(), c0.to_bits()),
                    "{}",
                    xs[l]
                );
            }
            x += 0.013_579;
        }
        // Out of range in one lane: every lane still equals the scalar.
        let xs = [1.0, 2e7, f64::NAN, -3.0];
        let (s, c) = sin_cos_lanes(xs);
        for l in 0..4 {
            let (s0, c0) = sin_cos(xs[l]);
            assert!(s[l].to_bits() == s0.to_bits() && c[l].to_bits() == c0.to_bits());
        }
    }

    #[test]
    fn agrees_with_the_library_to_two_ulp() {
        let mut worst: f64 = 0.0;
        let mut x = -1000.0;
        while x < 1000.0 {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            // Near zeros relative ulps explode; measure against the unit scale there.
            let e = ulps(s, s0)
                .min((s - s0).abs() / f64::EPSILON)
                .max(ulps(c, c0).min((c - c0).abs() / f64::EPSILON));
            worst = worst.max(e);
            x += 0.001_234_567;
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
        for x in [
            0.0,
            -0.0,
            1e-300,
            std::f64::consts::FRAC_PI_4,
            1e7,
            f64::INFINITY,
            f64::NAN,
        ] {
            let ((s, c), (s0, c0)) = (sin_cos(x), x.sin_cos());
            assert!(
                (s == s0 || (s.is_nan() && s0.is_nan())) || (s - s0).abs() < 1e-15,
                "{x}"
            );
            assert!(
                (c == c0 || (c.is_nan() && c0.is_nan())) || (c - c0).abs() < 1e-15,
                "{x}"
            );
        }
    }
}
