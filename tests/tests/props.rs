//! Property tests: every primitive and operator compiles to a Lipschitz-1 bound; finite repetition is
//! never above the true distance of its copies and is Lipschitz-1 within a cell; a quad's cone
//! ([`engine::View::quad_cone`]) contains its pixel rays, and a cone step never passes a surface a
//! per-pixel ray of the quad would hit; cone-rendered depth is never behind sphere-rendered depth.

use engine::field::Field;
use engine::outline::{Outline, Solid};
use engine::primitive::{f32x4, V3};
use engine::{tape, Camera, Environment, Frame, Method, Quality, Scene, Shape};
use glam::{DVec3, Vec3};
use proptest::prelude::*;
use sdf_tests::{near_edge, render_with};

fn v3(r: std::ops::Range<f32>) -> impl Strategy<Value = Vec3> {
    (r.clone(), r.clone(), r).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn leaf() -> impl Strategy<Value = Shape> {
    prop_oneof![
        (0.1f32..3.0).prop_map(|r| Shape::sphere(r).unwrap()),
        v3(0.1..3.0).prop_map(|h| Shape::cuboid(h).unwrap()),
        (v3(0.2..3.0), 0.0f32..1.0)
            .prop_map(|(h, k)| Shape::round_box(h, k * h.min_element()).unwrap()),
        (v3(-2.0..2.0), v3(-2.0..2.0), 0.1f32..1.0)
            .prop_map(|(a, b, r)| Shape::capsule(a, b, r).unwrap()),
        (0.1f32..2.0, 0.1f32..2.0).prop_map(|(r, h)| Shape::cylinder(r, h).unwrap()),
        (0.5f32..3.0, 0.1f32..0.5).prop_map(|(a, b)| Shape::torus(a, b).unwrap()),
        (0.1f32..2.0, 0.0f32..2.0, 0.1f32..2.0).prop_map(|(h, a, b)| Shape::cone(h, a, b).unwrap()),
        (v3(-1.0..1.0), -2.0f64..2.0).prop_filter_map("zero normal", |(n, o)| {
            (n.length() > 0.1).then(|| Shape::plane(n, o).unwrap())
        }),
    ]
}

/// Random shape trees of primitives, CSG, blends and transforms (no repetition: see its own test).
fn shape() -> impl Strategy<Value = Shape> {
    leaf().prop_recursive(3, 12, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a.union(&b)),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a.intersect(&b)),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| a.subtract(&b)),
            (inner.clone(), inner.clone(), 0.01f32..2.0)
                .prop_map(|(a, b, k)| a.smooth_union(&b, k).unwrap()),
            (inner.clone(), inner.clone(), 0.01f32..2.0)
                .prop_map(|(a, b, k)| a.smooth_intersect(&b, k).unwrap()),
            (inner.clone(), inner.clone(), 0.01f32..2.0)
                .prop_map(|(a, b, k)| a.smooth_subtract(&b, k).unwrap()),
            (inner.clone(), v3(-3.0..3.0)).prop_map(|(a, o)| a.translate(o.as_dvec3()).unwrap()),
            (inner.clone(), v3(-1.0..1.0), -360.0f32..360.0)
                .prop_filter_map("zero axis", |(a, ax, deg)| (ax.length() > 0.1)
                    .then(|| a.rotate(ax, deg).unwrap())),
            (inner.clone(), 0.1f32..5.0).prop_map(|(a, k)| a.scale(k).unwrap()),
            (inner.clone(), v3(0.05..5.0)).prop_map(|(a, k)| a.scale_xyz(k).unwrap()),
            (inner, any::<[bool; 3]>()).prop_map(|(a, m)| a.mirror(m)),
        ]
    })
}

/// Shapes for the outline property: the random trees, some of them repeated.
fn outlined() -> impl Strategy<Value = Shape> {
    prop_oneof![
        3 => shape(),
        1 => (shape(), v3(0.5..4.0), (1u32..4, 1u32..3, 1u32..3)).prop_filter_map(
            "infinite or too dense to repeat",
            |(s, spacing, n)| s
                .repeat(spacing, [n.0, n.1, n.2])
                .ok()
                .filter(|r| tape::compile(r, DVec3::ZERO).is_ok())
        ),
    ]
}

