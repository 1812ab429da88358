//! Collision queries on a scene's distance field: distance and normal at a point, ray cast, and
//! conservative sphere and capsule sweeps.
//!
//! A [`Collider`] compiles every object of a scene once (relative to the world origin, so it suits
//! levels within a few kilometres of it) and keeps the scene's BVH; each query first picks the objects
//! whose world box can matter (the same BVH culling the renderer uses), then evaluates only those.
//! Distances are the engine's Lipschitz-1 bounds: never larger than the true distance, so stepping by
//! them can never jump over a surface. Sweeps use that to be conservative: a sweep never reports a free
//! path through geometry, whatever the speed, and never ends deeper than [`SKIN`]` / 2` inside it.

use crate::bounds::Aabb;
use crate::bvh::Bvh;
use crate::field::{Field, Local};
use crate::primitive::V3;
use crate::scene::Scene;
use glam::{DVec3, Vec3};

/// Farthest a point query looks: [`Collider::distance`] returns at most this many metres, and any
/// value at this cap means "nothing within it".
pub const SEARCH_RADIUS: f32 = 4.0;

/// Contact tolerance of sweeps (metres): a sweep stops once a sphere is closer than this to a surface
/// it is moving into.
pub const SKIN: f32 = 0.004;

/// Sphere-tracing steps a ray cast or sweep may take before it gives up (conservatively).
const MAX_STEPS: usize = 1024;

/// Where a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Distance along the (unit) ray.
    pub t: f32,
    pub point: Vec3,
    /// Unit surface normal at `point`.
    pub normal: Vec3,
    /// Index of the object hit in the scene.
    pub object: u32,
}

/// The result of a sweep: how far the shape may move, and what it touched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sweep {
    /// Fraction of the motion that is free, in `0..=1`.
    pub fraction: f32,
    /// Unit normal of the surface that stopped the motion (`None`: the whole motion is free).
    pub normal: Option<Vec3>,
}

/// Candidate objects for one query, as field-local indices.
struct Candidates(Vec<Local>);

/// Collision queries over one scene.
#[derive(Clone, Debug)]
pub struct Collider {
    field: Field,
    bvh: Bvh,
    /// Scene id → field-local index.
    local: Vec<Local>,
}

impl Collider {
    /// Compile every object of `scene` for collision queries.
    pub fn new(scene: &Scene) -> Collider {
        let ids: Vec<u32> = (0..scene.objects().len() as u32).collect();
        let field = Field::compile(scene, DVec3::ZERO, &ids);
        let mut local = vec![Local::MAX; scene.objects().len()];
        for (i, o) in field.objects.iter().enumerate() {
            local[o.scene_id as usize] = i as Local;
        }
        Collider {
            field,
            bvh: scene.bvh().clone(),
            local,
        }
    }

    /// Follow `scene` after it changed: the objects `changed` (by id) moved or were edited, and
    /// objects may have been appended (an edit cut one into pieces). Only those are taken again
    /// or added; the rest keep their entries.
    pub fn update(&mut self, scene: &Scene, changed: &[u32]) {
        let n = scene.objects().len();
        if n < self.local.len() || n > crate::field::MAX_FIELD_OBJECTS {
            *self = Collider::new(scene);
            return;
        }
        for &id in changed {
            let l = self.local.get(id as usize).copied().unwrap_or(Local::MAX);
            if l != Local::MAX {
                self.field.refresh(scene, l);
            }
        }
        let added: Vec<u32> = (self.local.len() as u32..n as u32).collect();
        if !added.is_empty() {
            let first = self.field.objects.len();
            self.field.extend(scene, &added);
            self.local
                .extend((first..first + added.len()).map(|l| l as Local));
        }
        if !changed.is_empty() || !added.is_empty() {
            self.bvh = scene.bvh().clone();
        }
    }

    /// Objects whose box passes `keep`.
    fn candidates(&self, keep: impl FnMut(&Aabb) -> bool) -> Candidates {
        let mut ids = Vec::new();
        self.bvh.query(keep, &mut ids);
        Candidates(
            ids.iter()
                .map(|&id| self.local[id as usize])
                .filter(|&l| l != Local::MAX)
                .collect(),
        )
    }

