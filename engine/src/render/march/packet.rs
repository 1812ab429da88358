//! Packets: up to sixteen pixel rays of one span traced together on SIMD lanes ([`Packet`]), each
//! with its own sphere-tracing step, over-relaxation and reach (see **Packets**, **Relaxation**
//! and **Reach** in [`super`]), their normals taken per object in as few lanes as hold its hits
//! ([`Pick`]), then lit and recorded (a whole 4x4 quad a row at a time).

use super::cone::{Quad, Span};
use super::gbuffer::Recorder;
use super::light::Want;
use super::{
    Marcher, GRADIENT_EVALS, IOTA, MAX_LANES, NO_HIT, REACH_MARGIN, REFINE_TOLERANCE, RELAX,
};
use crate::field::Local;
use crate::primitive::{f32x16, f32x4, f32x8, Lane, V3};
use crate::reach::Ray;
use crate::render::lanes::Packet;
use crate::render::shade::pack_lanes;
use glam::Vec3;

/// The rays of a packet, one array entry per ray (entries from `count` up to the lane width are
/// spare lanes, which repeat the last ray): direction and start distance; once traced, the steps
/// taken, the rays that hit as a bit set, and each hit's distance, field value and object (as a
/// float).
#[derive(Clone, Copy, Default)]
struct Rays {
    /// Rays in the packet.
    count: usize,
    /// Rays among them that are not traced (resolved already: they ride along idle).
    idle: u32,
    dir: [[f32; MAX_LANES]; 3],
    t: [f32; MAX_LANES],
    steps: [f32; MAX_LANES],
    found: u32,
    rt: [f32; MAX_LANES],
    rd: [f32; MAX_LANES],
    rwho: [f32; MAX_LANES],
}

/// Which rays of a [`Rays`] the lanes of a normal's evaluation carry (the rays that hit, in as few lanes
/// as hold them): lane `k` carries ray `idx[k]` for the first `n` lanes. When the rays are `0..n`
/// in order (the usual case), moving them in and out of lanes is plain loads and stores and the
/// spare lanes carry the entries after them (misses, or spare entries, whose directions repeat
/// the last pixel's); otherwise spare lanes repeat the last ray. Spare lanes' results are ignored.
struct Pick {
    idx: [usize; MAX_LANES],
    n: usize,
    in_order: bool,
    /// In order and no ray after the carried ones: lanes go back as whole vectors.
    whole: bool,
}

impl Pick {
    /// The rays in the bit set `set` of a packet of `count` rays, at most `lanes` of them;
    /// `others` are rays whose results must not be overwritten.
    fn new(set: u32, others: u32, count: usize, lanes: usize) -> Pick {
        let within = (1u32 << lanes) - 1;
        if set & set.wrapping_add(1) != 0 && set & !within == 0 && others & within == 0 {
            // The rays lie within the first `lanes`, with gaps that hold no other ray's results
            // (misses, or a 4x4 quad's idle pixels): lanes carry them in place, whole.
            return Pick {
                idx: std::array::from_fn(|k| k),
                n: lanes,
                in_order: true,
                whole: true,
            };
        }
        if set & set.wrapping_add(1) == 0 {
            // The rays 0..k (the usual case): lanes carry them in order.
            let n = (set.count_ones() as usize).min(lanes);
            let last = n.max(1) - 1;
            return Pick {
                idx: std::array::from_fn(|k| k.min(last)),
                n,
                in_order: true,
                whole: n == count,
            };
        }
        let mut idx = [0; MAX_LANES];
        let mut n = 0;
        let mut bits = set;
        while bits != 0 && n < lanes {
            idx[n] = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            n += 1;
        }
        let last = idx[n.max(1) - 1];
        idx[n..].fill(last);
        let in_order = n == 0 || idx[n - 1] == n - 1;
        Pick {
            idx,
            n,
            in_order,
            whole: in_order && n == count,
        }
    }

    /// Lane `k` from `a[idx[k]]`.
    #[inline(always)]
    fn get<L: Packet>(&self, a: &[f32; MAX_LANES]) -> L {
        if self.in_order {
            return L::load(a);
        }
        // Only the lanes of `L` (a loop of known length, unrolled and inlined; a gather of all
        // sixteen entries through `array::map` cost seed demo `cone-lerp` 1.05–1.09x frame time
        // when packets also moved their last rays into narrower lanes this way).
        let mut lanes = [0.0; MAX_LANES];
        for (lane, &i) in lanes.iter_mut().zip(&self.idx).take(L::N) {
            *lane = a[i];
        }
        L::load(&lanes)
    }