/// Pairs of points: anywhere in the box, and close pairs (where a kink would show).
fn pairs() -> impl Strategy<Value = Vec<(Vec3, Vec3)>> {
    prop::collection::vec(
        (
            v3(-6.0..6.0),
            v3(-1.0..1.0),
            prop_oneof![Just(1e-3f32), Just(0.1), Just(3.0)],
        )
            .prop_map(|(a, d, s)| (a, a + d * s)),
        32,
    )
}

fn lipschitz_ok(fa: f32, fb: f32, a: Vec3, b: Vec3) -> bool {
    (fa - fb).abs() <= (a - b).length() * (1.0 + 1e-4) + 1e-5 * (1.0 + fa.abs().max(fb.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// |f(a) − f(b)| ≤ |a − b|·(1 + 1e-4) + 1e-5 (relative to the magnitude, for f32 rounding).
    #[test]
    fn every_primitive_and_operator_is_lipschitz_1(s in shape(), pts in pairs()) {
        let t = tape::compile(&s, DVec3::ZERO).unwrap();
        for (a, b) in pts {
            let (fa, fb) = (t.eval(a), t.eval(b));
            prop_assert!(fa.is_finite() && fb.is_finite(), "{fa} {fb} for {s:?}");
            prop_assert!(lipschitz_ok(fa, fb, a, b), "|{fa} - {fb}| > |{a} - {b}| for {s:?}");
        }
    }

    /// The field over several objects (min over `max(tape, box distance)`, with box pruning) is
    /// Lipschitz-1 too, compiled relative to an arbitrary origin.
    #[test]
    fn the_scene_field_is_lipschitz_1(
        shapes in prop::collection::vec(shape(), 1..5),
        origin in v3(-5.0..5.0),
        pts in pairs(),
    ) {
        let scene = Scene::new(shapes, Environment::default()).unwrap();
        let ids: Vec<u32> = (0..scene.objects().len() as u32).collect();
        let field = Field::compile(&scene, origin.as_dvec3(), &ids);
        let all = field.all();
        for (a, b) in pts {
            let (fa, fb) = (field.distance(a, &all), field.distance(b, &all));
            if fa.is_infinite() && fb.is_infinite() {
                continue; // every object was empty (culled at construction)
            }
            prop_assert!(lipschitz_ok(fa, fb, a, b), "|{fa} - {fb}| > |{a} - {b}|");
        }
    }

    /// Finite repetition of centred copies whose boxes stay inside their cells (spacing at least the
    /// child's box, the usual case): never above the true distance outside (brute force over all copies
    /// of an exact child), never deeper than it inside, the same sign, and Lipschitz-1 for pairs in the
    /// same cell.
    #[test]
    fn repetition_is_a_bound_and_lipschitz_within_a_cell(
        child in leaf().prop_filter("bounded and centred", |s| !matches!(
            s.node(),
            engine::shape::Node::Plane { .. } | engine::shape::Node::Capsule { .. }
        )),
        gap in v3(1.001..2.0),
        count in (1u32..4, 1u32..4, 1u32..3),
        pts in pairs(),
    ) {
        let b = engine::bounds::shape_bounds(&child);
        let spacing = (b.hi - b.lo).as_vec3() * gap;
        check_repeat(&child, spacing, [count.0, count.1, count.2], &pts, true)?;
    }

    /// The same with overlapping copies (spacing down to 0.15 of the child's box) and off-centre
    /// children (capsules), whose boxes reach into neighbouring cells (before bb72ea2 the field read 0 in
    /// empty space there: see `repeat_reads_zero_in_the_hole_of_overlapping_tori`). (Overlapping copies are evaluated exactly
    /// where their box contains the point and bounded by their box elsewhere, so the bound may jump at
    /// a neighbour's box: no Lipschitz check within a cell here.)
    #[test]
    fn repetition_of_overlapping_copies_is_a_bound(
        child in leaf().prop_filter("bounded", |s| !matches!(s.node(), engine::shape::Node::Plane { .. })),
        // (Down to the overlap the engine accepts: engine::tape::MAX_REPEAT_OVERLAP neighbours.)
        gap in v3(0.15..1.0),
        count in (1u32..4, 1u32..4, 1u32..3),
        pts in pairs(),
    ) {
        let b = engine::bounds::shape_bounds(&child);
        let spacing = (b.hi - b.lo).as_vec3() * gap;
        check_repeat(&child, spacing, [count.0, count.1, count.2], &pts, false)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, failure_persistence: None, ..ProptestConfig::default() })]

    /// What an outline claims about a box holds on a grid of points in it (the solid is where the
    /// distance is not positive): an absent solid has no point there, and the midpoint of two
    /// points of a convex one is in it too.
    #[test]
    fn outlines_tell_the_truth(s in outlined(), c in v3(-4.0..4.0), h in v3(0.05..3.0)) {
        let t = tape::compile(&s, DVec3::ZERO).unwrap();
        let region = engine::bounds::Aabb::centred(c.as_dvec3(), h.as_dvec3());
        let n = 6;
        let grid: Vec<Vec3> = (0..n * n * n)
            .map(|i| {
                let f = |k: usize| (k as f32 / (n - 1) as f32) * 2.0 - 1.0;
                c + h * Vec3::new(f(i % n), f(i / n % n), f(i / (n * n)))
            })
            .collect();
        match Outline::new(&s).solid_in(&region) {
            Solid::Absent => {
                for p in &grid {
                    prop_assert!(t.eval(*p) > -1e-4, "solid at {p} in {region:?}: {s:?}");
                }
            }
            Solid::Convex => {
                let inside: Vec<Vec3> = grid.into_iter().filter(|p| t.eval(*p) < -1e-3).collect();
                for (i, a) in inside.iter().enumerate() {
                    for b in &inside[i + 1..] {
                        let m = (*a + *b) * 0.5;
                        prop_assert!(t.eval(m) <= 1e-3, "{m}, between {a} and {b}, is outside: {s:?}");
                    }
                }
            }
            Solid::Unknown => {}
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 384, failure_persistence: None, ..ProptestConfig::default() })]

    /// A shape's box holds its solid, and [`engine::bounds::bounds_within`] every point where its
    /// value is below the level asked for, on a grid over the shapes' space.
    #[test]
    fn boxes_hold_their_levels(s in outlined(), delta in prop_oneof![Just(0.0f64), 0.01f64..1.0]) {
        let t = tape::compile(&s, DVec3::ZERO).unwrap();
        let b = engine::bounds::bounds_within(&s, delta).expand(1e-3);
        let n = 13;
        for i in 0..n * n * n {
            let f = |k: usize| (k as f32 / (n - 1) as f32) * 16.0 - 8.0;
            let p = Vec3::new(f(i % n), f(i / n % n), f(i / (n * n)));
            prop_assert!(
                t.eval(p) >= delta as f32 - 1e-4 || b.contains(p.as_dvec3()),
                "{} at {p} outside {b:?}: {s:?}", t.eval(p)
            );
        }
    }
}

