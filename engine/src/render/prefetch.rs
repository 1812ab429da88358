//! Asking the memory system for a tile's rows of the frame before they are written.
//!
//! A frame is written once (1280x720 RGBA is 3.7 MB), and by the next frame its lines have left
//! the caches: written out at the end of a group ([`super::shade::Shader::resolve_tile`]), each
//! row of a tile missed on its way in, and the row copies took 8–11 % of a seed demo frame. Asked
//! for one tile at a time, as the tile starts marching, into the second-level cache, the lines
//! arrive while the tile computes: seed demo `cone-lerp` shade 0.33 → 0.14 ms per frame and
//! thread, 0.978x frame time (16 pairs), `cone` 0.982x, `proc:1` 0.998x. (A whole group's rows
//! asked for at once were mostly dropped: the hardware keeps a few dozen misses in flight and
//! discards prefetches beyond them.) A group of tiles that is all sky has no march for its lines
//! to arrive behind, so [`super::Bands::run`] writes it after the next group that has something
//! in it: shade 0.250 → 0.209 ms, 0.992x frame time (16 pairs). Non-temporal stores for sky rows,
//! which write a line without reading it first, made the writes slower here (0.166 → 0.587 ms).

/// Prefetch the elements `x0..x0 + w` of each of `rows` rows, `stride` elements apart, of `buf`
/// (rows past its end are skipped), one request per cache line.
pub fn rows<T>(buf: &[T], x0: usize, w: usize, stride: usize, rows: usize) {
    let size = std::mem::size_of::<T>();
    if size == 0 || w == 0 {
        return;
    }
    for y in 0..rows {
        let Some(row) = buf.get(y * stride + x0..y * stride + x0 + w) else {
            return;
        };
        let (start, end) = (row.as_ptr() as usize, row.as_ptr() as usize + w * size);
        let mut line = start & !(LINE - 1);
        while line < end {
            // The line's address within `row` (its first one may start before the row).
            line_hint(
                row.as_ptr()
                    .cast::<u8>()
                    .wrapping_add(line.wrapping_sub(start)),
            );
            line += LINE;
        }
    }
}

/// Cache line size of the targets this is tuned for.
const LINE: usize = 64;

/// Hint that the cache line holding `p` will be accessed soon.
#[inline(always)]
fn line_hint(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `prefetcht1` is only a hint. It never faults, whatever the address (even an
    // unmapped or dangling one), and it reads or writes no memory architecturally, so it cannot
    // break any invariant; SSE, which provides it, is part of every x86-64 target.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T1 }>(p.cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}
