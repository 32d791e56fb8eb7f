//! Deterministic sampled axes: Latin hypercube and plain random, from a seed.

/// SplitMix64: a tiny, well-mixed deterministic generator.
#[derive(Clone, Copy, Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A generator for (seed, dimension, index): independent streams per use.
pub fn stream(seed: u64, dim: u64, index: u64) -> SplitMix {
    let mut s = SplitMix(seed ^ dim.wrapping_mul(0xD1B5_4A32_D192_ED03));
    let a = s.next_u64();
    SplitMix(a ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// Latin hypercube: for each dimension a seeded permutation of the `count`
/// strata, jittered within each stratum. Returns `unit[d][i]` in [0, 1).
pub fn latin_hypercube(seed: u64, dims: usize, count: usize) -> Vec<Vec<f64>> {
    (0..dims)
        .map(|d| {
            let mut perm: Vec<usize> = (0..count).collect();
            let mut rng = stream(seed, d as u64, u64::MAX);
            for i in (1..count).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                perm.swap(i, j);
            }
            (0..count)
                .map(|i| (perm[i] as f64 + stream(seed, d as u64, i as u64).unit()) / count as f64)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_puts_one_sample_in_each_stratum() {
        let u = latin_hypercube(7, 3, 50);
        for dim in &u {
            let mut strata: Vec<usize> = dim.iter().map(|x| (x * 50.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..50).collect::<Vec<_>>());
        }
        assert_eq!(u, latin_hypercube(7, 3, 50), "deterministic");
        assert_ne!(u, latin_hypercube(8, 3, 50), "seed matters");
    }
}
