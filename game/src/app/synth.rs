//! The game's sound effects, synthesized: footstep, jump, land, pickup, level complete, the carving
//! tool's carve and add, and a quiet ambient loop, written as small 16-bit mono WAV files in `assets/` and embedded with `include_bytes!`.
//!
//! The synthesis is deterministic (a fixed-seed xorshift for noise), so the committed files can be
//! checked against it: `cargo test --release -p game synth` fails if `assets/` is out of date, and
//! `SDF_WRITE_SOUNDS=1 cargo test --release -p game synth` rewrites the stale files (and still fails,
//! naming them, so that only a run that found every file up to date passes).

use std::f32::consts::TAU;

/// Sample rate of every sound.
pub const RATE: u32 = 22_050;

/// One sound: its file name in `assets/` and its samples in `[-1, 1]`.
pub struct Synth {
    pub file: &'static str,
    pub samples: Vec<f32>,
}

/// Every sound the game plays.
pub fn all() -> Vec<Synth> {
    vec![
        Synth {
            file: "footstep.wav",
            samples: footstep(),
        },
        Synth {
            file: "jump.wav",
            samples: jump(),
        },
        Synth {
            file: "land.wav",
            samples: land(),
        },
        Synth {
            file: "pickup.wav",
            samples: pickup(),
        },
        Synth {
            file: "complete.wav",
            samples: complete(),
        },
        Synth {
            file: "ambient.wav",
            samples: ambient(),
        },
        Synth {
            file: "carve.wav",
            samples: carve(),
        },
        Synth {
            file: "add.wav",
            samples: add(),
        },
    ]
}

/// Deterministic white noise.
struct Noise(u32);

impl Noise {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        (self.0 as f32 / u32::MAX as f32) * 2.0 - 1.0
    }
}

fn len(seconds: f32) -> usize {
    (seconds * RATE as f32) as usize
}

fn t(i: usize) -> f32 {
    i as f32 / RATE as f32
}

/// Short attack, exponential decay.
fn envelope(i: usize, attack: f32, decay: f32) -> f32 {
    let x = t(i);
    if x < attack {
        x / attack
    } else {
        (-(x - attack) / decay).exp()
    }
}

/// A soft scuff: low-passed noise with a quick decay and a faint low thud.
fn footstep() -> Vec<f32> {
    let mut n = Noise(0x1234_5678);
    let mut lp = 0.0;
    (0..len(0.12))
        .map(|i| {
            lp += 0.18 * (n.next() - lp);
            let thud = (TAU * 90.0 * t(i)).sin() * 0.5;
            (lp * 2.2 + thud) * envelope(i, 0.004, 0.025) * 0.5
        })
        .collect()
}

/// A rising "hup": a sine sweep with a breath of noise.
fn jump() -> Vec<f32> {
    let mut n = Noise(0x0bad_cafe);
    let mut phase = 0.0;
    (0..len(0.2))
        .map(|i| {
            let f = 220.0 + 380.0 * t(i) / 0.2;
            phase += TAU * f / RATE as f32;
            (phase.sin() * 0.6 + n.next() * 0.08) * envelope(i, 0.01, 0.06) * 0.45
        })
        .collect()
}

/// A dull impact: a falling low sine and low-passed noise.
fn land() -> Vec<f32> {
    let mut n = Noise(0xfeed_beef);
    let mut lp = 0.0;
    let mut phase = 0.0;
    (0..len(0.25))
        .map(|i| {
            let f = 110.0 - 60.0 * (t(i) / 0.25);
            phase += TAU * f / RATE as f32;
            lp += 0.1 * (n.next() - lp);
            (phase.sin() * 0.8 + lp * 2.0) * envelope(i, 0.003, 0.05) * 0.6
        })
        .collect()
}

/// A bell-like tone with a few inharmonic partials.
fn bell(i: usize, f: f32, decay: f32) -> f32 {
    let x = t(i);
    let partials = [(1.0, 1.0), (2.01, 0.4), (3.02, 0.2), (4.2, 0.08)];
    let s: f32 = partials
        .iter()
        .map(|(m, a)| a * (TAU * f * m * x).sin())
        .sum();
    s * envelope(i, 0.002, decay)
}

/// Two quick ascending bell notes.
fn pickup() -> Vec<f32> {
    let gap = len(0.07);
    (0..len(0.45))
        .map(|i| {
            let a = bell(i, 880.0, 0.12);
            let b = if i >= gap {
                bell(i - gap, 1318.5, 0.18)
            } else {
                0.0
            };
            (a + b) * 0.25
        })
        .collect()
}

/// An arpeggio C–E–G–C with a held final chord.
fn complete() -> Vec<f32> {
    let notes = [523.25, 659.25, 783.99, 1046.5];
    let step = len(0.14);
    (0..len(1.4))
        .map(|i| {
            let s: f32 = notes
                .iter()
                .enumerate()
                .filter(|(k, _)| i >= k * step)
                .map(|(k, f)| bell(i - k * step, *f, 0.45))
                .sum();
            s * 0.18
        })
        .collect()
}

