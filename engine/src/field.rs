//! The scene's distance field, compiled for one evaluation origin, over a chosen subset of objects.
//!
//! This is the "model only what a region requires" evaluator: a [`Field`] holds tapes only for the
//! objects it was built with (for a frame: those in the view frustum), and every evaluation takes a list
//! of *local* object indices (for a screen quad: those its cone can reach). Within a list, an object
//! whose box is already farther than the best distance found is skipped without running its tape;
//! each object contributes `max(tape, signed box distance)`, which keeps the field exact where the tape
//! is exact, Lipschitz-1, and never larger than the true distance.

use crate::bounds::Aabb32;
use crate::scene::Scene;
use crate::shape::Material;
use crate::tape::{self, Tape};
use glam::{DVec3, Vec3};

/// One compiled object.
#[derive(Clone, Debug)]
pub struct FieldObject {
    pub tape: Tape,
    /// Box relative to the origin.
    pub bounds: Aabb32,
    /// The box as centre and half-extent (for its signed distance on the hot path).
    center: Vec3,
    half: Vec3,
    /// False for infinite objects (their box is not used).
    pub bounded: bool,
    pub material: Material,
    /// Index of the object in the scene.
    pub scene_id: u32,
}

/// A compiled field over a subset of a scene's objects, relative to `origin`.
#[derive(Clone, Debug, Default)]
pub struct Field {
    pub origin: DVec3,
    pub objects: Vec<FieldObject>,
    /// Per object, its box centre and half-extent, packed for the scan in [`Field::nearest`]
    /// (infinite objects have an infinite half-extent, so their box never prunes them).
    boxes: Vec<[Vec3; 2]>,
}

/// Index of an object within a [`Field`].
pub type Local = u16;

/// Most objects one field may hold (local indices are `u16`).
pub const MAX_FIELD_OBJECTS: usize = u16::MAX as usize;

impl Field {
    /// Compile the objects `ids` of `scene` relative to `origin` (at most [`MAX_FIELD_OBJECTS`]).
    pub fn compile(scene: &Scene, origin: DVec3, ids: &[u32]) -> Field {
        let objects = ids
            .iter()
            .take(MAX_FIELD_OBJECTS)
            .map(|&id| {
                let o = &scene.objects()[id as usize];
                let bounds = o.bounds.relative_to(origin);
                let bounded = o.bounds.is_finite();
                let (center, half) = if bounded {
                    ((bounds.lo + bounds.hi) * 0.5, (bounds.hi - bounds.lo) * 0.5)
                } else {
                    (Vec3::ZERO, Vec3::ZERO)
                };
                FieldObject {
                    // Every object compiled once when the scene was built, so this cannot fail.
                    tape: tape::compile(&o.shape, origin).unwrap_or_default(),
                    bounds,
                    center,
                    half,
                    bounded,
                    material: o.material,
                    scene_id: id,
                }
            })
            .collect::<Vec<FieldObject>>();
        let boxes = objects
            .iter()
            .map(|o| {
                if o.bounded {
                    [o.center, o.half]
                } else {
                    [Vec3::ZERO, Vec3::INFINITY]
                }
            })
            .collect();
        Field {
            origin,
            objects,
            boxes,
        }
    }

    /// All local indices, `0..len`.
    pub fn all(&self) -> Vec<Local> {
        (0..self.objects.len() as Local).collect()
    }

    /// Distance bound at `p` over the objects in `list`; `f32::INFINITY` for an empty list.
    #[inline]
    pub fn distance(&self, p: Vec3, list: &[Local]) -> f32 {
        self.nearest(p, list).0
    }

    /// Distance bound at `p` and the local index of the object that gave it.
    #[inline(always)]
    pub fn nearest(&self, p: Vec3, list: &[Local]) -> (f32, Local) {
        if let [i] = list {
            // One object: nothing to prune, but its box still tightens a loose bound far away.
            let [c, h] = self.boxes[*i as usize];
            let f = self.objects[*i as usize].tape.eval(p);
            return (f.max(crate::primitive::cuboid(p - c, h)), *i);
        }
        let mut best = f32::INFINITY;
        let mut who = Local::MAX;
        for &i in list {
            let [c, h] = self.boxes[i as usize];
            let q = (p - c).abs() - h;
            // Squared distance outside the box: prune without a square root.
            let out2 = q.max(Vec3::ZERO).length_squared();
            if out2 > 0.0 && (best <= 0.0 || out2 >= best * best) {
                continue;
            }
            // Signed box distance (-inf for infinite objects, so `max` keeps the tape's value).
            let sd = out2.sqrt() + q.max_element().min(0.0);
            let d = self.objects[i as usize].tape.eval(p).max(sd);
            if d < best {
                best = d;
                who = i;
            }
        }
        (best, who)
    }
}