/// A smooth union's box holds the bulge a thin rod scaled long makes with a box: the scale
/// divides the rod's distance by its stretch, so its value stays within the blend's reach far
/// past the rod's end (a case the outline property found).
#[test]
fn a_smooth_union_box_holds_a_scaled_rods_bulge() {
    let rod = Shape::cylinder(0.618, 1.79)
        .unwrap()
        .scale_xyz(Vec3::new(0.05, 2.88, 0.61))
        .unwrap();
    let slab = Shape::round_box(Vec3::new(0.2, 2.53, 2.17), 0.0).unwrap();
    let s = rod
        .union(&Shape::sphere(0.1).unwrap())
        .smooth_union(&slab, 1.81)
        .unwrap();
    let t = tape::compile(&s, DVec3::ZERO).unwrap();
    let p = Vec3::new(-0.05, -3.5, -0.05);
    assert!(t.eval(p) < -0.01, "{}", t.eval(p));
    // The operands' boxes grown by k/4 end above y = −3.
    let b = engine::bounds::shape_bounds(&s);
    assert!(b.contains(p.as_dvec3()), "{b:?}");
    let region = engine::bounds::Aabb::centred(p.as_dvec3(), DVec3::splat(0.05));
    assert_ne!(Outline::new(&s).solid_in(&region), Solid::Absent);
}

