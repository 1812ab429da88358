//! The scene's distance field at points relative to one origin, over a chosen subset of objects.
//!
//! This is the "model only what a region requires" evaluator: a [`Field`] holds tapes only for the
//! objects it was built with (for a frame: those in the view frustum), shared with the scene, which
//! compiled each once relative to the object's anchor; a point gets each object's shift (origin to
//! anchor) added before its tape runs, and, where the object has a grid of pruned cells
//! ([`crate::cells`]) and the point's lanes share a cell, runs that cell's tape (the same values).
//! Building a field copies boxes and shares tapes, so a frame's cull stage no longer grows with
//! what its objects' tapes cost to compile (the 20,000-object plaza: 13 → 1.6 ms).
//!
//! Every evaluation takes a list of *local* object indices (for a screen quad: those its cone can
//! reach). Within a list, an object whose box is already farther than the best distance found is
//! skipped without running its tape; each object contributes `max(tape, signed box distance)`,
//! which keeps the field exact where the tape is exact, Lipschitz-1, and never larger than the
//! true distance (objects whose tape is never below that box distance, such as exact primitives
//! and differences of them, skip the box).
//!
//! `Field::scan_reach` adds the union's [reach](crate::reach) along a ray to the same scan.
//!
//! [`Field::nearest4`] and [`Field::nearest16`] are the batch forms of [`Field::nearest`] for four and
//! sixteen points (packets of rays in the marcher), written once with it over a [`Lane`]: an object is skipped
//! only where its box prunes it for all four lanes, and since a pruned object is never nearer than the
//! best found, every lane's distance and object equal `nearest` at that lane's point, bit for bit.

use crate::bounds::Aabb32;
use crate::cells::Cells;
use crate::dual::Dual;
use crate::primitive::{self as prim, f32x16, f32x4, f32x8, Lane, V3};
use crate::reach::{self, Ray};
use crate::scene::Scene;
use crate::shape::Material;
use crate::tape::{GradLane, Tape, TapeLane};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::sync::Arc;

/// One compiled object.
#[derive(Clone, Debug)]
pub struct FieldObject {
    /// The object's tape, shared with the scene (compiled relative to its anchor).
    pub tape: Arc<Tape>,
    /// Added to a point relative to the field's origin to make it relative to the tape's anchor.
    pub shift: Vec3,
    /// The tape pruned per cell of a grid over the object (see [`crate::cells`]).
    pub cells: Option<Arc<Cells>>,
    /// Box relative to the origin.
    pub bounds: Aabb32,
    /// The box as centre and half-extent (for its signed distance on the hot path).
    center: Vec3,
    half: Vec3,
    /// False for infinite objects (their box is not used).
    pub bounded: bool,
    /// The tape is never below the box's signed distance
    /// ([`crate::bounds::distance_above_bounds`]), so the scan skips that box distance.
    pub tight: bool,
    pub material: Material,
    /// Index of the object in the scene.
    pub scene_id: u32,
    /// The object's solid inside a box, in world coordinates (see [`crate::outline`]).
    pub outline: std::sync::Arc<crate::outline::Outline>,
}

/// A compiled field over a subset of a scene's objects, relative to `origin`.
#[derive(Clone, Debug, Default)]
pub struct Field {
    pub origin: DVec3,
    pub objects: Vec<FieldObject>,
    /// Per object, its box centre and half-extent, packed for the scan in [`Field::nearest`]
    /// (infinite objects have an infinite half-extent, so their box never prunes them), and its
    /// tape's shift.
    boxes: Vec<[Vec3; 3]>,
    /// Per object, its `tight` flag, packed for the scan.
    tight: Vec<bool>,
    /// Per object, its box for the per-quad cone tests: the box itself, or all of space for an
    /// infinite object (see `bounded`), packed.
    pub culling: Vec<Aabb32>,
}

/// Index of an object within a [`Field`].
pub type Local = u16;

/// Most objects one field may hold (local indices are `u16`).
pub const MAX_FIELD_OBJECTS: usize = u16::MAX as usize;

