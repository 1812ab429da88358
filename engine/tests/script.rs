//! Level scripts: every error case reports a clear message at the right `file:line:col`, the sandbox
//! stops runaway scripts with the error of the limit they broke, and the shipped levels load with sensible cameras and paths.

use engine::script::{load_file, load_str, load_str_with, Limits, ScriptError};
use engine::shape::Node;
use engine::{tape, Scene};
use glam::{DVec3, Vec3};
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn ok(src: &str) -> Scene {
    load_str(src, "t.rhai").unwrap_or_else(|e| panic!("script should load: {e}"))
}

fn err(src: &str) -> ScriptError {
    load_str(src, "t.rhai").expect_err("script should fail")
}

/// Asserts the error is at `line:col` and its message contains `text`.
fn assert_err(e: &ScriptError, line: usize, col: usize, text: &str) {
    assert_eq!(e.file, "t.rhai", "{e}");
    assert_eq!((e.line, e.col), (line, col), "wrong position: {e}");
    assert!(e.message.contains(text), "expected {text:?} in: {e}");
}

fn level(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../levels")
        .join(name)
}

/// Smallest distance from `p` to any object of `scene`.
fn scene_distance(scene: &Scene, p: DVec3) -> f32 {
    scene
        .objects()
        .iter()
        .map(|o| {
            tape::compile(&o.shape, DVec3::ZERO)
                .unwrap()
                .eval(p.as_vec3())
        })
        .fold(f32::INFINITY, f32::min)
}

// ---- errors -----------------------------------------------------------------------------------------

#[test]
fn display_is_file_line_col_message() {
    let e = ScriptError {
        file: "a.rhai".into(),
        line: 0,
        col: 0,
        message: "boom".into(),
    };
    assert_eq!(e.to_string(), "a.rhai:0:0: boom");
}

#[test]
fn syntax_error_has_position() {
    let e = err("let a = 1;\nlet b = ;\n");
    assert_err(&e, 2, 9, "syntax error");
}

#[test]
fn unknown_function_is_readable() {
    let e = err("let a = 1;\n  let s = spheer(1);\n");
    assert_err(
        &e,
        2,
        11,
        "unknown function or wrong argument types: spheer(int)",
    );
}

#[test]
fn wrong_argument_count_shows_usage() {
    let e = err("add(box(1, 2));");
    assert_err(&e, 1, 5, "box(int, int)");
    assert!(e.message.contains("use box(hx, hy, hz)"), "{e}");
}

/// The shape operators and profiles tell how they are called when called wrongly.
#[test]
fn wrong_argument_count_of_an_operator_shows_usage() {
    for (src, call, usage) in [
        (
            "add(sphere(1).twist(1, 2));",
            "twist(Shape, int, int)",
            "use shape.twist(deg_per_unit)",
        ),
        (
            "add(smooth_union_all([sphere(1)]));",
            "smooth_union_all(array)",
            "use smooth_union_all([shapes], k)",
        ),
        (
            "add(circle(1).extrude());",
            "extrude(Profile)",
            "use profile.extrude(h)",
        ),
        (
            "add(sphere(1).displace_noise(1, 2));",
            "displace_noise(Shape, int, int)",
            "use shape.displace_noise(amplitude, scale, seed)",
        ),
    ] {
        let e = err(src);
        assert!(e.message.contains(call), "{src}: {e}");
        assert!(e.message.contains(usage), "{src}: {e}");
    }
}

/// The limits table of `levels/README.md` states the values the code enforces: every default
/// of [`Limits`] and both nesting limits, each row naming its constant.
#[test]
fn readme_limits_table_matches_the_code() {
    let readme = std::fs::read_to_string(level("README.md")).unwrap();
    let rows: Vec<(String, f64)> = readme
        .lines()
        .skip_while(|l| !l.starts_with("| limit | default |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let name = cells[1]
                .split('`')
                .nth(1)
                .unwrap_or_else(|| panic!("no name in {l}"));
            let digits: String = cells[2].chars().filter(|c| c.is_ascii_digit()).collect();
            (
                name.to_string(),
                digits.parse().unwrap_or_else(|_| panic!("no value in {l}")),
            )
        })
        .collect();
    let d = Limits::default();
    let want: Vec<(&str, f64)> = vec![
        ("max_operations", d.max_operations as f64),
        ("max_seconds", d.max_seconds as f64),
        ("max_call_depth", d.max_call_depth as f64),
        ("max_string", d.max_string as f64),
        ("max_array", d.max_array as f64),
        ("max_nodes", d.max_nodes as f64),
        ("max_objects", d.max_objects as f64),
        ("engine::tape::MAX_DEPTH", tape::MAX_DEPTH as f64),
        (
            "engine::script::MAX_SHAPE_DEPTH",
            engine::script::MAX_SHAPE_DEPTH as f64,
        ),
    ];
    assert_eq!(rows.len(), want.len(), "{rows:?}");
    for (name, value) in want {
        let row = rows.iter().find(|r| r.0 == name);
        assert_eq!(
            row.map(|r| r.1),
            Some(value),
            "README limit {name}: {rows:?}"
        );
    }
}

