//! The player simulation against hand-built scenes with known geometry (walls, ramps, stairs, thin
//! floors), frame-rate independence, the procedural generator's determinism and validity, and
//! headless random play.

use engine::{Environment, Scene, Shape};
use game::headless::{simulate, HeadlessConfig};
use game::procgen;
use game::sim::clock::TICK_DT;
use game::sim::{Event, Input, World};
use glam::{DVec3, Vec2, Vec3};
use std::sync::Arc;

fn boxed(c: [f64; 3], h: [f32; 3]) -> Shape {
    Shape::cuboid(Vec3::from(h))
        .unwrap()
        .translate(DVec3::from(c))
        .unwrap()
}

/// A 100 m square floor, 0.5 m thick, top at z = 0, plus `extra`; spawn at the origin looking +Y.
fn level(extra: Vec<Shape>, pickups: Vec<DVec3>) -> Arc<Scene> {
    let mut shapes = vec![boxed([0.0, 0.0, -0.25], [50.0, 50.0, 0.25])];
    shapes.extend(extra);
    let env = Environment {
        spawn: Some((DVec3::ZERO, 0.0)),
        pickups,
        ..Environment::default()
    };
    Arc::new(Scene::new(shapes, env).unwrap())
}

fn forward(sprint: bool) -> Input {
    Input {
        move_axis: Vec2::new(0.0, 1.0),
        sprint,
        ..Input::default()
    }
}

/// Run `seconds` of simulated time at `fps` with a constant input; returns all events.
fn run(w: &mut World, input: &Input, seconds: f64, fps: f64) -> Vec<Event> {
    let frames = (seconds * fps).round() as usize;
    (0..frames)
        .flat_map(|_| w.update(input, 1.0 / fps))
        .collect()
}

fn clearance(w: &World) -> f32 {
    w.player().clearance(w.collider(), w.tuning()).0
}

#[test]
fn walking_into_a_wall_stops_at_it() {
    // Wall face at y = 5.
    let mut w = World::new(level(
        vec![boxed([0.0, 5.5, 2.0], [10.0, 0.5, 2.0])],
        vec![],
    ));
    run(&mut w, &forward(true), 4.0, 60.0);
    let p = w.player().position;
    assert!(p.y <= 5.0 - 0.3 + 1e-3, "went into the wall: {p}");
    assert!(p.y > 5.0 - 0.3 - 0.05, "stopped short of the wall: {p}");
    assert!(w.player().on_ground);
    assert!(w.player().velocity.y.abs() < 1e-3);
    assert!(clearance(&w) >= 0.0);
}

#[test]
fn sliding_along_a_wall_keeps_the_parallel_motion() {
    let mut w = World::new(level(
        vec![boxed([0.0, 5.5, 2.0], [20.0, 0.5, 2.0])],
        vec![],
    ));
    // Diagonal into the wall: forward (+Y) and right (+X).
    let input = Input {
        move_axis: Vec2::new(1.0, 1.0),
        ..Input::default()
    };
    run(&mut w, &input, 3.0, 60.0);
    let p = w.player().position;
    assert!(p.y <= 4.701 && p.y > 4.6, "{p}");
    assert!(p.x > 6.0, "should keep sliding along +X: {p}");
}

#[test]
fn walks_up_a_ramp_onto_a_platform() {
    // 30° ramp from y = 3 up to a platform 2 m high starting at y = 3 + 2 / tan 30°.
    let run_len = 2.0 / 30f32.to_radians().tan();
    let n = Vec3::new(0.0, -(2.0f32), run_len).normalize();
    let ramp = boxed(
        [0.0, 3.0 + run_len as f64 / 2.0, 1.0],
        [2.0, run_len / 2.0, 1.0],
    )
    .intersect(&Shape::plane(n, n.dot(Vec3::new(0.0, 3.0, 0.0)) as f64).unwrap());
    let top_y = 3.0 + run_len as f64;
    let platform = boxed([0.0, top_y + 15.0, 1.0], [2.0, 15.0, 1.0]);
    let mut w = World::new(level(vec![ramp, platform], vec![]));
    run(&mut w, &forward(false), 4.0, 60.0);
    let p = w.player().position;
    assert!(p.y > top_y as f32 + 1.0, "did not get up the ramp: {p}");
    assert!(
        (p.z - 2.0).abs() < 0.06,
        "not standing on the platform: {p}"
    );
    assert!(w.player().on_ground);
}

