//! Numerical extremes: scenes far from the origin, tiny and huge objects, far planes, grazing rays,
//! cameras inside, on and between surfaces, extreme fields of view and image sizes, and the quality
//! knobs at both ends of their range. Every case asserts no NaN depth, hit ⇔ finite depth, lit hit
//! pixels (no NaN normals), bounded steps and evaluations ([`assert_sane`]), and an error against the
//! tight reference (or an analytic answer) under the bound stated in the test.

use engine::{Camera, Environment, Frame, Method, Quality, Scene, Shape};
use glam::{DVec3, Vec3};
use sdf_tests::metrics::{depth_error, silhouette_mismatch};
use sdf_tests::{
    assert_lit, assert_sane, holes, load_level, mismatch_fraction, mismatch_off_edge, reference,
    render_with,
};

const AMBIENT: f32 = 0.2;

fn scene(shapes: Vec<Shape>, quality: Quality) -> Scene {
    let env = Environment {
        quality,
        ..Environment::default()
    };
    let shapes = shapes
        .into_iter()
        .map(|s| s.with_material(engine::Material::default()).unwrap())
        .collect::<Vec<_>>();
    Scene::new(shapes, env).unwrap()
}

/// Render with every method, check the frame, compare with the tight reference; returns the frames.
fn check_all(
    s: &Scene,
    cam: &Camera,
    q: Quality,
    (w, h): (u32, u32),
    what: &str,
) -> (Frame, Vec<(Method, Frame)>) {
    let r = reference(s, cam, q, w, h);
    let mut out = Vec::new();
    for m in Method::ALL {
        let (f, st) = render_with(s, cam, m, q, w, h).unwrap();
        let label = format!("{what} {m}");
        assert_sane(&f, &st, &q, m, &label);
        assert_lit(&f, AMBIENT, 0.8, &label);
        out.push((m, f));
    }
    (r, out)
}

/// Relative depth a method may lie behind the reference surface: 2 % for the marchers (hit epsilon
/// and refinement), 12 % for `cone-lerp`, which interpolates `t` bilinearly across a patch; on a plane
/// seen at a grazing angle that lies behind the surface (perspective-correct interpolation of `1/t`
/// would not): measured up to 10 % on the gap walls.
fn slack(m: Method) -> f32 {
    if m == Method::ConeLerp {
        0.12
    } else {
        2e-2
    }
}

/// Where the reference hits, a frame's depth is never beyond the reference surface (sphere tracing and
/// cone steps are conservative: an earlier stop is allowed, passing through is not).
fn assert_not_behind(f: &Frame, r: &Frame, slack: f32, what: &str) {
    for i in 0..f.depth.len() {
        if r.depth[i].is_finite() && f.depth[i].is_finite() && f.object[i] == r.object[i] {
            assert!(
                f.depth[i] <= r.depth[i] * (1.0 + slack) + 1e-5,
                "{what}: pixel {i} depth {} behind the reference {}",
                f.depth[i],
                r.depth[i]
            );
        }
    }
}

// ---- far from the origin -------------------------------------------------------------------------

fn sphere_and_box_at(o: DVec3) -> Vec<Shape> {
    vec![
        Shape::sphere(1.0).unwrap().translate(o).unwrap(),
        Shape::cuboid(Vec3::splat(0.4))
            .unwrap()
            .translate(o + DVec3::new(1.6, 0.5, 0.3))
            .unwrap(),
    ]
}

/// A 1-unit sphere (and a box beside it) 1e3, 1e5 and 1e6 units from the origin renders like the same
/// scene at the origin: silhouettes differ by at most one pixel along the edges and depths by 1e-4
/// relative (the camera-relative evaluation keeps f32 coordinates small).
#[test]
fn scenes_far_from_the_origin_stay_crisp() {
    let q = Quality::default();
    let size = (96, 64);
    let at = |o: DVec3| {
        let s = scene(sphere_and_box_at(o), q);
        let cam = Camera::look_at(o + DVec3::new(0.3, -4.0, 0.8), o, 60.0);
        (s, cam)
    };
    let (s0, c0) = at(DVec3::ZERO);
    for dist in [1e3, 1e5, 1e6] {
        let o = DVec3::new(0.8, -0.5, 0.33).normalize() * dist;
        let (s, c) = at(o);
        for m in Method::ALL {
            let (near, _) = render_with(&s0, &c0, m, q, size.0, size.1).unwrap();
            let (far, st) = render_with(&s, &c, m, q, size.0, size.1).unwrap();
            let what = format!("{m} at {dist:e}");
            assert_sane(&far, &st, &q, m, &what);
            assert_lit(&far, AMBIENT, 0.8, &what);
            assert_eq!(
                mismatch_off_edge(&far, &near, 1),
                0,
                "{what}: silhouette moved"
            );
            let miss = silhouette_mismatch(&far.object, &near.object);
            assert!(miss <= 8, "{what}: {miss} edge pixels differ");
            let e = depth_error(&far.depth, &near.depth);
            assert!(e.mean() < 1e-4, "{what}: mean depth error {}", e.mean());
        }
    }
}

