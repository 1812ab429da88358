//! What each object of a scene costs a view: how often its tape runs per pixel, and its share of
//! all the shape nodes evaluated, for the level designer asking "which object makes my hall slow?"
//! (`check LEVEL --objects`, the game's inspect overlay).
//!
//! The estimate traces one ray per pixel of a small image of the view (sphere tracing, stopping
//! where the distance is below the pixel's footprint) through the same field scan the renderer
//! and the collision queries use ([`Field::nearest_visiting`]), over the objects whose boxes the
//! ray passes through in the order it leaves them (as the marcher's lists are kept; scanned in
//! index order instead, the first object of the list ran at every step and the procedural
//! level's ground slab came out at 32 % of the view), and counts each object whose tape the scan
//! runs, not those its box lets it skip. An
//! object's node evaluations are those runs times its shape's node count. The renderer's cone
//! marcher shares most of that work between neighbouring pixels and narrows each quad's list
//! first, so absolute figures differ from its `evals/px`; what the estimate gives is the ranking
//! and the proportions, which is what a designer acts on. Counting costs nothing in the renderer:
//! the scan's visitor is a closure that does nothing there.

use crate::camera::Camera;
use crate::field::{Field, Local};
use crate::render::Frustum;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;

/// How the estimate is made.
#[derive(Clone, Copy, Debug)]
pub struct CostConfig {
    /// Size of the traced image (one ray per pixel).
    pub width: u32,
    pub height: u32,
    /// Rays stop beyond this distance (the level's own render distance by default).
    pub max_distance: Option<f32>,
}

impl Default for CostConfig {
    fn default() -> Self {
        CostConfig {
            width: 320,
            height: 180,
            max_distance: None,
        }
    }
}

/// One object's cost in a view.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObjectCost {
    /// Runs of the object's tape per pixel.
    pub evals_per_pixel: f64,
    /// Shape nodes of the object evaluated per pixel (tape runs × node count).
    pub nodes_per_pixel: f64,
    /// The object's share of all nodes evaluated in the view, in `0..=1`.
    pub share: f64,
}

/// The costs of every object of a scene in one view.
#[derive(Clone, Debug, Default)]
pub struct ViewCost {
    /// Per scene object (by index); zero for objects outside the view.
    pub objects: Vec<ObjectCost>,
    /// Field scans per pixel (sphere-tracing steps).
    pub steps_per_pixel: f64,
    /// Objects in the view frustum.
    pub visible: usize,
}

/// Most sphere-tracing steps per ray (a grazing ray that runs out counts what it spent).
const MAX_STEPS: u32 = 256;

/// Where the ray from the origin along `dir` enters and leaves the box `lo..hi` (`None` if it
/// misses; an infinite box is all of the ray).
fn slab(lo: Vec3, hi: Vec3, dir: Vec3) -> Option<(f32, f32)> {
    let inv = dir.recip();
    let (a, b) = (lo * inv, hi * inv);
    let (near, far) = (a.min(b), a.max(b));
    // NaN (0 · ∞ on an axis the ray runs along, at an infinite box face) means "no limit".
    let pick = |v: f32, or: f32| if v.is_nan() { or } else { v };
    let enter = pick(near.x, f32::NEG_INFINITY)
        .max(pick(near.y, f32::NEG_INFINITY))
        .max(pick(near.z, f32::NEG_INFINITY));
    let exit = pick(far.x, f32::INFINITY)
        .min(pick(far.y, f32::INFINITY))
        .min(pick(far.z, f32::INFINITY));
    (enter <= exit).then_some((enter, exit))
}

