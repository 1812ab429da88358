//! Sun shadows and ambient occlusion at traced hit points, on the packet's SIMD lanes.
//!
//! **Occluders.** What shadows a point can be outside the view (a column behind the camera casts
//! onto the floor in front of it), so shadow rays and occlusion samples run on a second field,
//! compiled over every object whose box swept toward the sun by the shadow distance (and grown by
//! the occlusion distance) touches the view frustum. Each tile keeps, from that field, the objects
//! whose box meets the box of where the tile's hits can be (its objects' boxes within its cone)
//! swept toward the sun: a slab test of the segment `[0, distance] · sun` against the occluder's box
//! grown by the hits' box, one per object of the field and tile. A packet narrows the tile's list
//! the same way by the box of its own points before its rays start: a tile's box swept 60 units
//! toward the sun meets much of a level, and scanning that list at every sample (box tests for
//! most of it) took `proc:1` with shadows and occlusion to 120 ms a frame, against 70 ms with
//! each packet's own list (1280x720, 2 threads; 15.8 ms without either effect). The tile's boxes
//! are tested eight at a time, and so are a region's lists (the packets' candidates) where they
//! hold at least [`LONG_LIST`] objects: after 500 carves the see-through view of `proc:1` gives a
//! region's shadow list about a thousand pieces, and testing them one by one for every packet
//! was 15 % of the frame. Each four rows of eight boxes have a box around them, and a selection
//! skips the rows whose box fails its tests (`proc:1` 213.7M → 210.7M instructions a frame).
//!
//! **Shadow rays.** From a hit point moved off the surface by a few hit epsilons, toward the sun:
//! sphere-traced, with the soft-shadow estimate Inigo Quilez popularised, `min(k · d / t)` over the
//! samples (`k` the inverse of the level's softness: the penumbra widens by `softness` per unit of
//! distance from the occluder), smoothed by `3x² − 2x³`. A ray stops once fully shadowed, past the
//! shadow distance, or after [`SHADOW_STEPS`]; each step is at least a fiftieth of the distance
//! travelled (a ray skimming a wall moves on). Points facing away from the sun, emissive ones and
//! ones fogged to within half a level of the fog skip it. All the lit lanes of a packet march
//! together, each half of the lanes skipped once its rays are done ([`Packet::scan_below`]).
//!
//! **Capped samples.** A sample needs the field only below a cap ([`Field::scan_below`]), so the
//! scan does not run the tapes of objects whose boxes lie beyond it in every lane: a shadow
//! sample at `t` only below `max(far − t, CLEAR · t / k)` (at or above it the next step leaves
//! the ray's range and the estimate stays clear; the cap is taken a little higher against
//! rounding), an occlusion sample only below `h` (at or above it the sample adds nothing). The
//! images are the same byte for byte (`render --preset high` of every shipped level but the seed
//! demo); instructions per frame `proc:1` 222.6M → 215.3M, the colonnade at 640x360 626.9M →
//! 591.0M, the grotto unchanged (its samples lie within a metre of its rock).
//!
//! **Occlusion.** [`AO_SAMPLES`] samples along the normal at `h = distance · i / n`; each sample
//! that the field finds nearer than `h` to something adds its blocked fraction `(h − d) / h`, the
//! nearer samples weighing more (`2^−i`); `ao = 1 − strength · mean`. Bounded: four evaluations a
//! point.
//!
//! **A convex object's own points.** An object whose whole solid is convex
//! ([`crate::outline::Outline::convex()`]) is left out of the shadow rays and occlusion samples of
//! the points on it. Where every lane of a call lies on it, it leaves both lists; where lanes on
//! other objects share the call (a silhouette's packet, an anti-aliasing batch), it is scanned
//! apart for those lanes only, so a floor is lit alike whatever its pixels are traced beside
//! (a test: leaving it out only for calls of one object drew a floor up to 0.09 darker beside a
//! box than per-pixel tracing does, and cost 216.3M → 221.9M instructions per frame on `proc:1`
//! to mend).
//! At a point `p` of its surface with outward normal `n` the solid lies behind the plane through
//! `p` normal to `n`, so an occlusion sample `p + h·n` is at least `h` from it (it occludes
//! nothing), and a shadow ray toward a sun with `n · sun > 0` only moves away from that plane
//! (it never meets the solid). What the list loses is the estimate's self-term: a ray leaving a
//! flat face climbs at `n · sun`, so its own face put `k · d / t` at `k · (n · sun)` and, under a
//! low sun with a wide penumbra, dimmed open floor where nothing shadows it (a test). On `proc:1`
//! with shadows and occlusion this took 2.087 → 1.962 evaluations per pixel and 264.7M → 252.6M
//! instructions per frame, the colonnade 9.04 → 8.74 evaluations per pixel (1280x720, the level's
//! camera; x86-64-v3).
//!
//! Both factors are stored with each traced pixel, and patches interpolate them from their corners
//! only where the corners agree or lie on one ramp (see [`super::patch`]). Three more places reuse light rather than
//! trace it, or trace it without the rest of a pixel's work:
//! - a 4x4 quad whose patch test failed blends whichever factor its patch's five traced pixels
//!   agree on or fit (on `proc:1` most such quads lie on a shadow's edge, where occlusion still agrees);
//! - a proved flat face lights a grid of points on its plane `patch_max` pixels apart and is
//!   filled only where they agree with its corners;
//! - a patch of at most 4x4 pixels whose geometry passes but whose light does not (a shadow's
//!   edge crossing a flat face) keeps its interpolated geometry and lights each pixel where its
//!   ray meets the corners' plane, instead of splitting and tracing every ray.
//!
//! With the three, `proc:1` with shadows and occlusion takes 3.19 → 2.42 evaluations per pixel and
//! 0.48 → 0.28 steps per pixel (0.25 without light), the colonnade 11.90 → 9.71, at the same
//! distance from a 2x2-supersampled per-pixel render with the same light (35.76 dB on `proc:1`
//! before and after, colonnade 34.80 → 34.68 dB; 1280x720, the level's camera).

