//! Image-accuracy metrics and the Pareto front used by the `tradeoff` tool and the `tests` crate: PSNR of
//! the RGB channels, silhouette mismatch (pixels whose hit/miss differs), relative depth error over the
//! pixels both images hit, nearest-neighbour upscaling of a low-resolution frame, and the speed–accuracy
//! front. Everything here is a pure function of its inputs (no engine state, no timing), so the
//! tests crate includes this file as well.

// Shared with the `tests` crate, which uses a different subset of these items.
#![allow(dead_code)]

use engine::Frame;

/// PSNR in dB of the RGB channels of two equally sized RGBA8 images (alpha ignored);
/// `f64::INFINITY` when they are identical.
pub fn psnr(a: &[u8], b: &[u8]) -> f64 {
    psnr_from_mse(mse(a, b))
}

/// Mean squared error of the RGB channels of two equally sized RGBA8 images.
pub fn mse(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len(), "images differ in size");
    let (sum, n) = sq_err(a, b);
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// Sum of squared RGB errors and the number of channel samples compared.
pub fn sq_err(a: &[u8], b: &[u8]) -> (f64, u64) {
    let mut sum = 0u64;
    let mut n = 0u64;
    for (pa, pb) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for c in 0..3 {
            let d = pa[c] as i64 - pb[c] as i64;
            sum += (d * d) as u64;
            n += 1;
        }
    }
    (sum as f64, n)
}

/// PSNR in dB (peak 255) from a mean squared error.
pub fn psnr_from_mse(mse: f64) -> f64 {
    if mse <= 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0 * 255.0 / mse).log10()
    }
}

/// Pixels whose hit/miss status differs between two object buffers.
pub fn silhouette_mismatch(a: &[u32], b: &[u32]) -> u64 {
    assert_eq!(a.len(), b.len(), "images differ in size");
    a.iter()
        .zip(b)
        .filter(|(x, y)| (**x == Frame::MISS) != (**y == Frame::MISS))
        .count() as u64
}

/// Relative depth error `|d − ref| / ref` over the pixels both depth buffers hit (finite depths).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DepthError {
    /// Pixels compared.
    pub pixels: u64,
    pub sum: f64,
    pub max: f64,
    /// Every per-pixel error, kept only when asked for (for percentiles).
    pub samples: Vec<f32>,
}

impl DepthError {
    /// Mean relative error (0 when no pixel was compared).
    pub fn mean(&self) -> f64 {
        if self.pixels == 0 {
            0.0
        } else {
            self.sum / self.pixels as f64
        }
    }

    /// The `p`-th percentile (nearest rank, `p` in `[0, 100]`) of the kept samples.
    pub fn percentile(&self, p: f64) -> f64 {
        let v: Vec<f64> = self.samples.iter().map(|&x| x as f64).collect();
        percentile(&v, p)
    }

    /// Add the pixels of one frame pair.
    pub fn add(&mut self, depth: &[f32], reference: &[f32], keep_samples: bool) {
        assert_eq!(depth.len(), reference.len(), "images differ in size");
        for (&d, &r) in depth.iter().zip(reference) {
            if !(d.is_finite() && r.is_finite()) {
                continue;
            }
            // The reference depth is at least its epsilon away from zero except for a camera inside a
            // solid; a floor keeps the ratio finite there.
            let e = ((d - r).abs() / r.abs().max(1e-6)) as f64;
            self.pixels += 1;
            self.sum += e;
            self.max = self.max.max(e);
            if keep_samples {
                self.samples.push(e as f32);
            }
        }
    }
}

/// Relative depth error of one frame pair.
pub fn depth_error(depth: &[f32], reference: &[f32]) -> DepthError {
    let mut e = DepthError::default();
    e.add(depth, reference, false);
    e
}

