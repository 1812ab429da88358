//! The windowed game (placeholder until the game issue lands).

use clap::Args;

#[derive(Args, Debug, Default)]
pub struct PlayArgs {
    /// Play this level script instead of the procedural level.
    #[arg(long)]
    pub level: Option<String>,
}

pub fn run(_args: &PlayArgs) -> Result<(), String> {
    Err("the window is not implemented yet; try `render`".into())
}