/// Repetition against brute force (see the properties above).
fn check_repeat(
    child: &Shape,
    spacing: Vec3,
    count: [u32; 3],
    pts: &[(Vec3, Vec3)],
    lipschitz_in_cells: bool,
) -> Result<(), TestCaseError> {
    let rep = match tape::compile(&child.repeat(spacing, count).unwrap(), DVec3::ZERO) {
        Ok(t) => t,
        // Copies overlapping more neighbours than the engine accepts: a clear error, nothing to check.
        Err(e) if !lipschitz_in_cells && e.0.contains("overlap more than") => return Ok(()),
        Err(e) => return Err(TestCaseError::fail(e.0)),
    };
    let one = tape::compile(child, DVec3::ZERO).unwrap();
    let mid = Vec3::from_array(count.map(|n| (n as f32 - 1.0) * 0.5));
    let truth = |p: Vec3| {
        let mut best = f32::INFINITY;
        for i in 0..count[0] {
            for j in 0..count[1] {
                for k in 0..count[2] {
                    let c = (Vec3::new(i as f32, j as f32, k as f32) - mid) * spacing;
                    best = best.min(one.eval(p - c));
                }
            }
        }
        best
    };
    let cell = |p: Vec3| -> [i32; 3] {
        std::array::from_fn(|i| {
            ((p[i] / spacing[i] + mid[i]).round() as i32).clamp(0, count[i] as i32 - 1)
        })
    };
    for &(a, b) in pts {
        for p in [a, b] {
            let (r, t) = (rep.eval(p), truth(p));
            // Outside: at most the true distance. Inside: a bound may be shallower, not deeper.
            let tol = 1e-4 * (1.0 + t.abs());
            if t >= 0.0 {
                prop_assert!(r <= t + tol, "repeat {r} above the true {t} at {p}");
            } else {
                prop_assert!(r >= t - tol, "repeat {r} deeper than the true {t} at {p}");
            }
            // Never "empty" inside a copy, never "solid" (or 0: a hit) outside every copy.
            if t < -tol {
                prop_assert!(r <= 0.0, "repeat {r} positive inside a copy ({t}) at {p}");
            } else if t > tol {
                prop_assert!(
                    r > 0.0,
                    "repeat {r} not positive outside every copy ({t}) at {p}"
                );
            }
        }
        if lipschitz_in_cells && cell(a) == cell(b) {
            let (fa, fb) = (rep.eval(a), rep.eval(b));
            prop_assert!(
                lipschitz_ok(fa, fb, a, b),
                "|{fa} - {fb}| > |{a} - {b}| in one cell"
            );
        }
    }
    Ok(())
}

/// Regression test (fixed in bb72ea2), the shrunk counterexample: two tori (major 2.83, minor 0.1) 0.5 apart along Y. The origin is 2.73 from
/// both rings, but it lies inside the neighbouring copy's bounding box, whose distance (0) the repeat
/// took as the bound: the field read 0 in empty space, so a ray through the hole stopped there (a
/// phantom hit).
#[test]
fn repeat_reads_zero_in_the_hole_of_overlapping_tori() {
    let torus = Shape::torus(2.8317006, 0.1).unwrap();
    let rep = torus.repeat(Vec3::splat(0.5), [1, 2, 1]).unwrap();
    let d = tape::compile(&rep, DVec3::ZERO).unwrap().eval(Vec3::ZERO);
    assert!(
        d > 2.0,
        "field {d} at the centre of the rings (true distance 2.73)"
    );
}

// ---- cones ---------------------------------------------------------------------------------------

/// A random camera looking at the origin from 6-20 units away, with a random field of view.
fn camera() -> impl Strategy<Value = Camera> {
    (v3(-1.0..1.0), 6.0f64..20.0, 20.0f32..120.0).prop_filter_map("degenerate", |(d, r, fov)| {
        let d = d.normalize_or_zero();
        (d.length() > 0.5 && d.z.abs() < 0.95)
            .then(|| Camera::look_at(d.as_dvec3() * r, DVec3::ZERO, fov))
    })
}

