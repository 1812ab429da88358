//! Lighting, output encoding and the debug views.
//!
//! Lighting is `colour × min(1, ambient · ao + diffuse · shadow · max(0, n · sun)) + emissive · colour`
//! in linear light, then exponential fog by distance, then (unless the level keeps the seed demo's
//! linear look) the sRGB encoding of [`super::srgb`], clamped and truncated to 8 bits. `shadow` and
//! `ao` come from the marcher's shadow rays and occlusion samples ([`super::march`]), 1 where those
//! effects are off; emissive surfaces are not shadowed. The marcher lights each pixel it traces
//! with [`Shader::surface`], or a packet's pixels with [`Shader::surface_lanes`] and [`pack_lanes`]
//! (the same lane code), so a patch's corners are lit once and the patch interpolates their
//! (encoded) colours, as the seed demo does; [`Shader::resolve_tile`] then copies a tile's RGBA8
//! rows, depth and object ids into the frame, or draws a counter-based debug view.

use super::lanes::{Packet, MAX_LANES};
use super::march::GBuffer;
use super::DebugView;
use crate::field::Field;
use crate::primitive::{Lane, V3};
use crate::scene::{Fog, Lighting, Scene};
use glam::Vec3;
use wide::{f32x16, f32x4, f32x8, i32x16, i32x4, i32x8};

/// The lane types lighting runs on (`f32` for single pixels, the packet types): [`Lane`] plus
/// building `2^n` from exponent bits, which [`exp`] needs.
pub trait ShadeLane: Lane {
    /// `2^self` for an integral `self` in `[-126, 127]`.
    fn pow2i(self) -> Self;
}

impl ShadeLane for f32 {
    #[inline(always)]
    fn pow2i(self) -> f32 {
        f32::from_bits(((self as i32 + 127) as u32) << 23)
    }
}

macro_rules! shade_lane {
    ($t:ident, $i:ident) => {
        impl ShadeLane for $t {
            #[inline(always)]
            fn pow2i(self) -> $t {
                bytemuck::cast((self.round_int() + $i::splat(127)) << 23u32)
            }
        }
    };
}

shade_lane!(f32x4, i32x4);
shade_lane!(f32x8, i32x8);
shade_lane!(f32x16, i32x16);

/// `e^x`, within 3e-7 relative of `f32::exp` for `x` in `[-87, 88]` (clamped there): `2^n · e^r` with
/// `n` the nearest integer to `x / ln 2` and a degree-6 Taylor polynomial for `e^r`, `|r| ≤ ln 2 / 2`.
/// The same operations on every lane type, so fog is vectorised and lanes still equal the `f32`
/// colour bit for bit (the library `expf` ran once per lane: 4.5 % of a `proc:1` frame).
#[inline(always)]
pub fn exp<L: ShadeLane>(x: L) -> L {
    let k = L::splat;
    let x = x.clamp(-87.0, 88.0);
    let n = (x * k(std::f32::consts::LOG2_E) + k(0.5)).floor();
    // ln 2 in two parts (Cody–Waite), so `n · ln 2` is exact in the first.
    let r = x - n * k(0.693_145_75) - n * k(1.428_606_8e-6);
    let mut p = k(1.0 / 720.0);
    for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p * r + k(c);
    }
    p * n.pow2i()
}

pub struct Shader<'a> {
    lighting: Lighting,
    /// Does the frame draw shadows and occlusion (else both factors are 1)?
    pub effects: super::Effects,
    /// What a miss shows: the background, or the fog colour with fog (as the frame shows it), and
    /// in linear light.
    pub sky: Vec3,
    pub sky_linear: Vec3,
    fog: Option<Fog>,
    field: &'a Field,
    debug: DebugView,
}

/// Blue → green → red ramp for `x ∈ [0, 1]`.
pub fn heat(x: f32) -> Vec3 {
    let x = x.clamp(0.0, 1.0);
    if x < 0.5 {
        Vec3::new(0.0, x * 2.0, 1.0 - x * 2.0)
    } else {
        Vec3::new((x - 0.5) * 2.0, 1.0 - (x - 0.5) * 2.0, 0.0)
    }
}