    /// `a[idx[k]]` from lane `k` of `v`, for the carried rays.
    #[inline(always)]
    fn put<L: Packet>(&self, v: L, a: &mut [f32; MAX_LANES]) {
        let v = v.lanes();
        if self.whole {
            a[..L::N].copy_from_slice(v.as_ref());
            return;
        }
        for (k, &i) in self.idx[..self.n].iter().enumerate() {
            a[i] = v.as_ref()[k];
        }
    }
}

/// The pixels of a packet: tile index and pixel centre per ray, for the first `n` entries (the
/// centres of the rest, spare lanes, repeat the last pixel's), and whether patch tests will read
/// their hit points, normals and colours back.
struct Todo {
    n: usize,
    read_back: bool,
    at: [usize; MAX_LANES],
    xs: [f32; MAX_LANES],
    ys: [f32; MAX_LANES],
    /// `Some(stride)` where the pixels are a whole 4x4 quad in lane order (row by row, its rows
    /// `stride` apart in the tile), so they can be stored a row at a time.
    rows: Option<usize>,
    /// Pixels of `rows` resolved already, as lane bits: not traced, and their results kept.
    idle: u32,
}

/// One traced pixel.
#[derive(Clone, Copy)]
pub(super) struct Hit {
    pub(super) t: f32,
    pub(super) who: Local,
    /// The hit point, camera-relative (the unit pixel direction times `t`).
    pub(super) point: Vec3,
    pub(super) normal: Vec3,
    pub(super) color: Vec3,
    /// Sun and ambient visibility.
    pub(super) light: (f32, f32),
}

impl Marcher<'_, '_> {
    /// Resolve the pixels `px` (at most [`MAX_LANES`]) from one span: cached ones are kept, the others
    /// traced together as one packet (one SIMD evaluation per step for all of them), or alone if
    /// there is only one.
    pub(super) fn trace_pixels(&mut self, px: &[(u32, u32)], span: &Span, read_back: bool) {
        // Most corner sets were traced already (by the parent's packet of its children's corners).
        let (g, x0, y0) = (&*self.gb, self.x0, self.y0);
        if px.iter().all(|&(x, y)| g.done.get(g.index(x - x0, y - y0))) {
            return;
        }
        let mut todo = Todo {
            n: 0,
            read_back,
            at: [0; MAX_LANES],
            xs: [0.0; MAX_LANES],
            ys: [0.0; MAX_LANES],
            rows: None,
            idle: 0,
        };
        for &(x, y) in px.iter().take(MAX_LANES) {
            let i = self.gb.index(x - self.x0, y - self.y0);
            if !self.gb.done.get(i) {
                let k = todo.n;
                (todo.at[k], todo.xs[k], todo.ys[k]) = (i, x as f32 + 0.5, y as f32 + 0.5);
                todo.n += 1;
            }
        }
        self.trace_todo(&mut todo, span);
    }

    /// Trace the pixels of `todo` (none resolved yet) as one packet of the narrowest lanes that
    /// hold them, or alone if there is only one. Spare lanes repeat the last pixel.
    #[inline(always)]
    fn trace_todo(&mut self, todo: &mut Todo, span: &Span) {
        if let Some(k) = todo.n.checked_sub(1) {
            let (x, y) = (todo.xs[k], todo.ys[k]);
            todo.xs[k..].fill(x);
            todo.ys[k..].fill(y);
        }
        match todo.n {
            0 => {}
            // (A pixel centre `x + 0.5` truncates to `x`.)
            1 => {
                self.pixel(todo.xs[0] as u32, todo.ys[0] as u32, span);
            }
            2..=4 => self.packet::<f32x4>(todo, span),
            5..=8 => self.packet::<f32x8>(todo, span),
            _ => self.packet::<f32x16>(todo, span),
        }
    }

