//! `game`: the first-person SDF demo and the project's command-line tools.
//!
//! With no subcommand it plays the procedural level in a window. Subcommands:
//! `play` (window or headless simulation), `render` (headless frames + stats), `check` (validate a
//! level script), `capture` (frame-time capture along a camera path) and `tradeoff` (speed/accuracy
//! sweep). All rendering is done by the `engine` crate on the CPU.

mod app;
mod tools;

#[allow(unused_imports)]
use game::{headless, level, procgen, recording, sim};

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "game",
    version,
    about = "A first-person game rendered entirely on the CPU from signed distance fields"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Render frames of a level headlessly and report timings.
    Render(tools::render::RenderArgs),
    /// Check a level script: a one-line summary, or `file:line:col: message`.
    Check(tools::check::CheckArgs),
    /// Play a level in a window, or simulate it headlessly with `--headless`.
    Play(app::PlayArgs),
    /// Frame-time capture along a camera path: CSV, summary JSON and plot.
    Capture(tools::capture::CaptureArgs),
    /// Speed/accuracy sweep of every method and quality knob against a tight reference.
    Tradeoff(tools::tradeoff::TradeoffArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Render(args)) => tools::render::run(&args),
        Some(Command::Check(args)) => tools::check::run(&args),
        Some(Command::Play(args)) => app::run(&args),
        Some(Command::Capture(args)) => tools::capture::run(&args),
        Some(Command::Tradeoff(args)) => tools::tradeoff::run(&args),
        None => app::run(&app::PlayArgs::default()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