/// Estimate what each object of `scene` costs the view from `camera`.
pub fn run(scene: &Scene, camera: &Camera, config: &CostConfig) -> ViewCost {
    let (w, h) = (config.width.max(1), config.height.max(1));
    let view = camera.view(w, h);
    let far = config
        .max_distance
        .unwrap_or(scene.env.quality.sanitized().max_distance);
    let frustum = Frustum::new(&view, far);
    let origin = camera.position;
    let field = Field::compile(
        scene,
        origin,
        &crate::render::visible(scene, origin, &frustum),
    );
    let n = field.objects.len();
    let footprint = 2.0 * (camera.hfov_deg.to_radians() * 0.5).tan() / w as f32;
    let (runs, steps) = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut runs = vec![0u64; n];
            let mut steps = 0u64;
            let mut exits: Vec<(f32, Local)> = Vec::new();
            let mut list: Vec<Local> = Vec::new();
            for x in 0..w {
                let dir = view.pixel_dir(x, y);
                // As the marcher's lists: the objects whose boxes the ray passes through, in the
                // order the ray leaves them, those it has left dropped as it goes.
                exits.clear();
                for (i, b) in field.culling.iter().enumerate() {
                    if let Some((enter, exit)) = slab(b.lo, b.hi, dir) {
                        if exit > 0.0 && enter <= far {
                            exits.push((exit, i as Local));
                        }
                    }
                }
                exits.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
                list.clear();
                list.extend(exits.iter().map(|&(_, i)| i));
                let mut first = 0;
                let mut t = 0.0f32;
                for _ in 0..MAX_STEPS {
                    while first < exits.len() && exits[first].0 < t {
                        first += 1;
                    }
                    if first == list.len() {
                        break;
                    }
                    steps += 1;
                    let (d, _) =
                        field.nearest_visiting(dir * t, &list[first..], |i| runs[i as usize] += 1);
                    if d < footprint * 0.5 * t.max(1e-3) || !d.is_finite() {
                        break;
                    }
                    t += d;
                    if t > far {
                        break;
                    }
                }
            }
            (runs, steps)
        })
        .reduce(
            || (vec![0u64; n], 0),
            |(mut a, sa), (b, sb)| {
                a.iter_mut().zip(&b).for_each(|(a, b)| *a += b);
                (a, sa + sb)
            },
        );
    let pixels = (w as u64 * h as u64) as f64;
    let mut objects = vec![ObjectCost::default(); scene.objects().len()];
    for (o, &r) in field.objects.iter().zip(&runs) {
        let nodes = scene.objects()[o.scene_id as usize].shape.node_count() as f64;
        let c = &mut objects[o.scene_id as usize];
        c.evals_per_pixel += r as f64 / pixels;
        c.nodes_per_pixel += r as f64 * nodes / pixels;
    }
    let total: f64 = objects.iter().map(|c| c.nodes_per_pixel).sum();
    if total > 0.0 {
        for c in &mut objects {
            c.share = c.nodes_per_pixel / total;
        }
    }
    ViewCost {
        objects,
        steps_per_pixel: steps as f64 / pixels,
        visible: field.objects.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::{Material, Shape};
    use glam::DVec3;

    fn ball(r: f32, at: DVec3) -> Shape {
        Shape::sphere(r).unwrap().translate(at).unwrap()
    }

    fn scene(shapes: Vec<Shape>) -> Scene {
        let mut objects = Vec::new();
        for s in shapes {
            crate::scene::split_object(&s, Some(Material::default()), &mut objects).unwrap();
        }
        Scene::from_objects(objects, Default::default())
    }

    #[test]
    fn an_object_behind_the_camera_costs_nothing_and_the_shares_sum_to_one() {
        let s = scene(vec![
            ball(1.0, DVec3::new(0.0, 5.0, 0.0)),
            ball(1.0, DVec3::new(0.0, -5.0, 0.0)),
        ]);
        let cam = Camera::look_at(DVec3::ZERO, DVec3::new(0.0, 5.0, 0.0), 60.0);
        let c = run(&s, &cam, &CostConfig::default());
        assert_eq!(c.visible, 1);
        assert!(c.objects[0].evals_per_pixel > 1.0, "{:?}", c.objects[0]);
        assert_eq!(c.objects[1], ObjectCost::default());
        let sum: f64 = c.objects.iter().map(|o| o.share).sum();
        assert!((sum - 1.0).abs() < 1e-9, "{sum}");
    }

    #[test]
    fn a_detailed_object_costs_more_than_a_simple_one_of_the_same_size() {
        // Two balls side by side, one a blend of many small spheres: same screen area, more nodes.
        let mut blob = ball(0.5, DVec3::ZERO);
        for i in 0..12 {
            let a = i as f64 * 0.5;
            let b = ball(0.4, DVec3::new(0.5 * a.cos(), 0.0, 0.5 * a.sin()));
            blob = blob.smooth_union(&b, 0.2).unwrap();
        }
        let s = scene(vec![
            ball(1.0, DVec3::new(-1.5, 6.0, 0.0)),
            blob.translate(DVec3::new(1.5, 6.0, 0.0)).unwrap(),
        ]);
        let cam = Camera::look_at(DVec3::ZERO, DVec3::new(0.0, 6.0, 0.0), 60.0);
        let c = run(&s, &cam, &CostConfig::default());
        assert!(
            c.objects[1].share > 2.0 * c.objects[0].share,
            "{:?}",
            c.objects
        );
    }
}
