//! Cone marching: a quad of pixels ([`Quad`]) marches the cone around its rays from a [`Span`]
//! (where they start, its object list, the far distance), then splits in four, each child with
//! its list narrowed to the objects its cone meets ([`Lists::narrow`], sixteen boxes per
//! [`cone_test`]), until its pieces are patches or packets; a quad whose cone meets nothing is
//! filled as a miss without a ray traced. See the module docs of [`super`] (**Cone step**,
//! **Culling**).

use super::gbuffer::fill;
use super::{FrameCtx, Marcher, MAX_LANES, NARROW_MIN_PIXELS, NO_HIT, RELAX};
use crate::bounds::CullCone;
use crate::camera::View;
use crate::field::{Field, Local};
use crate::primitive::{f32x16, Lane, V3};
use crate::reach::Ray;
use crate::render::{Frame, Method};
use glam::Vec3;

/// The cone's ranges over the boxes of the objects `chunk` (at most [`MAX_LANES`]) within
/// `[t0, t1]`, per object, and the objects whose box it meets, as bits. Sixteen boxes per
/// [`CullCone::ranges`] test, one per lane (spare lanes test an empty box); a single object (a
/// scene of one solid, or a quad deep inside one) takes the scalar form of the same test, equal to
/// a lane's bit for bit, without the sixteen-lane arrays (seed demo 0.98x frame time).
fn cone_test(
    cone: &CullCone,
    field: &Field,
    chunk: &[Local],
    t0: f32,
    t1: f32,
) -> ([f32; MAX_LANES], [f32; MAX_LANES], u32) {
    let bounds = |i: Local| field.culling[i as usize];
    let (mut a, mut b) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
    if let [i] = chunk {
        let range = bounds(*i).cone_range(cone.dir, cone.inv_dir, cone.s, cone.pad, t0, t1);
        return match range {
            Some((a0, b0)) => {
                (a[0], b[0]) = (a0, b0);
                (a, b, 1)
            }
            None => (a, b, 0),
        };
    }
    let mut lo = [[0.0; MAX_LANES]; 3];
    let mut hi = [[0.0; MAX_LANES]; 3];
    for (k, &i) in chunk.iter().enumerate() {
        let bx = bounds(i);
        for c in 0..3 {
            (lo[c][k], hi[c][k]) = (bx.lo[c], bx.hi[c]);
        }
    }
    let v = |a: &[[f32; MAX_LANES]; 3]| {
        V3::new(f32x16::new(a[0]), f32x16::new(a[1]), f32x16::new(a[2]))
    };
    let (ra, rb, hit) = cone.ranges(v(&lo), v(&hi), t0, t1);
    (a, b) = (ra.to_array(), rb.to_array());
    (a, b, hit.to_bitmask())
}

/// Slope of the cone that also holds every pixel ray's hit band: a pixel ray at axis distance `t` is
/// at most `t·√(1 + s²)` from the camera, where its epsilon is at most that times
/// `pixel_size · eps_scale` (plus `eps_min`, added separately).
#[inline]
pub(super) fn hit_slope(s: f32, pixel_size: f32, eps_scale: f32) -> f32 {
    s + pixel_size * eps_scale * (1.0 + s * s).sqrt()
}

/// A screen rectangle of pixels with the cone around its rays.
#[derive(Clone, Copy)]
pub(super) struct Quad {
    pub(super) x0: u32,
    pub(super) y0: u32,
    pub(super) w: u32,
    pub(super) h: u32,
    /// Unit centre direction and cone slope (see [`View::quad_cone`]) of the rays of the quad and of
    /// its apron: `apron` more pixels to the right and below (patches interpolate toward them).
    pub(super) dir: Vec3,
    pub(super) s: f32,
    pub(super) apron: u32,
}

impl Quad {
    #[inline]
    pub(super) fn new(view: &View, x0: u32, y0: u32, w: u32, h: u32, apron: u32) -> Quad {
        let (dir, s) = view.quad_cone(x0, y0, w + apron, h + apron);
        Quad {
            x0,
            y0,
            w,
            h,
            dir,
            s,
            apron,
        }
    }

