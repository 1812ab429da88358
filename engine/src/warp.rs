//! The math of the one-operand operators ([`crate::shape::Warp`]): offsets, shells, elongation,
//! polar repetition, twist, bend and noise displacement, written once over a [`Lane`] with the child
//! evaluated by a closure, so the tape runs the same code on every lane type (every SIMD lane
//! equals the `f32` value bit for bit) and on [`crate::dual::Dual`] lanes for the gradient.
//!
//! Trigonometry is done here with polynomials of lane operations (the standard library's `sin`
//! would give SIMD lanes other bits than `f32`): [`sin_cos`] is within `2⁻²²` of the true values,
//! [`atan2`] within `1e-5` radians (it only picks a polar sector, which tolerates that).
//!
//! Each warp keeps the distance a 1-Lipschitz bound:
//! - an offset `d − r` and a shell `|d| − t` are 1-Lipschitz wherever `d` is;
//! - elongation evaluates the child at `p − clamp(p, −h, h)`, a 1-Lipschitz map;
//! - a polar repetition whose child fits its sector (`360/n` degrees wide) takes the own sector's
//!   copy, both neighbours', and the distance to the sectors beyond (no copy there is nearer
//!   than that, nor nearer than the ring of radii and heights every copy's box lies in):
//!   continuous across sector boundaries and exact where a copy is the nearest thing; children that do not fit take the least of all `n` copies (exact union);
//! - a twist by `k` radians per unit stretches space at radius `r` by at most
//!   `σ(kr) = kr/2 + √(1 + (kr/2)²)` (the largest singular value of its Jacobian), so inside the
//!   child's cylinder (radius `R`) the child's distance is divided by `σ(kR)`; outside it the
//!   bound is `√(e² + g²)` with `e` the distance to the cylinder and `g` the bound at the nearest
//!   point of it (the cylinder is convex: the nearest surface point is no nearer than that);
//! - a bend is a twist's kin (see [`Bend`], [`bend_lipschitz`]);
//! - noise displacement adds `a·n(p/s)` to the distance, `n` a gradient noise whose slope is at
//!   most [`NOISE_LIPSCHITZ`], and divides by `1 + a·NOISE_LIPSCHITZ/s`; away from the surface it
//!   takes the child's distance less `a·`[`NOISE_BOUND`] where that is farther (see
//!   [`displaced`]).

use crate::primitive::{Lane, V3};
use std::f32::consts::PI;

/// `v` in every lane.
#[inline(always)]
fn k<L: Lane>(v: f32) -> L {
    L::splat(v)
}

/// `c[0] + x·(c[1] + x·(c[2] + …))`.
#[inline(always)]
fn horner<L: Lane>(x: L, c: &[f32]) -> L {
    let mut acc = k::<L>(c[c.len() - 1]);
    for &ci in c[..c.len() - 1].iter().rev() {
        acc = k::<L>(ci) + x * acc;
    }
    acc
}

/// `(sin x, cos x)`, for `|x|` up to about `10⁵`: reduced to `[−π/4, π/4]` by quarter turns
/// (subtracted in two parts, exact for the multiples that occur), then Taylor polynomials of
/// degree 9 and 8 (error below `4·10⁻⁸` on that range).
#[inline(always)]
pub fn sin_cos<L: Lane>(x: L) -> (L, L) {
    let j = (x * k(2.0 / PI) + k(0.5)).floor();
    // π/2 as a sum of two floats: the first has few mantissa bits, so `j·HI` is exact.
    const HI: f32 = 1.570_312_5;
    const LO: f32 = 4.838_268e-4;
    let r = x - j * k(HI) - j * k(LO);
    let r2 = r * r;
    let s = r + r
        * r2
        * horner(
            r2,
            &[-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0],
        );
    let c = k::<L>(1.0) + r2 * horner(r2, &[-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0]);
    // The quarter turn, 0..=3.
    let q = j - k::<L>(4.0) * (j * k(0.25)).floor();
    let q1 = q.cmp_ge(k(0.5)) & q.cmp_lt(k(1.5));
    let q2 = q.cmp_ge(k(1.5)) & q.cmp_lt(k(2.5));
    let q3 = q.cmp_ge(k(2.5));
    let sin = L::select(q1, c, L::select(q2, -s, L::select(q3, -c, s)));
    let cos = L::select(q1, -s, L::select(q2, -c, L::select(q3, s, c)));
    (sin, cos)
}

