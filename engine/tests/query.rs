//! Collision queries against analytic scenes: a ground plane, a box and a 0.1 m thin wall, whose exact
//! distances are known; sweeps at any speed never pass the thin wall.

use engine::query::{Collider, SEARCH_RADIUS, SKIN};
use engine::{Environment, Scene, Shape};
use glam::{DVec3, Vec3};

fn scene(shapes: Vec<Shape>) -> Scene {
    Scene::new(shapes, Environment::default()).unwrap()
}

/// Ground below z = 0, a 2 m box centred at (5, 0, 1), a wall 0.1 m thick at x = 10 (x in 9.95..10.05).
fn test_scene() -> Scene {
    scene(vec![
        Shape::plane(Vec3::Z, 0.0).unwrap(),
        Shape::cuboid(Vec3::ONE)
            .unwrap()
            .translate(DVec3::new(5.0, 0.0, 1.0))
            .unwrap(),
        Shape::cuboid(Vec3::new(0.05, 20.0, 5.0))
            .unwrap()
            .translate(DVec3::new(10.0, 0.0, 5.0))
            .unwrap(),
    ])
}

#[test]
fn distances_match_the_analytic_scene() {
    let c = Collider::new(&test_scene());
    assert!((c.distance(Vec3::new(-20.0, 0.0, 1.5)) - 1.5).abs() < 1e-5);
    assert!((c.distance(Vec3::new(3.5, 0.0, 1.0)) - 0.5).abs() < 1e-5);
    assert!((c.distance(Vec3::new(9.0, 0.0, 3.0)) - 0.95).abs() < 1e-5);
    // Inside the box: negative.
    assert!((c.distance(Vec3::new(5.0, 0.0, 1.5)) + 0.5).abs() < 1e-5);
    // Far from everything the value is capped.
    assert_eq!(c.distance(Vec3::new(-20.0, 0.0, 50.0)), SEARCH_RADIUS);
}

#[test]
fn normals_point_out_of_surfaces() {
    let c = Collider::new(&test_scene());
    let n = c.normal(Vec3::new(-20.0, 0.0, 0.2));
    assert!(n.abs_diff_eq(Vec3::Z, 1e-3), "{n}");
    let n = c.normal(Vec3::new(3.8, 0.0, 1.0));
    assert!(n.abs_diff_eq(-Vec3::X, 1e-3), "{n}");
    let n = c.normal(Vec3::new(10.3, 0.0, 3.0));
    assert!(n.abs_diff_eq(Vec3::X, 1e-3), "{n}");
}

#[test]
fn raycasts_hit_the_first_surface() {
    let s = test_scene();
    let c = Collider::new(&s);
    let h = c
        .raycast(Vec3::new(0.0, 0.0, 1.0), Vec3::X, 100.0)
        .expect("hits the box");
    assert!((h.t - 4.0).abs() < 1e-3, "{h:?}");
    assert!(h.normal.abs_diff_eq(-Vec3::X, 1e-2));
    assert_eq!(h.object, 1);
    let h = c
        .raycast(Vec3::new(0.0, 3.0, 2.0), Vec3::X, 100.0)
        .expect("passes beside the box, hits the wall");
    assert!((h.t - 9.95).abs() < 1e-3, "{h:?}");
    assert_eq!(h.object, 2);
    let h = c
        .raycast(Vec3::new(-3.0, 0.0, 7.0), -Vec3::Z, 100.0)
        .unwrap();
    assert!((h.t - 7.0).abs() < 1e-3 && h.normal.abs_diff_eq(Vec3::Z, 1e-3));
    assert!(c.raycast(Vec3::new(0.0, 3.0, 2.0), Vec3::X, 9.0).is_none());
    assert!(c
        .raycast(Vec3::new(0.0, 0.0, 2.0), Vec3::Z, 100.0)
        .is_none());
    // Starting inside: hit at once.
    let h = c.raycast(Vec3::new(5.0, 0.0, 1.0), Vec3::X, 10.0).unwrap();
    assert_eq!(h.t, 0.0);
}