#[test]
fn walks_up_stairs() {
    // 10 steps of 0.25 m rise and 0.35 m tread, then a landing 2.5 m up.
    let mut parts = Vec::new();
    for i in 0..10 {
        let top = 0.25 * (i + 1) as f32;
        let y0 = 2.0 + 0.35 * i as f64;
        parts.push(boxed(
            [0.0, y0 + 0.175, top as f64 / 2.0],
            [1.5, 0.175, top / 2.0],
        ));
    }
    parts.push(boxed([0.0, 5.5 + 10.0, 1.25], [1.5, 10.0, 1.25]));
    let mut w = World::new(level(parts, vec![]));
    run(&mut w, &forward(false), 4.0, 60.0);
    let p = w.player().position;
    assert!(p.y > 7.0, "did not climb the stairs: {p}");
    assert!((p.z - 2.5).abs() < 0.06, "not on the landing: {p}");
}

#[test]
fn ledges_above_the_step_height_block() {
    let mut w = World::new(level(
        vec![boxed([0.0, 5.0, 0.25], [3.0, 2.0, 0.25])],
        vec![],
    ));
    // 0.5 m ledge: too high to step.
    run(&mut w, &forward(false), 3.0, 60.0);
    let p = w.player().position;
    assert!(p.y < 3.0 - 0.29 && p.z < 0.1, "climbed a 0.5 m ledge: {p}");
}

#[test]
fn falling_at_terminal_velocity_onto_a_thin_floor_does_not_tunnel() {
    for fps in [15.0, 30.0, 60.0, 144.0, 240.0] {
        // No big floor here: only a 0.1 m slab at z in -0.1..0.
        let slab = boxed([0.0, 0.0, -0.05], [5.0, 5.0, 0.05]);
        let env = Environment {
            spawn: Some((DVec3::new(0.0, 0.0, 400.0), 0.0)),
            ..Environment::default()
        };
        let mut w = World::new(Arc::new(Scene::new(vec![slab], env).unwrap()));
        w.set_velocity(Vec3::new(0.0, 0.0, -50.0));
        let mut max_v: f32 = 0.0;
        let mut landed = None;
        for _ in 0..(12.0 * fps) as usize {
            for e in w.update(&Input::default(), 1.0 / fps) {
                if let Event::Land { speed } = e {
                    landed = Some(speed);
                }
            }
            max_v = max_v.max(-w.player().velocity.z);
        }
        let p = w.player().position;
        assert!(
            max_v <= 50.0 + 1e-3,
            "faster than terminal velocity: {max_v}"
        );
        assert!(p.z >= 0.0 && p.z < 0.1, "{fps} FPS: ended at {p}");
        assert!(w.player().on_ground);
        assert!(landed.unwrap() > 49.0, "{landed:?}");
        assert!(w.max_penetration() < 0.01, "{}", w.max_penetration());
    }
}

#[test]
fn sprinting_at_terminal_speed_never_passes_a_thin_wall() {
    for fps in [15.0, 240.0] {
        // 0.1 m wall with its face at y = 5.
        let mut w = World::new(level(
            vec![boxed([0.0, 5.05, 2.0], [5.0, 0.05, 2.0])],
            vec![],
        ));
        w.teleport(Vec3::new(0.0, 0.0, 1.0), 0.0);
        w.set_velocity(Vec3::new(0.0, 50.0, 0.0));
        run(&mut w, &forward(true), 2.0, fps);
        let p = w.player().position;
        assert!(p.y < 5.0 - 0.29, "{fps} FPS: passed the wall: {p}");
        assert!(clearance(&w) >= 0.0);
    }
}

