//! Rendering invariants: the seed demo against the reference image made by the seed article's own
//! program, cone marching against per-pixel tracing, evaluation counts, thread-count independence, and
//! no NaN for cameras inside solids, on surfaces and looking along a plane.

use engine::{render, Camera, Frame, Method, RenderSettings, Scene, Stats};
use glam::{DVec3, Vec3};
use std::path::{Path, PathBuf};

#[path = "../../tests/src/prerequisite.rs"]
mod prerequisite;
mod scenes;
use scenes::psnr;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn level(name: &str) -> Scene {
    engine::script::load_file(&repo().join("levels").join(name)).expect("level loads")
}

fn draw(
    scene: &Scene,
    camera: &Camera,
    method: Method,
    w: u32,
    h: u32,
    threads: usize,
) -> (Frame, Stats) {
    let mut frame = Frame::new(w, h);
    let stats = draw_into(scene, camera, method, &mut frame, threads);
    (frame, stats)
}

/// Render into `frame` (which keeps the order its bands' costs suggest for the next render).
fn draw_into(
    scene: &Scene,
    camera: &Camera,
    method: Method,
    frame: &mut Frame,
    threads: usize,
) -> Stats {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let settings = RenderSettings {
        method,
        quality: scene.env.quality,
        ..RenderSettings::default()
    };
    pool.install(|| render(scene, camera, &settings, frame))
        .expect("renders")
}

/// A debug view of `scene` from `camera` at `w × h`, on the current thread pool.
fn draw_view(
    scene: &Scene,
    camera: &Camera,
    method: Method,
    debug: engine::DebugView,
    w: u32,
    h: u32,
) -> Frame {
    let settings = RenderSettings {
        method,
        quality: scene.env.quality,
        debug,
        ..RenderSettings::default()
    };
    let mut frame = Frame::new(w, h);
    render(scene, camera, &settings, &mut frame).expect("renders");
    frame
}

/// Fraction of pixels whose hit/miss differs.
fn silhouette_mismatch(a: &Frame, b: &Frame) -> f64 {
    let d = a
        .object
        .iter()
        .zip(&b.object)
        .filter(|(x, y)| (**x == Frame::MISS) != (**y == Frame::MISS))
        .count();
    d as f64 / a.object.len() as f64
}

