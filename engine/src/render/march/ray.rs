//! Single rays: one pixel ray traced from its span, clipped to its objects' boxes, sphere-traced
//! (or over-relaxed where the field falls slowly, `relaxed`), its hit refined and its normal taken
//! from the hit object's gradient. `sphere` and `relaxed` trace every pixel this way, and the cone methods do where a
//! packet would hold a single ray; packets reuse the hit epsilon and the box clipping on lanes.

use super::cone::Span;
use super::gbuffer::Recorder;
use super::packet::Hit;
use super::{Marcher, GRADIENT_EVALS, NO_HIT, REFINE_STEPS, REFINE_TOLERANCE};
use crate::field::Local;
use crate::primitive::{Lane, V3};
use crate::reach::Ray;
use crate::render::shade::pack;
use crate::render::Method;
use glam::Vec3;

/// What tracing one ray found: hit distance, field value there and object, or `None` for a miss.
type Traced = Option<(f32, f32, Local)>;

impl Marcher<'_, '_> {
    #[inline]
    pub(super) fn eps(&self, t: f32) -> f32 {
        let q = &self.ctx.quality;
        Lane::max(t * self.ctx.view.pixel_size * q.eps_scale, q.eps_min)
    }

    #[inline(always)]
    pub(super) fn sample(&mut self, p: Vec3, list: &std::ops::Range<usize>) -> (f32, Local) {
        self.stats.evals += 1;
        self.ctx.field.nearest(p, &self.lists.arena[list.clone()])
    }

    /// The field at `p` and its reach along `ray`.
    #[inline(always)]
    pub(super) fn sample_reach(
        &mut self,
        p: Vec3,
        ray: &Ray<f32>,
        list: &std::ops::Range<usize>,
    ) -> (f32, f32) {
        self.stats.evals += 1;
        let (d, _, r) = self.ctx.field.scan_reach(
            V3::new(p.x, p.y, p.z),
            Some(ray),
            &self.lists.arena[list.clone()],
        );
        (d, r)
    }

    /// Where the rays along unit directions `dir` (one per lane), starting at `t`, can hit an
    /// object of `list`: from where each first comes within its hit epsilon of one of the objects'
    /// boxes to where it last leaves one, within `[t, t_far]`; a ray that meets no box gets an
    /// empty range (its start past its end). Every object's field is at least its box's signed
    /// distance, so outside the boxes grown by the epsilon no sample can hit.
    #[inline(always)]
    pub(super) fn clip<L: Lane>(
        &self,
        dir: V3<L>,
        t: L,
        t_far: f32,
        list: &std::ops::Range<usize>,
    ) -> (L, L) {
        let k = L::splat;
        let objects = &self.lists.arena[list.clone()];
        // No zero components: a ray parallel to a slab moves less than 1e-27 across it.
        let tiny = k(1e-30);
        let away = |c: L| L::select(c.abs().cmp_lt(tiny), tiny, c);
        let inv = V3::new(
            k(1.0) / away(dir.x),
            k(1.0) / away(dir.y),
            k(1.0) / away(dir.z),
        );
        let q = &self.ctx.quality;
        let slope = self.ctx.view.pixel_size * q.eps_scale;
        let (mut near, mut far) = (k(f32::INFINITY), k(0.0));
        for &i in objects {
            let bx = &self.ctx.field.culling[i as usize];
            let (a, b) = bx.ray_ranges(inv, slope, q.eps_min, t, k(t_far));
            let meets = a.cmp_le(b);
            near = L::select(meets, near.min(a), near);
            far = L::select(meets, far.max(b), far);
        }
        (near, far)
    }

    /// Sphere-trace (or over-relax, per method) one ray from `t`; returns the hit and the steps taken.
    /// `relaxed` steps `(1 + relax_omega)` times the distance only where the field fell slowly
    /// over the last step, keeps a step only if its ball overlaps the last one, and otherwise
    /// falls back to the end of the last ball, remembering the overshot ball to jump across once a
    /// plain step reaches it (see **Per-pixel relaxation** in the module doc of [`super`]).
    pub(super) fn trace(
        &mut self,
        dir: Vec3,
        t: f32,
        list: &std::ops::Range<usize>,
        t_far: f32,
    ) -> (Traced, u32) {
        let q = self.ctx.quality;
        let relax = self.ctx.method == Method::Relaxed;
        let omega = 1.0 + q.relax_omega;
        // On a plane the field falls by `rate` per unit step; from distance d a step of ω d lands
        // at d (1 − ω rate), whose ball meets the last one while ω ≤ 2 / (1 + rate).
        let max_rate = (2.0 - omega) / omega;
        // The last kept sample (t, d): the ball of radius d around it is empty.
        let mut last: Option<(f32, f32)> = None;
        // Was the step to `t` over-relaxed (so its sample must pass the overlap test)?
        let mut relaxed = false;
        // The ball of a sample that failed the overlap test, still empty, ahead of `t`.
        let mut overshot: Option<(f32, f32)> = None;
        let mut steps = 0;
        let mut list = list.clone();
        let t_start = t;
        let (near, t_far) = self.clip(V3::new(dir.x, dir.y, dir.z), t, t_far, &list);
        let mut t = near;
        while steps < q.max_steps {
            // Where a failed over-relaxed step falls back to: no later sample is before it.
            let back = match last {
                Some((ts, ds)) if relaxed => ts + ds,
                _ => t,
            };
            if t > t_far {
                if back < t && back <= t_far {
                    // An over-relaxed step may jump past the far distance: retry from the last ball.
                    t = back;
                    relaxed = false;
                    continue;
                }
                return (None, steps);
            }
            self.lists.drop_passed(&mut list, back);
            let list = &list;
            let (d, who) = self.sample(dir * t, list);
            steps += 1;
            if let Some((ts, ds)) = last.filter(|_| relaxed) {
                // Over-relaxed step overshot: the balls do not overlap, or we landed inside.
                if d < 0.0 || d + ds < t - ts {
                    if d > 0.0 {
                        overshot = Some((t, d));
                    }
                    t = ts + ds;
                    relaxed = false;
                    continue;
                }
            }
            let eps = self.eps(t);
            if d < eps {
                // Refine toward the surface so the hit (and its normal) does not depend on where
                // within the epsilon band the march happened to stop: cone and per-pixel agree.
                let (mut t, mut d, mut who) = (t, d, who);
                for _ in 0..REFINE_STEPS {
                    if d.abs() <= REFINE_TOLERANCE * eps || steps >= q.max_steps {
                        break;
                    }
                    // Never back past where the ray started (the camera may be inside a solid).
                    let t2 = (t + d).max(t_start);
                    if t2 == t {
                        break;
                    }
                    let (d2, w2) = self.sample(dir * t2, list);
                    steps += 1;
                    if d2 >= self.eps(t2) {
                        break;
                    }
                    (t, d, who) = (t2, d2, w2);
                }
                return (Some((t, d, who)), steps);
            }
            // Over-relax where the field fell by at most `max_rate` per unit of the last step.
            let step = match last {
                Some((tp, dp)) if relax && dp - d <= max_rate * (t - tp) => omega * d,
                _ => d,
            };
            last = Some((t, d));
            relaxed = step > d;
            if let Some((tf, df)) = overshot {
                if t + d >= tf - df {
                    // This ball meets the overshot one: together they cover the ray to its end.
                    overshot = None;
                    if tf + df > t + step {
                        last = Some((tf, df));
                        relaxed = false;
                        t = tf + df;
                        continue;
                    }
                }
            }
            t += step;
        }
        (None, steps)
    }

