//! Distance correctness: every primitive against closed forms, every primitive and operator as a
//! Lipschitz-1 bound (random point pairs), CSG identities, transforms, and repetition as a bound; and the
//! batch path (four points per call) equal to the scalar one bit for bit, for tapes and fields.

use engine::field::{Field, Local};
use engine::primitive::{f32x16, f32x4, f32x8, V3};
use engine::shape::{Axis, Shape};
use engine::tape::{compile, Tape, MAX_DEPTH};
use engine::{Environment, Scene};
use glam::{DVec3, Vec3};

/// A small deterministic generator (SplitMix64) so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn point(&mut self, r: f32) -> Vec3 {
        Vec3::new(
            self.next() * 2.0 - 1.0,
            self.next() * 2.0 - 1.0,
            self.next() * 2.0 - 1.0,
        ) * r
    }
}

fn eval(s: &Shape, p: Vec3) -> f32 {
    compile(s, DVec3::ZERO).unwrap().eval(p)
}

fn close(a: f32, b: f32) {
    assert!((a - b).abs() < 1e-4, "{a} != {b}");
}

#[test]
fn sphere_box_round_box_plane_are_exact() {
    let s = Shape::sphere(2.0).unwrap();
    close(eval(&s, Vec3::new(3.0, 4.0, 0.0)), 3.0);
    close(eval(&s, Vec3::ZERO), -2.0);
    let b = Shape::cuboid(Vec3::new(1.0, 2.0, 3.0)).unwrap();
    close(eval(&b, Vec3::new(4.0, 0.0, 0.0)), 3.0); // face
    close(eval(&b, Vec3::new(4.0, 6.0, 0.0)), 5.0); // edge: (3, 4) → 5
    close(eval(&b, Vec3::new(2.0, 3.0, 4.0)), 3f32.sqrt()); // corner
    close(eval(&b, Vec3::new(0.5, 0.0, 0.0)), -0.5); // inside: nearest face
    let rb = Shape::round_box(Vec3::splat(1.0), 0.25).unwrap();
    close(eval(&rb, Vec3::new(3.0, 0.0, 0.0)), 2.0);
    let corner = Vec3::splat(0.75) + Vec3::splat(1.0).normalize() * 2.0;
    close(eval(&rb, corner), 2.0 - 0.25);
    let pl = Shape::plane(Vec3::new(0.0, 0.0, 2.0), 1.0).unwrap();
    close(eval(&pl, Vec3::new(5.0, -3.0, 4.0)), 3.0);
    close(eval(&pl, Vec3::new(0.0, 0.0, -1.0)), -2.0);
}

#[test]
fn capsule_cylinders_torus_cone_are_exact() {
    let c = Shape::capsule(Vec3::ZERO, Vec3::new(0.0, 0.0, 4.0), 1.0).unwrap();
    close(eval(&c, Vec3::new(3.0, 0.0, 2.0)), 2.0);
    close(eval(&c, Vec3::new(0.0, 0.0, 7.0)), 2.0);
    let cy = Shape::cylinder(1.0, 2.0).unwrap();
    close(eval(&cy, Vec3::new(3.0, 0.0, 0.0)), 2.0);
    close(eval(&cy, Vec3::new(0.0, 0.0, 5.0)), 3.0);
    close(eval(&cy, Vec3::new(4.0, 0.0, 6.0)), 5.0); // rim: (3, 4)
    for (axis, p) in [
        (Axis::X, Vec3::new(100.0, 3.0, 4.0)),
        (Axis::Y, Vec3::new(3.0, -50.0, 4.0)),
        (Axis::Z, Vec3::new(3.0, 4.0, 9.0)),
    ] {
        close(eval(&Shape::infinite_cylinder(axis, 2.0).unwrap(), p), 3.0);
    }
    let t = Shape::torus(3.0, 1.0).unwrap();
    close(eval(&t, Vec3::new(3.0, 0.0, 0.0)), -1.0);
    close(eval(&t, Vec3::new(0.0, 0.0, 0.0)), 2.0);
    close(eval(&t, Vec3::new(0.0, 6.0, 0.0)), 2.0);
    // Cone from radius 2 at z=-1 to a point at z=1: side line through (2,-1) and (0,1).
    let k = Shape::cone(1.0, 2.0, 0.0).unwrap();
    close(eval(&k, Vec3::new(0.0, 0.0, -3.0)), 2.0); // below the base
    close(eval(&k, Vec3::new(0.0, 0.0, 3.0)), 2.0); // above the tip
    let side_n = Vec3::new(1.0, 0.0, 1.0).normalize();
    let on_side = Vec3::new(1.0, 0.0, 0.0);
    close(eval(&k, on_side + side_n * 0.5), 0.5);
}

fn all_shapes() -> Vec<(&'static str, Shape)> {
    let sphere = Shape::sphere(1.0).unwrap();
    let cube = Shape::cuboid(Vec3::new(1.0, 0.5, 0.8)).unwrap();
    let cyl = Shape::infinite_cylinder(Axis::Y, 0.4).unwrap();
    vec![
        ("sphere", sphere.clone()),
        ("box", cube.clone()),
        (
            "round_box",
            Shape::round_box(Vec3::splat(1.0), 0.3).unwrap(),
        ),
        (
            "plane",
            Shape::plane(Vec3::new(1.0, 2.0, 3.0), 0.5).unwrap(),
        ),
        (
            "capsule",
            Shape::capsule(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), 0.3).unwrap(),
        ),
        ("cylinder", Shape::cylinder(0.7, 1.2).unwrap()),
        ("infinite_cylinder", cyl.clone()),
        ("torus", Shape::torus(1.0, 0.3).unwrap()),
        ("cone", Shape::cone(1.0, 1.0, 0.2).unwrap()),
        (
            "union",
            sphere.union(&cube.translate(DVec3::new(1.5, 0.0, 0.0)).unwrap()),
        ),
        ("intersect", sphere.intersect(&cube)),
        ("subtract", cube.subtract(&cyl)),
        (
            "smooth_union",
            sphere
                .smooth_union(&cube.translate(DVec3::X).unwrap(), 0.5)
                .unwrap(),
        ),
        (
            "smooth_intersect",
            sphere.smooth_intersect(&cube, 0.3).unwrap(),
        ),
        (
            "smooth_subtract",
            cube.smooth_subtract(&sphere, 0.3).unwrap(),
        ),
        (
            "translate",
            cube.translate(DVec3::new(0.3, -2.0, 1.0)).unwrap(),
        ),
        (
            "rotate",
            cube.rotate(Vec3::new(1.0, 1.0, 0.0), 33.0).unwrap(),
        ),
        ("scale", cube.scale(2.5).unwrap()),
        (
            "scale_xyz",
            sphere.scale_xyz(Vec3::new(4.0, 0.5, 1.0)).unwrap(),
        ),
        (
            "mirror",
            cube.translate(DVec3::new(1.5, 0.5, 0.0))
                .unwrap()
                .mirror([true, true, false]),
        ),
    ]
}

