//! Marching one tile into its G-buffer: per-pixel sphere tracing, over-relaxed tracing, recursive quad
//! cone marching and interpolated patches.
//!
//! **Cone step.** A quad's pixel rays all lie in a cone around its centre ray `r` of half-angle `α`
//! (`s = tan α`, from the corner pixels). With `d = f(t r)` and cone radius `t s`, if `d > t s` the ball
//! of radius `d` contains the cone between `t` and `t + Δt`, `Δt = (d − t s) / (1 + s)` (the far edge is
//! at distance ≤ `Δt + (t + Δt) s = d`). When `d` falls below `(1 + split) t s + ε`, the quad splits in four
//! and each child continues from the parent's `t` (its rays are inside the parent cone, so the segment
//! before `t` is empty for them too).
//!
//! **Packets.** A quad of at most 4x4 pixels marches as a quad, then (unless it becomes a patch) its
//! pixels are traced together as one packet of SIMD lanes, each ray with its own sphere-tracing step
//! (one [`Field::scan`] per step for all of them), over-relaxed where the field falls slowly along
//! it (see **Relaxation**); quads of at most 2x2 pixels skip the quad march,
//! and so do `cone`'s 4x4 quads: an 8x8 quad that must split traces its four quarters as packets
//! from its own distance (seed demo 0.96x time for 2.10 → 2.37 evaluations per pixel, before the
//! starts below brought them to 2.17). A packet
//! uses the narrowest of four ([`f32x4`]), eight ([`f32x8`]) and sixteen ([`f32x16`]) lanes that
//! holds its rays, and keeps it to the end: each step evaluates only the halves (and quarters) of
//! the lanes that still hold an active ray ([`Packet::scan_active`]). Moving the last active rays
//! into narrower lanes instead cost more than it saved (seed demo `cone-lerp` 0.94x frame time
//! without it, for 0.56 → 0.65 evaluations per pixel; `cone` 0.96x; `proc:1` 0.96–0.98x). A 4x4
//! quad keeps its pixels in their lanes (its resolved ones, a failed patch's corner and centre,
//! ride along idle) so it is stored a row at a time (seed demo `cone-lerp` 0.977x instructions,
//! with the normals below). Its normals take three more evaluations of the object each ray hit,
//! in as few lanes as hold that object's hits, or in place where the gaps between them hold no
//! other object's hits. Patch corners are traced the same way. Every lane evaluated counts as an
//! evaluation, spare, idle and finished ones too.
//!
//! **Starts.** The last sample of a quad's march, `d` at `t`, leaves a ball around that point with
//! no point within the hit epsilon of a surface (radius `d` less the epsilon). A pixel ray of the
//! quad (or of its children) that is inside the ball at `t` starts where it leaves the ball instead
//! of at `t`: one step fewer for most packet and corner rays (seed demo: `cone` 2.37 → 2.17 and
//! `cone-lerp` 0.75 → 0.70 evaluations per pixel, and closer to `sphere`: 48.0 → 49.5 dB and
//! 48.2 → 49.0 dB).
//!
//! **Relaxation.** A packet ray that approaches a surface at a grazing angle (the field fell by
//! less than a fifth, or two fifths, of its last step) steps 1.6 (1.35) times its distance instead
//! of once: on a plane at that angle consecutive balls still overlap, and a step is kept only where
//! they do; otherwise the ray falls back to the end of the last ball, so every segment it passes is
//! covered by empty balls as in plain sphere tracing (Keinert et al. 2014). Rays grazing the seed
//! demo's tunnel walls take far fewer steps: `cone-lerp` 0.578 → 0.494 evaluations per pixel,
//! 0.96–0.98x frame time, `cone` 2.05 → 1.89 (0.98x); `proc:1` 0.88 → 0.84 and 5.00 → 4.96
//! (1.00x). Hits land elsewhere in the epsilon band: 50.2 → 48.8 dB (`cone`) and 49.3 → 48.1 dB
//! (`cone-lerp`) against `sphere`. A fixed ω = 1.6 costs more steps on surfaces met head-on (the
//! fallback), and a rate-proportional ω (a division per step) cost more time than it saved.
//! A packet's first step already measures reaches where the quad march that produced its span
//! grazed by the same test (its field fell by less than two fifths of its last step): seed demo
//! `cone-lerp` 37.93M → 36.92M instructions per frame, `cone` 93.27M → 91.21M; reaching from
//! every packet's first step saved more there (36.49M) but cost `cone` +3.4 % and the city block
//! +1.4 %.
//!
//! **Per-pixel relaxation** (`relaxed`). A ray steps `ω = 1 + relax_omega` times its distance
//! only where the field fell by at most `(2 − ω) / ω` of its last step (on a plane met at that
//! rate the two balls still overlap; 0.25 at the default ω = 1.6), and plainly elsewhere, also on
//! its first step. A step is kept only where its ball overlaps the last one; otherwise the ray
//! falls back to the end of the last ball, and remembers the overshot sample's ball (empty too):
//! the first plain ball that meets it carries the ray to that ball's far end. Objects are dropped
//! as the ray passes them, behind the point a fallback could return to. Over-relaxing every step
//! instead overshot wherever a ray meets a face at a steep angle from far inside its object's box,
//! paying the fallback's evaluation at nearly every step: the seed solid turned by
//! `rotate_x(-48.7).rotate_z(-34.1)` took 10.11 evaluations per pixel against `sphere`'s 7.24
//! (3.27 fallbacks per pixel for 0.68 kept relaxed steps, 2.54 of its 2.87 extra steps per pixel
//! on the faces' pixels), and every shipped level but the seed demo cost more than `sphere`
//! (city block 8.22 against 6.84, `proc:1` 6.55 against 5.89). Now 7.12 on the turned solid,
//! seed demo 2.95 → 2.67 (`sphere` 2.95), city block 6.78 (6.84), stress plaza 7.39 → 5.99
//! (6.44), colonnade 27.13 → 21.53 (25.24), `proc:1` 5.83 (5.89); against `sphere` 41.8 → 47.8 dB
//! on the turned solid, 50.5 → 49.3, 33.1 → 41.4, 44.9 → 49.3, 42.1 → 42.3 and 41.4 → 53.2 dB.
//! Measured before objects were dropped: without the overshot ball the city block took 6.88
//! (more than `sphere`); a rate-proportional ω (0.9 · `2 / (1 + rate)`, capped at ω) saved more
//! evaluations (turned solid 6.43) but lost accuracy (41.6 dB there, city block 35.6 dB); giving
//! up relaxation for the rest of a ray after its first fallback (Keinert et al.'s rule) saved
//! fewer (colonnade 22.48 instead of 21.54).
//!
//! **Reach.** Where a packet ray grazes a surface (its field fell by less than two fifths of its
//! last step), its next samples also measure the field's [reach](crate::reach): how far along the
//! ray the field provably stays above (just under) the hit epsilon, from directional bounds of
//! planes, infinite cylinders and box slabs combined through the CSG tree. The ray steps by the
//! reach or its distance, whichever is longer; a reach is not over-relaxed (it is already as
//! long as the bounds allow). A reach certifies forward only (a sphere's or a cylinder's is where
//! the ray first meets its grown surface ahead), so the overlap test above takes the landing
//! sample's ball backward, whatever its reach ahead. Elsewhere the field's distance alone is
//! cheaper (a reach costs a reciprocal per bound). A quad's march always steps by its cone's reach, which is the ball step `(d − r) /
//! (1 + s)` where no directional bound helps. Rays along the seed demo's tunnels land on the wall
//! instead of creeping toward it: seed demo `cone-lerp` 0.494 → 0.387 evaluations per pixel, `cone`
//! 1.888 → 1.682, against `sphere` 48.1 → 48.4 dB and 48.8 → 48.3 dB; `proc:1` `cone` 4.99 → 4.94.
//!
//! **Ray ranges.** Every object's field is at least the signed distance to its box, so a ray can
//! only hit where it comes within its hit epsilon of one of its list's boxes. Before a ray (or a
//! packet's rays, one per lane) takes a step, it is clipped against them: it starts where it first
//! meets one and misses once past the last ([`Marcher::clip`]). Rays just past a silhouette that
//! would have grazed it for dozens of steps take none (seed demo `cone-lerp` 0.645 → 0.578
//! evaluations per pixel, 0.97x frame time; `proc:1` `cone` 7.36 → 5.00, 0.80x), and rays that stopped
//! at the step limit there no longer show as hits (`sphere` against the seed demo's reference: 32
//! → 8 silhouette pixels differ).
//!
//! **Culling.** Each child keeps only the objects whose grown box its cone meets within `[t, t_far]`, and
//! tightens `t_far` (beyond it no ray of the quad can hit anything). An occlusion probe just past where a
//! quad stopped tightens `t_far` further when every ray of the quad is inside solid there.
//!
//! **Patches** (`cone-lerp`). A quad of at most `patch_max` pixels a side that must split traces four
//! corner pixels (and its centre, from 4x4 up); if they hit the same object, their normals agree within
//! `patch_normal_dot` and their hit points lie on one plane (a step or a thin object in front would break
//! it), the patch's colours are interpolated bilinearly from the lit corners (as the seed demo does) and
//! its depths intersect each pixel ray with that plane. Otherwise it splits as usual; traced results are
//! cached per pixel so the children reuse them. The corners are the quad's own top-left pixel and the
//! top-left pixels of its right, lower and diagonal neighbours: every quad's cone also holds that
//! one-pixel *apron*, so those traces are valid, and neighbouring patches share them (about one new
//! corner per patch instead of four). The corners and centres of a quad's patch-sized children are
//! traced together as one packet before the children run, and a child whose tests then pass is
//! interpolated without a list or a march of its own; one of at most 4x4 whose tests fail traces its
//! pixels as one packet from the parent's span, without a march of its own either, unless all its
//! corners missed: a quad whose corners all miss is most often sky beside a silhouette, so it (and
//! the children of a larger one) narrows its list and marches as a cone, which most often passes
//! the silhouette and proves every ray a miss (seed demo `cone-lerp` 41.83M → 40.91M instructions
//! per frame, 0.94x frame time; 1330 of its 3072 failed 4x4 patches per frame had no corner hit).
//!
//! **Proved patches** (`cone-lerp`). A quad larger than `patch_max`, up to `proved_patch_max` (a
//! whole tile by default), traces only its four corners. If they hit one flat face (normals within
//! 0.8°, points on one plane) and the objects' [outlines](crate::outline) show that, inside the box
//! around the quad's cone from where its march stopped to just past the farthest corner, the hit
//! object is one convex solid and every other object of its list is absent, then every pixel ray
//! of the quad sees that face: it lies between the corner rays, so it meets the convex hull of the
//! corner hits, which is on the face; the face's plane supports the convex solid, and the cone is
//! empty before its start. The patch is then one colour (four equal corner colours fill it), its
//! depths are interpolated perspective-correctly from the corners' (`|D| / t` is affine on a
//! plane), and under fog, where interpolating the colour would be off by half a level at the
//! patch's centre or edge midpoints, each pixel is fogged at its own depth. Seed demo `cone-lerp`
//! 0.387 → 0.344 evaluations per pixel, 0.88–0.95x frame time; `proc:1` 0.828 → 0.661, 0.89x
//! (1 thread; measured while depths still came from the plane of the mean normal, which the
//! grazing-plane tests rejected) with the per-pixel fog, against 1.00x when fog had to be
//! interpolated within a level to allow a patch.
//!
//! **Modules.** This module holds the frame's inputs ([`FrameCtx`]: the candidates of a group of
//! tiles and the march of one tile), the per-tile state ([`Marcher`]) and the constants the paths
//! share; [`gbuffer`] the tile's results and how traces record them, [`cone`] the quad recursion
//! and its object lists, [`ray`] single-ray tracing (`sphere`, `relaxed`), [`packet`] packets of
//! rays on SIMD lanes, and [`patch`] interpolated and proved patches.
//!
//! [`f32x4`]: crate::primitive::f32x4
//! [`f32x8`]: crate::primitive::f32x8
//! [`f32x16`]: crate::primitive::f32x16
//! [`Packet::scan_active`]: crate::render::lanes::Packet::scan_active

