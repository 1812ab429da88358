//! `capture` (placeholder).

use clap::Args;

#[derive(Args, Debug)]
pub struct CaptureArgs {
    pub level: String,
}

pub fn run(_args: &CaptureArgs) -> Result<(), String> {
    Err("not implemented yet".into())
}