#[test]
fn every_primitive_and_operator_is_lipschitz_1() {
    let mut rng = Rng(7);
    for (name, s) in all_shapes() {
        let tape = compile(&s, DVec3::ZERO).unwrap();
        for _ in 0..20_000 {
            let a = rng.point(4.0);
            let b = if rng.next() < 0.5 {
                a + rng.point(0.05)
            } else {
                rng.point(4.0)
            };
            let (fa, fb) = (tape.eval(a), tape.eval(b));
            assert!(fa.is_finite() && fb.is_finite(), "{name}: not finite");
            let lip = (fa - fb).abs();
            assert!(
                lip <= (a - b).length() * (1.0 + 1e-4) + 2e-5,
                "{name}: |f(a)-f(b)| = {lip} > |a-b| = {} at {a} {b}",
                (a - b).length()
            );
        }
    }
}

/// Signed distance to the box `b` (the exact box formula, in `f64`).
fn box_distance(b: &engine::bounds::Aabb, p: Vec3) -> f64 {
    let p = p.as_dvec3();
    let q = (p - b.center()).abs() - (b.hi - b.lo) * 0.5;
    q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
}

#[test]
fn shapes_classified_above_their_box_never_go_below_its_distance() {
    use engine::bounds::{distance_above_bounds, shape_bounds};
    let mut rng = Rng(11);
    let mut classified = Vec::new();
    // Also blends whose bulge is widest for their size: two unit spheres 2.5 apart blended over
    // a radius of 2 (the bulge between them reaches k/4 = 0.5 past the sharp union), and a
    // smooth union of smooth unions.
    let ball = |x: f64| {
        Shape::sphere(1.0)
            .unwrap()
            .translate(DVec3::new(x, 0.0, 0.0))
            .unwrap()
    };
    let wide = ball(-1.25).smooth_union(&ball(1.25), 2.0).unwrap();
    let nested = wide
        .smooth_union(&ball(0.0).scale(0.5).unwrap(), 1.0)
        .unwrap();
    // Repetitions: of a box whose copies fit their cells (also mirrored), and of one whose copies
    // overlap their neighbours (not classified).
    let cube = Shape::cuboid(Vec3::new(0.4, 0.3, 0.2)).unwrap();
    let rows = cube.repeat(Vec3::new(1.0, 0.7, 1.0), [5, 3, 1]).unwrap();
    let blended_rows = wide
        .clone()
        .scale(0.2)
        .unwrap()
        .repeat(Vec3::new(1.2, 0.8, 1.0), [4, 4, 2]);
    let mirrored = rows
        .translate(DVec3::new(1.0, 0.5, 0.0))
        .unwrap()
        .mirror([true, false, true]);
    let overlapping = cube.repeat(Vec3::new(0.5, 0.7, 1.0), [5, 3, 1]).unwrap();
    let extra = [
        ("wide smooth_union", wide),
        ("nested smooth_union", nested),
        ("repeat", rows),
        ("repeat of blends", blended_rows.unwrap()),
        ("mirrored repeat", mirrored),
        ("overlapping repeat", overlapping),
    ];
    for (name, s) in all_shapes().into_iter().chain(extra) {
        let b = shape_bounds(&s);
        if !distance_above_bounds(&s) || !b.is_finite() {
            continue;
        }
        classified.push(name);
        let tape = compile(&s, DVec3::ZERO).unwrap();
        for _ in 0..20_000 {
            let p = rng.point(4.0);
            let (f, sd) = (tape.eval(p) as f64, box_distance(&b, p));
            assert!(
                f >= sd - 1e-5,
                "{name}: distance {f} below its box's {sd} at {p}"
            );
        }
    }
    // Exact primitives, unions, differences (also smooth ones), smooth unions, rigid transforms,
    // mirrors and repetitions of copies within their cells are; intersections (also smooth ones),
    // scales per axis and overlapping repetitions not.
    for name in [
        "sphere",
        "box",
        "torus",
        "union",
        "subtract",
        "smooth_union",
        "smooth_subtract",
        "wide smooth_union",
        "nested smooth_union",
        "repeat",
        "repeat of blends",
        "mirrored repeat",
        "mirror",
        "rotate",
        "scale",
    ] {
        assert!(classified.contains(&name), "{name} is classified");
    }
    assert!(!classified.contains(&"overlapping repeat"));
    for (name, s) in all_shapes() {
        if ["intersect", "smooth_intersect", "scale_xyz"].contains(&name) {
            assert!(!distance_above_bounds(&s), "{name} is not classified");
        }
    }
}

#[test]
fn csg_follows_min_max_identities() {
    let a = Shape::sphere(1.0).unwrap();
    let b = Shape::cuboid(Vec3::splat(0.7))
        .unwrap()
        .translate(DVec3::new(0.8, 0.0, 0.0))
        .unwrap();
    let mut rng = Rng(3);
    for _ in 0..2000 {
        let p = rng.point(3.0);
        let (fa, fb) = (eval(&a, p), eval(&b, p));
        close(eval(&a.union(&b), p), fa.min(fb));
        close(eval(&a.intersect(&b), p), fa.max(fb));
        close(eval(&a.subtract(&b), p), fa.max(-fb));
        // Smooth blends lie on the right side of the sharp ones, within k/4.
        let k = 0.4;
        let su = eval(&a.smooth_union(&b, k).unwrap(), p);
        assert!(su <= fa.min(fb) + 1e-6 && su >= fa.min(fb) - k / 4.0 - 1e-6);
        let si = eval(&a.smooth_intersect(&b, k).unwrap(), p);
        assert!(si >= fa.max(fb) - 1e-6 && si <= fa.max(fb) + k / 4.0 + 1e-6);
    }
    // A chain of differences equals the difference with a union.
    let c = Shape::sphere(0.3)
        .unwrap()
        .translate(DVec3::new(0.0, 0.9, 0.0))
        .unwrap();
    let chain = a.subtract(&b).subtract(&c);
    let flat = a.subtract(&b.union(&c));
    for _ in 0..500 {
        let p = rng.point(2.0);
        close(eval(&chain, p), eval(&flat, p));
    }
}