impl Field {
    /// The objects `ids` of `scene` for evaluation at points relative to `origin` (at most
    /// [`MAX_FIELD_OBJECTS`]). Nothing is compiled here but the unbounded objects at an anchor
    /// not seen lately: each bounded object's tape was compiled once with the scene, relative to
    /// its own anchor, and takes the offset from `origin` to that anchor (rounded to `f32` from
    /// `f64`, so as precise as compiling relative to `origin`, which folded the same offset into
    /// the tape's own translation).
    pub fn compile(scene: &Scene, origin: DVec3, ids: &[u32]) -> Field {
        let ids = &ids[..ids.len().min(MAX_FIELD_OBJECTS)];
        let unbounded = if ids
            .iter()
            .any(|&id| scene.objects()[id as usize].tape.is_none())
        {
            Some(scene.unbounded_tapes(origin))
        } else {
            None
        };
        let objects = ids
            .par_iter()
            .with_min_len(256)
            .map(|&id| field_object(scene, origin, id, unbounded.as_ref()))
            .collect::<Vec<FieldObject>>();
        let mut field = Field {
            origin,
            objects,
            ..Field::default()
        };
        field.pack();
        field
    }

    /// Take object `local` again from `scene` (which must hold its scene id), after the scene
    /// moved or edited it; every other object keeps its entry.
    pub fn refresh(&mut self, scene: &Scene, local: Local) {
        let i = local as usize;
        let id = self.objects[i].scene_id;
        let unbounded = scene.objects()[id as usize]
            .tape
            .is_none()
            .then(|| scene.unbounded_tapes(self.origin));
        self.objects[i] = field_object(scene, self.origin, id, unbounded.as_ref());
        let (b, c) = packed(&self.objects[i]);
        self.boxes[i] = b;
        self.tight[i] = self.objects[i].tight;
        self.culling[i] = c;
    }

    /// Append the objects `ids` of `scene` (objects the scene gained since this field was built).
    pub fn extend(&mut self, scene: &Scene, ids: &[u32]) {
        let unbounded = ids
            .iter()
            .any(|&id| scene.objects()[id as usize].tape.is_none())
            .then(|| scene.unbounded_tapes(self.origin));
        for &id in ids {
            let o = field_object(scene, self.origin, id, unbounded.as_ref());
            let (b, c) = packed(&o);
            self.boxes.push(b);
            self.tight.push(o.tight);
            self.culling.push(c);
            self.objects.push(o);
        }
    }