#[test]
fn wrong_argument_type_names_the_argument() {
    let e = err("let s = sphere(1);\nadd(box(\"a\", 1, 1));");
    assert_err(&e, 2, 5, "box: half-size x must be a number, got string");
    let e = err("let s = sphere(1) | 3;");
    assert_err(&e, 1, 19, "operator | cannot be applied to (Shape, int)");
    let e = err("add(5);");
    assert_err(&e, 1, 1, "add: argument must be a Shape, got int");
}

#[test]
fn nan_and_negative_sizes_are_rejected() {
    let e = err("let r = sqrt(-1.0);\nlet s = sphere(r);");
    assert_err(&e, 2, 9, "sphere radius must be a finite number");
    let e = err("let s = box(1, -2, 1);");
    assert_err(&e, 1, 9, "must be positive, got -2");
    let e = err("let s = sphere(1).scale(0);");
    assert_err(&e, 1, 19, "scale must be positive");
    let e = err("let s = sphere(1).color(2, 0, 0);");
    assert_err(&e, 1, 19, "color: red must be between 0 and 1");
}

#[test]
fn errors_inside_functions_point_at_the_failing_call() {
    let e = err("fn pillar(h) {\n    box(1, 1, h)\n}\nadd(pillar(-1));");
    assert_err(&e, 2, 5, "box half-size.z must be positive");
    assert!(e.message.contains("in function pillar"), "{e}");
}

/// Which limit stops an endless loop is the test: the operation limit (here 100 000 operations,
/// about a millisecond of script), with a clock limit a minute away, so a loop the operation limit
/// missed ends with the clock's error instead and fails here.
#[test]
fn an_endless_loop_is_stopped_by_the_operation_limit() {
    let limits = Limits {
        max_operations: 100_000,
        max_seconds: 60.0,
        ..Limits::default()
    };
    let e = load_str_with("let x = 0;\nloop { x += 1; }", "t.rhai", &limits).unwrap_err();
    assert_eq!(e.line, 2, "{e}");
    assert!(
        e.message
            .contains("script ran too long: more than 100000 operations"),
        "{e}"
    );
}

/// With no operation limit, the clock limit (0.2 s) stops the loop: its error, and not before the
/// limit. The upper bound, 3 s, is 15 times the limit: it names the clock limit's promptness (the
/// clock is read every 256 operations), not the machine's speed.
#[test]
fn wall_clock_guard_stops_slow_scripts() {
    let limits = Limits {
        max_operations: u64::MAX,
        max_seconds: 0.2,
        ..Limits::default()
    };
    let t = Instant::now();
    let e = load_str_with("while true { let s = sphere(1); }", "t.rhai", &limits).unwrap_err();
    let took = t.elapsed();
    assert_eq!(e.line, 1, "{e}");
    assert!(e.message.contains("ran for more than 0.2 s"), "{e}");
    assert!(
        took >= Duration::from_secs_f32(0.2),
        "stopped early: {took:?}"
    );
    assert!(took < Duration::from_secs(3), "took {took:?}");
}

/// Rhai hands back a stack overflow as it is, not wrapped in the chain of calls that led to it, at
/// the outermost call's position (line 4), not at the recursive call (line 2).
#[test]
fn deep_recursion_is_an_error() {
    let e = err("fn f(n) {\n    f(n + 1)\n}\nf(0);");
    assert_err(&e, 4, 1, "nested too deeply (at most 64 levels");
}

#[test]
fn huge_string_is_an_error() {
    let e = err("let s = \"ab\";\nloop { s += s; }");
    assert_eq!(e.line, 2, "{e}");
    assert!(
        e.message
            .contains("string too long (at most 100000 characters)"),
        "{e}"
    );
}

#[test]
fn huge_array_is_an_error() {
    let e = err("let a = [1];\nloop { a += a; }");
    assert_eq!(e.line, 2, "{e}");
    assert!(
        e.message.contains("array too large (at most 100000 items)"),
        "{e}"
    );
}

