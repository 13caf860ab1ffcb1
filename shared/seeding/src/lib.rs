//! `lnt-seeding`: every random stream of a run is derived from one root seed.
//!
//! A stream is named by a path of labels and numbers (`derive(root, &["actor", "env"], rank)`),
//! hashed with SplitMix64, so adding a stream never shifts the others, and an in-process run
//! reproduces a multi-process one bit for bit.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random generator of every stream: portable and reproducible across platforms and
/// releases of `rand`.
pub type Rng = ChaCha8Rng;

/// One SplitMix64 step: a bijective 64-bit mixer.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of the stream named by `labels` and `index` under `root`.
pub fn derive(root: u64, labels: &[&str], index: u64) -> u64 {
    let mut h = mix(root);
    for label in labels {
        for b in label.bytes() {
            h = mix(h ^ u64::from(b));
        }
        h = mix(h ^ 0xFF);
    }
    mix(h ^ index)
}

/// A generator for the stream named by `labels` and `index` under `root`.
pub fn rng(root: u64, labels: &[&str], index: u64) -> Rng {
    Rng::seed_from_u64(derive(root, labels, index))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        assert_eq!(derive(7, &["env"], 0), derive(7, &["env"], 0));
        assert_ne!(derive(7, &["env"], 0), derive(7, &["env"], 1));
        assert_ne!(derive(7, &["env"], 0), derive(8, &["env"], 0));
        assert_ne!(derive(7, &["env"], 0), derive(7, &["agent"], 0));
        // Label boundaries matter: ["ab"] and ["a", "b"] are different streams.
        assert_ne!(derive(7, &["ab"], 0), derive(7, &["a", "b"], 0));
        let a: u64 = rng(1, &["x"], 2).random();
        let b: u64 = rng(1, &["x"], 2).random();
        assert_eq!(a, b);
    }
}