#[test]
fn sphere_sweeps_stop_at_the_surface() {
    let c = Collider::new(&test_scene());
    let r = 0.3;
    let s = c.sweep_sphere(Vec3::new(0.0, 0.0, 1.0), r, Vec3::new(10.0, 0.0, 0.0));
    // Contact when the sphere's front reaches the box face at x = 4.
    let stop = s.fraction * 10.0;
    assert!((stop - 3.7).abs() < SKIN, "{s:?}");
    assert!(s.normal.unwrap().abs_diff_eq(-Vec3::X, 1e-2));
    // A free path.
    let s = c.sweep_sphere(Vec3::new(0.0, 0.0, 1.0), r, Vec3::new(-5.0, 0.0, 0.0));
    assert_eq!(s.fraction, 1.0);
    assert!(s.normal.is_none());
    // Zero motion: nothing moves, the floor contact is reported.
    let s = c.sweep_sphere(Vec3::new(0.0, 0.0, r), r, Vec3::ZERO);
    assert_eq!(s.fraction, 1.0);
    assert!(s.normal.unwrap().abs_diff_eq(Vec3::Z, 1e-3));
    // Grazing along the floor is free, touching it or hovering.
    let s = c.sweep_sphere(
        Vec3::new(-10.0, 0.0, r + 0.001),
        r,
        Vec3::new(-0.3, 0.0, 0.0),
    );
    assert_eq!(s.fraction, 1.0);
    let s = c.sweep_sphere(
        Vec3::new(-10.0, 0.0, r + 0.02),
        r,
        Vec3::new(-3.0, 0.0, 0.0),
    );
    assert_eq!(s.fraction, 1.0);
    // Starting deep inside: no motion, with a normal to get out along.
    let s = c.sweep_sphere(Vec3::new(5.0, 0.0, 1.9), r, Vec3::X);
    assert_eq!(s.fraction, 0.0);
    assert!(s.normal.unwrap().abs_diff_eq(Vec3::Z, 1e-2));
}

#[test]
fn fast_sweeps_never_pass_a_thin_wall() {
    let c = Collider::new(&test_scene());
    let r = 0.3;
    for i in 0..200 {
        let speed = 0.05 * 1.07f32.powi(i); // 5 cm to ~37 km per sweep
        let start = Vec3::new(
            9.0 - (i % 7) as f32 * 0.1,
            (i % 5) as f32,
            1.0 + (i % 3) as f32,
        );
        let dir = Vec3::new(1.0, 0.02 * (i % 4) as f32, 0.01).normalize();
        let s = c.sweep_sphere(start, r, dir * speed);
        let end = start + dir * speed * s.fraction;
        assert!(
            end.x + r <= 9.95 + SKIN,
            "sweep {i} at {speed} m ended at {end} (fraction {})",
            s.fraction
        );
        assert!(c.distance(end) - r > -SKIN);
    }
}

#[test]
fn capsule_sweeps_hit_ledges_between_the_ends() {
    // A ledge at mid-height that neither end sphere touches.
    let s = scene(vec![Shape::cuboid(Vec3::new(0.5, 5.0, 0.05))
        .unwrap()
        .translate(DVec3::new(2.0, 0.0, 1.0))
        .unwrap()]);
    let c = Collider::new(&s);
    let (a, b) = (Vec3::new(0.0, 0.0, 0.3), Vec3::new(0.0, 0.0, 1.7));
    let sw = c.sweep_capsule(a, b, 0.3, Vec3::new(5.0, 0.0, 0.0));
    assert!((sw.fraction * 5.0 - 1.2).abs() < 0.01, "{sw:?}");
    let (gap, _) = c.capsule_clearance(a, b, 0.3);
    assert!((gap - 1.2).abs() < 1e-3, "{gap}");
}

