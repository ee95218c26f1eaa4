//! Counter-based random numbers: every draw is a pure function of
//! `(seed, stream, pixel, counter)`, so results do not depend on which
//! thread handles which pixel or in what order. Hand-written because it is
//! ten lines (SplitMix64's finaliser) and a stateful generator per pixel
//! would cost more memory and time than the mixing itself.

/// Streams keep the draws of different mechanisms independent.
#[derive(Clone, Copy)]
#[repr(u64)]
pub(crate) enum Stream {
    ThresholdOn = 1,
    ThresholdOff = 2,
    Phase = 3,
    ShotRate = 4,
    LeakRate = 5,
    Hot = 6,
    Shot = 7,
    LeakPhase = 8,
    HotPhase = 9,
}

#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// 64 random bits for `(seed, stream, a, b)`.
#[inline]
pub(crate) fn hash(seed: u64, stream: Stream, a: u64, b: u64) -> u64 {
    let mut h = mix64(seed.wrapping_add(GOLDEN));
    h = mix64(h ^ (stream as u64).wrapping_mul(GOLDEN));
    h = mix64(h ^ a.wrapping_add(GOLDEN));
    mix64(h ^ b.wrapping_mul(0xd6e8_feb8_6659_fd93))
}

/// Uniform in `[0, 1)` from the top 53 bits.
#[inline]
pub(crate) fn unit(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Standard normal (Box–Muller) from two independent hashes.
pub(crate) fn normal(h1: u64, h2: u64) -> f64 {
    let u1 = 1.0 - unit(h1); // (0, 1]
    let u2 = unit(h2);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Exponential with mean 1.
#[inline]
pub(crate) fn exponential(h: u64) -> f64 {
    -(1.0 - unit(h)).ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_have_the_right_moments() {
        let n = 200_000u64;
        let (mut s, mut s2, mut e) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let z = normal(
                hash(7, Stream::ThresholdOn, i, 0),
                hash(7, Stream::ThresholdOff, i, 0),
            );
            s += z;
            s2 += z * z;
            e += exponential(hash(7, Stream::Shot, i, 3));
        }
        let nf = n as f64;
        assert!((s / nf).abs() < 0.01);
        assert!((s2 / nf - 1.0).abs() < 0.02);
        assert!((e / nf - 1.0).abs() < 0.01);
        assert_ne!(hash(1, Stream::Shot, 5, 0), hash(2, Stream::Shot, 5, 0));
        assert_ne!(hash(1, Stream::Shot, 5, 0), hash(1, Stream::Hot, 5, 0));
        assert_ne!(hash(1, Stream::Shot, 5, 0), hash(1, Stream::Shot, 5, 1));
    }
}
