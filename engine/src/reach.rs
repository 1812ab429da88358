//! Reach: how far along a ray a distance bound provably stays above a threshold, from one
//! evaluation.
//!
//! Sphere tracing steps by the distance `f(p)` because the field is Lipschitz-1 in every
//! direction. Along one direction `u` many fields change far more slowly: a plane with normal `n`
//! at rate `|n·u|`, an infinite cylinder at rate `|u⊥|` (the part of `u` across its axis), a box's
//! slab `|q_i| − h_i` at rate `|u_i|`. A ray that grazes a wall or runs along a tunnel can then
//! advance to where the wall could first be met, not just by its distance to it.
//!
//! A **reach** `r` at a point `p`, for a [`Ray`] (direction `u`, threshold `c0 + c1·s`) and a
//! polarity `σ = ±1`, certifies `σ·f(p + s·u) > c0 + c1·s` for every `s` in `[0, r)`. Leaves give
//! lines (value minus rate times `s`); operators combine reaches without looking at the lines:
//! `min(a, b)` stays above a threshold while both do (the lesser reach), `max(a, b)` while either
//! does (the greater), and a difference `max(a, −b)` flips the polarity of `b`. Polarities are
//! fixed per node when the tape is compiled. Smooth blends, repetitions and mirrors certify with
//! their Lipschitz-1 ball, `(σ·v − c0) / (1 + c1)`, which is also every leaf's floor, so a reach
//! is never shorter than the ball step of the same value.
//!
//! Round surfaces know more than a line: along a ray an infinite cylinder's field is exactly
//! `|Q + s·W| − R`, so its reach is where the ray first meets the cylinder grown or shrunk by the
//! threshold ([`chord`], a quadratic). A ray crossing the seed demo's cross tunnels runs to their
//! far wall in one step instead of a dozen ball steps: `cone-lerp` 0.310 → 0.279 evaluations per
//! pixel, 34.87M → 33.82M instructions per frame, 0.969x frame time (16 pairs); `cone` 1.638 →
//! 1.599, 0.993x.
//!
//! For a quad's cone, `c0` and `c1` hold the cone radius and the hit epsilon at the start and
//! their growth per unit along the axis: the field is Lipschitz-1 sideways, so points of the cone
//! stay above the hit epsilon while the axis stays above `c0 + c1·s`. Pixel rays use `c0 = c1 =
//! 0` and land where a surface could first be (on a plane met at any angle, on it).

use crate::primitive::{Lane, V3};

/// The direction and threshold a reach is measured for (see the module docs): `dir` is a unit
/// vector in the evaluation frame, and the field must stay above `c0 + c1·s` at distance `s`.
#[derive(Clone, Copy, Debug)]
pub struct Ray<L> {
    pub dir: V3<L>,
    pub c0: L,
    pub c1: L,
    /// `1 / (1 + c1)` or a little less: the ball's reach per unit of distance above `c0`.
    inv_ball: L,
}

impl<L: Lane> Ray<L> {
    #[inline(always)]
    pub fn new(dir: V3<L>, c0: L, c1: L) -> Ray<L> {
        Ray {
            dir,
            c0,
            c1,
            inv_ball: (L::splat(1.0) + c1).recip_below(),
        }
    }

    /// The same ray with the threshold starting at `c0` instead.
    #[inline(always)]
    pub fn with_c0(self, c0: L) -> Ray<L> {
        Ray { c0, ..self }
    }

    /// The same ray on another lane type (lane for lane).
    #[inline(always)]
    pub fn map<M: Lane>(&self, f: impl Fn(L) -> M) -> Ray<M> {
        Ray {
            dir: V3::new(f(self.dir.x), f(self.dir.y), f(self.dir.z)),
            c0: f(self.c0),
            c1: f(self.c1),
            inv_ball: f(self.inv_ball),
        }
    }
}