/// The angle of `(x, y)` in `[−π, π]`, within `1e-5` radians (0 at the origin).
#[inline(always)]
pub fn atan2<L: Lane>(y: L, x: L) -> L {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    let t = lo / hi.max(k(f32::MIN_POSITIVE));
    let t2 = t * t;
    let a = t * horner(
        t2,
        &[
            0.999_977_26,
            -0.332_623_47,
            0.193_543_46,
            -0.116_432_87,
            0.052_653_32,
            -0.011_721_2,
        ],
    );
    let a = L::select(ay.cmp_gt(ax), k::<L>(PI / 2.0) - a, a);
    let a = L::select(x.cmp_lt(k(0.0)), k::<L>(PI) - a, a);
    L::select(y.cmp_lt(k(0.0)), -a, a)
}

/// A polar repetition of `n` copies about Z, ready to evaluate.
#[derive(Clone, Debug)]
pub struct Polar {
    pub n: u32,
    /// Does the child fit its sector (then three copies and a bound do)?
    pub fits: bool,
    /// `cos` and `sin` of every copy's angle (all copies, for children that do not fit), or of
    /// one sector (for those that do).
    pub turns: Vec<(f32, f32)>,
    /// `cos` and `sin` of one and a half sectors: the edges of the sectors beyond the neighbours.
    pub beyond: (f32, f32),
    /// The frame's distance scale (for the bound to the sectors beyond).
    pub scale: f32,
    /// The ring every copy's box lies in: radii from the axis and heights.
    pub radii: (f32, f32),
    pub z: (f32, f32),
}

impl Polar {
    /// `n` copies of a child whose box is `lo`..`hi`; `fits` when that box lies within its sector
    /// (see [`sector_fits`]).
    pub fn new(n: u32, fits: bool, scale: f32, lo: glam::Vec3, hi: glam::Vec3) -> Polar {
        let step = std::f64::consts::TAU / n as f64;
        let turn = |a: f64| (a.cos() as f32, a.sin() as f32);
        let fits = fits && n >= 4;
        Polar {
            n,
            fits,
            turns: if fits {
                vec![turn(step)]
            } else {
                (0..n).map(|i| turn(step * i as f64)).collect()
            },
            beyond: turn(1.5 * step),
            scale,
            // The box's nearest point to the axis (it lies out along +X when it fits) and its
            // farthest corner.
            radii: (
                glam::Vec2::new(lo.x.max(0.0), 0f32.clamp(lo.y, hi.y)).length(),
                lo.truncate().abs().max(hi.truncate().abs()).length(),
            ),
            z: (lo.z, hi.z),
        }
    }

    /// The repetition's value at `p`, the child evaluated by `child` (at points in its frame).
    #[inline(always)]
    pub fn eval<L: Lane>(&self, p: V3<L>, child: impl Fn(V3<L>) -> L) -> L {
        // Rotated by −angle: (c x + s y, −s x + c y).
        let rot = |x: L, y: L, c: L, s: L| (c * x + s * y, c * y - s * x);
        if !self.fits {
            let mut best = k::<L>(f32::INFINITY);
            for &(c, s) in &self.turns {
                let (x, y) = rot(p.x, p.y, k(c), k(s));
                best = best.min(child(V3::new(x, y, p.z)));
            }
            return best;
        }
        let step = std::f32::consts::TAU / self.n as f32;
        let sector = (atan2(p.y, p.x) * k(1.0 / step) + k(0.5)).floor();
        let (s, c) = sin_cos(sector * k(step));
        let (x, y) = rot(p.x, p.y, c, s);
        let (c1, s1) = (k::<L>(self.turns[0].0), k::<L>(self.turns[0].1));
        let own = child(V3::new(x, y, p.z));
        let (nx, ny) = rot(x, y, c1, s1);
        let next = child(V3::new(nx, ny, p.z));
        let (px, py) = rot(x, y, c1, -s1);
        let prev = child(V3::new(px, py, p.z));
        // The sectors beyond the neighbours lie past the rays at ±1.5 sectors: no copy there is
        // nearer than the nearer ray (the distance in the plane; the sectors are prisms).
        let (bc, bs) = (k::<L>(self.beyond.0), k::<L>(self.beyond.1));
        let ray = |sy: L| {
            let along = x * bc + y * sy;
            let across = (x * sy - y * bc).abs();
            L::select(along.cmp_ge(k(0.0)), across, L::hypot2(x, y))
        };
        // And no copy is nearer than the ring all copies lie in (without it the sectors' common
        // edge, the axis, would stop rays passing through the middle).
        let r = L::hypot2(x, y);
        let ring = (k::<L>(self.radii.0) - r)
            .max(r - k(self.radii.1))
            .max(k::<L>(self.z.0) - p.z)
            .max(p.z - k(self.z.1));
        let far = ray(bs).min(ray(-bs)).max(ring) * k(self.scale);
        own.min(next).min(prev).min(far)
    }
}

