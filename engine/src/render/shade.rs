//! Flat shading and the debug views.
//!
//! Lighting is `colour × min(1, ambient + diffuse · max(0, n · sun)) + emissive · colour`, then exponential
//! fog by distance, clamped and truncated to 8 bits (no gamma), as in the seed demo. The marcher lights
//! each pixel it traces with [`Shader::surface`], or a packet's pixels with [`Shader::surface_lanes`]
//! and [`pack_lanes`] (the same lane code), so a patch's corners are lit once and the patch
//! interpolates their colours, as the seed demo does; [`Shader::resolve_tile`] then copies a tile's
//! RGBA8 rows, depth and object ids into the frame, or draws a counter-based debug view.

use super::march::GBuffer;
use super::packet::{Packet, MAX_LANES};
use super::DebugView;
use crate::field::Field;
use crate::primitive::{Lane, V3};
use crate::scene::{Fog, Lighting, Scene};
use glam::Vec3;
use wide::f32x4;

pub struct Shader<'a> {
    lighting: Lighting,
    /// What a miss shows: the background, or the fog colour with fog.
    pub sky: Vec3,
    fog: Option<Fog>,
    field: &'a Field,
    debug: DebugView,
}

/// Blue → green → red ramp for `x ∈ [0, 1]`.
fn heat(x: f32) -> Vec3 {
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
    pub fn new(scene: &Scene, field: &'a Field, debug: DebugView) -> Shader<'a> {
        Shader {
            lighting: scene.env.lighting,
            sky: match scene.env.fog {
                Some(f) => f.color,
                None => scene.env.background,
            },
            fog: scene.env.fog,
            field,
            debug,
        }
    }

    /// Colour of a traced surface point of object `who` with normal `n` at ray distance `t` (or the
    /// normal as a colour, in the normals debug view).
    #[inline]
    pub fn surface(&self, who: crate::field::Local, n: Vec3, t: f32) -> Vec3 {
        let m = &self.field.objects[who as usize].material;
        let v = |p: Vec3| V3::new(p.x, p.y, p.z);
        let c = self.surface_lanes(v(m.color), m.emissive, v(n), t);
        Vec3::new(c.x, c.y, c.z)
    }

    /// [`Shader::surface`] for one point per lane, given each lane's material colour and emission:
    /// the same operations in the same order, so every lane equals the scalar colour bit for bit.
    #[inline(always)]
    pub fn surface_lanes<L: Lane>(&self, color: V3<L>, emissive: L, n: V3<L>, t: L) -> V3<L> {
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
        let b = (k(l.ambient) + k(l.diffuse) * n.dot(sun).max(k(0.0))).min(k(1.0));
        let c = color * (b + emissive);
        match self.fog {
            Some(f) => {
                // `c.lerp(fog, s)` as glam spells it: c·(1 − s) + fog·s.
                let e = L::per_lane(t, t, t, |t, _, _| (-f.density * t).exp());
                let s = k(1.0) - e;
                let (w, fc) = (k(1.0) - s, f.color);
                V3::new(
                    c.x * w + k(fc.x) * s,
                    c.y * w + k(fc.y) * s,
                    c.z * w + k(fc.z) * s,
                )
            }
            None => c,
        }
    }

    /// Write the tile whose G-buffer is `gb` into `out`: row copies, or a debug view.
    pub fn resolve_tile(&self, gb: &GBuffer, out: TileOut) {
        let (tw, w) = (out.w as usize, out.width as usize);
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
                out.rgba[o * 4..(o + tw) * 4].copy_from_slice(bytemuck::cast_slice(row));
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
                    DebugView::Steps => pack(heat(gb.steps[i] as f32 / 64.0)),
                    DebugView::Objects => pack(heat(gb.objects[i] as f32 / 16.0)),
                    _ => c,
                };
                px.copy_from_slice(&c.to_le_bytes());
            }
        }
    }
}
