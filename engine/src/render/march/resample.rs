//! Silhouette anti-aliasing: extra samples where the image has an edge, and nowhere else.
//!
//! After a frame is marched, a pixel is an *edge* where its colour differs from a neighbour's by
//! more than [`EDGE_CONTRAST`] levels in some channel: silhouettes, material boundaries and creases,
//! which is where one sample per pixel steps (and where the marcher's quads split; flat interiors,
//! which patches fill, have no such contrast). [`Edges::find`] marks them as bits, a `u64` per 8x8
//! pixels, from each row's contrasts computed over runs of bytes (vector instructions).
//!
//! Each edge pixel then shows the mean, in linear light, of four samples at the midpoints of its
//! sides: a side it shares with another edge pixel is traced, once for both (once in each tile
//! where the two lie in different tiles); a side toward a pixel
//! that is no edge takes the pixel's own colour (the two differ by no more than the contrast).
//! Sample rays are lit as traced pixels are (shadows and occlusion included), hit within a
//! quarter of a pixel ray's epsilon, and start where the cone of their tile (a pixel wider on
//! every side) stopped; where that cone passes everything they all show the sky untraced. Every
//! other pixel keeps its one sample, so the image gets closer to a supersampled one without
//! blurring what has no edge.
//!
//! Why so, on the seed solid turned by `rotate_x(-48.7).rotate_z(-34.1)` at 1280x720 (x86-64-v3,
//! one thread; dB against a 4x4-supersampled `sphere` image, 36.3 dB without anti-aliasing).
//! Before, each edge pixel traced four rays of its own on a rotated grid (offsets ±1/8, ±3/8) with
//! half a pixel ray's epsilon, from its 8x8 block's cone: 280.3M instructions per frame against
//! 70.0M without (2.7x the frame time), 45.14 dB. Of the 210M, 160M went to finding the edge
//! pixels with a closure per pixel and neighbour (174 instructions a pixel); as runs of bytes,
//! 130.0M and the same image. Sharing the sides' samples takes 1.43 rays per edge pixel instead of
//! four (19657 for 13772 edge pixels), and the epsilon decided the accuracy more than the count
//! did: a ray hits where it passes within its epsilon of a surface, so a silhouette grows by about
//! that much (the frame's own samples draw it up to a pixel too wide). With half a pixel ray's
//! epsilon the shared sides gave 43.9 dB, a quarter 45.5 dB, an eighth 45.1, a sixteenth 44.8, a
//! whole one 38.0; a fifth ray at the pixel's centre 45.3 dB (the centre's sample added nothing the
//! sides lacked). One cone per 32-pixel tile cost 3.7M fewer instructions than one per 8x8 block
//! (whose handful of rays no longer repaid a march each) and 6.3M fewer than none. Tried and
//! dropped: sides between two edge pixels of like colour taking the pixel's colour rather than a
//! ray, 4.4M fewer for 43.0 dB (the frame's too-wide silhouette pixels keep their colour then);
//! a contrast of 32 rather than 8, 5.8M fewer for 43.9 dB (24: 1.0M fewer, 45.0 dB). Now 94.4M
//! instructions against 70.1M (1.35x), 45.46 dB; in 15 rounds alternating with the code before
//! (9 frames a run, 2 threads), 3.99 against 2.96 ms a frame (1.35x), where it took 8.18 against
//! 3.07 ms (2.67x).

use super::cone::Quad;

use super::{FrameCtx, GBuffer, Marcher, MAX_LANES};
use crate::primitive::V3;
use crate::render::shade::pack;
use crate::render::TileStats;
use glam::Vec3;
use rayon::prelude::*;

/// A neighbour differing by more than this many levels in some channel makes both edge pixels.
pub const EDGE_CONTRAST: u8 = 8;

/// The extra rays' hit epsilon, as a fraction of a pixel ray's.
const SUBSAMPLE_EPS: f32 = 0.25;

/// The colour bytes of a pixel's word (alpha is no colour).
const COLOUR: u32 = u32::from_ne_bytes([0xff, 0xff, 0xff, 0]);

/// The side of the square blocks of pixels whose edge flags are one `u64`.
const BLOCK: usize = 8;

/// The pixels `x0..x0+w, y0..y0+h` grown by one on every side (within the image's top-left edge):
/// the extra rays reach half a pixel beyond their pixels.
fn widened(x0: u32, y0: u32, w: u32, h: u32) -> (u32, u32, u32, u32) {
    let (qx, qy) = (x0.saturating_sub(1), y0.saturating_sub(1));
    (qx, qy, w + 1 + (x0 - qx), h + 1 + (y0 - qy))
}

