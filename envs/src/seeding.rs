//! Seeds and the random generator type every env uses.

use rand::SeedableRng;

/// The generator of every env and policy: small, fast, and its stream is fixed by the
/// pinned crate version, so a seed means the same episode on every machine.
pub type EnvRng = rand_pcg::Pcg64Mcg;

/// Creates an [`EnvRng`] from a 64-bit seed.
pub fn rng_from_seed(seed: u64) -> EnvRng {
    EnvRng::seed_from_u64(seed)
}

/// Derives the seed of sub-stream `stream` (an episode, an env copy, an actor) from a
/// run's `base` seed. Uses SplitMix64 finalisation so that neighbouring inputs give
/// unrelated outputs; identical inputs always give the identical seed.
pub fn derive_seed(base: u64, stream: u64) -> u64 {
    splitmix64(base ^ splitmix64(stream.wrapping_add(0x9E37_79B9_7F4A_7C15)))
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_are_stable_and_distinct() {
        assert_eq!(derive_seed(7, 3), derive_seed(7, 3));
        let seeds: std::collections::HashSet<u64> =
            (0..1000).flat_map(|s| (0..10).map(move |b| derive_seed(b, s))).collect();
        assert_eq!(seeds.len(), 10_000);
    }
}