#[test]
fn transforms_are_exact_on_a_sphere() {
    let s = Shape::sphere(1.0).unwrap();
    let moved = s
        .translate(DVec3::new(5.0, 0.0, 0.0))
        .unwrap()
        .scale(2.0)
        .unwrap();
    // Centre now at (10, 0, 0), radius 2.
    close(eval(&moved, Vec3::new(10.0, 0.0, 5.0)), 3.0);
    let rotated = Shape::cuboid(Vec3::new(2.0, 0.5, 0.5))
        .unwrap()
        .rotate(Vec3::Z, 90.0)
        .unwrap();
    close(eval(&rotated, Vec3::new(0.0, 3.0, 0.0)), 1.0); // long axis now along y
    close(eval(&rotated, Vec3::new(3.0, 0.0, 0.0)), 2.5);
}

#[test]
fn non_uniform_scale_never_overestimates() {
    // Ellipsoid with semi-axes (4, 0.5, 1): compare against the distance to dense surface samples.
    let e = Shape::sphere(1.0)
        .unwrap()
        .scale_xyz(Vec3::new(4.0, 0.5, 1.0))
        .unwrap();
    let surface: Vec<Vec3> = (0..200)
        .flat_map(|i| {
            (0..100).map(move |j| {
                let (th, ph) = (
                    i as f32 / 200.0 * std::f32::consts::TAU,
                    j as f32 / 99.0 * std::f32::consts::PI,
                );
                Vec3::new(
                    4.0 * ph.sin() * th.cos(),
                    0.5 * ph.sin() * th.sin(),
                    ph.cos(),
                )
            })
        })
        .collect();
    let mut rng = Rng(11);
    for _ in 0..300 {
        let p = rng.point(6.0);
        let f = eval(&e, p);
        let truth = surface
            .iter()
            .map(|q| (p - *q).length())
            .fold(f32::INFINITY, f32::min);
        if f > 0.0 {
            assert!(
                f <= truth + 0.05,
                "bound {f} above true distance {truth} at {p}"
            );
        }
    }
}

#[test]
fn repetition_is_a_bound_and_exact_near_its_copies() {
    // A sphere at the centre of its cell, one off centre (its box still within the cell, so
    // copies fit their cells, but nearer to one neighbour's cell than to the other's), and one
    // outside its cell along x (copies reach into other cells there, not along y).
    for (r, off) in [
        (0.5, Vec3::ZERO),
        (0.4, Vec3::new(1.0, -0.9, 0.2)),
        (0.4, Vec3::new(4.0, 0.5, 0.2)),
    ] {
        let child = Shape::sphere(r).unwrap().translate(off.as_dvec3()).unwrap();
        let rep = child.repeat(Vec3::new(3.0, 3.0, 1.0), [4, 3, 1]).unwrap();
        let centres: Vec<Vec3> = (0..4)
            .flat_map(|i| {
                (0..3).map(move |j| {
                    Vec3::new((i as f32 - 1.5) * 3.0, (j as f32 - 1.0) * 3.0, 0.0) + off
                })
            })
            .collect();
        let mut rng = Rng(5);
        let tape = compile(&rep, DVec3::ZERO).unwrap();
        for _ in 0..20_000 {
            let p = rng.point(9.0);
            let (truth, nearest) = centres.iter().map(|c| ((p - *c).length() - r, *c)).fold(
                (f32::INFINITY, Vec3::ZERO),
                |a, b| if b.0 < a.0 { b } else { a },
            );
            let f = tape.eval(p);
            assert!(
                f <= truth + 1e-4,
                "repeat {f} above true distance {truth} at {p} (offset {off})"
            );
            // Exact inside the nearest copy's box (where rays hit), and near a copy centred in
            // its cell.
            let in_box = ((p - nearest).abs() - Vec3::splat(r)).max_element() <= 0.0;
            if in_box || (off == Vec3::ZERO && truth < 0.4) {
                close(f, truth);
            }
        }
    }
    assert!(Shape::plane(Vec3::Z, 0.0)
        .unwrap()
        .repeat(Vec3::ONE, [2, 2, 2])
        .is_ok());
    assert!(compile(
        &Shape::plane(Vec3::Z, 0.0)
            .unwrap()
            .repeat(Vec3::ONE, [2, 2, 2])
            .unwrap(),
        DVec3::ZERO
    )
    .is_err());
}

#[test]
fn far_from_the_origin_the_camera_relative_tape_keeps_precision() {
    let far = DVec3::new(1e6, -1e6, 1e6);
    let s = Shape::sphere(1.0).unwrap().translate(far).unwrap();
    // Evaluated relative to a camera 3 units away: the distance is exact to f32 precision.
    let tape = compile(&s, far + DVec3::new(0.0, -3.0, 0.0)).unwrap();
    close(tape.eval(Vec3::ZERO), 2.0);
    close(tape.eval(Vec3::new(0.0, 3.0, 0.999)), -0.001);
}