    /// Trace the (at most [`MAX_LANES`]) pixels of a quad as one packet. They are final: no later
    /// patch test reads them (the quads after this one in the recursion's order lie right of or
    /// below it, and so do their corners and centres), so their hit points, normals and colours
    /// are not stored.
    pub(super) fn quad_pixels(&mut self, quad: &Quad, span: &Span) {
        let (w, h) = (quad.w as usize, quad.h as usize);
        debug_assert!(w * h <= MAX_LANES, "a {w}x{h} quad is more than one packet");
        let i0 = self.gb.index(quad.x0 - self.x0, quad.y0 - self.y0);
        let stride = self.gb.side;
        let mut todo = Todo {
            n: 0,
            read_back: false,
            at: [0; MAX_LANES],
            xs: [0.0; MAX_LANES],
            ys: [0.0; MAX_LANES],
            rows: None,
            idle: 0,
        };
        let (x0, y0) = (quad.x0 as f32 + 0.5, quad.y0 as f32 + 0.5);
        if (w, h) == (4, 4) {
            // A whole 4x4 quad (every packet of `cone` but at the image's edges), in lane order.
            let done = (0..4).fold(0u32, |m, r| {
                m | (self.gb.done.run(i0 + r * stride, 4) as u32) << (4 * r)
            });
            if done == 0xffff {
                return;
            }
            for k in 0..MAX_LANES {
                let (r, c) = (k / 4, k % 4);
                todo.at[k] = i0 + r * stride + c;
                (todo.xs[k], todo.ys[k]) = (x0 + IOTA[c], y0 + IOTA[r]);
            }
            todo.n = MAX_LANES;
            todo.rows = Some(stride);
            // The resolved pixels (a failed patch's corner and centre) ride along idle, so the
            // quad is still stored a row at a time (rather than compacted into fewer lanes and
            // stored pixel by pixel).
            todo.idle = done;
            self.trace_todo(&mut todo, span);
            return;
        }
        // Row by row, the pixels not resolved yet (one read of their flags per row).
        #[allow(clippy::needless_range_loop)] // (`r` also indexes the G-buffer's rows)
        for r in 0..h {
            let row = i0 + r * stride;
            let done = self.gb.done.run(row, w);
            for c in (0..w).filter(|&c| done >> c & 1 == 0) {
                let k = todo.n;
                todo.at[k] = row + c;
                (todo.xs[k], todo.ys[k]) = (x0 + IOTA[c], y0 + IOTA[r]);
                todo.n += 1;
            }
        }
        self.trace_todo(&mut todo, span);
    }

