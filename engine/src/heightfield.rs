//! Heightfield terrain: a grid of heights (from seeded gradient noise or a grayscale image)
//! interpolated bilinearly, solid from a base up to the surface.
//!
//! The distance is `max((z − H(x, y)) / √(1 + s²), box)`: `s` the largest slope of the
//! interpolated surface (per cell the bilinear patch's slope along x is a blend of its two
//! x-edges' slopes, likewise along y, so `s = √(sx² + sy²)` over the grid's largest edge slopes
//! bounds it everywhere), which makes the first term 1-Lipschitz, and `box` the distance to the
//! terrain's box (the grid's footprint, from the base to the highest sample). The maximum of two
//! lower bounds is one: a bound, exact on flat ground. Written once over a [`Lane`] with a table
//! lookup per corner ([`Lane::gather`]), so SIMD lanes equal `f32` bit for bit and [`Dual`]
//! lanes give the gradient.
//!
//! [`Dual`]: crate::dual::Dual

use crate::primitive::{Lane, V3};
use crate::warp;
use glam::{Vec2, Vec3};

/// Most samples per side of a heightfield's grid.
pub const MAX_SAMPLES: usize = 4096;

/// A terrain: `nx × ny` heights over a rectangle centred on the origin.
#[derive(Clone, Debug, PartialEq)]
pub struct Heightfield {
    pub nx: usize,
    pub ny: usize,
    /// Row-major (`x` fastest), in world units above `z = 0`.
    pub heights: Vec<f32>,
    /// Half-extents of the rectangle.
    pub half: Vec2,
    /// The solid's bottom (below the lowest sample).
    pub base: f32,
    /// The surface's largest slope (see the module doc).
    pub slope: f32,
    /// The highest sample.
    pub top: f32,
}

impl Heightfield {
    /// A terrain from `heights` (`nx × ny`, row-major), its surface `depth` above the base at the
    /// lowest sample. `None` if the sizes do not fit or a height is not finite.
    pub fn new(nx: usize, ny: usize, heights: Vec<f32>, half: Vec2, depth: f32) -> Option<Self> {
        if nx < 2 || ny < 2 || nx > MAX_SAMPLES || ny > MAX_SAMPLES || heights.len() != nx * ny {
            return None;
        }
        if !heights.iter().all(|h| h.is_finite()) || half.is_nan() || half.min_element() <= 0.0 {
            return None;
        }
        let (cx, cy) = (
            2.0 * half.x / (nx - 1) as f32,
            2.0 * half.y / (ny - 1) as f32,
        );
        let (mut sx, mut sy) = (0.0f32, 0.0f32);
        for j in 0..ny {
            for i in 0..nx {
                let h = heights[j * nx + i];
                if i + 1 < nx {
                    sx = sx.max((heights[j * nx + i + 1] - h).abs() / cx);
                }
                if j + 1 < ny {
                    sy = sy.max((heights[(j + 1) * nx + i] - h).abs() / cy);
                }
            }
        }
        let lo = heights.iter().copied().fold(f32::INFINITY, f32::min);
        let top = heights.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        Some(Heightfield {
            nx,
            ny,
            heights,
            half,
            base: lo - depth,
            // (Rounded up a little: the bound must hold in `f32`.)
            slope: (sx.hypot(sy) * (1.0 + 1e-5)).max(0.0),
            top,
        })
    }