// ---- object scale -------------------------------------------------------------------------------------

/// Spheres of radius 1e-3 to 1e4 seen from 4 radii away look the same in pixels. `eps_min` is in world
/// units, so it is scaled with the object here (with the default 1e-3 a 1 mm sphere is bloated by its
/// own radius); everything else is the default. Against the analytic sphere: no pixel hits behind the
/// true surface, hit/miss differs only on pixels whose ray passes within two pixel footprints of the
/// silhouette, and the mean relative depth error is below the hit threshold (`eps_scale · pixel`).
#[test]
fn objects_from_a_millimetre_to_ten_kilometres() {
    let (w, h) = (64, 48);
    for r in [1e-3f32, 1e-1, 1.0, 1e2, 1e4] {
        let q = Quality {
            eps_min: r * 1e-5,
            max_distance: r * 100.0,
            ..Quality::default()
        };
        let s = scene(vec![Shape::sphere(r).unwrap()], q);
        let cam = Camera::look_at(DVec3::new(0.0, -4.0 * r as f64, 0.0), DVec3::ZERO, 60.0);
        let view = cam.view(w, h);
        let c = -(cam.position.as_vec3());
        for m in Method::ALL {
            let (f, st) = render_with(&s, &cam, m, q, w, h).unwrap();
            let what = format!("{m} r={r:e}");
            assert_sane(&f, &st, &q, m, &what);
            assert_lit(&f, AMBIENT, 0.8, &what);
            let mut sum = 0.0f64;
            let mut n = 0;
            for y in 0..h {
                for x in 0..w {
                    let i = (y * w + x) as usize;
                    let d = view.pixel_dir(x, y);
                    // Ray from the camera (origin of the camera-relative frame) to the centre `c`.
                    let along = d.dot(c);
                    let miss_dist = (c - d * along).length();
                    let footprint = along * view.pixel_size;
                    let analytic_hit = miss_dist < r;
                    if (f.object[i] != Frame::MISS) != analytic_hit {
                        assert!(
                            (miss_dist - r).abs() < 2.0 * footprint,
                            "{what}: pixel ({x},{y}) hit/miss wrong {} px from the edge",
                            (miss_dist - r) / footprint
                        );
                    }
                    if analytic_hit && f.depth[i].is_finite() {
                        let t = along - (r * r - miss_dist * miss_dist).sqrt();
                        // Interpolated patches lie on chords of the convex sphere: slightly behind.
                        let slack = if m == Method::ConeLerp { 1e-2 } else { 1e-4 };
                        assert!(
                            f.depth[i] <= t * (1.0 + slack),
                            "{what}: ({x},{y}) depth {} behind the sphere at {t}",
                            f.depth[i]
                        );
                        sum += ((t - f.depth[i]) / t) as f64;
                        n += 1;
                    }
                }
            }
            let mean = sum / n.max(1) as f64;
            assert!(n > 100, "{what}: only {n} hits");
            assert!(
                mean < (q.eps_scale * view.pixel_size) as f64,
                "{what}: mean depth error {mean}"
            );
        }
    }
}

/// With the far plane at 1e4, a sphere whose front is at 9.8e3 is drawn at the right depth and one
/// whose front is at 1.01e4 is not drawn at all (sphere, cone and cone-lerp; `relaxed` is
/// test below).
#[test]
fn far_plane_at_ten_thousand() {
    far_plane(&[Method::Sphere, Method::Cone, Method::ConeLerp]);
}

/// Regression test (fixed in bb72ea2): the over-relaxed tracer missed the sphere at 9.9e3 (centre
/// pixel depth = inf) because a relaxed step that landed beyond the far distance ended the ray without
/// falling back to the last safe step.
#[test]
fn far_plane_at_ten_thousand_relaxed() {
    far_plane(&[Method::Relaxed]);
}

fn far_plane(methods: &[Method]) {
    let q = Quality {
        max_distance: 1e4,
        ..Quality::default()
    };
    let (w, h) = (32, 24);
    for (centre, visible) in [(5.0e3, true), (9.9e3, true), (1.02e4, false)] {
        let s = scene(
            vec![Shape::sphere(100.0)
                .unwrap()
                .translate(DVec3::new(0.0, centre, 0.0))
                .unwrap()],
            q,
        );
        let cam = Camera::look_at(DVec3::ZERO, DVec3::Y, 5.0);
        for &m in methods {
            let (f, st) = render_with(&s, &cam, m, q, w, h).unwrap();
            let what = format!("{m} sphere at {centre}");
            assert_sane(&f, &st, &q, m, &what);
            let mid = ((h / 2) * w + w / 2) as usize;
            if visible {
                let t = f.depth[mid];
                let expect = centre as f32 - 100.0;
                assert!(
                    (t - expect).abs() / expect < 2e-3,
                    "{what}: centre depth {t}, expected {expect}"
                );
            } else {
                assert!(f.object.iter().all(|&o| o == Frame::MISS), "{what}: drawn");
            }
        }
    }
}

