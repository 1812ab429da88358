//! 2D profiles and the two sweeps that make solids of them: extrusion along Z and revolution
//! about Z (after Inigo Quilez's 2D distance functions and his `opExtrusion`/`opRevolution`).
//!
//! Each profile's distance is exact in its plane (circle, rounded rectangle, polygon, arc), and
//! both sweeps keep an exact profile exact: extrusion is the 2D distance and the height joined as
//! a box joins its axes, revolution is the 2D distance at (distance from the axis − offset,
//! height). A revolved profile that reaches across the axis (`x < −offset`) loses that part, whose
//! distance still counts: a bound there (the 2D distance is to more than the solid holds, never
//! farther), exact again when the profile is mirror-symmetric about the axis (the lost part is
//! never the nearer). Written once over a [`Lane`], like the 3D primitives in [`crate::primitive`], so
//! every SIMD lane equals the `f32` value bit for bit, and the same code on
//! [`crate::dual::Dual`] lanes gives the gradient.

use crate::primitive::{Lane, V3};
use crate::shape::{Profile, Sweep};
use glam::Vec2;

/// `v` in every lane.
#[inline(always)]
fn k<L: Lane>(v: f32) -> L {
    L::splat(v)
}

/// The signed distance from `(x, y)` to `profile` in its plane.
#[inline(always)]
pub fn profile<L: Lane>(profile: &Profile, x: L, y: L) -> L {
    match profile {
        Profile::Circle(r) => L::hypot2(x, y) - k(*r),
        Profile::Rect { half, r } => {
            let (dx, dy) = (x.abs() - k(half.x - r), y.abs() - k(half.y - r));
            L::hypot2(dx.max(k(0.0)), dy.max(k(0.0))) + dx.max(dy).min(k(0.0)) - k(*r)
        }
        Profile::Polygon(pts) => polygon(pts, x, y),
        Profile::Arc {
            radius,
            thickness,
            aperture,
        } => {
            // The ring's end caps are at angle `aperture` either side of +Y.
            let (sx, sy) = (aperture.sin(), aperture.cos());
            let x = x.abs();
            let cap = L::hypot2(x - k(sx * radius), y - k(sy * radius));
            let ring = (L::hypot2(x, y) - k(*radius)).abs();
            L::select((k::<L>(sy) * x).cmp_gt(k::<L>(sx) * y), cap, ring) - k(*thickness)
        }
    }
}

/// A polygon's signed distance: the nearest edge's distance, negative where a ray from the
/// point crosses the outline an odd number of times (Quilez's `sdPolygon`, exact).
#[inline(always)]
fn polygon<L: Lane>(v: &[Vec2], x: L, y: L) -> L {
    let n = v.len();
    let (wx, wy) = (x - k(v[0].x), y - k(v[0].y));
    let mut d = wx * wx + wy * wy;
    let mut s = k::<L>(1.0);
    for i in 0..n {
        let (vi, vj) = (v[i], v[(i + n - 1) % n]);
        let e = vj - vi;
        let ee = e.dot(e);
        let (wx, wy) = (x - k(vi.x), y - k(vi.y));
        let t = ((wx * k(e.x) + wy * k(e.y)) / k(ee)).clamp(0.0, 1.0);
        let (bx, by) = (wx - k::<L>(e.x) * t, wy - k::<L>(e.y) * t);
        d = d.min(bx * bx + by * by);
        // The edge crosses the horizontal through the point, to its right: flip the sign.
        let cross = k::<L>(e.x) * wy;
        let cross2 = k::<L>(e.y) * wx;
        let up = y.cmp_ge(k(vi.y)) & y.cmp_lt(k(vj.y)) & cross.cmp_gt(cross2);
        let down = y.cmp_lt(k(vi.y)) & y.cmp_ge(k(vj.y)) & cross.cmp_le(cross2);
        s = L::select(up | down, -s, s);
    }
    s * d.sqrt()
}

/// The solid `sweep` makes of `profile`, at `q` in its frame.
#[inline(always)]
pub fn swept<L: Lane>(sweep: Sweep, p: &Profile, q: V3<L>) -> L {
    match sweep {
        Sweep::Extrude(h) => {
            let d = profile(p, q.x, q.y);
            let w = q.z.abs() - k(h);
            d.max(w).min(k(0.0)) + L::hypot2(d.max(k(0.0)), w.max(k(0.0)))
        }
        Sweep::Revolve(o) => profile(p, L::hypot2(q.x, q.y) - k(o), q.z),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Brute-force distance from a point to a polygon's outline (dense samples of each edge),
    /// signed by a crossing count of its own.
    fn polygon_reference(v: &[Vec2], p: Vec2) -> f64 {
        let mut best = f64::INFINITY;
        let mut inside = false;
        for i in 0..v.len() {
            let (a, b) = (v[i].as_dvec2(), v[(i + 1) % v.len()].as_dvec2());
            let p = p.as_dvec2();
            let e = b - a;
            let t = ((p - a).dot(e) / e.dot(e)).clamp(0.0, 1.0);
            best = best.min((p - (a + e * t)).length());
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * e.x {
                inside = !inside;
            }
        }
        if inside {
            -best
        } else {
            best
        }
    }

    proptest! {
        /// An L-shaped (concave) polygon's distance is the exact signed distance to its outline.
        #[test]
        fn polygon_is_exact(x in -4.0f32..4.0, y in -4.0f32..4.0) {
            let v = [
                Vec2::new(-1.0, -1.0),
                Vec2::new(2.0, -1.0),
                Vec2::new(2.0, 0.5),
                Vec2::new(0.0, 0.5),
                Vec2::new(0.0, 2.0),
                Vec2::new(-1.0, 2.0),
            ];
            let got = polygon(&v, x, y) as f64;
            let want = polygon_reference(&v, Vec2::new(x, y));
            prop_assert!((got - want).abs() < 1e-5, "{got} vs {want}");
        }

        /// The arc is exact: against dense samples of its centre line, less the thickness.
        #[test]
        fn arc_is_exact(x in -3.0f32..3.0, y in -3.0f32..3.0, ap in 0.2f32..3.1) {
            let a = Profile::Arc { radius: 1.5, thickness: 0.2, aperture: ap };
            let got = profile(&a, x, y) as f64;
            let mut want = f64::INFINITY;
            for i in 0..=20_000 {
                let t = (ap as f64) * (2.0 * i as f64 / 20_000.0 - 1.0);
                let c = glam::DVec2::new(t.sin(), t.cos()) * 1.5;
                want = want.min((glam::DVec2::new(x as f64, y as f64) - c).length());
            }
            want -= 0.2;
            prop_assert!((got - want).abs() < 2e-3 * (1.0 + want.abs()), "{got} vs {want}");
        }
    }
}