/// Reach of a line `a − rate·s` (`rate ≥ 0`) above the ray's threshold: `(a − c0) / (rate + c1)`
/// (or a little less: a reciprocal from below), 0 where `a` is not above `c0` (or is NaN), and
/// very large or infinite where neither line falls.
#[inline(always)]
pub fn line<L: Lane>(a: L, rate: L, ray: &Ray<L>) -> L {
    let zero = L::splat(0.0);
    let num = (a - ray.c0).max(zero);
    num * (rate + ray.c1).max(L::splat(1e-30)).recip_below()
}

/// The reach every Lipschitz-1 bound `v` (signed by the polarity) has: its ball.
#[inline(always)]
pub fn ball<L: Lane>(v: L, neg: bool, ray: &Ray<L>) -> L {
    (signed(v, neg) - ray.c0).max(L::splat(0.0)) * ray.inv_ball
}

/// `v` for polarity `+`, `−v` for `−`.
#[inline(always)]
pub fn signed<L: Lane>(v: L, neg: bool) -> L {
    if neg {
        -v
    } else {
        v
    }
}

/// Reach of a box with half-extents `h` at local point `q` (a distance scale `sc` applied to its
/// value `v`), for local direction `w` (the ray's direction in the box's frame, times `sc`).
/// Outside, `f ≥ max_i sc·(|q_i| − h_i)`, each slab falling at rate `|w_i|` at most: the box is
/// not met before every slab the point is outside of could be crossed. Inside (polarity `−`), the
/// point stays inside while every slab holds it. Either way at least the ball.
#[inline(always)]
pub fn cuboid<L: Lane>(
    q: V3<L>,
    w: V3<L>,
    h: glam::Vec3,
    sc: f32,
    v: L,
    neg: bool,
    ray: &Ray<L>,
) -> L {
    let k = L::splat;
    let slab = |qi: L, hi: f32, wi: L| line(signed((qi.abs() - k(hi)) * k(sc), neg), wi.abs(), ray);
    let (a, b, c) = (
        slab(q.x, h.x, w.x),
        slab(q.y, h.y, w.y),
        slab(q.z, h.z, w.z),
    );
    let slabs = if neg {
        a.min(b).min(c)
    } else {
        a.max(b).max(c)
    };
    slabs.max(ball(v, neg, ray))
}

/// Reach of a capped cylinder along Z (radius `r`, half-height `hh`), as [`cuboid`]: outside the
/// infinite cylinder or beyond a cap plane; inside both.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn cylinder<L: Lane>(
    q: V3<L>,
    w: V3<L>,
    r: f32,
    hh: f32,
    sc: f32,
    v: L,
    neg: bool,
    ray: &Ray<L>,
) -> L {
    let k = L::splat;
    let (qx, qy) = (q.x * k(sc), q.y * k(sc));
    // The side's chord where it is longer than its line (a NaN in it leaves the line's).
    let side = chord(
        qx * qx + qy * qy,
        qx * w.x + qy * w.y,
        w.x * w.x + w.y * w.y,
        r * sc,
        neg,
        ray,
    )
    .max(line(
        signed((L::hypot2(q.x, q.y) - k(r)) * k(sc), neg),
        L::hypot2(w.x, w.y),
        ray,
    ));
    let cap = line(signed((q.z.abs() - k(hh)) * k(sc), neg), w.z.abs(), ray);
    let both = if neg { side.min(cap) } else { side.max(cap) };
    both.max(ball(v, neg, ray))
}

/// Reach of a sphere of radius `r` at local point `q` (a distance scale `sc` applied to its value
/// `v`), for local direction `w` (as in [`cuboid`]): along the ray its field is exactly `|Q +
/// s·W| − R` (`Q = sc·q`, `R = sc·r`), so its [`chord`], or the ball where that is longer.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn sphere<L: Lane>(q: V3<L>, w: V3<L>, r: f32, sc: f32, v: L, neg: bool, ray: &Ray<L>) -> L {
    let qs = q * L::splat(sc);
    chord(qs.dot(qs), qs.dot(w), w.dot(w), r * sc, neg, ray).max(ball(v, neg, ray))
}