    /// The packed per-object arrays the scans read.
    fn pack(&mut self) {
        let (boxes, culling) = self.objects.iter().map(packed).unzip();
        self.boxes = boxes;
        self.culling = culling;
        self.tight = self.objects.iter().map(|o| o.tight).collect();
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

    /// Distance bound at `p` and the local index of the object that gave it (`Local::MAX` for an
    /// empty list).
    #[inline(always)]
    pub fn nearest(&self, p: Vec3, list: &[Local]) -> (f32, Local) {
        self.scan(V3::new(p.x, p.y, p.z), list)
    }

    /// [`Field::nearest`] at four points (lane `i` of `p[0]`, `p[1]`, `p[2]`): per lane, exactly the
    /// distance and object `nearest` gives at that point.
    #[inline]
    pub fn nearest4(&self, p: [f32x4; 3], list: &[Local]) -> (f32x4, [Local; 4]) {
        let (d, who) = self.scan(V3::new(p[0], p[1], p[2]), list);
        (d, who.to_array().map(|w| w as Local))
    }

    /// [`Field::nearest4`] at sixteen points.
    #[inline]
    pub fn nearest16(&self, p: [f32x16; 3], list: &[Local]) -> (f32x16, [Local; 16]) {
        let (d, who) = self.scan(V3::new(p[0], p[1], p[2]), list);
        (d, who.to_array().map(|w| w as Local))
    }

    /// [`Field::nearest`] at one point per lane, for any lane type: per lane, exactly the distance
    /// and object `nearest` gives at that point (objects as lanes, see [`FieldLane`]).
    #[inline(always)]
    pub(crate) fn scan<L: FieldLane>(&self, p: V3<L>, list: &[Local]) -> (L, L::Who) {
        self.scan_visiting(p, list, L::splat(f32::INFINITY), |_| ())
    }

    /// `min(distance, cap)` per lane at the lanes of `p` over `list`: [`Field::scan`]'s distance
    /// wherever it is below `cap`, bit for bit, without running the tapes of objects whose boxes
    /// lie at least `cap` away in every lane (their values cannot be below it).
    #[inline(always)]
    pub(crate) fn scan_below<L: FieldLane>(&self, p: V3<L>, list: &[Local], cap: L) -> L {
        self.scan_visiting(p, list, cap, |_| ()).0.min(cap)
    }

    /// [`Field::nearest`], calling `visit` with each object whose tape it runs (not those its
    /// box skips): what [`crate::cost`] counts. The same scan as every other evaluation (with a
    /// visitor that does nothing, it compiles to exactly [`Field::scan`]).
    pub fn nearest_visiting(
        &self,
        p: Vec3,
        list: &[Local],
        visit: impl FnMut(Local),
    ) -> (f32, Local) {
        self.scan_visiting(V3::new(p.x, p.y, p.z), list, f32::INFINITY, visit)
    }

    #[inline(always)]
    fn scan_visiting<L: FieldLane>(
        &self,
        p: V3<L>,
        list: &[Local],
        cap: L,
        mut visit: impl FnMut(Local),
    ) -> (L, L::Who) {
        let zero = L::splat(0.0);
        if let [i] = list {
            // One object: nothing to prune, but its box still tightens a loose bound far away.
            visit(*i);
            let i = *i as usize;
            let [c, h, shift] = self.boxes[i];
            let q = p + V3::splat(shift);
            let f = self.tape(i, q).eval_lanes(q);
            if self.tight[i] {
                return (f, L::only(i as Local));
            }
            return (
                f.max(prim::cuboid(p - V3::splat(c), h)),
                L::only(i as Local),
            );
        }
        let mut best = cap;
        let mut who = L::only(Local::MAX);
        for &i in list {
            let [c, h, shift] = self.boxes[i as usize];
            let q = (p - V3::splat(c)).abs() - V3::splat(h);
            // Squared distance outside the box: prune without a square root (where all lanes agree).
            let out2 = q.max(V3::zero()).length_squared();
            if L::all(out2.cmp_gt(zero) & (best.cmp_le(zero) | out2.cmp_ge(best * best))) {
                continue;
            }
            visit(i);
            let at = p + V3::splat(shift);
            let mut d = self.tape(i as usize, at).eval_lanes(at);
            if !self.tight[i as usize] {
                // Signed box distance (-inf for infinite objects, so `max` keeps the tape's value).
                d = d.max(out2.sqrt() + q.max_element().min(zero));
            }
            let nearer = d.cmp_lt(best);
            best = L::select(nearer, d, best);
            who = L::keep(nearer, i, who);
        }
        (best, who)
    }

    /// Object `i`'s tape for the lanes of `q` (relative to its anchor): its cell's pruned tape
    /// where it has a grid and the lanes share a cell, else the whole tape. Either gives the
    /// same values and gradients, bit for bit (see [`crate::prune`]); reaches take the whole
    /// tape, since they look beyond the cell.
    #[inline(always)]
    fn tape<L: FieldLane>(&self, i: usize, q: V3<L>) -> &Tape {
        let o = &self.objects[i];
        match &o.cells {
            Some(c) => c.pick(q),
            None => &o.tape,
        }
    }

    /// Object `i`'s field at the lanes of `p` (exactly [`Field::scan`] over that object alone)
    /// with its gradient: the surface normal, from one evaluation of its gradient tree.
    #[inline(always)]
    pub(crate) fn gradient<L: GradLane + FieldLane>(&self, p: V3<L>, i: Local) -> Dual<L> {
        let i = i as usize;
        let [c, h, shift] = self.boxes[i];
        let q = p + V3::splat(shift);
        let f = self.tape(i, q).gradient_lanes(q);
        if self.tight[i] {
            return f;
        }
        f.max(crate::gradient::cuboid(p - V3::splat(c), h))
    }

    /// [`Field::scan`] (the same distance and object, bit for bit) and the [reach](crate::reach)
    /// of the field along `ray`: how far along it the union of the objects stays above the ray's
    /// threshold (the least of the objects' reaches). An object is skipped only where its box is
    /// beyond both the best distance and the best reach, which its box's ball then certifies.
    #[inline(always)]
    ///
    /// Without a ray, this is [`Field::scan`] with the distance again as the reach (its ball, the
    /// reach of sphere tracing). (One loop for both, the ray optional inside it, measured
    /// 1.05–1.10x frame time for `sphere` and `cone-lerp`, so the value-only scan keeps its own.)
    pub(crate) fn scan_reach<L: FieldLane>(
        &self,
        p: V3<L>,
        ray: Option<&Ray<L>>,
        list: &[Local],
    ) -> (L, L::Who, L) {
        let Some(ray) = ray else {
            let (d, who) = self.scan(p, list);
            return (d, who, d);
        };
        let zero = L::splat(0.0);
        if let [i] = list {
            let i = *i as usize;
            let [c, h, shift] = self.boxes[i];
            let (f, r) = self.objects[i].tape.reach_lanes(p + V3::splat(shift), ray);
            if self.tight[i] {
                return (f, L::only(i as Local), r);
            }
            let b = prim::cuboid(p - V3::splat(c), h);
            return (
                f.max(b),
                L::only(i as Local),
                r.max(reach::ball(b, false, ray)),
            );
        }
        let mut best = L::splat(f32::INFINITY);
        let mut reach = best;
        let mut who = L::only(Local::MAX);
        let grow = L::splat(1.0) + ray.c1;
        for &i in list {
            let [c, h, shift] = self.boxes[i as usize];
            let q = (p - V3::splat(c)).abs() - V3::splat(h);
            let out2 = q.max(V3::zero()).length_squared();
            // Beyond the best distance (as `scan` prunes) and beyond where the best reach ends.
            let edge = reach * grow + ray.c0;
            let far = out2.cmp_gt(zero)
                & (best.cmp_le(zero) | out2.cmp_ge(best * best))
                & out2.cmp_ge(edge * edge);
            if L::all(far) {
                continue;
            }
            let (mut d, mut r) = self.objects[i as usize]
                .tape
                .reach_lanes(p + V3::splat(shift), ray);
            if !self.tight[i as usize] {
                let b = out2.sqrt() + q.max_element().min(zero);
                d = d.max(b);
                r = r.max(reach::ball(b, false, ray));
            }
            let nearer = d.cmp_lt(best);
            best = L::select(nearer, d, best);
            who = L::keep(nearer, i, who);
            reach = reach.min(r);
        }
        (best, who, reach)
    }
}

/// Object `id` of `scene` for points relative to `origin` (`unbounded`: the unbounded objects'
/// tapes at an anchor near `origin`, needed when `id` is one).
fn field_object(
    scene: &Scene,
    origin: DVec3,
    id: u32,
    unbounded: Option<&(DVec3, crate::scene::AnchoredTapes)>,
) -> FieldObject {
    let o = &scene.objects()[id as usize];
    let bounds = o.bounds.relative_to(origin);
    let bounded = o.bounds.is_finite();
    let (center, half) = if bounded {
        ((bounds.lo + bounds.hi) * 0.5, (bounds.hi - bounds.lo) * 0.5)
    } else {
        (Vec3::ZERO, Vec3::ZERO)
    };
    let (tape, anchor) = match (&o.tape, unbounded) {
        (Some(t), _) => (t.clone(), o.anchor),
        (None, Some((anchor, tapes))) => {
            let i = tapes.partition_point(|(i, _)| *i < id);
            (tapes[i].1.clone(), *anchor)
        }
        (None, None) => unreachable!("unbounded tapes are fetched for unbounded ids"),
    };
    FieldObject {
        tape,
        shift: (origin - anchor).as_vec3(),
        cells: o.cells.clone(),
        bounds,
        center,
        half,
        bounded,
        tight: o.tight,
        material: o.material,
        scene_id: id,
        outline: o.outline.clone(),
    }
}

/// An object's packed box for the scans (centre, half-extent, shift) and for the cone tests.
fn packed(o: &FieldObject) -> ([Vec3; 3], Aabb32) {
    if o.bounded {
        ([o.center, o.half, o.shift], o.bounds)
    } else {
        (
            [Vec3::ZERO, Vec3::INFINITY, o.shift],
            Aabb32 {
                lo: Vec3::NEG_INFINITY,
                hi: Vec3::INFINITY,
            },
        )
    }
}

/// What [`Field::scan`] needs beyond a tape's lanes: per-lane object indices.
pub(crate) trait FieldLane: TapeLane {
    type Who: Copy;
    /// The first lane's value.
    fn first(v: Self) -> f32;
    /// `i` in every lane.
    fn only(i: Local) -> Self::Who;
    /// `i` where `m` holds, else `who`.
    fn keep(m: Self::Mask, i: Local, who: Self::Who) -> Self::Who;
}

impl FieldLane for f32 {
    type Who = Local;
    #[inline(always)]
    fn first(v: f32) -> f32 {
        v
    }
    #[inline(always)]
    fn only(i: Local) -> Local {
        i
    }
    #[inline(always)]
    fn keep(m: bool, i: Local, who: Local) -> Local {
        if m {
            i
        } else {
            who
        }
    }
}

/// Indices travel as floats (every `u16` is exact in `f32`), so choosing one is a lane blend.
macro_rules! simd_field_lane {
    ($t:ident) => {
        impl FieldLane for $t {
            type Who = $t;
            #[inline(always)]
            fn first(v: $t) -> f32 {
                v.as_array()[0]
            }
            #[inline(always)]
            fn only(i: Local) -> $t {
                $t::splat(i as f32)
            }
            #[inline(always)]
            fn keep(m: $t, i: Local, who: $t) -> $t {
                Lane::select(m, Self::only(i), who)
            }
        }
    };
}

simd_field_lane!(f32x4);
simd_field_lane!(f32x8);
simd_field_lane!(f32x16);