    /// The up to four halves of this quad (the first `n` of the array), in reading order.
    #[inline]
    fn children(&self, view: &View) -> ([Quad; 4], usize) {
        let (wa, ha) = (self.w.div_ceil(2), self.h.div_ceil(2));
        let xs = [(self.x0, wa), (self.x0 + wa, self.w - wa)];
        let ys = [(self.y0, ha), (self.y0 + ha, self.h - ha)];
        let mut out = [*self; 4];
        let mut n = 0;
        for (y, h) in ys {
            for (x, w) in xs {
                if w > 0 && h > 0 {
                    out[n] = Quad::new(view, x, y, w, h, self.apron);
                    n += 1;
                }
            }
        }
        (out, n)
    }

    /// The centre pixel a patch of this size also traces (it has interior pixels from 4x4 up).
    pub(super) fn centre(&self) -> Option<(u32, u32)> {
        (self.w >= 4 && self.h >= 4).then(|| (self.x0 + self.w / 2, self.y0 + self.h / 2))
    }

    /// The pixels from the first corner to the last, across and down, of the quad grown by its
    /// apron (the span a patch's interpolation weights run over).
    #[inline]
    pub(super) fn patch_extent(&self) -> (f32, f32) {
        (
            (self.w - 1 + self.apron) as f32,
            (self.h - 1 + self.apron) as f32,
        )
    }

    /// The corner pixels of the quad grown by its apron.
    pub(super) fn corners(&self) -> [(u32, u32); 4] {
        let (x1, y1) = (
            self.x0 + self.w - 1 + self.apron,
            self.y0 + self.h - 1 + self.apron,
        );
        [(self.x0, self.y0), (x1, self.y0), (self.x0, y1), (x1, y1)]
    }
}

/// Where the rays of a quad or pixel start: distance `t` (nothing is hit before it), the object list
/// (an arena range), the far distance beyond which nothing can be hit, and the steps spent so far.
#[derive(Clone)]
pub(super) struct Span {
    pub(super) t: f32,
    pub(super) list: std::ops::Range<usize>,
    pub(super) t_far: f32,
    pub(super) steps: u32,
    /// A ball known to hold no point within the hit epsilon of a surface (centre, radius; radius 0
    /// for none): the last sample of the quad march that produced this span. A ray of the span
    /// whose point at `t` is inside it starts where it leaves it (see [`Span::start`]).
    pub(super) ball: (Vec3, f32),
    /// The field fell by less than two fifths of the last step of the quad march that produced
    /// this span (the packets' own test, see **Reach**; inherited from the parent when the march
    /// took one step): its axis grazes a surface, and so most likely do its rays, whose first
    /// packet step then measures reaches too.
    pub(super) graze: bool,
    /// The quad's parent was not a patch, and its patch corners all missed: it lies beside a
    /// silhouette (its children marched as cones, not tested as patches from its span).
    pub(super) beside: bool,
}

impl Span {
    /// Where the ray along unit direction `dir` (one of this span's rays) starts: `t`, or where it
    /// leaves the empty ball if it is inside the ball at `t` (the ball is convex, so the whole
    /// segment between is in it). Written over lanes, one ray per lane.
    #[inline(always)]
    pub(super) fn start<L: Lane>(&self, dir: V3<L>) -> L {
        let (c, r) = self.ball;
        let k = L::splat;
        let t = k(self.t);
        if r <= 0.0 {
            return t;
        }
        let b = dir.x * k(c.x) + dir.y * k(c.y) + dir.z * k(c.z);
        let disc = b * b - k(c.length_squared() - r * r);
        let root = disc.max(k(0.0)).sqrt();
        let (t_in, t_out) = (b - root, b + root);
        let inside = disc.cmp_gt(k(0.0)) & t_in.cmp_le(t) & t.cmp_le(t_out);
        L::select(inside, t_out.max(t), t)
    }
}

/// Object lists of the quads on the current recursion path, back to back in an arena.
#[derive(Default)]
pub(super) struct Lists {
    pub(super) arena: Vec<Local>,
    /// For each arena entry, the ray distance beyond which its object can no longer be hit; each
    /// list is sorted by it, so objects a march has passed form a prefix it can drop.
    pub(super) exits: Vec<f32>,
    /// Scratch for sorting a list while narrowing.
    sort: Vec<(f32, Local)>,
}