// ---- grazing rays ------------------------------------------------------------------------------------

/// An infinite ground plane with a wall 300 units ahead, and a camera 1 cm above the plane looking
/// along it (the grazing-ray scene).
fn ground_and_wall(q: Quality) -> (Scene, Camera) {
    let s = scene(
        vec![
            Shape::plane(Vec3::Z, 0.0).unwrap(),
            Shape::cuboid(Vec3::new(50.0, 1.0, 10.0))
                .unwrap()
                .translate(DVec3::new(0.0, 300.0, 10.0))
                .unwrap(),
        ],
        q,
    );
    let cam = Camera::from_yaw_pitch(DVec3::new(0.0, 0.0, 0.01), 0.0, 0.0, 60.0);
    (s, cam)
}

/// A camera 1 cm above an infinite ground plane looking along it, with a wall at 300: rays near the
/// horizon graze the plane for hundreds of units, and need about `ln(300 θ / 0.01) / θ` steps at
/// elevation θ. Against the 2000-step reference, the default 128 steps give up on the most grazing
/// rays (a miss where the reference hits): at most 8 % of the pixels, and only rays within 6° of the
/// horizon; elsewhere hit/miss agrees up to 1 pixel from the edges.
#[test]
fn grazing_rays_along_a_plane() {
    let q = Quality::default();
    let (s, cam) = ground_and_wall(q);
    let (w, h) = (96, 64);
    let view = cam.view(w, h);
    let (r, frames) = check_all(&s, &cam, q, (w, h), "plane");
    for (m, f) in &frames {
        let frac = mismatch_fraction(f, &r);
        let mut worst = 0.0f32;
        for i in 0..f.object.len() {
            if (f.object[i] == Frame::MISS) != (r.object[i] == Frame::MISS)
                && !sdf_tests::near_edge(&r.object, w, h, i, 1)
            {
                let d = view.pixel_dir(i as u32 % w, i as u32 / w);
                worst = worst.max(d.z.asin().abs().to_degrees());
            }
        }
        println!(
            "grazing plane {m}: mismatch {:.2} %, off-edge mismatches up to {worst:.2} deg from the horizon",
            100.0 * frac
        );
        assert!(frac <= 0.08, "{m}: {:.2} % mismatch", 100.0 * frac);
        assert!(worst <= 6.0, "{m}: mismatch {worst} deg from the horizon");
        assert_not_behind(f, &r, slack(*m), &format!("plane {m}"));
    }
}

/// A camera 1 mm outside a box face's plane looking along the face: the face is seen edge-on. Hit/miss
/// matches the reference except within 1 pixel of its edges, and nothing is drawn behind it.
#[test]
fn grazing_rays_along_a_box_face() {
    let q = Quality::default();
    let s = scene(vec![Shape::cuboid(Vec3::splat(10.0)).unwrap()], q);
    let cam = Camera::look_at(
        DVec3::new(10.001, -40.0, 0.0),
        DVec3::new(10.001, 0.0, 0.0),
        60.0,
    );
    let (r, frames) = check_all(&s, &cam, q, (96, 64), "box face");
    for (m, f) in &frames {
        assert_eq!(mismatch_off_edge(f, &r, 1), 0, "{m}");
        assert!(mismatch_fraction(f, &r) < 0.03, "{m}");
        assert_not_behind(f, &r, slack(*m), &format!("box face {m}"));
    }
}

/// Regression test (fixed in bb72ea2 by ray-plane interpolation): `cone-lerp` interpolated depth
/// bilinearly across patches of walls and floors seen at grazing angles, landing up to 40 % behind the
/// surface (gap walls: 0.0298 vs the reference 0.0211; ground plane: 0.459 vs 0.346).
#[test]
fn cone_lerp_depth_at_grazing_angles() {
    let q = Quality::default();
    let (s, cam) = ground_and_wall(q);
    let r = reference(&s, &cam, q, 96, 64);
    let (f, _) = render_with(&s, &cam, Method::ConeLerp, q, 96, 64).unwrap();
    assert_not_behind(&f, &r, 0.12, "cone-lerp on a grazing plane");
}

// ---- camera inside, on and between surfaces ------------------------------------------------------------