/// Reach of an infinite cylinder along axis `axis` (radius `r`) at local point `q` (a distance
/// scale `sc` applied to its value `v`), for local direction `w` (as in [`cuboid`]). The field
/// changes only across the axis, at rate `|w⊥|` at most: a line. Along the ray it is exactly
/// `|Q + s·W| − R` (`Q = sc·q⊥`, `W = w⊥`, `R = sc·r`), so the reach is also where the ray first
/// meets the cylinder of radius `R ± (c0 + c1·s)`, a quadratic in `s` (see [`chord`]): a ray
/// crossing a tunnel runs to its far wall in one step instead of creeping along the ball steps
/// the line gives where it crosses the axis, and a ray that passes a cylinder by is certified
/// past it. The longer of the two.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn infinite_cylinder<L: Lane>(
    q: V3<L>,
    w: V3<L>,
    axis: usize,
    r: f32,
    sc: f32,
    v: L,
    neg: bool,
    ray: &Ray<L>,
) -> L {
    let ((qa, qb), (wa, wb)) = match axis {
        0 => ((q.y, q.z), (w.y, w.z)),
        1 => ((q.x, q.z), (w.x, w.z)),
        _ => ((q.x, q.y), (w.x, w.y)),
    };
    let linear = line(signed(v, neg), L::hypot2(wa, wb), ray);
    let k = L::splat(sc);
    let (qa, qb) = (qa * k, qb * k);
    let exact = chord(
        qa * qa + qb * qb,
        qa * wa + qb * wb,
        wa * wa + wb * wb,
        r * sc,
        neg,
        ray,
    );
    // (A NaN in the quadratic's reach leaves the line's.)
    exact.max(linear)
}