#[test]
fn jump_height_is_as_specified() {
    let mut w = World::new(level(vec![], vec![]));
    run(&mut w, &Input::default(), 1.0, 120.0);
    let z0 = w.player().position.z;
    let jump = Input {
        jump: true,
        ..Input::default()
    };
    let mut events = w.update(&jump, TICK_DT);
    let mut top = z0;
    for _ in 0..240 {
        events.extend(w.update(&Input::default(), TICK_DT));
        top = top.max(w.player().position.z);
    }
    let h = w.tuning().jump_height;
    assert!(
        ((top - z0) - h).abs() <= 0.05 * h,
        "jumped {} m, expected {h}",
        top - z0
    );
    assert!(events.contains(&Event::Jump));
    assert!(events.iter().any(|e| matches!(e, Event::Land { .. })));
    assert!(w.player().on_ground);
}

#[test]
fn standing_still_does_not_jitter() {
    let mut w = World::new(level(vec![], vec![]));
    run(&mut w, &Input::default(), 1.0, 60.0);
    let p = w.player().position;
    let mut events = Vec::new();
    for _ in 0..240 {
        events.extend(w.update(&Input::default(), 1.0 / 120.0));
        assert_eq!(w.player().position, p);
    }
    assert!(events.is_empty(), "{events:?}");
}

#[test]
fn same_end_state_at_15_and_240_fps() {
    let scene = level(
        vec![
            boxed([3.0, 6.0, 1.0], [1.0, 1.0, 1.0]),
            boxed([0.0, 12.0, 0.15], [4.0, 2.0, 0.15]),
        ],
        vec![],
    );
    let script = |t: f64| Input {
        move_axis: Vec2::new(if t < 1.5 { 0.3 } else { -0.2 }, 1.0),
        sprint: t > 0.5,
        jump: (1.0..1.1).contains(&t),
        ..Input::default()
    };
    let mut ends = Vec::new();
    for fps in [15.0, 240.0] {
        let mut w = World::new(scene.clone());
        let frames = (4.0 * fps) as usize;
        for i in 0..frames {
            // Inputs change only at multiples of 1/15 s, so both runs see the same ticks.
            let t = (i as f64 / fps * 15.0).floor() / 15.0;
            w.update(&script(t), 1.0 / fps);
        }
        ends.push((w.player().position, w.ticks()));
    }
    let (a, b) = (ends[0], ends[1]);
    assert!(a.1.abs_diff(b.1) <= 1, "ticks {} vs {}", a.1, b.1);
    assert!(a.0.distance(b.0) < 0.02, "{} vs {}", a.0, b.0);
    assert!(a.0.y > 5.0, "should have moved: {}", a.0);
}

#[test]
fn pickups_are_collected_and_complete_the_level() {
    let pickups = vec![DVec3::new(0.0, 4.0, 1.0), DVec3::new(0.0, 8.0, 1.0)];
    let mut w = World::new(level(vec![], pickups));
    assert_eq!(w.render_scene().objects().len(), 1 + 2 * 2);
    let events = run(&mut w, &forward(false), 3.0, 60.0);
    assert_eq!(events.iter().filter(|e| **e == Event::Pickup).count(), 2);
    assert!(events.contains(&Event::LevelComplete));
    assert!(w.is_complete());
    assert_eq!((w.pickups_collected(), w.pickups_total()), (2, 2));
    assert_eq!(w.render_scene().objects().len(), 1);
    let t = w.elapsed();
    run(&mut w, &forward(false), 1.0, 60.0);
    assert_eq!(w.elapsed(), t, "the timer stops at completion");
}

#[test]
fn footsteps_follow_the_distance_walked() {
    let mut w = World::new(level(vec![], vec![]));
    let events = run(&mut w, &forward(false), 4.0, 60.0);
    let steps = events.iter().filter(|e| **e == Event::Footstep).count();
    let walked = w.player().position.y;
    let expect = (walked / w.tuning().stride) as usize;
    assert!(steps.abs_diff(expect) <= 1, "{steps} steps over {walked} m");
}