    /// Trace the pixels `todo` (at most `L::N`) as one packet, then light and store them:
    /// directions, normals and colours are computed on the lanes of `L`.
    fn packet<L: Packet>(&mut self, todo: &Todo, span: &Span) {
        let n = todo.n;
        let mut rays = Rays {
            count: n,
            idle: todo.idle,
            ..Rays::default()
        };
        let dir = self
            .ctx
            .view
            .dir_lanes(L::load(&todo.xs), L::load(&todo.ys));
        for (c, d) in [dir.x, dir.y, dir.z].into_iter().enumerate() {
            rays.dir[c][..L::N].copy_from_slice(d.lanes().as_ref());
        }
        rays.t[..L::N].copy_from_slice(span.start(dir).lanes().as_ref());
        self.trace_lanes::<L>(&mut rays, span);
        let (normal, color, emissive) = self.surfaces::<L>(&rays);
        // Light every lane (misses are ignored), with each lane's material.
        let lanes =
            |a: &[[f32; MAX_LANES]; 3]| V3::new(L::load(&a[0]), L::load(&a[1]), L::load(&a[2]));
        let (nrm, rt) = (lanes(&normal), L::load(&rays.rt));
        let light = if self.ctx.light.is_some() && rays.found != 0 {
            // Shadows and occlusion of the hits that are not emissive.
            let dir = V3::new(
                L::load(&rays.dir[0]),
                L::load(&rays.dir[1]),
                L::load(&rays.dir[2]),
            );
            // (Not the idle lanes: resolved pixels riding along.)
            let busy = L::from_bitmask(rays.found & !todo.idle);
            let hit = busy & emissive.cmp_le(L::splat(0.0));
            match todo.rows {
                Some(stride) if n == MAX_LANES => {
                    let (shadow, ao) = self.quad_light::<L>(todo.at[0], stride, &rays);
                    let want = Want {
                        shadows: shadow.is_none(),
                        ao: ao.is_none(),
                        on: objects_of(&rays),
                    };
                    let (s, a) = if want.shadows || want.ao {
                        self.light_some(dir * rt, nrm, rt, hit, want)
                    } else {
                        (L::splat(0.0), L::splat(0.0))
                    };
                    (shadow.unwrap_or(s), ao.unwrap_or(a))
                }
                _ => self.light_lanes(dir * rt, nrm, rt, hit, objects_of(&rays)),
            }
        } else {
            (L::splat(super::light::CLEAR), L::splat(1.0))
        };
        let lit = self
            .ctx
            .shader
            .surface_lanes(color, emissive, nrm, rt, light);
        let rgba = pack_lanes(lit);
        let lit = [lit.x.lanes(), lit.y.lanes(), lit.z.lanes()];
        let light = (light.0.lanes(), light.1.lanes());
        let mut rec = Recorder::new(self.ctx, self.sky, span);
        rec.lerp &= todo.read_back;
        let ray_steps = L::load(&rays.steps).trunc_lanes();
        let ray_steps = &ray_steps.as_ref()[..n];
        self.stats.steps += ray_steps.iter().map(|&s| s as u64).sum::<u64>();
        self.stats.traced += (n - todo.idle.count_ones() as usize) as u64;
        // Ray `k`'s hit: its distance and object.
        let hit =
            |k: usize| (rays.found >> k & 1 != 0).then(|| (rays.rt[k], rays.rwho[k] as Local));
        if rec.plain() {
            // What `record` stores then, without its per-pixel switches (a whole quad a row at a
            // time).
            let g = &mut *self.gb;
            match todo.rows {
                Some(stride) if n == MAX_LANES => {
                    // Every lane's values (a miss's object is `NO_HIT` already), the idle ones'
                    // as they were, then four rows of four.
                    let miss = L::load(&rays.rwho).cmp_eq(L::splat(NO_HIT as f32));
                    let ts = L::select(miss, L::splat(f32::INFINITY), L::load(&rays.rt)).lanes();
                    let mut ts: [f32; MAX_LANES] = ts.as_ref().try_into().expect("16 lanes");
                    // (Objects are small integers: truncated as `i32` lanes, not converted one
                    // by one with `as`, which saturates.)
                    let whos = L::load(&rays.rwho).trunc_lanes();
                    let mut whos: [Local; MAX_LANES] =
                        std::array::from_fn(|k| whos.as_ref()[k] as Local);
                    let mut pxs: [u32; MAX_LANES] = std::array::from_fn(|k| {
                        if rays.found >> k & 1 != 0 {
                            rgba[k]
                        } else {
                            self.sky
                        }
                    });
                    let mut idle = todo.idle;
                    while idle != 0 {
                        let k = idle.trailing_zeros() as usize;
                        idle &= idle - 1;
                        let i = todo.at[k];
                        (ts[k], whos[k], pxs[k]) = (g.t[i], g.who[i], g.rgba[i]);
                    }
                    for r in 0..4 {
                        let (row, lanes) = (todo.at[0] + r * stride, 4 * r..4 * r + 4);
                        g.done.set_run(row, 4);
                        g.t[row..row + 4].copy_from_slice(&ts[lanes.clone()]);
                        g.who[row..row + 4].copy_from_slice(&whos[lanes.clone()]);
                        g.rgba[row..row + 4].copy_from_slice(&pxs[lanes]);
                    }
                }
                _ => {
                    for (k, &i) in todo.at[..n].iter().enumerate() {
                        g.done.set(i);
                        (g.t[i], g.who[i], g.rgba[i]) = rec.values(hit(k), rgba[k]);
                    }
                }
            }
            return;
        }
        let g = &mut self.gb.columns();
        for (k, &i) in todo.at[..n].iter().enumerate() {
            if todo.idle >> k & 1 != 0 {
                continue;
            }
            let surface = || {
                let dir = Vec3::new(rays.dir[0][k], rays.dir[1][k], rays.dir[2][k]);
                let normal = Vec3::new(normal[0][k], normal[1][k], normal[2][k]);
                let color = Vec3::new(lit[0].as_ref()[k], lit[1].as_ref()[k], lit[2].as_ref()[k]);
                let light = (light.0.as_ref()[k], light.1.as_ref()[k]);
                (dir * rays.rt[k], normal, color, light)
            };
            rec.record(g, i, hit(k), rgba[k], ray_steps[k] as u32, surface);
        }
    }

