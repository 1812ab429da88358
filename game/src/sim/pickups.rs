//! The level's pickups: which are left, collecting them by touching them, and the render scene that
//! shows each remaining one as a glowing orb.

use engine::scene::split_object;
use engine::{Material, Scene, Shape};
use glam::{DVec3, Vec3};

/// Radius of a pickup's orb (m).
pub const ORB_RADIUS: f32 = 0.3;

/// How close the player's capsule surface must come to a pickup's centre to take it (m).
pub const REACH: f32 = 0.6;

/// The pickups of a level.
#[derive(Clone, Debug, Default)]
pub struct Pickups {
    items: Vec<(DVec3, bool)>,
}

impl Pickups {
    pub fn new(positions: &[DVec3]) -> Pickups {
        Pickups {
            items: positions.iter().map(|&p| (p, false)).collect(),
        }
    }

    pub fn total(&self) -> usize {
        self.items.len()
    }

    pub fn collected(&self) -> usize {
        self.items.iter().filter(|i| i.1).count()
    }

    /// All collected, and there was at least one.
    pub fn is_complete(&self) -> bool {
        !self.items.is_empty() && self.items.iter().all(|i| i.1)
    }

    pub fn remaining(&self) -> Vec<DVec3> {
        self.items.iter().filter(|i| !i.1).map(|i| i.0).collect()
    }

    /// Is this the same list of positions (hot reload keeps progress then)?
    pub fn same_positions(&self, positions: &[DVec3]) -> bool {
        self.items.len() == positions.len()
            && self.items.iter().zip(positions).all(|(i, p)| i.0 == *p)
    }

    /// Take every pickup within reach of the capsule `a`–`b` of `radius`; returns how many.
    pub fn collect(&mut self, a: Vec3, b: Vec3, radius: f32) -> usize {
        let mut n = 0;
        for (p, taken) in &mut self.items {
            if !*taken && segment_distance(p.as_vec3(), a, b) <= radius + REACH {
                *taken = true;
                n += 1;
            }
        }
        n
    }

    /// `level` plus an orb and a thin halo ring per remaining pickup.
    pub fn render_scene(&self, level: &Scene) -> Scene {
        let mut objects = level.objects().to_vec();
        let glow = Material {
            color: Vec3::new(0.35, 1.0, 0.75),
            emissive: 1.0,
        };
        let ring = Material {
            color: Vec3::new(1.0, 0.85, 0.35),
            emissive: 1.0,
        };
        for (p, _) in self.items.iter().filter(|i| !i.1) {
            let orb = Shape::sphere(ORB_RADIUS).and_then(|s| s.with_material(glow));
            let halo = Shape::torus(0.5, 0.035).and_then(|s| s.with_material(ring));
            for s in [orb, halo].into_iter().flatten() {
                if let Ok(s) = s.translate(*p) {
                    // A fixed, valid shape: this cannot fail; a failure only leaves the orb out.
                    let _ = split_object(&s, None, &mut objects);
                }
            }
        }
        Scene::from_objects(objects, level.env.clone())
    }
}

/// Distance from `p` to the segment `a`–`b`.
pub fn segment_distance(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}
