//! Silhouette anti-aliasing: extra samples where the image has an edge, and nowhere else.
//!
//! After a frame is marched, a pixel is an *edge* where its colour differs from a neighbour's by
//! more than [`EDGE_CONTRAST`] levels in some channel: silhouettes, material boundaries and creases,
//! which is where one sample per pixel steps (and where the marcher's quads split; flat interiors,
//! which patches fill, have no such contrast). Each edge pixel traces [`SUBSAMPLES`] rays on a
//! rotated grid (offsets ±1/8, ±3/8 of a pixel) as one four-lane packet, lit as traced pixels are
//! (shadows and occlusion included), with half a pixel's hit epsilon, and shows their mean,
//! averaged in linear light, in place of its own sample (whose epsilon draws a silhouette about
//! that much too wide: mixing it in kept the turned seed solid at 37.4 dB from a 4x4-supersampled
//! image). Every
//! other pixel keeps its one sample, so the image gets closer to a supersampled one without
//! blurring what has no edge. Four edge pixels' rays go together as one sixteen-lane packet, and
//! each block of 8x8 pixels with edges first marches its own cone, from whose stop its rays start.
//! On the turned seed solid (1280x720) the packets took anti-aliasing from 326.66M to 287.14M
//! instructions per frame (70.02M without it; x86-64-v3, where sixteen lanes are two registers)
//! and from 32.0 to 20–28 ms a frame (8.0 ms without; 2 threads, native build) at 45.04 dB from a
//! 4x4-supersampled image (45.06 before); the blocks' cones then 1.385 → 1.175 evaluations and
//! 0.818 → 0.602 steps per pixel, 287.14M → 281.24M instructions, 45.14 dB.

use super::cone::{Quad, Span};

use super::{FrameCtx, GBuffer, Marcher, MAX_LANES};
use crate::primitive::V3;
use crate::render::shade::pack;
use crate::render::TileStats;
use glam::Vec3;

/// A neighbour differing by more than this many levels in some channel makes both edge pixels.
pub const EDGE_CONTRAST: u8 = 8;

/// Rays per edge pixel (in place of its own).
pub const SUBSAMPLES: usize = 4;

/// The extra rays' hit epsilon, as a fraction of a pixel ray's.
const SUBSAMPLE_EPS: f32 = 0.5;

/// Edge pixels are resampled block by block, each block of at most this many pixels a side marching
/// its own cone first.
const BLOCK: u32 = 8;

/// The rotated grid's offsets from the pixel centre.
const OFFSETS: [(f32, f32); SUBSAMPLES] = [
    (0.125, -0.375),
    (0.375, 0.125),
    (-0.125, 0.375),
    (-0.375, -0.125),
];

/// The pixels `x0..x0+w, y0..y0+h` grown by one on every side (within the image's top-left edge):
/// the extra rays reach half a pixel beyond their pixels.
fn widened(x0: u32, y0: u32, w: u32, h: u32) -> (u32, u32, u32, u32) {
    let (qx, qy) = (x0.saturating_sub(1), y0.saturating_sub(1));
    (qx, qy, w + 1 + (x0 - qx), h + 1 + (y0 - qy))
}

/// Mark the edge pixels of the rows `y0..y0 + rows` (of an image `w` pixels wide and `h` high,
/// RGBA8 `rgba`) in `out` (one flag per pixel of those rows).
///
/// Row by row, as runs of bytes the compiler turns into vector instructions: each channel's
/// contrast with the right and the lower neighbour, then each pixel's flag from its own pair and
/// its left and upper neighbours' (a closure per pixel and neighbour cost 174 instructions a pixel,
/// more than all the extra rays together).
pub fn edges(rgba: &[u8], (w, h): (u32, u32), y0: u32, out: &mut [bool]) {
    let (w, h) = (w as usize, h as usize);
    let row = |y: usize| &rgba[4 * w * y..4 * w * (y + 1)];
    // Per pixel, whether it differs from the pixel at the same place of another row (`down`), or
    // from the one to its right (`right`, the last pixel's never).
    let mut bytes = vec![0u8; 4 * w];
    let mut up = vec![false; w];
    let mut down = vec![false; w];
    let mut right = vec![false; w];
    let y0 = y0 as usize;
    if y0 > 0 {
        contrast(row(y0 - 1), row(y0), &mut bytes, &mut up);
    }
    for (r, flags) in out.chunks_mut(w).enumerate() {
        let y = y0 + r;
        let here = row(y);
        if y + 1 < h {
            contrast(here, row(y + 1), &mut bytes, &mut down);
        } else {
            down.fill(false);
        }
        contrast(&here[..4 * (w - 1)], &here[4..], &mut bytes, &mut right[..w - 1]);
        flags[0] = up[0] | down[0] | right[0];
        for x in 1..w {
            flags[x] = up[x] | down[x] | right[x] | right[x - 1];
        }
        std::mem::swap(&mut up, &mut down);
    }
}