/// Clamp to `0..=1`, truncate to 8 bits and pack as opaque RGBA8 (little-endian `u32`).
#[inline(always)]
pub fn pack(c: Vec3) -> u32 {
    // As lanes: one clamp, multiply and truncating conversion for all three channels (in range,
    // so truncation is what `as u8` would give, without its per-channel saturation checks).
    let c = f32x4::from([c.x, c.y, c.z, 0.0]);
    let c = (c.fast_max(f32x4::ZERO).fast_min(f32x4::ONE) * f32x4::splat(255.0)).fast_trunc_int();
    let [r, g, b, _] = c.to_array();
    u32::from_le_bytes([r as u8, g as u8, b as u8, 255])
}

/// [`pack`] for one colour per lane.
#[inline(always)]
pub fn pack_lanes<L: Packet>(c: V3<L>) -> [u32; MAX_LANES] {
    // As `pack`: `max` with 0 first, then `min` with 1.
    let byte = |v: L| (v.max(L::splat(0.0)).min(L::splat(1.0)) * L::splat(255.0)).trunc_lanes();
    let (r, g, b) = (byte(c.x), byte(c.y), byte(c.z));
    let (r, g, b) = (r.as_ref(), g.as_ref(), b.as_ref());
    std::array::from_fn(|k| {
        if k < L::N {
            r[k] as u32 | (g[k] as u32) << 8 | (b[k] as u32) << 16 | 0xff00_0000
        } else {
            0
        }
    })
}

/// The colour of a packed RGBA8 pixel.
fn unpack(px: u32) -> Vec3 {
    let [r, g, b, _] = px.to_le_bytes();
    Vec3::new(r as f32, g as f32, b as f32) / 255.0
}

/// Where one tile's results go in the frame: the tile's column and size, and the band's buffers (of
/// an image `width` pixels wide) starting at the tile's first row; `depth` and `object` are empty
/// when the frame has no such buffers.
pub struct TileOut<'b> {
    pub x0: u32,
    pub w: u32,
    pub rows: u32,
    pub width: u32,
    pub rgba: &'b mut [u8],
    pub depth: &'b mut [f32],
    pub object: &'b mut [u32],
}