/// Reach of the field `|Q + s·W| − R` of a round surface along a ray (a cylinder's, with `Q` and
/// `W` across its axis, or a sphere's), from `qq = |Q|²`, `qw = Q·W` and `ww = |W|²`: for
/// polarity `+` (outside) where `|Q + s·W|` first falls to `R + c0 + c1·s`, for `−` (inside)
/// where it first rises to `R − c0 − c1·s`. Squared, either is a quadratic `a·s² + 2b·s + c = 0`
/// (`a = ww − c1²`, `c` the sign of the point's margin now) whose first positive root is taken
/// in a form without cancellation, from below (a reciprocal from below). 0 where the point is
/// not above the threshold now, infinite where an outside ray never meets it (and is clear of
/// it beyond rounding).
///
/// Inside, `c < 0`: as `s` grows, the threshold radius shrinks to 0 at `R0 / c1` while `|Q +
/// s·W|` stays at least 0, so a crossing comes first, at the root `(√D − b) / a = −c / (b + √D)`
/// (`D = b² − ac`). Outside, `c > 0` and the threshold only grows: with `a < 0` (it widens faster than the ray
/// moves across) the roots have opposite signs and the positive one is the crossing; with `a ≥
/// 0` there is one ahead only if the roots are real and the ray closes in (`b < 0`).
#[inline(always)]
pub fn chord<L: Lane>(qq: L, qw: L, ww: L, radius: f32, neg: bool, ray: &Ray<L>) -> L {
    let (zero, k) = (L::splat(0.0), L::splat);
    let a = ww - ray.c1 * ray.c1;
    // Each root in whichever of its two forms adds terms of one sign (`(−b ± √D) / a` or `c /
    // (−b ∓ √D)`), so neither cancels.
    if neg {
        let r0 = k(radius) - ray.c0;
        let c = qq - r0 * r0;
        let inside = c.cmp_lt(zero) & r0.cmp_gt(zero);
        // Only lanes inside the shrunk surface gain (the seed demo's points are inside one or two
        // of its three tunnels): none, no quadratic.
        if !L::any(inside) {
            return zero;
        }
        let b = qw + r0 * ray.c1;
        let sq = (b * b - a * c).max(zero).sqrt();
        // The root `(√D − b) / a`, as `−c / (b + √D)` where `b ≥ 0`.
        let s = L::select(
            b.cmp_ge(zero),
            L::select((b + sq).cmp_gt(zero), -c * (b + sq).recip_below(), zero),
            L::select(a.cmp_gt(zero), (sq - b) * a.recip_below(), zero),
        );
        L::select(inside, s, zero)
    } else {
        let r1 = k(radius) + ray.c0;
        let b = qw - r1 * ray.c1;
        let c = qq - r1 * r1;
        let disc = b * b - a * c;
        let sq = disc.max(zero).sqrt();
        // The root `c / (√D − b)`, as `(b + √D) / −a` where `b ≥ 0` (then only `a < 0` has one).
        let s = L::select(
            b.cmp_lt(zero),
            c * (sq - b).recip_below(),
            L::select(a.cmp_lt(zero), (b + sq) * (-a).recip_below(), zero),
        );
        let ahead = a.cmp_lt(zero) | (disc.cmp_ge(zero) & b.cmp_lt(zero));
        // Never met: certified all the way, but only where `c > 0` is beyond rounding (a point
        // on the threshold by a hair, moving off, is left to the line).
        let clear = c.cmp_gt(qq * k(1e-5));
        let never = L::select(clear, L::splat(f32::INFINITY), zero);
        let s = L::select(ahead, s, never);
        L::select(c.cmp_gt(zero), s, zero)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tape;
    use crate::Shape;
    use glam::{DVec3, Vec3};
    use proptest::prelude::*;

    fn shapes() -> Vec<Shape> {
        let b = Shape::cuboid(Vec3::new(1.0, 2.0, 0.5)).unwrap();
        let c = Shape::infinite_cylinder(crate::shape::Axis::Y, 0.7).unwrap();
        let s = Shape::sphere(0.8).unwrap();
        let p = Shape::plane(Vec3::new(0.0, 0.6, 0.8), -0.3).unwrap();
        vec![
            b.clone(),
            c.clone(),
            p.clone(),
            Shape::cylinder(0.6, 1.2)
                .unwrap()
                .rotate(Vec3::new(0.3, -0.7, 1.1), 37.0)
                .unwrap(),
            b.clone().subtract(&c),
            b.clone().subtract(&c.clone().union(&s)),
            b.clone().intersect(&s.clone().translate(DVec3::X).unwrap()),
            s.clone()
                .smooth_union(&b.clone().translate(DVec3::Y).unwrap(), 0.4)
                .unwrap(),
            b.clone()
                .rotate(Vec3::new(0.3, -0.7, 1.1), 37.0)
                .unwrap()
                .scale(1.7)
                .unwrap(),
            b.clone()
                .scale_xyz(Vec3::new(1.0, 2.5, 0.6))
                .unwrap()
                .subtract(&p),
            Shape::round_box(Vec3::new(1.0, 0.6, 0.8), 0.3)
                .unwrap()
                .subtract(&Shape::round_box(Vec3::splat(0.5), 0.2).unwrap()),
            c.subtract(&b.clone().subtract(&s)),
        ]
    }

    fn unit(v: [f32; 3]) -> Option<Vec3> {
        let v = Vec3::from_array(v);
        (v.length() > 0.1).then(|| v.normalize())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// A reach is never contradicted along its ray: sampled points before it stay above the
        /// threshold line, and it is never shorter than the ball step.
        #[test]
        fn reach_holds_along_the_ray(
            which in 0usize..12,
            p in prop::array::uniform3(-3.0f32..3.0),
            u in prop::array::uniform3(-1.0f32..1.0),
            c0 in 0.0f32..0.3,
            c1 in 0.0f32..0.05,
            origin in prop::array::uniform3(-5.0f64..5.0),
        ) {
            let Some(u) = unit(u) else { return Ok(()) };
            let shape = &shapes()[which];
            let t = tape::compile(shape, DVec3::from_array(origin)).unwrap();
            let p = Vec3::from_array(p);
            let ray = Ray::new(V3::new(u.x, u.y, u.z), c0, c1);
            let (v, r) = t.reach(p, &ray);
            prop_assert_eq!(v.to_bits(), t.eval(p).to_bits());
            // SIMD lanes: the same value bit for bit, the reach from a reciprocal from below.
            let lanes = |rv: f32, rr: f32| {
                prop_assert_eq!(rv.to_bits(), v.to_bits());
                prop_assert!(rr <= r * (1.0 + 1e-6) && rr >= r * (1.0 - 1.0 / 512.0), "lane reach {rr}, scalar {r}");
                Ok(())
            };
            let s8 = |x: f32| crate::primitive::f32x8::splat(x);
            let (v8, r8) = t.reach_lanes(V3::new(s8(p.x), s8(p.y), s8(p.z)), &ray.map(s8));
            lanes(v8.to_array()[3], r8.to_array()[3])?;
            let s16 = |x: f32| crate::primitive::f32x16::splat(x);
            let (v16, r16) = t.reach_lanes(V3::new(s16(p.x), s16(p.y), s16(p.z)), &ray.map(s16));
            lanes(v16.to_array()[11], r16.to_array()[11])?;
            prop_assert!(r >= 0.0 && !r.is_nan());
            let ball = ((v - c0) / (1.0 + c1)).max(0.0);
            prop_assert!(r >= ball * (1.0 - 1e-5), "reach {r} below ball {ball}");
            let end = r.min(20.0);
            for k in (0..200).filter(|_| r > 0.0) {
                let s = end * k as f32 / 200.0;
                let f = t.eval(p + u * s);
                prop_assert!(
                    f > c0 + c1 * s - 1e-4 * (1.0 + s),
                    "shape {which}: f({s}) = {f} below {} within reach {r}", c0 + c1 * s
                );
            }
        }
    }

    /// The first `s` in `[0, 4000]` where a cylinder's signed field along a ray falls to the
    /// threshold `c0 + c1·s`, found in `f64` by stepping finely and bisecting (`None` if never).
    fn first_crossing(q: [f64; 3], w: [f64; 3], r: f64, c: (f64, f64), neg: bool) -> Option<f64> {
        let g = |s: f64| {
            let f = (0..3)
                .map(|i| (q[i] + s * w[i]).powi(2))
                .sum::<f64>()
                .sqrt()
                - r;
            (if neg { -f } else { f }) - c.0 - c.1 * s
        };
        let (mut lo, step) = (0.0, 1e-3);
        while lo < 4000.0 {
            let hi = lo + step * (1.0 + lo);
            if g(hi) <= 0.0 {
                let (mut a, mut b) = (lo, hi);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if g(m) <= 0.0 {
                        b = m
                    } else {
                        a = m
                    }
                }
                return Some(a);
            }
            lo = hi;
        }
        None
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        /// An infinite cylinder's reach (axes 0 to 2) and a sphere's (3), from either side of its
        /// surface and for pixel rays and cones alike, never passes the first point where its
        /// field falls to the threshold, and (where the point is above it) gets to within a hair
        /// of that point.
        #[test]
        fn a_round_surfaces_reach_runs_to_where_the_threshold_is_first_met(
            axis in 0usize..4,
            r in 0.2f32..30.0,
            q in prop::array::uniform3(-40.0f32..40.0),
            u in prop::array::uniform3(-1.0f32..1.0),
            c0 in 0.0f32..0.5,
            c1 in 0.0f32..0.1,
            neg in any::<bool>(),
        ) {
            let Some(u) = unit(u) else { return Ok(()) };
            let (qv, uv) = (Vec3::from_array(q), u);
            let across = |v: Vec3| match axis {
                0 => [v.y, v.z, 0.0],
                1 => [v.x, v.z, 0.0],
                2 => [v.x, v.y, 0.0],
                _ => v.to_array(),
            };
            let (qa, wa) = (across(qv), across(uv));
            let v = Vec3::from_array(qa).length() - r;
            let ray = Ray::new(V3::new(u.x, u.y, u.z), c0, c1);
            let p = V3::new(qv.x, qv.y, qv.z);
            let at = |p: V3<f32>, ray: &Ray<f32>| match axis {
                3 => sphere(p, ray.dir, r, 1.0, v, neg, ray),
                _ => infinite_cylinder(p, ray.dir, axis, r, 1.0, v, neg, ray),
            };
            let reach = at(p, &ray);
            prop_assert!(reach >= 0.0, "reach {reach}");
            let f64s = |a: [f32; 3]| a.map(|x| x as f64);
            let truth = first_crossing(f64s(qa), f64s(wa), r as f64, (c0 as f64, c1 as f64), neg);
            let tol = |s: f64| 1e-4 * (1.0 + s);
            match truth {
                Some(s) => {
                    prop_assert!(reach as f64 <= s + tol(s), "reach {reach} passes the crossing at {s}");
                    prop_assert!(reach as f64 >= 0.998 * s - tol(s), "reach {reach} short of the crossing at {s}");
                }
                // (A point on the threshold within rounding is left to the line.)
                None if signed(v, neg) - c0 > 1e-3 => {
                    prop_assert!(reach >= 3000.0, "reach {reach}, never crossed")
                }
                None => {}
            }
            // Every lane type gives the same reach, up to its reciprocal from below.
            let s8 = crate::primitive::f32x8::splat;
            let ray8 = ray.map(s8);
            let p8 = V3::new(s8(p.x), s8(p.y), s8(p.z));
            let r8 = match axis {
                3 => sphere(p8, ray8.dir, r, 1.0, s8(v), neg, &ray8),
                _ => infinite_cylinder(p8, ray8.dir, axis, r, 1.0, s8(v), neg, &ray8),
            };
            let r8 = r8.to_array()[5];
            prop_assert!(r8 <= reach * (1.0 + 1e-6) && r8 >= reach * (1.0 - 1.0 / 512.0), "lanes {r8}, scalar {reach}");
        }
    }

    #[test]
    fn a_ray_across_a_drilled_tunnel_reaches_its_far_wall_in_one_step() {
        // Inside the seed demo's cross tunnel along Z, a ray along Y (across its axis) near its
        // wall: the line allows the distance to the wall, the chord the whole crossing.
        let solid = Shape::cuboid(Vec3::splat(40.0))
            .unwrap()
            .subtract(&Shape::infinite_cylinder(crate::shape::Axis::Z, 25.0).unwrap());
        let t = tape::compile(&solid, DVec3::ZERO).unwrap();
        let u = Vec3::new(-0.06, 1.0, 0.1).normalize();
        let p = Vec3::new(-10.0, -20.0, 20.0);
        let eps = 0.16;
        let ray = Ray::new(V3::new(u.x, u.y, u.z), eps, 0.0);
        let (v, r) = t.reach(p, &ray);
        assert!(
            (v - (625f32.sqrt() - 500f32.sqrt())).abs() < 1e-3,
            "distance {v}"
        );
        let at = p + u * r;
        let radial = (at.x * at.x + at.y * at.y).sqrt();
        assert!(r > 40.0, "reach {r} (distance {v})");
        assert!(
            radial <= 25.0 - eps + 1e-3 && radial > 25.0 - eps - 0.05,
            "lands at the wall: {radial}"
        );
    }

    #[test]
    fn grazing_a_plane_reaches_it_in_one_step() {
        let plane = Shape::plane(Vec3::Z, 0.0).unwrap();
        let t = tape::compile(&plane, DVec3::ZERO).unwrap();
        let u = Vec3::new(1.0, 0.0, -0.05).normalize();
        let p = Vec3::new(0.0, 0.0, 1.0);
        let ray = Ray::new(V3::new(u.x, u.y, u.z), 0.0, 0.0);
        let (v, r) = t.reach(p, &ray);
        assert_eq!(v, 1.0);
        // The plane is met 1 / sin(angle) ≈ 20 units away; a ball step is 1.
        let hit = p + u * r;
        assert!(hit.z.abs() < 1e-4, "lands on the plane: {hit}");
        assert!(r > 19.9);
    }

    #[test]
    fn a_ray_along_a_drilled_tunnel_reaches_its_wall() {
        // The seed demo's solid: a box with three tunnels; from the tunnel's axis toward its wall.
        let tunnels = Shape::infinite_cylinder(crate::shape::Axis::X, 25.0)
            .unwrap()
            .union(&Shape::infinite_cylinder(crate::shape::Axis::Y, 25.0).unwrap())
            .union(&Shape::infinite_cylinder(crate::shape::Axis::Z, 25.0).unwrap());
        let solid = Shape::cuboid(Vec3::splat(40.0)).unwrap().subtract(&tunnels);
        let t = tape::compile(&solid, DVec3::new(0.0, -200.0, 0.0)).unwrap();
        let u = Vec3::new(0.12, 1.0, 0.05).normalize();
        let ray = Ray::new(V3::new(u.x, u.y, u.z), 0.0, 0.0);
        // At the tunnel's mouth, 160 units along the ray.
        let p = u * (160.0 / u.y);
        let (v, r) = t.reach(p, &ray);
        let at = p + u * r + Vec3::new(0.0, -200.0, 0.0);
        let radial = (at.x * at.x + at.z * at.z).sqrt();
        assert!(r > 5.0 * v, "reach {r}, distance {v}");
        assert!(radial <= 25.0 + 1e-3, "stays inside the tunnel: {radial}");
    }
}