/// Does a box (`lo`, `hi` in the XY plane) lie within the sector of `n` copies around +X (angles
/// within `π/n` of it)?
pub fn sector_fits(lo: glam::DVec2, hi: glam::DVec2, n: u32) -> bool {
    let half = std::f64::consts::PI / n as f64;
    if n < 2 || lo.x <= 0.0 {
        return false;
    }
    [
        lo,
        hi,
        glam::DVec2::new(lo.x, hi.y),
        glam::DVec2::new(hi.x, lo.y),
    ]
    .iter()
    .all(|c| c.y.atan2(c.x).abs() <= half * (1.0 - 1e-6))
}

/// The largest stretch of a twist by `rate` radians per unit at radius `r`: the Jacobian of
/// `(x, y, z) ↦ (rot(−rate·z)(x, y), z)` has singular values `1` and the roots of
/// `σ² − (2 + (kr)²)σ + 1`, the larger `kr/2 + √(1 + (kr/2)²)`.
pub fn twist_lipschitz(rate: f32, radius: f64) -> f64 {
    let h = (rate as f64).abs() * radius * 0.5;
    h + (1.0 + h * h).sqrt()
}

/// A twist about Z, ready to evaluate.
#[derive(Clone, Debug)]
pub struct Twist {
    /// Radians per unit of height.
    pub rate: f32,
    /// The child's cylinder: radius and height range, in the frame.
    pub radius: f32,
    pub z: (f32, f32),
    /// `1 / σ(rate·radius)` ([`twist_lipschitz`]).
    pub inv_lipschitz: f32,
    /// The frame's distance scale (for the distance to the cylinder).
    pub scale: f32,
}

impl Twist {
    #[inline(always)]
    pub fn eval<L: Lane>(&self, p: V3<L>, child: impl Fn(V3<L>) -> L) -> L {
        // The nearest point of the cylinder (the point itself inside it).
        let r = L::hypot2(p.x, p.y);
        let f = (k::<L>(self.radius) / r.max(k(1e-30))).min(k(1.0));
        let c = V3::new(p.x * f, p.y * f, p.z.clamp(self.z.0, self.z.1));
        let (s, co) = sin_cos(c.z * k(-self.rate));
        let q = V3::new(co * c.x - s * c.y, s * c.x + co * c.y, c.z);
        let g = child(q) * k(self.inv_lipschitz);
        let e = (p - c).length() * k(self.scale);
        let g0 = g.max(k(0.0));
        L::select(e.cmp_gt(k(0.0)), (e * e + g0 * g0).sqrt(), g)
    }
}

/// The largest stretch of a bend by `rate` radians per unit over the square `|x|, |z| ≤ r`: the
/// map `(x, z) ↦ rot(−rate·x)(x, z)` has the Jacobian `rot · [[1 + kz, 0], [−kx, 1]]` (by
/// columns `∂/∂x`, `∂/∂z`; `y` unchanged), whose spectral norm is convex in `(x, z)`, so its
/// largest value over the square is at a corner.
pub fn bend_lipschitz(rate: f32, r: f64) -> f64 {
    let k = rate as f64;
    let mut worst = 1.0f64;
    for (x, z) in [(r, r), (r, -r), (-r, r), (-r, -r)] {
        let (a, b) = (1.0 + k * z, -k * x);
        let t = a * a + b * b + 1.0;
        let s2 = (t + (t * t - 4.0 * a * a).max(0.0).sqrt()) * 0.5;
        worst = worst.max(s2.sqrt());
    }
    worst
}