use super::{Marcher, IOTA};
use crate::field::{Field, Local};
use crate::primitive::{f32x16, f32x4, f32x8, V3};
use crate::render::lanes::Packet;
use crate::render::lanes::MAX_LANES;
use glam::Vec3;

/// Most steps of one shadow ray.
pub(super) const SHADOW_STEPS: u32 = 32;

/// Occlusion samples along the normal.
pub(super) const AO_SAMPLES: u32 = 4;

/// A shadow ray is done once its estimate falls below this (fully shadowed after smoothing).
const DARK: f32 = 0.002;

/// The shadow estimate is kept up to this (1 is fully lit): a ray that stayed twice as far from
/// every occluder as full light needs is *clear*, and patches whose corners are all clear are
/// taken to be lit throughout (see [`super::patch`]).
pub(super) const CLEAR: f32 = 2.0;

/// Sun visibility of a shadow estimate (`3x² − 2x³` of it, clamped to `[0, 1]`).
#[inline(always)]
pub fn visibility<L: crate::primitive::Lane>(res: L) -> L {
    let x = res.clamp(0.0, 1.0);
    x * x * (L::splat(3.0) - L::splat(2.0) * x)
}

/// The frame's inputs of shadows and occlusion.
#[derive(Clone, Copy)]
pub struct Light<'a> {
    /// The occluders' field (same origin as the frame's field).
    pub field: &'a Field,
    /// Its objects' boxes, eight to a row of lanes.
    pub boxes: &'a OccluderBoxes,
    /// Unit direction toward the sun.
    pub sun: Vec3,
    pub shadows: bool,
    pub ao: bool,
    /// The penumbra estimate's `k` (1 / softness).
    pub k: f32,
    pub distance: f32,
    pub ao_distance: f32,
    pub ao_strength: f32,
}

/// The boxes of some of a field's objects ([`Field::culling`]) as eight-lane columns of their
/// corners' coordinates, for selections of occluders eight at a time: all of them for a tile's
/// ([`Light::occluders`]), a region's long lists for its packets' ([`Light::select_from`]). The
/// last row repeats the last box in its spare lanes; `last` masks the lanes that are boxes of
/// their own.
#[derive(Default)]
pub struct OccluderBoxes {
    lo: [Vec<f32x8>; 3],
    hi: [Vec<f32x8>; 3],
    /// The object of each lane, row by row.
    ids: Vec<Local>,
    last: u32,
    /// The box around each [`GROUP`] rows' boxes.
    groups: Vec<(Vec3, Vec3)>,
}

/// Rows of eight boxes under one box of their own in [`OccluderBoxes`]: a selection skips the
/// rows of a group whose box fails its tests (every box inside fails them too). Neighbouring
/// objects of a level are mostly made one after another (a room's walls, floor and props), so a
/// group's box stays near its objects.
const GROUP: usize = 4;

impl OccluderBoxes {
    pub fn new(field: &Field) -> OccluderBoxes {
        let mut out = OccluderBoxes::default();
        out.fill(field, 0..field.culling.len() as Local);
        out
    }

    /// The boxes of the objects `ids`, in their order, in place of these.
    fn fill(&mut self, field: &Field, ids: impl Iterator<Item = Local>) {
        for c in 0..3 {
            self.lo[c].clear();
            self.hi[c].clear();
        }
        self.ids.clear();
        self.ids.extend(ids);
        self.last = 0;
        let boxes = &field.culling;
        for row in self.ids.chunks(8) {
            let at = |k: usize| &boxes[row[k.min(row.len() - 1)] as usize];
            for c in 0..3 {
                self.lo[c].push(f32x8::new(std::array::from_fn(|k| at(k).lo[c])));
                self.hi[c].push(f32x8::new(std::array::from_fn(|k| at(k).hi[c])));
            }
            self.last = (1u32 << row.len()) - 1;
        }
        self.groups.clear();
        for group in self.ids.chunks(8 * GROUP) {
            let around = group
                .iter()
                .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), &i| {
                    let b = &boxes[i as usize];
                    (l.min(b.lo), h.max(b.hi))
                });
            self.groups.push(around);
        }
    }

    fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
}

/// Which of the frame's effects a call lights: a 4x4 quad whose shadows (or occlusion) can be
/// blended from its patch's corners asks only for the other.
#[derive(Clone, Copy)]
pub(super) struct Want {
    pub(super) shadows: bool,
    pub(super) ao: bool,
    /// Per lane, the object (of the frame's field) its point lies on, [`Local::MAX`] where the
    /// caller does not say.
    pub(super) on: [Local; MAX_LANES],
}

impl Want {
    /// Both effects, of points on the objects `on`.
    pub(super) fn both(on: [Local; MAX_LANES]) -> Want {
        Want {
            shadows: true,
            ao: true,
            on,
        }
    }
}

