//! The `play` command line and where its level comes from: the arguments the window and the
//! headless player share, and the one rule that turns `--level`/`--seed` into a level source, kept
//! apart from the application loop so the loop's module holds only the loop.

use clap::Args;
use engine::{Method, Preset, Scene};
use std::path::PathBuf;

/// Arguments of `play` (and of running the game with no subcommand).
#[derive(Args, Debug, Default, Clone)]
pub struct PlayArgs {
    /// Play this level script (`.rhai`, watched and hot-reloaded) or `proc:SEED`, instead of the
    /// procedural level.
    #[arg(long)]
    pub level: Option<String>,
    /// Seed of the procedural level.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulate without a window (random input), write a JSON report.
    #[arg(long)]
    pub headless: bool,
    /// Headless: simulation ticks to run [default: 12000].
    #[arg(long)]
    pub ticks: Option<u64>,
    /// Headless: seed of the random input [default: 1].
    #[arg(long)]
    pub random_input: Option<u64>,
    /// Headless: where to write the report [default: play-report.json].
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Render method for this run: sphere | relaxed | cone | cone-lerp (default: the preset's).
    #[arg(long, value_parser = crate::tools::render::parse_method)]
    pub method: Option<Method>,
    /// Quality preset for this run: low | medium | high | ultra.
    #[arg(long, value_parser = parse_preset)]
    pub preset: Option<Preset>,
    /// Window size, WIDTHxHEIGHT [default: 1280x720].
    #[arg(long, value_parser = crate::tools::render::parse_size)]
    pub size: Option<(u32, u32)>,
    /// Resolution scale for this run (0.25 to 1; default: the preset's).
    #[arg(long)]
    pub scale: Option<f32>,
    /// Render worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Settings file to use instead of the one in the user's config directory.
    #[arg(long)]
    pub settings: Option<PathBuf>,
    /// Start with the F3 statistics overlay open.
    #[arg(long)]
    pub show_stats: bool,
    /// Start with the Esc menu open.
    #[arg(long)]
    pub show_menu: bool,
    /// Close after this many seconds and print frame-time measurements (benchmarks, screenshots).
    #[arg(long)]
    pub exit_after: Option<f64>,
    /// Record the player's camera from the start into this JSON file, for `capture --path-file`
    /// (in the window F6 starts and stops a recording; headless, every frame step is recorded).
    #[arg(long)]
    pub record_path: Option<PathBuf>,
    #[command(flatten)]
    pub effects: crate::tools::effects::EffectArgs,
}

pub(super) fn parse_preset(s: &str) -> Result<Preset, String> {
    Preset::parse(s).ok_or_else(|| format!("unknown preset `{s}` (low, medium, high, ultra)"))
}

/// Where the level comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) enum LevelSource {
    Procedural(u64),
    File(PathBuf),
}

impl LevelSource {
    pub(super) fn from_args(args: &PlayArgs) -> Result<LevelSource, String> {
        match (&args.level, args.seed) {
            (Some(l), _) => {
                if let Some(seed) = l.strip_prefix("proc:") {
                    let seed = seed.parse().map_err(|_| {
                        format!("{l}: the seed after `proc:` must be a whole number")
                    })?;
                    Ok(LevelSource::Procedural(seed))
                } else {
                    Ok(LevelSource::File(PathBuf::from(l)))
                }
            }
            (None, Some(seed)) => Ok(LevelSource::Procedural(seed)),
            (None, None) => Ok(LevelSource::Procedural(crate::procgen::DEFAULT_SEED)),
        }
    }

    pub(super) fn spec(&self) -> String {
        match self {
            LevelSource::Procedural(seed) => format!("proc:{seed}"),
            LevelSource::File(p) => p.display().to_string(),
        }
    }

    pub(super) fn name(&self) -> String {
        match self {
            LevelSource::Procedural(seed) => format!("procedural level, seed {seed}"),
            LevelSource::File(p) => p
                .file_name()
                .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into()),
        }
    }

    pub(super) fn load(&self) -> Result<Scene, String> {
        crate::level::load(&self.spec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_source_from_arguments() {
        let a = PlayArgs::default();
        assert_eq!(
            LevelSource::from_args(&a).unwrap(),
            LevelSource::Procedural(crate::procgen::DEFAULT_SEED)
        );
        let a = PlayArgs {
            seed: Some(7),
            ..PlayArgs::default()
        };
        assert_eq!(LevelSource::from_args(&a).unwrap().spec(), "proc:7");
        let a = PlayArgs {
            level: Some("levels/colonnade.rhai".into()),
            seed: Some(7),
            ..PlayArgs::default()
        };
        assert_eq!(
            LevelSource::from_args(&a).unwrap(),
            LevelSource::File("levels/colonnade.rhai".into())
        );
        let a = PlayArgs {
            level: Some("proc:x".into()),
            ..PlayArgs::default()
        };
        assert!(LevelSource::from_args(&a).is_err());
    }
}
