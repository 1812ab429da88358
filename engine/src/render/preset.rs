//! Quality presets (`low`, `medium`, `high`, `ultra`): named points on the measured speed–accuracy
//! front (see the `tradeoff` tool and the README's table), used by the game's menu and the CLI.

use super::{Method, Quality};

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
            Preset::Low | Preset::Medium => Method::ConeLerp,
            Preset::High | Preset::Ultra => Method::Cone,
        }
    }

    /// The level's quality knobs adjusted for this preset (the level keeps its far distance).
    pub fn apply(self, base: Quality) -> Quality {
        let (eps_scale, max_steps, patch_max, patch_normal_dot) = match self {
            Preset::Low => (2.0, 64, 16, 0.8),
            Preset::Medium => (1.0, 96, 8, 0.9),
            Preset::High => (1.0, 128, 0, 0.9),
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

    /// Fraction of the window resolution rendered (the image is scaled up to the window).
    pub fn resolution_scale(self) -> f32 {
        match self {
            Preset::Low => 0.5,
            Preset::Medium => 0.75,
            Preset::High | Preset::Ultra => 1.0,
        }
    }
}
