//! Quality presets (`low`, `medium`, `high`, `ultra`): named points on the measured speed–accuracy
//! front (see the `tradeoff` tool and the README's table), used by the game's menu and the CLI.
//!
//! Chosen from `game tradeoff` sweeps at 1280x720 on every shipped level (one knob at a time
//! around the level defaults, against a 2x2-supersampled per-pixel reference with the level's
//! light; `scripts/tradeoff.sh`, tables and plots in `docs/tradeoff.md`). RGB PSNR per preset:
//!
//! | preset | seed demo | colonnade | city block | grotto | plaza | `proc:1` |
//! |---|---:|---:|---:|---:|---:|---:|
//! | low (cone-lerp, 0.5x, eps 0.5, patches 16) | 33.3 | 31.0 | 28.1 | 25.4 | 35.7 | 30.1 |
//! | medium (cone-lerp, 0.75x, eps 0.5) | 38.5 | 33.5 | 30.7 | 26.4 | 38.0 | 37.6 |
//! | high (cone-lerp, 1x, eps 0.5) | 40.4 | 36.5 | 33.9 | 27.6 | 40.8 | 38.4 |
//! | ultra (cone, 1x, eps 0.5, anti-aliased) | 45.9 | 42.2 | 39.0 | 27.8 | 46.2 | 44.8 |
//!
//! Why: `eps_scale` 0.5 is the largest single gain at every resolution. At native resolution it
//! gave the city block +3.4 dB for 10 % more time; `low` and `medium` at `eps_scale` 1 gained
//! 0.2–4.5 dB from it (`proc:1`'s `low` the least), and without it both were off the front of
//! the city block (a lower-resolution `cone` and the unlit native image beat them) and `low` off
//! the colonnade's. With it, 23 of the 24 preset points are on their level's front; the city
//! block's `high` is 5 % slower than `cone` at the same epsilon in wall-clock time (within the
//! host's noise) and a fifth cheaper in instructions. `cone-lerp` is 2.6–3.4x faster
//! than `cone` at equal knobs within 0.4 dB; `ultra` keeps per-quad marching without patches
//! (the lowest hit/miss mismatch). `max_steps` above 64 and `patch_normal_dot` in 0.5–0.99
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
            Preset::Low => (0.5, 64, 16, 0.8),
            Preset::Medium => (0.5, 96, 8, 0.9),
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