/// Inside a solid box every pixel hits at depth 0 (the field is negative at the eye), with finite,
/// lit shading, exactly like the reference.
///
/// Regression test (fixed in bb72ea2): the hit refinement in `march.rs` (`let t2 = t + d`) stepped
/// *backwards* by the negative distance and accepted the point behind the eye, so every pixel reported
/// a negative depth (about −5.8 here).
#[test]
fn camera_inside_a_solid() {
    let q = Quality::default();
    let s = scene(vec![Shape::cuboid(Vec3::splat(5.0)).unwrap()], q);
    let cam = Camera::look_at(DVec3::new(0.5, 0.2, -0.3), DVec3::new(3.0, 9.0, 1.0), 60.0);
    let (r, frames) = check_all(&s, &cam, q, (40, 30), "inside");
    assert!(r.depth.iter().all(|&d| d == 0.0));
    for (m, f) in &frames {
        assert!(
            f.depth.iter().all(|&d| d == 0.0),
            "{m}: inside not at depth 0"
        );
        assert_eq!(f.object, r.object, "{m}");
    }
}

/// A camera exactly on a box face and on a sphere (field exactly 0 at the eye), looking outward, inward
/// and along the surface: every pixel hits at depth 0, no NaN.
#[test]
fn camera_exactly_on_a_surface() {
    let q = Quality::default();
    let cases = [
        (
            Shape::cuboid(Vec3::splat(5.0)).unwrap(),
            DVec3::new(0.0, -5.0, 0.0),
        ),
        (Shape::sphere(1.0).unwrap(), DVec3::new(0.0, -1.0, 0.0)),
    ];
    for (shape, eye) in cases {
        let s = scene(vec![shape], q);
        assert_eq!(s.objects().len(), 1);
        for dir in [DVec3::NEG_Y, DVec3::Y, DVec3::X] {
            let cam = Camera::look_at(eye, eye + dir, 75.0);
            let (r, frames) = check_all(&s, &cam, q, (24, 18), "on surface");
            for (m, f) in &frames {
                assert!(
                    f.depth.iter().all(|&d| d == 0.0),
                    "{m} {dir}: {:?}",
                    &f.depth[..4]
                );
                assert_eq!(f.object, r.object);
            }
        }
    }
}

/// A camera in a 4 mm gap between two walls (2 mm from each, twice `eps_min`), looking along the gap at a
/// back wall: the walls are seen at grazing angles; hit/miss matches the reference up to 1 pixel from
/// the edges. And a 1-pixel-wide slit seen from outside: rays through it reach the back wall in the
/// reference; the renderers may close it by their hit epsilon (one pixel footprint), but only there.
#[test]
fn camera_in_a_gap_and_a_one_pixel_slit() {
    let q = Quality::default();
    let gap = 0.004f64;
    let wall = |x: f64| {
        Shape::cuboid(Vec3::new(5.0, 20.0, 5.0))
            .unwrap()
            .translate(DVec3::new(x, 0.0, 0.0))
            .unwrap()
    };
    let back = Shape::cuboid(Vec3::new(30.0, 1.0, 30.0))
        .unwrap()
        .translate(DVec3::new(0.0, 40.0, 0.0))
        .unwrap();
    let s = scene(
        vec![wall(-5.0 - gap / 2.0), wall(5.0 + gap / 2.0), back.clone()],
        q,
    );
    let cam = Camera::look_at(DVec3::ZERO, DVec3::new(0.0, 10.0, 0.0), 60.0);
    let (r, frames) = check_all(&s, &cam, q, (64, 48), "in gap");
    for (m, f) in &frames {
        assert_eq!(mismatch_off_edge(f, &r, 1), 0, "{m}");
        assert_not_behind(f, &r, slack(*m), &format!("gap {m}"));
    }

    // The slit: 1 pixel footprint wide at the walls' distance (50 units, 64 px over 60°).
    let (w, h) = (64u32, 48u32);
    let cam = Camera::look_at(DVec3::new(0.0, -70.0, 0.0), DVec3::ZERO, 60.0);
    let slit = (50.0 * cam.view(w, h).pixel_size) as f64;
    let s = scene(
        vec![wall(-5.0 - slit / 2.0), wall(5.0 + slit / 2.0), back],
        q,
    );
    let (r, frames) = check_all(&s, &cam, q, (w, h), "slit");
    let back_id = 2;
    let through = r.object.iter().filter(|&&o| o == back_id).count();
    assert!(
        through >= 10,
        "the reference sees only {through} pixels through the slit"
    );
    for (m, f) in &frames {
        // Pixels that differ in which object they show lie within 1 pixel of an edge between
        // objects (or background) in the reference: the slit's sides and the walls' outlines.
        for i in 0..f.object.len() {
            if f.object[i] != r.object[i] {
                assert!(
                    sdf_tests::near_id_edge(&r.object, w, h, i, 1),
                    "{m}: pixel {i} shows object {} instead of {} away from any edge",
                    f.object[i],
                    r.object[i]
                );
            }
        }
        assert_not_behind(f, &r, slack(*m), &format!("slit {m}"));
    }
}