impl<'a> Shader<'a> {
    pub fn new(
        scene: &Scene,
        field: &'a Field,
        debug: DebugView,
        effects: super::Effects,
    ) -> Shader<'a> {
        let lighting = scene.env.lighting;
        let sky = match scene.env.fog {
            Some(f) => f.color,
            None => scene.env.background,
        };
        Shader {
            lighting,
            effects,
            sky_linear: sky,
            sky: if lighting.srgb {
                sky.to_array().map(super::srgb::encode).into()
            } else {
                sky
            },
            fog: scene.env.fog,
            field,
            debug,
        }
    }

    /// The fog, if the scene has one and it shows (so a surface's colour depends on its depth).
    pub fn fog(&self) -> Option<Fog> {
        self.fog.filter(|_| self.debug != DebugView::Normals)
    }

    /// Colour of a traced surface point of object `who` with normal `n` at ray distance `t`, in
    /// sun visibility `shadow` and ambient visibility `ao` (or the normal as a colour, in the normals
    /// debug view), encoded for display.
    #[inline]
    pub fn surface(&self, who: crate::field::Local, n: Vec3, t: f32, shadow: f32, ao: f32) -> Vec3 {
        let m = &self.field.objects[who as usize].material;
        let v = |p: Vec3| V3::new(p.x, p.y, p.z);
        let c = self.surface_lanes(v(m.color), m.emissive, v(n), t, (shadow, ao));
        Vec3::new(c.x, c.y, c.z)
    }

    /// [`Shader::surface`] for one point per lane, given each lane's material colour and emission
    /// and its `(shadow, ao)`: the same operations in the same order, so every lane equals the
    /// scalar colour bit for bit.
    #[inline(always)]
    pub fn surface_lanes<L: ShadeLane>(
        &self,
        color: V3<L>,
        emissive: L,
        n: V3<L>,
        t: L,
        light: (L, L),
    ) -> V3<L> {
        self.display_lanes(self.fogged_lanes(self.lit_lanes(color, emissive, n, light), t))
    }

    /// Is the frame drawn shaded (not a debug view)?
    pub fn shaded(&self) -> bool {
        self.debug == DebugView::Shaded
    }

    /// A linear colour as the frame shows it: sRGB-encoded (with half a level for rounding), or as
    /// it is for a level with the linear look and in the normals view.
    #[inline(always)]
    pub fn display_lanes<L: ShadeLane>(&self, c: V3<L>) -> V3<L> {
        if !self.lighting.srgb || self.debug == DebugView::Normals {
            return c;
        }
        let e = super::srgb::encode_lanes;
        V3::new(e(c.x), e(c.y), e(c.z))
    }

    /// The linear colour a shaded frame's pixel of levels `rgb` shows: the inverse of
    /// [`Shader::display_lanes`] and the truncation to levels (a linear-look level `b` stands for
    /// `(b + ½) / 255`, the middle of what truncates to it).
    pub fn linear_of(&self, rgb: [u8; 3]) -> Vec3 {
        if self.lighting.srgb {
            rgb.map(super::srgb::decode_byte).into()
        } else {
            rgb.map(|b| (b as f32 + 0.5) / 255.0).into()
        }
    }

    /// The lit colour of a surface before fog (or the normal as a colour, in the normals view), with
    /// shadow estimate `shadow` (see [`super::march::light::visibility`]) and ambient visibility `ao`.
    #[inline(always)]
    pub fn lit_lanes<L: ShadeLane>(
        &self,
        color: V3<L>,
        emissive: L,
        n: V3<L>,
        (shadow, ao): (L, L),
    ) -> V3<L> {
        let k = L::splat;
        if self.debug == DebugView::Normals {
            return V3::new(
                n.x * k(0.5) + k(0.5),
                n.y * k(0.5) + k(0.5),
                n.z * k(0.5) + k(0.5),
            );
        }
        let l = &self.lighting;
        let sun = V3::new(k(l.sun.x), k(l.sun.y), k(l.sun.z));
        let b = if self.effects.shadows || self.effects.ao {
            let sun_light = super::march::light::visibility(shadow);
            (k(l.ambient) * ao + k(l.diffuse) * sun_light * n.dot(sun).max(k(0.0))).min(k(1.0))
        } else {
            // (The seed demo's expression, kept as it was so its images stay bit for bit.)
            (k(l.ambient) + k(l.diffuse) * n.dot(sun).max(k(0.0))).min(k(1.0))
        };
        color * (b + emissive)
    }

    /// A lit colour `c` seen at ray distance `t`, through the fog (if any; not in the normals view).
    #[inline(always)]
    pub fn fogged_lanes<L: ShadeLane>(&self, c: V3<L>, t: L) -> V3<L> {
        let k = L::splat;
        match self.fog {
            Some(f) if self.debug != DebugView::Normals => {
                // `c.lerp(fog, s)` as glam spells it: c·(1 − s) + fog·s.
                let e = exp(-k(f.density) * t);
                let s = k(1.0) - e;
                let (w, fc) = (k(1.0) - s, f.color);
                V3::new(
                    c.x * w + k(fc.x) * s,
                    c.y * w + k(fc.y) * s,
                    c.z * w + k(fc.z) * s,
                )
            }
            _ => c,
        }
    }

    /// Write sky (and misses, where the frame has depth and object buffers) into `out`'s columns.
    pub fn fill_sky(&self, out: TileOut) {
        let (tw, w) = (out.w as usize, out.width as usize);
        let sky = pack(self.sky).to_le_bytes();
        for y in 0..out.rows as usize {
            let o = y * w + out.x0 as usize;
            if !out.depth.is_empty() {
                out.depth[o..o + tw].fill(f32::INFINITY);
                out.object[o..o + tw].fill(super::Frame::MISS);
            }
            for px in out.rgba[o * 4..(o + tw) * 4].chunks_exact_mut(4) {
                px.copy_from_slice(&sky);
            }
        }
    }

    /// Write the tile whose G-buffer is `gb` into `out`: row copies, a debug view, or sky for a tile
    /// that meets no object.
    pub fn resolve_tile(&self, gb: &GBuffer, out: TileOut) {
        let (tw, w) = (out.w as usize, out.width as usize);
        if gb.sky_only {
            self.fill_sky(out);
            return;
        }
        for y in 0..out.rows as usize {
            let g = gb.index(0, y as u32);
            let o = y * w + out.x0 as usize;
            if !out.depth.is_empty() {
                out.depth[o..o + tw].copy_from_slice(&gb.t[g..g + tw]);
                out.object[o..o + tw].copy_from_slice(&gb.object[g..g + tw]);
            }
            let row = &gb.rgba[g..g + tw];
            if matches!(self.debug, DebugView::Shaded | DebugView::Normals) {
                // Packed little-endian RGBA8 is the frame's byte order on little-endian targets.
                #[cfg(target_endian = "little")]
                copy_row(
                    &mut out.rgba[o * 4..(o + tw) * 4],
                    bytemuck::cast_slice(row),
                );
                #[cfg(not(target_endian = "little"))]
                for (px, c) in out.rgba[o * 4..(o + tw) * 4].chunks_exact_mut(4).zip(row) {
                    px.copy_from_slice(&c.to_le_bytes());
                }
                continue;
            }
            let px = out.rgba[o * 4..(o + tw) * 4].chunks_exact_mut(4);
            for (k, (px, &c)) in px.zip(row).enumerate() {
                let i = g + k;
                let c = match self.debug {
                    DebugView::Patches if gb.interpolated[i] => {
                        pack(unpack(c) * 0.5 + Vec3::new(0.0, 0.5, 0.0))
                    }
                    DebugView::Steps => pack(heat(gb.steps[i] as f32 / super::HEAT_FULL_STEPS)),
                    DebugView::Objects => {
                        pack(heat(gb.objects[i] as f32 / super::HEAT_FULL_OBJECTS))
                    }
                    _ => c,
                };
                px.copy_from_slice(&c.to_le_bytes());
            }
        }
    }
}