/// The edge pixels of an image: one bit per pixel, in blocks of [`BLOCK`]² pixels (a `u64` each,
/// bit `BLOCK · row + column` within the block), the blocks row by row.
pub struct Edges {
    size: (u32, u32),
    blocks_x: usize,
    bits: Vec<u64>,
}

impl Edges {
    /// The edge pixels of the RGBA8 image `rgba` of `size` pixels, found on all threads.
    ///
    /// Row by row, as runs of bytes the compiler makes vector instructions of: each channel's
    /// contrast with the right and the lower neighbour, then each pixel's flag from its own pair
    /// and its left and upper neighbours' (a closure per pixel and neighbour cost 174
    /// instructions a pixel, more than all the extra rays together).
    pub fn find(rgba: &[u8], size: (u32, u32)) -> Edges {
        let (w, h) = (size.0 as usize, size.1 as usize);
        let blocks_x = w.div_ceil(BLOCK);
        let mut bits = vec![0u64; blocks_x * h.div_ceil(BLOCK)];
        let row = |y: usize| &rgba[4 * w * y..4 * w * (y + 1)];
        // Per pixel, the channels (a byte each, nonzero where they differ) in which it differs
        // from the pixel above (`up`), below (`down`) and to its right (`right`, the last
        // pixel's never), and whether it is an edge pixel (`flags`, 1 where it is).
        let scratch = || ([0, 1, 2].map(|_| vec![0u32; w]), vec![0u8; w]);
        bits.par_chunks_mut(blocks_x).enumerate().for_each_init(
            scratch,
            |([up, down, right], flags), (by, out)| {
                let y0 = by * BLOCK;
                if y0 > 0 {
                    contrast(row(y0 - 1), row(y0), up);
                }
                out.fill(0);
                for r in 0..BLOCK.min(h - y0) {
                    let y = y0 + r;
                    let here = row(y);
                    if y + 1 < h {
                        contrast(here, row(y + 1), down);
                    } else {
                        down.fill(0);
                    }
                    contrast(&here[..4 * (w - 1)], &here[4..], &mut right[..w - 1]);
                    right[w - 1] = 0;
                    flags[0] = u8::from((up[0] | down[0] | right[0]) & COLOUR != 0);
                    // Slices of one length, so the loop has no bounds checks and is vectorised.
                    let n = w - 1;
                    let (u, d, rt, l) = (&up[1..], &down[1..], &right[1..], &right[..n]);
                    let f = &mut flags[1..];
                    for i in 0..n {
                        f[i] = u8::from((u[i] | d[i] | rt[i] | l[i]) & COLOUR != 0);
                    }
                    let (runs, rest) = flags.as_chunks::<BLOCK>();
                    for (o, run) in out.iter_mut().zip(runs) {
                        // Each byte's bit carried to the top byte, in place `i` for byte `i`.
                        let bits =
                            u64::from_le_bytes(*run).wrapping_mul(0x0102_0408_1020_4080) >> 56;
                        *o |= bits << (BLOCK * r);
                    }
                    if let (Some(o), false) = (out.last_mut(), rest.is_empty()) {
                        let bits = rest
                            .iter()
                            .enumerate()
                            .fold(0, |m, (i, &f)| m | u64::from(f) << i);
                        *o |= bits << (BLOCK * r);
                    }
                    std::mem::swap(up, down);
                }
            },
        );
        Edges {
            size,
            blocks_x,
            bits,
        }
    }

    /// Is the pixel at `(x, y)` an edge pixel (`false` outside the image)?
    #[inline]
    pub fn at(&self, x: i64, y: i64) -> bool {
        let (w, h) = (self.size.0 as i64, self.size.1 as i64);
        if x < 0 || y < 0 || x >= w || y >= h {
            return false;
        }
        let (x, y) = (x as usize, y as usize);
        let block = self.bits[y / BLOCK * self.blocks_x + x / BLOCK];
        block >> (BLOCK * (y % BLOCK) + x % BLOCK) & 1 != 0
    }

