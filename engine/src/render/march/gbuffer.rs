//! A tile's G-buffer and how traces record into it: the per-pixel results ([`GBuffer`]), the
//! resolved-pixel flags as bits ([`Flags`]), the arrays borrowed once per packet ([`Columns`]) and
//! the frame's switches read once per packet ([`Recorder`]). Every path of the marcher (single
//! rays, packets, patches, miss fills) writes its pixels through these.

use super::cone::Span;
use super::{FrameCtx, NO_HIT};
use crate::field::{Field, Local};
use crate::render::{Frame, Method};
use glam::Vec3;

/// A tile's per-pixel results, indexed `y * side + x` in tile coordinates. `t`, `rgba` and `object`
/// hold every pixel's final values (so writing the tile out is three row copies); `who`, `point`,
/// `normal` and `color` are the traced pixels' results, cached for the quads that reuse them (the
/// patch tests read their hit points rather than recomputing each pixel's direction: 0.96x
/// `cone-lerp` frame time).
pub struct GBuffer {
    pub(super) side: usize,
    pub t: Vec<f32>,
    /// Final colour, RGBA8 packed little-endian.
    pub rgba: Vec<u32>,
    /// Scene index of the object hit, [`Frame::MISS`] for a miss.
    pub object: Vec<u32>,
    pub(super) who: Vec<Local>,
    pub(super) point: Vec<Vec3>,
    pub(super) normal: Vec<Vec3>,
    pub(super) color: Vec<Vec3>,
    /// Shadow estimate and ambient visibility of the traced pixels (for the patch tests).
    pub(super) light: Vec<(f32, f32)>,
    /// The tile's occluders (objects of the occluders' field), when it draws shadows or occlusion.
    pub(super) occluders: super::light::Occluders,
    /// A packet's occluders, narrowed from the region's.
    pub(super) packet_occluders: super::light::Occluders,
    /// The occluders of a region around a packet's hits, narrowed from the tile's.
    pub(super) region_occluders: super::light::Occluders,
    /// The region's long lists as columns of boxes.
    pub(super) region_boxes: super::light::RegionBoxes,
    pub steps: Vec<u16>,
    pub interpolated: Vec<bool>,
    /// Objects still considered when the pixel was resolved.
    pub objects: Vec<u16>,
    pub(super) done: Flags,
    /// The whole tile shows the background (its cone meets no object) and nothing above was
    /// written: the tile is written out as sky without reading the buffers.
    pub sky_only: bool,
}

/// One flag per pixel of a tile, as bits (marking a patch's row resolved is one or two word writes).
pub(super) struct Flags(Vec<u64>);

impl Flags {
    fn new(n: usize) -> Flags {
        Flags(vec![0; n.div_ceil(64)])
    }

    #[inline(always)]
    pub(super) fn get(&self, i: usize) -> bool {
        self.0[i >> 6] >> (i & 63) & 1 != 0
    }

    #[inline(always)]
    pub(super) fn set(&mut self, i: usize) {
        self.0[i >> 6] |= 1 << (i & 63);
    }

