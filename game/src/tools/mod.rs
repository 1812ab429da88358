//! The command-line tools: each submodule is an argument struct (clap) and a `run` function, plus the
//! helpers they share (`frametime` capture core, `metrics`, `plot`).

pub mod capture;
pub mod check;
pub mod frametime;
pub mod metrics;
pub mod plot;
pub mod render;
pub mod tradeoff;
pub mod tradeoff_report;
