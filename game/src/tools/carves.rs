//! A seeded set of carves aimed at what a camera sees, for `render --carves N`: each picks a
//! random pixel, casts its ray with the collision queries, and carves where it meets a wall
//! (a near-vertical surface within the tool's range of the camera's view, so the carves spread
//! over the visible walls as a player's would), with the game's carving radius or another. Each
//! carve's update (the scene's edit and the collider's) is timed.

use crate::procgen::rng::Rng;
use crate::sim::tool::{aim, Mode};
use engine::edit::Edit;
use engine::query::Collider;
use engine::{Camera, Scene};
use std::time::Instant;

/// Farthest from the camera a carve lands (m).
pub const MAX_RANGE: f32 = 60.0;

/// Apply `n` seeded carves of `radius` to `scene` aimed from `camera`; returns each update's
/// time (ms).
pub fn carve_visible(
    scene: &mut Scene,
    camera: &Camera,
    n: usize,
    seed: u64,
    radius: f32,
) -> Result<Vec<f64>, String> {
    let view = camera.view(1280, 720);
    let [a, b, c, d] = view.corner_dirs();
    let origin = camera.position.as_vec3();
    let mut collider = Collider::new(scene);
    let mut rng = Rng::new(seed);
    let mut times = Vec::with_capacity(n);
    let mut tries = 0;
    while times.len() < n {
        tries += 1;
        if tries > 50 * n + 1000 {
            return Err(format!(
                "only {} of {n} carves found a wall in view",
                times.len()
            ));
        }
        let (u, v) = (rng.range(0.0, 1.0) as f32, rng.range(0.0, 1.0) as f32);
        let dir = (a.lerp(b, u)).lerp(c.lerp(d, u), v).normalize();
        let Some(hit) = collider.raycast(origin, dir, MAX_RANGE) else {
            continue;
        };
        if hit.normal.z.abs() > 0.3 {
            continue;
        }
        let edit = Edit {
            radius,
            ..aim(Mode::Carve, hit.point, hit.normal)
        };
        let start = Instant::now();
        let report = scene
            .apply_edit(edit)
            .map_err(|e| format!("carve {}: {e}", times.len()))?;
        collider.update(scene, &report.objects);
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    Ok(times)
}