/// A bend: the child's X axis curled towards +Z, each point turned about the Y axis by `rate`
/// radians per unit of its `x` (Quilez's `opCheapBend` in the XZ plane). Turning keeps the
/// distance from the Y axis, so the bent child lies in the cylinder about Y through its box's
/// farthest corner; inside it the child's distance is divided by [`bend_lipschitz`], outside it
/// is `√(e² + g²)` as for [`Twist`].
#[derive(Clone, Debug)]
pub struct Bend {
    pub rate: f32,
    pub radius: f32,
    pub y: (f32, f32),
    pub inv_lipschitz: f32,
    pub scale: f32,
}

impl Bend {
    #[inline(always)]
    pub fn eval<L: Lane>(&self, p: V3<L>, child: impl Fn(V3<L>) -> L) -> L {
        let r = L::hypot2(p.x, p.z);
        let f = (k::<L>(self.radius) / r.max(k(1e-30))).min(k(1.0));
        let c = V3::new(p.x * f, p.y.clamp(self.y.0, self.y.1), p.z * f);
        let (s, co) = sin_cos(c.x * k(-self.rate));
        let q = V3::new(co * c.x - s * c.z, c.y, s * c.x + co * c.z);
        let g = child(q) * k(self.inv_lipschitz);
        let e = (p - c).length() * k(self.scale);
        let g0 = g.max(k(0.0));
        L::select(e.cmp_gt(k(0.0)), (e * e + g0 * g0).sqrt(), g)
    }
}

/// The steepest slope of [`noise`]: with unit gradients at the lattice corners and the quintic
/// fade, `|∇n| ≤ 1 + √3·(2·√3·15/8) = 12.25` (the weights sum to one; each axis' fade derivative
/// is at most `15/8`, times the difference of two corner terms of at most `√3` each).
pub const NOISE_LIPSCHITZ: f32 = 12.25;

/// The largest magnitude of [`noise`]: each corner's term is `(±u ± v)/√2` with `u`, `v`
/// offsets within the cell (`|u|, |v| ≤ 1`), at most `√2`, and the fades weigh the corners
/// convexly. (A little above `√2` for rounding.)
pub const NOISE_BOUND: f32 = 1.4143;

/// A child's distance `d` displaced by `amplitude · n` (the noise `n` at the point), as a bound
/// on the distance to the displaced surface: `g = (d + a·n) / λ`, with `λ = 1 + a·NOISE_LIPSCHITZ/s`
/// the displaced field's Lipschitz constant, held within `[d − a·N, d + a·N]` (`N` the
/// [`NOISE_BOUND`]).
///
/// Every point `q` of the displaced surface has `d(q) = −a·n(q)` within `±a·N`, so with `d`
/// 1-Lipschitz a point `p` is at least `d(p) − a·N` from it outside and `−(d(p) + a·N)` inside:
/// those bounds and `g` are all 1-Lipschitz, and so is `g` clamped between the first two (a
/// median of three). On the surface `d` lies within `±a·N`, so the clamp leaves `g = 0` there and
/// the sign of `g` everywhere. More than `a·N` from the surface, rays step by the child's own
/// distance less `a·N` instead of `1/λ` of it (the grotto's rock has `λ = 2.53`; see the
/// performance journal).
#[inline(always)]
pub fn displaced<L: Lane>(d: L, n: L, amplitude: f32, inv_lipschitz: f32) -> L {
    let reach = L::splat(amplitude * NOISE_BOUND);
    let g = (d + n * L::splat(amplitude)) * L::splat(inv_lipschitz);
    g.max(d - reach).min(d + reach)
}

