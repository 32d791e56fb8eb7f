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

/// The largest Latin hypercube table a study may hold [bytes]: `count ×
/// sampled parameters` unit coordinates of 8 bytes each, kept for the whole
/// run (1 GiB, 134,217,728 coordinates). `method = "random"` holds no table.
pub const MAX_LHS_BYTES: u64 = 1 << 30;

/// The bytes a Latin hypercube of `count` samples in `dims` dimensions
/// holds (saturating).
pub fn lhs_bytes(dims: usize, count: u64) -> u64 {
    count.saturating_mul(dims as u64).saturating_mul(8)
}

/// Latin hypercube: for each dimension a seeded permutation of the `count`
/// strata, jittered within each stratum. Returns `unit[d][i]` in [0, 1), or
/// the allocation's failure (the caller bounds `count × dims` by
/// [`MAX_LHS_BYTES`] first; this makes a failure an error, not an abort).
pub fn latin_hypercube(
    seed: u64,
    dims: usize,
    count: usize,
) -> Result<Vec<Vec<f64>>, std::collections::TryReserveError> {
    let mut unit = Vec::new();
    unit.try_reserve_exact(dims)?;
    for d in 0..dims {
        // The permutation is built in the table itself (stratum numbers
        // are exact in f64), then jittered in place: one allocation.
        let mut dim: Vec<f64> = Vec::new();
        dim.try_reserve_exact(count)?;
        dim.extend((0..count).map(|i| i as f64));
        let mut rng = stream(seed, d as u64, u64::MAX);
        for i in (1..count).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            dim.swap(i, j);
        }
        for (i, x) in dim.iter_mut().enumerate() {
            *x = (*x + stream(seed, d as u64, i as u64).unit()) / count as f64;
        }
        unit.push(dim);
    }
    Ok(unit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_puts_one_sample_in_each_stratum() {
        let u = latin_hypercube(7, 3, 50).unwrap();
        for dim in &u {
            let mut strata: Vec<usize> = dim.iter().map(|x| (x * 50.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..50).collect::<Vec<_>>());
        }
        assert_eq!(u, latin_hypercube(7, 3, 50).unwrap(), "deterministic");
        assert_ne!(u, latin_hypercube(8, 3, 50).unwrap(), "seed matters");
    }

    /// The table built in place is the one the permutation-then-jitter
    /// construction gives, so studies keep their samples.
    #[test]
    fn latin_hypercube_keeps_its_values() {
        let (seed, count) = (3, 37);
        let u = latin_hypercube(seed, 2, count).unwrap();
        for (d, dim) in u.iter().enumerate() {
            let mut perm: Vec<usize> = (0..count).collect();
            let mut rng = stream(seed, d as u64, u64::MAX);
            for i in (1..count).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                perm.swap(i, j);
            }
            for (i, x) in dim.iter().enumerate() {
                let want =
                    (perm[i] as f64 + stream(seed, d as u64, i as u64).unit()) / count as f64;
                assert_eq!(x.to_bits(), want.to_bits());
            }
        }
    }

    #[test]
    fn an_impossible_table_is_an_error_not_an_abort() {
        assert!(latin_hypercube(1, 1, usize::MAX / 2).is_err());
        assert_eq!(lhs_bytes(3, u64::MAX), u64::MAX, "saturates");
        assert!(lhs_bytes(1, 200_000_000) > MAX_LHS_BYTES);
    }
}
