//! The player in a world that moves and is carved: riding a lift and a shuttle, being pushed by a
//! sliding door (never ending a tick inside it), digging through a wall with the carving tool and
//! walking through the hole, refusals, and headless runs with movers and carving that repeat
//! exactly.

use engine::motion::Motion;
use engine::{Environment, Material, Scene, Shape};
use game::headless::{simulate, HeadlessConfig};
use game::sim::tool::Mode;
use game::sim::{Event, Input, World};
use glam::{DVec3, Vec2, Vec3};
use std::sync::Arc;

fn boxed(c: [f64; 3], h: [f32; 3]) -> Shape {
    Shape::cuboid(Vec3::from(h))
        .unwrap()
        .translate(DVec3::from(c))
        .unwrap()
}

/// A 100 m floor 2 m thick with top at z = 0 (the carving tool keeps the level's bottom) plus
/// `extra`, and `movers`; spawn at the origin looking +Y.
fn level(extra: Vec<Shape>, movers: Vec<(Shape, Motion)>) -> Arc<Scene> {
    let mut shapes = vec![boxed([0.0, 0.0, -1.0], [50.0, 50.0, 1.0])];
    shapes.extend(extra);
    let env = Environment {
        spawn: Some((DVec3::ZERO, 0.0)),
        ..Environment::default()
    };
    let mut scene = Scene::new(shapes, env).unwrap();
    for (s, m) in movers {
        scene.add_mover(&s, Some(Material::default()), m).unwrap();
    }
    Arc::new(scene)
}

/// Step `frames` frames of 1/60 s with `input`, checking after each that the capsule is clear of
/// every surface, moving ones included; returns the events.
fn run_clear(w: &mut World, input: &Input, frames: usize) -> Vec<Event> {
    let mut events = Vec::new();
    for i in 0..frames {
        events.extend(w.update(input, 1.0 / 60.0));
        let gap = w.player().clearance(w.collider(), w.tuning()).0;
        assert!(
            gap > -0.02,
            "frame {i}: {gap} m inside at {}",
            w.player().position
        );
    }
    events
}

#[test]
fn a_lift_carries_the_player_up() {
    let lift = Motion {
        keys: vec![DVec3::ZERO, DVec3::new(0.0, 0.0, 2.0)],
        period: 2.0,
        pause: 1.0,
        ..Motion::default()
    };
    let pad = boxed([0.0, 3.0, 0.1], [1.0, 1.0, 0.1]);
    let mut w = World::new(level(vec![], vec![(pad, lift)]));
    // Standing on the pad at time 0, which then rises for 2 s and holds 1 s at the top.
    w.teleport(Vec3::new(0.0, 3.0, 0.23), 0.0);
    let start = w.player().position.z;
    run_clear(&mut w, &Input::default(), 160);
    let top = w.player().position.z;
    assert!(
        (top - start - 2.0).abs() < 0.1,
        "rose from {start} to {top}"
    );
    assert!(w.player().on_ground);
    assert!(w.rides() > 200, "ticks riding: {}", w.rides());
}

#[test]
fn a_shuttle_carries_the_player_along() {
    let glide = Motion {
        keys: vec![DVec3::ZERO, DVec3::new(6.0, 0.0, 0.0)],
        period: 3.0,
        repeat: engine::motion::Repeat::Once,
        ..Motion::default()
    };
    let pad = boxed([0.0, 3.0, 0.1], [1.5, 1.5, 0.1]);
    let mut w = World::new(level(vec![], vec![(pad, glide)]));
    w.teleport(Vec3::new(0.0, 3.0, 0.23), 0.0);
    run_clear(&mut w, &Input::default(), 200);
    let p = w.player().position;
    assert!((p.x - 6.0).abs() < 0.15, "carried to {p}");
}

#[test]
fn a_sliding_door_pushes_the_player_out_of_its_way() {
    // A panel sliding along +X through where the player stands.
    let slide = Motion {
        keys: vec![DVec3::ZERO, DVec3::new(6.0, 0.0, 0.0)],
        period: 2.0,
        repeat: engine::motion::Repeat::Once,
        ..Motion::default()
    };
    let panel = boxed([-3.0, 2.0, 1.1], [0.5, 1.0, 1.1]);
    let mut w = World::new(level(vec![], vec![(panel, slide)]));
    w.teleport(Vec3::new(0.0, 2.0, 0.03), 0.0);
    run_clear(&mut w, &Input::default(), 150);
    assert!(w.pushes() > 10, "pushed on {} ticks", w.pushes());
    let p = w.player().position;
    assert!(
        p.x > 3.2 || (p.y - 2.0).abs() > 1.2,
        "out of the panel's way: {p}"
    );
    assert!(w.max_penetration() < 0.02, "{}", w.max_penetration());
}