    /// What of the light of a whole 4x4 quad's packet (lane `4·r + c` its pixel of row `r`, column
    /// `c`; the quad's top-left pixel at tile index `i0`, rows `stride` apart) can be blended from
    /// the traced corners and centre of the patch it failed to be, without shadow rays or occlusion
    /// samples of its own: `(shadow estimates, ambient visibilities)`, each where all five hit the
    /// object every ray of the quad hit and agree in it as a patch's pixels must
    /// ([`super::patch::shadows_fit`], [`super::patch::occlusion_fits`]), else `None` (its
    /// lanes are lit one by one). The patch failed for its geometry (a column's curve, a
    /// cornice's edge) or for the other effect (a shadow's edge crossing smooth occlusion): the
    /// agreeing one varies no faster there than patches already assume. On `proc:1` most such
    /// quads lie on a shadow's edge, where their occlusion still agrees.
    fn quad_light<L: Packet>(
        &self,
        i0: usize,
        stride: usize,
        rays: &Rays,
    ) -> (Option<L>, Option<L>) {
        // (Idle lanes, resolved before, are the patch's top-left corner and centre.)
        if self.ctx.method != crate::render::Method::ConeLerp || rays.found | rays.idle != 0xffff {
            return (None, None);
        }
        let g = &*self.gb;
        let who = rays.rwho[rays.found.trailing_zeros() as usize];
        let same = (0..MAX_LANES).all(|k| rays.found >> k & 1 == 0 || rays.rwho[k] == who);
        if !same || i0 % stride + 4 >= stride {
            return (None, None);
        }
        let at = [
            i0,
            i0 + 4,
            i0 + 4 * stride,
            i0 + 4 * stride + 4,
            i0 + 2 * stride + 2,
        ];
        let mut five = [(0.0, 0.0); 5];
        for (l, &i) in five.iter_mut().zip(&at) {
            if i >= g.who.len() || !g.done.get(i) || g.who[i] as f32 != who {
                return (None, None);
            }
            *l = g.light[i];
        }
        // Bilinear over the corners: `u = c / 4`, `v = r / 4`.
        let blend = |f: &dyn Fn(usize) -> f32| -> L {
            L::load(&std::array::from_fn::<f32, MAX_LANES, _>(|k| {
                let (u, v) = ((k % 4) as f32 / 4.0, (k / 4) as f32 / 4.0);
                let top = f(0) * (1.0 - u) + f(1) * u;
                let bottom = f(2) * (1.0 - u) + f(3) * u;
                top * (1.0 - v) + bottom * v
            }))
        };
        (
            super::patch::shadows_fit(&five, (0.5, 0.5)).then(|| blend(&|i| five[i].0)),
            super::patch::occlusion_fits(&five, (0.5, 0.5)).then(|| blend(&|i| five[i].1)),
        )
    }

    /// The linear colours the rays through the image points `pts` (at most [`MAX_LANES`]) see,
    /// traced together from `span` as one packet of the narrowest lanes that hold them and lit as
    /// traced pixels are: the extra samples of anti-aliasing, sixteen at a time.
    pub(super) fn sample_points(&mut self, pts: &[(f32, f32)], span: &Span) -> [Vec3; MAX_LANES] {
        match pts.len() {
            ..=4 => self.sample_lanes::<f32x4>(pts, span),
            5..=8 => self.sample_lanes::<f32x8>(pts, span),
            _ => self.sample_lanes::<f32x16>(pts, span),
        }
    }

    /// [`Marcher::sample_points`] on lanes `L` (spare lanes repeat the last point).
    fn sample_lanes<L: Packet>(&mut self, pts: &[(f32, f32)], span: &Span) -> [Vec3; MAX_LANES] {
        let n = pts.len();
        debug_assert!((1..=L::N).contains(&n));
        let mut rays = Rays {
            count: n,
            ..Rays::default()
        };
        let at = |k: usize| pts[k.min(n - 1)];
        let xs = L::load(&std::array::from_fn::<f32, MAX_LANES, _>(|k| at(k).0));
        let ys = L::load(&std::array::from_fn::<f32, MAX_LANES, _>(|k| at(k).1));
        let dir = self.ctx.view.dir_lanes(xs, ys);
        for (c, d) in [dir.x, dir.y, dir.z].into_iter().enumerate() {
            rays.dir[c][..L::N].copy_from_slice(d.lanes().as_ref());
        }
        rays.t[..L::N].copy_from_slice(span.start(dir).lanes().as_ref());
        self.trace_lanes::<L>(&mut rays, span);
        let steps = L::load(&rays.steps).trunc_lanes();
        self.stats.steps += steps.as_ref()[..n].iter().map(|&s| s as u64).sum::<u64>();
        let (normal, color, emissive) = self.surfaces::<L>(&rays);
        let rwho = L::load(&rays.rwho);
        let nrm = V3::new(
            L::load(&normal[0]),
            L::load(&normal[1]),
            L::load(&normal[2]),
        );
        let rt = L::load(&rays.rt);
        let hit = rwho.cmp_lt(L::splat(NO_HIT as f32));
        let light = if self.ctx.light.is_some() && rays.found != 0 {
            let lit = hit & emissive.cmp_le(L::splat(0.0));
            self.light_lanes(dir * rt, nrm, rt, lit, objects_of(&rays))
        } else {
            (L::splat(super::light::CLEAR), L::splat(1.0))
        };
        let shader = self.ctx.shader;
        let c = shader.fogged_lanes(shader.lit_lanes(color, emissive, nrm, light), rt);
        let (r, g, b) = (c.x.lanes(), c.y.lanes(), c.z.lanes());
        let (r, g, b) = (r.as_ref(), g.as_ref(), b.as_ref());
        std::array::from_fn(|k| {
            if k < L::N && rays.found >> k & 1 != 0 {
                Vec3::new(r[k], g[k], b[k])
            } else {
                shader.sky_linear
            }
        })
    }