/// An object of the occluders' field left out of the lists for the lanes of `lanes` (whose points
/// lie on it, a convex solid), and kept for the other lanes: whether it is in the shadow list and
/// in the occlusion list.
#[derive(Clone, Copy, Default)]
struct Own {
    object: Local,
    lanes: u32,
    shadow: bool,
    near: bool,
}

/// A tile's occluders: those shadow rays can meet (with the box around them, where the rays
/// stop), and those near enough to occlude.
#[derive(Default)]
pub(super) struct Occluders {
    pub(super) shadow: Vec<Local>,
    pub(super) bounds: (Vec3, Vec3),
    pub(super) near: Vec<Local>,
    /// The box of hits these were selected for (kept with a region's lists, from which the
    /// packets whose hits lie inside select their own), `None` once the tile's lists change.
    pub(super) query: Option<(Vec3, Vec3)>,
}

/// A region's lists of at least [`LONG_LIST`] objects as columns of their boxes (empty for
/// shorter lists).
#[derive(Default)]
pub(super) struct RegionBoxes {
    shadow: OccluderBoxes,
    near: OccluderBoxes,
}

impl RegionBoxes {
    /// The region's lists of at least [`LONG_LIST`] objects as columns of their boxes.
    fn keep_long(&mut self, field: &Field, region: &Occluders) {
        fn long(list: &[Local]) -> &[Local] {
            &list[..if list.len() >= LONG_LIST {
                list.len()
            } else {
                0
            }]
        }
        self.shadow
            .fill(field, long(&region.shadow).iter().copied());
        self.near.fill(field, long(&region.near).iter().copied());
    }
}

/// A region's list this long or longer is also kept as columns of boxes, which its packets test
/// eight at a time. Shorter lists are tested one box at a time: building the columns costs more
/// than it saves there (eight at a time for every region took `proc:1` from 216.3M to 227.0M
/// instructions a frame), while after 500 carves of `proc:1`, whose see-through view gives a
/// region's shadow list about a thousand pieces, one at a time was 15 % of the frame.
const LONG_LIST: usize = 64;

/// A region's lists are selected from the tile's for the box of a packet's hits grown on every side
/// by its largest extent and at least this much (m); the packets after it whose hits fall inside
/// select theirs from the region's, which hold every occluder they would select from the tile's
/// (an occluder that meets a box's sweep meets the sweep of any box around it), so their lists are
/// the same, found from far fewer candidates. Selecting from the tile's lists was a fifth of all
/// instructions of `proc:1` with shadows and occlusion. (Using the region's lists themselves for the
/// packets cost 15 % more instructions: every sample scans the longer lists.)
const REGION_MIN: f32 = 0.25;