#[test]
fn the_player_digs_through_a_wall_and_walks_through() {
    // A wall 0.3 m thick across the way, 3 m ahead.
    let wall = boxed([0.0, 3.15, 2.0], [8.0, 0.15, 2.0]);
    let mut w = World::new(level(vec![wall], vec![]));
    run_clear(&mut w, &Input::default(), 10);
    let walk = Input {
        move_axis: Vec2::new(0.0, 1.0),
        ..Input::default()
    };
    run_clear(&mut w, &walk, 120);
    assert!(w.player().position.y < 3.0, "the wall stops the player");
    // Two steps back, 2 m from the wall.
    w.teleport(Vec3::new(0.0, 1.0, 0.03), 0.0);
    // Carve at head height, then lower down.
    let mut edits = 0;
    for pitch in [5.0, -25.0] {
        let look = Input {
            look_delta: Vec2::new(0.0, pitch - w.player().pitch),
            ..Input::default()
        };
        w.update(&look, 1.0 / 60.0);
        let fire = Input {
            tool: Some(Mode::Carve),
            ..Input::default()
        };
        let events = run_clear(&mut w, &fire, 1);
        // Let the tool's repeat time pass before the next shot.
        run_clear(&mut w, &Input::default(), 10);
        edits += events
            .iter()
            .filter(|e| matches!(e, Event::Edited { .. }))
            .count();
    }
    assert!(edits == 2 && w.carves() as usize == edits, "{edits} edits");
    assert!(w.scene().edits().len() == edits);
    run_clear(&mut w, &walk, 120);
    assert!(
        w.player().position.y > 3.6,
        "through the hole: {}",
        w.player().position
    );
    // The edits come back as script lines.
    assert_eq!(w.edit_snippet().matches("carve(").count(), edits);
}

#[test]
fn carving_never_opens_the_bottom_of_the_level() {
    let mut w = World::new(level(vec![], vec![]));
    run_clear(&mut w, &Input::default(), 10);
    // Looking straight down and digging: each carve goes deeper until the bottom is near.
    let down = Input {
        look_delta: Vec2::new(0.0, -89.0),
        ..Input::default()
    };
    w.update(&down, 1.0 / 60.0);
    let dig = Input {
        tool: Some(Mode::Carve),
        ..Input::default()
    };
    let events = run_clear(&mut w, &dig, 600);
    assert!(events.contains(&Event::EditRefused), "{events:?}");
    assert!(w.tool_message().unwrap().contains("bottom"));
    assert!(w.player().position.z > -2.0, "{}", w.player().position);
    assert!(w.carves() >= 1);
}

#[test]
fn adding_material_that_would_bury_the_player_is_refused() {
    let wall = boxed([0.0, 0.8, 2.0], [8.0, 0.15, 2.0]);
    let mut w = World::new(level(vec![wall], vec![]));
    run_clear(&mut w, &Input::default(), 10);
    let add = Input {
        tool: Some(Mode::Add),
        ..Input::default()
    };
    let events = run_clear(&mut w, &add, 2);
    assert!(events.contains(&Event::EditRefused), "{events:?}");
    assert!(w.tool_message().unwrap().contains("bury"));
    assert!(w.scene().edits().is_empty());
}

#[test]
fn headless_play_with_movers_and_carving_repeats_exactly() {
    let cfg = HeadlessConfig {
        ticks: 120 * 60,
        random_input_seed: 3,
        report: std::env::temp_dir().join("unused.json"),
        level: None,
        record_path: None,
    };
    let (a, b) = (simulate(&cfg).unwrap(), simulate(&cfg).unwrap());
    assert!(a.carves > 0, "{a:?}");
    assert!(a.max_penetration_m <= 0.02 && !a.fell_out, "{a:?}");
    // Everything but the wall-clock timing of the edits repeats.
    let strip = |mut r: game::headless::Report| {
        r.carve_median_ms = 0.0;
        r.carve_max_ms = 0.0;
        r
    };
    assert_eq!(strip(a), strip(b));
}