/// [`displaced`] without the noise, where every lane is so far from the child's surface that the
/// clamp holds it at `d ∓ a·N` whatever the noise: `|d| > a·N·(λ + 1)/(λ − 1)` (then
/// `(d + a·n)/λ` is beyond `d ∓ a·N` for every `|n| ≤ N`), with a margin of a hundredth so that
/// rounding cannot tip it. The same bits as [`displaced`] there, without the noise's cost (the
/// largest part of a displaced rock's evaluation far from it).
#[inline(always)]
pub fn displaced_far<L: Lane>(d: L, amplitude: f32, inv_lipschitz: f32) -> Option<L> {
    let reach = amplitude * NOISE_BOUND;
    let far = reach * (1.0 + inv_lipschitz) / (1.0 - inv_lipschitz) * 1.01 + 1e-6;
    let out = d.cmp_gt(L::splat(far));
    let inside = d.cmp_lt(L::splat(-far));
    L::all(out | inside).then(|| L::select(out, d - L::splat(reach), d + L::splat(reach)))
}

/// A pseudo-random value in `[0, 1)` for a lattice corner (hash without sine, from lane
/// arithmetic only: exact small integers in, so every lane type gives the same bits).
#[inline(always)]
fn hash<L: Lane>(x: L, y: L, z: L, seed: f32) -> L {
    let fract = |v: L| v - v.floor();
    let (a, b, c) = (
        fract(x * k(0.1031) + k(seed * 0.013)),
        fract(y * k(0.1030)),
        fract(z * k(0.0973)),
    );
    let d = a * (b + k(33.33)) + b * (c + k(33.33)) + c * (a + k(33.33));
    let (a, b, c) = (a + d, b + d, c + d);
    fract((a + b) * c)
}

/// The gradient at a lattice corner: one of twelve unit directions along the cube's edges.
#[inline(always)]
fn corner<L: Lane>(cx: L, cy: L, cz: L, seed: f32, dx: L, dy: L, dz: L) -> L {
    let h = (hash(cx, cy, cz, seed) * k(12.0)).floor();
    let s = k::<L>(std::f32::consts::FRAC_1_SQRT_2);
    let sel = |lo: f32, hi: f32| h.cmp_ge(k(lo)) & h.cmp_lt(k(hi));
    // Edge directions (±1, ±1, 0), (±1, 0, ±1), (0, ±1, ±1), each over √2.
    let (u, v) = (
        L::select(sel(0.0, 4.0), dx, L::select(sel(4.0, 8.0), dx, dy)),
        L::select(sel(0.0, 4.0), dy, dz),
    );
    let m = h - k::<L>(4.0) * (h * k(0.25)).floor();
    let su = L::select(m.cmp_lt(k(2.0)), u, -u);
    let sv = L::select(
        m.cmp_lt(k(1.0)) | (m.cmp_ge(k(2.0)) & m.cmp_lt(k(3.0))),
        v,
        -v,
    );
    (su + sv) * s
}

