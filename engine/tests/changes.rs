//! A scene that changes after it is built: movers placed by the clock and carving/adding
//! material keep every cache exact. The incrementally updated scene (its objects, cell grids,
//! BVH and the collider that follows it) is compared with one built from scratch out of the same
//! shapes: equal fields and gradients at many random points, equal collision answers, identical
//! renders. Also: an edit clears only the cells it can change, the edit budget, and the script
//! functions that make the same changes.

use engine::edit::{Edit, EditError, EditKind, MAX_EDITS};
use engine::motion::Motion;
use engine::query::Collider;
use engine::scene::build_object;
use engine::{render, Camera, Environment, Field, Frame, RenderSettings, Scene, Shape};
use glam::{DVec3, Vec3};

/// A small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn point(&mut self, lo: DVec3, hi: DVec3) -> DVec3 {
        DVec3::new(
            self.range(lo.x, hi.x),
            self.range(lo.y, hi.y),
            self.range(lo.z, hi.z),
        )
    }
}

fn slab(lo: DVec3, hi: DVec3) -> Shape {
    Shape::cuboid(((hi - lo) * 0.5).as_vec3())
        .unwrap()
        .translate((lo + hi) * 0.5)
        .unwrap()
}

/// A room: a floor, three long walls, a blend of balls (which gets a cell grid), a pillar;
/// plus a lift that slides and a door that swings.
fn room() -> Scene {
    let mut shapes = vec![
        slab(DVec3::new(-10.0, -10.0, -0.5), DVec3::new(10.0, 10.0, 0.0)),
        slab(DVec3::new(-10.0, 9.7, 0.0), DVec3::new(10.0, 10.0, 5.0)),
        slab(DVec3::new(9.7, -10.0, 0.0), DVec3::new(10.0, 10.0, 5.0)),
        slab(DVec3::new(-10.0, -10.0, 0.0), DVec3::new(-9.7, 10.0, 5.0)),
        Shape::cylinder(0.4, 2.0)
            .unwrap()
            .translate(DVec3::new(3.0, 3.0, 2.0))
            .unwrap(),
    ];
    // Small enough to stay one object when edited (large ones are cut into pieces).
    let mut blend = Shape::sphere(0.3).unwrap();
    for i in 0..12 {
        let a = i as f64 * std::f64::consts::TAU / 12.0;
        let ball = Shape::sphere(0.22)
            .unwrap()
            .translate(DVec3::new(a.cos() * 1.0, a.sin() * 1.0, 0.1 * i as f64))
            .unwrap();
        blend = blend.smooth_union(&ball, 0.1).unwrap();
    }
    shapes.push(blend.translate(DVec3::new(-4.0, 4.0, 1.0)).unwrap());
    let mut scene = Scene::new(shapes, Environment::default()).unwrap();
    let lift = Motion {
        keys: vec![DVec3::ZERO, DVec3::new(0.0, 0.0, 3.0)],
        period: 2.0,
        pause: 0.5,
        ..Motion::default()
    };
    let pad = slab(DVec3::new(4.0, -6.0, 0.0), DVec3::new(6.0, -4.0, 0.2));
    scene.add_mover(&pad, None, lift).unwrap();
    let swing = Motion {
        turn_deg: 90.0,
        keys: vec![DVec3::ZERO, DVec3::ZERO],
        period: 1.5,
        pivot: DVec3::new(-2.0, -9.7, 0.0),
        ..Motion::default()
    };
    let door = slab(DVec3::new(-2.0, -9.7, 0.0), DVec3::new(0.0, -9.6, 2.2));
    scene.add_mover(&door, None, swing).unwrap();
    scene
}

/// The same objects built from scratch from their shapes (movers as still objects at their
/// current place).
fn from_scratch(scene: &Scene) -> Scene {
    let objects = scene
        .objects()
        .iter()
        .map(|o| {
            // (No shape here is a mirror split into copies: each builds one object.)
            let mut built = build_object(o.shape.clone(), o.material).unwrap();
            assert_eq!(built.len(), 1);
            built.pop().unwrap()
        })
        .collect();
    Scene::from_objects(objects, scene.env.clone())
}

/// Sample the field everywhere, so that cell grids build their cells before an edit.
fn warm(scene: &Scene, rng: &mut Rng) {
    let ids: Vec<u32> = (0..scene.objects().len() as u32).collect();
    let field = Field::compile(scene, DVec3::ZERO, &ids);
    let all = field.all();
    for _ in 0..4000 {
        let p = rng.point(DVec3::new(-10.0, -10.0, -1.0), DVec3::new(10.0, 10.0, 6.0));
        field.distance(p.as_vec3(), &all);
    }
    for o in scene.objects().iter().filter(|o| o.cells.is_some()) {
        for _ in 0..3000 {
            let p = rng.point(o.bounds.lo, o.bounds.hi);
            field.distance(p.as_vec3(), &all);
        }
    }
}