/// The directory of reference renders: `SDF_REFERENCE_DIR`, or the copy in `assets/reference`.
fn reference_dir() -> PathBuf {
    std::env::var_os("SDF_REFERENCE_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("assets/reference"))
}

#[test]
fn seed_demo_matches_the_reference_render() {
    let path = reference_dir().join("seed-demo-sphere-1280x720.png");
    let reference = match image::open(&path) {
        Ok(image) => image,
        Err(e) => {
            prerequisite::missing(&format!("reference image {}: {e}", path.display()));
            return;
        }
    };
    let reference = reference.to_rgba8();
    let scene = level("seed_demo.rhai");
    let (frame, _) = draw(&scene, &scene.env.camera, Method::Sphere, 1280, 720, 2);
    let p = psnr(&frame.rgba, reference.as_raw());
    // Silhouettes: background pixels (25, 25, 25) in one but not the other.
    let bg = |px: &[u8]| px[0] == 25 && px[1] == 25 && px[2] == 25;
    let differ = frame
        .rgba
        .chunks(4)
        .zip(reference.as_raw().chunks(4))
        .filter(|(a, b)| bg(a) != bg(b))
        .count();
    println!("seed demo vs reference: PSNR {p:.2} dB, {differ} silhouette pixels differ");
    assert!(p >= 35.0, "PSNR {p:.2} dB below 35");
    assert!(differ < 200, "{differ} pixels disagree on hit/miss");
}

#[test]
fn cone_methods_agree_with_sphere_tracing_and_count_few_evaluations() {
    let scene = level("seed_demo.rhai");
    let cam = scene.env.camera;
    let (sphere, s_stats) = draw(&scene, &cam, Method::Sphere, 1280, 720, 2);
    let (cone, c_stats) = draw(&scene, &cam, Method::Cone, 1280, 720, 2);
    let (lerp, l_stats) = draw(&scene, &cam, Method::ConeLerp, 1280, 720, 2);
    let (relaxed, _) = draw(&scene, &cam, Method::Relaxed, 1280, 720, 2);
    let (pc, pl, pr) = (
        psnr(&cone.rgba, &sphere.rgba),
        psnr(&lerp.rgba, &sphere.rgba),
        psnr(&relaxed.rgba, &sphere.rgba),
    );
    println!(
        "vs sphere: cone {pc:.2} dB, cone-lerp {pl:.2} dB, relaxed {pr:.2} dB; evals/px sphere {:.3} cone {:.3} cone-lerp {:.3}",
        s_stats.evals_per_pixel(),
        c_stats.evals_per_pixel(),
        l_stats.evals_per_pixel()
    );
    assert!(pc >= 45.0, "cone {pc:.2} dB");
    assert!(pl >= 38.0, "cone-lerp {pl:.2} dB");
    assert!(pr >= 40.0, "relaxed {pr:.2} dB");
    assert!(silhouette_mismatch(&cone, &sphere) < 1e-4);
    assert!(
        c_stats.evals_per_pixel() <= 2.5,
        "cone {:.3} evals/px",
        c_stats.evals_per_pixel()
    );
    assert!(
        l_stats.evals_per_pixel() <= 0.95,
        "cone-lerp {:.3} evals/px",
        l_stats.evals_per_pixel()
    );
    assert!(l_stats.interpolated_pixels > 0);
    assert!(c_stats.evals < s_stats.evals);
}

#[test]
fn images_are_identical_for_one_and_two_threads() {
    for name in ["seed_demo.rhai", "city_block.rhai"] {
        let scene = level(name);
        for method in Method::ALL {
            let (a, sa) = draw(&scene, &scene.env.camera, method, 320, 180, 1);
            let (b, sb) = draw(&scene, &scene.env.camera, method, 320, 180, 2);
            assert_eq!(
                a, b,
                "{name} {method}: images differ between 1 and 2 threads"
            );
            assert_eq!(
                (sa.evals, sa.steps),
                (sb.evals, sb.steps),
                "{name} {method}: counts differ"
            );
            // Rendered again into the same frames, cleared but keeping their bands' times, the
            // bands start costliest first (by times that differ run to run): every pixel is
            // written again, the same image and counts.
            for (threads, frame) in [(1, a.clone()), (2, b)] {
                let mut again = frame;
                again.rgba.fill(0);
                again.depth.fill(0.0);
                again.object.fill(0);
                let s = draw_into(&scene, &scene.env.camera, method, &mut again, threads);
                assert!(
                    again == a,
                    "{name} {method}: a second render on {threads} threads differs"
                );
                assert_eq!((s.evals, s.steps), (sa.evals, sa.steps), "{name} {method}");
            }
        }
    }
}

/// Pruned cells (see `engine::cells`) change no pixel, depth or count: every method renders a
/// blend of many balls and the city block the same with and without them, from the level's
/// camera and from close by, and the frames did use pruned tapes.
#[test]
fn pruned_cells_render_the_images_of_the_whole_tapes() {
    let scenes = [
        (
            "blend",
            engine::script::load_file(&repo().join("engine/tests/blend.rhai")).unwrap(),
        ),
        ("city_block.rhai", level("city_block.rhai")),
    ];
    for (name, scene) in scenes {
        let (pruned, whole) = (scene.clone().with_pruning(true), scene.with_pruning(false));
        let inside = Camera::look_at(DVec3::new(-2.0, -3.0, 1.7), DVec3::new(3.0, 0.0, 1.0), 80.0);
        for camera in [pruned.env.camera, inside] {
            for method in Method::ALL {
                let (a, sa) = draw(&pruned, &camera, method, 320, 180, 2);
                let (b, sb) = draw(&whole, &camera, method, 320, 180, 2);
                assert!(a == b, "{name} {method}: pruned cells change the image");
                assert_eq!(
                    (sa.evals, sa.steps),
                    (sb.evals, sb.steps),
                    "{name} {method}"
                );
            }
        }
        let st = pruned.pruning_stats();
        assert!(
            st.built > 0 && st.variants > 0,
            "{name}: no pruned cell was used: {st:?}"
        );
    }
}

#[test]
fn image_only_frames_show_the_same_image_and_leave_depth_alone() {
    let scene = level("city_block.rhai");
    let settings = |method| RenderSettings {
        method,
        quality: scene.env.quality,
        ..RenderSettings::default()
    };
    for method in Method::ALL {
        let (full, stats) = draw(&scene, &scene.env.camera, method, 200, 120, 2);
        let mut lean = Frame::image_only(200, 120);
        let lean_stats = render(&scene, &scene.env.camera, &settings(method), &mut lean).unwrap();
        assert_eq!(lean.rgba, full.rgba, "{method}: image differs");
        assert!(lean.depth.is_empty() && lean.object.is_empty(), "{method}");
        assert!(!lean.has_aux() && full.has_aux());
        assert_eq!(lean_stats.evals, stats.evals, "{method}: counts differ");
        assert!(
            full.depth.iter().any(|d| d.is_finite()),
            "{method}: depth written"
        );
    }
}

fn assert_clean(frame: &Frame, stats: &Stats, what: &str) {
    assert!(frame.depth.iter().all(|d| !d.is_nan()), "{what}: NaN depth");
    assert!(
        frame.rgba.chunks(4).all(|p| p[3] == 255),
        "{what}: unwritten pixel"
    );
    let max_steps_per_pixel = 128 * 8 + 16; // max_steps per quad level and per pixel, plus refinement
    assert!(
        stats.steps <= stats.pixels * max_steps_per_pixel,
        "{what}: {} steps",
        stats.steps
    );
}

#[test]
fn no_nan_inside_solids_on_surfaces_and_along_planes() {
    let floor = engine::Shape::plane(Vec3::Z, 0.0).unwrap();
    let block = engine::Shape::cuboid(Vec3::splat(1.0)).unwrap();
    let scene = Scene::new([floor, block], engine::Environment::default()).unwrap();
    let cams = [
        (
            "inside a solid",
            Camera::look_at(DVec3::new(0.0, 0.0, 0.5), DVec3::new(5.0, 0.0, 0.5), 60.0),
        ),
        (
            "on a surface",
            Camera::look_at(DVec3::new(0.0, -1.0, 0.5), DVec3::new(0.0, -5.0, 0.5), 60.0),
        ),
        (
            "along the plane",
            Camera::look_at(DVec3::new(-5.0, -5.0, 0.0), DVec3::new(5.0, 5.0, 0.0), 90.0),
        ),
        (
            "below the floor",
            Camera::look_at(DVec3::new(3.0, 3.0, -2.0), DVec3::new(0.0, 0.0, -2.0), 60.0),
        ),
    ];
    for (what, cam) in cams {
        for method in Method::ALL {
            let (frame, stats) = draw(&scene, &cam, method, 64, 36, 2);
            assert_clean(&frame, &stats, &format!("{what} / {method}"));
        }
    }
    // Inside the block every pixel is a hit at distance ~0.
    let (frame, _) = draw(&scene, &cams[0].1, Method::Cone, 64, 36, 2);
    assert!(frame.object.iter().all(|&o| o != Frame::MISS));
}

#[test]
fn invalid_cameras_are_rejected_with_an_error() {
    let scene = level("seed_demo.rhai");
    let mut frame = Frame::new(8, 8);
    let settings = RenderSettings::default();
    let mut bad = scene.env.camera;
    bad.position.x = f64::NAN;
    assert!(render(&scene, &bad, &settings, &mut frame).is_err());
    let mut bad = scene.env.camera;
    bad.forward = Vec3::ZERO;
    assert!(render(&scene, &bad, &settings, &mut frame).is_err());
    let mut bad = scene.env.camera;
    bad.hfov_deg = 180.0;
    assert!(render(&scene, &bad, &settings, &mut frame).is_err());
}

#[test]
fn culling_keeps_only_visible_objects() {
    let scene = level("city_block.rhai");
    // Looking straight down at one corner: most buildings are outside the frustum.
    let cam = Camera::look_at(
        DVec3::new(-50.0, -50.0, 60.0),
        DVec3::new(-50.0, -49.9, 0.0),
        30.0,
    );
    let (_, stats) = draw(&scene, &cam, Method::Cone, 160, 90, 2);
    assert!(
        stats.visible_objects < stats.scene_objects / 2,
        "{} of {} visible",
        stats.visible_objects,
        stats.scene_objects
    );
    assert!(stats.visible_objects > 0);
}

#[test]
fn quad_cones_contain_every_pixel_ray() {
    for fov in [1.0, 60.0, 120.0, 170.0] {
        let cam = Camera::look_at(DVec3::ZERO, DVec3::new(0.3, 1.0, 0.2), fov);
        let view = cam.view(97, 61);
        for &(x0, y0, w, h) in &[
            (0, 0, 97, 61),
            (10, 5, 8, 8),
            (90, 50, 7, 11),
            (3, 40, 2, 1),
            (50, 30, 1, 1),
        ] {
            let (dir, s) = view.quad_cone(x0, y0, w, h);
            for y in y0..y0 + h {
                for x in x0..x0 + w {
                    let d = view.pixel_dir(x, y);
                    // tan of the angle, precise for small angles too.
                    let tan = d.cross(dir).length() / d.dot(dir).max(1e-9);
                    assert!(tan <= s + 1e-5, "fov {fov} quad {x0},{y0} {w}x{h}: pixel {x},{y} at tan {tan} outside s {s}");
                }
            }
        }
    }
}

#[test]
fn rays_that_pass_every_box_take_no_step() {
    // Two spheres to the left of the view; tiles far from them are culled whole, and the pixel
    // rays of the tiles around them that pass outside both boxes must not march either.
    let scene = engine::script::load_str(
        "add(sphere(1.0).at(-3.0, 10.0, 0.5)); add(sphere(0.7).at(-1.0, 12.0, -0.5));\n\
         camera(#{ pos: [0, 0, 0], look_at: [0, 1, 0], fov: 60 });",
        "two_spheres.rhai",
    )
    .expect("scene loads");
    let cam = scene.env.camera;
    let (w, h) = (160, 90);
    let view = cam.view(w, h);
    // The boxes, grown by more than any hit epsilon here.
    let boxes = [
        (Vec3::new(-4.1, 8.9, -0.6), Vec3::new(-1.9, 11.1, 1.6)),
        (Vec3::new(-1.8, 11.2, -1.3), Vec3::new(-0.2, 12.8, 0.3)),
    ];
    let meets = |d: Vec3| {
        boxes.iter().any(|&(lo, hi)| {
            let (u, v) = (lo / d, hi / d);
            u.min(v).max_element() <= u.max(v).min_element()
        })
    };
    for method in [Method::Sphere, Method::Relaxed] {
        let frame = draw_view(&scene, &cam, method, engine::DebugView::Steps, w, h);
        let px = |x: u32, y: u32| {
            let i = 4 * (y * w + x) as usize;
            [frame.rgba[i], frame.rgba[i + 1], frame.rgba[i + 2]]
        };
        // The step heat map is pure blue at zero steps.
        let (mut passed, mut marched) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                if meets(view.pixel_dir(x, y)) {
                    marched += (px(x, y) != [0, 0, 255]) as u32;
                } else {
                    assert_eq!(px(x, y), [0, 0, 255], "{method}: pixel {x},{y} took steps");
                    passed += 1;
                }
            }
        }
        assert!(
            passed > 0 && marched > 0,
            "{method}: {passed} passed, {marched} marched"
        );
    }
}

