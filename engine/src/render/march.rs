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

use super::packet::{Packet, MAX_LANES};
use super::shade::{pack, pack_lanes, Shader};
use super::{Frame, Method, Quality, TileStats};
use crate::bounds::{Aabb, Aabb32, CullCone};
use crate::camera::View;
use crate::field::{Field, Local};
use crate::outline::Solid;
use crate::primitive::{f32x16, f32x4, f32x8, Lane, V3};
use crate::reach::Ray;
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

/// A tile's per-pixel results, indexed `y * side + x` in tile coordinates. `t`, `rgba` and `object`
/// hold every pixel's final values (so writing the tile out is three row copies); `who`, `point`,
/// `normal` and `color` are the traced pixels' results, cached for the quads that reuse them (the
/// patch tests read their hit points rather than recomputing each pixel's direction: 0.96x
/// `cone-lerp` frame time).
pub struct GBuffer {
    side: usize,
    pub t: Vec<f32>,
    /// Final colour, RGBA8 packed little-endian.
    pub rgba: Vec<u32>,
    /// Scene index of the object hit, [`Frame::MISS`](super::Frame::MISS) for a miss.
    pub object: Vec<u32>,
    who: Vec<Local>,
    point: Vec<Vec3>,
    normal: Vec<Vec3>,
    color: Vec<Vec3>,
    pub steps: Vec<u16>,
    pub interpolated: Vec<bool>,
    /// Objects still considered when the pixel was resolved.
    pub objects: Vec<u16>,
    done: Flags,
    /// The whole tile shows the background (its cone meets no object) and nothing above was
    /// written: the tile is written out as sky without reading the buffers.
    pub sky_only: bool,
}

/// One flag per pixel of a tile, as bits (marking a patch's row resolved is one or two word writes).
struct Flags(Vec<u64>);

impl Flags {
    fn new(n: usize) -> Flags {
        Flags(vec![0; n.div_ceil(64)])
    }

    #[inline(always)]
    fn get(&self, i: usize) -> bool {
        self.0[i >> 6] >> (i & 63) & 1 != 0
    }

    #[inline(always)]
    fn set(&mut self, i: usize) {
        self.0[i >> 6] |= 1 << (i & 63);
    }

    /// The flags `i..i + n` as the low `n` bits (`n` at most 64).
    #[inline]
    fn run(&self, i: usize, n: usize) -> u64 {
        let (word, bit) = (i >> 6, i & 63);
        let ones = if n == 64 { !0 } else { (1u64 << n) - 1 };
        let lo = self.0[word] >> bit;
        // The bits past this word (when the run crosses into the next).
        let hi = if bit + n > 64 {
            self.0[word + 1] << (64 - bit)
        } else {
            0
        };
        (lo | hi) & ones
    }

    /// Set the flags `i..i + n`.
    #[inline]
    fn set_run(&mut self, mut i: usize, mut n: usize) {
        while n > 0 {
            let (word, bit) = (i >> 6, i & 63);
            let take = n.min(64 - bit);
            let ones = if take == 64 { !0 } else { (1u64 << take) - 1 };
            self.0[word] |= ones << bit;
            (i, n) = (i + take, n - take);
        }
    }

    fn clear(&mut self) {
        self.0.fill(0);
    }
}

impl GBuffer {
    /// A G-buffer for tiles of up to `side` pixels a side, plus the one-pixel apron of patches.
    pub fn new(side: usize) -> GBuffer {
        let side = side + 1;
        let n = side * side;
        GBuffer {
            side,
            t: vec![f32::INFINITY; n],
            rgba: vec![0; n],
            object: vec![super::Frame::MISS; n],
            who: vec![NO_HIT; n],
            point: vec![Vec3::ZERO; n],
            normal: vec![Vec3::ZERO; n],
            color: vec![Vec3::ZERO; n],
            steps: vec![0; n],
            interpolated: vec![false; n],
            objects: vec![0; n],
            done: Flags::new(n),
            sky_only: false,
        }
    }

    /// Was it made for tiles of `side` pixels a side?
    pub fn fits(&self, side: usize) -> bool {
        self.side == side + 1
    }

    #[inline]
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.side + x as usize
    }

    /// The per-pixel arrays a trace records into, borrowed once (so a loop over a packet's pixels
    /// keeps their addresses in registers instead of reloading them per pixel).
    ///
    /// Every array is cut to one length, so one bounds check on a pixel's index serves them all.
    fn columns(&mut self) -> Columns<'_> {
        let n = self.t.len();
        Columns {
            t: &mut self.t[..n],
            who: &mut self.who[..n],
            rgba: &mut self.rgba[..n],
            object: &mut self.object[..n],
            point: &mut self.point[..n],
            normal: &mut self.normal[..n],
            color: &mut self.color[..n],
            steps: &mut self.steps[..n],
            objects: &mut self.objects[..n],
            done: &mut self.done,
        }
    }

    /// Every pixel unresolved. (The per-pixel results are not cleared: every pixel of a tile is
    /// written exactly once, by a trace, a miss fill or a patch, before the tile is written out.)
    fn reset(&mut self) {
        self.done.clear();
        self.interpolated.fill(false);
        self.sky_only = false;
    }
}

/// A [`GBuffer`]'s arrays that traces record into (see [`GBuffer::columns`]).
struct Columns<'g> {
    t: &'g mut [f32],
    who: &'g mut [Local],
    rgba: &'g mut [u32],
    object: &'g mut [u32],
    point: &'g mut [Vec3],
    normal: &'g mut [Vec3],
    color: &'g mut [Vec3],
    steps: &'g mut [u16],
    objects: &'g mut [u16],
    done: &'g mut Flags,
}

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
}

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