/// Gradient noise in about `[−1, 1]` with feature size 1 (Perlin's, quintic fade).
#[inline(always)]
pub fn noise<L: Lane>(p: V3<L>, seed: u32) -> L {
    let seed = (seed % 65_536) as f32;
    let (ix, iy, iz) = (p.x.floor(), p.y.floor(), p.z.floor());
    let (fx, fy, fz) = (p.x - ix, p.y - iy, p.z - iz);
    let fade = |t: L| t * t * t * (t * (t * k(6.0) - k(15.0)) + k(10.0));
    let (ux, uy, uz) = (fade(fx), fade(fy), fade(fz));
    let g = |a: f32, b: f32, c: f32| {
        corner(
            ix + k(a),
            iy + k(b),
            iz + k(c),
            seed,
            fx - k(a),
            fy - k(b),
            fz - k(c),
        )
    };
    let lerp = |a: L, b: L, t: L| a + (b - a) * t;
    let x00 = lerp(g(0.0, 0.0, 0.0), g(1.0, 0.0, 0.0), ux);
    let x10 = lerp(g(0.0, 1.0, 0.0), g(1.0, 1.0, 0.0), ux);
    let x01 = lerp(g(0.0, 0.0, 1.0), g(1.0, 0.0, 1.0), ux);
    let x11 = lerp(g(0.0, 1.0, 1.0), g(1.0, 1.0, 1.0), ux);
    lerp(lerp(x00, x10, uy), lerp(x01, x11, uy), uz)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn sin_cos_and_atan2_are_accurate(x in -1000.0f32..1000.0, y in -10.0f32..10.0) {
            let (s, c) = sin_cos(x);
            prop_assert!((s as f64 - (x as f64).sin()).abs() < 2e-6, "sin {x}: {s}");
            prop_assert!((c as f64 - (x as f64).cos()).abs() < 2e-6, "cos {x}: {c}");
            let a = atan2(y, x / 100.0) as f64;
            prop_assert!((a - (y as f64).atan2(x as f64 / 100.0)).abs() < 2e-5, "atan2 {y} {x}");
        }

        /// The noise's slope over sampled pairs never exceeds its stated constant.
        #[test]
        fn noise_slope_is_within_its_constant(
            p in prop::array::uniform3(-50.0f32..50.0),
            d in prop::array::uniform3(-0.01f32..0.01),
            seed in 0u32..1000,
        ) {
            let a = V3::new(p[0], p[1], p[2]);
            let b = V3::new(p[0] + d[0], p[1] + d[1], p[2] + d[2]);
            let dist = ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) as f64).sqrt();
            let dn = (noise(a, seed) - noise(b, seed)).abs() as f64;
            prop_assert!(dn <= NOISE_LIPSCHITZ as f64 * dist + 1e-5, "{dn} over {dist}");
            prop_assert!(noise(a, seed).abs() <= NOISE_BOUND, "{}", noise(a, seed));
        }
    }

    /// Displacement steps by the child's distance (less the noise's reach) far from the surface,
    /// by the Lipschitz-scaled field near it, with the field's sign.
    #[test]
    fn displacement_steps_by_the_child_far_from_the_surface() {
        let (a, inv) = (0.5, 1.0 / 2.53);
        let reach = a * NOISE_BOUND;
        for n in [-1.0f32, 0.0, 1.0] {
            // Far outside and far inside: the child's distance less the reach.
            assert_eq!(displaced(4.0f32, n, a, inv), 4.0 - reach);
            assert_eq!(displaced(-4.0f32, n, a, inv), -4.0 + reach);
            // Near: the scaled field, zero where it is.
            let near = displaced(0.2f32, n, a, inv);
            assert!((near - (0.2 + n * a) * inv).abs() < 1e-6, "{near}");
        }
        assert_eq!(displaced(0.5f32, -1.0, a, inv), 0.0);
        // Skipping the noise far away gives the same bits; near, it is not skipped.
        let far = reach * (1.0 + inv) / (1.0 - inv);
        for d in [far * 1.02, -far * 1.02, 9.0, -9.0] {
            for n in [-NOISE_BOUND, 0.3, NOISE_BOUND] {
                assert_eq!(
                    displaced_far(d, a, inv),
                    Some(displaced(d, n, a, inv)),
                    "{d} {n}"
                );
            }
        }
        assert_eq!(displaced_far(far * 0.99, a, inv), None);
        assert_eq!(displaced_far(0.0f32, a, inv), None);
    }

    /// The twist's stated stretch is the Jacobian's largest singular value (by finite
    /// differences of the map at points of that radius).
    #[test]
    fn twist_constant_is_the_largest_stretch() {
        let rate = 0.7f64;
        for r in [0.0, 0.5, 2.0, 5.0] {
            let map = |p: glam::DVec3| {
                let (s, c) = (-rate * p.z).sin_cos();
                glam::DVec3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z)
            };
            let p = glam::DVec3::new(r, 0.0, 0.3);
            let h = 1e-6;
            let cols = [glam::DVec3::X, glam::DVec3::Y, glam::DVec3::Z]
                .map(|e| (map(p + e * h) - map(p - e * h)) / (2.0 * h));
            let j = glam::DMat3::from_cols(cols[0], cols[1], cols[2]);
            // Largest singular value by power iteration on JᵀJ.
            let jtj = j.transpose() * j;
            let mut v = glam::DVec3::new(0.3, 0.5, 0.8);
            for _ in 0..200 {
                v = (jtj * v).normalize();
            }
            let sigma = (jtj * v).length().sqrt();
            let want = twist_lipschitz(rate as f32, r);
            assert!((sigma - want).abs() < 1e-5, "r {r}: {sigma} vs {want}");
        }
    }
}