/// `dst.copy_from_slice(src)`, with a whole tile's row (32 pixels) spelt out: a copy of unknown
/// length is a call to `memmove` per row, this one four vector moves.
#[inline(always)]
fn copy_row(dst: &mut [u8], src: &[u8]) {
    match (
        <&mut [u8; 128]>::try_from(&mut *dst),
        <&[u8; 128]>::try_from(src),
    ) {
        (Ok(d), Ok(s)) => *d = *s,
        _ => dst.copy_from_slice(src),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_within_3e7_of_the_library_and_equal_on_every_lane_type() {
        for i in 0..=40_000 {
            let x = -87.0 + i as f32 * (175.0 / 40_000.0);
            let (got, want) = (exp(x), x.exp());
            let rel = ((got as f64 - want as f64) / want as f64).abs() as f32;
            assert!(rel <= 3e-7, "exp({x}) = {got}, library {want}");
            let bits = got.to_bits();
            assert!(exp(f32x4::splat(x))
                .to_array()
                .iter()
                .all(|v| v.to_bits() == bits));
            assert!(exp(f32x16::splat(x))
                .to_array()
                .iter()
                .all(|v| v.to_bits() == bits));
        }
        // Clamped outside the range, never infinite or NaN.
        assert!(exp(-1e9f32) > 0.0 && exp(1e9f32).is_finite());
    }
}