/// `row.fill(v)`, with the quads' usual widths spelt out (a fill of unknown length is a loop with
/// a remainder; these are a few vector stores).
#[inline(always)]
fn fill<T: Copy>(row: &mut [T], v: T) {
    match row.len() {
        4 => row.copy_from_slice(&[v; 4]),
        8 => row.copy_from_slice(&[v; 8]),
        16 => row.copy_from_slice(&[v; 16]),
        32 => row.copy_from_slice(&[v; 32]),
        _ => row.fill(v),
    }
}

/// Bilinear colours of a patch of `w × h` pixels whose top-left is `rgba[i0]` (rows `stride` apart)
/// from its corner colours `fixed` (top-left, top-right, bottom-left, bottom-right; 16.16 fixed
/// point of 0..=255 per channel) at relative positions `column · inv_w`, `row · inv_h`, packed as
/// opaque RGBA8. Each row's left end and step are found in floating point, eight rows at a time
/// (no integer division per row); along the row the colour is integer multiply-adds and packing is
/// shifts, eight columns at a time, with no float-to-byte conversion per pixel.
#[allow(clippy::too_many_arguments)]
fn lerp_rows(
    rgba: &mut [u32],
    i0: usize,
    stride: usize,
    w: usize,
    h: usize,
    fixed: [Vec3; 4],
    inv_w: f32,
    inv_h: f32,
) {
    let s = f32x8::splat;
    for y0 in (0..h).step_by(8) {
        let v = (<f32x8 as Packet>::load(&IOTA) + s(y0 as f32)) * s(inv_h);
        // Per channel, the rows' left ends and steps.
        let (mut c0, mut dc) = ([[0i32; 8]; 3], [[0i32; 8]; 3]);
        for ch in 0..3 {
            let (f0, f1, f2, f3) = (fixed[0][ch], fixed[1][ch], fixed[2][ch], fixed[3][ch]);
            let cl = s(f0) + s(f2 - f0) * v;
            let cr = s(f1) + s(f3 - f1) * v;
            c0[ch] = cl.fast_trunc_int().to_array();
            dc[ch] = ((cr - cl) * s(inv_w)).fast_trunc_int().to_array();
        }
        for y in 0..(h - y0).min(8) {
            let start = i0 + (y0 + y) * stride;
            let k = |ch: usize| (i32x8::splat(c0[ch][y]), i32x8::splat(dc[ch][y]));
            let ((r0, dr), (g0, dg), (b0, db)) = (k(0), k(1), k(2));
            for (j, out) in rgba[start..start + w].chunks_mut(8).enumerate() {
                let k = IOTA8 + i32x8::splat(8 * j as i32);
                let (r, g, b) = (r0 + dr * k, g0 + dg * k, b0 + db * k);
                let px = (r >> 16) | (g >> 16) << 8 | (b >> 16) << 16 | i32x8::splat(-0x0100_0000);
                let px: [u32; 8] = bytemuck::cast(px);
                match <&mut [u32; 8]>::try_from(&mut *out) {
                    // A whole vector store (a slice copy would call `memcpy` per row).
                    Ok(whole) => *whole = px,
                    Err(_) => {
                        for (o, p) in out.iter_mut().zip(px) {
                            *o = p;
                        }
                    }
                }
            }
        }
    }
}

/// Bilinear interpolation of corner values `a` (top-left, top-right, bottom-left, bottom-right)
/// at `(u, v)` in the unit square.
#[inline]
fn bilerp(a: &[f32; 4], u: f32, v: f32) -> f32 {
    (a[0] * (1.0 - u) + a[1] * u) * (1.0 - v) + (a[2] * (1.0 - u) + a[3] * u) * v
}

/// Shade the pixels `rgba` of one row of a flat face as traced pixels would be: the ray of pixel
/// `k` is `d0 + k·dx` (unnormalised) and its depth `|d0 + k·dx| / (g0 + k·dg)` (see
/// [`Marcher::fill_patch`]), clamped to `range`; its colour is the face's lit colour `lit` seen
/// through the fog at that depth. Eight pixels at a time.
fn fog_plane_row(
    shader: &Shader,
    rgba: &mut [u32],
    (d0, dx): (Vec3, Vec3),
    (g0, dg): (f32, f32),
    lit: Vec3,
    (near, far): (f32, f32),
) {
    let s = f32x8::splat;
    let (q0, q1, q2) = (d0.length_squared(), 2.0 * d0.dot(dx), dx.length_squared());
    let lit = V3::new(s(lit.x), s(lit.y), s(lit.z));
    for (j, out) in rgba.chunks_mut(8).enumerate() {
        let k = <f32x8 as Packet>::load(&IOTA) + s(8.0 * j as f32);
        let len = (s(q0) + k * (s(q1) + k * s(q2))).sqrt();
        let t = (len / (s(g0) + s(dg) * k)).max(s(near)).min(s(far));
        let px = pack_lanes(shader.fogged_lanes(lit, t));
        out.copy_from_slice(&px[..out.len()]);
    }
}

/// Evaluations a normal is counted as: one forward-mode gradient evaluation counts as four (a
/// value and three partial derivatives).
const GRADIENT_EVALS: u64 = 4;