#[cfg(test)]
mod field_tests {
    use super::*;
    use crate::{field::Field, Environment, Scene, Shape};
    use glam::{DVec3, Vec3};
    use proptest::prelude::*;

    /// A floor and thin walls on it, as separate objects (the field's union of their reaches).
    fn scene() -> Scene {
        let mut shapes = vec![Shape::plane(Vec3::Z, 0.0).unwrap()];
        for (k, y) in [4.0, 7.0, 11.0].iter().enumerate() {
            let x = k as f64 * 1.3 - 2.6;
            shapes.push(
                Shape::cuboid(Vec3::new(0.6, 0.01, 0.08))
                    .unwrap()
                    .translate(DVec3::new(x, *y, 0.08))
                    .unwrap(),
            );
        }
        shapes.push(
            Shape::sphere(0.5)
                .unwrap()
                .smooth_union(
                    &Shape::cuboid(Vec3::splat(0.3))
                        .unwrap()
                        .translate(DVec3::X)
                        .unwrap(),
                    0.2,
                )
                .unwrap()
                .translate(DVec3::new(1.0, 9.0, 0.6))
                .unwrap(),
        );
        Scene::new(shapes, Environment::default()).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(500))]

        /// The field's reach over a list of objects holds along its ray, and its distance and
        /// object are those of a plain scan.
        #[test]
        fn field_reach_holds_along_the_ray(
            p in prop::array::uniform3(-3.0f32..3.0),
            u in prop::array::uniform3(-1.0f32..1.0),
            c0 in 0.0f32..0.1,
            c1 in 0.0f32..0.02,
        ) {
            let u = Vec3::from_array(u);
            if u.length() < 0.1 { return Ok(()) }
            let u = u.normalize();
            let scene = scene();
            let field = Field::compile(&scene, DVec3::new(0.0, 0.0, 0.4), &[0, 1, 2, 3, 4]);
            let list = field.all();
            let p = Vec3::new(p[0], p[1] * 4.0 + 6.0, p[2] * 0.2 + 0.2);
            let ray = Ray::new(V3::new(u.x, u.y, u.z), c0, c1);
            let (d, who, r) = field.scan_reach(V3::new(p.x, p.y, p.z), Some(&ray), &list);
            let (d0, who0) = field.nearest(p, &list);
            prop_assert_eq!(d.to_bits(), d0.to_bits());
            prop_assert_eq!(who, who0);
            let end = r.min(30.0);
            for k in (0..400).filter(|_| r > 0.0) {
                let s = end * k as f32 / 400.0;
                let f = field.distance(p + u * s, &list);
                prop_assert!(f > c0 + c1 * s - 1e-4 * (1.0 + s), "f({s}) = {f} within reach {r}");
            }
        }
    }
}