#[test]
fn relaxed_packet_steps_never_skip_a_thin_wall() {
    // Rays graze a floor (the field falls slowly along them, so packet rays over-relax their
    // steps) toward walls 2 cm thick standing on it: every wall pixel of the per-pixel tracer must
    // be a wall pixel of the packets too, but for a few along the walls' edges.
    let mut src = String::from(
        "add(plane(0, 0, 1, 0).color(0.5, 0.5, 0.5));\n\
         camera(#{ pos: [0, 0, 0.4], look_at: [0, 10, 0.15], fov: 70 });\n",
    );
    for (k, y) in [4.0, 7.0, 11.0, 16.0, 23.0].iter().enumerate() {
        let x = k as f64 * 1.3 - 2.6;
        src += &format!("add(box(0.6, 0.01, 0.08).at({x}, {y}, 0.08).color(1.0, 0.0, 0.0));\n");
    }
    let scene = engine::script::load_str(&src, "thin_walls.rhai").expect("scene loads");
    let cam = scene.env.camera;
    let (sphere, _) = draw(&scene, &cam, Method::Sphere, 320, 180, 1);
    for method in [Method::Cone, Method::ConeLerp] {
        let (packets, stats) = draw(&scene, &cam, method, 320, 180, 1);
        let walls = |f: &Frame, i: usize| f.object[i] != Frame::MISS && f.object[i] > 0;
        let (mut wall, mut lost) = (0, 0);
        for i in 0..sphere.object.len() {
            if walls(&sphere, i) {
                wall += 1;
                lost += (packets.object[i] != sphere.object[i]) as u32;
            }
        }
        assert!(wall > 500, "{method}: only {wall} wall pixels");
        assert!(
            lost * 50 < wall,
            "{method}: {lost} of {wall} wall pixels lost ({} evaluations per pixel)",
            stats.evals_per_pixel()
        );
    }
}

