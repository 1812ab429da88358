//! The command-line tools: each submodule is an argument struct (clap) and a `run` function.

pub mod capture;
pub mod check;
pub mod render;
pub mod tradeoff;