    /// The edge pixels of the rectangle `(x0, y0, w, h)`, row by row within blocks of
    /// [`BLOCK`]², into `out`.
    pub fn within(&self, (x0, y0, w, h): (u32, u32, u32, u32), out: &mut Vec<(u32, u32)>) {
        out.clear();
        let (x1, y1) = ((x0 + w) as usize, (y0 + h) as usize);
        for by in y0 as usize / BLOCK..y1.div_ceil(BLOCK) {
            // The rows of this block row inside the rectangle.
            let (ra, rb) = ((y0 as usize).max(by * BLOCK), y1.min(by * BLOCK + BLOCK));
            let rows = (!0u64 >> (64 - BLOCK * (rb - ra))) << (BLOCK * (ra - by * BLOCK));
            for bx in x0 as usize / BLOCK..x1.div_ceil(BLOCK) {
                let (ca, cb) = ((x0 as usize).max(bx * BLOCK), x1.min(bx * BLOCK + BLOCK));
                let run = (0xffu64 >> (BLOCK - (cb - ca))) << (ca - bx * BLOCK);
                let cols = run * 0x0101_0101_0101_0101;
                let mut m = self.bits[by * self.blocks_x + bx] & rows & cols;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    out.push((
                        (bx * BLOCK + i % BLOCK) as u32,
                        (by * BLOCK + i / BLOCK) as u32,
                    ));
                }
            }
        }
    }
}

/// The colour channels in which each pixel of `a` differs from the pixel at the same index of
/// `b` (rows of RGBA8) by more than [`EDGE_CONTRAST`] levels: per pixel a word of a byte per
/// channel, nonzero where it does, into `out` (its alpha byte is no channel: see [`COLOUR`]).
fn contrast(a: &[u8], b: &[u8], out: &mut [u32]) {
    let bytes: &mut [u8] = bytemuck::cast_slice_mut(out);
    for ((o, &p), &q) in bytes.iter_mut().zip(a).zip(b) {
        *o = p.abs_diff(q).saturating_sub(EDGE_CONTRAST);
    }
}

/// No second pixel: a sample on the side of a tile's edge pixel whose neighbour lies in
/// another tile.
const NONE: u32 = u32::MAX;

/// What resampling a tile keeps from tile to tile (so a band's tiles allocate it once).
#[derive(Default)]
pub struct Scratch {
    /// The tile's edge pixels.
    pixels: Vec<(u32, u32)>,
    /// Per pixel of the tile, its index in `pixels` ([`NONE`] for all others, between tiles).
    slot: Vec<u32>,
    /// The samples, and the indices in `pixels` of the one or two pixels each belongs to.
    pts: Vec<(f32, f32)>,
    owners: Vec<(u32, u32)>,
    /// Per edge pixel, the sum of its samples and how many.
    sums: Vec<(Vec3, u8)>,
}