#[test]
fn an_operator_over_translated_primitives_equals_its_leaves_bit_for_bit() {
    // Compiled relative to a camera, every primitive of the seed shape is under one translation,
    // which the operator adds once for all of them: the values must be those of the leaves, each
    // compiled on its own under that translation, joined by the operator, on every lane type.
    let origin = DVec3::new(3.0, -200.0, 7.0);
    let leaf = |s: Shape| compile(&s, origin).unwrap();
    let cuboid = leaf(Shape::cuboid(Vec3::splat(40.0)).unwrap());
    let cyls =
        [Axis::X, Axis::Y, Axis::Z].map(|a| leaf(Shape::infinite_cylinder(a, 25.0).unwrap()));
    let tunnels = Shape::infinite_cylinder(Axis::X, 25.0)
        .unwrap()
        .union(&Shape::infinite_cylinder(Axis::Y, 25.0).unwrap())
        .union(&Shape::infinite_cylinder(Axis::Z, 25.0).unwrap());
    let seed = compile(
        &Shape::cuboid(Vec3::splat(40.0)).unwrap().subtract(&tunnels),
        origin,
    )
    .unwrap();
    let union = compile(&tunnels, origin).unwrap();
    let mut rng = Rng(7);
    let points: Vec<Vec3> = (0..256)
        .map(|_| Vec3::new(-3.0, 200.0, -7.0) + rng.point(60.0))
        .collect();
    for p in &points {
        let cut = cyls
            .iter()
            .map(|c| c.eval(*p))
            .fold(f32::INFINITY, |a, b| a.min(b));
        assert_eq!(union.eval(*p).to_bits(), cut.to_bits(), "union at {p}");
        let want = cuboid.eval(*p).max(-cut);
        assert_eq!(seed.eval(*p).to_bits(), want.to_bits(), "difference at {p}");
    }
    for (k, chunk) in points.chunks(16).enumerate() {
        let ps: [[Vec3; 4]; 4] = std::array::from_fn(|i| std::array::from_fn(|j| chunk[4 * i + j]));
        assert_lanes(
            &seed,
            &format!("difference, packet {k}"),
            chunk,
            &eval16(&seed, &ps),
        );
        assert_lanes(
            &union,
            &format!("union, packet {k}"),
            chunk,
            &eval16(&union, &ps),
        );
    }
}

#[test]
fn invalid_sizes_are_rejected() {
    assert!(Shape::sphere(f32::NAN).is_err());
    assert!(Shape::sphere(-1.0).is_err());
    assert!(Shape::cuboid(Vec3::new(1.0, f32::INFINITY, 1.0)).is_err());
    assert!(Shape::round_box(Vec3::splat(1.0), 2.0).is_err());
    assert!(Shape::plane(Vec3::ZERO, 0.0).is_err());
    assert!(Shape::cone(1.0, 0.0, 0.0).is_err());
    assert!(Shape::sphere(1.0)
        .unwrap()
        .repeat(Vec3::ONE, [0, 1, 1])
        .is_err());
    assert!(Shape::sphere(1.0)
        .unwrap()
        .translate(DVec3::new(f64::NAN, 0.0, 0.0))
        .is_err());
}