/// The object limit fires at the call that adds object 20 001 (its position is in the error), not
/// after the loop: a script that ran through all million would end in another error or none.
#[test]
fn a_million_objects_stop_at_the_object_limit() {
    let e = err("for i in 0..1000000 {\n    add(sphere(1).at(i % 1000, i / 1000, 0));\n}");
    assert_err(&e, 2, 5, "too many objects in the scene (at most 20000)");
}

#[test]
fn object_limit_is_configurable() {
    let limits = Limits {
        max_objects: 3,
        ..Limits::default()
    };
    let src = "for i in 0..3 { add(sphere(1).at(i * 3, 0, 0)); }";
    assert_eq!(
        load_str_with(src, "t.rhai", &limits)
            .unwrap()
            .objects()
            .len(),
        3
    );
    let e = load_str_with("add(union_all([sphere(1), box(1,1,1).at(3,0,0), sphere(2).at(9,0,0), sphere(1).at(0,9,0)]));", "t.rhai", &limits)
        .unwrap_err();
    assert!(e.message.contains("too many objects"), "{e}");
}

/// A shape that doubles itself 64 times stops at the node limit, in the loop (at the doubling that
/// passes it), rather than building 2^64 nodes.
#[test]
fn self_doubling_shape_hits_the_node_limit() {
    let e = err("let s = sphere(1);\nfor i in 0..64 {\n    s = s - s.at(0.5, 0, 0);\n}");
    assert_err(&e, 3, 11, "too many nodes");
    let e = err("let s = sphere(1);\nfor i in 0..64 {\n    s = s | s.at(1, 0, 0);\n}");
    assert_err(&e, 3, 11, "too many nodes");
}

#[test]
fn deeply_nested_shape_is_an_error() {
    let e = err("let s = sphere(1);\nfor i in 0..100000 {\n    s = s.rotate_z(1);\n}");
    assert_err(&e, 3, 11, "nested too deeply");
}

/// Deep (but accepted) shapes compile, bound, evaluate and drop on a small thread stack: render threads
/// do not get the script thread's large stack. (The evaluator has its own, lower, depth limit than
/// `MAX_SHAPE_DEPTH`, checked by `add`; these chains stay below both.)
#[test]
fn deepest_allowed_shapes_are_safe_on_a_small_stack() {
    let chains = [
        "let s = sphere(1);\nfor i in 0..90 { s = s.rotate_z(1).scale_xyz(1, 1, 1.0001); }\nadd(s);",
        "let s = box(50, 1, 1);\nfor i in 0..180 { s = s - sphere(0.2).at(i * 0.5 - 45.0, 0, 1); }\nadd(s);",
        "let s = sphere(1);\nfor i in 0..180 { s = smooth_union(sphere(0.5).at(i * 0.1, 0, 0), s, 0.1); }\nadd(s);",
    ];
    for src in chains {
        let scene = ok(src);
        assert_eq!(scene.objects().len(), 1);
        let small = std::thread::Builder::new().stack_size(1 << 20);
        let d = small
            .spawn(move || {
                let o = &scene.objects()[0];
                let t = tape::compile(&o.shape, DVec3::ZERO).unwrap();
                let d = t.eval(Vec3::new(0.0, 0.0, 30.0));
                let b = engine::bounds::shape_bounds(&o.shape);
                assert!(!b.is_empty());
                drop(scene);
                d
            })
            .unwrap()
            .join()
            .unwrap();
        assert!(d.is_finite() && d > 0.0, "{d}");
    }
}

#[test]
fn sandbox_has_no_import_or_eval() {
    let e = err("import \"std\" as s;");
    assert_eq!((e.line, e.col), (1, 1), "{e}");
    assert!(e.message.contains("import"), "{e}");
    let e = err("let x = eval(\"1\");");
    assert_eq!(e.line, 1, "{e}");
    assert!(e.message.contains("eval"), "{e}");
}

#[test]
fn unknown_variable_is_reported_at_compile_time() {
    let e = err("let a = 1;\nadd(sphere(radius));");
    assert_err(&e, 2, 12, "radius");
}

#[test]
fn invalid_camera_is_reported_at_the_call() {
    let e = err("add(sphere(1));\ncamera(#{ pos: [0, 0, 10], look_at: [0, 0, 0] });");
    assert_err(&e, 2, 1, "parallel to its up vector");
    let e = err("camera(#{ pos: [0, -5, 0], look_at: [0, 0, 0], fov: 200 });");
    assert_err(&e, 1, 1, "field of view");
    let e = err("camera(#{ pos: [0, -5, 0], target: [0, 0, 0] });");
    assert_err(&e, 1, 1, "unknown key 'target'");
}

