//! The procedural level: a seed becomes a grid of rooms joined by corridors (always connected), with
//! stairs and ramps between floor heights, pillars, arches, platforms, planters, lamps and glowing
//! pickups, moving lifts, doors and a shuttle ([`movers`]), a spawn point, lighting, fog, a default camera
//! and a "flythrough" camera path.
//!
//! Deterministic on every machine: all choices come from a SplitMix64 generator ([`rng`]) and use basic
//! arithmetic only. [`layout`] plans the rooms and corridors, [`build`] turns the plan into shapes,
//! [`path`] makes the camera path, and [`validate`] checks a level is playable with collision queries.

pub mod build;
pub mod layout;
pub mod movers;
pub mod path;
pub mod rng;
pub mod validate;

use engine::render::Quality;
use engine::{Camera, Environment, Fog, Lighting, Scene};
use glam::{DVec3, Vec3};
use layout::Layout;
use rng::Rng;

pub use validate::validate;

/// The seed `proc:` levels and the game default to.
pub const DEFAULT_SEED: u64 = 1;

/// Generate the level for `seed`.
pub fn generate(seed: u64) -> Result<Scene, String> {
    // Decorrelate nearby seeds.
    let mut rng = Rng::new(seed ^ 0xA076_1D64_78BD_642F);
    let layout = Layout::generate(&mut rng);
    let mut b = build::Builder::default();
    b.level(&layout, &mut rng)
        .map_err(|e| format!("proc:{seed}: {e}"))?;

    let start = &layout.rooms[0];
    // Face the first doorway of the spawn room (it is in the south-west corner: east or north).
    let east = layout.door(0, 0);
    let yaw = if east { -90.0 } else { 0.0 };
    let spawn = DVec3::new(start.cx, start.cy, start.floor);
    let ahead = if east { DVec3::X } else { DVec3::Y };
    let back = if east { start.hx } else { start.hy } - 1.5;
    let cam_pos = spawn - ahead * back + DVec3::new(0.0, 0.0, 2.6);
    let camera = Camera::look_at(cam_pos, spawn + ahead * 14.0 + DVec3::Z * 1.6, 75.0);

    let sky = Vec3::new(0.56, 0.68, 0.86).map(build::linear);
    let mut env = Environment {
        camera,
        lighting: Lighting {
            sun: Vec3::new(-0.45, -0.7, 1.2).normalize(),
            ambient: 0.25,
            diffuse: 0.8,
            ..Lighting::default()
        },
        background: sky,
        fog: Some(Fog {
            color: sky,
            density: 0.012,
        }),
        quality: Quality {
            max_distance: 140.0,
            ..Quality::default()
        },
        spawn: Some((spawn, yaw)),
        pickups: b.pickups,
        ..Environment::default()
    };
    env.paths
        .insert("flythrough".into(), path::flythrough(&layout));
    let mut scene = Scene::new(b.shapes, env).map_err(|e| format!("proc:{seed}: {e}"))?;
    for m in movers::movers(&layout).map_err(|e| format!("proc:{seed}: {e}"))? {
        scene
            .add_mover(&m.shape, Some(m.material), m.motion)
            .map_err(|e| format!("proc:{seed}: {e}"))?;
    }
    Ok(scene)
}