impl FrameCtx<'_> {
    /// Resample the edge pixels (`edges`) of the tile at `(x0, y0)` of `w × h` pixels, whose
    /// colours are the rows of `rgba` (of the image's width, starting at the tile's first row),
    /// with `gb` and `scratch` as scratch.
    pub fn resample_tile(
        &self,
        (x0, y0, w, h): (u32, u32, u32, u32),
        edges: &Edges,
        rgba: &mut [u8],
        gb: &mut GBuffer,
        scratch: &mut Scratch,
    ) -> TileStats {
        let Scratch {
            pixels,
            slot,
            pts,
            owners,
            sums,
        } = scratch;
        edges.within((x0, y0, w, h), pixels);
        if pixels.is_empty() {
            return TileStats::default();
        }
        gb.reset();
        // The extra rays hit within a quarter of a pixel ray's epsilon: a silhouette grows by
        // about its rays' epsilon.
        let sub = FrameCtx {
            quality: crate::render::Quality {
                eps_scale: self.quality.eps_scale * SUBSAMPLE_EPS,
                ..self.quality
            },
            light: self.light,
            ..*self
        };
        let ctx = &sub;
        // The tile's cone, a pixel wider on every side (the samples lie on its pixels' sides).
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
        let mut span = m.lists.narrow(ctx, &group, &quad, true);
        m.prepare_light(&quad, &span);
        // The samples: the midpoint of each side two edge pixels share, once, with the pixels
        // (their indices in `pixels`) whose means it enters.
        let index = |x: u32, y: u32| ((y - y0) * w + (x - x0)) as usize;
        if slot.len() < (w * h) as usize {
            slot.resize((w * h) as usize, NONE);
        }
        for (k, &(x, y)) in pixels.iter().enumerate() {
            slot[index(x, y)] = k as u32;
        }
        pts.clear();
        owners.clear();
        for (k, &(x, y)) in pixels.iter().enumerate() {
            let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
            let (xi, yi) = (x as i64, y as i64);
            let other =
                |x: u32, y: u32, inside: bool| if inside { slot[index(x, y)] } else { NONE };
            // The right and lower sides, and the left and upper ones on the tile's border
            // (inside, the pixel there owns them).
            if edges.at(xi + 1, yi) {
                pts.push((fx + 0.5, fy));
                owners.push((k as u32, other(x + 1, y, x + 1 < x0 + w)));
            }
            if edges.at(xi, yi + 1) {
                pts.push((fx, fy + 0.5));
                owners.push((k as u32, other(x, y + 1, y + 1 < y0 + h)));
            }
            if x == x0 && edges.at(xi - 1, yi) {
                pts.push((fx - 0.5, fy));
                owners.push((k as u32, NONE));
            }
            if y == y0 && edges.at(xi, yi - 1) {
                pts.push((fx, fy - 0.5));
                owners.push((k as u32, NONE));
            }
        }
        for &(x, y) in pixels.iter() {
            slot[index(x, y)] = NONE;
        }
        // Per edge pixel: the sum of its sides' samples, and how many.
        sums.clear();
        sums.resize(pixels.len(), (Vec3::ZERO, 0));
        let mut add = |(a, b): (u32, u32), c: Vec3| {
            for k in [a, b] {
                if k != NONE {
                    let s = &mut sums[k as usize];
                    *s = (s.0 + c, s.1 + 1);
                }
            }
        };
        // The tile's cone marched first: its rays start where it stops (edge rays graze the
        // silhouettes they sample, and from the tile's start spent most of their steps getting
        // there), and where it passes everything they all miss.
        if m.march(&quad, &mut span).is_some() {
            for (chunk, who) in pts.chunks(MAX_LANES).zip(owners.chunks(MAX_LANES)) {
                let colours = m.sample_points(chunk, &span);
                for (&o, &c) in who.iter().zip(&colours) {
                    add(o, c);
                }
            }
            m.stats.traced += pts.len() as u64;
        } else {
            for &o in owners.iter() {
                add(o, self.shader.sky_linear);
            }
        }
        // Each edge pixel: the mean of its four sides' samples, where a side's neighbour is no
        // edge pixel its own colour standing in (they differ by no more than the contrast).
        for (&(x, y), &(sum, n)) in pixels.iter().zip(sums.iter()) {
            let o = 4 * ((y - y0) * edges.size.0 + x) as usize;
            let own = self.shader.linear_of([rgba[o], rgba[o + 1], rgba[o + 2]]);
            let c = (sum + (4 - n) as f32 * own) / 4.0;
            let c = self.shader.display_lanes(V3::new(c.x, c.y, c.z));
            rgba[o..o + 4].copy_from_slice(&pack(Vec3::new(c.x, c.y, c.z)).to_le_bytes());
        }
        m.stats
    }
}

#[cfg(test)]
mod tests {
    use super::{Edges, EDGE_CONTRAST};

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
    fn edges_follow_the_rule() {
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
                let c = |k: u32| {
                    if r >> (8 + k) & 7 == 0 {
                        base + EDGE_CONTRAST
                    } else {
                        base
                    }
                };
                [c(0), c(3), c(6), (r >> 24) as u8]
            })
            .collect();
        let want = edges_by_rule(&rgba, (w, h));
        assert!(want.iter().any(|&e| e) && want.iter().any(|&e| !e));
        let edges = Edges::find(&rgba, (w as u32, h as u32));
        let got: Vec<bool> = (0..h as i64)
            .flat_map(|y| (0..w as i64).map(move |x| (x, y)))
            .map(|(x, y)| edges.at(x, y))
            .collect();
        assert_eq!(got, want);
        assert!(!edges.at(-1, 0) && !edges.at(0, h as i64) && !edges.at(w as i64, 0));
        // A rectangle's edge pixels, those of the rule inside it.
        let mut within = Vec::new();
        for rect in [(0, 0, w, h), (3, 5, 17, 9), (8, 8, 8, 8), (30, 20, 7, 3)] {
            edges.within(
                (rect.0 as u32, rect.1 as u32, rect.2 as u32, rect.3 as u32),
                &mut within,
            );
            let mut got: Vec<(usize, usize)> = within
                .iter()
                .map(|&(x, y)| (x as usize, y as usize))
                .collect();
            got.sort_by_key(|&(x, y)| (y, x));
            let want: Vec<(usize, usize)> = (rect.1..rect.1 + rect.3)
                .flat_map(|y| (rect.0..rect.0 + rect.2).map(move |x| (x, y)))
                .filter(|&(x, y)| want[y * w + x])
                .collect();
            assert_eq!(got, want, "{rect:?}");
        }
    }
}