impl Light<'_> {
    /// The objects of the occluders' field that can shadow or occlude a point of the box `hits`,
    /// into `out`.
    ///
    /// It tests the field's boxes eight at a time ([`OccluderBoxes`]), with the same operations
    /// as [`Light::select`] in each lane, so the lists are the same: scanning every box of the
    /// field one by one for each tile was three fifths of the candidates all selections tested on
    /// `proc:1` (490,000 of 787,000 a frame).
    pub(super) fn occluders(&self, hits: (Vec3, Vec3), out: &mut Occluders) {
        let Some(query) = self.cleared(hits, out) else {
            return;
        };
        let b = self.boxes;
        self.select_columns(query, b, self.ao, self.shadows, out);
    }

    /// The objects of `b` that meet the box `query` (into `out.near`, with `near`) and whose
    /// boxes meet its sweep toward the sun (into `out.shadow`, with `shadow`): [`Light::select`]'s
    /// tests, with the same operations in each lane, so the lists are the same.
    fn select_columns(
        &self,
        (lo, hi): (Vec3, Vec3),
        b: &OccluderBoxes,
        near: bool,
        shadow: bool,
        out: &mut Occluders,
    ) {
        let inv = self.inverse_sun();
        let rows = b.lo[0].len();
        for (g, &group) in b.groups.iter().enumerate() {
            let (near, shadow) = self.group_meets(group, (lo, hi), inv, near, shadow);
            if !near && !shadow {
                continue;
            }
            for j in g * GROUP..rows.min((g + 1) * GROUP) {
                self.select_row(b, j, near, shadow, (lo, hi), out);
            }
        }
    }

    /// Whether a group's box `(gl, gh)` passes the tests for the box `query` that each box
    /// passes to enter the occlusion list (`near`) and the shadow list (`shadow`), of those asked
    /// for. A box inside it that passes a test makes it pass too: its overlap test is exact, and
    /// its sweep's slab intervals hold the box's, since rounded differences and products by one
    /// `inv` are monotone (for boxes with `lo ≤ hi`, as every object's is).
    #[inline(always)]
    fn group_meets(
        &self,
        (gl, gh): (Vec3, Vec3),
        (lo, hi): (Vec3, Vec3),
        inv: Vec3,
        near: bool,
        shadow: bool,
    ) -> (bool, bool) {
        let near = near && gl.cmple(hi).all() && gh.cmpge(lo).all();
        let shadow = shadow && {
            let (a, c) = ((gl - hi) * inv, (gh - lo) * inv);
            let (n, f) = (a.min(c).max_element(), a.max(c).min_element());
            n <= f && f >= 0.0 && n <= self.distance
        };
        (near, shadow)
    }

    /// [`Light::select_columns`] on row `j` of `b`.
    #[inline(always)]
    fn select_row(
        &self,
        b: &OccluderBoxes,
        j: usize,
        near: bool,
        shadow: bool,
        (lo, hi): (Vec3, Vec3),
        out: &mut Occluders,
    ) {
        let k = f32x8::splat;
        let (lx, ly, lz, hx, hy, hz) = (k(lo.x), k(lo.y), k(lo.z), k(hi.x), k(hi.y), k(hi.z));
        let inv = self.inverse_sun();
        let (ix, iy, iz) = (k(inv.x), k(inv.y), k(inv.z));
        let (zero, distance) = (k(0.0), k(self.distance));
        let pushed = |mask: u32, base: usize, into: &mut Vec<Local>| {
            let mut m = mask;
            while m != 0 {
                into.push(b.ids[base + m.trailing_zeros() as usize]);
                m &= m - 1;
            }
        };
        {
            let (bl, bh) = (
                [b.lo[0][j], b.lo[1][j], b.lo[2][j]],
                [b.hi[0][j], b.hi[1][j], b.hi[2][j]],
            );
            let real = if j + 1 == b.lo[0].len() { b.last } else { 0xff };
            if near {
                let meets = bl[0].simd_le(hx)
                    & bl[1].simd_le(hy)
                    & bl[2].simd_le(hz)
                    & bh[0].simd_ge(lx)
                    & bh[1].simd_ge(ly)
                    & bh[2].simd_ge(lz);
                pushed(meets.to_bitmask() & real, 8 * j, &mut out.near);
            }
            if shadow {
                let slab = |l: f32x8, h: f32x8, lo: f32x8, hi: f32x8, inv: f32x8| {
                    let (a, c) = ((l - hi) * inv, (h - lo) * inv);
                    (a.fast_min(c), a.fast_max(c))
                };
                let (n0, f0) = slab(bl[0], bh[0], lx, hx, ix);
                let (n1, f1) = slab(bl[1], bh[1], ly, hy, iy);
                let (n2, f2) = slab(bl[2], bh[2], lz, hz, iz);
                let (near, far) = (n0.fast_max(n1).fast_max(n2), f0.fast_min(f1).fast_min(f2));
                let swept = near.simd_le(far) & far.simd_ge(zero) & near.simd_le(distance);
                let mask = swept.to_bitmask() & real;
                let start = out.shadow.len();
                pushed(mask, 8 * j, &mut out.shadow);
                for &i in &out.shadow[start..] {
                    let c = &self.field.culling[i as usize];
                    out.bounds = (out.bounds.0.min(c.lo), out.bounds.1.max(c.hi));
                }
            }
        }
    }

    /// A packet's occluders for the box `hits` (inside the region's query) from a region's lists:
    /// [`Light::select`], its long lists eight boxes at a time.
    fn select_from(
        &self,
        hits: (Vec3, Vec3),
        region: &Occluders,
        columns: &RegionBoxes,
        out: &mut Occluders,
    ) {
        let (long_near, long_shadow) = (!columns.near.is_empty(), !columns.shadow.is_empty());
        if !long_near && !long_shadow {
            let (shadow, near) = (region.shadow.iter().copied(), region.near.iter().copied());
            return self.select(hits, shadow, near, out);
        }
        let Some(query) = self.cleared(hits, out) else {
            return;
        };
        let none = std::iter::empty();
        match (long_near, long_shadow) {
            (true, true) => {}
            (true, false) => self.select_lists(query, region.shadow.iter().copied(), none, out),
            _ => self.select_lists(query, none, region.near.iter().copied(), out),
        }
        if long_near && self.ao {
            self.select_columns(query, &columns.near, true, false, out);
        }
        if long_shadow && self.shadows {
            self.select_columns(query, &columns.shadow, false, true, out);
        }
    }

    /// Empty `out`'s lists, and give the box the tests meet (`hits` grown by the occlusion
    /// distance and a little), `None` for an empty one.
    fn cleared(&self, hits: (Vec3, Vec3), out: &mut Occluders) -> Option<(Vec3, Vec3)> {
        out.shadow.clear();
        out.near.clear();
        out.bounds = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        let grow = Vec3::splat(self.ao_distance + 1e-3);
        let (lo, hi) = (hits.0 - grow, hits.1 + grow);
        lo.cmple(hi).all().then_some((lo, hi))
    }

    /// `1 / sun`, each component kept away from zero.
    fn inverse_sun(&self) -> Vec3 {
        let tiny = 1e-30;
        let away = |c: f32| if c.abs() < tiny { tiny } else { c };
        Vec3::new(
            1.0 / away(self.sun.x),
            1.0 / away(self.sun.y),
            1.0 / away(self.sun.z),
        )
    }

    /// [`Light::occluders`] from the candidates `shadow` (for shadow rays) and `near` (for
    /// occlusion).
    fn select(
        &self,
        hits: (Vec3, Vec3),
        shadow: impl Iterator<Item = Local>,
        near: impl Iterator<Item = Local>,
        out: &mut Occluders,
    ) {
        if let Some(query) = self.cleared(hits, out) {
            self.select_lists(query, shadow, near, out);
        }
    }

    /// [`Light::select`]'s tests against the box `query` (the hits' box grown by
    /// [`Light::cleared`]), onto `out`'s lists.
    fn select_lists(
        &self,
        (lo, hi): (Vec3, Vec3),
        shadow: impl Iterator<Item = Local>,
        near: impl Iterator<Item = Local>,
        out: &mut Occluders,
    ) {
        let boxes = &self.field.culling;
        if self.ao {
            out.near.extend(near.filter(|&i| {
                let b = &boxes[i as usize];
                b.lo.cmple(hi).all() && b.hi.cmpge(lo).all()
            }));
        }
        if !self.shadows {
            return;
        }
        let inv = self.inverse_sun();
        for i in shadow {
            let b = &boxes[i as usize];
            // The occluder meets the hits' box swept along `s · sun`, `s ∈ [0, distance]`, where
            // the segment meets the occluder's box grown by the hits' box.
            let (a, c) = ((b.lo - hi) * inv, (b.hi - lo) * inv);
            let (near, far) = (a.min(c).max_element(), a.max(c).min_element());
            if near <= far && far >= 0.0 && near <= self.distance {
                out.shadow.push(i);
                out.bounds = (out.bounds.0.min(b.lo), out.bounds.1.max(b.hi));
            }
        }
    }
}