/// The two scenes' fields agree, bit for bit, at `n` random points (values, nearest objects'
/// shapes, gradients), and so do the collider that followed the changes and a new one.
fn assert_same_field(a: &Scene, b: &Scene, followed: &Collider, rng: &mut Rng, n: usize) {
    assert_eq!(a.objects().len(), b.objects().len());
    let ids: Vec<u32> = (0..a.objects().len() as u32).collect();
    let origin = DVec3::new(0.5, -0.25, 1.0);
    let (fa, fb) = (
        Field::compile(a, origin, &ids),
        Field::compile(b, origin, &ids),
    );
    let (la, lb) = (fa.all(), fb.all());
    let fresh = Collider::new(b);
    for _ in 0..n {
        let p = rng.point(DVec3::new(-11.0, -11.0, -1.0), DVec3::new(11.0, 11.0, 6.0));
        let q = (p - origin).as_vec3();
        let (da, wa) = fa.nearest(q, &la);
        let (db, wb) = fb.nearest(q, &lb);
        assert_eq!(da.to_bits(), db.to_bits(), "field at {p}: {da} vs {db}");
        assert_eq!(wa, wb, "nearest object at {p}");
        let pw = p.as_vec3();
        let (ca, cb) = (followed.distance(pw), fresh.distance(pw));
        assert_eq!(ca.to_bits(), cb.to_bits(), "collider distance at {p}");
        assert_eq!(
            followed.normal(pw),
            fresh.normal(pw),
            "collider normal at {p}"
        );
    }
}

fn carve(c: DVec3, r: f32) -> Edit {
    Edit {
        kind: EditKind::Carve,
        centre: c,
        radius: r,
    }
}

#[test]
fn movers_and_edits_equal_a_scene_built_from_scratch() {
    let mut rng = Rng(7);
    let mut scene = room();
    let mut collider = Collider::new(&scene);
    warm(&scene, &mut rng);
    for step in 0..40 {
        let moved = scene.set_time(step as f64 * 0.37);
        collider.update(&scene, &moved);
        let edit = if step % 5 == 4 {
            // Material added on a wall, blended in.
            Edit {
                kind: EditKind::Add { smooth: 0.2 },
                centre: DVec3::new(rng.range(-8.0, 8.0), 9.7, rng.range(0.5, 4.5)),
                radius: 0.4,
            }
        } else {
            carve(
                rng.point(DVec3::new(-10.0, -10.0, -0.2), DVec3::new(10.0, 10.0, 5.0)),
                rng.range(0.2, 1.0) as f32,
            )
        };
        let report = scene.apply_edit(edit).unwrap();
        collider.update(&scene, &report.objects);
        if step % 10 == 9 {
            warm(&scene, &mut rng);
            assert_same_field(&scene, &from_scratch(&scene), &collider, &mut rng, 3000);
        }
    }
    assert_eq!(scene.edits().len(), 40);
    assert!(
        scene.objects().len() > 8,
        "large objects were cut into pieces"
    );
}

#[test]
fn a_carve_clears_only_the_cells_it_can_change() {
    let mut rng = Rng(3);
    let mut scene = room();
    // The blend of balls is the object with a grid.
    let id = scene
        .objects()
        .iter()
        .position(|o| o.cells.is_some())
        .expect("the blend has a grid") as u32;
    warm(&scene, &mut rng);
    let before = scene.objects()[id as usize].cells.clone().unwrap();
    let built = (0..before.len())
        .filter(|&i| before.built(i).is_some())
        .count();
    assert!(built > 50, "warming built cells ({built})");
    // A small carve into one of the balls.
    let b = scene.objects()[id as usize].bounds;
    let report = scene
        .apply_edit(carve(
            DVec3::new(b.hi.x - 0.1, b.center().y, b.center().z),
            0.15,
        ))
        .unwrap();
    assert!(report.objects.contains(&id));
    let after = scene.objects()[id as usize].cells.clone().unwrap();
    assert!(report.cells_cleared > 0 && report.cells_kept > report.cells_cleared);
    let kept = (0..after.len())
        .filter(|&i| {
            matches!((before.built(i), after.built(i)),
                (Some(x), Some(y)) if std::sync::Arc::ptr_eq(x, y))
        })
        .count();
    let cleared = (0..after.len())
        .filter(|&i| before.built(i).is_some() && after.built(i).is_none())
        .count();
    assert!(kept > 0 && cleared > 0, "kept {kept}, cleared {cleared}");
    assert_eq!(kept + cleared, built);
}