/// A few random primitives within 4 units of the origin.
fn small_scene() -> impl Strategy<Value = Vec<Shape>> {
    prop::collection::vec(
        (
            prop_oneof![
                (0.2f32..1.5).prop_map(|r| Shape::sphere(r).unwrap()),
                v3(0.1..1.5).prop_map(|h| Shape::cuboid(h).unwrap()),
                (0.5f32..1.5, 0.1f32..0.4).prop_map(|(a, b)| Shape::torus(a, b).unwrap()),
            ],
            v3(-3.0..3.0),
        )
            .prop_map(|(s, o)| s.translate(o.as_dvec3()).unwrap()),
        1..5,
    )
}

/// First hit along a ray by fine sphere tracing (tiny epsilon, many steps), or infinity.
fn first_hit(field: &Field, dir: Vec3, t_max: f32) -> f32 {
    let all = field.all();
    let mut t = 0.0;
    for _ in 0..20_000 {
        let d = field.distance(dir * t, &all);
        if d < 1e-5 {
            return t;
        }
        t += d;
        if t > t_max {
            break;
        }
    }
    f32::INFINITY
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

    /// `View::quad_cone` contains every pixel ray of its quad: angle to the axis ≤ atan(s).
    #[test]
    fn quad_cone_contains_the_quad_rays(
        cam in camera(),
        // (Tall images at a wide horizontal FOV would have a vertical FOV past 180°.)
        (w, h) in (8u32..200).prop_flat_map(|w| (Just(w), 1..=w)),
        q in (0.0f64..1.0, 0.0f64..1.0, 1u32..64, 1u32..64),
    ) {
        let view = cam.view(w, h);
        let (x0, y0) = ((q.0 * w as f64) as u32, (q.1 * h as f64) as u32);
        let (qw, qh) = (q.2.min(w - x0), q.3.min(h - y0));
        let (dir, s) = view.quad_cone(x0, y0, qw, qh);
        for y in y0..y0 + qh {
            for x in x0..x0 + qw {
                let d = view.pixel_dir(x, y);
                let c = dir.dot(d);
                // tan of the angle from the cross product: exact for small angles too (the dot
                // product alone loses ~1e-3 to rounding near 1).
                let tan = dir.cross(d).length() / c;
                prop_assert!(c > 0.0 && tan <= s + 1e-6, "pixel ({x},{y}) outside the cone: {tan} > {s}");
            }
        }
    }

    /// March a quad's cone the way the renderer does (`t += (d − t s) / (1 + s)` while
    /// `d > (1 + split) t s + ε`): no pixel ray of the quad hits a surface before the quad's final `t`.
    #[test]
    fn a_cone_step_never_passes_a_surface_a_pixel_ray_would_hit(
        shapes in small_scene(),
        cam in camera(),
        q in (0.0f64..1.0, 0.0f64..1.0, prop_oneof![Just(2u32), Just(4), Just(8), Just(16), Just(32)]),
    ) {
        let (w, h) = (64u32, 48u32);
        let scene = Scene::new(shapes, Environment::default()).unwrap();
        let ids: Vec<u32> = (0..scene.objects().len() as u32).collect();
        let field = Field::compile(&scene, cam.position, &ids);
        let all = field.all();
        let view = cam.view(w, h);
        let (x0, y0) = ((q.0 * (w - 1) as f64) as u32, (q.1 * (h - 1) as f64) as u32);
        let (qw, qh) = (q.2.min(w - x0), q.2.min(h - y0));
        let (dir, s) = view.quad_cone(x0, y0, qw, qh);
        let quality = Quality::default();
        let mut t = 0.0f32;
        for _ in 0..quality.max_steps {
            let d = field.distance(dir * t, &all);
            let eps = (t * view.pixel_size * quality.eps_scale).max(quality.eps_min);
            if d > t * s * (1.0 + quality.split) + eps && t < 100.0 {
                t += (d - t * s) / (1.0 + s);
            } else {
                break;
            }
        }
        for y in y0..y0 + qh {
            for x in x0..x0 + qw {
                let hit = first_hit(&field, view.pixel_dir(x, y), t + 1.0);
                prop_assert!(hit >= t * (1.0 - 1e-5) - 1e-5, "pixel ({x},{y}) hits at {hit} before the quad's t {t}");
            }
        }
    }

    /// Cone-rendered depth is never farther than sphere-rendered depth by more than the hit epsilon
    /// (or than where the ray enters that solid) where the sphere tracer hits, and hit/miss differs
    /// only within 1 pixel of the sphere image's silhouette. Grazes of the hit epsilon are exempt,
    /// for depth and for hit/miss: see [`PixelRay::grazes`] and
    /// `cone_passes_a_surface_the_sphere_tracer_hits`.
    #[test]
    fn cone_depth_is_never_behind_sphere_depth(shapes in small_scene(), cam in camera()) {
        let (w, h) = (48u32, 32u32);
        let scene = Scene::new(shapes, Environment::default()).unwrap();
        let q = Quality { max_steps: 1000, ..Quality::default() };
        let (sph, _) = render_with(&scene, &cam, Method::Sphere, q, w, h).unwrap();
        let (cone, _) = render_with(&scene, &cam, Method::Cone, q, w, h).unwrap();
        let pixel = cam.view(w, h).pixel_size;
        for i in 0..sph.depth.len() {
            let ts = sph.depth[i];
            if ts.is_finite() && cone.depth[i].is_finite() {
                let eps = (ts * pixel * q.eps_scale).max(q.eps_min);
                let ray = PixelRay::new(&scene, &cam, w, h, i);
                prop_assert!(
                    cone.depth[i] <= ts + eps + 1e-4
                        || cone.depth[i] <= ray.solid_entry(ts, eps, sph.object[i]) + 0.1 * eps
                        || ray.grazes(ts, eps, sph.object[i]),
                    "pixel {i}: cone {} behind sphere {ts}", cone.depth[i]
                );
            }
            if (sph.object[i] == Frame::MISS) != (cone.object[i] == Frame::MISS) {
                // The method that hit may have only grazed: passed within its hit epsilon of a
                // surface without entering the solid (the other one's samples stepped over that band).
                let (t, object) = if sph.object[i] == Frame::MISS {
                    (cone.depth[i], cone.object[i])
                } else {
                    (sph.depth[i], sph.object[i])
                };
                let eps = (t * pixel * q.eps_scale).max(q.eps_min);
                prop_assert!(
                    near_edge(&sph.object, w, h, i, 1)
                        || PixelRay::new(&scene, &cam, w, h, i).grazes(t, eps, object),
                    "pixel {i}: hit/miss differs off the silhouette, and the hit at {t} enters the solid"
                );
            }
        }
    }
}