impl Marcher<'_, '_> {
    /// The shadow estimate (up to [`CLEAR`]; [`visibility`] turns it into sun visibility) and the
    /// ambient visibility of the points `p` (normals `n`, ray distances `t`) in the lanes of `lit`
    /// (a lane mask: hits that are not emissive); [`CLEAR`] and 1 elsewhere and for effects that
    /// are off.
    ///
    /// The lit lanes are first gathered into as few lanes as hold them (a packet's lit hits can be
    /// a few of its lanes; on `proc:1` they mostly fill them: 1.668 → 1.664 evaluations per pixel
    /// with occlusion alone).
    pub(super) fn light_lanes<L: Packet>(
        &mut self,
        p: V3<L>,
        n: V3<L>,
        t: L,
        lit: L,
        on: [Local; MAX_LANES],
    ) -> (L, L) {
        self.light_some(p, n, t, lit, Want::both(on))
    }

    /// [`Marcher::light_lanes`] of the effects in `want` only ([`CLEAR`] and 1 for the others).
    pub(super) fn light_some<L: Packet>(
        &mut self,
        p: V3<L>,
        n: V3<L>,
        t: L,
        lit: L,
        want: Want,
    ) -> (L, L) {
        let one = L::splat(1.0);
        if self.ctx.light.is_none() {
            return (L::splat(CLEAR), one);
        }
        let bits = lit.bitmask();
        let count = bits.count_ones() as usize;
        if count == 0 {
            return (L::splat(CLEAR), one);
        }
        if count == L::N {
            return self.light_dense(p, n, t, lit, want);
        }
        // Gather the lit lanes, light them densely, scatter back.
        let arr = |v: L| -> [f32; MAX_LANES] {
            let mut a = [0.0; MAX_LANES];
            a[..L::N].copy_from_slice(v.lanes().as_ref());
            a
        };
        let (px, py, pz, nx, ny, nz, tt) = (
            arr(p.x),
            arr(p.y),
            arr(p.z),
            arr(n.x),
            arr(n.y),
            arr(n.z),
            arr(t),
        );
        let mut idx = [0usize; MAX_LANES];
        let mut g = [[0.0f32; MAX_LANES]; 7];
        let mut on = [Local::MAX; MAX_LANES];
        let mut b = bits;
        let mut j = 0;
        while b != 0 {
            let i = b.trailing_zeros() as usize;
            b &= b - 1;
            idx[j] = i;
            on[j] = want.on[i];
            for (c, src) in [&px, &py, &pz, &nx, &ny, &nz, &tt].into_iter().enumerate() {
                g[c][j] = src[i];
            }
            j += 1;
        }
        // Spare lanes repeat the first lit one (and are not lit).
        for col in g.iter_mut() {
            let first = col[0];
            col[count..].fill(first);
        }
        let want = Want { on, ..want };
        let (sh, ao) = match count {
            ..=4 => self.light_gathered::<f32x4>(&g, count, want),
            5..=8 => self.light_gathered::<f32x8>(&g, count, want),
            _ => self.light_gathered::<f32x16>(&g, count, want),
        };
        let (mut so, mut ao_out) = ([CLEAR; MAX_LANES], [1.0f32; MAX_LANES]);
        for (j, &i) in idx[..count].iter().enumerate() {
            so[i] = sh[j];
            ao_out[i] = ao[j];
        }
        (L::load(&so), L::load(&ao_out))
    }

    /// [`Marcher::light_lanes`] of the first `count` points of the gathered columns `g` (point,
    /// normal, distance), on lanes `M`.
    fn light_gathered<M: Packet>(
        &mut self,
        g: &[[f32; MAX_LANES]; 7],
        count: usize,
        want: Want,
    ) -> ([f32; MAX_LANES], [f32; MAX_LANES]) {
        let v =
            |a: usize, b: usize, c: usize| V3::new(M::load(&g[a]), M::load(&g[b]), M::load(&g[c]));
        let lit = M::load(&IOTA).cmp_lt(M::splat(count as f32));
        let (s, a) = self.light_dense(v(0, 1, 2), v(3, 4, 5), M::load(&g[6]), lit, want);
        let out = |x: M| {
            let mut o = [1.0; MAX_LANES];
            o[..M::N].copy_from_slice(x.lanes().as_ref());
            o
        };
        (out(s), out(a))
    }