/// Slope of the cone that also holds every pixel ray's hit band: a pixel ray at axis distance `t` is
/// at most `t·√(1 + s²)` from the camera, where its epsilon is at most that times
/// `pixel_size · eps_scale` (plus `eps_min`, added separately).
#[inline]
fn hit_slope(s: f32, pixel_size: f32, eps_scale: f32) -> f32 {
    s + pixel_size * eps_scale * (1.0 + s * s).sqrt()
}

/// What tracing one ray found: hit distance, field value there and object, or `None` for a miss.
type Traced = Option<(f32, f32, Local)>;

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
struct Hit {
    t: f32,
    who: Local,
    /// The hit point, camera-relative (the unit pixel direction times `t`).
    point: Vec3,
    normal: Vec3,
    color: Vec3,
}

/// The traced corners of a patch that passed its tests: pixels and tile indices, the object hit,
/// the first corner's normal and the mean one, the first hit point, the hit distances and the
/// farthest of them, and the tolerance of the plane test.
struct Corners {
    corners: [(u32, u32); 4],
    at: [usize; 4],
    who: Local,
    n0: Vec3,
    n: Vec3,
    p0: Vec3,
    ts: [f32; 4],
    t_max: f32,
    tol: f32,
}

/// The box around the cone of unit axis `dir` and radius `a·s + pad` at `a` along it, for `a` in
/// `[near, far]` (the box of its two end discs).
fn cone_box(dir: Vec3, s: f32, pad: f32, near: f32, far: f32) -> Aabb32 {
    // A disc of radius ρ around `c`, perpendicular to `dir`, reaches `ρ·√(1 − dir_i²)` along axis i.
    let spread = (Vec3::ONE - dir * dir)
        .max(Vec3::ZERO)
        .to_array()
        .map(f32::sqrt);
    let spread = Vec3::from_array(spread);
    let disc = |a: f32| {
        let r = spread * (a * s + pad);
        (dir * a - r, dir * a + r)
    };
    let ((l0, h0), (l1, h1)) = (disc(near), disc(far));
    Aabb32 {
        lo: l0.min(l1),
        hi: h0.max(h1),
    }
}

/// Proved patches' corner normals agree to this dot product (about 0.8°) and their hit points lie
/// on one plane within twice the hit epsilon plus this fraction of the diagonal: one flat face.
const PROVED_NORMAL_DOT: f32 = 0.9999;
const PROVED_SLACK: f32 = 1e-3;

/// How traced pixels are recorded in a tile's G-buffer, with the frame's switches read once per
/// packet (or pixel) rather than per pixel. With packets looking up each object's material once
/// rather than per pixel, seed demo `cone` measured 0.95x frame time (one series, 2 threads).
#[derive(Clone, Copy)]
struct Recorder<'a> {
    field: &'a Field,
    /// Only patches (`cone-lerp`) read a traced pixel's point, normal and colour back.
    lerp: bool,
    aux: bool,
    counters: bool,
    /// What a miss shows, packed.
    sky: u32,
    /// The span's steps before its pixels' own, and its objects (for the debug views).
    span_steps: u32,
    objects: u16,
}