/// A four-second seamless loop: a low drone (whole numbers of cycles in the loop) with a slow swell,
/// and soft wind (low-passed noise, cross-faded across the loop point).
fn ambient() -> Vec<f32> {
    let n = len(4.0);
    let fade = len(0.5);
    let mut noise = Noise(0x5eed_0001);
    let mut lp = 0.0;
    let mut lp2 = 0.0;
    let wind: Vec<f32> = (0..n + fade)
        .map(|_| {
            lp += 0.02 * (noise.next() - lp);
            lp2 += 0.05 * (lp - lp2);
            lp2 * 6.0
        })
        .collect();
    (0..n)
        .map(|i| {
            let x = t(i);
            let swell = 0.75 + 0.25 * (TAU * 0.25 * x).sin();
            let drone = (TAU * 55.0 * x).sin() * 0.5
                + (TAU * 82.5 * x).sin() * 0.3
                + (TAU * 110.25 * x).sin() * 0.15;
            // The tail past the loop end fades into the head, so the seam is continuous.
            let w = if i < fade {
                let k = i as f32 / fade as f32;
                wind[i] * k + wind[n + i] * (1.0 - k)
            } else {
                wind[i]
            };
            (drone * swell * 0.5 + w * 0.5) * 0.3
        })
        .collect()
}

/// Encode samples as a 16-bit mono PCM WAV file.
/// Stone giving way: a burst of band-passed noise over a falling growl, with a gritty tail.
fn carve() -> Vec<f32> {
    let mut n = Noise(0x5eed_c0de);
    let (mut lp, mut lp2) = (0.0, 0.0);
    let mut phase = 0.0;
    (0..len(0.3))
        .map(|i| {
            let x = n.next();
            lp += 0.35 * (x - lp);
            lp2 += 0.06 * (lp - lp2);
            let band = lp - lp2;
            let f = 160.0 - 100.0 * (t(i) / 0.3);
            phase += TAU * f / RATE as f32;
            let grit = if n.next() > 0.97 { n.next() * 0.6 } else { 0.0 };
            (band * 1.8 + phase.sin() * 0.35 + grit * envelope(i, 0.0, 0.15))
                * envelope(i, 0.002, 0.08)
                * 0.6
        })
        .collect()
}

/// Clay pressed on: a soft low "plop", a sine bending up, and a little wet noise.
fn add() -> Vec<f32> {
    let mut n = Noise(0x0c1a_0c1a);
    let mut lp = 0.0;
    let mut phase = 0.0;
    (0..len(0.22))
        .map(|i| {
            let f = 120.0 + 260.0 * (t(i) / 0.22).sqrt();
            phase += TAU * f / RATE as f32;
            lp += 0.2 * (n.next() - lp);
            (phase.sin() * 0.7 + lp * 0.6) * envelope(i, 0.006, 0.05) * 0.55
        })
        .collect()
}

pub fn wav_bytes(samples: &[f32]) -> Vec<u8> {
    let data_len = (samples.len() * 2) as u32;
    let mut out = Vec::with_capacity(44 + data_len as usize);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + data_len).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes()); // fmt chunk size
    out.extend_from_slice(&1u16.to_le_bytes()); // PCM
    out.extend_from_slice(&1u16.to_le_bytes()); // mono
    out.extend_from_slice(&RATE.to_le_bytes());
    out.extend_from_slice(&(RATE * 2).to_le_bytes()); // byte rate
    out.extend_from_slice(&2u16.to_le_bytes()); // block align
    out.extend_from_slice(&16u16.to_le_bytes()); // bits per sample
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data_len.to_le_bytes());
    for s in samples {
        let v = (s.clamp(-1.0, 1.0) * i16::MAX as f32).round() as i16;
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn assets() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
    }

    #[test]
    fn committed_sounds_match_the_synthesizer() {
        let write = std::env::var_os("SDF_WRITE_SOUNDS").is_some();
        let mut stale = Vec::new();
        for s in all() {
            let bytes = wav_bytes(&s.samples);
            let path = assets().join(s.file);
            if std::fs::read(&path).ok().as_ref() != Some(&bytes) {
                if write {
                    std::fs::write(&path, &bytes).unwrap();
                }
                stale.push(path.display().to_string());
            }
        }
        let what = if write {
            "rewritten now; run again without SDF_WRITE_SOUNDS to check them"
        } else {
            "run `SDF_WRITE_SOUNDS=1 cargo test --release -p game synth`"
        };
        assert!(
            stale.is_empty(),
            "out of date: {} ({what})",
            stale.join(", ")
        );
    }

    #[test]
    fn sounds_are_small_audible_and_unclipped() {
        for s in all() {
            let bytes = wav_bytes(&s.samples).len();
            assert!(bytes < 200_000, "{} is {bytes} bytes", s.file);
            let peak = s.samples.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            assert!(peak > 0.05 && peak <= 1.0, "{} peaks at {peak}", s.file);
        }
    }

    /// The jump from the loop's last sample to its first is one step of a continuous signal, not a
    /// click: at most 1 % of full scale. (Measured: 0.0054 at the seam, whose neighbours in the loop
    /// step by at most about 0.007; without the wind's cross-fade the seam jumps by 0.041.)
    #[test]
    fn ambient_loop_has_no_click_at_the_seam() {
        let a = ambient();
        let seam = (a[a.len() - 1] - a[0]).abs();
        assert!(seam <= 0.01, "seam jump {seam}");
    }

    #[test]
    fn wav_header_is_valid_and_rodio_decodes_it() {
        use rodio::Source;
        let bytes = wav_bytes(&footstep());
        assert_eq!(&bytes[..4], b"RIFF");
        assert_eq!(&bytes[8..16], b"WAVEfmt ");
        let dec = rodio::Decoder::new(std::io::Cursor::new(bytes)).unwrap();
        assert_eq!(dec.sample_rate(), RATE);
        assert_eq!(dec.channels(), 1);
        assert_eq!(dec.count(), footstep().len());
    }
}