    /// [`Marcher::light_lanes`] without gathering.
    fn light_dense<L: Packet>(&mut self, p: V3<L>, n: V3<L>, t: L, lit: L, want: Want) -> (L, L) {
        let k = L::splat;
        let one = k(1.0);
        let Some(light) = &self.ctx.light else {
            return (k(CLEAR), one);
        };
        let tile = std::mem::take(&mut self.gb.occluders);
        // This packet's own occluders, narrowed (through its region's) by the box of its points (a
        // tile's box, swept toward the sun, meets many more; see the module's doc).
        let mut occ = std::mem::take(&mut self.gb.packet_occluders);
        let bits = lit.bitmask();
        let (px, py, pz) = (p.x.lanes(), p.y.lanes(), p.z.lanes());
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for j in (0..L::N).filter(|j| bits >> j & 1 != 0) {
            let v = Vec3::new(px.as_ref()[j], py.as_ref()[j], pz.as_ref()[j]);
            (lo, hi) = (lo.min(v), hi.max(v));
        }
        let pad = Vec3::splat(1e-3);
        let (lo, hi) = (lo - pad, hi + pad);
        // A superset of the lists a packet needs (occluders whose boxes meet a larger box's sweep)
        // gives the field of more of the occluders' own objects: still the occluders' field, at
        // least as near to it everywhere.
        let mut region = std::mem::take(&mut self.gb.region_occluders);
        let inside = region
            .query
            .is_some_and(|(a, b)| a.cmple(lo).all() && b.cmpge(hi).all());
        if !inside && lo.cmple(hi).all() {
            let grow = Vec3::splat((hi - lo).max_element().max(REGION_MIN));
            let query = (lo - grow, hi + grow);
            let (shadow, near) = (tile.shadow.iter().copied(), tile.near.iter().copied());
            light.select(query, shadow, near, &mut region);
            region.query = Some(query);
            self.gb.region_boxes.keep_long(light.field, &region);
        }
        light.select_from((lo, hi), &region, &self.gb.region_boxes, &mut occ);
        self.gb.region_occluders = region;
        self.gb.occluders = tile;
        // A convex object neither occludes nor shadows the points on it (see the module's doc):
        // it leaves the lists, and where lanes of other objects share the call, it is scanned
        // apart for them.
        let mut own = [Own::default(); MAX_LANES];
        let mut owns = 0;
        let mut rest = bits;
        while rest != 0 {
            let on = want.on[rest.trailing_zeros() as usize];
            let lanes = (0..L::N)
                .filter(|&j| rest >> j & 1 != 0 && want.on[j] == on)
                .fold(0u32, |m, j| m | 1 << j);
            rest &= !lanes;
            let Some(o) = self.ctx.field.objects.get(on as usize) else {
                continue;
            };
            if !o.outline.convex() {
                continue;
            }
            let objects = &light.field.objects;
            let find = |list: &[Local]| {
                list.iter()
                    .position(|&i| objects[i as usize].scene_id == o.scene_id)
            };
            let (in_shadow, in_near) = (find(&occ.shadow), find(&occ.near));
            let Some(object) = in_shadow
                .map(|i| occ.shadow[i])
                .or(in_near.map(|i| occ.near[i]))
            else {
                continue;
            };
            in_shadow.map(|i| occ.shadow.remove(i));
            in_near.map(|i| occ.near.remove(i));
            own[owns] = Own {
                object,
                lanes,
                shadow: in_shadow.is_some(),
                near: in_near.is_some(),
            };
            owns += 1;
        }
        let own = &own[..owns];
        let q = self.ctx.quality;
        // Off the surface by a few hit epsilons (a hit is within one of it, on either side).
        let eps = (t * k(self.ctx.view.pixel_size * q.eps_scale)).max(k(q.eps_min));
        let mut lit = lit;
        // Lanes fogged to within half a level of the fog show no shadow or occlusion.
        if let Some(f) = self.ctx.shader.fog() {
            let seen = crate::render::shade::exp(-k(f.density) * t);
            lit = lit & seen.cmp_gt(k(0.5 / 255.0));
        }
        let shadow = if light.shadows && want.shadows {
            self.shadow_lanes(light, &occ, own, p + n * (eps * k(4.0)), n, eps, lit)
        } else {
            k(CLEAR)
        };
        let ao = if light.ao && want.ao {
            self.ao_lanes(light, &occ.near, own, p, n, lit)
        } else {
            one
        };
        self.gb.packet_occluders = occ;
        (shadow, ao)
    }

    /// The soft-shadow estimate of rays from `o` toward the sun, in the lanes of `lit` that face it.
    #[allow(clippy::too_many_arguments)]
    fn shadow_lanes<L: Packet>(
        &mut self,
        light: &Light,
        occ: &Occluders,
        own: &[Own],
        o: V3<L>,
        n: V3<L>,
        eps: L,
        lit: L,
    ) -> L {
        let k = L::splat;
        let list = &occ.shadow[..];
        let sun = V3::new(k(light.sun.x), k(light.sun.y), k(light.sun.z));
        let mut active = lit & n.dot(sun).cmp_gt(k(0.0));
        let mut res = k(CLEAR);
        let mut s = eps * k(2.0);
        // A ray is done where it leaves the box around its occluders (the slab it leaves first).
        let (lo, hi) = occ.bounds;
        let exit = |o: L, lo: f32, hi: f32, d: f32| {
            if d.abs() < 1e-20 {
                k(f32::INFINITY)
            } else {
                (k(if d > 0.0 { hi } else { lo }) - o) * k(1.0 / d)
            }
        };
        let out = exit(o.x, lo.x, hi.x, light.sun.x)
            .min(exit(o.y, lo.y, hi.y, light.sun.y))
            .min(exit(o.z, lo.z, hi.z, light.sun.z));
        let (kk, far) = (k(light.k), out.min(k(light.distance)));
        for _ in 0..SHADOW_STEPS {
            let bits = active.bitmask();
            if bits == 0 {
                break;
            }
            let q = o + sun * s;
            // A value of at least `cap` ends the ray (its step reaches `far`) and leaves its
            // estimate (then at least `CLEAR`) as it is, so it is all a lane needs to know.
            let cap = (far - s + far * k(1e-4)).max(s * k(CLEAR * 1.0001 / light.k));
            let (d, lanes) = L::scan_below(light.field, q, list, cap, bits);
            self.stats.evals += lanes;
            let d = self.others(light, own, |o| o.shadow, q, bits, d);
            res = L::select(active, res.min(kk * d / s), res);
            // (At least a fiftieth of the distance travelled: a ray skimming a surface moves on.)
            s = s + d.max(eps).max(s * k(0.02));
            active = active & res.cmp_gt(k(DARK)) & s.cmp_lt(far);
        }
        L::select(
            lit & n.dot(sun).cmp_gt(k(0.0)),
            res.clamp(0.0, CLEAR),
            k(CLEAR),
        )
    }