#[test]
fn an_edited_scene_renders_like_one_built_from_scratch() {
    let mut rng = Rng(11);
    let mut scene = room();
    scene.set_time(1.1);
    for _ in 0..30 {
        let c = rng.point(DVec3::new(-9.0, 9.0, 0.5), DVec3::new(9.0, 10.5, 4.5));
        scene.apply_edit(carve(c, 0.6)).unwrap();
    }
    scene
        .apply_edit(Edit {
            kind: EditKind::Add { smooth: 0.3 },
            centre: DVec3::new(3.0, 2.6, 2.0),
            radius: 0.5,
        })
        .unwrap();
    let camera = Camera::look_at(DVec3::new(0.0, -8.0, 2.0), DVec3::new(0.0, 10.0, 2.0), 80.0);
    let settings = RenderSettings::default();
    let draw = |s: &Scene| {
        let mut f = Frame::new(160, 90);
        render(s, &camera, &settings, &mut f).unwrap();
        f
    };
    let (a, b) = (draw(&scene), draw(&from_scratch(&scene)));
    assert_eq!(a.rgba, b.rgba);
    assert_eq!(a.object, b.object);
    // The carves show: the image differs from the uncarved room's.
    let mut plain = room();
    plain.set_time(1.1);
    assert_ne!(draw(&plain).rgba, a.rgba);
}

#[test]
fn a_sliding_mover_keeps_its_tape_and_a_turning_one_is_rebuilt() {
    let mut scene = room();
    let (lift, door) = (scene.movers()[0].object, scene.movers()[1].object);
    let tape = scene.objects()[lift as usize].tape.clone().unwrap();
    let moved = scene.set_time(1.0);
    assert_eq!(moved, vec![lift, door]);
    let o = &scene.objects()[lift as usize];
    assert!(std::sync::Arc::ptr_eq(&tape, o.tape.as_ref().unwrap()));
    assert!(
        (o.bounds.lo.z - 1.5).abs() < 1e-6,
        "half way up: {:?}",
        o.bounds
    );
    // Held at the top during the pause: nothing moves between 2.0 s and 2.4 s but the door
    // (which has no pause).
    scene.set_time(2.0);
    assert_eq!(scene.set_time(2.4), vec![door]);
    // A point riding the lift rises with it.
    let m = scene.mover(lift).unwrap();
    let p = m.motion.carry(DVec3::new(5.0, -5.0, 0.2), 0.0, 1.0);
    assert!((p.z - 1.7).abs() < 1e-9);
    // The swung door stands across the doorway at 90 degrees.
    scene.set_time(1.5);
    let d = scene.objects()[door as usize].bounds;
    assert!((d.hi.y - d.lo.y) > 1.9 && (d.hi.x - d.lo.x) < 0.2, "{d:?}");
}

#[test]
fn the_edit_budget_is_bounded_and_says_so() {
    let mut scene = Scene::new(
        vec![slab(
            DVec3::new(-1.0, -1.0, -1.0),
            DVec3::new(1.0, 1.0, 0.0),
        )],
        Environment::default(),
    )
    .unwrap();
    for i in 0..MAX_EDITS {
        let c = DVec3::new(100.0 + i as f64, 0.0, 0.0);
        scene.apply_edit(carve(c, 0.1)).unwrap();
    }
    assert_eq!(scene.edits_left(), 0);
    let e = scene.apply_edit(carve(DVec3::ZERO, 0.5)).unwrap_err();
    assert_eq!(e, EditError::BudgetFull);
    assert!(e.to_string().contains("10000") && e.to_string().contains("reload"));
    // Refused edits change nothing.
    assert_eq!(scene.edits().len(), MAX_EDITS);
    assert!(matches!(
        scene.apply_edit(carve(DVec3::ZERO, f32::NAN)),
        Err(EditError::Invalid(_))
    ));
}