/// Collision queries through the objects' pruned cells (see `engine::cells`) give the answers of
/// the whole tapes, bit for bit: distances, normals, ray casts and sweeps at points all around a
/// blend of many balls.
#[test]
fn queries_through_pruned_cells_equal_the_whole_tapes() {
    let blend = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/blend.rhai");
    let scene = engine::script::load_file(std::path::Path::new(blend)).unwrap();
    let (pruned, whole) = (scene.clone().with_pruning(true), scene.with_pruning(false));
    let (a, b) = (Collider::new(&pruned), Collider::new(&whole));
    let mut s = 0x9e37_79b9_u32;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s as f32 / u32::MAX as f32
    };
    for _ in 0..4000 {
        let p = Vec3::new(-8.0 + 16.0 * u(), -3.0 + 6.0 * u(), -0.5 + 6.0 * u());
        assert_eq!(
            a.distance(p).to_bits(),
            b.distance(p).to_bits(),
            "distance at {p}"
        );
        assert_eq!(a.normal(p), b.normal(p), "normal at {p}");
        let dir = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize_or(Vec3::X);
        assert_eq!(
            a.raycast(p, dir, 30.0),
            b.raycast(p, dir, 30.0),
            "ray from {p}"
        );
        let motion = dir * 2.0 * u();
        assert_eq!(
            a.sweep_sphere(p, 0.3, motion),
            b.sweep_sphere(p, 0.3, motion),
            "sweep from {p}"
        );
    }
    // The queries did go through pruned cells.
    let st = pruned.pruning_stats();
    assert!(st.built > 100 && st.variants > 1, "{st:?}");
    assert_eq!(whole.pruning_stats().built, 0);
}

/// Signed distance to an axis-aligned box of half-size `h` centred at `c`, in `f64`.
fn box_distance(p: DVec3, c: DVec3, h: DVec3) -> f64 {
    let q = (p - c).abs() - h;
    q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
}

#[test]
fn a_mirror_whose_copies_stand_apart_is_one_object_per_copy_with_the_same_field() {
    // Two walls facing each other across the plane y = 0, written as one mirrored wall.
    let half = Vec3::new(3.0, 0.2, 1.5);
    let wall = Shape::cuboid(half)
        .unwrap()
        .translate(DVec3::new(0.0, 4.0, 1.5))
        .unwrap()
        .mirror([false, true, false]);
    let s = scene(vec![wall]);
    assert_eq!(s.objects().len(), 2);
    let near = |o: &engine::Object, lo: f64, hi: f64| {
        (o.bounds.lo.y - lo).abs() < 1e-6 && (o.bounds.hi.y - hi).abs() < 1e-6
    };
    let o = s.objects();
    assert!(
        (near(&o[0], 3.8, 4.2) && near(&o[1], -4.2, -3.8))
            || (near(&o[1], 3.8, 4.2) && near(&o[0], -4.2, -3.8)),
        "{:?}",
        o.iter().map(|o| o.bounds).collect::<Vec<_>>()
    );
    // The field is still the exact distance to the two walls, at points between, inside and
    // around them.
    let c = Collider::new(&s);
    let mut seed = 7u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..2000 {
        let p = DVec3::new(next() * 10.0 - 5.0, next() * 12.0 - 6.0, next() * 5.0 - 1.0);
        let h = half.as_dvec3();
        let want = box_distance(p, DVec3::new(0.0, 4.0, 1.5), h)
            .min(box_distance(p, DVec3::new(0.0, -4.0, 1.5), h))
            .min(SEARCH_RADIUS as f64);
        let got = c.distance(p.as_vec3()) as f64;
        assert!((got - want).abs() < 1e-4, "at {p}: {got} against {want}");
    }
    // A mirror whose part crosses its plane folds it: that stays one object.
    let crossing = Shape::cuboid(half)
        .unwrap()
        .translate(DVec3::new(0.0, 0.1, 1.5))
        .unwrap()
        .mirror([false, true, false]);
    assert_eq!(scene(vec![crossing]).objects().len(), 1);
}