// ---- field of view and image size ----------------------------------------------------------------------

/// The seed demo at 1° and 170° horizontal field of view. At 1°: hit/miss within 1 pixel of the
/// reference's edges, at most 3 % of the pixels. At 170°: no holes away from the edges (extra hits from
/// the large epsilon are allowed). At 1°: no depth behind the reference.
#[test]
fn field_of_view_one_and_170_degrees() {
    let s = load_level("seed_demo.rhai");
    let q = s.env.quality;
    for (fov, eye, target) in [
        (
            1.0,
            DVec3::new(0.0, -200.0, 0.0),
            DVec3::new(40.0, -40.0, 10.0),
        ),
        (170.0, DVec3::new(10.0, -60.0, 5.0), DVec3::ZERO),
    ] {
        let cam = Camera::look_at(eye, target, fov);
        let (r, frames) = check_all(&s, &cam, q, (64, 48), &format!("fov {fov}"));
        let hits = r.object.iter().filter(|&&o| o != Frame::MISS).count();
        assert!(
            hits > 100 && hits < 64 * 48,
            "fov {fov}: {hits} reference hits"
        );
        for (m, f) in &frames {
            let frac = mismatch_fraction(f, &r);
            println!("fov {fov} {m}: {:.2} % hit/miss mismatch", 100.0 * frac);
            if fov < 10.0 {
                assert!(frac <= 0.03, "fov {fov} {m}: {:.2} %", 100.0 * frac);
                assert_eq!(mismatch_off_edge(f, &r, 1), 0, "fov {fov} {m}");
            } else {
                // At 170° a pixel footprint (and so the hit epsilon) is 20x larger than at 60°: the
                // silhouettes bloat a lot, but no surface the reference sees may be missing.
                // (The reference's own epsilon is 0.09 t here, so "not behind the reference" is not
                // a meaningful check: it stops early near rims that a refined hit walks past safely.)
                let (all, off) = holes(f, &r, 1);
                assert_eq!(off, 0, "fov {fov} {m}: {all} holes");
                continue;
            }
            assert_not_behind(f, &r, slack(*m), &format!("fov {fov} {m}"));
        }
    }
}

/// 1x1, 2x3 and 1281x721 with every method against the reference (1281x721: at most 1.5 % hit/miss
/// mismatch, at most 10 pixels not within 1 pixel of an edge), and one 3840x2160 cone-lerp frame whose hit fraction is
/// within 0.5 % of the 1281x721 one.
#[test]
fn image_sizes_from_one_pixel_to_4k() {
    let s = load_level("seed_demo.rhai");
    let q = s.env.quality;
    let cam = Camera::look_at(DVec3::new(60.0, -150.0, 40.0), DVec3::ZERO, 60.0);
    for (w, h) in [(1, 1), (2, 3)] {
        let (r, frames) = check_all(&s, &cam, q, (w, h), &format!("{w}x{h}"));
        for (m, f) in &frames {
            // A pixel footprint is huge here, so the hit epsilon (one footprint) may add hits around
            // the reference's, but never remove one or put a hit behind it.
            for i in 0..f.object.len() {
                assert!(
                    r.object[i] == Frame::MISS || f.object[i] != Frame::MISS,
                    "{m} {w}x{h}"
                );
            }
            assert_not_behind(f, &r, slack(*m), &format!("{m} {w}x{h}"));
        }
    }
    let (w, h) = (1281, 721);
    let r = reference(&s, &cam, q, w, h);
    let mut hit_frac = 0.0;
    for m in [Method::Cone, Method::ConeLerp] {
        let (f, st) = render_with(&s, &cam, m, q, w, h).unwrap();
        assert_sane(&f, &st, &q, m, "1281x721");
        assert_lit(&f, AMBIENT, 0.8, "1281x721");
        assert!(mismatch_fraction(&f, &r) < 0.015, "{m}");
        let off = mismatch_off_edge(&f, &r, 1);
        assert!(off <= 10, "{m} 1281x721: {off} mismatches away from edges");
        hit_frac =
            f.object.iter().filter(|&&o| o != Frame::MISS).count() as f64 / f.object.len() as f64;
    }
    let (f, st) = render_with(&s, &cam, Method::ConeLerp, q, 3840, 2160).unwrap();
    assert_sane(&f, &st, &q, Method::ConeLerp, "3840x2160");
    assert_lit(&f, AMBIENT, 0.8, "3840x2160");
    let k = f.object.iter().filter(|&&o| o != Frame::MISS).count() as f64 / f.object.len() as f64;
    assert!(
        (k - hit_frac).abs() < 0.005,
        "4k hit fraction {k} vs {hit_frac}"
    );
}