#[test]
fn normals_are_those_of_the_object_hit() {
    // A floor and a wall meeting at a right angle, as two objects: floor pixels next to the crease
    // (within the normal probes' offset of the wall) still show the floor's normal, +Z, whether a
    // pixel was traced alone or in a packet whose rays hit both.
    let scene = engine::script::load_str(
        "add(box(4, 4, 0.5).at(0, 6, -0.5));\n\
         add(box(4, 0.5, 2).at(0, 6.5, 2));\n\
         camera(#{ pos: [0, 0, 1.5], look_at: [0, 6, 0], fov: 60 });",
        "crease.rhai",
    )
    .expect("scene loads");
    let cam = scene.env.camera;
    let (w, h) = (320, 180);
    for method in [Method::Sphere, Method::Cone] {
        let (shaded, _) = draw(&scene, &cam, method, w, h, 1);
        let normals = draw_view(&scene, &cam, method, engine::DebugView::Normals, w, h);
        let (mut floor, mut tilted) = (0, 0);
        for i in 0..(w * h) as usize {
            if shaded.object[i] == 0 {
                floor += 1;
                let c = &normals.rgba[4 * i..4 * i + 3];
                // +Z is (127, 127, 255) as a colour.
                tilted += (c[0].abs_diff(127) > 1 || c[1].abs_diff(127) > 1 || c[2] < 254) as u32;
            }
        }
        assert!(floor > 5000, "{method}: {floor} floor pixels");
        assert_eq!(
            tilted, 0,
            "{method}: {tilted} of {floor} floor pixels lean toward the wall"
        );
    }
}

