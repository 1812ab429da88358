//! The `game` crate as a library: the simulation, the procedural level, level loading, headless
//! play and recorded play paths, shared by the `game` binary and the integration tests in `game/tests/`.

pub mod headless;
pub mod level;
pub mod procgen;
pub mod recording;
pub mod sim;
