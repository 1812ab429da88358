//! Flat shading of a tile's G-buffer, and the debug views.
//!
//! `colour × min(1, ambient + diffuse · max(0, n · sun)) + emissive · colour`, then exponential fog by
//! distance, clamped and truncated to 8 bits (no gamma), as in the seed demo.

use super::march::{GBuffer, NO_HIT};
use super::DebugView;
use crate::field::Field;
use crate::render::Frame;
use crate::scene::{Fog, Lighting, Scene};
use crate::shape::Material;
use glam::Vec3;

pub struct Shader<'a> {
    lighting: Lighting,
    background: Vec3,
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

/// Clamp to `0..=1` and truncate to 8 bits, opaque.
#[inline]
fn to_rgba(c: Vec3) -> [u8; 4] {
    let c = c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0;
    [c.x as u8, c.y as u8, c.z as u8, 255]
}

impl<'a> Shader<'a> {
    pub fn new(scene: &Scene, field: &'a Field, debug: DebugView) -> Shader<'a> {
        Shader {
            lighting: scene.env.lighting,
            background: scene.env.background,
            fog: scene.env.fog,
            field,
            debug,
        }
    }

    #[inline]
    fn lit(&self, m: &Material, n: Vec3, t: f32) -> Vec3 {
        let l = &self.lighting;
        let b = (l.ambient + l.diffuse * n.dot(l.sun).max(0.0)).min(1.0);
        let c = m.color * b + m.color * m.emissive;
        match self.fog {
            Some(f) => c.lerp(f.color, 1.0 - (-f.density * t).exp()),
            None => c,
        }
    }

    /// Shade the tile whose G-buffer is `gb` (at column `x0`, `tw × rows` pixels) into the band buffers
    /// of an image `width` pixels wide.
    #[allow(clippy::too_many_arguments)]
    pub fn shade_tile(
        &self,
        gb: &GBuffer,
        x0: u32,
        tw: u32,
        rows: u32,
        width: u32,
        rgba: &mut [u8],
        depth: &mut [f32],
        object: &mut [u32],
    ) {
        let bg = match self.fog {
            Some(f) => f.color,
            None => self.background,
        };
        let bg_px = to_rgba(bg);
        let (tw, w) = (tw as usize, width as usize);
        let plain = matches!(
            self.debug,
            DebugView::Shaded | DebugView::Patches | DebugView::Normals
        );
        for y in 0..rows as usize {
            let g = gb.index(0, y as u32);
            let o = y * w + x0 as usize;
            if plain && gb.who[g..g + tw].iter().all(|&who| who == NO_HIT) {
                // A row of background: fill it in one go.
                for px in rgba[o * 4..(o + tw) * 4].chunks_exact_mut(4) {
                    px.copy_from_slice(&bg_px);
                }
                depth[o..o + tw].fill(f32::INFINITY);
                object[o..o + tw].fill(Frame::MISS);
                continue;
            }
            let out = rgba[o * 4..(o + tw) * 4].chunks_exact_mut(4);
            let rows = depth[o..o + tw]
                .iter_mut()
                .zip(object[o..o + tw].iter_mut());
            for (k, (px, (dep, obj))) in out.zip(rows).enumerate() {
                let i = g + k;
                let who = gb.who[i];
                *dep = gb.t[i];
                if who == NO_HIT && plain {
                    px.copy_from_slice(&bg_px);
                    *obj = Frame::MISS;
                    continue;
                }
                let c = match self.debug {
                    DebugView::Steps => heat(gb.steps[i] as f32 / 64.0),
                    DebugView::Objects => heat(gb.objects[i] as f32 / 16.0),
                    DebugView::Normals => gb.normal[i] * 0.5 + 0.5,
                    DebugView::Shaded | DebugView::Patches => {
                        let m = &self.field.objects[who as usize].material;
                        let c = self.lit(m, gb.normal[i], gb.t[i]);
                        if self.debug == DebugView::Patches && gb.interpolated[i] {
                            c * 0.5 + Vec3::new(0.0, 0.5, 0.0)
                        } else {
                            c
                        }
                    }
                };
                px.copy_from_slice(&to_rgba(c));
                *obj = if who == NO_HIT {
                    Frame::MISS
                } else {
                    self.field.objects[who as usize].scene_id
                };
            }
        }
    }
}