impl Lists {
    /// A group's objects (`candidates`, its region's narrowed list) appended to the arena, as the
    /// span a tile or quad narrows from.
    pub(super) fn start(&mut self, candidates: &super::Candidates) -> Span {
        let first = self.arena.len();
        self.arena.extend_from_slice(&candidates.list);
        self.exits.extend_from_slice(&candidates.exits);
        Span {
            t: candidates.t,
            list: first..self.arena.len(),
            t_far: candidates.t_far,
            steps: 0,
            ball: (Vec3::ZERO, 0.0),
            graze: false,
            beside: false,
        }
    }

    /// Drop from the front of `list` the objects whose exit distance is before `t`.
    #[inline]
    pub(super) fn drop_passed(&self, list: &mut std::ops::Range<usize>, t: f32) {
        while list.start < list.end && self.exits[list.start] < t {
            list.start += 1;
        }
    }

    /// The span of `quad` inside `parent`: appends to the arena the parent's objects whose box the
    /// quad's cone meets beyond `parent.t`, and tightens the start and far distances (ray distances).
    /// With `sort`, the list is in exit order (as [`Lists::drop_passed`] needs); lists that are only
    /// narrowed again (regions' and groups') keep their parent's order.
    pub(super) fn narrow(
        &mut self,
        ctx: &FrameCtx,
        parent: &Span,
        quad: &Quad,
        sort: bool,
    ) -> Span {
        let (dir, s) = (quad.dir, quad.s);
        let (t0, t1) = (parent.t, parent.t_far);
        let inv = dir.recip();
        // Rays hit within the epsilon, so grow the cone by it: eps(t) <= t·pixel·scale + eps_min.
        let q = &ctx.quality;
        let s_hit = hit_slope(s, ctx.view.pixel_size, q.eps_scale);
        let mut near = f32::INFINITY;
        let mut far = 0.0f32;
        let stretch = (1.0 + s * s).sqrt();
        let start = self.arena.len();
        let cone = CullCone {
            dir,
            inv_dir: inv,
            s: s_hit,
            pad: q.eps_min,
        };
        let field = ctx.field;
        if let &[i] = &self.arena[parent.list.clone()] {
            // One object (most quads of a simple scene): the same test as `narrow_many`, without
            // the sorting scratch (an infinite object is kept, with no exit).
            let kept = if !field.objects[i as usize].bounded {
                Some((t0, f32::INFINITY, t1))
            } else {
                field.culling[i as usize]
                    .cone_range(dir, inv, s_hit, q.eps_min, t0, t1)
                    .map(|(a, b)| {
                        let exit = Lane::min(b * stretch, t1);
                        (a, exit, Lane::max(far, exit))
                    })
            };
            if let Some((a, exit, f)) = kept {
                self.arena.push(i);
                self.exits.push(exit);
                (near, far) = (Lane::min(near, a), f);
            }
        } else {
            (near, far) = self.narrow_many(ctx, parent, &cone, stretch, sort);
        }
        let list = start..self.arena.len();
        Span {
            // An empty list starts beyond its far distance, so its rays miss without a step.
            t: if list.is_empty() {
                f32::INFINITY
            } else {
                near.max(t0).min(t1)
            },
            list,
            t_far: far,
            steps: parent.steps,
            // The ball is empty for the parent's list, so for any part of it too.
            ball: parent.ball,
            graze: parent.graze,
            beside: parent.beside,
        }
    }

    /// [`Lists::narrow`] of a list of several objects: appends the kept ones (in exit order with
    /// `sort`); the nearest start and farthest exit of their ranges.
    fn narrow_many(
        &mut self,
        ctx: &FrameCtx,
        parent: &Span,
        cone: &CullCone,
        stretch: f32,
        sort: bool,
    ) -> (f32, f32) {
        let (t0, t1) = (parent.t, parent.t_far);
        let (mut near, mut far) = (f32::INFINITY, 0.0f32);
        let mut sorted = std::mem::take(&mut self.sort);
        sorted.clear();
        let field = ctx.field;
        // Infinite objects test all of space, and are kept whatever the test says (below).
        for chunk in self.arena[parent.list.clone()].chunks(MAX_LANES) {
            let (a, b, hit) = cone_test(cone, field, chunk, t0, t1);
            for (k, &i) in chunk.iter().enumerate() {
                if !field.objects[i as usize].bounded {
                    sorted.push((f32::INFINITY, i));
                    near = near.min(t0);
                    far = t1;
                } else if hit & (1 << k) != 0 {
                    // b is along the axis; a pixel ray at distance ρ is at most ρ along it.
                    let exit = Lane::min(b[k] * stretch, t1);
                    sorted.push((exit, i));
                    near = Lane::min(near, a[k]);
                    far = Lane::max(far, exit);
                }
            }
        }
        if sort {
            sorted.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
        }
        self.arena.extend(sorted.iter().map(|&(_, i)| i));
        self.exits.extend(sorted.iter().map(|&(exit, _)| exit));
        self.sort = sorted;
        (near, far)
    }
}

