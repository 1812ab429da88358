//! Distance correctness: every primitive against closed forms, every primitive and operator as a
//! Lipschitz-1 bound (random point pairs), CSG identities, transforms, and repetition as a bound.

use engine::shape::{Axis, Shape};
use engine::tape::compile;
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
    let child = Shape::sphere(0.5).unwrap();
    let rep = child.repeat(Vec3::new(3.0, 3.0, 1.0), [4, 3, 1]).unwrap();
    let centres: Vec<Vec3> = (0..4)
        .flat_map(|i| {
            (0..3).map(move |j| Vec3::new((i as f32 - 1.5) * 3.0, (j as f32 - 1.0) * 3.0, 0.0))
        })
        .collect();
    let mut rng = Rng(5);
    let tape = compile(&rep, DVec3::ZERO).unwrap();
    for _ in 0..20_000 {
        let p = rng.point(9.0);
        let truth = centres
            .iter()
            .map(|c| (p - *c).length() - 0.5)
            .fold(f32::INFINITY, f32::min);
        let f = tape.eval(p);
        assert!(
            f <= truth + 1e-4,
            "repeat {f} above true distance {truth} at {p}"
        );
        if truth < 0.4 {
            close(f, truth); // near a copy it is exact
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
