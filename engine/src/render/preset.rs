//! Quality presets (`low`, `medium`, `high`, `ultra`): named points on the measured speed–accuracy
//! front (see the `tradeoff` tool and the README's table), used by the game's menu and the CLI.
//!
//! Chosen from `game tradeoff` sweeps (one knob at a time around the level defaults, against per-pixel
//! sphere tracing with `eps_scale` 0.25 and 2000 steps; tables and plots in `docs/tradeoff.md`).
//! RGB PSNR / hit-miss mismatch / evaluations per output pixel measured for each preset:
//!
//! | preset | seed demo, 640x360 | `proc:1`, 320x180 |
//! |---|---|---|
//! | low (cone-lerp, 0.5x, eps 1) | 29.5 dB, 1.05 %, 0.33 | 24.7 dB, 0.47 %, 0.80 |
//! | medium (cone-lerp, 0.75x, eps 1) | 31.1 dB, 0.75 %, 0.57 | 26.3 dB, 0.28 %, 1.56 |
//! | high (cone-lerp, 1x, eps 0.5) | 39.9 dB, 0.12 %, 0.84 | 32.2 dB, 0.06 %, 2.34 |
//! | ultra (cone, 1x, eps 0.5) | 40.0 dB, 0.12 %, 2.29 | 32.6 dB, 0.06 %, 6.78 |
//!
//! Why: `eps_scale` 2 (the old `low`) cost ~3 dB for no time saving, so `low` drops resolution instead;
//! `eps_scale` 0.5 is the largest single gain (+6.7 dB seed, +3.8 dB proc for 7–9 % more evaluations)
//! and makes `high`, which dominates the old `high` (`cone`, eps 1) on both levels; `cone-lerp` is
//! 2.6–3.4x faster than `cone` at equal knobs within 0.4 dB; `ultra` keeps per-quad marching without
//! patches (lowest mismatch on `proc:1`). `max_steps` above 64 and `patch_normal_dot` in 0.5–0.99
//! changed nothing measurable. Frame times are in the doc (noisy: a shared 2-core machine).

use super::{Effects, Method, Quality};

/// A named quality level.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    Low,
    #[default]
    Medium,
    High,
    Ultra,
}

impl Preset {
    pub const ALL: [Preset; 4] = [Preset::Low, Preset::Medium, Preset::High, Preset::Ultra];

    pub fn name(self) -> &'static str {
        match self {
            Preset::Low => "low",
            Preset::Medium => "medium",
            Preset::High => "high",
            Preset::Ultra => "ultra",
        }
    }

    pub fn parse(s: &str) -> Option<Preset> {
        Preset::ALL.into_iter().find(|p| p.name() == s)
    }

    /// The method this preset renders with.
    pub fn method(self) -> Method {
        match self {
            Preset::Low | Preset::Medium | Preset::High => Method::ConeLerp,
            Preset::Ultra => Method::Cone,
        }
    }

    /// The level's quality knobs adjusted for this preset (the level keeps its far distance).
    pub fn apply(self, base: Quality) -> Quality {
        let (eps_scale, max_steps, patch_max, patch_normal_dot) = match self {
            Preset::Low => (1.0, 64, 16, 0.8),
            Preset::Medium => (1.0, 96, 8, 0.9),
            Preset::High => (0.5, 128, 8, 0.9),
            Preset::Ultra => (0.5, 256, 0, 0.9),
        };
        Quality {
            eps_scale,
            max_steps: max_steps.max(base.max_steps.min(max_steps)),
            patch_max,
            patch_normal_dot,
            ..base
        }
    }

    /// The lighting effects this preset draws (a level's own choice wins over them): shadows and
    /// occlusion in every preset, anti-aliasing in `ultra` only. Against a 2x2-supersampled
    /// reference with the level's lighting (`docs/tradeoff.md`, 1280x720), light is the largest
    /// gain of accuracy of any knob, larger than resolution: on `proc:1` the unlit `low` (0.5x)
    /// took 10.7 ms for 22.5 dB and the unlit `medium` (0.75x) 19.1 ms for 23.3 dB, while the lit
    /// 0.25x and 0.5x took 6.1 ms for 29.2 dB and 14.1 ms for 32.4 dB, so both unlit presets
    /// were dominated; lit, each is on the front. Anti-aliasing, which `ultra` alone draws, costs
    /// the turned seed solid 1.35x the frame time for 36.3 → 45.5 dB against a 4x4-supersampled
    /// image (see `render::march::resample`); at native resolution with `cone-lerp` it is on the
    /// front of four levels, between `high` and `ultra` (the trade-off at 07f7ca3).
    pub fn effects(self) -> Effects {
        Effects {
            shadows: true,
            ao: true,
            aa: self == Preset::Ultra,
        }
    }

    /// Fraction of the window resolution rendered (the image is scaled up to the window).
    pub fn resolution_scale(self) -> f32 {
        match self {
            Preset::Low => 0.5,
            Preset::Medium => 0.75,
            Preset::High | Preset::Ultra => 1.0,
        }
    }
}