/// Whether each pixel of `a` differs from the pixel at the same index of `b` (rows of RGBA8) by
/// more than [`EDGE_CONTRAST`] levels in some colour channel, into `out`, with `bytes` as scratch.
fn contrast(a: &[u8], b: &[u8], bytes: &mut [u8], out: &mut [bool]) {
    let bytes = &mut bytes[..a.len()];
    for ((o, &p), &q) in bytes.iter_mut().zip(a).zip(b) {
        *o = u8::from(p.abs_diff(q) > EDGE_CONTRAST);
    }
    for (o, px) in out.iter_mut().zip(bytes.chunks_exact(4)) {
        // Alpha (the fourth byte) is no colour.
        *o = u32::from_le_bytes([px[0], px[1], px[2], px[3]]) & 0x00ff_ffff != 0;
    }
}

impl FrameCtx<'_> {
    /// Resample the edge pixels (`edge(x, y)`) of the tile at `(x0, y0)` of `w × h` pixels, whose
    /// colours are the rows of `rgba` (of an image `width` pixels wide, starting at the tile's
    /// first row), with `gb` as scratch.
    pub fn resample_tile(
        &self,
        (x0, y0, w, h): (u32, u32, u32, u32),
        edge: impl Fn(u32, u32) -> bool,
        rgba: &mut [u8],
        width: u32,
        gb: &mut GBuffer,
    ) -> TileStats {
        gb.reset();
        // The extra rays hit within their own footprint's epsilon, half a pixel's: with the
        // pixel's, a silhouette stays as much too wide as one sample draws it.
        let sub = FrameCtx {
            quality: crate::render::Quality {
                eps_scale: self.quality.eps_scale * SUBSAMPLE_EPS,
                ..self.quality
            },
            light: self.light,
            ..*self
        };
        let ctx = &sub;
        // The tile's cone, a pixel wider on every side (the extra rays reach half a pixel out).
        let (qx, qy, qw, qh) = widened(x0, y0, w, h);
        let candidates = ctx.candidates((qx, qy, qw, qh), None);
        let mut m = Marcher {
            ctx,
            gb,
            x0,
            y0,
            lists: Default::default(),
            sky: pack(self.shader.sky),
            stats: TileStats::default(),
        };
        let quad = Quad::new(&ctx.view, qx, qy, qw, qh, 0);
        let group = m.lists.start(&candidates);
        let span = m.lists.narrow(ctx, &group, &quad, true);
        m.prepare_light(&quad, &span);
        // Edge pixels four at a time: their sixteen rays as one packet, from the span of the
        // block of the tile they lie in.
        const BATCH: usize = MAX_LANES / SUBSAMPLES;
        let flush = |m: &mut Marcher, batch: &[(u32, u32)], rgba: &mut [u8], span: &Span| {
            let mut pts = [(0.0, 0.0); MAX_LANES];
            for (j, &(x, y)) in batch.iter().enumerate() {
                for (k, (dx, dy)) in OFFSETS.into_iter().enumerate() {
                    pts[j * SUBSAMPLES + k] = (x as f32 + 0.5 + dx, y as f32 + 0.5 + dy);
                }
            }
            let colours = m.sample_points(&pts[..batch.len() * SUBSAMPLES], span);
            for (j, &(x, y)) in batch.iter().enumerate() {
                let sum: Vec3 = colours[j * SUBSAMPLES..(j + 1) * SUBSAMPLES].iter().sum();
                let c = sum / SUBSAMPLES as f32;
                let c = self.shader.display_lanes(V3::new(c.x, c.y, c.z));
                let o = 4 * ((y - y0) as usize * width as usize + x as usize);
                rgba[o..o + 4].copy_from_slice(&pack(Vec3::new(c.x, c.y, c.z)).to_le_bytes());
            }
            m.stats.traced += (batch.len() * SUBSAMPLES) as u64;
        };
        let mut edges = Vec::with_capacity((BLOCK * BLOCK) as usize);
        for by in (y0..y0 + h).step_by(BLOCK as usize) {
            for bx in (x0..x0 + w).step_by(BLOCK as usize) {
                let (bw, bh) = (BLOCK.min(x0 + w - bx), BLOCK.min(y0 + h - by));
                edges.clear();
                edges.extend(
                    (by..by + bh)
                        .flat_map(|y| (bx..bx + bw).map(move |x| (x, y)))
                        .filter(|&(x, y)| edge(x, y)),
                );
                if edges.is_empty() {
                    continue;
                }
                // The block's cone, a pixel wider on every side (as the tile's), narrowed and
                // marched: its rays start where it stops rather than where the tile's did (edge
                // rays graze the silhouettes they sample, and from the tile's start spent most
                // of their steps getting there).
                let (qx, qy, qw, qh) = widened(bx, by, bw, bh);
                let block = Quad::new(&ctx.view, qx, qy, qw, qh, 0);
                let start = m.lists.arena.len();
                let mut bspan = m.lists.narrow(ctx, &span, &block, true);
                let missed = m.march(&block, &mut bspan).is_none();
                let from = if missed { &span } else { &bspan };
                for batch in edges.chunks(BATCH) {
                    flush(&mut m, batch, rgba, from);
                }
                m.lists.arena.truncate(start);
                m.lists.exits.truncate(start);
            }
        }
        m.stats
    }
}