impl Marcher<'_, '_> {
    /// Mark every pixel of a quad as a miss.
    fn fill_miss(&mut self, quad: &Quad, steps: u32, objects: usize) {
        let steps = steps.min(u16::MAX as u32) as u16;
        let objects = objects.min(u16::MAX as usize) as u16;
        let sky = self.sky;
        let g = &mut *self.gb;
        for y in quad.y0..quad.y0 + quad.h {
            let i = g.index(quad.x0 - self.x0, y - self.y0);
            let row = i..i + quad.w as usize;
            fill(&mut g.who[row.clone()], NO_HIT);
            fill(&mut g.rgba[row.clone()], sky);
            g.done.set_run(i, quad.w as usize);
            if self.ctx.aux {
                g.t[row.clone()].fill(f32::INFINITY);
                g.object[row.clone()].fill(Frame::MISS);
            }
            if self.ctx.counters {
                g.steps[row.clone()].fill(steps);
                g.objects[row].fill(objects);
            }
        }
    }

    /// March the cone of `quad` along from `span` until it can step no farther: `span` then starts
    /// there (its distance, steps, empty ball and whether the axis grazes a surface updated), and
    /// the field at the last sample is returned; `None` where the cone passed `t_far` first (its
    /// rays all miss).
    #[inline(always)]
    pub(super) fn march(&mut self, quad: &Quad, span: &mut Span) -> Option<f32> {
        let q = self.ctx.quality;
        // Pixel rays hit where the field drops below eps(t) <= t·pixel·eps_scale + eps_min, so the
        // quad keeps that inflated surface out of its cone too: same hits as per-pixel tracing.
        let s_hit = hit_slope(quad.s, self.ctx.view.pixel_size, q.eps_scale);
        let mut steps = 0;
        let mut d;
        // The last sample before this one (distance, value), whose fall to this one tells if the
        // axis grazes a surface.
        let mut last = (span.t, f32::INFINITY);
        // The axis, and the growth of the threshold along it (its start is set per step).
        let ray = Ray::new(V3::new(quad.dir.x, quad.dir.y, quad.dir.z), 0.0, s_hit);
        loop {
            if span.t > span.t_far {
                self.stats.steps += steps as u64;
                span.steps += steps;
                return None;
            }
            self.lists.drop_passed(&mut span.list, span.t);
            // The cone's radius plus the hit epsilon, now and per unit along the axis: the quad's
            // rays are safe as far as the axis stays above that (the field is Lipschitz-1
            // sideways), which is the reach. With a ball for a reach, that is the step
            // `(d − r) / (1 + s)`, and the test below is `d > (1 + split)·r`.
            let r = span.t * s_hit + q.eps_min;
            let reach;
            (d, reach) = self.sample_reach(quad.dir * span.t, &ray.with_c0(r), &span.list);
            steps += 1;
            if steps < q.max_steps && reach > q.split * r / (1.0 + s_hit) {
                last = (span.t, d);
                span.t += reach;
            } else {
                break;
            }
        }
        self.stats.steps += steps as u64;
        span.steps += steps;
        // The fall from the sample before (when this march took two or more) tells if it grazes.
        if steps > 1 {
            span.graze = last.1 - d < RELAX[1].0 * (span.t - last.0);
        }
        // The ball around the last sample holds no point within the hit epsilon of a surface (the
        // field is Lipschitz-1, and no point in it is farther than `t + d`).
        span.ball = (quad.dir * span.t, d - self.eps(span.t + 2.0 * d));
        Some(d)
    }