#[test]
fn falling_off_the_level_respawns() {
    let mut w = World::new(level(vec![], vec![]));
    w.teleport(Vec3::new(60.0, 0.0, 1.0), 0.0);
    let events = run(&mut w, &Input::default(), 6.0, 60.0);
    assert!(events.contains(&Event::Respawn));
    assert!(
        w.player().position.length() < 0.1,
        "{}",
        w.player().position
    );
}

#[test]
fn crouching_lowers_the_eye_and_needs_head_room_to_stand() {
    // A 1.4 m high tunnel roof over y in 3..8.
    let mut w = World::new(level(vec![boxed([0.0, 5.5, 1.9], [3.0, 2.5, 0.5])], vec![]));
    let crouch = Input {
        move_axis: Vec2::new(0.0, 1.0),
        crouch: true,
        ..Input::default()
    };
    run(&mut w, &crouch, 2.0, 60.0);
    assert!(
        w.player().position.y > 3.5,
        "crouch-walks under: {}",
        w.player().position
    );
    assert!(w.camera(60.0).position.z < 1.1);
    run(&mut w, &Input::default(), 0.5, 60.0);
    assert!(w.player().crouched, "no head room: stays crouched");
    assert!(clearance(&w) >= 0.0);
}

#[test]
fn hot_reload_keeps_the_position_unless_inside() {
    let mut w = World::new(level(vec![], vec![]));
    run(&mut w, &forward(false), 1.0, 60.0);
    let p = w.player().position;
    w.set_scene(level(
        vec![boxed([20.0, 0.0, 1.0], [1.0, 1.0, 1.0])],
        vec![],
    ));
    assert_eq!(w.player().position, p);
    // A new box right where the player stands: moved to free floor.
    w.set_scene(level(
        vec![boxed([p.x as f64, p.y as f64, 1.0], [1.0, 1.0, 1.0])],
        vec![],
    ));
    run(&mut w, &Input::default(), 0.5, 60.0);
    assert!(clearance(&w) >= 0.0);
    // Free floor is searched on rings 1 m apart around the player: the first ring lies inside the
    // 1 m half-wide box or on its edge (closer than the 0.3 m radius), the second is clear. So the
    // player lands outside the box (1.3 m at least) and no farther than the second ring, on the floor.
    let q = w.player().position;
    let moved = (q - p).truncate().length();
    assert!(
        moved > 1.3 && moved <= 2.0 + 1e-3,
        "moved {moved} m: {p} -> {q}"
    );
    assert!((q.z - p.z).abs() < 1e-3, "{p} -> {q}");
}

#[test]
fn camera_follows_the_eye() {
    let mut w = World::new(level(vec![], vec![]));
    run(&mut w, &Input::default(), 0.5, 60.0);
    let look = Input {
        look_delta: Vec2::new(90.0, 10.0),
        ..Input::default()
    };
    w.update(&look, 1.0 / 60.0);
    let c = w.camera(70.0);
    assert!((c.position.z - 1.63).abs() < 0.01, "{}", c.position);
    // Turned right from +Y: looking along +X, a little up.
    assert!(c.forward.x > 0.9 && c.forward.z > 0.1, "{}", c.forward);
    assert_eq!(c.hfov_deg, 70.0);
}

// ---- procedural levels ------------------------------------------------------------------------------

#[test]
fn procgen_is_deterministic() {
    let a = procgen::generate(7).unwrap();
    let b = procgen::generate(7).unwrap();
    assert_eq!(a.objects().len(), b.objects().len());
    for (x, y) in a.objects().iter().zip(b.objects()) {
        assert_eq!(x.bounds, y.bounds);
        assert_eq!(x.material, y.material);
        assert_eq!(format!("{:?}", x.shape), format!("{:?}", y.shape));
    }
    assert_eq!(a.env.pickups, b.env.pickups);
    assert_eq!(a.env.spawn, b.env.spawn);
    let c = procgen::generate(8).unwrap();
    assert_ne!(a.env.pickups, c.env.pickups, "different seeds differ");
}