#[test]
fn load_file_reports_io_errors_at_line_zero() {
    let e = load_file(&level("no_such_level.rhai")).unwrap_err();
    assert_eq!((e.line, e.col), (0, 0));
    assert!(e.message.contains("cannot read"), "{e}");
    assert!(e.to_string().contains("no_such_level.rhai:0:0: "), "{e}");
}

#[test]
fn bad_path_and_quality_values_are_rejected() {
    let e = err("path(\"p\", [#{ pos: [0, 0, 0] }]);");
    assert_err(&e, 1, 1, "keyframe 0: missing 'look_at");
    let e = err("quality(#{ max_steps: -3 });");
    assert_err(&e, 1, 1, "quality: max_steps must be between 1 and 100000");
    let e = err("quality(#{ steps: 3 });");
    assert_err(&e, 1, 1, "unknown key 'steps'");
}

// ---- language ---------------------------------------------------------------------------------------

#[test]
fn operators_build_csg() {
    let s = ok("add(sphere(1) | box(1, 1, 1).at(5, 0, 0));");
    assert_eq!(s.objects().len(), 2, "a union splits into objects");
    let s = ok("add(sphere(1) & box(1, 1, 1).at(0.5, 0, 0));");
    assert_eq!(s.objects().len(), 1);
    assert!(matches!(s.objects()[0].shape.node(), Node::Intersect(..)));
    let s = ok("add(sphere(1) - box(1, 1, 1).at(0.5, 0, 0));");
    assert!(matches!(s.objects()[0].shape.node(), Node::Subtract(..)));
    let s = ok("add(smooth_union(sphere(1), sphere(1).at(1, 0, 0), 0.3));");
    assert!(matches!(s.objects()[0].shape.node(), Node::SmoothUnion(..)));
}

#[test]
fn ints_and_floats_are_both_numbers() {
    let a = ok("add(box(1, 2.5, 3).at(1, 2.0, 3));");
    let b = ok("add(box(1.0, 2.5, 3.0).at(1.0, 2, 3.0));");
    let (ba, bb) = (a.objects()[0].bounds, b.objects()[0].bounds);
    assert_eq!(ba, bb);
    assert_eq!(ba.lo, DVec3::new(0.0, -0.5, 0.0));
    assert_eq!(ba.hi, DVec3::new(2.0, 4.5, 6.0));
    let c = ok("add(sphere(2).repeat(5, 5.0, 1, 3, 2.0, 1));");
    assert!(matches!(
        c.objects()[0].shape.node(),
        Node::Repeat {
            count: [3, 2, 1],
            ..
        }
    ));
}

#[test]
fn methods_are_also_functions() {
    let a = ok("add(at(sphere(1), 3, 0, 0));");
    let b = ok("add(sphere(1).translate(3, 0, 0));");
    assert_eq!(a.objects()[0].bounds, b.objects()[0].bounds);
    assert!(a.objects()[0]
        .bounds
        .center()
        .abs_diff_eq(DVec3::new(3.0, 0.0, 0.0), 1e-9));
}

#[test]
fn materials_are_applied() {
    let s = ok("add(sphere(1).color(1, 0, 0));\nadd(sphere(1).at(5, 0, 0).glow(0, 1, 0));\nadd(sphere(1).at(9, 0, 0).color_hex(\"#ff8000\"));");
    let m: Vec<_> = s.objects().iter().map(|o| o.material).collect();
    assert_eq!((m[0].color, m[0].emissive), (Vec3::new(1.0, 0.0, 0.0), 0.0));
    assert_eq!((m[1].color, m[1].emissive), (Vec3::new(0.0, 1.0, 0.0), 1.0));
    assert!(m[2]
        .color
        .abs_diff_eq(Vec3::new(1.0, 128.0 / 255.0, 0.0), 1e-6));
}