mod cone;
mod gbuffer;
pub mod light;
mod packet;
mod patch;
mod ray;
pub mod resample;

pub use gbuffer::GBuffer;

use super::lanes::MAX_LANES;
use super::shade::{pack, Shader};
use super::{Method, Quality, TileStats};
use crate::camera::View;
use crate::field::{Field, Local};
use cone::{Lists, Quad, Span};
use glam::Vec3;
use wide::i32x8;

/// Lane (or row, or column) indices `0..16` as floats, and `0..8` as integers.
const IOTA: [f32; MAX_LANES] = [
    0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
];
const IOTA8: i32x8 = i32x8::new([0, 1, 2, 3, 4, 5, 6, 7]);

/// Extra steps at most, and the fraction of the epsilon they aim for, when refining a hit.
/// (Packets take exactly this one, for all their hits at once after their march.)
const REFINE_STEPS: u32 = 1;
const _: () = assert!(REFINE_STEPS == 1, "packets refine with one sample");
const REFINE_TOLERANCE: f32 = 0.1;

/// Over-relaxation of packet rays: where the field fell by less than `RELAX[k].0` of the last step,
/// the next step is `RELAX[k].1` times the distance (else plain). On a plane approached at that rate
/// consecutive balls overlap for steps up to `2 / (1 + rate)` times the distance (1.67 and 1.43
/// here), so the certification below rarely fails.
const RELAX: [(f32, f32); 2] = [(0.2, 1.6), (0.4, 1.35)];

