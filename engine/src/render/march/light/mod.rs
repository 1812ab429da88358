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
//! each packet's own list (1280x720, 2 threads; 15.8 ms without either effect). How the lists
//! are selected, and kept cheap to select from, is in [`occluders`].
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

mod occluders;

use super::{Marcher, IOTA};
use crate::field::{Field, Local};
use crate::primitive::{f32x16, f32x4, f32x8, V3};
use crate::render::lanes::Packet;
use crate::render::lanes::MAX_LANES;
use glam::Vec3;
pub use occluders::OccluderBoxes;
pub(super) use occluders::{Occluders, RegionBoxes};

/// A region's lists are selected from the tile's for the box of a packet's hits grown on every side
/// by its largest extent and at least this much (m); the packets after it whose hits fall inside
/// select theirs from the region's, which hold every occluder they would select from the tile's
/// (an occluder that meets a box's sweep meets the sweep of any box around it), so their lists are
/// the same, found from far fewer candidates. Selecting from the tile's lists was a fifth of all
/// instructions of `proc:1` with shadows and occlusion. (Using the region's lists themselves for the
/// packets cost 15 % more instructions: every sample scans the longer lists.)
const REGION_MIN: f32 = 0.25;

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