    /// Evaluate the field at one point per lane, and with `ray` its reach along it (else the
    /// reach is the distance, its ball), except in the halves of the lanes where no bit of
    /// `active` is set (their values are meaningless); every lane evaluated counts.
    #[inline(always)]
    fn sample_active<L: Packet>(
        &mut self,
        p: V3<L>,
        ray: Option<&Ray<L>>,
        list: &std::ops::Range<usize>,
        active: u32,
    ) -> (L, L, L) {
        let list = &self.lists.arena[list.clone()];
        let (d, who, r, lanes) = L::scan_active(self.ctx.field, p, ray, list, active);
        self.stats.evals += lanes;
        (d, who, r)
    }

    /// [`Marcher::trace`] for the rays of `rays` (at most `L::N`), from their start distances, in
    /// lockstep on the lanes of `L`, as lane masks: sphere tracing with the same hit test,
    /// refinement and step limits per ray, and certified over-relaxation (see the module docs),
    /// until none is active. Rays that finished keep riding along (sampling where the nearest
    /// active ray does; their values are ignored), as do spare lanes. Writes each ray's steps, and
    /// the hits.
    fn trace_lanes<L: Packet>(&mut self, rays: &mut Rays, span: &Span) {
        let q = self.ctx.quality;
        let lanes = V3::new(
            L::load(&rays.dir[0]),
            L::load(&rays.dir[1]),
            L::load(&rays.dir[2]),
        );
        let splat = L::splat;
        let (zero, one, inf) = (splat(0.0), splat(1.0), splat(f32::INFINITY));
        let (ts, max_steps) = (splat(span.t), splat(q.max_steps as f32));
        let (eps_k, eps_min) = (
            splat(self.ctx.view.pixel_size * q.eps_scale),
            splat(q.eps_min),
        );
        let eps = |t: L| Lane::max(t * eps_k, eps_min);
        let (t, tfar) = self.clip(lanes, L::load(&rays.t), span.t_far, &span.list);
        let (mut t, mut steps) = (t, zero);
        // Lane masks: still marching (every real ray at first), finished with a hit, and of those
        // the hits still to take their refinement sample (see `REFINE_STEPS`), which they all
        // take at once after the march: a packet does not march on for its last hits'
        // refinement, nor carry refining lanes through its steps (seed demo `cone-lerp` 39.38M
        // → 38.16M instructions per frame, same image; `proc:1` 0.981x, city block 0.985x).
        let mut march = L::load(&IOTA).cmp_lt(splat(rays.count as f32));
        if rays.idle != 0 {
            march = march & !L::from_bitmask(rays.idle);
        }
        let (mut refine, mut found) = (zero.cmp_gt(zero), zero.cmp_gt(zero));
        // The hit: distance, field value, object.
        let (mut rt, mut rd) = (zero, zero);
        let mut rwho = splat(NO_HIT as f32);
        let mut list = span.list.clone();
        // A reach certifies no hit along a ray: the field stays above (just under) the hit
        // epsilon, which grows along it. (Exactly at the epsilon, a ray landing where a plane's
        // field reaches it would sample `d = eps`, not a hit, and take no step.)
        let below = splat(REACH_MARGIN);
        let ray = Ray::new(lanes, zero, eps_k * below);
        // The last certified sample of each marching ray (distance, reach): the ray holds no hit
        // within its reach either way, up to its far end (its certified frontier).
        let (mut tp, mut dp) = (t, zero);
        // Did the field fall slowly along some marching ray over its last step (it grazes a
        // surface)? Then the next step measures reaches, which cost more than the distance alone.
        let mut graze = span.graze;
        loop {
            // A marching ray past the far distance or out of steps misses (a relaxed ray once its
            // certified frontier, the end of its last certified ball, is past it).
            march = march & (tp + dp).cmp_le(tfar) & steps.cmp_lt(max_steps);
            let bits = march.bitmask();
            if bits == 0 {
                break;
            }
            let at = if list.len() > 1 {
                // Idle lanes sample where the nearest marching ray is (so they never stop a box
                // from pruning), and objects all marching rays have passed are dropped (a ray has
                // passed only its certified frontier: a relaxed step may fall back to it).
                let lo = L::select(march, Lane::min(t, tp + dp), inf).min_lane();
                self.lists.drop_passed(&mut list, lo);
                L::select(march, t, splat(lo))
            } else {
                // One object: nothing to prune or drop (`t_far` ends the rays past it), so idle
                // lanes just sample at their own distance.
                t
            };
            let reach = graze.then(|| ray.with_c0(eps(at) * below));
            let (d, who, r) = self.sample_active(lanes * at, reach.as_ref(), &list, bits);
            // The step: the reach, or the sphere-tracing step where that is longer (a hit can
            // only be seen at a sample, and a ball step samples inside the epsilon band
            // where a reach stops short of it).
            let r = r.max(d);
            steps = steps + (march & one);
            // A step longer than the last certified sample's reach is certified only if this
            // sample's ball reaches back to where that reach ended; otherwise the ray falls back to
            // the end of it. (The ball, not the reach: a reach certifies forward only. A sphere's
            // or a cylinder's is where the ray first meets the grown surface ahead, infinite on a
            // ray moving away from it, however near the surface is behind. Taking the reach here
            // let relaxed steps jump a small sphere's near side: holes in it, found by
            // `cone_depth_is_never_behind_sphere_depth` in about one run of ten.) (Positions, not
            // lengths: a plain step lands exactly on the frontier, whatever the rounding of
            // `t − tp`.)
            let s = t - tp;
            let back = tp + dp;
            let bad = march & t.cmp_gt(back) & (t - d).cmp_gt(back);
            let good = march & !bad;
            // Marching rays that hit are done; the others step on.
            let hit = good & d.cmp_lt(eps(t));
            let on = good & !hit;
            // How fast the field fell over the last step (the sine of the angle to a plane it
            // approaches) picks the relaxation: on a plane, consecutive balls overlap for steps of
            // up to 2 / (1 + rate) times the distance. The first step (`s` = 0) is plain.
            let fall = L::select(s.cmp_gt(zero), dp - r, inf);
            let omega = L::select(
                fall.cmp_lt(s * splat(RELAX[0].0)),
                splat(RELAX[0].1),
                L::select(fall.cmp_lt(s * splat(RELAX[1].0)), splat(RELAX[1].1), one),
            );
            // A reach is already as long as the bounds allow: only ball steps relax.
            let omega = L::select(r.cmp_gt(d), one, omega);
            graze = (on & fall.cmp_lt(s * splat(RELAX[1].0))).bitmask() != 0;
            tp = L::select(on, t, tp);
            dp = L::select(on, r, dp);
            t = L::select(on, t + omega * r, L::select(bad, back, t));
            // With no ray hitting, the hit state keeps its values.
            if hit.bitmask() != 0 {
                rt = L::select(hit, t, rt);
                rd = L::select(hit, d, rd);
                rwho = L::select(hit, who, rwho);
                march = march & !hit;
                found = found | hit;
                // A hit is refined unless it is close enough already, out of steps, or its
                // refinement sample would not move; the sample counts as a step now.
                let done = d.abs().cmp_le(eps(t) * splat(REFINE_TOLERANCE))
                    | steps.cmp_ge(max_steps)
                    | Lane::max(t + d, ts).cmp_eq(t);
                let more = hit & !done;
                refine = refine | more;
                steps = steps + (more & one);
            }
        }
        // The hits' refinement samples, all at once: one sphere step on (never back past where
        // the rays started), kept (with the object found there) where it stays within its
        // epsilon.
        let bits = refine.bitmask();
        if bits != 0 {
            let at = Lane::max(rt + rd, ts);
            // Without the objects every refining ray has passed (their idle lanes sample where
            // the nearest refining ray does).
            let lo = L::select(refine, at, inf).min_lane();
            let mut list = span.list.clone();
            self.lists.drop_passed(&mut list, lo);
            let at = L::select(refine, at, splat(lo));
            let (d, who, _) = self.sample_active(lanes * at, None, &list, bits);
            let stay = refine & d.cmp_lt(eps(at));
            rt = L::select(stay, at, rt);
            rd = L::select(stay, d, rd);
            rwho = L::select(stay, who, rwho);
        }
        rays.found = found.bitmask();
        for (v, a) in [
            (steps, &mut rays.steps),
            (rt, &mut rays.rt),
            (rd, &mut rays.rd),
            (rwho, &mut rays.rwho),
        ] {
            a[..L::N].copy_from_slice(v.lanes().as_ref());
        }
    }