/// `frame` scaled to `width × height` by nearest-neighbour sampling (pixel centres).
pub fn upscale_nearest(frame: &Frame, width: u32, height: u32) -> Frame {
    if frame.width == width && frame.height == height {
        return frame.clone();
    }
    let mut out = Frame::new(width, height);
    for y in 0..height {
        let sy =
            (((y as f64 + 0.5) * frame.height as f64 / height as f64) as u32).min(frame.height - 1);
        for x in 0..width {
            let sx = (((x as f64 + 0.5) * frame.width as f64 / width as f64) as u32)
                .min(frame.width - 1);
            let s = (sy * frame.width + sx) as usize;
            let o = (y * width + x) as usize;
            out.rgba[o * 4..o * 4 + 4].copy_from_slice(&frame.rgba[s * 4..s * 4 + 4]);
            out.depth[o] = frame.depth[s];
            out.object[o] = frame.object[s];
        }
    }
    out
}

/// `frame` (of `n` times the size in each direction) box-filtered down by `n`: each output pixel
/// the mean of its `n × n` samples, averaged in linear light (decoding sRGB first where `srgb`),
/// its depth and object those of the sample nearest its centre. A supersampled render made small
/// this way is the reference of "the true image".
pub fn downsample(frame: &Frame, n: u32, srgb: bool) -> Frame {
    let (w, h) = (frame.width / n, frame.height / n);
    let lut: Vec<f64> = (0..256)
        .map(|b| {
            let v = b as f64 / 255.0;
            if srgb {
                engine::render::srgb::decode_exact(v)
            } else {
                v
            }
        })
        .collect();
    let encode = |v: f64| -> u8 {
        let e = if srgb {
            engine::render::srgb::encode_exact(v)
        } else {
            v
        };
        (e * 255.0).round().clamp(0.0, 255.0) as u8
    };
    let aux = frame.has_aux();
    let mut out = if aux {
        Frame::new(w, h)
    } else {
        Frame::image_only(w, h)
    };
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0.0f64; 3];
            for sy in 0..n {
                for sx in 0..n {
                    let i = 4 * (((y * n + sy) * frame.width) + x * n + sx) as usize;
                    for (c, v) in sum.iter_mut().enumerate() {
                        *v += lut[frame.rgba[i + c] as usize];
                    }
                }
            }
            let o = (y * w + x) as usize;
            let k = (n * n) as f64;
            for (c, v) in sum.iter().enumerate() {
                out.rgba[4 * o + c] = encode(v / k);
            }
            out.rgba[4 * o + 3] = 255;
            if aux {
                let s = ((y * n + n / 2) * frame.width + x * n + n / 2) as usize;
                out.depth[o] = frame.depth[s];
                out.object[o] = frame.object[s];
            }
        }
    }
    out
}

/// Indices of the points `(cost, quality)` on the Pareto front (lower cost, higher quality), in order of
/// increasing cost. A point is on the front when no other point is at least as good in both and
/// strictly better in one. NaN points are never on the front.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| !points[i].0.is_nan() && !points[i].1.is_nan())
        .collect();
    // Cheapest first; among equal costs the best quality first.
    order.sort_by(|&i, &j| {
        points[i]
            .0
            .total_cmp(&points[j].0)
            .then(points[j].1.total_cmp(&points[i].1))
    });
    let mut front: Vec<usize> = Vec::new();
    let mut best = f64::NEG_INFINITY;
    for i in order {
        // (A point equal to the last one on the front is on it too: neither beats the other.)
        let tie = front.last().is_some_and(|&j| points[j] == points[i]);
        if points[i].1 > best || tie {
            best = best.max(points[i].1);
            front.push(i);
        }
    }
    front
}

