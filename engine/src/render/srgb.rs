//! sRGB output encoding: lighting is computed in linear light and encoded once, at the end.
//!
//! The encoding is the sRGB transfer function (IEC 61966-2-1: `12.92·x` below 0.0031308, else
//! `1.055·x^(1/2.4) − 0.055`). Above the linear segment, `x^(1/2.4)` is `u^(10/3)` for
//! `u = x^(1/8)` (three square roots), and on the `u` of that range, `[0.4863, 1]`, a polynomial
//! of degree 5 (a Chebyshev least-squares fit) is within 5.2e-7 of `u^(10/3)`: the encoding is
//! within 1e-6 of the exact curve everywhere (under a three-thousandth of an 8-bit level; a test sweeps
//! it), with square roots, multiplies and adds only, so every lane of a packet computes it at once
//! and equals the scalar value bit for bit. A 4097-entry table interpolated linearly, read lane by
//! lane, was 12 % of the instructions of `proc:1`'s frame without light (whose fog shades every
//! pixel of a flat face: 12.6M of 105.6M); with the polynomial that frame took 105.6M → 93.7M. The
//! encoded value carries half a level more, so that the frame's truncation to 8 bits rounds to the
//! nearest level (sRGB 128, linear 0.2158605, writes 128).
//! Anti-aliasing reads a frame's levels back as linear light through [`decode_byte`], a table of
//! the 256 levels' exact decodings.

use crate::primitive::Lane;
use std::sync::OnceLock;

/// The coefficients (of `u⁰` to `u⁵`) of the polynomial within 5.2e-7 of `u^(10/3)` on
/// `u ∈ [0.0031308^(1/8), 1]`.
const POWER: [f32; 6] = [
    -0.003_110_021_8,
    0.031_587_712,
    -0.155_343_32,
    0.862_886_5,
    0.296_139_96,
    -0.032_161_046,
];

/// The exact sRGB encoding of a linear value in `[0, 1]`.
pub fn encode_exact(x: f64) -> f64 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The exact inverse of [`encode_exact`].
pub fn decode_exact(v: f64) -> f64 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// A linear value encoded to sRGB (clamped to `[0, 1]` first; NaN gives 0), plus half an 8-bit
/// level so that truncating `255 ×` the result rounds.
#[inline]
pub fn encode(x: f32) -> f32 {
    encode_lanes(x)
}

/// [`encode`] on every lane at once (the same operations: every lane equals the scalar value).
#[inline(always)]
pub fn encode_lanes<L: Lane>(x: L) -> L {
    let k = L::splat;
    // NaN and what is below 0 give 0 (`x > 0` fails for both).
    let x = L::select(x.cmp_gt(k(0.0)), x, k(0.0)).min(k(1.0));
    let u = x.sqrt().sqrt().sqrt();
    // `u^(10/3)` by Horner's rule, highest power first.
    let mut g = k(POWER[5]);
    for &a in POWER[..5].iter().rev() {
        g = g * u + k(a);
    }
    let curve = k(1.055) * g - k(0.055);
    L::select(x.cmp_le(k(0.003_130_8)), k(12.92) * x, curve) + k(0.5 / 255.0)
}

/// The 8-bit sRGB level of a linear value, as the frame stores it.
pub fn byte(x: f32) -> u8 {
    (encode(x) * 255.0).clamp(0.0, 255.0) as u8
}

/// The linear value an 8-bit sRGB level of the frame stands for (the inverse of [`byte`]: the
/// exact decoding of `level / 255`), from a table of the 256 levels.
#[inline]
pub fn decode_byte(level: u8) -> f32 {
    static LEVELS: OnceLock<[f32; 256]> = OnceLock::new();
    LEVELS.get_or_init(|| std::array::from_fn(|b| decode_exact(b as f64 / 255.0) as f32))
        [level as usize]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoding_is_exact_at_black_white_and_mid_grey() {
        assert_eq!(byte(0.0), 0);
        assert_eq!(byte(1.0), 255);
        // sRGB mid-grey (level 128) and the linear value of half the display range.
        assert_eq!(byte(decode_exact(128.0 / 255.0) as f32), 128);
        // Every level decodes to a value that encodes back to it.
        for b in 0..=255u8 {
            assert_eq!(byte(decode_byte(b)), b, "level {b}");
        }
        assert_eq!(byte(0.5), 188, "linear 0.5 is sRGB 0.7354 = level 187.5");
        assert_eq!(byte(0.214_041_14), 127, "linear 0.2140 is sRGB 0.4999");
        // Out of range and NaN clamp.
        assert_eq!((byte(-1.0), byte(2.0), byte(f32::NAN)), (0, 255, 0));
    }

    #[test]
    fn every_level_round_trips_and_the_encoding_stays_within_1e6_of_the_curve() {
        for level in 0..=255u32 {
            let lin = decode_exact(level as f64 / 255.0) as f32;
            assert_eq!(byte(lin) as u32, level, "level {level} (linear {lin})");
        }
        // Evenly in `x`, and evenly in `x^(1/8)` (dense in the dark end, where the curve is steep).
        let xs = (0..=200_000)
            .map(|i| i as f32 / 200_000.0)
            .chain((0..=200_000).map(|i| (i as f32 / 200_000.0).powi(8)));
        for x in xs {
            let err = (encode(x) as f64 - 0.5 / 255.0 - encode_exact(x as f64)).abs();
            assert!(err < 1e-6, "at {x}: {err}");
        }
    }

    #[test]
    fn lanes_encode_as_the_scalar_does() {
        use wide::f32x8;
        for i in 0..10_000 {
            let x: [f32; 8] = std::array::from_fn(|k| (i * 8 + k) as f32 / 80_000.0 * 1.2 - 0.1);
            let lanes = encode_lanes(f32x8::new(x)).to_array();
            for (k, &v) in lanes.iter().enumerate() {
                assert_eq!(v.to_bits(), encode(x[k]).to_bits(), "at {}", x[k]);
            }
        }
    }
}