/// Packet rays reach as far as the field provably stays above this fraction of the hit epsilon.
const REACH_MARGIN: f32 = 0.999;

/// Quads of at most this many pixels pass their object list to their children unchanged.
const NARROW_MIN_PIXELS: u32 = 4;

/// Object slot of a pixel that hit nothing.
pub const NO_HIT: Local = Local::MAX;

/// Evaluations a normal is counted as: one forward-mode gradient evaluation counts as four (a
/// value and three partial derivatives).
const GRADIENT_EVALS: u64 = 4;

/// Frame-wide inputs of marching.
pub struct FrameCtx<'a> {
    pub field: &'a Field,
    pub shader: &'a Shader<'a>,
    pub view: View,
    pub quality: Quality,
    pub method: Method,
    /// Does the frame keep depth and object ids? Without them, interpolated pixels skip their
    /// per-pixel depth (a square root and a division each) and object id.
    pub aux: bool,
    /// Does a debug view read the per-pixel counters (steps, objects, interpolated)?
    pub counters: bool,
    /// Shadows and occlusion, if the frame draws either.
    pub light: Option<light::Light<'a>>,
}

/// The objects a group of tiles can see (narrowed once from the whole field for the group's
/// cone, so each tile narrows from this short list rather than from every visible object).
pub struct Candidates {
    list: Vec<Local>,
    exits: Vec<f32>,
    t: f32,
    t_far: f32,
}