    /// Heights `0..=height` from four octaves of gradient noise of feature size `scale`.
    pub fn noise(
        n: usize,
        half: Vec2,
        height: f32,
        scale: f32,
        seed: u32,
        depth: f32,
    ) -> Option<Self> {
        let mut h = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                let x = -half.x + 2.0 * half.x * i as f32 / (n - 1).max(1) as f32;
                let y = -half.y + 2.0 * half.y * j as f32 / (n - 1).max(1) as f32;
                let mut v = 0.0;
                let mut amp = 0.5;
                let mut f = 1.0 / scale;
                for o in 0..4 {
                    v += amp * warp::noise(V3::new(x * f, y * f, 0.5 + o as f32), seed + o);
                    amp *= 0.5;
                    f *= 2.0;
                }
                h.push(v);
            }
        }
        // To `0..=height`.
        let lo = h.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = h.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let k = if hi > lo { height / (hi - lo) } else { 0.0 };
        let h = h.into_iter().map(|v| (v - lo) * k).collect();
        Heightfield::new(n, n, h, half, depth)
    }

    /// The terrain's box: `(lo, hi)`.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (
            self.half.extend(0.0) * -1.0 + Vec3::Z * self.base,
            self.half.extend(self.top),
        )
    }

    /// The distance bound at `p` (see the module doc).
    #[inline(always)]
    pub fn eval<L: Lane>(&self, p: V3<L>) -> L {
        let k = L::splat;
        let (nx, ny) = (self.nx as f32, self.ny as f32);
        // Grid coordinates, clamped to the grid (the edges extend outwards).
        let u = ((p.x + k(self.half.x)) * k((nx - 1.0) / (2.0 * self.half.x))).clamp(0.0, nx - 1.0);
        let v = ((p.y + k(self.half.y)) * k((ny - 1.0) / (2.0 * self.half.y))).clamp(0.0, ny - 1.0);
        let (i, j) = (
            u.floor().clamp(0.0, nx - 2.0),
            v.floor().clamp(0.0, ny - 2.0),
        );
        let (fx, fy) = (u - i, v - j);
        let at = i + j * k(nx);
        let t = &self.heights;
        let (h00, h10) = (L::gather(t, at), L::gather(t, at + k(1.0)));
        let (h01, h11) = (L::gather(t, at + k(nx)), L::gather(t, at + k(nx + 1.0)));
        let h0 = h00 + (h10 - h00) * fx;
        let h1 = h01 + (h11 - h01) * fx;
        let h = h0 + (h1 - h0) * fy;
        let surface = (p.z - h) * k(1.0 / (1.0 + self.slope * self.slope).sqrt());
        let (lo, hi) = self.bounds();
        let c = (lo + hi) * 0.5;
        let e = (hi - lo) * 0.5;
        let q = V3::new(
            (p.x - k(c.x)).abs() - k(e.x),
            (p.y - k(c.y)).abs() - k(e.y),
            (p.z - k(c.z)).abs() - k(e.z),
        );
        let boxd = q.max(V3::zero()).length() + q.max_element().min(k(0.0));
        surface.max(boxd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The terrain's bound is 1-Lipschitz, and never above the vertical distance to the
        /// surface where the point is above it inside the footprint.
        #[test]
        fn terrain_is_a_lipschitz_bound(
            a in prop::array::uniform3(-12.0f32..12.0),
            d in prop::array::uniform3(-0.3f32..0.3),
            seed in 0u32..50,
        ) {
            let t = Heightfield::noise(33, Vec2::new(10.0, 8.0), 3.0, 4.0, seed, 1.0).unwrap();
            let (pa, pb) = (Vec3::from(a), Vec3::from(a) + Vec3::from(d));
            let f = |p: Vec3| t.eval(V3::new(p.x, p.y, p.z)) as f64;
            let dist = pa.as_dvec3().distance(pb.as_dvec3());
            prop_assert!((f(pa) - f(pb)).abs() <= dist * (1.0 + 1e-4) + 1e-6);
            // Straight down to the surface is never nearer than the bound says.
            let mut down = f64::INFINITY;
            for i in 0..=2000 {
                let z = pa.z - 20.0 * i as f32 / 2000.0;
                if f(Vec3::new(pa.x, pa.y, z)) <= 0.0 {
                    down = (pa.z - z) as f64;
                    break;
                }
            }
            prop_assert!(f(pa) <= down + 0.02, "bound {} above the drop {down}", f(pa));
        }
    }
}
