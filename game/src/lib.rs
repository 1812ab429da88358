//! The `game` crate as a library: the simulation, the procedural level, level loading, headless
//! play, recorded play paths and frame-time verdicts, shared by the `game` binary and the integration tests in `game/tests/`.

pub mod compare;
pub mod headless;
pub mod level;
pub mod procgen;
pub mod recording;
pub mod sim;