/// The mutable state of marching one tile.
struct Marcher<'a, 'g> {
    ctx: &'a FrameCtx<'a>,
    gb: &'g mut GBuffer,
    x0: u32,
    y0: u32,
    lists: Lists,
    /// What a miss shows, packed.
    sky: u32,
    stats: TileStats,
}

impl Marcher<'_, '_> {
    /// Find the occluders of the hits of `quad` (marched from `span`), if the frame draws
    /// shadows or occlusion.
    fn prepare_light(&mut self, quad: &Quad, span: &Span) {
        let Some(light) = &self.ctx.light else {
            return;
        };
        // Hits are on the quad's objects, inside its cone between its span's ends.
        let q = &self.ctx.quality;
        let s = cone::hit_slope(quad.s, self.ctx.view.pixel_size, q.eps_scale);
        let near = span.t / (1.0 + quad.s * quad.s).sqrt();
        let cone = patch::cone_box(quad.dir, s, q.eps_min, near, span.t_far.min(q.max_distance));
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for &i in &self.lists.arena[span.list.clone()] {
            let b = &self.ctx.field.culling[i as usize];
            (lo, hi) = (lo.min(b.lo), hi.max(b.hi));
        }
        let hits = (lo.max(cone.lo), hi.min(cone.hi));
        light.occluders(hits, &mut self.gb.occluders);
        self.gb.region_occluders.query = None;
    }
}

