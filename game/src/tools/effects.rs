//! `--shadows on|off`, `--ao on|off`, `--aa on|off`: the lighting switches every tool and `play`
//! share, over the preset's and the level's choice (see [`engine::EffectChoice::resolve`]).

use super::render::parse_switch;
use clap::Args;
use engine::EffectChoice;

#[derive(Args, Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct EffectArgs {
    /// Soft sun shadows, on | off (default: the level's choice, else the preset's).
    #[arg(long, value_parser = parse_switch)]
    pub shadows: Option<bool>,
    /// Ambient occlusion, on | off (default: the level's choice, else the preset's).
    #[arg(long, value_parser = parse_switch)]
    pub ao: Option<bool>,
    /// Silhouette anti-aliasing, on | off (default: the level's choice, else the preset's).
    #[arg(long, value_parser = parse_switch)]
    pub aa: Option<bool>,
}

impl EffectArgs {
    /// The switches given, as a choice laid over level and preset.
    pub fn choice(&self) -> EffectChoice {
        EffectChoice {
            shadows: self.shadows,
            ao: self.ao,
            aa: self.aa,
        }
    }
}
