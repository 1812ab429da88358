//! Patches (`cone-lerp`): a quad whose traced corners (and centre) hit one object on one plane is
//! interpolated instead of traced, colours bilinearly and depths against that plane; a larger quad
//! whose corners hit one flat face that the objects' outlines prove every ray sees is a proved
//! patch, filled from its corners alike (fogged per pixel where interpolating the fog would be
//! off). See **Patches** and **Proved patches** in [`super`].

use super::cone::{hit_slope, Quad, Span};
use super::gbuffer::fill;
use super::light;
use super::{Marcher, IOTA, IOTA8, MAX_LANES, NO_HIT};
use crate::bounds::{Aabb, Aabb32};
use crate::field::Local;
use crate::outline::Solid;
use crate::primitive::{f32x16, f32x8, Lane, V3};
use crate::render::lanes::Packet;
use crate::render::shade::{pack_lanes, Shader};
use glam::Vec3;
use wide::i32x8;

/// Bilinear colours of a patch of `w × h` pixels whose top-left is `rgba[i0]` (rows `stride` apart)
/// from its corner colours `fixed` (top-left, top-right, bottom-left, bottom-right; 16.16 fixed
/// point of 0..=255 per channel) at relative positions `column · inv_w`, `row · inv_h`, packed as
/// opaque RGBA8. Each row's left end and step are found in floating point, eight rows at a time
/// (no integer division per row); along the row the colour is integer multiply-adds and packing is
/// shifts, eight columns at a time, with no float-to-byte conversion per pixel.
#[allow(clippy::too_many_arguments)]
#[inline]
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
        let px = pack_lanes(shader.display_lanes(shader.fogged_lanes(lit, t)));
        out.copy_from_slice(&px[..out.len()]);
    }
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
    /// Do the corners' lights agree ([`lights_agree`])?
    lit_alike: bool,
}