#[test]
fn script_movers_and_edits_match_the_engine_calls() {
    let src = r#"
        add(box(10, 10, 0.25).at(0, 0, -0.25));
        add(box(10, 0.15, 2.5).at(0, 5, 2.5));
        mover(box(1, 1, 0.1).at(3, 0, 0.1), #{ keys: [[0, 0, 0], [0, 0, 2]], period: 2, pause: 0.5 });
        mover(box(0.5, 0.05, 1).at(-3, 0, 1), #{ turn: 90, period: 1, axis: [0, 0, 1], pivot: [-3.5, 0, 0] });
    "#;
    let edits = [
        carve(DVec3::new(1.0, 5.0, 1.2), 0.7),
        Edit {
            kind: EditKind::Add { smooth: 0.25 },
            centre: DVec3::new(-2.0, 4.85, 1.5),
            radius: 0.4,
        },
        carve(DVec3::new(1.6, 5.0, 1.0), 0.5),
    ];
    let mut live = engine::script::load_str(src, "live.rhai").unwrap();
    for e in edits {
        live.apply_edit(e).unwrap();
    }
    let pasted = format!("{src}\n{}", engine::edit::snippet(live.edits()));
    let mut loaded = engine::script::load_str(&pasted, "pasted.rhai").unwrap();
    assert_eq!(loaded.edits(), live.edits());
    assert_eq!(loaded.movers().len(), 2);
    live.set_time(0.8);
    loaded.set_time(0.8);
    let collider = Collider::new(&live);
    assert_same_field(&live, &loaded, &collider, &mut Rng(5), 2000);
    // Every key is checked.
    for (bad, says) in [
        ("mover(sphere(1), #{ keys: [[0,0,0],[1,0,0]] });", "period"),
        ("mover(sphere(1), #{ period: 1, speed: 2 });", "speed"),
        (
            "mover(sphere(1), #{ period: 1, repeat: \"bounce\" });",
            "repeat",
        ),
        ("mover(sphere(1), #{ period: -1 });", "period"),
        ("mover(sphere(1), #{ period: 1, axis: [0, 0, 0] });", "axis"),
        ("mover(plane(0, 0, 1, 0), #{ period: 1 });", "bounded"),
        ("carve([0, 0, 0], 0);", "radius"),
        (
            "add(sphere(1)); blob([9, 9, 9], 0.5, 0.1);",
            "nothing there",
        ),
        ("blob([0, 0, 0], 0.5, 99);", "smooth"),
    ] {
        let e = engine::script::load_str(bad, "bad.rhai").unwrap_err();
        let text = e.to_string();
        assert!(text.contains(says), "{bad}: {text}");
        assert!(e.line >= 1, "{bad}: placed at a line: {text}");
    }
}

#[test]
fn a_carve_makes_a_hole_a_ray_passes_through() {
    let mut scene = Scene::new(
        vec![slab(
            DVec3::new(-5.0, -0.15, 0.0),
            DVec3::new(5.0, 0.15, 4.0),
        )],
        Environment::default(),
    )
    .unwrap();
    let ray = |s: &Scene| Collider::new(s).raycast(Vec3::new(0.0, -3.0, 1.5), Vec3::Y, 10.0);
    assert!(ray(&scene).is_some_and(|h| (h.t - 2.85).abs() < 0.01));
    scene
        .apply_edit(carve(DVec3::new(0.0, 0.0, 1.5), 0.8))
        .unwrap();
    assert!(ray(&scene).is_none(), "the ray goes through the hole");
}

#[test]
fn a_carve_in_one_copy_of_a_mirrored_wall_leaves_the_other_whole() {
    // Two walls 0.4 m thick at y = ±4, as one mirrored wall: two objects (see `build_object`).
    let wall = Shape::cuboid(Vec3::new(3.0, 0.2, 1.5))
        .unwrap()
        .translate(DVec3::new(0.0, 4.0, 1.5))
        .unwrap()
        .mirror([false, true, false]);
    let mut scene = Scene::new(vec![wall], Environment::default()).unwrap();
    assert_eq!(scene.objects().len(), 2);
    scene
        .apply_edit(carve(DVec3::new(0.5, 4.0, 1.5), 0.5))
        .unwrap();
    let c = Collider::new(&scene);
    // The hole through the +y wall is open at its centre; the -y wall is solid at the mirrored
    // point, and the +y wall is solid beside the hole.
    assert!(c.distance(Vec3::new(0.5, 4.0, 1.5)) > 0.25);
    assert!(c.distance(Vec3::new(0.5, -4.0, 1.5)) < -0.15);
    assert!(c.distance(Vec3::new(-2.0, 4.0, 1.5)) < -0.15);
    // A ray along the y axis through the hole passes the +y wall and stops at the -y one.
    let hit = c
        .raycast(Vec3::new(0.5, 6.0, 1.5), Vec3::NEG_Y, 20.0)
        .expect("the far wall stops the ray");
    assert!((hit.point.y + 3.8).abs() < 1e-3, "{hit:?}");
}