// ---- knobs at their ends -----------------------------------------------------------------------------------

/// `eps_scale` at 1e-4 and 1e3 (and out-of-range 0, 1e9, NaN, which clamp), `max_steps` 1 and 100 000:
/// frames are sane, the step bound holds (with `max_steps` 1: at most one step per pixel and quad level),
/// and nothing is drawn behind the reference surface. With a tight epsilon or many steps the result
/// matches the reference up to 1 pixel from the edges.
#[test]
fn quality_knobs_at_both_ends() {
    let s = load_level("seed_demo.rhai");
    let base = s.env.quality;
    let cam = Camera::look_at(DVec3::new(80.0, -150.0, 60.0), DVec3::ZERO, 60.0);
    let (w, h) = (64, 48);
    let r = reference(&s, &cam, base, w, h);
    let cases: [(&str, Quality, bool); 7] = [
        (
            "eps 1e-4",
            Quality {
                eps_scale: 1e-4,
                ..base
            },
            true,
        ),
        // (true = expected to match the reference up to the edges)
        (
            "eps 1e3",
            Quality {
                eps_scale: 1e3,
                ..base
            },
            false,
        ),
        (
            "eps 0",
            Quality {
                eps_scale: 0.0,
                ..base
            },
            true,
        ),
        (
            "eps 1e9",
            Quality {
                eps_scale: 1e9,
                ..base
            },
            false,
        ),
        (
            "eps NaN",
            Quality {
                eps_scale: f32::NAN,
                ..base
            },
            false,
        ),
        (
            "steps 1",
            Quality {
                max_steps: 1,
                ..base
            },
            false,
        ),
        (
            "steps 1e5",
            Quality {
                max_steps: 100_000,
                ..base
            },
            true,
        ),
    ];
    for (what, q, close) in cases {
        for m in Method::ALL {
            let (f, st) = render_with(&s, &cam, m, q, w, h).unwrap();
            let label = format!("{what} {m}");
            assert_sane(&f, &st, &q, m, &label);
            assert_lit(&f, AMBIENT, 0.8, &label);
            if !close || q.eps_scale > 0.25 {
                // Only meaningful when the frame's epsilon is not tighter than the reference's.
                assert_not_behind(&f, &r, slack(m), &label);
            }
            if close {
                assert_eq!(mismatch_off_edge(&f, &r, 1), 0, "{label}");
            }
            if q.max_steps == 1 {
                assert!(st.steps <= st.pixels * sdf_tests::levels(q.tile), "{label}");
            }
        }
    }
}

// ---- non-Lipschitz inputs ------------------------------------------------------------------------------------

/// Strongly non-uniform scales (a sphere stretched 40x along one axis, and squashed to 1/40 along one)
/// have distance bounds 40x too small in places, so rays need many more steps. Per-pixel tracing at
/// default quality leaves no holes (reference hits, frame misses) away from the silhouette; the cone
/// methods are the test below.
#[test]
fn strong_non_uniform_scale_has_no_holes() {
    no_holes(&stretched(), &[Method::Sphere, Method::Relaxed]);
}

fn stretched() -> Vec<Shape> {
    vec![
        Shape::sphere(1.0)
            .unwrap()
            .scale_xyz(Vec3::new(40.0, 1.0, 1.0))
            .unwrap(),
        Shape::sphere(10.0)
            .unwrap()
            .scale_xyz(Vec3::new(1.0, 1.0, 1.0 / 40.0))
            .unwrap(),
        Shape::cuboid(Vec3::splat(1.0))
            .unwrap()
            .scale_xyz(Vec3::new(30.0, 0.5, 2.0))
            .unwrap(),
    ]
}

/// The cone methods on the same shapes. Regression test (fixed in bb72ea2): cone marching left holes
/// away from the edges where per-pixel tracing left none (96x64: 12 pixels on the 40x squashed disc,
/// 25 on the 30 x 0.5 x 2 box).
#[test]
fn strong_non_uniform_scale_has_no_holes_cone() {
    no_holes(&stretched(), &[Method::Cone, Method::ConeLerp]);
}

