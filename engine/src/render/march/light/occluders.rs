//! The occluders of a tile, a region and a packet: the objects of the occluders' field whose boxes
//! meet the box of the hits (for occlusion) or its sweep toward the sun (for shadow rays), each
//! list selected from the one above it with the same tests, so a packet's lists are those a
//! test of every box would give, in the same order.
//!
//! Scanning every box of the field one by one for each tile was three fifths of the candidates
//! all selections tested on `proc:1`, so a tile tests them eight at a time ([`OccluderBoxes`]).
//! A region's lists are tested eight at a time as well where they hold at least [`LONG_LIST`]
//! objects: after 500 carves the see-through view of `proc:1` gives a region's shadow list about
//! a thousand pieces, and testing them one by one for every packet was 15 % of the frame
//! (1063.9M → 963.9M instructions at 640x360 with the columns). Every four rows of eight boxes
//! have a box around them, and a selection skips the rows whose box fails its tests (`proc:1`
//! 213.7M → 210.7M instructions a frame).

use super::Light;
use crate::field::{Field, Local};
use crate::primitive::f32x8;
use glam::Vec3;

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
/// A tile's occluders: those shadow rays can meet (with the box around them, where the rays
/// stop), and those near enough to occlude.
#[derive(Default)]
pub(in crate::render::march) struct Occluders {
    pub(in crate::render::march) shadow: Vec<Local>,
    pub(in crate::render::march) bounds: (Vec3, Vec3),
    pub(in crate::render::march) near: Vec<Local>,
    /// The box of hits these were selected for (kept with a region's lists, from which the
    /// packets whose hits lie inside select their own), `None` once the tile's lists change.
    pub(in crate::render::march) query: Option<(Vec3, Vec3)>,
}

/// A region's lists of at least [`LONG_LIST`] objects as columns of their boxes (empty for
/// shorter lists).
#[derive(Default)]
pub(in crate::render::march) struct RegionBoxes {
    shadow: OccluderBoxes,
    near: OccluderBoxes,
}

impl RegionBoxes {
    /// The region's lists of at least [`LONG_LIST`] objects as columns of their boxes.
    #[inline]
    pub(super) fn keep_long(&mut self, field: &Field, region: &Occluders) {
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

/// `list` if it is shorter than [`LONG_LIST`], else nothing.
fn short(list: &[Local]) -> &[Local] {
    if list.len() < LONG_LIST {
        list
    } else {
        &[]
    }
}

/// `list` if it is at least [`LONG_LIST`] long, else nothing.
fn long(list: &[Local]) -> &[Local] {
    if list.len() >= LONG_LIST {
        list
    } else {
        &[]
    }
}

/// A selection's query box and `1 / sun` as eight-lane splats, made once for all the rows it
/// tests.
struct Rows {
    lo: [f32x8; 3],
    hi: [f32x8; 3],
    inv: [f32x8; 3],
    distance: f32x8,
}

impl Rows {
    fn new((lo, hi): (Vec3, Vec3), inv: Vec3, distance: f32) -> Rows {
        let k = |v: Vec3| [f32x8::splat(v.x), f32x8::splat(v.y), f32x8::splat(v.z)];
        Rows {
            lo: k(lo),
            hi: k(hi),
            inv: k(inv),
            distance: f32x8::splat(distance),
        }
    }

    /// [`Light::select_columns`]' tests on row `j` of `b`, for the lists asked for.
    #[inline(always)]
    fn select(
        &self,
        field: &Field,
        b: &OccluderBoxes,
        j: usize,
        (near, shadow): (bool, bool),
        out: &mut Occluders,
    ) {
        let pushed = |mask: u32, into: &mut Vec<Local>| {
            let mut m = mask;
            while m != 0 {
                into.push(b.ids[8 * j + m.trailing_zeros() as usize]);
                m &= m - 1;
            }
        };
        let bl = [b.lo[0][j], b.lo[1][j], b.lo[2][j]];
        let bh = [b.hi[0][j], b.hi[1][j], b.hi[2][j]];
        let real = if j + 1 == b.lo[0].len() { b.last } else { 0xff };
        let (lo, hi) = (&self.lo, &self.hi);
        if near {
            let meets = (0..3).fold(f32x8::splat(0.0).simd_eq(f32x8::splat(0.0)), |m, c| {
                m & bl[c].simd_le(hi[c]) & bh[c].simd_ge(lo[c])
            });
            pushed(meets.to_bitmask() & real, &mut out.near);
        }
        if shadow {
            let slab = |c: usize| {
                let (a, d) = ((bl[c] - hi[c]) * self.inv[c], (bh[c] - lo[c]) * self.inv[c]);
                (a.fast_min(d), a.fast_max(d))
            };
            let ((n0, f0), (n1, f1), (n2, f2)) = (slab(0), slab(1), slab(2));
            let (near, far) = (n0.fast_max(n1).fast_max(n2), f0.fast_min(f1).fast_min(f2));
            let zero = f32x8::splat(0.0);
            let swept = near.simd_le(far) & far.simd_ge(zero) & near.simd_le(self.distance);
            let start = out.shadow.len();
            pushed(swept.to_bitmask() & real, &mut out.shadow);
            for &i in &out.shadow[start..] {
                let c = &field.culling[i as usize];
                out.bounds = (out.bounds.0.min(c.lo), out.bounds.1.max(c.hi));
            }
        }
    }
}

impl Light<'_> {
    /// The objects of the occluders' field that can shadow or occlude a point of the box `hits`,
    /// into `out`.
    ///
    /// It tests the field's boxes eight at a time ([`OccluderBoxes`]), with the same operations
    /// as [`Light::select`] in each lane, so the lists are the same: scanning every box of the
    /// field one by one for each tile was three fifths of the candidates all selections tested on
    /// `proc:1` (490,000 of 787,000 a frame).
    pub(in crate::render::march) fn occluders(&self, hits: (Vec3, Vec3), out: &mut Occluders) {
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
        let query = Rows::new((lo, hi), inv, self.distance);
        for (g, &group) in b.groups.iter().enumerate() {
            let (near, shadow) = self.group_meets(group, (lo, hi), inv, near, shadow);
            if !near && !shadow {
                continue;
            }
            for j in g * GROUP..rows.min((g + 1) * GROUP) {
                query.select(self.field, b, j, (near, shadow), out);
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

    /// A packet's occluders for the box `hits` (inside the region's query) from a region's lists:
    /// [`Light::select`], its long lists eight boxes at a time.
    #[inline(always)]
    pub(super) fn select_from(
        &self,
        hits: (Vec3, Vec3),
        region: &Occluders,
        columns: &RegionBoxes,
        out: &mut Occluders,
    ) {
        let Some(query) = self.cleared(hits, out) else {
            return;
        };
        // Each list from one place: its columns where it is long, else its boxes one by one.
        let (shadow, near) = (short(&region.shadow), short(&region.near));
        self.select_lists(query, shadow.iter().copied(), near.iter().copied(), out);
        if !columns.near.is_empty() && self.ao {
            self.select_columns(query, &columns.near, true, false, out);
        }
        if !columns.shadow.is_empty() && self.shadows {
            self.select_columns(query, &columns.shadow, false, true, out);
        }
    }

    /// Empty `out`'s lists, and give the box the tests meet (`hits` grown by the occlusion
    /// distance and a little), `None` for an empty one.
    #[inline]
    pub(super) fn cleared(&self, hits: (Vec3, Vec3), out: &mut Occluders) -> Option<(Vec3, Vec3)> {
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
    #[inline(always)]
    pub(super) fn select(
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