/// One pixel's ray through a scene's field, for judging a hit after the fact.
struct PixelRay {
    field: Field,
    dir: Vec3,
}

impl PixelRay {
    fn new(scene: &Scene, cam: &Camera, w: u32, h: u32, i: usize) -> PixelRay {
        let ids: Vec<u32> = (0..scene.objects().len() as u32).collect();
        PixelRay {
            field: Field::compile(scene, cam.position, &ids),
            dir: cam.view(w, h).pixel_dir(i as u32 % w, i as u32 / w),
        }
    }

    /// Scene object `object`'s distance at ray distance `t`.
    fn distance(&self, t: f32, object: u32) -> f32 {
        self.field
            .distance(self.dir * t, &[object as engine::field::Local])
    }

    /// Where the ray enters `object`'s solid within four epsilons after `t` (sampled every 1/64
    /// epsilon), infinity if it does not. A hit is declared where the ray enters the epsilon band,
    /// up to `eps / cos θ` before that entry on a slanted surface; a method that refines its hit
    /// toward the surface may report the entry itself.
    fn solid_entry(&self, t: f32, eps: f32, object: u32) -> f32 {
        (0..=256)
            .map(|k| t + eps * k as f32 / 64.0)
            .find(|&tk| self.distance(tk, object) <= 0.0)
            .unwrap_or(f32::INFINITY)
    }