#[test]
fn boxes_meeting_flush_show_one_face_across_their_joint() {
    // Two wall segments side by side (a joint at x = 0, in mid-view): every pixel sees the wall's
    // face, -Y, also those within the normal probes' offset of the joint (a probe past the end of
    // the segment hit would bend the normal round its edge, a dark line down the wall).
    let scene = engine::script::load_str(
        "add(box(4, 0.25, 4).at(-4, 6, 0));\n\
         add(box(4, 0.25, 4).at(4, 6, 0));\n\
         camera(#{ pos: [0.01, 0, 0.3], look_at: [0.01, 6, 0.3], fov: 60 });",
        "joint.rhai",
    )
    .expect("scene loads");
    let cam = scene.env.camera;
    let (w, h) = (320, 180);
    for method in [Method::Sphere, Method::Cone, Method::ConeLerp] {
        let (shaded, _) = draw(&scene, &cam, method, w, h, 1);
        let normals = draw_view(&scene, &cam, method, engine::DebugView::Normals, w, h);
        let mut bent = Vec::new();
        for i in 0..(w * h) as usize {
            assert_ne!(
                shaded.object[i],
                Frame::MISS,
                "{method}: the wall fills the view"
            );
            let c = &normals.rgba[4 * i..4 * i + 3];
            // -Y is (127, 0, 127) as a colour.
            if c[0].abs_diff(127) > 1 || c[1] > 1 || c[2].abs_diff(127) > 1 {
                bent.push((i as u32 % w, i as u32 / w));
            }
        }
        let both = (0..(w * h) as usize).any(|i| shaded.object[i] == 0)
            && (0..(w * h) as usize).any(|i| shaded.object[i] == 1);
        assert!(both, "{method}: both segments in view");
        assert!(
            bent.is_empty(),
            "{method}: {} pixels' normals bend, e.g. at {:?}",
            bent.len(),
            &bent[..bent.len().min(4)]
        );
    }
}

