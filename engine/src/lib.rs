//! `engine`: a CPU renderer and collision library for scenes made of signed distance fields.
//!
//! The pipeline, module by module:
//! - [`shape`] — the scene description (primitives, CSG, smooth blends, transforms, repetition,
//!   materials, n-ary blends, warps, swept profiles), validated on construction; [`primitive`]
//!   holds the distance formulas, [`profile`] the 2D profiles and their sweeps, [`warp`] the
//!   one-operand operators (offset, shell, elongation, polar repetition, twist, noise),
//!   [`heightfield`] terrain;
//! - [`scene`] — top-level objects with conservative [`bounds`] in a [`bvh`], plus camera
//!   ([`camera`]), lighting, fog and camera paths;
//! - [`tape`] — each object compiled once, with the scene, into a tree of specialised closures
//!   relative to its own anchor (sixteen-lane trees run on the two-half lanes of [`wide16`]);
//!   [`prune`] — a shape cut down to what a ball of space requires, the same field there bit for
//!   bit; [`cells`] — a world-space grid over a compound object whose cells hold its pruned
//!   tapes, built where samples land and kept for the scene's life;
//!   [`field`] — the evaluator over a chosen subset of objects ("model only what a region requires");
//!   [`reach`] — how far along a ray a bound provably stays above a threshold (directional steps);
//! - [`render`] — frustum culling, per-quad cone culling, per-pixel sphere tracing, over-relaxed
//!   tracing, recursive cone marching and interpolated patches, flat shading, on all cores;
//! - [`motion`] — where a moving object is at a time; [`edit`] — carving and adding material
//!   to a built scene, rebuilding only what an edit reaches;
//! - [`query`] — distance, normal, ray cast and sphere sweep for collision;
//! - [`script`] — level scripts in Rhai, sandboxed, turned into scenes.
//!
//! No window, audio or input code lives here; the `game` crate is the shell around it.

pub mod bounds;
pub mod bvh;
pub mod camera;
pub mod cells;
pub mod cost;
pub mod dual;
pub mod edit;
pub mod field;
pub mod gradient;
pub mod guard;
pub mod heightfield;
pub mod motion;
pub mod outline;
pub mod primitive;
pub mod profile;
pub mod prune;
pub mod query;
pub mod reach;
pub mod render;
pub mod scene;
pub mod script;
pub mod shape;
pub mod tape;
pub mod warp;
pub mod wide16;

pub use camera::{Camera, CameraPath, Keyframe, View};
pub use field::Field;
pub use render::{
    render, DebugView, EffectChoice, Effects, Frame, Method, Preset, Quality, RenderSettings, Stats,
};
pub use scene::{Environment, Fog, Lighting, Object, Scene, Source};
pub use shape::{Axis, Material, Shape, ShapeError};