    /// Did a hit at `t` on `object` only graze it? Hits are declared within the hit epsilon, so a
    /// ray passing within it of an edge "hits" or not depending on where its samples land; a real
    /// hit crosses into that object's solid right after, a graze leaves the epsilon band first (or
    /// stays outside the solid for four epsilons). Grazes are not marching errors: the ray may
    /// still enter another object, or another part of this one, just behind, which the other
    /// method hits.
    fn grazes(&self, t: f32, eps: f32, object: u32) -> bool {
        for k in 0..=16 {
            let tk = t + eps * k as f32 * 0.25;
            let d = self.distance(tk, object);
            if d <= 0.0 {
                return false;
            }
            // The band's width grows with the distance (at most in proportion).
            if d > eps * (tk / t) {
                return true;
            }
        }
        true
    }
}

/// Once a counterexample of `cone_depth_is_never_behind_sphere_depth`: two boxes, camera below them
/// looking up at 96.96°, 48x32, default knobs with `max_steps` 1000. Per-pixel tracing "hits" the thin
/// box at (33, 27) only by passing within the hit epsilon of its edge (a graze, see [`grazes`]); every
/// real hit of the sphere tracer must be matched by cone marching.
#[test]
fn cone_passes_a_surface_the_sphere_tracer_hits() {
    let shapes = vec![
        Shape::cuboid(Vec3::new(0.40157855, 0.18363646, 0.1))
            .unwrap()
            .translate(DVec3::new(
                1.5847476720809937,
                -1.6289681196212769,
                -2.8156185150146484,
            ))
            .unwrap(),
        Shape::cuboid(Vec3::new(0.25710553, 1.145779, 1.3998961))
            .unwrap()
            .translate(DVec3::new(
                2.052577018737793,
                0.8742289543151855,
                -1.7846375703811646,
            ))
            .unwrap(),
    ];
    let scene = Scene::new(shapes, Environment::default()).unwrap();
    let cam = Camera {
        position: DVec3::new(0.0, -4.834912061691284, -3.552974581718445),
        forward: Vec3::new(0.0, 0.8058187, 0.59216243),
        up: Vec3::Z,
        hfov_deg: 96.95875,
    };
    let q = Quality {
        max_steps: 1000,
        ..Quality::default()
    };
    let (w, h) = (48, 32);
    let (sph, _) = render_with(&scene, &cam, Method::Sphere, q, w, h).unwrap();
    let (cone, _) = render_with(&scene, &cam, Method::Cone, q, w, h).unwrap();
    let pixel = cam.view(w, h).pixel_size;
    let mut bad = Vec::new();
    for i in 0..sph.depth.len() {
        let ts = sph.depth[i];
        let eps = (ts * pixel * q.eps_scale).max(q.eps_min);
        if ts.is_finite()
            && cone.depth[i].is_finite()
            && cone.depth[i] > ts + eps + 1e-4
            && !PixelRay::new(&scene, &cam, w, h, i).grazes(ts, eps, sph.object[i])
        {
            bad.push((
                i % w as usize,
                i / w as usize,
                ts,
                sph.object[i],
                cone.depth[i],
                cone.object[i],
            ));
        }
    }
    println!("(x, y, sphere t, object, cone t, object): {bad:?}");
    assert!(
        bad.is_empty(),
        "{} pixels behind the sphere-traced surface",
        bad.len()
    );
}