    /// Normals of the rays that hit, of the object each hit alone (its gradient tree instead of
    /// a scan of the list), per object in as few lanes as hold its rays; and each ray's material.
    /// (One lane compare per object picks its rays; a lane that hit nothing keeps `NO_HIT` and no
    /// material, and its colour is not used.)
    fn surfaces<L: Packet>(&mut self, rays: &Rays) -> ([[f32; MAX_LANES]; 3], V3<L>, L) {
        let objects = &self.ctx.field.objects;
        let mut normal = [[0.0; MAX_LANES]; 3];
        let zero = L::splat(0.0);
        let (mut color, mut emissive) = (V3::new(zero, zero, zero), zero);
        let rwho = L::load(&rays.rwho);
        let mut left = rays.found;
        while left != 0 {
            let who = rays.rwho[left.trailing_zeros() as usize];
            let same = rwho.cmp_eq(L::splat(who));
            let set = same.bitmask() & left;
            left &= !set;
            let who = who as Local;
            let m = objects[who as usize].material;
            color = V3::new(
                L::select(same, L::splat(m.color.x), color.x),
                L::select(same, L::splat(m.color.y), color.y),
                L::select(same, L::splat(m.color.z), color.z),
            );
            emissive = L::select(same, L::splat(m.emissive), emissive);
            match set.count_ones() {
                9.. => self.normals_lanes::<f32x16>(rays, set, who, &mut normal),
                5..=8 => self.normals_lanes::<f32x8>(rays, set, who, &mut normal),
                _ => self.normals_lanes::<f32x4>(rays, set, who, &mut normal),
            }
        }
        (normal, color, emissive)
    }