    /// Objects whose box is within `r` of `p`.
    fn near(&self, p: Vec3, r: f32) -> Candidates {
        let pd = p.as_dvec3();
        let r = r as f64;
        self.candidates(|b| b.distance(pd) <= r)
    }

    /// Objects whose box touches `region`.
    fn within(&self, region: Aabb) -> Candidates {
        self.candidates(|b| !b.intersect(&region).is_empty())
    }

    fn eval(&self, p: Vec3, c: &Candidates) -> f32 {
        self.field.distance(p, &c.0)
    }

    /// The hit record at `point` (`who` is the field-local object there).
    fn ray_hit(&self, t: f32, point: Vec3, who: Local) -> RayHit {
        RayHit {
            t,
            point,
            normal: self.gradient_of(point, who),
            object: self
                .field
                .objects
                .get(who as usize)
                .map_or(0, |o| o.scene_id),
        }
    }

    /// The gradient of the nearest candidate's field at `p` (the gradient of the union where it
    /// has one), normalised; `+Z` where there is none.
    fn gradient(&self, p: Vec3, c: &Candidates) -> Vec3 {
        self.gradient_of(p, self.field.nearest(p, &c.0).1)
    }

    /// The gradient of object `who`'s field at `p`, normalised; `+Z` where it has none (or there
    /// is no such object).
    fn gradient_of(&self, p: Vec3, who: Local) -> Vec3 {
        if who as usize >= self.field.objects.len() {
            return Vec3::Z;
        }
        let g = self.field.gradient(V3::new(p.x, p.y, p.z), who).g;
        let g = Vec3::new(g.x, g.y, g.z);
        if g.is_finite() && g.length_squared() > 1e-20 {
            g.normalize()
        } else {
            Vec3::Z
        }
    }

    /// Signed distance bound from `p` to the scene (negative inside), capped at [`SEARCH_RADIUS`].
    pub fn distance(&self, p: Vec3) -> f32 {
        let c = self.near(p, SEARCH_RADIUS);
        self.eval(p, &c).min(SEARCH_RADIUS)
    }

    /// Unit direction of steepest distance increase at `p` (the outward surface normal near a surface;
    /// `+Z` where the field is flat or nothing is within [`SEARCH_RADIUS`]).
    pub fn normal(&self, p: Vec3) -> Vec3 {
        let c = self.near(p, SEARCH_RADIUS);
        self.gradient(p, &c)
    }