    /// `d`, the distance at `q` over a list the objects `own` left, with each of them (those
    /// `listed` in that list) scanned for the lanes of `active` whose points do not lie on it.
    #[inline(always)]
    fn others<L: Packet>(
        &mut self,
        light: &Light,
        own: &[Own],
        listed: fn(&Own) -> bool,
        q: V3<L>,
        active: u32,
        d: L,
    ) -> L {
        let mut d = d;
        for o in own.iter().filter(|o| listed(o)) {
            let others = active & !o.lanes;
            if others == 0 {
                continue;
            }
            let theirs = L::from_bitmask(others);
            // Not where its box is beyond `d` in all of them (the scan's own pruning: an object's
            // distance is never below its box's).
            let b = &light.field.culling[o.object as usize];
            let k = L::splat;
            let out = |x: L, lo: f32, hi: f32| (k(lo) - x).max(x - k(hi)).max(k(0.0));
            let gap = L::hypot3(
                out(q.x, b.lo.x, b.hi.x),
                out(q.y, b.lo.y, b.hi.y),
                out(q.z, b.lo.z, b.hi.z),
            );
            if (gap.cmp_lt(d) & theirs).bitmask() == 0 {
                continue;
            }
            let (e, lanes) = L::scan_below(light.field, q, &[o.object], d, others);
            self.stats.evals += lanes;
            d = L::select(theirs, e, d);
        }
        d
    }