    /// The flags `i..i + n` as the low `n` bits (`n` at most 64).
    #[inline]
    pub(super) fn run(&self, i: usize, n: usize) -> u64 {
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
    pub(super) fn set_run(&mut self, mut i: usize, mut n: usize) {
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
            object: vec![Frame::MISS; n],
            who: vec![NO_HIT; n],
            point: vec![Vec3::ZERO; n],
            normal: vec![Vec3::ZERO; n],
            color: vec![Vec3::ZERO; n],
            light: vec![(super::light::CLEAR, 1.0); n],
            occluders: Default::default(),
            packet_occluders: Default::default(),
            region_occluders: Default::default(),
            region_boxes: Default::default(),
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
    pub(super) fn columns(&mut self) -> Columns<'_> {
        let n = self.t.len();
        Columns {
            t: &mut self.t[..n],
            who: &mut self.who[..n],
            rgba: &mut self.rgba[..n],
            object: &mut self.object[..n],
            point: &mut self.point[..n],
            normal: &mut self.normal[..n],
            color: &mut self.color[..n],
            light: &mut self.light[..n],
            steps: &mut self.steps[..n],
            objects: &mut self.objects[..n],
            done: &mut self.done,
        }
    }

    /// Every pixel unresolved. (The per-pixel results are not cleared: every pixel of a tile is
    /// written exactly once, by a trace, a miss fill or a patch, before the tile is written out.)
    pub(super) fn reset(&mut self) {
        self.done.clear();
        self.interpolated.fill(false);
        self.sky_only = false;
    }
}

/// A [`GBuffer`]'s arrays that traces record into (see [`GBuffer::columns`]).
pub(super) struct Columns<'g> {
    t: &'g mut [f32],
    who: &'g mut [Local],
    rgba: &'g mut [u32],
    object: &'g mut [u32],
    point: &'g mut [Vec3],
    normal: &'g mut [Vec3],
    color: &'g mut [Vec3],
    light: &'g mut [(f32, f32)],
    steps: &'g mut [u16],
    objects: &'g mut [u16],
    done: &'g mut Flags,
}

/// `row.fill(v)`, with the quads' usual widths spelt out (a fill of unknown length is a loop with
/// a remainder; these are a few vector stores).
#[inline(always)]
pub(super) fn fill<T: Copy>(row: &mut [T], v: T) {
    match row.len() {
        4 => row.copy_from_slice(&[v; 4]),
        8 => row.copy_from_slice(&[v; 8]),
        16 => row.copy_from_slice(&[v; 16]),
        32 => row.copy_from_slice(&[v; 32]),
        _ => row.fill(v),
    }
}

/// How traced pixels are recorded in a tile's G-buffer, with the frame's switches read once per
/// packet (or pixel) rather than per pixel. With packets looking up each object's material once
/// rather than per pixel, seed demo `cone` measured 0.95x frame time (one series, 2 threads).
#[derive(Clone, Copy)]
pub(super) struct Recorder<'a> {
    field: &'a Field,
    /// Only patches (`cone-lerp`) read a traced pixel's point, normal and colour back.
    pub(super) lerp: bool,
    aux: bool,
    counters: bool,
    /// What a miss shows, packed.
    sky: u32,
    /// The span's steps before its pixels' own, and its objects (for the debug views).
    span_steps: u32,
    objects: u16,
}

impl<'a> Recorder<'a> {
    pub(super) fn new(ctx: &FrameCtx<'a>, sky: u32, span: &Span) -> Recorder<'a> {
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
    pub(super) fn plain(&self) -> bool {
        !(self.lerp || self.aux || self.counters)
    }

    /// A traced pixel's distance, object and colour (`rgba`), or a miss's: infinitely far, no
    /// object, the sky.
    #[inline(always)]
    pub(super) fn values(&self, hit: Option<(f32, Local)>, rgba: u32) -> (f32, Local, u32) {
        match hit {
            Some((t, who)) => (t, who, rgba),
            None => (f32::INFINITY, NO_HIT, self.sky),
        }
    }

    /// Record pixel `i`'s trace: its hit distance and object (`rgba` is its colour; a miss shows
    /// the sky) and the steps it took. `surface` gives a hit's point, normal, colour and
    /// `(shadow, ao)`, asked for only where patches will read them.
    #[inline(always)]
    pub(super) fn record(
        &self,
        g: &mut Columns,
        i: usize,
        hit: Option<(f32, Local)>,
        rgba: u32,
        steps: u32,
        surface: impl FnOnce() -> (Vec3, Vec3, Vec3, (f32, f32)),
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
            (g.point[i], g.normal[i], g.color[i], g.light[i]) = surface();
        }
        if self.aux {
            g.object[i] = self.field.objects[who as usize].scene_id;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Flags;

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