    /// First surface along the ray `origin + t · dir` for `t` in `0..=max_t` (`dir` is normalised here).
    /// A ray starting inside geometry hits at `t = 0`.
    pub fn raycast(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<RayHit> {
        let dir = dir.normalize_or_zero();
        if dir == Vec3::ZERO || !origin.is_finite() || !max_t.is_finite() || max_t < 0.0 {
            return None;
        }
        let c = self.within(segment_box(origin, origin + dir * max_t, 0.0));
        let mut t = 0.0f32;
        for _ in 0..MAX_STEPS {
            let p = origin + dir * t;
            let (d, who) = self.field.nearest(p, &c.0);
            let eps = 1e-4 * (1.0 + t);
            if d < eps {
                return Some(self.ray_hit(t, p, who));
            }
            t += d;
            if t > max_t {
                return None;
            }
        }
        // Out of steps: report the closest point reached as a hit (conservative for line of sight).
        let p = origin + dir * t;
        let (_, who) = self.field.nearest(p, &c.0);
        Some(self.ray_hit(t, p, who))
    }

    /// Sweep a sphere of `radius` from `center` by `motion`. See [`Collider::sweep_points`].
    pub fn sweep_sphere(&self, center: Vec3, radius: f32, motion: Vec3) -> Sweep {
        self.sweep_points(&[center], radius, motion)
    }

    /// Sweep the capsule around segment `a`–`b` of `radius` by `motion` (the capsule is modelled by
    /// spheres along its axis at most `radius / 2` apart, which covers it to within 3.2 % of `radius`).
    pub fn sweep_capsule(&self, a: Vec3, b: Vec3, radius: f32, motion: Vec3) -> Sweep {
        self.sweep_points(&capsule_points(a, b, radius), radius, motion)
    }

    /// Smallest `distance − radius` over the capsule's axis spheres (negative: penetrating).
    pub fn capsule_clearance(&self, a: Vec3, b: Vec3, radius: f32) -> (f32, Vec3) {
        let pts = capsule_points(a, b, radius);
        let c = self.within(points_box(&pts, radius + SEARCH_RADIUS));
        let mut best = (f32::INFINITY, a);
        for &p in &pts {
            let d = self.eval(p, &c).min(SEARCH_RADIUS) - radius;
            if d < best.0 {
                best = (d, p);
            }
        }
        (best.0, self.gradient(best.1, &c))
    }

    /// Sweep a rigid set of spheres (all of `radius`, centred at `points`) by `motion`.
    ///
    /// Conservative sphere tracing: each step moves by the smallest clearance `distance − radius` over
    /// the spheres, which can never cross a surface. The sweep stops (returning the free fraction and the
    /// contact normal) when a sphere comes within [`SKIN`] of a surface it is moving into; grazing or
    /// leaving a surface it touches, it advances by at least `SKIN / 2`, so it ends at most `SKIN / 2`
    /// inside geometry. A sphere deeper than `SKIN` inside geometry does not move at all
    /// (`fraction = 0`, with the normal to push it out along). Zero motion returns `fraction = 1` with the normal of any surface in
    /// contact.
    pub fn sweep_points(&self, points: &[Vec3], radius: f32, motion: Vec3) -> Sweep {
        const MARGIN: f32 = 1.0;
        let len = motion.length();
        if points.is_empty() || !motion.is_finite() || !radius.is_finite() {
            return Sweep {
                fraction: 0.0,
                normal: None,
            };
        }
        let dir = if len > 1e-9 { motion / len } else { Vec3::ZERO };
        let mut region = points_box(points, radius + MARGIN);
        region = region.union(&points_box(
            &points.iter().map(|&p| p + motion).collect::<Vec<_>>(),
            radius + MARGIN,
        ));
        let c = self.within(region);
        let mut t = 0.0f32;
        for _ in 0..MAX_STEPS {
            // Smallest clearance over the spheres, capped: objects outside the region are farther.
            let mut gap = MARGIN;
            let mut at = points[0];
            for &p in points {
                let q = p + dir * t;
                let g = self.eval(q, &c) - radius;
                if g < gap {
                    gap = g;
                    at = q;
                }
            }
            if len <= 1e-9 {
                let normal = (gap < SKIN).then(|| self.gradient(at, &c));
                return Sweep {
                    fraction: 1.0,
                    normal,
                };
            }
            let mut step = gap;
            if gap < SKIN {
                let n = self.gradient(at, &c);
                if dir.dot(n) < -1e-4 || gap < -SKIN {
                    return Sweep {
                        fraction: (t / len).clamp(0.0, 1.0),
                        normal: Some(n),
                    };
                }
                step = gap.max(SKIN * 0.5);
            }
            t += step;
            if t >= len {
                return Sweep {
                    fraction: 1.0,
                    normal: None,
                };
            }
        }
        Sweep {
            fraction: (t / len).clamp(0.0, 1.0),
            normal: Some(-dir),
        }
    }
}

/// Sphere centres modelling the capsule `a`–`b`: both ends and enough in between to be `radius / 2`
/// apart at most.
pub fn capsule_points(a: Vec3, b: Vec3, radius: f32) -> Vec<Vec3> {
    let len = a.distance(b);
    let n = ((len / (radius * 0.5).max(1e-3)).ceil() as usize).clamp(1, 64);
    (0..=n).map(|i| a.lerp(b, i as f32 / n as f32)).collect()
}

fn segment_box(a: Vec3, b: Vec3, r: f32) -> Aabb {
    Aabb {
        lo: a.min(b).as_dvec3(),
        hi: a.max(b).as_dvec3(),
    }
    .expand(r as f64)
}

fn points_box(points: &[Vec3], r: f32) -> Aabb {
    points
        .iter()
        .fold(Aabb::EMPTY, |acc, &p| acc.union(&segment_box(p, p, r)))
}