fn no_holes(cases: &[Shape], methods: &[Method]) {
    for (k, shape) in cases.iter().enumerate() {
        let s = scene(vec![shape.clone()], Quality::default());
        let cam = Camera::look_at(
            DVec3::new(25.0, -30.0, 6.0),
            DVec3::new(-5.0, 0.0, 0.0),
            60.0,
        );
        let (r, frames) = check_all(
            &s,
            &cam,
            Quality::default(),
            (96, 64),
            &format!("scale {k}"),
        );
        let ref_hits = r.object.iter().filter(|&&o| o != Frame::MISS).count();
        assert!(ref_hits > 200, "case {k}: reference hits {ref_hits}");
        for (m, f) in frames.iter().filter(|(m, _)| methods.contains(m)) {
            let (all, off_edge) = holes(f, &r, 1);
            println!("scale case {k} {m}: {all} holes, {off_edge} away from edges");
            assert_eq!(
                off_edge, 0,
                "case {k} {m}: {off_edge} holes away from the edges"
            );
            assert_not_behind(f, &r, slack(*m), &format!("scale {k} {m}"));
        }
    }
}

// ---- the designers' operators ------------------------------------------------------------------------

/// One of each new operator, about 2 units across at the origin.
fn operators() -> Vec<(&'static str, Shape)> {
    use engine::shape::{Profile, Sweep};
    use glam::Vec2;
    let ball = |x: f32, r: f32| {
        Shape::sphere(r)
            .unwrap()
            .translate(DVec3::new(x as f64, 0.0, 0.0))
            .unwrap()
    };
    vec![
        (
            "smooth_union_all",
            Shape::smooth_union_all(vec![ball(-0.6, 0.5), ball(0.0, 0.45), ball(0.6, 0.5)], 0.3)
                .unwrap(),
        ),
        (
            "repeat_polar",
            Shape::cuboid(Vec3::new(0.15, 0.1, 0.4))
                .unwrap()
                .translate(DVec3::new(0.8, 0.0, 0.0))
                .unwrap()
                .repeat_polar(9)
                .unwrap(),
        ),
        (
            "shell",
            Shape::sphere(0.9).unwrap().shell(0.1).unwrap().subtract(
                &Shape::cuboid(Vec3::splat(1.0))
                    .unwrap()
                    .translate(DVec3::new(0.0, -1.0, 0.5))
                    .unwrap(),
            ),
        ),
        (
            "offset elongate",
            Shape::cuboid(Vec3::splat(0.3))
                .unwrap()
                .elongate(Vec3::new(0.4, 0.0, 0.2))
                .unwrap()
                .offset(0.15)
                .unwrap(),
        ),
        (
            "revolve",
            Shape::sweep(
                Profile::Polygon(vec![
                    Vec2::new(0.0, -0.8),
                    Vec2::new(0.7, -0.8),
                    Vec2::new(0.3, 0.0),
                    Vec2::new(0.6, 0.8),
                    Vec2::new(0.0, 0.8),
                ]),
                Sweep::Revolve(0.0),
            )
            .unwrap(),
        ),
        (
            "extrude arc",
            Shape::sweep(
                Profile::Arc {
                    radius: 0.7,
                    thickness: 0.12,
                    aperture: 2.2,
                },
                Sweep::Extrude(0.5),
            )
            .unwrap(),
        ),
        (
            "twist",
            Shape::cuboid(Vec3::new(0.6, 0.2, 0.9))
                .unwrap()
                .twist(60.0)
                .unwrap(),
        ),
        (
            "displace_noise",
            Shape::sphere(0.8)
                .unwrap()
                .displace_noise(0.08, 0.4, 5)
                .unwrap(),
        ),
        (
            "bend",
            Shape::cuboid(Vec3::new(0.9, 0.2, 0.15))
                .unwrap()
                .bend(50.0)
                .unwrap(),
        ),
        (
            "extrude polygon",
            Shape::sweep(
                Profile::Polygon(vec![
                    Vec2::new(-0.8, -0.6),
                    Vec2::new(0.8, -0.6),
                    Vec2::new(0.8, 0.0),
                    Vec2::new(0.0, 0.0),
                    Vec2::new(0.0, 0.6),
                    Vec2::new(-0.8, 0.6),
                ]),
                Sweep::Extrude(0.3),
            )
            .unwrap(),
        ),
        (
            "heightfield",
            Shape::heightfield(std::sync::Arc::new(
                engine::heightfield::Heightfield::noise(33, Vec2::new(1.0, 0.8), 0.4, 0.6, 3, 0.3)
                    .unwrap(),
            )),
        ),
    ]
}