impl<'a> Recorder<'a> {
    fn new(ctx: &FrameCtx<'a>, sky: u32, span: &Span) -> Recorder<'a> {
        Recorder {
            field: ctx.field,
            lerp: ctx.method == Method::ConeLerp,
            aux: ctx.aux,
            counters: ctx.counters,
            sky,
            span_steps: span.steps,
            objects: span.list.len().min(u16::MAX as usize) as u16,
        }
    }

    /// Does [`Recorder::record`] store only a pixel's [values](Recorder::values) (an image-only
    /// frame, no debug counters, no read-back for patches)?
    #[inline(always)]
    fn plain(&self) -> bool {
        !(self.lerp || self.aux || self.counters)
    }

    /// A traced pixel's distance, object and colour (`rgba`), or a miss's: infinitely far, no
    /// object, the sky.
    #[inline(always)]
    fn values(&self, hit: Option<(f32, Local)>, rgba: u32) -> (f32, Local, u32) {
        match hit {
            Some((t, who)) => (t, who, rgba),
            None => (f32::INFINITY, NO_HIT, self.sky),
        }
    }

    /// Record pixel `i`'s trace: its hit distance and object (`rgba` is its colour; a miss shows
    /// the sky) and the steps it took. `surface` gives a hit's point, normal and colour, asked
    /// for only where patches will read them.
    #[inline(always)]
    fn record(
        &self,
        g: &mut Columns,
        i: usize,
        hit: Option<(f32, Local)>,
        rgba: u32,
        steps: u32,
        surface: impl FnOnce() -> (Vec3, Vec3, Vec3),
    ) {
        g.done.set(i);
        if self.counters {
            g.steps[i] = (self.span_steps + steps).min(u16::MAX as u32) as u16;
            g.objects[i] = self.objects;
        }
        (g.t[i], g.who[i], g.rgba[i]) = self.values(hit, rgba);
        let Some((_, who)) = hit else {
            if self.aux {
                g.object[i] = Frame::MISS;
            }
            return;
        };
        if self.lerp {
            (g.point[i], g.normal[i], g.color[i]) = surface();
        }
        if self.aux {
            g.object[i] = self.field.objects[who as usize].scene_id;
        }
    }
}

/// A screen rectangle of pixels with the cone around its rays.
#[derive(Clone, Copy)]
struct Quad {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
    /// Unit centre direction and cone slope (see [`View::quad_cone`]) of the rays of the quad and of
    /// its apron: `apron` more pixels to the right and below (patches interpolate toward them).
    dir: Vec3,
    s: f32,
    apron: u32,
}

impl Quad {
    fn new(view: &View, x0: u32, y0: u32, w: u32, h: u32, apron: u32) -> Quad {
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
    fn centre(&self) -> Option<(u32, u32)> {
        (self.w >= 4 && self.h >= 4).then(|| (self.x0 + self.w / 2, self.y0 + self.h / 2))
    }

    /// The pixels from the first corner to the last, across and down, of the quad grown by its
    /// apron (the span a patch's interpolation weights run over).
    #[inline]
    fn patch_extent(&self) -> (f32, f32) {
        (
            (self.w - 1 + self.apron) as f32,
            (self.h - 1 + self.apron) as f32,
        )
    }

    /// The corner pixels of the quad grown by its apron.
    fn corners(&self) -> [(u32, u32); 4] {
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
struct Span {
    t: f32,
    list: std::ops::Range<usize>,
    t_far: f32,
    steps: u32,
    /// A ball known to hold no point within the hit epsilon of a surface (centre, radius; radius 0
    /// for none): the last sample of the quad march that produced this span. A ray of the span
    /// whose point at `t` is inside it starts where it leaves it (see [`Span::start`]).
    ball: (Vec3, f32),
    /// The field fell by less than two fifths of the last step of the quad march that produced
    /// this span (the packets' own test, see **Reach**; inherited from the parent when the march
    /// took one step): its axis grazes a surface, and so most likely do its rays, whose first
    /// packet step then measures reaches too.
    graze: bool,
    /// The quad's parent was not a patch, and its patch corners all missed: it lies beside a
    /// silhouette (its children marched as cones, not tested as patches from its span).
    beside: bool,
}

impl Span {
    /// Where the ray along unit direction `dir` (one of this span's rays) starts: `t`, or where it
    /// leaves the empty ball if it is inside the ball at `t` (the ball is convex, so the whole
    /// segment between is in it). Written over lanes, one ray per lane.
    #[inline(always)]
    fn start<L: Lane>(&self, dir: V3<L>) -> L {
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
struct Lists {
    arena: Vec<Local>,
    /// For each arena entry, the ray distance beyond which its object can no longer be hit; each
    /// list is sorted by it, so objects a march has passed form a prefix it can drop.
    exits: Vec<f32>,
    /// Scratch for sorting a list while narrowing.
    sort: Vec<(f32, Local)>,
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
        m.lists.arena.extend_from_slice(&candidates.list);
        m.lists.exits.extend_from_slice(&candidates.exits);
        let group = Span {
            t: candidates.t,
            list: 0..m.lists.arena.len(),
            t_far: candidates.t_far,
            steps: 0,
            ball: (Vec3::ZERO, 0.0),
            graze: false,
            beside: false,
        };
        let span = m.lists.narrow(self, &group, &tile, true);
        if !self.counters && (span.list.is_empty() || span.t > span.t_far) {
            // Every ray misses (no debug view counts them): the tile is all sky.
            m.gb.sky_only = true;
            return m.stats;
        }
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

impl Lists {
    /// Drop from the front of `list` the objects whose exit distance is before `t`.
    #[inline]
    fn drop_passed(&self, list: &mut std::ops::Range<usize>, t: f32) {
        while list.start < list.end && self.exits[list.start] < t {
            list.start += 1;
        }
    }

    /// The span of `quad` inside `parent`: appends to the arena the parent's objects whose box the
    /// quad's cone meets beyond `parent.t`, and tightens the start and far distances (ray distances).
    /// With `sort`, the list is in exit order (as [`Lists::drop_passed`] needs); lists that are only
    /// narrowed again (regions' and groups') keep their parent's order.
    fn narrow(&mut self, ctx: &FrameCtx, parent: &Span, quad: &Quad, sort: bool) -> Span {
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
    #[inline]
    fn eps(&self, t: f32) -> f32 {
        let q = &self.ctx.quality;
        Lane::max(t * self.ctx.view.pixel_size * q.eps_scale, q.eps_min)
    }

    #[inline(always)]
    fn sample(&mut self, p: Vec3, list: &std::ops::Range<usize>) -> (f32, Local) {
        self.stats.evals += 1;
        self.ctx.field.nearest(p, &self.lists.arena[list.clone()])
    }

    /// The field at `p` and its reach along `ray`.
    #[inline(always)]
    fn sample_reach(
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
    fn clip<L: Lane>(&self, dir: V3<L>, t: L, t_far: f32, list: &std::ops::Range<usize>) -> (L, L) {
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
    fn trace(
        &mut self,
        dir: Vec3,
        t: f32,
        list: &std::ops::Range<usize>,
        t_far: f32,
    ) -> (Traced, u32) {
        let q = self.ctx.quality;
        let omega = if self.ctx.method == Method::Relaxed {
            1.0 + q.relax_omega
        } else {
            1.0
        };
        // The last safe sample (t, d): the sphere of radius d around it is empty.
        let mut safe: Option<(f32, f32)> = None;
        let mut steps = 0;
        let mut list = list.clone();
        let t_start = t;
        let (near, t_far) = self.clip(V3::new(dir.x, dir.y, dir.z), t, t_far, &list);
        let mut t = near;
        while steps < q.max_steps {
            if t > t_far {
                match safe {
                    // An over-relaxed step may jump past the far distance: retry from the safe step.
                    Some((ts, ds)) if omega > 1.0 && ts + ds <= t_far => {
                        t = ts + ds;
                        safe = None;
                        continue;
                    }
                    _ => return (None, steps),
                }
            }
            if omega == 1.0 {
                // (Over-relaxation may step back, so it keeps every object.)
                self.lists.drop_passed(&mut list, t);
            }
            let list = &list;
            let (d, who) = self.sample(dir * t, list);
            steps += 1;
            if let Some((ts, ds)) = safe {
                // Over-relaxed step overshot: the unbounding spheres do not overlap, or we landed inside.
                if omega > 1.0 && (d < 0.0 || d + ds < t - ts) {
                    t = ts + ds;
                    safe = None;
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
            safe = Some((t, d));
            t += omega * d;
        }
        (None, steps)
    }

    /// The normal at `p`, a hit on object `who`: the gradient of that object's field alone (as a
    /// packet's), from one evaluation of its gradient tree (counted as [`GRADIENT_EVALS`]).
    fn normal(&mut self, p: Vec3, dir: Vec3, who: Local) -> Vec3 {
        self.stats.evals += GRADIENT_EVALS;
        let g = self.ctx.field.gradient(V3::new(p.x, p.y, p.z), who).g;
        let n = Vec3::new(g.x, g.y, g.z).normalize_or_zero();
        if n == Vec3::ZERO || !n.is_finite() {
            -dir
        } else {
            n
        }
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
        })
    }

    /// The cached result of pixel `i` (tile index), if it was resolved.
    #[inline]
    fn cached(&self, i: usize) -> Option<Option<Hit>> {
        self.gb.done.get(i).then(|| self.traced(i))
    }

    /// Trace pixel `(x, y)` from its span (or return its cached result) and store it.
    fn pixel(&mut self, x: u32, y: u32, span: &Span) -> Option<Hit> {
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
            Hit {
                t,
                who,
                point: dir * t,
                normal,
                color: self.ctx.shader.surface(who, normal, t),
            }
        });
        let rgba = hit.map_or(self.sky, |h| pack(h.color));
        let surface = || hit.map_or(Default::default(), |h| (h.point, h.normal, h.color));
        let at = hit.map(|h| (h.t, h.who));
        let rec = Recorder::new(self.ctx, self.sky, span);
        rec.record(&mut self.gb.columns(), i, at, rgba, steps, surface);
        hit
    }

    /// Resolve the pixels `px` (at most [`MAX_LANES`]) from one span: cached ones are kept, the others
    /// traced together as one packet (one SIMD evaluation per step for all of them), or alone if
    /// there is only one.
    fn trace_pixels(&mut self, px: &[(u32, u32)], span: &Span, read_back: bool) {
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
        // Normals of the rays that hit, of the object each hit alone (its gradient tree instead of
        // a scan of the list), per object in as few lanes as hold its rays; and each ray's material.
        // (One lane compare per object picks its rays; a lane that hit nothing keeps `NO_HIT`
        // and no material, and its colour is not used.)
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
                9.. => self.normals_lanes::<f32x16>(&rays, set, who, &mut normal),
                5..=8 => self.normals_lanes::<f32x8>(&rays, set, who, &mut normal),
                _ => self.normals_lanes::<f32x4>(&rays, set, who, &mut normal),
            }
        }
        // Light every lane (misses are ignored), with each lane's material.
        let lanes =
            |a: &[[f32; MAX_LANES]; 3]| V3::new(L::load(&a[0]), L::load(&a[1]), L::load(&a[2]));
        let lit = self
            .ctx
            .shader
            .surface_lanes(color, emissive, lanes(&normal), L::load(&rays.rt));
        let rgba = pack_lanes(lit);
        let lit = [lit.x.lanes(), lit.y.lanes(), lit.z.lanes()];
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
                (dir * rays.rt[k], normal, color)
            };
            rec.record(g, i, hit(k), rgba[k], ray_steps[k] as u32, surface);
        }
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
            let mut idle = [0.0; MAX_LANES];
            for (k, v) in idle.iter_mut().enumerate() {
                *v = (rays.idle >> k & 1) as f32;
            }
            march = march & L::load(&idle).cmp_eq(zero);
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

    /// March a quad from its span, then split it (or interpolate it, for `cone-lerp`).
    fn quad(&mut self, quad: Quad, mut span: Span) {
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
                self.fill_miss(&quad, span.steps + steps, span.list.len());
                return;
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

    /// When the children of a quad will try to be patches, trace all their corners and centres now,
    /// as one packet from the parent's span (their rays are inside its cone, and its list holds
    /// theirs): one wide packet instead of a scalar trace or two per child, and each child can be
    /// tested before it narrows its list or marches (most pass, and then need neither). It counts
    /// more lanes than scalar traces would (seed demo 0.60 → 0.75 evaluations per pixel) and is
    /// faster (0.87x frame time there, 0.79x on `proc:1`).
    fn trace_child_corners(&mut self, children: &[Quad], span: &Span) {
        if children.len() != 4 || !children.iter().all(|c| self.ctx.patch_sized(c)) {
            return;
        }
        // With the one-pixel apron, the children's corners are a 3x3 grid: the top-left pixels of
        // the first and last child, and the pixel past the last one's far corner.
        debug_assert_eq!(children[0].apron, 1, "patch-sized quads have the apron");
        let (a, d) = (&children[0], &children[3]);
        let xs = [a.x0, d.x0, d.x0 + d.w];
        let ys = [a.y0, d.y0, d.y0 + d.h];
        let mut px = [(0, 0); MAX_LANES];
        for (k, p) in px.iter_mut().take(9).enumerate() {
            *p = (xs[k % 3], ys[k / 3]);
        }
        let mut n = 9;
        for c in children.iter().filter_map(Quad::centre) {
            px[n] = c;
            n += 1;
        }
        debug_assert!(children
            .iter()
            .all(|c| c.corners().iter().all(|p| px[..9].contains(p))));
        self.trace_pixels(&px[..n], span, true);
    }

    /// Were the corners of a patch of this quad traced, and did they all miss?
    fn corners_miss(&self, quad: &Quad) -> bool {
        let g = &*self.gb;
        quad.corners().iter().all(|&(x, y)| {
            let i = g.index(x - self.x0, y - self.y0);
            g.done.get(i) && g.who[i] == NO_HIT
        })
    }

    /// Are the corners (and centre) a patch of this quad tests all traced already?
    fn patch_traced(&self, quad: &Quad) -> bool {
        let done = |(x, y): (u32, u32)| self.gb.done.get(self.gb.index(x - self.x0, y - self.y0));
        let [a, b, c, d] = quad.corners();
        done(a) && done(b) && done(c) && done(d) && quad.centre().is_none_or(done)
    }

    /// Trace the (at most [`MAX_LANES`]) pixels of a quad as one packet. They are final: no later
    /// patch test reads them (the quads after this one in the recursion's order lie right of or
    /// below it, and so do their corners and centres), so their hit points, normals and colours
    /// are not stored.
    fn quad_pixels(&mut self, quad: &Quad, span: &Span) {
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

    /// The corners of a patch of `quad`, traced (from `span`) and tested: they hit one object, their
    /// normals agree with the first one's to `normal_dot`, and their hit points lie on the plane
    /// of their mean normal within `2·eps + slack·|diagonal|` (no step or thin object between).
    fn patch_corners(
        &mut self,
        quad: &Quad,
        span: &Span,
        normal_dot: f32,
        slack: f32,
    ) -> Option<Corners> {
        let corners = quad.corners();
        // Traced pixels are cached, so when a test fails the children reuse these results.
        self.trace_pixels(&corners, span, true);
        // The corners' results, read straight from the G-buffer's arrays.
        let at = corners.map(|(x, y)| self.gb.index(x - self.x0, y - self.y0));
        let g = &*self.gb;
        let who = g.who[at[0]];
        if who == NO_HIT || at.iter().any(|&i| g.who[i] != who) {
            return None;
        }
        let normals = at.map(|i| g.normal[i]);
        let n0 = normals[0];
        if normals.iter().any(|m| m.dot(n0) < normal_dot) {
            return None;
        }
        let pts = at.map(|i| g.point[i]);
        let ts = at.map(|i| g.t[i]);
        let n = (normals[0] + normals[1] + normals[2] + normals[3]).normalize_or_zero();
        let t_max = ts.iter().fold(0.0, |a, &t| f32::max(a, t));
        let tol = 2.0 * self.eps(t_max) + slack * (pts[3] - pts[0]).length();
        if pts.iter().any(|p| (*p - pts[0]).dot(n).abs() > tol) {
            return None;
        }
        Some(Corners {
            corners,
            at,
            who,
            n0,
            n,
            p0: pts[0],
            ts,
            t_max,
            tol,
        })
    }

    /// Try to shade a quad whose rays all enter solid soon by interpolation; true if it did.
    fn patch(&mut self, quad: &Quad, span: &Span) -> bool {
        let q = self.ctx.quality;
        let Some(c) = self.patch_corners(quad, span, q.patch_normal_dot, 0.02) else {
            return false;
        };
        // Patches with interior pixels also trace their centre pixel: it must hit the same object on
        // the same plane (this catches a thin object or a hole in the middle).
        let centre = quad.centre();
        if let Some((cx, cy)) = centre {
            match self.pixel(cx, cy, span) {
                Some(h) if h.who == c.who => {
                    if (h.point - c.p0).dot(c.n).abs() > c.tol
                        || h.normal.dot(c.n0) < q.patch_normal_dot
                    {
                        return false;
                    }
                }
                _ => return false,
            }
        }
        self.fill_patch(quad, span, &c, centre, None);
        true
    }

    /// Try to shade a quad larger than a patch by interpolation, where that is provably exact: its
    /// corners hit one flat face (normals within [`PROVED_NORMAL_DOT`], points on one plane), and
    /// inside the box around its cone from its start to just past the farthest corner the hit
    /// object's solid is one convex solid and every other object of its list is absent
    /// ([`crate::outline`]). Then every ray of the quad lies between the corner rays, so it meets the
    /// convex hull of the corner hits, which is on that face; no surface is in front of it (the
    /// cone is empty up to its start, and the face's plane supports the convex solid), so the ray
    /// hits the face there: at the plane's depth, with the face's colour (the corners', which
    /// differ at most by their normals' rounding, interpolated).
    fn proved_patch(&mut self, quad: &Quad, span: &Span) -> bool {
        let Some(c) = self.patch_corners(quad, span, PROVED_NORMAL_DOT, PROVED_SLACK) else {
            return false;
        };
        // (A camera inside a solid sees it at distance 0: no face in front of it.)
        if c.ts.iter().any(|&t| t <= 0.0) {
            return false;
        }
        let t_max = c.t_max;
        let q = self.ctx.quality;
        let s_hit = hit_slope(quad.s, self.ctx.view.pixel_size, q.eps_scale);
        // A pixel ray at distance `t` is at least `t / √(1 + s²)` along the axis; hits are within
        // their epsilon of the surface.
        let near = span.t / (1.0 + quad.s * quad.s).sqrt();
        let far = t_max + 2.0 * self.eps(t_max);
        let region = cone_box(quad.dir, s_hit, q.eps_min, near, far);
        let field = self.ctx.field;
        let world = Aabb {
            lo: region.lo.as_dvec3() + field.origin,
            hi: region.hi.as_dvec3() + field.origin,
        };
        // `f32` rounding of the camera-relative coordinates.
        let world =
            world.expand(1e-6 * (region.lo.abs().max(region.hi.abs()).max_element() as f64));
        let objects = &self.lists.arena[span.list.clone()];
        let absent = |i: Local| {
            let b = &field.culling[i as usize];
            b.lo.cmpgt(region.hi).any()
                || b.hi.cmplt(region.lo).any()
                || field.objects[i as usize].outline.solid_in(&world) == Solid::Absent
        };
        if field.objects[c.who as usize].outline.solid_in(&world) != Solid::Convex
            || objects.iter().any(|&i| i != c.who && !absent(i))
        {
            return false;
        }
        self.fill_patch(quad, span, &c, None, Some(near));
        true
    }

    /// Interpolate `quad` from its tested corners `c` (and its traced `centre`, which keeps its
    /// own result). A proved patch (of a flat face) passes the nearest depth a pixel can have,
    /// `proved`. Its depths are interpolated perspective-correctly: on a plane `p·n = c` a ray
    /// `D` (unnormalised) meets it at `t = c·|D| / (D·n)`, so `|D| / t` is an affine function of
    /// the pixel, and bilinear interpolation of its corner values is exact (and needs no normal,
    /// whose error would grow as `1 / (D·n)` at grazing angles). Under fog, whose colour depends
    /// on the depth, each pixel is lit at its depth with the mean normal where interpolating the
    /// colour would be off.
    fn fill_patch(
        &mut self,
        quad: &Quad,
        span: &Span,
        c: &Corners,
        centre: Option<(u32, u32)>,
        proved: Option<f32>,
    ) {
        let view = self.ctx.view;
        let (at, ts, n, who, t_max) = (c.at, c.ts, c.n, c.who, c.t_max);
        let (fw, fh) = quad.patch_extent();
        let steps = span.steps.min(u16::MAX as u32) as u16;
        let objects = span.list.len().min(u16::MAX as usize) as u16;
        // The traced pixels (corners, and the centre if traced) keep their own results.
        let mut keep = [(0usize, 0.0f32, 0u32, 0u16); 5];
        let mut kept = 0;
        let inside = |&(x, y): &(u32, u32)| x < quad.x0 + quad.w && y < quad.y0 + quad.h;
        for (x, y) in c.corners.into_iter().chain(centre).filter(inside) {
            let i = self.gb.index(x - self.x0, y - self.y0);
            let g = &*self.gb;
            keep[kept] = (i, g.t[i], g.rgba[i], g.steps[i]);
            kept += 1;
        }
        let dx = view.ray_dx();
        let w = quad.w as usize;
        let (inv_w, inv_h) = (1.0 / fw, 1.0 / fh);
        let i0 = self.gb.index(quad.x0 - self.x0, quad.y0 - self.y0);
        let stride = self.gb.side;
        // For proved patches, `|D| / t` at the corners (interpolated bilinearly between them).
        let ray_at =
            |u: f32, v: f32| view.ray(quad.x0 as f32 + 0.5 + u * fw, quad.y0 as f32 + 0.5 + v * fh);
        let corner_uv = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
        let inv: [f32; 4] = match proved {
            Some(_) => std::array::from_fn(|i| {
                let (u, v) = corner_uv[i];
                ray_at(u, v).length() / ts[i]
            }),
            None => [0.0; 4],
        };
        // A proved patch under fog whose interpolated fog is off by half a level somewhere (checked
        // at its centre and edge midpoints) is shaded per pixel.
        let shaded = proved.zip(self.ctx.shader.fog()).and_then(|(near, fog)| {
            let m = self.ctx.field.objects[who as usize].material;
            let v = |c: Vec3| V3::new(c.x, c.y, c.z);
            let lit = self.ctx.shader.lit_lanes(v(m.color), m.emissive, v(n));
            let lit = Vec3::new(lit.x, lit.y, lit.z);
            let weight = |t: f32| super::shade::exp(-fog.density * t);
            let corner = ts.map(weight);
            let spread = (lit - fog.color).abs().max_element();
            let off = [(0.5, 0.5), (0.5, 0.0), (0.5, 1.0), (0.0, 0.5), (1.0, 0.5)]
                .iter()
                .any(|&(u, v): &(f32, f32)| {
                    let t = (ray_at(u, v).length() / bilerp(&inv, u, v)).clamp(near, t_max);
                    (weight(t) - bilerp(&corner, u, v)).abs() * spread * 255.0 > 0.5
                });
            off.then_some((near, lit))
        });
        match shaded {
            Some((near, lit)) => {
                for y in quad.y0..quad.y0 + quad.h {
                    let i = self.gb.index(quad.x0 - self.x0, y - self.y0);
                    let v = (y - quad.y0) as f32 * inv_h;
                    let g = (
                        bilerp(&inv, 0.0, v),
                        (bilerp(&inv, 1.0, v) - bilerp(&inv, 0.0, v)) * inv_w,
                    );
                    let rgba = &mut self.gb.rgba[i..i + w];
                    let range = (near, t_max);
                    fog_plane_row(self.ctx.shader, rgba, (ray_at(0.0, v), dx), g, lit, range);
                }
            }
            None => {
                let px = at.map(|i| self.gb.rgba[i]);
                if px.iter().all(|&p| p == px[0]) {
                    // One colour (a flat face without fog, lit alike at every corner): rows of it.
                    for y in 0..quad.h as usize {
                        let i = i0 + y * stride;
                        fill(&mut self.gb.rgba[i..i + w], px[0]);
                    }
                } else {
                    // Corner colours in 16.16 fixed point of 0..=255 per channel.
                    let g = &mut *self.gb;
                    let fixed =
                        at.map(|i| g.color[i].clamp(Vec3::ZERO, Vec3::ONE) * (255.0 * 65536.0));
                    lerp_rows(
                        &mut g.rgba,
                        i0,
                        stride,
                        w,
                        quad.h as usize,
                        fixed,
                        inv_w,
                        inv_h,
                    );
                }
            }
        }
        for y in 0..quad.h as usize {
            let i = i0 + y * stride;
            let (row, g) = (i..i + w, &mut *self.gb);
            g.done.set_run(i, w);
            if self.ctx.counters {
                g.steps[row.clone()].fill(steps);
                g.objects[row.clone()].fill(objects);
                g.interpolated[row].fill(true);
            }
        }
        if self.ctx.aux {
            self.fill_patch_depths(quad, c, &inv, proved);
        }
        for &(i, t, px, st) in &keep[..kept] {
            let g = &mut *self.gb;
            (g.t[i], g.rgba[i], g.steps[i], g.interpolated[i]) = (t, px, st, false);
        }
        self.stats.interpolated += (quad.w * quad.h) as u64 - kept as u64;
    }

    /// The depths and objects of a patch [`Marcher::fill_patch`] fills (for a frame with depth and
    /// object buffers), `inv` the corners' `|D| / t` of a proved patch.
    fn fill_patch_depths(&mut self, quad: &Quad, c: &Corners, inv: &[f32; 4], proved: Option<f32>) {
        let view = self.ctx.view;
        let (ts, n, t_max) = (c.ts, c.n, c.t_max);
        let t_lo = ts.iter().fold(f32::INFINITY, |a, &t| f32::min(a, t));
        let (fw, fh) = quad.patch_extent();
        let inv_h = 1.0 / fh;
        let scene_id = self.ctx.field.objects[c.who as usize].scene_id;
        // Row by row. Along a row the bilinear weights are linear in the column `k`, and for the
        // unnormalised ray `D = D₀ + k·dx` both `D·n` and `|D|²` are polynomials in `k`, so each
        // pixel costs a few multiply-adds and a square root (the loop vectorises).
        let plane_d = c.p0.dot(n);
        let dx = view.ray_dx();
        let (bn, q2) = (dx.dot(n), dx.length_squared());
        let w = quad.w as usize;
        for y in quad.y0..quad.y0 + quad.h {
            let i0 = self.gb.index(quad.x0 - self.x0, y - self.y0);
            let row = i0..i0 + w;
            let g = &mut *self.gb;
            g.object[row.clone()].fill(scene_id);
            let v = (y - quad.y0) as f32 * inv_h;
            let tl = ts[0] + (ts[2] - ts[0]) * v;
            let tr = ts[1] + (ts[3] - ts[1]) * v;
            let d0 = view.ray(quad.x0 as f32 + 0.5, y as f32 + 0.5);
            let (an, q0, q1) = (d0.dot(n), d0.length_squared(), 2.0 * d0.dot(dx));
            // (Proved patches: `|D| / t` at this row's ends.)
            let ends = proved.map(|near| (near, bilerp(inv, 0.0, v), bilerp(inv, 1.0, v)));
            for (k, t) in g.t[row].iter_mut().enumerate() {
                let k = k as f32;
                let lerp_t = tl + (tr - tl) * (k / fw);
                // Depth from the pixel ray against the patch's plane (exact for flat patches, also at
                // grazing angles where bilinear depth is not); bilinear if the ray is parallel to it.
                // On a plane the depth stays between the corners' depths (clamp to that range); on a
                // curved patch the plane is a chord behind the surface, so keep the nearer estimate.
                let along = an + bn * k;
                let len = (q0 + k * (q1 + k * q2)).sqrt();
                let plane_t = plane_d * len / along;
                let exact = plane_t.is_finite() && along.abs() > 1e-6 * len;
                *t = match ends {
                    // A proved patch is flat: every ray meets its plane between its start and the
                    // farthest corner.
                    Some((near, g0, g1)) => (len / (g0 + (g1 - g0) * (k / fw))).clamp(near, t_max),
                    None if exact => plane_t.clamp(t_lo, t_max).min(lerp_t),
                    None => lerp_t,
                };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Flags, Pick, MAX_LANES};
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

    #[test]
    fn a_run_of_flags_reads_as_its_bits_also_across_words() {
        let mut f = Flags::new(200);
        for i in (0..200).filter(|i| i % 3 == 0 || i % 7 == 1) {
            f.set(i);
        }
        f.set_run(60, 9);
        for i in 0..200 {
            for n in [0, 1, 4, 5, 16, 33, 64]
                .into_iter()
                .filter(|&n| i + n <= 200)
            {
                let want = (0..n).fold(0u64, |a, k| a | (f.get(i + k) as u64) << k);
                assert_eq!(f.run(i, n), want, "run({i}, {n})");
            }
        }
    }
}