    /// The normal at `p`, a hit on object `who`: the gradient of that object's field alone (as a
    /// packet's), from one evaluation of its gradient tree (counted as [`GRADIENT_EVALS`]).
    pub(super) fn normal(&mut self, p: Vec3, dir: Vec3, who: Local) -> Vec3 {
        self.stats.evals += GRADIENT_EVALS;
        let g = self.ctx.field.gradient(V3::new(p.x, p.y, p.z), who).g;
        let n = Vec3::new(g.x, g.y, g.z).normalize_or_zero();
        if n == Vec3::ZERO || !n.is_finite() {
            -dir
        } else {
            n
        }
    }

    /// `(shadow, ao)` of one hit point of object `who` (on the lanes of a four-lane packet, the
    /// other three idle): 1 and 1 without those effects and for emissive objects.
    pub(super) fn light_point(&mut self, who: Local, p: Vec3, n: Vec3, t: f32) -> (f32, f32) {
        if self.ctx.light.is_none() || self.ctx.field.objects[who as usize].material.emissive > 0.0
        {
            return (super::light::CLEAR, 1.0);
        }
        use crate::primitive::f32x4;
        use crate::render::lanes::Packet;
        let v = |a: Vec3| V3::new(f32x4::splat(a.x), f32x4::splat(a.y), f32x4::splat(a.z));
        let first = f32x4::from_bitmask(1);
        let (s, a) = self.light_lanes(v(p), v(n), f32x4::splat(t), first, [who; super::MAX_LANES]);
        (s.lanes()[0], a.lanes()[0])
    }

    /// The hit of traced pixel `i` (tile index), `None` for a miss.
    #[inline(always)]
    fn traced(&self, i: usize) -> Option<Hit> {
        let g = &*self.gb;
        debug_assert!(g.done.get(i), "pixel {i} was traced");
        (g.who[i] != NO_HIT).then(|| Hit {
            t: g.t[i],
            who: g.who[i],
            point: g.point[i],
            normal: g.normal[i],
            color: g.color[i],
            light: g.light[i],
        })
    }

    /// The cached result of pixel `i` (tile index), if it was resolved.
    #[inline]
    fn cached(&self, i: usize) -> Option<Option<Hit>> {
        self.gb.done.get(i).then(|| self.traced(i))
    }

    /// Trace pixel `(x, y)` from its span (or return its cached result) and store it.
    pub(super) fn pixel(&mut self, x: u32, y: u32, span: &Span) -> Option<Hit> {
        let i = self.gb.index(x - self.x0, y - self.y0);
        if let Some(hit) = self.cached(i) {
            return hit;
        }
        let dir = self.ctx.view.pixel_dir(x, y);
        let list = &span.list;
        let start = span.start(V3::new(dir.x, dir.y, dir.z));
        let (hit, steps) = self.trace(dir, start, list, span.t_far);
        self.stats.steps += steps as u64;
        self.stats.traced += 1;
        let hit = hit.map(|(t, _, who)| {
            let normal = self.normal(dir * t, dir, who);
            let light = self.light_point(who, dir * t, normal, t);
            Hit {
                t,
                who,
                point: dir * t,
                normal,
                color: self.ctx.shader.surface(who, normal, t, light.0, light.1),
                light,
            }
        });
        let rgba = hit.map_or(self.sky, |h| pack(h.color));
        let surface = || {
            hit.map_or(
                (
                    Vec3::ZERO,
                    Vec3::ZERO,
                    Vec3::ZERO,
                    (super::light::CLEAR, 1.0),
                ),
                |h| (h.point, h.normal, h.color, h.light),
            )
        };
        let at = hit.map(|h| (h.t, h.who));
        let rec = Recorder::new(self.ctx, self.sky, span);
        rec.record(&mut self.gb.columns(), i, at, rgba, steps, surface);
        hit
    }
}