#[test]
fn rays_along_a_tunnel_reach_its_wall_in_few_steps() {
    // From inside a long round tunnel, rays meet its wall at a few degrees: sphere tracing creeps
    // toward the wall by its shrinking distance, while a reach (the cylinder's field changes
    // only across its axis) lands on it. The images must still agree.
    let src = "add((box(12, 200, 12) - cylinder_y(5)).color(0.8, 0.3, 0.2));\n\
               camera(#{ pos: [0, -150, 1], look_at: [0, 0, 0], fov: 60 });\n";
    let scene = engine::script::load_str(src, "tunnel.rhai").expect("scene loads");
    let cam = scene.env.camera;
    let (sphere, s) = draw(&scene, &cam, Method::Sphere, 320, 180, 1);
    // Without reaches (ball steps, over-relaxed where the field falls slowly): 6.98 and 0.62
    // steps per pixel, 0.41 and 0.037 of sphere tracing's.
    for (method, most) in [(Method::Cone, 0.36), (Method::ConeLerp, 0.034)] {
        let (frame, c) = draw(&scene, &cam, method, 320, 180, 1);
        let p = psnr(&frame.rgba, &sphere.rgba);
        println!(
            "tunnel {method}: {:.2} steps/px ({:.2} for sphere), {p:.2} dB",
            c.steps_per_pixel(),
            s.steps_per_pixel()
        );
        assert!(p >= 40.0, "{method}: {p:.2} dB against sphere");
        assert!(
            c.steps_per_pixel() < most * s.steps_per_pixel(),
            "{method}: {:.2} steps per pixel, sphere {:.2}",
            c.steps_per_pixel(),
            s.steps_per_pixel()
        );
    }
}

#[test]
fn relaxed_tracing_never_costs_more_evaluations_than_sphere_tracing() {
    // The seed solid turned so its faces meet the rays at steep angles from well inside its box
    // (its culling box is the rotated cube's), and shipped levels. Over-relaxing every step there
    // overshot a face at nearly every step and paid a second evaluation for the fallback: 10.11
    // against 7.24 evaluations per pixel on the turned solid, 8.22 against 6.84 on the city block.
    let turned = scenes::turned_seed_solid();
    let scenes = [
        ("turned seed demo", turned, 45.0),
        ("seed demo", level("seed_demo.rhai"), 45.0),
        ("city block", level("city_block.rhai"), 38.0),
        ("stress plaza", level("stress_plaza.rhai"), 45.0),
    ];
    for (name, scene, db) in scenes {
        let cam = scene.env.camera;
        let (sphere, s) = draw(&scene, &cam, Method::Sphere, 1280, 720, 2);
        let (relaxed, r) = draw(&scene, &cam, Method::Relaxed, 1280, 720, 2);
        let p = psnr(&relaxed.rgba, &sphere.rgba);
        println!(
            "{name}: relaxed {:.3} evals/px, sphere {:.3}; {p:.2} dB against sphere",
            r.evals_per_pixel(),
            s.evals_per_pixel()
        );
        assert!(
            r.evals <= s.evals,
            "{name}: relaxed {:.3} evaluations per pixel, sphere {:.3}",
            r.evals_per_pixel(),
            s.evals_per_pixel()
        );
        assert!(p >= db, "{name}: relaxed {p:.2} dB against sphere");
    }
}