    /// March a quad from its span, then split it (or interpolate it, for `cone-lerp`).
    pub(super) fn quad(&mut self, quad: Quad, mut span: Span) {
        if span.list.is_empty() || span.t > span.t_far {
            self.fill_miss(&quad, span.steps, span.list.len());
            return;
        }
        if quad.w <= 2 && quad.h <= 2 {
            // Up to four pixels: a packet traces each ray with its own step for the price of one
            // quad step, so it is never slower than marching the quad first.
            self.quad_pixels(&quad, &span);
            return;
        }
        let q = self.ctx.quality;
        let s_hit = hit_slope(quad.s, self.ctx.view.pixel_size, q.eps_scale);
        let Some(d) = self.march(&quad, &mut span) else {
            self.fill_miss(&quad, span.steps, span.list.len());
            return;
        };
        // A patch whose corners and centre were all traced (by the parent's packet) was already
        // tested before this march, by the parent: the result would be the same.
        // A patch of up to sixteen pixels beside a silhouette is not tested: its pixels are one
        // packet either way, and a test that fails costs a packet of its corners first (none of
        // 582 such tests passed in a frame of each level, the seed demo, `proc:1`, the city
        // block and the colonnade).
        let small = quad.w <= 4 && quad.h <= 4;
        let lerp =
            self.ctx.patch_sized(&quad) && !self.patch_traced(&quad) && !(span.beside && small);
        // Occlusion: probe just past where the quad stopped. If the field there is below minus the
        // cone radius, every ray of the quad passes through solid by then, so nothing farther can be
        // hit and the children drop the objects beyond.
        if span.list.len() > 1 {
            let tp = span.t + d.max(0.0) + span.t * s_hit;
            let dp = self.sample(quad.dir * tp, &span.list).0;
            if dp < -(tp * s_hit + q.eps_min) {
                span.t_far = span.t_far.min(tp * (1.0 + quad.s * quad.s).sqrt());
            }
        }
        if lerp && self.patch(&quad, &span) {
            return;
        }
        if self.ctx.provable(&quad) && self.proved_patch(&quad, &span) {
            return;
        }
        if quad.w <= 4 && quad.h <= 4 {
            // Up to sixteen pixels: one wide packet (its lanes step together, like the quads below
            // would, but with one SIMD evaluation per step for all of them).
            self.quad_pixels(&quad, &span);
            return;
        }
        let view = self.ctx.view;
        // Narrowing costs a cone test per object per child: worth it for quads, not for pixels,
        // which reuse their parent's list.
        let narrow = quad.w * quad.h > NARROW_MIN_PIXELS;
        let (children, n) = quad.children(&view);
        // A quad whose corners all missed is mostly sky beside a silhouette: its children march
        // as cones (most then miss without a ray traced) rather than trace their corners first.
        let beside = self.corners_miss(&quad);
        if self.ctx.method == Method::ConeLerp && !beside {
            self.trace_child_corners(&children[..n], &span);
        }
        span.beside = beside;
        if self.ctx.method == Method::Cone && quad.w <= 8 && quad.h <= 8 {
            // A packet steps each ray on its own: cheaper than four quad marches and lists.
            for child in &children[..n] {
                self.quad_pixels(child, &span);
            }
            return;
        }
        for &child in &children[..n] {
            // A child patch with all its corners traced needs neither a list nor a march of its own
            // to be tested.
            if self.ctx.patch_sized(&child) && self.patch_traced(&child) {
                if self.patch(&child, &span) {
                    continue;
                }
                if child.w <= 4 && child.h <= 4 && !self.corners_miss(&child) {
                    // A failed patch of at most sixteen pixels traces them as one packet from
                    // this span, without a list or a march of its own (`proc:1` 0.95x frame time,
                    // seed demo 1.00x, 10 x 6 and 10 x 10 frames alternating). One whose corners
                    // all missed narrows and marches below instead: its cone usually passes the
                    // silhouette beside it (seed demo: 1330 of the 3072 failed 4x4 patches of a
                    // frame had no corner hit).
                    self.quad_pixels(&child, &span);
                    continue;
                }
            }
            if !narrow {
                self.quad(child, span.clone());
                continue;
            }
            let start = self.lists.arena.len();
            let child_span = self.lists.narrow(self.ctx, &span, &child, true);
            self.quad(child, child_span);
            self.lists.arena.truncate(start);
            self.lists.exits.truncate(start);
        }
    }
}