#[cfg(test)]
mod tests {
    use super::{edges, EDGE_CONTRAST};

    /// The rule as written: a pixel is an edge where some channel of a neighbour's colour differs
    /// from its own by more than the contrast.
    fn edges_by_rule(rgba: &[u8], (w, h): (usize, usize)) -> Vec<bool> {
        let px = |x: usize, y: usize| &rgba[4 * (y * w + x)..4 * (y * w + x) + 3];
        let differ = |a: &[u8], b: &[u8]| (0..3).any(|c| a[c].abs_diff(b[c]) > EDGE_CONTRAST);
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let c = px(x, y);
                (x + 1 < w && differ(c, px(x + 1, y)))
                    || (x > 0 && differ(c, px(x - 1, y)))
                    || (y + 1 < h && differ(c, px(x, y + 1)))
                    || (y > 0 && differ(c, px(x, y - 1)))
            })
            .collect()
    }

    #[test]
    fn edges_follow_the_rule_band_by_band() {
        let (w, h) = (37usize, 23usize);
        // Levels near one another (so some neighbours differ by just the contrast, some by one
        // more) and alpha that varies (it must not count).
        let mut state = 0x2545_f491_u32;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state
        };
        let rgba: Vec<u8> = (0..w * h)
            .flat_map(|_| {
                let r = next();
                let base = 100 + (r % 3) as u8 * (EDGE_CONTRAST / 2 + 1);
                let c = |k: u32| if r >> (8 + k) & 7 == 0 { base + EDGE_CONTRAST } else { base };
                [c(0), c(3), c(6), (r >> 24) as u8]
            })
            .collect();
        let want = edges_by_rule(&rgba, (w, h));
        assert!(want.iter().any(|&e| e) && want.iter().any(|&e| !e));
        for band in [1, 4, 23] {
            let mut got = vec![false; w * h];
            for (b, out) in got.chunks_mut(band * w).enumerate() {
                edges(&rgba, (w as u32, h as u32), (b * band) as u32, out);
            }
            assert_eq!(got, want, "bands of {band} rows");
        }
    }
}