/// Median of `v` (0 for an empty slice).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The `p`-th percentile of `v` by the nearest-rank method (0 for an empty slice).
pub fn percentile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = ((p.clamp(0.0, 100.0) / 100.0) * s.len() as f64).ceil() as usize;
    s[rank.clamp(1, s.len()) - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rgba(px: &[[u8; 3]]) -> Vec<u8> {
        px.iter().flat_map(|p| [p[0], p[1], p[2], 255]).collect()
    }

    #[test]
    fn psnr_of_identical_images_is_infinite() {
        let a = rgba(&[[1, 2, 3], [200, 100, 0]]);
        assert_eq!(psnr(&a, &a), f64::INFINITY);
    }

    #[test]
    fn psnr_matches_the_formula_and_ignores_alpha() {
        let a = rgba(&[[0, 0, 0], [0, 0, 0]]);
        let mut b = rgba(&[[10, 0, 0], [0, 0, 0]]);
        b[7] = 0; // alpha of the second pixel
                  // MSE = 100 / 6 channel samples.
        let expected = 10.0 * (255.0f64 * 255.0 / (100.0 / 6.0)).log10();
        assert!((psnr(&a, &b) - expected).abs() < 1e-9);
        // Black vs white: 0 dB.
        let w = rgba(&[[255, 255, 255], [255, 255, 255]]);
        assert!(psnr(&a, &w).abs() < 1e-12);
    }

    #[test]
    fn silhouette_mismatch_counts_hit_miss_differences_only() {
        let m = Frame::MISS;
        let a = [0, 1, m, m, 5];
        let b = [2, m, m, 3, 5];
        // Pixel 0 hits different objects (not a silhouette change); 1 and 3 differ in hit/miss.
        assert_eq!(silhouette_mismatch(&a, &b), 2);
    }

    #[test]
    fn depth_error_is_relative_over_common_hits() {
        let inf = f32::INFINITY;
        let d = [1.1, 2.0, inf, 5.0];
        let r = [1.0, 2.0, 3.0, inf];
        let e = depth_error(&d, &r);
        assert_eq!(e.pixels, 2);
        assert!((e.max - 0.1).abs() < 1e-6, "{e:?}");
        assert!((e.mean() - 0.05).abs() < 1e-6, "{e:?}");
        let mut k = DepthError::default();
        k.add(&d, &r, true);
        assert_eq!(k.samples.len(), 2);
        assert!((k.percentile(100.0) - 0.1).abs() < 1e-6);
    }

    #[test]
    fn upscale_nearest_repeats_pixels() {
        let mut f = Frame::new(2, 1);
        f.rgba = vec![10, 10, 10, 255, 20, 20, 20, 255];
        f.depth = vec![1.0, 2.0];
        f.object = vec![0, Frame::MISS];
        let u = upscale_nearest(&f, 4, 2);
        assert_eq!(u.depth, vec![1.0, 1.0, 2.0, 2.0, 1.0, 1.0, 2.0, 2.0]);
        assert_eq!(u.object[3], Frame::MISS);
        assert_eq!(&u.rgba[4..8], &[10, 10, 10, 255]);
        assert_eq!(&u.rgba[8..12], &[20, 20, 20, 255]);
        assert_eq!(upscale_nearest(&f, 2, 1), f);
    }

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = [
            (10.0, 30.0), // 0: front
            (5.0, 20.0),  // 1: front (cheapest)
            (12.0, 25.0), // 2: dominated by 0
            (20.0, 40.0), // 3: front
            (20.0, 35.0), // 4: dominated by 3 (same cost, worse)
            (f64::NAN, 50.0),
            (30.0, f64::INFINITY), // 6: front (identical to the reference)
            (10.0, 30.0),          // 7: the same point as 0: on the front with it
        ];
        assert_eq!(pareto_front(&pts), vec![1, 0, 7, 3, 6]);
        assert!(pareto_front(&[]).is_empty());
    }

    #[test]
    fn median_and_percentiles() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&[]), 0.0);
        let v: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        assert_eq!(percentile(&v, 95.0), 95.0);
        assert_eq!(percentile(&v, 99.0), 99.0);
        assert_eq!(percentile(&v, 100.0), 100.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&[7.0], 99.0), 7.0);
    }
}
