//! sRGB output encoding: lighting is computed in linear light and encoded once, at the end.
//!
//! The encoding is the sRGB transfer function (IEC 61966-2-1: `12.92·x` below 0.0031308, else
//! `1.055·x^(1/2.4) − 0.055`), read from a table of 4097 values at `x = i / 4096` and interpolated
//! linearly between them: within 2e-5 of the exact curve everywhere (below a fiftieth of an 8-bit
//! level), exact at 0 and 1, and one table read per channel instead of a `powf` (which lanes would
//! run one at a time anyway). The encoded value carries half a level more, so that the frame's
//! truncation to 8 bits rounds to the nearest level (sRGB 128, linear 0.2158605, writes 128).
//! Anti-aliasing reads a frame's levels back as linear light through [`decode_byte`], a table of
//! the 256 levels' exact decodings.

use std::sync::OnceLock;

/// Table entries past 0 (the table holds `SIZE + 1` values).
const SIZE: usize = 4096;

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

fn table() -> &'static [f32; SIZE + 1] {
    static TABLE: OnceLock<Box<[f32; SIZE + 1]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = Box::new([0.0f32; SIZE + 1]);
        for (i, v) in t.iter_mut().enumerate() {
            *v = encode_exact(i as f64 / SIZE as f64) as f32;
        }
        t
    })
}

/// A linear value encoded to sRGB (clamped to `[0, 1]` first; NaN gives 0), plus half an 8-bit
/// level so that truncating `255 ×` the result rounds.
#[inline]
pub fn encode(x: f32) -> f32 {
    let t = table();
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    let f = x * SIZE as f32;
    let i = (f as usize).min(SIZE - 1);
    let r = f - i as f32;
    t[i] + (t[i + 1] - t[i]) * r + 0.5 / 255.0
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
    fn every_level_round_trips_and_the_table_stays_within_2e5_of_the_curve() {
        for level in 0..=255u32 {
            let lin = decode_exact(level as f64 / 255.0) as f32;
            assert_eq!(byte(lin) as u32, level, "level {level} (linear {lin})");
        }
        for i in 0..=100_000 {
            let x = i as f32 / 100_000.0;
            let err = (encode(x) as f64 - 0.5 / 255.0 - encode_exact(x as f64)).abs();
            assert!(err < 2e-5, "at {x}: {err}");
        }
    }
}