#[test]
fn generated_levels_are_valid_for_many_seeds() {
    for seed in 0..30 {
        let s = procgen::generate(seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(
            s.objects().len() >= 300,
            "seed {seed}: {} objects",
            s.objects().len()
        );
        assert!(s.env.pickups.len() >= 8);
        assert!(s.env.paths.contains_key("flythrough"));
        procgen::validate(&s).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    }
}

/// The shipped levels with pickups are playable: the spawn is clear and on the floor, and every
/// pickup can be reached on foot (the grotto's last one up its spiral stair, on the ledge).
#[test]
fn shipped_levels_are_playable() {
    for file in ["colonnade.rhai", "city_block.rhai", "grotto.rhai"] {
        let path = format!("{}/../levels/{file}", env!("CARGO_MANIFEST_DIR"));
        let s = engine::script::load_file(std::path::Path::new(&path))
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(!s.env.pickups.is_empty(), "{file} has no pickups");
        procgen::validate(&s).unwrap_or_else(|e| panic!("{file}: {e}"));
    }
    // Without its stair the grotto's ledge, and its pickup, are out of reach.
    let path = format!("{}/../levels/grotto.rhai", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).unwrap();
    let stair = "add(union_all(treads)";
    assert!(src.contains(stair));
    let s = engine::script::load_str(&src.replace(stair, "(union_all(treads)"), &path).unwrap();
    let e = procgen::validate(&s).unwrap_err();
    assert!(e.contains("cannot be reached"), "{e}");
}

#[test]
fn flythrough_stays_clear_of_walls() {
    let s = procgen::generate(procgen::DEFAULT_SEED).unwrap();
    let c = engine::query::Collider::new(&s);
    let path = &s.env.paths["flythrough"];
    for i in 0..=400 {
        let cam = path.sample(i as f64 / 400.0, 60.0).unwrap();
        let d = c.distance(cam.position.as_vec3());
        assert!(
            d > 0.25,
            "at {i}/400 the camera is {d} m from a surface ({})",
            cam.position
        );
    }
    assert!(c.distance(s.env.camera.position.as_vec3()) > 0.3);
}

// ---- headless play ----------------------------------------------------------------------------------

#[test]
fn headless_random_play_stays_out_of_geometry() {
    for (level, seed) in [
        (None, 1),
        (None, 2),
        (Some("proc:5".to_string()), 3),
        (
            Some(format!(
                "{}/../levels/colonnade.rhai",
                env!("CARGO_MANIFEST_DIR")
            )),
            4,
        ),
        (
            Some(format!(
                "{}/../levels/city_block.rhai",
                env!("CARGO_MANIFEST_DIR")
            )),
            5,
        ),
        (
            Some(format!(
                "{}/../levels/grotto.rhai",
                env!("CARGO_MANIFEST_DIR")
            )),
            6,
        ),
    ] {
        let cfg = HeadlessConfig {
            ticks: 120 * 60,
            random_input_seed: seed,
            report: std::env::temp_dir().join("unused.json"),
            level,
            record_path: None,
        };
        let r = simulate(&cfg).unwrap();
        assert_eq!(r.ticks, cfg.ticks);
        assert!(r.max_penetration_m < 0.05, "{r:?}");
        // The procedural levels are closed; the script levels have open edges one may walk off.
        if r.level.starts_with("proc:") {
            assert!(!r.fell_out, "{r:?}");
        }
        assert!(r.jumps > 10 && r.footsteps > 10, "{r:?}");
    }
}

#[test]
fn headless_writes_the_report() {
    let path = std::env::temp_dir().join(format!("sim-report-{}.json", std::process::id()));
    let cfg = HeadlessConfig {
        ticks: 600,
        random_input_seed: 9,
        report: path.clone(),
        level: None,
        record_path: None,
    };
    game::headless::run(&cfg).unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for key in [
        "ticks",
        "max_penetration_m",
        "fell_out",
        "pickups_collected",
        "final_position",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["ticks"], 600);
    let _ = std::fs::remove_file(path);
}