/// Proved patches (larger than `patch_max`, certified by the objects' outlines): on a floor seen at
/// a grazing angle under fog they are as close to per-pixel tracing as the smaller patches are
/// (each pixel is fogged at its own depth where interpolating the fog would be off), interpolate more pixels
/// for under half the evaluations, and never hide a small object on the floor, which a 32-pixel
/// patch whose corners all hit the floor would.
#[test]
fn proved_patches_are_exact_and_never_hide_an_object() {
    use engine::{Environment, Fog, Shape};
    let floor = Shape::cuboid(Vec3::new(60.0, 60.0, 0.5))
        .unwrap()
        .translate(DVec3::new(0.0, 0.0, -0.5))
        .unwrap();
    let bead = Shape::sphere(0.15)
        .unwrap()
        .translate(DVec3::new(1.3, 9.0, 0.3))
        .unwrap();
    let mut env = Environment {
        fog: Some(Fog {
            color: Vec3::ZERO,
            density: 0.05,
        }),
        ..Environment::default()
    };
    // Levels of linear output: sRGB's slope near black (12.92) would magnify every method's
    // sub-level differences in the far, black fog alike.
    env.lighting.srgb = false;
    let cam = Camera::look_at(DVec3::new(0.0, -5.0, 1.5), DVec3::new(1.0, 9.0, 0.3), 60.0);
    let (w, h) = (320, 180);
    let mut frames = Vec::new();
    for proved in [64, 0] {
        env.quality.proved_patch_max = proved;
        let scene = Scene::new([floor.clone(), bead.clone()], env.clone()).unwrap();
        frames.push(draw(&scene, &cam, Method::ConeLerp, w, h, 2));
    }
    // The reference: per-pixel tracing with the same settings.
    let scene = Scene::new([floor, bead], env).unwrap();
    let (sphere, _) = draw(&scene, &cam, Method::Sphere, w, h, 2);
    let [(proved, ps), (plain, qs)] = [frames[0].clone(), frames[1].clone()];
    assert!(
        ps.interpolated_pixels > qs.interpolated_pixels,
        "{} vs {} interpolated",
        ps.interpolated_pixels,
        qs.interpolated_pixels
    );
    assert!(
        ps.evals * 2 < qs.evals,
        "{} vs {} evaluations",
        ps.evals,
        qs.evals
    );
    // Against per-pixel tracing, on the pixels where all three see the floor: the largest and
    // the mean error per channel.
    let floor: Vec<usize> = (0..(w * h) as usize)
        .filter(|&i| [&proved, &plain, &sphere].iter().all(|g| g.object[i] == 0))
        .flat_map(|i| (0..3).map(move |c| 4 * i + c))
        .collect();
    let error = |f: &Frame| {
        let d = floor.iter().map(|&i| f.rgba[i].abs_diff(sphere.rgba[i]));
        let worst = d.clone().max().unwrap();
        (worst, d.map(f64::from).sum::<f64>() / floor.len() as f64)
    };
    let ((wp, mp), (wq, mq)) = (error(&proved), error(&plain));
    assert!(
        wp <= 2 && mp <= mq,
        "proved patches are off by {wp} levels ({mp:.3} on average), smaller ones by {wq} ({mq:.3})"
    );
    let bead_px = |f: &Frame| f.object.iter().filter(|&&o| o == 1).count();
    let reference = bead_px(&sphere);
    assert!(reference > 10, "the bead covers {reference} pixels");
    assert_eq!(bead_px(&proved), bead_px(&plain));
    assert!(
        bead_px(&proved) * 10 >= reference * 9,
        "{} of {reference}",
        bead_px(&proved)
    );
}

#[test]
fn sky_beside_a_silhouette_is_proved_by_cones_not_traced() {
    // A box against the sky, seen head-on: its silhouette is the front face's outline. Sky pixels
    // near it fail patch tests (their corners miss), and marching them as cones proves most of
    // them misses; only a band about a patch wide beside the outline is traced ray by ray. (When
    // such quads were traced as packets instead, 7 to 11 sky pixels were traced per outline pixel
    // at these sizes.)
    let scene = engine::script::load_str(
        "add(box(40, 40, 40).color(1.0, 0.0, 0.0));\n\
         camera(#{ pos: [0, -200, 0], look_at: [0, 0, 0], fov: 60 });",
        "box.rhai",
    )
    .expect("scene loads");
    for (w, h) in [(320, 180), (640, 360)] {
        let mut frame = Frame::new(w, h);
        let settings = RenderSettings {
            method: Method::ConeLerp,
            quality: scene.env.quality,
            ..Default::default()
        };
        let stats = render(&scene, &scene.env.camera, &settings, &mut frame).expect("renders");
        let miss = |x: i64, y: i64| {
            x < 0
                || y < 0
                || x >= w as i64
                || y >= h as i64
                || frame.object[(y * w as i64 + x) as usize] == Frame::MISS
        };
        let hits = frame.object.iter().filter(|&&o| o != Frame::MISS).count() as u64;
        // Hit pixels with a miss beside them.
        let outline = (0..h as i64)
            .flat_map(|y| (0..w as i64).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                !miss(x, y)
                    && (miss(x - 1, y) || miss(x + 1, y) || miss(x, y - 1) || miss(x, y + 1))
            })
            .count() as u64;
        // Every hit pixel is traced or interpolated, so the other traced pixels are misses.
        let traced_hits = hits.checked_sub(stats.interpolated_pixels);
        let traced_misses = traced_hits.and_then(|t| stats.traced_pixels.checked_sub(t));
        let Some(traced_misses) = traced_misses else {
            panic!(
                "{w}x{h}: {hits} hits are not {} interpolated plus some of {} traced pixels",
                stats.interpolated_pixels, stats.traced_pixels
            );
        };
        assert!(
            outline > 0 && stats.interpolated_pixels > 0,
            "{w}x{h}: the box shows"
        );
        assert!(
            traced_misses <= 6 * outline,
            "{w}x{h}: {traced_misses} sky pixels traced beside an outline of {outline}"
        );
    }
}