impl FrameCtx<'_> {
    /// Pixels every quad's cone reaches beyond its right and bottom edges: one for `cone-lerp`, whose
    /// patches interpolate from their own top-left pixel to the top-left pixels of the neighbours
    /// (so neighbouring patches share their corner traces), none otherwise.
    fn apron(&self) -> u32 {
        (self.method == Method::ConeLerp && self.quality.patch_max >= 2) as u32
    }

    /// Does `quad` try to be an interpolated patch (`cone-lerp`, at least 2 and at most `patch_max`
    /// pixels a side)?
    fn patch_sized(&self, quad: &Quad) -> bool {
        self.method == Method::ConeLerp
            && quad.w.min(quad.h) >= 2
            && quad.w.max(quad.h) <= self.quality.patch_max
    }

    /// Does `quad` try to be a proved patch (`cone-lerp` with patches, larger than `patch_max` and
    /// at most `proved_patch_max` pixels a side)?
    fn provable(&self, quad: &Quad) -> bool {
        let q = &self.quality;
        self.method == Method::ConeLerp
            && q.patch_max >= 2
            && quad.w.min(quad.h) >= 2
            && quad.w.max(quad.h) > q.patch_max
            && quad.w.max(quad.h) <= q.proved_patch_max
    }

    /// The objects the pixels `x0..x0+w, y0..y0+h` can see: narrowed from `within`, the
    /// candidates of a region holding those pixels, or else from every object of the field.
    pub fn candidates(
        &self,
        (x0, y0, w, h): (u32, u32, u32, u32),
        within: Option<&Candidates>,
    ) -> Candidates {
        let mut lists = Lists::default();
        let parent = match within {
            Some(c) => {
                lists.arena.extend_from_slice(&c.list);
                lists.exits.extend_from_slice(&c.exits);
                (c.t, c.t_far)
            }
            None => {
                lists.arena.extend(0..self.field.objects.len() as Local);
                lists.exits.resize(lists.arena.len(), f32::INFINITY);
                (0.0, self.quality.max_distance)
            }
        };
        let all = Span {
            t: parent.0,
            list: 0..lists.arena.len(),
            t_far: parent.1,
            steps: 0,
            ball: (Vec3::ZERO, 0.0),
            graze: false,
            beside: false,
        };
        // (Narrowed again for each tile before any march: no need for exit order yet.)
        let span = lists.narrow(
            self,
            &all,
            &Quad::new(&self.view, x0, y0, w, h, self.apron()),
            false,
        );
        Candidates {
            list: lists.arena[span.list.clone()].to_vec(),
            exits: lists.exits[span.list].to_vec(),
            t: span.t,
            t_far: span.t_far,
        }
    }

    /// March the tile at `(x0, y0)` of `w × h` pixels, inside a group whose `candidates` are
    /// given, into `gb`.
    pub fn march_tile(
        &self,
        x0: u32,
        y0: u32,
        w: u32,
        h: u32,
        candidates: &Candidates,
        gb: &mut GBuffer,
    ) -> TileStats {
        gb.reset();
        let mut m = Marcher {
            ctx: self,
            gb,
            x0,
            y0,
            lists: Lists::default(),
            sky: pack(self.shader.sky),
            stats: TileStats::default(),
        };
        let tile = Quad::new(&self.view, x0, y0, w, h, self.apron());
        let group = m.lists.start(candidates);
        let span = m.lists.narrow(self, &group, &tile, true);
        if !self.counters && (span.list.is_empty() || span.t > span.t_far) {
            // Every ray misses (no debug view counts them): the tile is all sky.
            m.gb.sky_only = true;
            return m.stats;
        }
        m.prepare_light(&tile, &span);
        match self.method {
            Method::Sphere | Method::Relaxed => {
                for y in y0..y0 + h {
                    for x in x0..x0 + w {
                        m.pixel(x, y, &span);
                    }
                }
            }
            Method::Cone | Method::ConeLerp => m.quad(tile, span),
        }
        debug_assert!(
            (0..h).all(|y| (0..w).all(|x| m.gb.done.get(m.gb.index(x, y)))),
            "every pixel of a tile is resolved"
        );
        m.stats
    }
}