#[test]
fn environment_functions_set_the_scene() {
    let s = ok(r#"
        add(sphere(1));
        camera(#{ pos: [0, -10, 2], yaw: 90, pitch: -10, fov: 75 });
        sun(0, 0, 2);
        ambient(0.3);
        diffuse(0.7);
        background(0.5, 0.25, 0);
        fog(1, 1, 1, 0.01);
        quality(#{ max_distance: 50, eps_min: 0.01, max_steps: 64, eps_scale: 2 });
    "#);
    let env = &s.env;
    assert_eq!(env.camera.hfov_deg, 75.0);
    assert!(
        env.camera.forward.x < -0.9,
        "yaw 90 looks along -X: {}",
        env.camera.forward
    );
    assert_eq!(env.lighting.sun, Vec3::Z);
    assert_eq!((env.lighting.ambient, env.lighting.diffuse), (0.3, 0.7));
    assert_eq!(env.background, Vec3::new(0.5, 0.25, 0.0));
    assert_eq!(env.fog.map(|f| f.density), Some(0.01));
    let q = env.quality;
    assert_eq!(
        (q.max_distance, q.eps_min, q.max_steps, q.eps_scale),
        (50.0, 0.01, 64, 2.0)
    );
}

#[test]
fn scripts_can_use_loops_functions_and_math() {
    let s = ok(r#"
        fn post(x) { cylinder(0.2, 2).at(x, 0, 2) }
        let parts = [];
        for i in 0..5 { parts.push(post(i * 2)); }
        add(union_all(parts));
        add(sphere(1).at(0, 0, 10.0 * sin(PI() / 2.0)));
    "#);
    assert_eq!(s.objects().len(), 6);
    assert!((s.objects()[5].bounds.center().z - 10.0).abs() < 1e-4);
}

// ---- levels -----------------------------------------------------------------------------------------

#[test]
fn seed_demo_matches_the_reference_scene() {
    let s = load_file(&level("seed_demo.rhai")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.objects().len(), 1);
    let o = &s.objects()[0];
    assert_eq!(
        (o.bounds.lo, o.bounds.hi),
        (DVec3::splat(-40.0), DVec3::splat(40.0))
    );
    assert_eq!(o.material.color, Vec3::new(1.0, 0.0, 0.0));
    let Node::Subtract(a, b) = o.shape.node() else {
        panic!("expected box minus cylinders, got {:?}", o.shape.node())
    };
    assert!(matches!(a.node(), Node::Box { half } if *half == Vec3::splat(40.0)));
    assert!(matches!(b.node(), Node::Union(c) if c.len() == 3));
    let env = &s.env;
    assert_eq!(env.camera.position, DVec3::new(0.0, -200.0, 0.0));
    assert_eq!(env.camera.forward, Vec3::Y);
    assert_eq!(env.camera.hfov_deg, 60.0);
    assert_eq!(env.lighting.sun, Vec3::new(-1.0, -1.3, 1.0).normalize());
    assert_eq!((env.lighting.ambient, env.lighting.diffuse), (0.2, 1.0));
    assert_eq!(env.background, Vec3::splat(25.0 / 255.0));
    let q = env.quality;
    assert_eq!(
        (q.eps_scale, q.eps_min, q.max_steps, q.max_distance),
        (1.0, 0.001, 100, 400.0)
    );
    let orbit = &env.paths["orbit"];
    assert!(orbit.keys.len() >= 8);
    for k in &orbit.keys {
        assert!(
            (k.position.length() - 200.0).abs() < 1e-3,
            "{:?}",
            k.position
        );
        assert_eq!(k.target, DVec3::ZERO);
    }
}

#[test]
fn all_levels_load_with_their_paths() {
    for (file, path) in [
        ("seed_demo.rhai", "orbit"),
        ("colonnade.rhai", "walk"),
        ("city_block.rhai", "flyover"),
        ("grotto.rhai", "tour"),
    ] {
        let s = load_file(&level(file)).unwrap_or_else(|e| panic!("{e}"));
        assert!(!s.objects().is_empty(), "{file}");
        assert!(s.env.paths[path].keys.len() >= 4, "{file}: path {path}");
        s.env.camera.validate().unwrap();
    }
}

#[test]
fn level_cameras_and_paths_stay_outside_solids() {
    for file in [
        "seed_demo.rhai",
        "colonnade.rhai",
        "city_block.rhai",
        "grotto.rhai",
    ] {
        let s = load_file(&level(file)).unwrap_or_else(|e| panic!("{e}"));
        let d = scene_distance(&s, s.env.camera.position);
        assert!(d > 0.3, "{file}: main camera is {d} from a surface");
        for (name, path) in &s.env.paths {
            for i in 0..=100 {
                let cam = path.sample(i as f64 / 100.0, 60.0).unwrap();
                let d = scene_distance(&s, cam.position);
                assert!(
                    d > 0.3,
                    "{file}: path {name} at {i}% is {d} from a surface ({})",
                    cam.position
                );
                cam.validate().unwrap();
            }
        }
    }
}