/// The box around the cone of unit axis `dir` and radius `a·s + pad` at `a` along it, for `a` in
/// `[near, far]` (the box of its two end discs).
#[inline]
pub(super) fn cone_box(dir: Vec3, s: f32, pad: f32, near: f32, far: f32) -> Aabb32 {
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

/// A patch's corners must agree in sun visibility and in ambient visibility to this much (a tenth
/// of the range: a penumbra's gradient passes, a shadow's edge does not).
const LIGHT_AGREE: f32 = 0.1;

/// A shadow estimate at least this far above full light ([`light::CLEAR`] at most) says the ray
/// kept well clear of every occluder.
const CLEAR_MARGIN: f32 = 1.5;

/// May a patch interpolate between traced pixels of these `(shadow estimate, ambient visibility)`?
/// Both their shadows ([`shadows_agree`]) and their occlusion ([`occlusion_agrees`]) must.
pub(super) fn lights_agree(l: &[(f32, f32)]) -> bool {
    occlusion_agrees(l) && shadows_agree(l)
}

/// The spread (largest minus least) of `f` over `l`.
fn spread(l: &[(f32, f32)], f: impl Fn(&(f32, f32)) -> f32) -> f32 {
    let (lo, hi) = l
        .iter()
        .map(f)
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    hi - lo
}

/// Do these pixels' ambient visibilities agree to [`LIGHT_AGREE`]?
pub(super) fn occlusion_agrees(l: &[(f32, f32)]) -> bool {
    spread(l, |l| l.1) <= LIGHT_AGREE
}

/// Is occlusion over a patch near enough to the bilinear blend of its four corners' (`l[..4]`) to
/// be interpolated? Where they agree ([`occlusion_agrees`]), or where they spread by at most
/// [`FIT_SPREAD`] and the centre's (`l[4]`, at `(u, v)` of the patch) lies within [`FIT`] of
/// the corners' blend there. Occlusion is a smooth ramp into a corner or under a ledge, not an
/// edge: its spread over a patch beside a wall exceeds [`LIGHT_AGREE`], but it is nearly linear
/// there, and the centre says how far it bends. On `proc:1` with shadows and occlusion, 42,500 of
/// the 49,300 pixels relit one by one were relit because their corners' occlusion spread; with this
/// test the level took 2.418 → 2.087 evaluations per pixel and 291.6M → 264.7M instructions per
/// frame (x86-64-v3), the colonnade 9.71 → 9.04 evaluations per pixel, at 35.76 → 35.75 dB and
/// 34.68 → 34.66 dB from a 2x2-supersampled per-pixel render with the same light (1280x720).
pub(super) fn occlusion_fits(l: &[(f32, f32); 5], (u, v): (f32, f32)) -> bool {
    if occlusion_agrees(l) {
        return true;
    }
    ramps(l.map(|l| l.1), (u, v))
}

/// Do a patch's shadows agree ([`shadows_agree`]), or lie in one penumbra (no corner or centre
/// clear) spreading by at most [`FIT_SPREAD`] in sun visibility, the centre's within [`FIT`] of
/// the corners' blend? A wide penumbra ramps as occlusion does ([`occlusion_fits`]); a clear
/// point beside a shadowed one still fails, as a thin shadow may pass between them. On the
/// colonnade with shadows and occlusion this took 8.74 → 8.55 evaluations per pixel, at the same
/// 34.63 dB from a 2x2-supersampled per-pixel render (1280x720, the level's camera); `proc:1`,
/// whose shadows are sharper, 1.962 → 1.959.
pub(super) fn shadows_fit(l: &[(f32, f32); 5], (u, v): (f32, f32)) -> bool {
    if shadows_agree(l) {
        return true;
    }
    l.iter().all(|l| l.0 < CLEAR_MARGIN) && ramps(l.map(|l| light::visibility(l.0)), (u, v))
}

/// Do the five values of a patch (its corners', then its centre's at `(u, v)`) spread by at most
/// [`FIT_SPREAD`], the centre's within [`FIT`] of the corners' blend: one ramp across it?
fn ramps(f: [f32; 5], (u, v): (f32, f32)) -> bool {
    let (lo, hi) = f
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    hi - lo <= FIT_SPREAD && (f[4] - bilerp(&[f[0], f[1], f[2], f[3]], u, v)).abs() <= FIT
}

/// Most spread of occlusion (or sun visibility) over a patch that [`occlusion_fits`] (or
/// [`shadows_fit`]) interpolates.
const FIT_SPREAD: f32 = 0.5;

/// Farthest a patch's centre's occlusion (or sun visibility) may lie from its corners' blend for
/// [`occlusion_fits`] (or [`shadows_fit`]).
const FIT: f32 = 0.03;

/// Do these pixels' shadows agree: either every shadow ray kept clear of the occluders, or none did
/// and their sun visibilities agree to [`LIGHT_AGREE`]? A clear pixel beside one that passed near
/// an occluder, even a lit one, says a shadow's edge may pass between them (a thin shadow can
/// cross a patch between four lit corners: the one that grazed it tells).
pub(super) fn shadows_agree(l: &[(f32, f32)]) -> bool {
    let clear = l.iter().filter(|l| l.0 >= CLEAR_MARGIN).count();
    clear == l.len() || (clear == 0 && spread(l, |l| light::visibility(l.0)) <= LIGHT_AGREE)
}
const PROVED_SLACK: f32 = 1e-3;

/// Largest side of a patch whose pixels are lit one by one when its corners' lights disagree;
/// larger ones split (their children, nearer the shadow's edge, mostly agree).
const RELIGHT_MAX: u32 = 4;

impl Marcher<'_, '_> {
    /// When the children of a quad will try to be patches, trace all their corners and centres now,
    /// as one packet from the parent's span (their rays are inside its cone, and its list holds
    /// theirs): one wide packet instead of a scalar trace or two per child, and each child can be
    /// tested before it narrows its list or marches (most pass, and then need neither). It counts
    /// more lanes than scalar traces would (seed demo 0.60 → 0.75 evaluations per pixel) and is
    /// faster (0.87x frame time there, 0.79x on `proc:1`).
    pub(super) fn trace_child_corners(&mut self, children: &[Quad], span: &Span) {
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
    pub(super) fn corners_miss(&self, quad: &Quad) -> bool {
        let g = &*self.gb;
        quad.corners().iter().all(|&(x, y)| {
            let i = g.index(x - self.x0, y - self.y0);
            g.done.get(i) && g.who[i] == NO_HIT
        })
    }

    /// Are the corners (and centre) a patch of this quad tests all traced already?
    pub(super) fn patch_traced(&self, quad: &Quad) -> bool {
        let done = |(x, y): (u32, u32)| self.gb.done.get(self.gb.index(x - self.x0, y - self.y0));
        let [a, b, c, d] = quad.corners();
        done(a) && done(b) && done(c) && done(d) && quad.centre().is_none_or(done)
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
        let lit_alike = lights_agree(&at.map(|i| g.light[i]));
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
            lit_alike,
        })
    }

    /// Try to shade a quad whose rays all enter solid soon by interpolation; true if it did.
    pub(super) fn patch(&mut self, quad: &Quad, span: &Span) -> bool {
        let q = self.ctx.quality;
        let Some(c) = self.patch_corners(quad, span, q.patch_normal_dot, 0.02) else {
            return false;
        };
        let mut lit_alike = c.lit_alike;
        // Patches with interior pixels also trace their centre pixel: it must hit the same object on
        // the same plane (this catches a thin object or a hole in the middle).
        let centre = quad.centre();
        if let Some((cx, cy)) = centre {
            match self.pixel(cx, cy, span) {
                Some(h) if h.who == c.who => {
                    let l = &self.gb.light;
                    let five = [l[c.at[0]], l[c.at[1]], l[c.at[2]], l[c.at[3]], h.light];
                    if (h.point - c.p0).dot(c.n).abs() > c.tol
                        || h.normal.dot(c.n0) < q.patch_normal_dot
                    {
                        return false;
                    }
                    let (fw, fh) = quad.patch_extent();
                    let uv = ((cx - quad.x0) as f32 / fw, (cy - quad.y0) as f32 / fh);
                    lit_alike = shadows_fit(&five, uv) && occlusion_fits(&five, uv);
                }
                _ => return false,
            }
        }
        // Where the light is what differs (a shadow's edge crosses a flat face), the geometry is
        // still interpolated and each pixel lit (and fogged) on its own.
        if !lit_alike && (!self.ctx.shader.shaded() || quad.w > RELIGHT_MAX || quad.h > RELIGHT_MAX)
        {
            return false;
        }
        self.fill_patch(quad, span, &c, centre, None);
        if !lit_alike {
            let l = &self.gb.light;
            let centre_light = centre.map(|(x, y)| l[self.gb.index(x - self.x0, y - self.y0)]);
            let [a, b, c2, d] = c.at.map(|i| l[i]);
            let five = [a, b, c2, d, centre_light.unwrap_or(a)];
            let blend_ao = match centre {
                Some((cx, cy)) => {
                    let (fw, fh) = quad.patch_extent();
                    occlusion_fits(
                        &five,
                        ((cx - quad.x0) as f32 / fw, (cy - quad.y0) as f32 / fh),
                    )
                }
                None => occlusion_agrees(&five),
            };
            self.relight_patch(quad, &c, centre, blend_ao);
        }
        true
    }

    /// Light each pixel of a patch just filled whose corners' lights disagree (a shadow's edge
    /// crossing it) at the point where its ray meets the plane of the corners, with the normal
    /// interpolated between theirs, and shade it there: the patch keeps its interpolated geometry
    /// and saves the primary rays, the normals' gradients and the split that the disagreement
    /// used to cost, and its light is traced per pixel as a traced pixel's is. Where the traced
    /// pixels' occlusion fits their blend (`blend_ao`, [`occlusion_fits`]; on a shadow's edge it
    /// mostly does), it is blended from the corners and only the shadow rays are traced. The
    /// traced corners and centre keep their own colours.
    fn relight_patch(
        &mut self,
        quad: &Quad,
        c: &Corners,
        centre: Option<(u32, u32)>,
        blend_ao: bool,
    ) {
        let view = self.ctx.view;
        let (fw, fh) = quad.patch_extent();
        let (n, d) = (c.n, c.p0.dot(c.n));
        let normals = c.at.map(|i| self.gb.normal[i]);
        let aos = c.at.map(|i| self.gb.light[i].1);
        let m = self.ctx.field.objects[c.who as usize].material;
        // (A glowing face is never shadowed, so its corners' lights always agree.)
        debug_assert!(m.emissive <= 0.0, "a glowing patch is not relit");
        let traced = |x: u32, y: u32| c.corners.contains(&(x, y)) || centre == Some((x, y));
        let mut batch = [[0.0f32; MAX_LANES]; 8];
        let mut at = [0usize; MAX_LANES];
        let mut count = 0;
        for y in quad.y0..quad.y0 + quad.h {
            for x in quad.x0..quad.x0 + quad.w {
                if traced(x, y) {
                    continue;
                }
                let dir = view.pixel_dir(x, y);
                let t = (d / dir.dot(n)).max(0.0);
                let (u, v) = ((x - quad.x0) as f32 / fw, (y - quad.y0) as f32 / fh);
                let nrm = ((normals[0] * (1.0 - u) + normals[1] * u) * (1.0 - v)
                    + (normals[2] * (1.0 - u) + normals[3] * u) * v)
                    .normalize_or(n);
                let p = dir * t;
                let ao = bilerp(&aos, u, v);
                let values = [p.x, p.y, p.z, nrm.x, nrm.y, nrm.z, t, ao];
                for (col, value) in values.into_iter().enumerate() {
                    batch[col][count] = value;
                }
                at[count] = self.gb.index(x - self.x0, y - self.y0);
                count += 1;
                if count == MAX_LANES {
                    self.relight_batch(&batch, &at, count, c.who, blend_ao);
                    count = 0;
                }
            }
        }
        if count > 0 {
            self.relight_batch(&batch, &at, count, c.who, blend_ao);
        }
    }

    /// Light and shade the first `count` points of `batch` (point, normal, distance and blended
    /// occlusion columns) on object `who` on sixteen lanes, writing their colours to the tile
    /// pixels `at`; with `blend_ao`, the blended occlusion is used rather than sampled.
    fn relight_batch(
        &mut self,
        batch: &[[f32; MAX_LANES]; 8],
        at: &[usize; MAX_LANES],
        count: usize,
        who: Local,
        blend_ao: bool,
    ) {
        let k = f32x16::splat;
        let col = |i: usize| f32x16::load(&batch[i]);
        let m = self.ctx.field.objects[who as usize].material;
        let want = light::Want {
            shadows: true,
            ao: !blend_ao,
            on: [who; MAX_LANES],
        };
        let (shadow, ao) = self.light_columns(batch, count, want);
        let light = (shadow, if blend_ao { col(7) } else { ao });
        let (nrm, t) = (V3::new(col(3), col(4), col(5)), col(6));
        let color = V3::new(k(m.color.x), k(m.color.y), k(m.color.z));
        let shaded = self
            .ctx
            .shader
            .surface_lanes(color, k(m.emissive), nrm, t, light);
        let rgba = pack_lanes(shaded);
        for j in 0..count {
            self.gb.rgba[at[j]] = rgba[j];
        }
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
    pub(super) fn proved_patch(&mut self, quad: &Quad, span: &Span) -> bool {
        let Some(c) = self.patch_corners(quad, span, PROVED_NORMAL_DOT, PROVED_SLACK) else {
            return false;
        };
        if !c.lit_alike {
            return false;
        }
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
        // The proof is of what the quad sees, not of what shadows it: a column's shadow can cross
        // the face between four lit corners.
        if !self.face_light_agrees(quad, &c) {
            return false;
        }
        self.fill_patch(quad, span, &c, None, Some(near));
        true
    }

    /// Does the light over a proved patch's face agree with its corners'? Lit at the points where
    /// the pixels of a grid as fine as the patches it would split into (`patch_max` apart) meet
    /// the face's plane, with its normal; they must agree with the corners as a patch's pixels
    /// do ([`lights_agree`]). The face is flat and its pixels' hits are known without tracing,
    /// so this costs the light of those points alone: `proc:1` with shadows and occlusion took
    /// 2.83 → 2.58 evaluations per pixel with proved patches under light (they were refused
    /// there before).
    fn face_light_agrees(&mut self, quad: &Quad, c: &Corners) -> bool {
        if self.ctx.light.is_none()
            || self.ctx.field.objects[c.who as usize].material.emissive > 0.0
        {
            return true;
        }
        let step = self.ctx.quality.patch_max.max(2) as usize;
        let (fw, fh) = quad.patch_extent();
        let (w, h) = (fw as u32, fh as u32);
        let mut lights: Vec<(f32, f32)> = c.at.iter().map(|&i| self.gb.light[i]).collect();
        // The plane of the corners: `p · n = d`.
        let (n, d) = (c.n, c.p0.dot(c.n));
        let view = self.ctx.view;
        // Point, normal and distance columns (the normal the face's in every lane).
        let mut batch = [[0.0f32; MAX_LANES]; 8];
        for (col, v) in [n.x, n.y, n.z].into_iter().enumerate() {
            batch[3 + col] = [v; MAX_LANES];
        }
        let mut count = 0;
        let grid = (0..=h)
            .step_by(step)
            .flat_map(|y| (0..=w).step_by(step).map(move |x| (x, y)));
        let inner = grid.filter(|&(x, y)| !((x == 0 || x == w) && (y == 0 || y == h)));
        for (k, (x, y)) in inner.enumerate() {
            let dir = view.pixel_dir(quad.x0 + x, quad.y0 + y);
            let t = d / dir.dot(n);
            if !(t > 0.0 && t.is_finite()) {
                return false;
            }
            let j = k % MAX_LANES;
            (batch[0][j], batch[1][j], batch[2][j], batch[6][j]) =
                (dir.x * t, dir.y * t, dir.z * t, t);
            count = j + 1;
            if count == MAX_LANES {
                self.light_batch(&batch, count, c.who, &mut lights);
                count = 0;
                if !lights_agree(&lights) {
                    return false;
                }
            }
        }
        if count > 0 {
            self.light_batch(&batch, count, c.who, &mut lights);
        }
        lights_agree(&lights)
    }

    /// Light the first `count` points of `batch` ([`Marcher::light_columns`]), all on object
    /// `who`, appending their `(shadow, ao)` to `out`.
    fn light_batch(
        &mut self,
        batch: &[[f32; MAX_LANES]; 8],
        count: usize,
        who: Local,
        out: &mut Vec<(f32, f32)>,
    ) {
        let (s, a) = self.light_columns(batch, count, light::Want::both([who; MAX_LANES]));
        let (s, a) = (s.lanes(), a.lanes());
        out.extend((0..count).map(|j| (s.as_ref()[j], a.as_ref()[j])));
    }

    /// The `(shadow, ao)` of the first `count` points of `batch` (columns: point x, y, z, normal
    /// x, y, z, distance, and one more the caller's own) on sixteen lanes, lit as traced pixels
    /// are (the effects of `want`); the other lanes are not lit.
    fn light_columns(
        &mut self,
        batch: &[[f32; MAX_LANES]; 8],
        count: usize,
        want: light::Want,
    ) -> (f32x16, f32x16) {
        let col = |i: usize| f32x16::load(&batch[i]);
        let (p, n) = (
            V3::new(col(0), col(1), col(2)),
            V3::new(col(3), col(4), col(5)),
        );
        let lit = f32x16::load(&IOTA).cmp_lt(f32x16::splat(count as f32));
        self.light_some(p, n, col(6), lit, want)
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
        let shaded = proved.zip(self.ctx.shader.fog()).and_then(|(near, _)| {
            let m = self.ctx.field.objects[who as usize].material;
            let v = |c: Vec3| V3::new(c.x, c.y, c.z);
            let (sh, ao) = self.gb.light[at[0]];
            let lit = self
                .ctx
                .shader
                .lit_lanes(v(m.color), m.emissive, v(n), (sh, ao));
            let shader = self.ctx.shader;
            // The colour shown at depth `t`, and the corners' colours (as the frame shows them:
            // where the output is sRGB-encoded, the encoding's slope in dark fog magnifies a
            // small error of the fog's weight).
            let shown = |t: f32| {
                let c = shader.display_lanes(shader.fogged_lanes(lit, t));
                Vec3::new(c.x, c.y, c.z)
            };
            let lit = Vec3::new(lit.x, lit.y, lit.z);
            let corner = ts.map(shown);
            let off = [(0.5, 0.5), (0.5, 0.0), (0.5, 1.0), (0.0, 0.5), (1.0, 0.5)]
                .iter()
                .any(|&(u, v): &(f32, f32)| {
                    let t = (ray_at(u, v).length() / bilerp(&inv, u, v)).clamp(near, t_max);
                    let mixed = (corner[0] * (1.0 - u) + corner[1] * u) * (1.0 - v)
                        + (corner[2] * (1.0 - u) + corner[3] * u) * v;
                    (shown(t) - mixed).abs().max_element() * 255.0 > 0.5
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
    use super::*;

    /// Five lights of a patch: its corners' occlusion `ao` (shadows clear) and its centre's.
    fn five(ao: [f32; 4], centre: f32) -> [(f32, f32); 5] {
        let l = |a: f32| (light::CLEAR, a);
        [l(ao[0]), l(ao[1]), l(ao[2]), l(ao[3]), l(centre)]
    }

    #[test]
    fn occlusion_is_interpolated_along_a_ramp_and_not_across_a_bend() {
        // A ramp into a corner: 0.6 → 0.9 across, linear, centre on the blend.
        let ramp = [0.6, 0.9, 0.6, 0.9];
        assert!(!occlusion_agrees(&five(ramp, 0.75)), "the ramp spreads");
        assert!(occlusion_fits(&five(ramp, 0.75), (0.5, 0.5)));
        // Off centre, the blend is taken where the centre pixel is.
        assert!(occlusion_fits(&five(ramp, 0.675), (0.25, 0.5)));
        assert!(!occlusion_fits(&five(ramp, 0.75), (0.25, 0.5)));
        // A bend: the centre lies off the corners' blend by more than the fit allows.
        assert!(!occlusion_fits(&five(ramp, 0.75 + 2.0 * FIT), (0.5, 0.5)));
        // Too steep: the corners spread by more than a patch may hold.
        let steep = [0.2, 0.9, 0.2, 0.9];
        assert!(!occlusion_fits(&five(steep, 0.55), (0.5, 0.5)));
        // Agreeing corners pass whatever the centre.
        let flat = [0.8, 0.82, 0.8, 0.82];
        assert!(occlusion_fits(&five(flat, 0.85), (0.5, 0.5)));
    }

    /// Five lights of a patch with shadow estimates `s` (occlusion 1).
    fn shadows(s: [f32; 5]) -> [(f32, f32); 5] {
        s.map(|s| (s, 1.0))
    }

    #[test]
    fn a_wide_penumbra_is_interpolated_and_a_shadows_edge_is_not() {
        // Estimates whose visibilities ramp linearly across the patch, the centre on the blend.
        let vis = light::visibility::<f32>;
        let (a, b) = (0.35, 0.6);
        let centre = (vis(a) + vis(b)) / 2.0;
        // The estimate whose visibility is `centre` (visibility rises on [0, 1]).
        let (mut lo, mut hi) = (a, b);
        for _ in 0..60 {
            let m = (lo + hi) / 2.0;
            if vis(m) < centre {
                lo = m
            } else {
                hi = m
            }
        }
        let ramp = shadows([a, b, a, b, lo]);
        assert!(!shadows_agree(&ramp), "the penumbra spreads");
        assert!(shadows_fit(&ramp, (0.5, 0.5)));
        // Bent: the centre darker than the blend by more than the fit allows.
        let bent = shadows([a, b, a, b, a]);
        assert!(!shadows_fit(&bent, (0.5, 0.5)));
        // A clear corner beside shadowed ones: a shadow's edge, or a thin shadow between them.
        let edge = shadows([light::CLEAR, b, light::CLEAR, b, 1.2]);
        assert!(!shadows_fit(&edge, (0.5, 0.5)));
        // Light to dark across one patch: too steep.
        let steep = shadows([0.05, 0.95, 0.05, 0.95, 0.5]);
        assert!(!shadows_fit(&steep, (0.5, 0.5)));
    }
}