/// A case `cone_depth_is_never_behind_sphere_depth` found (in about one run of ten): a small sphere
/// seen past a nearer one. A packet ray that had stepped over-relaxed landed past the small
/// sphere's near side, where its reach ahead was infinite (the ray was moving away from it), and
/// the step was kept as if that reach also held behind the sample: two holes in the sphere, one
/// of them off its silhouette. Every method now sees what `sphere` sees there.
#[test]
fn a_relaxed_packet_step_never_jumps_a_small_spheres_near_side() {
    let ball = |r: f32, x: f64, y: f64, z: f64| {
        Shape::sphere(r)
            .unwrap()
            .translate(DVec3::new(x, y, z))
            .unwrap()
    };
    let shapes = vec![
        ball(
            0.24426165,
            -0.640324056148529,
            -1.15300714969635,
            -1.0636892318725586,
        ),
        ball(
            0.38232982,
            2.4100751876831055,
            -2.3350112438201904,
            -1.4145026206970215,
        ),
        Shape::cuboid(Vec3::new(0.77250665, 1.2314458, 1.0989419))
            .unwrap()
            .translate(DVec3::new(-1.3909404277801514, -2.9238243103027344, 0.0))
            .unwrap(),
    ];
    let cam = Camera {
        position: DVec3::new(-8.90913578193186, 4.516748959560042, 0.7139360352244057),
        forward: Vec3::new(0.88965374, -0.45103619, -0.071292646),
        up: Vec3::Z,
        hfov_deg: 35.559788,
    };
    let (w, h) = (48u32, 32u32);
    let scene = Scene::new(shapes, Environment::default()).unwrap();
    let q = Quality {
        max_steps: 1000,
        ..Quality::default()
    };
    let (sph, _) = render_with(&scene, &cam, Method::Sphere, q, w, h).unwrap();
    // The pixel that showed the background through the far sphere.
    assert_eq!(
        sph.object[24 * 48 + 30],
        1,
        "sphere sees the far sphere there"
    );
    for m in [Method::Relaxed, Method::Cone, Method::ConeLerp] {
        for tile in [64, 32, 16, 8, 4] {
            let (f, _) = render_with(&scene, &cam, m, Quality { tile, ..q }, w, h).unwrap();
            for i in 0..f.object.len() {
                assert!(
                    (f.object[i] == Frame::MISS) == (sph.object[i] == Frame::MISS)
                        || near_edge(&sph.object, w, h, i, 1),
                    "{m:?}, tiles of {tile}: pixel ({}, {}) is {} where sphere sees {}",
                    i % 48,
                    i / 48,
                    f.object[i],
                    sph.object[i]
                );
            }
        }
    }
}

/// Points in the ball of radius `r` around `c`: its centre, the ends of its axes, and `n` more
/// spread through it (a fixed sequence, so failures reproduce with the case).
fn ball_points(c: Vec3, r: f32, n: usize) -> Vec<Vec3> {
    let mut pts = vec![c];
    for a in [Vec3::X, Vec3::Y, Vec3::Z] {
        pts.push(c + a * r * 0.999);
        pts.push(c - a * r * 0.999);
    }
    let mut s = 0x2545_f491_u32;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s as f32 / u32::MAX as f32 * 2.0 - 1.0
    };
    while pts.len() < n {
        let d = Vec3::new(u(), u(), u());
        if d.length() <= 1.0 {
            pts.push(c + d * r);
        }
    }
    pts
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, failure_persistence: None, ..ProptestConfig::default() })]

    /// A shape pruned for a ball gives the whole shape's values and gradients, bit for bit, at
    /// points in the ball, on one lane and on four (the promise of `engine::prune`).
    #[test]
    fn a_pruned_shape_equals_the_whole_inside_its_ball(
        s in outlined(),
        c in v3(-4.0..4.0),
        r in 0.01f32..3.0,
    ) {
        let pruned = engine::prune::prune(&s, c.as_dvec3(), r as f64);
        let (full, part) = (
            tape::compile(&s, DVec3::ZERO).unwrap(),
            tape::compile(&pruned.shape, DVec3::ZERO).unwrap(),
        );
        let pts = ball_points(c, r, 40);
        for p in &pts {
            let (a, b) = (full.eval(*p), part.eval(*p));
            prop_assert!(a.to_bits() == b.to_bits(), "{a} != {b} at {p} (dropped {}): {s:?}", pruned.dropped);
            let v = V3::new(p.x, p.y, p.z);
            let (ga, gb) = (full.gradient_lanes(v), part.gradient_lanes(v));
            prop_assert!(
                [ga.g.x, ga.g.y, ga.g.z].map(f32::to_bits) == [gb.g.x, gb.g.y, gb.g.z].map(f32::to_bits),
                "gradients differ at {p}: {:?} != {:?}: {s:?}", ga.g, gb.g
            );
            let (lo, hi) = pruned.range;
            prop_assert!((lo..=hi).contains(&(a as f64)), "{a} outside the range {lo}..{hi} at {p}: {s:?}");
        }
        for q in pts.chunks_exact(4) {
            let lanes = |i: usize| f32x4::new([q[0][i], q[1][i], q[2][i], q[3][i]]);
            let (x, y, z) = (lanes(0), lanes(1), lanes(2));
            let (a, b) = (full.eval4(x, y, z), part.eval4(x, y, z));
            prop_assert!(a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
        }
    }
}
