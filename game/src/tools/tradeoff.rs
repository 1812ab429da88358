//! `tradeoff` (placeholder).

use clap::Args;

#[derive(Args, Debug)]
pub struct TradeoffArgs {
    pub level: String,
}

pub fn run(_args: &TradeoffArgs) -> Result<(), String> {
    Err("not implemented yet".into())
}
