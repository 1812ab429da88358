//! Distance formulas of the primitives and of the CSG blends, in `f32`, each at the origin of its own frame.
//!
//! These are the closed forms (after Inigo Quilez's catalogue) that the compiled tape calls; the tests
//! compare them against brute-force distances and check that each is Lipschitz-1.

use glam::{Vec2, Vec3};

/// Sphere of radius `r`.
#[inline]
pub fn sphere(p: Vec3, r: f32) -> f32 {
    p.length() - r
}

/// Axis-aligned box with half-extents `b`.
#[inline]
pub fn cuboid(p: Vec3, b: Vec3) -> f32 {
    let q = p.abs() - b;
    q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
}

/// Box with half-extents `b` and edges rounded by `r`.
#[inline]
pub fn round_box(p: Vec3, b: Vec3, r: f32) -> f32 {
    cuboid(p, b - Vec3::splat(r)) - r
}

/// Half-space `n · p <= h` (`n` unit length).
#[inline]
pub fn plane(p: Vec3, n: Vec3, h: f32) -> f32 {
    n.dot(p) - h
}

/// Capsule around segment `a`–`b`.
#[inline]
pub fn capsule(p: Vec3, a: Vec3, b: Vec3, r: f32) -> f32 {
    let pa = p - a;
    let ba = b - a;
    let len2 = ba.length_squared();
    let h = if len2 > 0.0 {
        (pa.dot(ba) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (pa - ba * h).length() - r
}

/// Capped cylinder along Z.
#[inline]
pub fn cylinder(p: Vec3, r: f32, half_h: f32) -> f32 {
    let d = Vec2::new(Vec2::new(p.x, p.y).length() - r, p.z.abs() - half_h);
    d.x.max(d.y).min(0.0) + d.max(Vec2::ZERO).length()
}

/// Infinite cylinder of radius `r` along the axis with index `axis`.
#[inline]
pub fn infinite_cylinder(p: Vec3, axis: usize, r: f32) -> f32 {
    let q = match axis {
        0 => Vec2::new(p.y, p.z),
        1 => Vec2::new(p.x, p.z),
        _ => Vec2::new(p.x, p.y),
    };
    q.length() - r
}

/// Torus in the XY plane.
#[inline]
pub fn torus(p: Vec3, major: f32, minor: f32) -> f32 {
    Vec2::new(Vec2::new(p.x, p.y).length() - major, p.z).length() - minor
}

/// Capped cone along Z, radius `r1` at `z = -h` and `r2` at `z = +h` (exact).
#[inline]
pub fn cone(p: Vec3, h: f32, r1: f32, r2: f32) -> f32 {
    let q = Vec2::new(Vec2::new(p.x, p.y).length(), p.z);
    let k1 = Vec2::new(r2, h);
    let k2 = Vec2::new(r2 - r1, 2.0 * h);
    let ca = Vec2::new(
        q.x - q.x.min(if q.y < 0.0 { r1 } else { r2 }),
        q.y.abs() - h,
    );
    let k2len2 = k2.length_squared();
    let cb = q - k1 + k2 * ((k1 - q).dot(k2) / k2len2).clamp(0.0, 1.0);
    let s = if cb.x < 0.0 && ca.y < 0.0 { -1.0 } else { 1.0 };
    s * ca.length_squared().min(cb.length_squared()).sqrt()
}

/// Polynomial smooth minimum with blend radius `k > 0` (Lipschitz-1: its weights sum to one).
#[inline]
pub fn smooth_min(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Polynomial smooth maximum with blend radius `k > 0`.
#[inline]
pub fn smooth_max(a: f32, b: f32, k: f32) -> f32 {
    -smooth_min(-a, -b, k)
}

/// Distance from `p` to the outside of the box `[lo, hi]` (0 inside). Infinite bounds are allowed.
#[inline]
pub fn box_exterior(p: Vec3, lo: Vec3, hi: Vec3) -> f32 {
    (lo - p).max(p - hi).max(Vec3::ZERO).length()
}