/// A varied set of shapes for comparing evaluation paths: every primitive, every operator (sharp and
/// smooth, every min/max arity, a difference chain), every transform, repetition and nesting.
fn varied_shapes() -> Vec<(&'static str, Shape, DVec3)> {
    let v = Vec3::new;
    let o = DVec3::ZERO;
    let sphere = Shape::sphere(1.0).unwrap();
    let cube = Shape::cuboid(v(1.0, 0.5, 0.8)).unwrap();
    let cyl = Shape::infinite_cylinder(Axis::Y, 0.4).unwrap();
    let t = |s: &Shape, x: f64, y: f64, z: f64| s.translate(DVec3::new(x, y, z)).unwrap();
    let seed = Shape::cuboid(Vec3::splat(40.0)).unwrap().subtract(
        &Shape::infinite_cylinder(Axis::X, 25.0)
            .unwrap()
            .union(&Shape::infinite_cylinder(Axis::Y, 25.0).unwrap())
            .union(&Shape::infinite_cylinder(Axis::Z, 25.0).unwrap()),
    );
    let nested = sphere
        .smooth_union(
            &t(&cube, 1.2, 0.0, 0.0)
                .rotate(v(0.3, 1.0, 0.2), 40.0)
                .unwrap(),
            0.4,
        )
        .unwrap()
        .subtract(&t(&Shape::torus(0.8, 0.2).unwrap(), 0.0, 0.0, 0.3))
        .intersect(&Shape::plane(v(0.2, 0.1, 1.0), 0.7).unwrap())
        .scale_xyz(v(1.5, 0.7, 1.1))
        .unwrap()
        .mirror([true, false, true])
        .rotate(v(1.0, 0.0, 1.0), -25.0)
        .unwrap();
    let balls = sphere
        .scale(0.3)
        .unwrap()
        .repeat(v(1.0, 1.0, 1.0), [3, 2, 1])
        .unwrap();
    let blob = sphere.smooth_union(&t(&cube, 0.8, 0.0, 0.0), 0.4).unwrap();
    let guarded_union = t(&balls, -3.0, 0.0, 0.0)
        .union(&t(&blob, 3.0, 0.0, 0.0))
        .union(&t(&cube.subtract(&sphere), 0.0, 3.0, 0.0));
    let column = t(&Shape::cylinder(0.3, 1.0).unwrap(), 0.0, 0.0, 1.0)
        .smooth_union(
            &t(&Shape::cuboid(v(0.5, 0.5, 0.1)).unwrap(), 0.0, 0.0, 0.1),
            0.1,
        )
        .unwrap()
        .repeat(v(2.0, 4.0, 1.0), [4, 2, 1])
        .unwrap();
    let beam =
        t(&Shape::cuboid(v(4.0, 0.3, 0.2)).unwrap(), 0.0, 2.0, 2.2).mirror([false, true, false]);
    let arch = t(&Shape::cuboid(v(1.0, 0.2, 0.4)).unwrap(), 0.0, 0.0, 1.8)
        .subtract(&t(
            &Shape::infinite_cylinder(Axis::Y, 0.7).unwrap(),
            0.0,
            0.0,
            1.3,
        ))
        .repeat(v(2.0, 4.0, 1.0), [3, 2, 1])
        .unwrap();
    let guarded_blend = column
        .smooth_union(&beam, 0.3)
        .unwrap()
        .smooth_union(&arch, 0.2)
        .unwrap();
    let guarded_cut = Shape::cuboid(v(3.0, 2.0, 1.0))
        .unwrap()
        .subtract(&t(&balls, -1.0, 0.0, 1.0))
        .smooth_subtract(&t(&blob, 2.5, 1.5, 0.0), 0.3)
        .unwrap();
    vec![
        ("sphere", sphere.clone(), o),
        ("box", cube.clone(), o),
        (
            "round_box",
            Shape::round_box(v(1.0, 0.6, 0.8), 0.3).unwrap(),
            o,
        ),
        ("plane", Shape::plane(v(1.0, 2.0, 3.0), 0.5).unwrap(), o),
        (
            "capsule",
            Shape::capsule(Vec3::ZERO, v(1.0, 1.0, 0.0), 0.3).unwrap(),
            o,
        ),
        (
            "capsule_point",
            Shape::capsule(Vec3::ONE, Vec3::ONE, 0.3).unwrap(),
            o,
        ),
        ("cylinder", Shape::cylinder(0.7, 1.2).unwrap(), o),
        (
            "infinite_cylinder_x",
            Shape::infinite_cylinder(Axis::X, 0.5).unwrap(),
            o,
        ),
        ("infinite_cylinder_y", cyl.clone(), o),
        (
            "infinite_cylinder_z",
            Shape::infinite_cylinder(Axis::Z, 0.6).unwrap(),
            o,
        ),
        ("torus", Shape::torus(1.0, 0.3).unwrap(), o),
        ("cone", Shape::cone(1.0, 1.0, 0.2).unwrap(), o),
        ("cone_pointed", Shape::cone(1.5, 1.0, 0.0).unwrap(), o),
        ("cone_inverted", Shape::cone(0.7, 0.0, 1.2).unwrap(), o),
        ("union2", sphere.union(&t(&cube, 1.5, 0.0, 0.0)), o),
        (
            "union3",
            sphere
                .union(&t(&cube, 1.5, 0.0, 0.0))
                .union(&t(&cyl, 0.0, 0.0, -1.0)),
            o,
        ),
        (
            "union5",
            Shape::union_all(
                (0..5)
                    .map(|i| t(&sphere, i as f64 - 2.0, 0.3 * i as f64, 0.0))
                    .collect(),
            )
            .unwrap(),
            o,
        ),
        ("intersect2", sphere.intersect(&cube), o),
        (
            "intersect3",
            sphere.intersect(&cube).intersect(&t(&cyl, 0.2, 0.0, 0.0)),
            o,
        ),
        ("subtract", cube.subtract(&cyl), o),
        (
            "subtract_chain",
            cube.subtract(&cyl)
                .subtract(&t(&sphere, 1.0, 0.0, 0.0))
                .subtract(&t(&sphere, -1.0, 0.0, 0.5)),
            o,
        ),
        (
            "smooth_union",
            sphere.smooth_union(&t(&cube, 1.0, 0.0, 0.0), 0.5).unwrap(),
            o,
        ),
        (
            "smooth_intersect",
            sphere.smooth_intersect(&cube, 0.3).unwrap(),
            o,
        ),
        (
            "smooth_subtract",
            cube.smooth_subtract(&sphere, 0.3).unwrap(),
            o,
        ),
        ("translate", t(&cube, 0.3, -2.0, 1.0), o),
        ("rotate", cube.rotate(v(1.0, 1.0, 0.0), 33.0).unwrap(), o),
        (
            "rotate_translate",
            t(&cube, 1.0, 0.5, 0.0)
                .rotate(v(0.0, 1.0, 1.0), 70.0)
                .unwrap(),
            o,
        ),
        ("scale", cube.scale(2.5).unwrap(), o),
        ("scale_xyz", sphere.scale_xyz(v(4.0, 0.5, 1.0)).unwrap(), o),
        (
            "scaled_plane",
            Shape::plane(v(0.0, 1.0, 1.0), 0.2)
                .unwrap()
                .scale_xyz(v(2.0, 1.0, 0.5))
                .unwrap(),
            o,
        ),
        (
            "mirror",
            t(&cube, 1.5, 0.5, 0.0).mirror([true, true, false]),
            o,
        ),
        (
            "mirror_scaled",
            t(&sphere, 1.0, 0.0, 0.0)
                .mirror([true, false, false])
                .scale(1.5)
                .unwrap(),
            o,
        ),
        (
            "repeat",
            sphere
                .scale(0.4)
                .unwrap()
                .repeat(v(1.5, 1.5, 2.0), [4, 3, 1])
                .unwrap(),
            o,
        ),
        (
            "repeat_overlapping",
            cube.repeat(v(0.6, 2.0, 1.0), [5, 2, 3]).unwrap(),
            o,
        ),
        (
            "repeat_rotated",
            cube.rotate(Vec3::Z, 20.0)
                .unwrap()
                .repeat(v(3.0, 3.0, 3.0), [3, 3, 2])
                .unwrap()
                .rotate(Vec3::X, 15.0)
                .unwrap(),
            o,
        ),
        ("nested", nested.clone(), o),
        (
            "nested_far",
            t(&nested, 1e5, -2e5, 3e4),
            DVec3::new(1e5 + 2.0, -2e5 - 1.0, 3e4),
        ),
        ("seed", seed.scale(0.05).unwrap(), o),
        // Operators over compound operands, which box guards skip where their boxes are far
        // enough (see `engine::guard`): unions, blends and cuts, also under a similarity and
        // under a per-axis scale (which takes no guards).
        ("guarded_union", guarded_union.clone(), o),
        ("guarded_blend", guarded_blend.clone(), o),
        (
            "guarded_blend_moved",
            guarded_blend
                .rotate(v(0.3, 1.0, 0.2), 50.0)
                .unwrap()
                .scale(0.7)
                .unwrap(),
            o,
        ),
        ("guarded_cut", guarded_cut, o),
        (
            "guarded_scale_xyz",
            guarded_union.scale_xyz(v(1.5, 0.5, 1.0)).unwrap(),
            o,
        ),
        (
            "material",
            sphere
                .with_material(engine::shape::Material::default())
                .unwrap()
                .union(&cube),
            o,
        ),
    ]
}

fn shape_named(name: &str) -> Shape {
    varied_shapes()
        .into_iter()
        .find(|(n, ..)| *n == name)
        .expect("a shape of that name")
        .1
}

