//! Finding where the player can stand: the level's spawn marker, or a free floor point near a
//! position (below the level camera; after a hot reload put the player inside a wall).

use super::player::{Player, Tuning};
use engine::query::Collider;
use engine::Scene;
use glam::Vec3;

/// Farthest a downward search for a floor looks (m).
const MAX_DROP: f32 = 500.0;

/// The feet position and yaw the player starts at: the level's `spawn` if it is free (or can be
/// freed nearby), else a floor point below the level camera, else the camera position itself.
pub fn spawn_point(col: &Collider, scene: &Scene, t: &Tuning) -> (Vec3, f32) {
    let cam = &scene.env.camera;
    let cam_yaw = {
        let f = cam.forward;
        (-f.x).atan2(f.y).to_degrees()
    };
    if let Some((p, yaw)) = scene.env.spawn {
        let p = p.as_vec3();
        let feet = p + Vec3::Z * t.ground_gap;
        if stands_free(col, feet, t) {
            return (feet, yaw);
        }
        if let Some(f) = free_floor_near(col, p + Vec3::Z * t.height, t) {
            return (f, yaw);
        }
    }
    let eye = cam.position.as_vec3();
    match free_floor_near(col, eye, t) {
        Some(f) => (f, cam_yaw),
        None => (eye, cam_yaw),
    }
}

/// Is a standing capsule with its feet at `feet` clear of geometry?
pub fn stands_free(col: &Collider, feet: Vec3, t: &Tuning) -> bool {
    let (a, b) = Player::capsule(feet, t.height, t);
    col.capsule_clearance(a, b, t.radius).0 >= 0.0
}

/// The first free, walkable floor found below `from` or below points on rings around it (up to 40 m
/// away), as a feet position `ground_gap` above the floor.
pub fn free_floor_near(col: &Collider, from: Vec3, t: &Tuning) -> Option<Vec3> {
    const D: f32 = std::f32::consts::FRAC_1_SQRT_2;
    const DIRS: [(f32, f32); 8] = [
        (1.0, 0.0),
        (D, D),
        (0.0, 1.0),
        (-D, D),
        (-1.0, 0.0),
        (-D, -D),
        (0.0, -1.0),
        (D, -D),
    ];
    let mut candidates = vec![from];
    for ring in 1..=40 {
        let r = ring as f32;
        candidates.extend(DIRS.iter().map(|&(x, y)| from + Vec3::new(x, y, 0.0) * r));
    }
    candidates
        .into_iter()
        .find_map(|c| floor_below(col, c, t).filter(|&f| stands_free(col, f, t)))
}

/// The walkable floor straight below `p` (if `p` is in free space), as a feet position.
pub fn floor_below(col: &Collider, p: Vec3, t: &Tuning) -> Option<Vec3> {
    if col.distance(p) <= 0.0 {
        return None;
    }
    let hit = col.raycast(p, -Vec3::Z, MAX_DROP)?;
    // The slope a little above the hit: on the very edge of a ledge the gradient at the surface is
    // diagonal, just above the top face it is not.
    let n = col.normal(hit.point + Vec3::Z * 0.03);
    (n.z >= t.min_ground_z()).then(|| hit.point + Vec3::Z * t.ground_gap)
}