    /// Normals (as [`Marcher::normal`], bit for bit) of the rays `set` (at most `L::N`, all hits
    /// on object `who`), one gradient evaluation of that object for all of them, into `out` (per
    /// axis, per ray).
    fn normals_lanes<L: Packet>(
        &mut self,
        rays: &Rays,
        set: u32,
        who: Local,
        out: &mut [[f32; MAX_LANES]; 3],
    ) {
        // Spare lanes take the gradient along the last ray (ignored).
        let pick = Pick::new(set, rays.found & !set, rays.count, L::N);
        let get = |a: &[f32; MAX_LANES]| pick.get::<L>(a);
        let t = get(&rays.rt);
        let dir = V3::new(get(&rays.dir[0]), get(&rays.dir[1]), get(&rays.dir[2]));
        self.stats.evals += GRADIENT_EVALS * L::N as u64;
        let g = L::gradient(self.ctx.field, dir * t, who);
        // glam's `normalize_or_zero`, then the fallback of `normal` for a zero or broken gradient.
        let (zero, inf) = (L::splat(0.0), L::splat(f32::INFINITY));
        let rcp = L::splat(1.0) / g.length();
        let finite = |v: L| v.abs().cmp_lt(inf);
        let n = g * rcp;
        let ok = finite(rcp) & rcp.cmp_gt(zero) & finite(n.x) & finite(n.y) & finite(n.z);
        let n = [
            L::select(ok, n.x, -dir.x),
            L::select(ok, n.y, -dir.y),
            L::select(ok, n.z, -dir.z),
        ];
        for (c, v) in n.into_iter().enumerate() {
            pick.put(v, &mut out[c]);
        }
    }
}

/// The object each lane's ray hit ([`Local::MAX`] for a miss and past the rays).
fn objects_of(rays: &Rays) -> [Local; MAX_LANES] {
    std::array::from_fn(|k| {
        if rays.found >> k & 1 != 0 {
            rays.rwho[k] as u32 as Local
        } else {
            Local::MAX
        }
    })
}

#[cfg(test)]
mod tests {
    use super::{Pick, MAX_LANES};
    use crate::primitive::f32x8;

    #[test]
    fn a_pick_carries_rays_in_place_only_where_no_other_objects_rays_lie_between() {
        // One object's hits in lanes 0, 2 and 5 of six rays; lanes 1 and 3 missed.
        let set = 0b10_0101;
        let src: [f32; MAX_LANES] = std::array::from_fn(|k| k as f32);
        let in_place = Pick::new(set, 0, 6, 8);
        assert_eq!(
            in_place.get::<f32x8>(&src).to_array(),
            [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
        );
        // Another object's hit in lane 4: the rays are gathered, and its lane is left alone.
        let gathered = Pick::new(set, 0b1_0000, 6, 8);
        assert_eq!(gathered.get::<f32x8>(&src).to_array()[..3], [0.0, 2.0, 5.0]);
        for pick in [in_place, gathered] {
            let mut out = [-1.0; MAX_LANES];
            out[4] = 40.0;
            pick.put(pick.get::<f32x8>(&src) + f32x8::splat(100.0), &mut out);
            for k in [0, 2, 5] {
                assert_eq!(out[k], 100.0 + k as f32, "ray {k}");
            }
            if !pick.whole {
                assert_eq!(out[4], 40.0, "the other object's ray");
            }
        }
    }
}