/// Four points of varied kinds: a random mix of near and far points, exact zeros and negative zeros in
/// some coordinates, and repeats of one point, so lanes disagree about branches and pruning.
fn packet(rng: &mut Rng, scale: f32) -> [Vec3; 4] {
    let mut ps = [Vec3::ZERO; 4];
    for p in ps.iter_mut() {
        let r = [0.3, 1.0, 3.0, 8.0][(rng.next() * 4.0) as usize % 4] * scale;
        *p = rng.point(r);
        if rng.next() < 0.08 {
            p.x = 0.0;
        }
        if rng.next() < 0.08 {
            p.y = -0.0;
        }
        if rng.next() < 0.04 {
            p.z = 0.0;
        }
    }
    if rng.next() < 0.1 {
        ps[3] = ps[0];
    }
    ps
}

fn lanes(ps: &[Vec3; 4]) -> [f32x4; 3] {
    [
        f32x4::new(ps.map(|p| p.x)),
        f32x4::new(ps.map(|p| p.y)),
        f32x4::new(ps.map(|p| p.z)),
    ]
}

fn eval4(tape: &Tape, ps: &[Vec3; 4]) -> [f32; 4] {
    let [x, y, z] = lanes(ps);
    tape.eval4(x, y, z).to_array()
}

/// Four packets as the sixteen lanes of one.
fn lanes16(ps: &[[Vec3; 4]; 4]) -> [f32x16; 3] {
    let at = |k: usize| ps[k / 4][k % 4];
    [
        f32x16::new(std::array::from_fn(|k| at(k).x)),
        f32x16::new(std::array::from_fn(|k| at(k).y)),
        f32x16::new(std::array::from_fn(|k| at(k).z)),
    ]
}

fn eval16(tape: &Tape, ps: &[[Vec3; 4]; 4]) -> [f32; 16] {
    let [x, y, z] = lanes16(ps);
    tape.eval16(x, y, z).to_array()
}

/// Two packets as the eight lanes of one (through the generic entry the marcher uses).
fn eval8(tape: &Tape, ps: &[[Vec3; 4]; 2]) -> [f32; 8] {
    let at = |k: usize| ps[k / 4][k % 4];
    let c = |f: fn(Vec3) -> f32| f32x8::new(std::array::from_fn(|k| f(at(k))));
    tape.eval_lanes(V3::new(c(|p| p.x), c(|p| p.y), c(|p| p.z)))
        .to_array()
}

/// Every lane of `got` is exactly `eval` at its point.
fn assert_lanes(tape: &Tape, what: &str, points: &[Vec3], got: &[f32]) {
    for (p, g) in points.iter().zip(got) {
        let want = tape.eval(*p);
        assert_eq!(
            g.to_bits(),
            want.to_bits(),
            "{what} lane {g} != eval {want} at {p}"
        );
    }
}

#[test]
fn simd_lanes_equal_eval_bit_for_bit() {
    let mut rng = Rng(21);
    for (name, s, origin) in varied_shapes() {
        let tape = compile(&s, origin).unwrap();
        for _ in 0..1000 {
            let ps = packet(&mut rng, 1.0);
            assert_lanes(&tape, &format!("{name}: eval4"), &ps, &eval4(&tape, &ps));
        }
        for _ in 0..250 {
            let ps = [0; 4].map(|_| packet(&mut rng, 1.0));
            let got = eval16(&tape, &ps);
            assert_lanes(&tape, &format!("{name}: eval16"), ps.as_flattened(), &got);
        }
        for _ in 0..500 {
            let ps = [0; 2].map(|_| packet(&mut rng, 1.0));
            let got = eval8(&tape, &ps);
            assert_lanes(
                &tape,
                &format!("{name}: eight-lane"),
                ps.as_flattened(),
                &got,
            );
        }
    }
}

#[test]
fn empty_tape_is_infinite_in_every_lane() {
    let v = f32x4::splat(1.0);
    assert_eq!(
        Tape::default().eval4(v, v, v).to_array(),
        [f32::INFINITY; 4]
    );
}

#[test]
fn nearest4_lanes_equal_nearest() {
    let sphere = Shape::sphere(1.0).unwrap();
    let at = |s: &Shape, x: f64, y: f64, z: f64| s.translate(DVec3::new(x, y, z)).unwrap();
    let shapes = vec![
        Shape::plane(Vec3::Z, -3.0).unwrap(),
        at(&sphere, 2.0, 0.0, 0.0),
        at(&sphere, 2.0, 0.0, 0.0), // a twin: ties go to the first
        at(
            &Shape::cuboid(Vec3::new(1.0, 2.0, 0.5)).unwrap(),
            -3.0,
            1.0,
            0.0,
        ),
        at(&Shape::torus(1.5, 0.3).unwrap(), 0.0, -4.0, 1.0),
        at(
            &sphere
                .scale(0.3)
                .unwrap()
                .repeat(Vec3::splat(1.0), [3, 3, 1])
                .unwrap(),
            0.0,
            4.0,
            0.0,
        ),
        at(&shape_named("nested"), 6.0, 6.0, 0.0),
        at(
            &Shape::infinite_cylinder(Axis::X, 0.5).unwrap(),
            0.0,
            0.0,
            5.0,
        ),
    ];
    let n = shapes.len();
    let scene = Scene::new(shapes, Environment::default()).unwrap();
    assert_eq!(scene.objects().len(), n);
    let origin = DVec3::new(0.5, -1.0, 0.25);
    let ids: Vec<u32> = (0..n as u32).collect();
    let field = Field::compile(&scene, origin, &ids);
    let lists: Vec<Vec<Local>> = vec![
        field.all(),
        vec![],
        vec![1],
        vec![0],
        vec![6],
        vec![2, 1],
        vec![1, 3, 4, 5],
        vec![7, 6, 5, 4, 3, 2, 1],
    ];
    let mut rng = Rng(33);
    for list in &lists {
        for k in 0..2000 {
            // Scattered packets, and coherent ones (which boxes prune in all lanes at once).
            let ps = if k % 2 == 0 {
                packet(&mut rng, 1.5)
            } else {
                let c = rng.point(9.0);
                [0; 4].map(|_| c + rng.point(0.2))
            };
            let (d, who) = field.nearest4(lanes(&ps), list);
            for (i, p) in ps.iter().enumerate() {
                let (want, want_who) = field.nearest(*p, list);
                assert_eq!(
                    (d.to_array()[i].to_bits(), who[i]),
                    (want.to_bits(), want_who),
                    "list {list:?}: nearest4 lane ({}, {}) != nearest ({want}, {want_who}) at {p}",
                    d.to_array()[i],
                    who[i]
                );
            }
        }
        for _ in 0..500 {
            let c = rng.point(9.0);
            let ps = [0; 4].map(|_| [0; 4].map(|_| c + rng.point(0.4)));
            let (d, who) = field.nearest16(lanes16(&ps), list);
            for (i, p) in ps.iter().flatten().enumerate() {
                let (want, want_who) = field.nearest(*p, list);
                assert_eq!(
                    (d.to_array()[i].to_bits(), who[i]),
                    (want.to_bits(), want_who),
                    "list {list:?}: nearest16 lane {i} != nearest ({want}, {want_who}) at {p}",
                );
            }
        }
    }
}