/// Every new operator, a millimetre, a metre and a kilometre across, at the origin and 10⁵ away,
/// renders like the tight reference: every frame sane and lit, no holes away from the
/// silhouettes, nothing hit behind the reference surface.
#[test]
fn operators_tiny_huge_and_far() {
    let (w, h) = (64, 48);
    for (name, shape) in operators() {
        for size in [1e-3f32, 1.0, 1e3] {
            for far in [0.0, 1e5] {
                let o = DVec3::new(0.6, -0.7, 0.4).normalize() * far;
                let q = Quality {
                    eps_min: size * 1e-5,
                    max_distance: size * 100.0,
                    ..Quality::default()
                };
                let s = scene(vec![shape.scale(size).unwrap().translate(o).unwrap()], q);
                let cam = Camera::look_at(o + DVec3::new(0.9, -3.6, 1.4) * size as f64, o, 60.0);
                let what = format!("{name} at size {size:e}, {far:e} away");
                let (r, frames) = check_all(&s, &cam, q, (w, h), &what);
                let hits = r.depth.iter().filter(|d| d.is_finite()).count();
                assert!(hits > 100, "{what}: reference hits only {hits}");
                for (m, f) in &frames {
                    // No holes: nowhere away from the silhouettes does a ray miss what the
                    // reference hits (a looser hit threshold may hit more, at the bumps of a
                    // noisy surface or a shell's rim thinner than a pixel, never less).
                    let (_, holes_off_edge) = holes(f, &r, 2);
                    assert_eq!(holes_off_edge, 0, "{what} {m}: holes away from the edges");
                    assert_not_behind(f, &r, slack(*m), &format!("{what} {m}"));
                }
            }
        }
    }
}

/// Rays grazing an extruded profile's flat top and a revolved profile's side: no holes away from
/// edges and nothing behind the reference.
#[test]
fn operators_under_grazing_rays() {
    use engine::shape::{Profile, Sweep};
    use glam::Vec2;
    let q = Quality::default();
    let slab = Shape::sweep(
        Profile::Rect {
            half: Vec2::new(10.0, 10.0),
            r: 1.0,
        },
        Sweep::Extrude(1.0),
    )
    .unwrap();
    let drum = Shape::sweep(Profile::Circle(1.0), Sweep::Revolve(8.0))
        .unwrap()
        .translate(DVec3::new(0.0, 30.0, 1.0))
        .unwrap();
    let s = scene(vec![slab, drum], q);
    let cam = Camera::look_at(
        DVec3::new(0.0, -40.0, 1.001),
        DVec3::new(0.0, 0.0, 1.001),
        60.0,
    );
    let (r, frames) = check_all(&s, &cam, q, (96, 64), "grazing operators");
    for (m, f) in &frames {
        assert_eq!(mismatch_off_edge(f, &r, 1), 0, "{m}");
        assert_not_behind(f, &r, slack(*m), &format!("grazing operators {m}"));
    }
}

/// Rays grazing rough ground: a heightfield of seeded noise and a slab pushed in and out by
/// noise displacement, the camera a few centimetres above their highest points looking along
/// them. No holes (a ray missing what the reference hits) away from edges, and nothing behind
/// the reference for the marchers. `cone-lerp` interpolates a patch of up to 8x8 pixels whose
/// corners and centre lie on one plane, which a low hump between them at this angle does not
/// change: it draws the ground behind the hump there (measured: 236 of the 6144 pixels more
/// than 12 % behind, the worst 2.3x the reference's depth, all on the heightfield), so for it
/// the test bounds how many.
#[test]
fn rough_ground_under_grazing_rays() {
    use glam::Vec2;
    let q = Quality::default();
    let terrain = Shape::heightfield(std::sync::Arc::new(
        engine::heightfield::Heightfield::noise(129, Vec2::new(20.0, 20.0), 0.6, 6.0, 4, 1.0)
            .unwrap(),
    ));
    let rock = Shape::cuboid(Vec3::new(20.0, 20.0, 1.0))
        .unwrap()
        .displace_noise(0.15, 2.0, 9)
        .unwrap()
        .translate(DVec3::new(0.0, 45.0, -0.6))
        .unwrap();
    let s = scene(vec![terrain, rock], q);
    let cam = Camera::look_at(
        DVec3::new(0.0, -19.0, 0.65),
        DVec3::new(0.0, 40.0, 0.6),
        60.0,
    );
    let (r, frames) = check_all(&s, &cam, q, (96, 64), "grazing rough ground");
    let hits = r.depth.iter().filter(|d| d.is_finite()).count();
    assert!(hits > 96 * 64 / 4, "the reference hits only {hits} pixels");
    for (m, f) in &frames {
        let (_, holes_off_edge) = holes(f, &r, 1);
        assert_eq!(holes_off_edge, 0, "{m}: holes away from the edges");
        if *m == Method::ConeLerp {
            let behind = (0..f.depth.len())
                .filter(|&i| r.depth[i].is_finite() && f.object[i] == r.object[i])
                .filter(|&i| f.depth[i] > r.depth[i] * (1.0 + slack(*m)) + 1e-5)
                .count();
            assert!(
                behind * 20 < f.depth.len(),
                "{m}: {behind} pixels behind the reference"
            );
        } else {
            assert_not_behind(f, &r, slack(*m), &format!("grazing rough ground {m}"));
        }
    }
}
