//! Playability checks with the engine's collision queries: the spawn is clear and on a floor, and a
//! flood fill of the floor the player can walk (a 0.5 m grid of capsule positions, climbing at most one
//! step at a time, dropping at most a few metres) reaches every pickup.

use crate::sim::pickups::{segment_distance, ORB_RADIUS, REACH};
use crate::sim::player::{Player, Tuning};
use crate::sim::spawn::{floor_below, stands_free};
use engine::query::Collider;
use engine::Scene;
use glam::{Vec2, Vec3};
use std::collections::{HashMap, VecDeque};

/// Grid spacing of the flood fill (m): smaller than the gap a capsule fits through.
pub const GRID: f32 = 0.5;
/// Deepest drop the fill follows (m).
pub const MAX_DROP: f32 = 3.5;
/// Most floor cells the fill visits before giving up.
pub const MAX_CELLS: usize = 400_000;

/// Check the level is playable: spawn clear and on the floor, every pickup reachable on foot.
pub fn validate(scene: &Scene) -> Result<(), String> {
    let t = Tuning::default();
    let col = Collider::new(scene);
    let (spawn, _) = scene
        .env
        .spawn
        .ok_or_else(|| "the level has no spawn point".to_string())?;
    let spawn = spawn.as_vec3();
    let feet = floor_below(&col, spawn + Vec3::Z * 0.3, &t)
        .ok_or_else(|| format!("no walkable floor under the spawn {spawn}"))?;
    if (feet.z - t.ground_gap - spawn.z).abs() > 0.1 {
        return Err(format!(
            "the spawn {spawn} is not on the floor (floor at {:.2})",
            feet.z - t.ground_gap
        ));
    }
    if !stands_free(&col, feet, &t) {
        return Err(format!("the spawn {spawn} is inside geometry"));
    }
    if scene.env.pickups.is_empty() {
        return Err("the level has no pickups".into());
    }
    let reached = flood(&col, feet, &t)?;
    for p in &scene.env.pickups {
        let p = p.as_vec3();
        if col.distance(p) < ORB_RADIUS {
            return Err(format!("the pickup at {p} is inside geometry"));
        }
        let ok = reached.iter().any(|&f| {
            let (a, b) = Player::capsule(f, t.height, &t);
            segment_distance(p, a, b) <= t.radius + REACH - 0.1
        });
        if !ok {
            return Err(format!("the pickup at {p} cannot be reached on foot"));
        }
    }
    Ok(())
}

/// Feet positions reachable on foot from `start`.
pub fn flood(col: &Collider, start: Vec3, t: &Tuning) -> Result<Vec<Vec3>, String> {
    let key = |p: Vec3| {
        (
            (p.x / GRID).round() as i32,
            (p.y / GRID).round() as i32,
            (p.z / 0.2).round() as i32,
        )
    };
    let mut seen: HashMap<(i32, i32, i32), Vec3> = HashMap::new();
    let mut queue = VecDeque::new();
    seen.insert(key(start), start);
    queue.push_back(start);
    while let Some(p) = queue.pop_front() {
        if seen.len() > MAX_CELLS {
            return Err(format!("the walkable area has more than {MAX_CELLS} cells"));
        }
        for d in [Vec2::X, Vec2::Y, -Vec2::X, -Vec2::Y] {
            // Two half steps, so stairs with treads narrower than the grid are climbed one riser at
            // a time; at each, the capsule is dropped from a step above the floor, like the player.
            let Some(f) = [0.5, 1.0].into_iter().try_fold(p, |at, k| {
                let q = Vec3::new(
                    p.x + d.x * GRID * k,
                    p.y + d.y * GRID * k,
                    at.z + t.step_height,
                );
                Player::rest_on_floor(col, q, t.step_height + MAX_DROP, t)
            }) else {
                continue;
            };
            let k = key(f);
            if seen.contains_key(&k) {
                continue;
            }
            seen.insert(k, f);
            queue.push_back(f);
        }
    }
    Ok(seen.into_values().collect())
}