/// The deepest tape compiles, and every path (the gradient trees too) evaluates it on a small
/// thread stack (render threads do not get a large one), with equal lanes.
#[test]
fn deepest_tapes_evaluate_four_points_on_a_small_stack() {
    let chain = |n: usize| {
        (0..n).fold(Shape::sphere(1.0).unwrap(), |s, i| {
            let ball = Shape::sphere(0.5).unwrap();
            let ball = ball.translate(DVec3::new(i as f64 * 0.05, 0.0, 0.0));
            ball.unwrap().smooth_union(&s, 0.1).unwrap()
        })
    };
    assert!(compile(&chain(MAX_DEPTH + 1), DVec3::ZERO).is_err());
    let deep = chain(MAX_DEPTH);
    let small = std::thread::Builder::new().stack_size(1 << 20);
    small
        .spawn(move || {
            let tape = compile(&deep, DVec3::ZERO).unwrap();
            let mut rng = Rng(2);
            for _ in 0..50 {
                let ps = packet(&mut rng, 2.0);
                let got = eval4(&tape, &ps);
                for (p, g) in ps.iter().zip(got) {
                    assert!(g.is_finite());
                    assert_eq!(g.to_bits(), tape.eval(*p).to_bits(), "at {p}");
                }
                let ps = [ps; 4];
                let got = eval16(&tape, &ps);
                for (p, g) in ps.iter().flatten().zip(got) {
                    assert_eq!(g.to_bits(), tape.eval(*p).to_bits(), "16 lanes at {p}");
                }
                // The gradient trees too (their values are four times as wide), on one point and
                // on eight lanes.
                let ps = ps.as_flattened();
                let c8 = |f: fn(&Vec3) -> f32| f32x8::new(std::array::from_fn(|k| f(&ps[k])));
                let d8 = tape.gradient_lanes(V3::new(c8(|p| p.x), c8(|p| p.y), c8(|p| p.z)));
                for (k, p) in ps[..8].iter().enumerate() {
                    let d = tape.gradient_lanes(V3::new(p.x, p.y, p.z));
                    assert!(d.g.x.is_finite() && d.g.y.is_finite() && d.g.z.is_finite());
                    assert_eq!(d.v.to_bits(), tape.eval(*p).to_bits(), "gradient at {p}");
                    assert_eq!(
                        d8.v.to_array()[k].to_bits(),
                        d.v.to_bits(),
                        "8 lanes at {p}"
                    );
                }
            }
        })
        .unwrap()
        .join()
        .unwrap();
}