    /// Ambient visibility of `p` (normal `n`) in the lanes of `lit`.
    fn ao_lanes<L: Packet>(
        &mut self,
        light: &Light,
        list: &[Local],
        own: &[Own],
        p: V3<L>,
        n: V3<L>,
        lit: L,
    ) -> L {
        let k = L::splat;
        let bits = lit.bitmask();
        if bits == 0 {
            return k(1.0);
        }
        let (mut occ, mut w, mut total) = (k(0.0), 1.0, 0.0);
        for i in 1..=AO_SAMPLES {
            let h = light.ao_distance * i as f32 / AO_SAMPLES as f32;
            let q = p + n * k(h);
            // (Only below `h` does a sample occlude.)
            let (d, lanes) = L::scan_below(light.field, q, list, k(h), bits);
            self.stats.evals += lanes;
            let d = self.others(light, own, |o| o.near, q, bits, d);
            occ = occ + (k(h) - d).max(k(0.0)).min(k(h)) * k(w / h);
            total += w;
            w *= 0.5;
        }
        let ao = (k(1.0) - k(light.ao_strength / total) * occ).clamp(0.0, 1.0);
        L::select(lit, ao, k(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field of a level script's objects (a plane and boxes, in the tests below).
    fn field_of(src: &str) -> Field {
        let scene = crate::script::load_str(src, "boxes.rhai").expect("level loads");
        let ids: Vec<u32> = (0..scene.objects().len() as u32).collect();
        Field::compile(&scene, glam::DVec3::ZERO, &ids)
    }

    /// The light of a sun along no axis over `field`, with these effects and shadow distance.
    fn sun_over<'a>(
        field: &'a Field,
        boxes: &'a OccluderBoxes,
        (shadows, ao): (bool, bool),
        distance: f32,
    ) -> Light<'a> {
        Light {
            field,
            boxes,
            sun: Vec3::new(0.4, -0.3, 0.8).normalize(),
            shadows,
            ao,
            k: 10.0,
            distance,
            ao_distance: 0.8,
            ao_strength: 1.0,
        }
    }

    /// Boxes in every size and place, a plane and a sun along no axis: the tile's selection
    /// (eight boxes at a time) gives the lists, in order, and the box around the shadow list that
    /// the one-box test gives over every object, for hit boxes all around them.
    #[test]
    fn a_tiles_occluders_are_those_the_one_box_tests_select() {
        let mut src = String::from("add(plane(0, 0, 1, 0));\n");
        use proptest::prelude::Rng;
        use proptest::test_runner::{RngAlgorithm, TestRng};
        let mut rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
        let mut next = || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32;
        // 37 objects: four full rows of eight and a short one.
        for _ in 0..36 {
            let (x, y, z) = (next() * 40.0 - 20.0, next() * 40.0 - 20.0, next() * 6.0);
            let (a, b, c) = (0.1 + next() * 2.0, 0.1 + next() * 2.0, 0.1 + next() * 3.0);
            src += &format!("add(box({a}, {b}, {c}).at({x}, {y}, {z}));\n");
        }
        let field = field_of(&src);
        let boxes = OccluderBoxes::new(&field);
        for (shadows, ao) in [(true, true), (true, false), (false, true)] {
            let light = sun_over(&field, &boxes, (shadows, ao), 6.0);
            let (mut picked, mut offered) = (0, 0);
            for _ in 0..300 {
                let c = Vec3::new(
                    next() * 50.0 - 25.0,
                    next() * 50.0 - 25.0,
                    next() * 8.0 - 1.0,
                );
                let h = Vec3::new(next(), next(), next()) * 4.0;
                let hits = (c - h, c + h);
                let (mut fast, mut plain) = (Occluders::default(), Occluders::default());
                light.occluders(hits, &mut fast);
                let all = 0..field.culling.len() as Local;
                light.select(hits, all.clone(), all, &mut plain);
                assert_eq!(fast.shadow, plain.shadow, "shadow list for {hits:?}");
                assert_eq!(fast.near, plain.near, "occlusion list for {hits:?}");
                assert_eq!(fast.bounds, plain.bounds, "shadow bounds for {hits:?}");
                picked += fast.shadow.len() + fast.near.len();
                offered += if shadows { field.culling.len() } else { 0 }
                    + if ao { field.culling.len() } else { 0 };
            }
            assert!(
                picked > 0 && picked < offered / 2,
                "{picked} of {offered} candidates selected: the tests both keep and drop"
            );
            assert!(
                !field.culling.len().is_multiple_of(8),
                "a short last row is tested too"
            );
        }
    }

    /// A region's lists, long ones kept as columns of boxes: every packet inside the region gets
    /// from them the lists the one-box tests give, in order, whichever of its lists are long and
    /// whichever effects are on. The boxes are made in order along x, as a level's neighbours
    /// mostly are, so groups of rows are skipped too: never one holding a box that passes.
    #[test]
    fn a_packets_occluders_from_a_regions_columns_are_those_the_one_box_tests_select() {
        let mut src = String::from("add(plane(0, 0, 1, 0));\n");
        use proptest::prelude::Rng;
        use proptest::test_runner::{RngAlgorithm, TestRng};
        let mut rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
        let mut next = || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32;
        let mut made: Vec<[f32; 6]> = (0..400)
            .map(|_| {
                let (x, y, z) = (next() * 40.0 - 20.0, next() * 40.0 - 20.0, next() * 6.0);
                [x, y, z, 0.1 + next(), 0.1 + next(), 0.1 + next() * 2.0]
            })
            .collect();
        made.sort_by(|a, b| a[0].total_cmp(&b[0]));
        for [x, y, z, a, b, c] in made {
            src += &format!("add(box({a}, {b}, {c}).at({x}, {y}, {z}));\n");
        }
        let field = field_of(&src);
        let boxes = OccluderBoxes::new(&field);
        let (mut long, mut short, mut skipped) = ([0; 2], [0; 2], 0);
        for (shadows, ao) in [(true, true), (false, true), (true, false)] {
            let light = sun_over(&field, &boxes, (shadows, ao), 30.0);
            for _ in 0..60 {
                let c = Vec3::new(next() * 40.0 - 20.0, next() * 40.0 - 20.0, next() * 4.0);
                let r = Vec3::splat(0.5 + next() * 8.0);
                let (mut region, mut columns) = (Occluders::default(), RegionBoxes::default());
                light.occluders((c - r, c + r), &mut region);
                columns.keep_long(&field, &region);
                for (i, list) in [&region.shadow, &region.near].into_iter().enumerate() {
                    if list.len() >= LONG_LIST {
                        long[i] += 1;
                    } else {
                        short[i] += 1;
                    }
                }
                // The tile's groups: one that fails a test holds no box that passes it.
                let mut query = Occluders::default();
                let q = light.cleared((c - r, c + r), &mut query).expect("a box");
                let inv = light.inverse_sun();
                for (g, &group) in boxes.groups.iter().enumerate() {
                    let (near, shadow) = light.group_meets(group, q, inv, ao, shadows);
                    skipped += (!near && !shadow) as usize;
                    let end = boxes.ids.len().min(8 * GROUP * (g + 1));
                    let members = boxes.ids[8 * GROUP * g..end].iter().copied();
                    let mut alone = Occluders::default();
                    light.select((c - r, c + r), members.clone(), members, &mut alone);
                    assert!(
                        near || alone.near.is_empty(),
                        "group {g} left out of occlusion"
                    );
                    assert!(
                        shadow || alone.shadow.is_empty(),
                        "group {g} left out of shadows"
                    );
                }
                for _ in 0..10 {
                    let q = c + (Vec3::new(next(), next(), next()) * 2.0 - Vec3::ONE) * r * 0.8;
                    let h = Vec3::new(next(), next(), next()) * 0.2 * r;
                    let hits = ((q - h).max(c - r), (q + h).min(c + r));
                    let (mut fast, mut plain) = (Occluders::default(), Occluders::default());
                    light.select_from(hits, &region, &columns, &mut fast);
                    let (shadow, near) =
                        (region.shadow.iter().copied(), region.near.iter().copied());
                    light.select(hits, shadow, near, &mut plain);
                    assert_eq!(fast.shadow, plain.shadow, "shadow list for {hits:?}");
                    assert_eq!(fast.near, plain.near, "occlusion list for {hits:?}");
                    assert_eq!(fast.bounds, plain.bounds, "shadow bounds for {hits:?}");
                }
            }
        }
        assert!(
            long.iter().chain(&short).all(|&n| n > 0),
            "long and short lists of both kinds: {long:?} long, {short:?} short"
        );
        assert!(skipped > 100, "{skipped} groups skipped");
    }
}
