//! The command-line tools: each submodule is an argument struct (clap) and a `run` function, plus the
//! parts they share (`frametime` capture core, `metrics`, `plot`, `carves` for seeded edits, and the
//! progress bar below).

pub mod capture;
pub mod carves;
pub mod check;
pub mod effects;
pub mod frametime;
pub mod metrics;
pub mod plot;
pub mod render;
pub mod tradeoff;
pub mod tradeoff_report;

use std::io::IsTerminal;

/// A progress bar over `len` steps counted in `unit`s, drawn on stderr only when stderr is a
/// terminal (so logs and test output stay clean); `None` otherwise.
pub fn progress(len: u64, unit: &str) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(len);
    let template = format!("{{bar:40}} {{pos}}/{{len}} {unit}  {{msg}}  eta {{eta}}");
    if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
        bar.set_style(style);
    }
    Some(bar)
}