/// Operators evaluate leaf operands inline, from the formulas as data, rather than through their
/// closures: under a union with a far sphere (a second leaf, so the union takes the inline path)
/// every basic primitive, under every kind of map, gives exactly its own closure's value and reach,
/// in `f32` and in sixteen lanes, and so does each as the cut of a difference.
#[test]
fn inline_leaves_equal_their_closures_bit_for_bit() {
    use engine::reach::Ray;
    let v = Vec3::new;
    let basics = [
        ("sphere", Shape::sphere(0.9).unwrap()),
        ("box", Shape::cuboid(v(1.0, 0.5, 0.8)).unwrap()),
        (
            "round box",
            Shape::round_box(v(1.0, 0.5, 0.8), 0.2).unwrap(),
        ),
        (
            "capsule",
            Shape::capsule(v(-0.5, 0.1, 0.0), v(0.6, 0.3, 0.2), 0.3).unwrap(),
        ),
        ("cylinder", Shape::cylinder(0.6, 0.9).unwrap()),
        ("x tube", Shape::infinite_cylinder(Axis::X, 0.4).unwrap()),
        ("y tube", Shape::infinite_cylinder(Axis::Y, 0.4).unwrap()),
        ("z tube", Shape::infinite_cylinder(Axis::Z, 0.4).unwrap()),
        ("torus", Shape::torus(0.8, 0.2).unwrap()),
        ("cone", Shape::cone(0.7, 0.5, 0.1).unwrap()),
    ];
    type Map = fn(&Shape) -> Shape;
    let maps: [(&str, Map); 4] = [
        ("as is", |s| s.clone()),
        ("moved", |s| {
            s.translate(DVec3::new(0.3, -0.2, 0.5)).unwrap()
        }),
        ("rotated", |s| {
            s.rotate(Vec3::new(0.3, 1.0, 0.2), 35.0)
                .unwrap()
                .translate(DVec3::new(0.1, 0.2, 0.0))
                .unwrap()
        }),
        ("scaled", |s| s.scale(1.7).unwrap()),
    ];
    let far = Shape::sphere(1.0)
        .unwrap()
        .translate(DVec3::new(1e5, 0.0, 0.0))
        .unwrap();
    let big = Shape::cuboid(Vec3::splat(1e4)).unwrap();
    let far_alone = compile(&far, DVec3::ZERO).unwrap();
    let mut rng = Rng(5);
    for (name, basic) in &basics {
        for (how, map) in &maps {
            let leaf = map(basic);
            let alone = compile(&leaf, DVec3::ZERO).unwrap();
            let joined = compile(&leaf.union(&far), DVec3::ZERO).unwrap();
            let cut = compile(&big.subtract(&leaf.union(&far)), DVec3::ZERO).unwrap();
            let carved = compile(&big.subtract(&leaf), DVec3::ZERO).unwrap();
            for _ in 0..200 {
                let p = rng.point(2.0);
                let dir = rng.point(1.0).normalize_or(Vec3::X);
                let ray = Ray::new(V3::new(dir.x, dir.y, dir.z), 0.01, 0.002);
                let what = format!("{name} {how} at {p}");
                assert_eq!(joined.eval(p).to_bits(), alone.eval(p).to_bits(), "{what}");
                assert_eq!(cut.eval(p).to_bits(), carved.eval(p).to_bits(), "{what}");
                // A union's reach is the lesser of its operands': the far sphere's limits a
                // leaf's infinite one (a ray passing a tube by).
                let ((a, ra), (b, rb)) = (joined.reach(p, &ray), alone.reach(p, &ray));
                let rb = rb.min(far_alone.reach(p, &ray).1);
                assert_eq!(
                    (a.to_bits(), ra.to_bits()),
                    (b.to_bits(), rb.to_bits()),
                    "{what}"
                );
                let ((a, ra), (b, rb)) = (cut.reach(p, &ray), carved.reach(p, &ray));
                assert_eq!(
                    (a.to_bits(), ra.to_bits()),
                    (b.to_bits(), rb.to_bits()),
                    "{what}"
                );
            }
            for _ in 0..50 {
                let ps = [0; 4].map(|_| packet(&mut rng, 0.3));
                let [x, y, z] = lanes16(&ps);
                let (a, b) = (joined.eval16(x, y, z), alone.eval16(x, y, z));
                assert_eq!(
                    a.to_array().map(f32::to_bits),
                    b.to_array().map(f32::to_bits)
                );
                let dir = V3::new(
                    f32x16::splat(0.6),
                    f32x16::splat(-0.48),
                    f32x16::splat(0.64),
                );
                let ray = Ray::new(dir, f32x16::splat(0.01), f32x16::splat(0.002));
                let p = V3::new(x, y, z);
                let (a, ra) = joined.reach_lanes(p, &ray);
                let (b, rb) = alone.reach_lanes(p, &ray);
                let rb = rb.min(far_alone.reach_lanes(p, &ray).1);
                assert_eq!(
                    a.to_array().map(f32::to_bits),
                    b.to_array().map(f32::to_bits)
                );
                assert_eq!(
                    ra.to_array().map(f32::to_bits),
                    rb.to_array().map(f32::to_bits)
                );
            }
        }
    }
}

/// The gradient trees (the surface normals): for every shape of [`varied_shapes`], the value
/// with the gradient equals the value tree's bit for bit, on `f32` and on four and eight lanes,
/// every lane's gradient equals the `f32` one bit for bit, and the gradient agrees with a central
/// difference of the value tree wherever the field is smooth over it (its one-sided differences
/// agree); those points are most of them.
#[test]
fn gradient_trees_equal_the_value_trees_and_their_central_differences() {
    use engine::dual::Dual;
    let mut rng = Rng(33);
    for (name, s, origin) in varied_shapes() {
        let tape = compile(&s, origin).unwrap();
        let one = |p: Vec3| tape.gradient_lanes(V3::new(p.x, p.y, p.z));
        let (mut smooth, mut all) = (0, 0);
        for _ in 0..300 {
            let ps = [0; 2].map(|_| packet(&mut rng, 1.0));
            let ps = ps.as_flattened();
            for &p in ps {
                let d = one(p);
                assert_eq!(d.v.to_bits(), tape.eval(p).to_bits(), "{name} at {p}");
                let f = |p: Vec3| tape.eval(p) as f64;
                let h = 1e-3f32;
                let (mut ok, mut fd) = (true, [0.0; 3]);
                for (a, e) in [Vec3::X, Vec3::Y, Vec3::Z].into_iter().enumerate() {
                    let (fp, f0, fm) = (f(p + e * h), f(p), f(p - e * h));
                    let (fwd, back) = ((fp - f0) / h as f64, (f0 - fm) / h as f64);
                    ok &= (fwd - back).abs() < 1e-2;
                    fd[a] = (fp - fm) / (2.0 * h as f64);
                }
                all += 1;
                if ok && d.v.is_finite() {
                    smooth += 1;
                    let g = [d.g.x, d.g.y, d.g.z];
                    for a in 0..3 {
                        assert!(
                            (g[a] as f64 - fd[a]).abs() < 2e-2,
                            "{name} at {p}: gradient {g:?}, central difference {fd:?}"
                        );
                    }
                }
            }
            // Lanes: each equals the `f32` gradient at its point, bit for bit.
            let bits = |d: Dual<f32>| [d.v, d.g.x, d.g.y, d.g.z].map(f32::to_bits);
            let c8 = |f: fn(&Vec3) -> f32| f32x8::new(std::array::from_fn(|k| f(&ps[k])));
            let d8 = tape.gradient_lanes(V3::new(c8(|p| p.x), c8(|p| p.y), c8(|p| p.z)));
            let c4 = |f: fn(&Vec3) -> f32| f32x4::new(std::array::from_fn(|k| f(&ps[k])));
            let d4 = tape.gradient_lanes(V3::new(c4(|p| p.x), c4(|p| p.y), c4(|p| p.z)));
            for (k, &p) in ps.iter().enumerate() {
                let lane8 = [d8.v, d8.g.x, d8.g.y, d8.g.z].map(|v| v.to_array()[k].to_bits());
                assert_eq!(lane8, bits(one(p)), "{name}: eight lanes at {p}");
                if k < 4 {
                    let lane4 = [d4.v, d4.g.x, d4.g.y, d4.g.z].map(|v| v.to_array()[k].to_bits());
                    assert_eq!(lane4, bits(one(p)), "{name}: four lanes at {p}");
                }
            }
        }
        assert!(
            smooth * 10 > all * 7,
            "{name}: {smooth} of {all} points smooth"
        );
    }
}
