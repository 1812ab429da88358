//! Lighting: sun shadows fall where geometry puts them (against the analytic shadow of a sphere
//! over a plane), their penumbra widens with distance from the occluder, occlusion darkens a
//! concave corner, patches never interpolate across a shadow's edge, every method agrees on the
//! shadowed pixels, a level's own choice of effects wins over a preset, and anti-aliasing brings a
//! turned solid close to a supersampled image with the samples its edge pixels share.

use engine::{
    render, DebugView, EffectChoice, Effects, Frame, Method, Preset, RenderSettings, Scene,
};
use glam::Vec3;

mod scenes;
use scenes::psnr;

fn scene(src: &str) -> Scene {
    engine::script::load_str(src, "test.rhai").expect("level loads")
}

fn draw(
    scene: &Scene,
    method: Method,
    effects: Effects,
    (w, h): (u32, u32),
    debug: DebugView,
) -> Frame {
    let settings = RenderSettings {
        method,
        quality: scene.env.quality,
        debug,
        effects,
    };
    let mut frame = Frame::new(w, h);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| render(scene, &scene.env.camera, &settings, &mut frame))
        .expect("renders");
    frame
}

const SHADOWS: Effects = Effects {
    shadows: true,
    ao: false,
    aa: false,
};

/// Brightness of pixel `i` (red channel, 0..1).
fn red(f: &Frame, i: usize) -> f32 {
    f.rgba[4 * i] as f32 / 255.0
}

/// World points of the pixels (camera-relative plus the camera position), `None` for misses.
fn points(scene: &Scene, f: &Frame) -> Vec<Option<Vec3>> {
    let view = scene.env.camera.view(f.width, f.height);
    let cam = scene.env.camera.position.as_vec3();
    (0..f.depth.len())
        .map(|i| {
            let (x, y) = ((i as u32 % f.width), (i as u32 / f.width));
            let t = f.depth[i];
            t.is_finite().then(|| cam + view.pixel_dir(x, y) * t)
        })
        .collect()
}

/// A unit sphere at height 3 over the plane z = 0, lit by a sun at a known slant, linear output,
/// no ambient light: a floor point is lit `n · sun` or, in the sphere's shadow, 0.
const SPHERE_OVER_PLANE: &str = r#"
add(plane(0, 0, 1, 0).color(1, 1, 1));
add(sphere(1).at(0, 0, 3).color(1, 1, 1));
sun(0.5, 0.3, 1);
ambient(0.0);
diffuse(1.0);
background(0, 0, 0);
lighting(#{ softness: 0.002, srgb: false });
camera(#{ pos: [-3, -9, 7], look_at: [1.2, 0.6, 0], fov: 60 });
"#;

/// Does the ray from floor point `p` toward the sun meet the unit sphere at (0, 0, 3)?
fn in_analytic_shadow(p: Vec3, sun: Vec3) -> bool {
    let c = Vec3::new(0.0, 0.0, 3.0);
    let oc = p - c;
    let b = oc.dot(sun);
    let disc = b * b - (oc.length_squared() - 1.0);
    disc >= 0.0 && -b - disc.sqrt() > 0.0
}

#[test]
fn a_sphere_shadows_the_plane_where_geometry_says_and_darker_than_lit_ground() {
    let s = scene(SPHERE_OVER_PLANE);
    let sun = s.env.lighting.sun;
    let f = draw(
        &s,
        Method::ConeLerp,
        SHADOWS,
        (1280, 720),
        DebugView::Shaded,
    );
    let pts = points(&s, &f);
    let lit_level = sun.z; // n · sun on the floor
    let (mut inter, mut union, mut truth_n) = (0u32, 0u32, 0u32);
    let (mut lit_sum, mut lit_n, mut dark_sum, mut dark_n) = (0.0, 0u32, 0.0, 0u32);
    for (i, p) in pts.iter().enumerate() {
        // Floor pixels only (the sphere's own pixels are above z = 0.01).
        let Some(p) = p.filter(|p| p.z.abs() < 0.01) else {
            continue;
        };
        let truth = in_analytic_shadow(p, sun);
        let b = red(&f, i);
        let drawn = b < 0.5 * lit_level;
        truth_n += truth as u32;
        inter += (truth && drawn) as u32;
        union += (truth || drawn) as u32;
        if truth {
            dark_sum += b;
            dark_n += 1;
        } else {
            lit_sum += b;
            lit_n += 1;
        }
    }
    assert!(truth_n > 2000, "the shadow is in view: {truth_n} pixels");
    let iou = inter as f64 / union as f64;
    assert!(iou >= 0.9, "IoU {iou:.3} of drawn and analytic shadow");
    let (lit, dark) = (lit_sum / lit_n as f32, dark_sum / dark_n as f32);
    assert!(dark <= 0.7 * lit, "shadowed {dark:.3} against lit {lit:.3}");

    // Without shadows nothing on the floor is dark.
    let off = draw(
        &s,
        Method::ConeLerp,
        Effects::default(),
        (320, 180),
        DebugView::Shaded,
    );
    let pts = points(&s, &off);
    let dark_off = pts
        .iter()
        .enumerate()
        .filter(|(i, p)| p.is_some_and(|p| p.z.abs() < 0.01) && red(&off, *i) < 0.5 * lit_level)
        .count();
    assert_eq!(dark_off, 0, "no shadow drawn with shadows off");
}

/// Floor pixels of the row through the middle of the image, beyond the plate (toward -x, away from
/// the sun, where its shadow falls), whose brightness is strictly between the umbra's and the lit
/// floor's (the penumbra of the plate's far edge).
fn penumbra_pixels(height: f32) -> usize {
    let src = format!(
        r#"
add(plane(0, 0, 1, 0).color(1, 1, 1));
add(box(1, 6, 0.05).at(0, 0, {height}).color(1, 1, 1));
sun(0.6, 0, 0.8);
ambient(0.0);
background(0, 0, 0);
lighting(#{{ softness: 0.08, srgb: false }});
camera(#{{ pos: [-3, 0, 30], look_at: [-3, 0.001, 0], fov: 40 }});
"#
    );
    let s = scene(&src);
    let f = draw(&s, Method::ConeLerp, SHADOWS, (640, 360), DebugView::Shaded);
    let pts = points(&s, &f);
    let lit = 0.8;
    let y = f.height / 2;
    (0..f.width)
        .map(|x| (y * f.width + x) as usize)
        .filter(|&i| {
            pts[i].is_some_and(|p| p.z.abs() < 0.01 && p.x < -1.2)
                && (0.1 * lit..0.9 * lit).contains(&red(&f, i))
        })
        .count()
}

#[test]
fn the_penumbra_widens_with_distance_from_the_occluder() {
    let (near, far) = (penumbra_pixels(1.5), penumbra_pixels(6.0));
    assert!(
        near >= 1,
        "a plate 1.5 above the floor casts a penumbra: {near} pixels"
    );
    assert!(
        far as f32 >= 2.0 * near as f32,
        "penumbra {near} pixels at height 1.5, {far} at height 6"
    );
}

#[test]
fn occlusion_darkens_a_concave_corner_more_than_open_floor() {
    let s = scene(
        r#"
add(plane(0, 0, 1, 0).color(1, 1, 1));
add(box(0.5, 8, 3).at(0, 0, 3).color(1, 1, 1));
sun(0, 0, 1);
ambient(1.0);
diffuse(0.0);
background(0, 0, 0);
lighting(#{ ao_distance: 0.6, srgb: false });
camera(#{ pos: [6, -6, 5], look_at: [1.5, 0, 0], fov: 60 });
"#,
    );
    let ao = Effects {
        shadows: false,
        ao: true,
        aa: false,
    };
    let f = draw(&s, Method::ConeLerp, ao, (640, 360), DebugView::Shaded);
    let pts = points(&s, &f);
    let mean = |keep: &dyn Fn(Vec3) -> bool| {
        let v: Vec<f32> = pts
            .iter()
            .enumerate()
            .filter(|(_, p)| p.is_some_and(|p| p.z.abs() < 0.01 && keep(p)))
            .map(|(i, _)| red(&f, i))
            .collect();
        assert!(v.len() > 50, "{} pixels", v.len());
        v.iter().sum::<f32>() / v.len() as f32
    };
    // The wall's face is at x = 0.5.
    let corner = mean(&|p| p.x < 0.6 && p.y.abs() < 4.0);
    let open = mean(&|p| p.x > 2.5 && p.y.abs() < 4.0);
    assert!(open > 0.95, "open floor is unoccluded: {open:.3}");
    assert!(
        corner < open - 0.15,
        "corner {corner:.3} against open floor {open:.3}"
    );
}

#[test]
fn a_convex_object_neither_shadows_nor_occludes_itself() {
    // Under a low sun with a wide penumbra (`softness` 0.5), a shadow ray leaving a flat floor
    // climbs at `n · sun` (0.18 here) above it, so the floor's own distance alone put its
    // estimate at 0.37 and dimmed its sunlight to a third where nothing shadows it. Alone, each
    // scene here has nothing but an object itself near its points: lit with shadows and occlusion,
    // every pixel must be what it is with neither (sun and ambient visibility 1 give the same
    // arithmetic as no effects).
    let floor = r#"
add(plane(0, 0, 1, 0).color(1, 1, 1));
camera(#{ pos: [0, -12, 4], look_at: [0, 0, 0], fov: 60 });
"#;
    let floating = r#"
add(sphere(1).at(0, 0, 0).color(1, 1, 1));
add(box(0.6, 0.8, 0.5).at(4.5, 4, 0).color(1, 1, 1));
add(capsule(0, 0, -1, 0, 0, 1, 0.4).at(-4.5, -4, 0).color(1, 1, 1));
camera(#{ pos: [0, -16, 3], look_at: [0, 0, 0], fov: 60 });
"#;
    let light = r#"
sun(1, -0.4, 0.2);
ambient(0.2);
diffuse(0.8);
background(0, 0, 0);
lighting(#{ softness: 0.5, ao_distance: 1.5, srgb: false });
"#;
    let both = Effects {
        shadows: true,
        ao: true,
        aa: false,
    };
    let none = Effects {
        shadows: false,
        ao: false,
        aa: false,
    };
    for (name, objects) in [("floor", floor), ("floating", floating)] {
        let s = scene(&format!("{objects}{light}"));
        for method in [Method::Sphere, Method::ConeLerp] {
            let lit = draw(&s, method, both, (320, 180), DebugView::Shaded);
            let plain = draw(&s, method, none, (320, 180), DebugView::Shaded);
            let hits = lit.depth.iter().filter(|t| t.is_finite()).count();
            assert!(hits > 2000, "{name} {method:?}: {hits} pixels show it");
            let differ = (0..lit.depth.len())
                .filter(|&i| lit.rgba[4 * i..4 * i + 3] != plain.rgba[4 * i..4 * i + 3])
                .count();
            assert_eq!(
                differ, 0,
                "{name} {method:?}: pixels darkened by their own object"
            );
        }
    }
}

#[test]
fn a_convex_floor_is_lit_alike_beside_other_objects() {
    // The floor leaves its own points' shadow rays wherever they are traced: alone in a call, or
    // beside the rays of a box standing on it (a silhouette's packet, an anti-aliasing batch),
    // where the box's points still see the floor. Under a low sun and a wide penumbra, floor
    // pixels near the box's outline dimmed to a third when a packet mixed the two; each method
    // then drew a different floor. Every method, with and without anti-aliasing, must draw the
    // floor's pixels as per-pixel tracing does (their hit points agree too).
    let s = scene(
        r#"
add(box(8, 8, 0.5).at(0, 0, -0.5).color(1, 1, 1));
add(box(0.6, 0.6, 0.6).at(0, 0, 0.6).color(1, 1, 1));
sun(1, -0.4, 0.2);
ambient(0.2);
diffuse(0.8);
background(0, 0, 0);
lighting(#{ softness: 0.5, ao_distance: 0.5, srgb: false });
camera(#{ pos: [-1, -5, 2.5], look_at: [0, 0, 0.3], fov: 60 });
"#,
    );
    let both = Effects {
        shadows: true,
        ao: true,
        aa: false,
    };
    let size = (320, 180);
    let truth = draw(&s, Method::Sphere, both, size, DebugView::Shaded);
    let pts = points(&s, &truth);
    // Floor pixels the box can neither shadow nor occlude: the sun shines from +x, so its shadow
    // and wide penumbra fall toward −x, and its occlusion reaches 0.5 beyond its side at 0.6.
    let open = |p: Vec3| p.z.abs() < 0.02 && p.x > 1.3 && p.x < 7.0 && p.y.abs() < 7.0;
    for (method, aa) in [
        (Method::ConeLerp, false),
        (Method::Cone, false),
        (Method::ConeLerp, true),
    ] {
        let f = draw(&s, method, Effects { aa, ..both }, size, DebugView::Shaded);
        let fp = points(&s, &f);
        let mut checked = 0;
        let mut worst = 0.0f32;
        for i in 0..pts.len() {
            let (Some(a), Some(b)) = (pts[i], fp[i]) else {
                continue;
            };
            if !open(a) || !open(b) {
                continue;
            }
            checked += 1;
            let e = (red(&f, i) - red(&truth, i)).abs();
            worst = worst.max(e);
        }
        assert!(checked > 5000, "{method:?} aa {aa}: {checked} floor pixels");
        assert!(
            worst < 0.05,
            "{method:?} aa {aa}: a floor pixel off by {worst:.3} from per-pixel tracing"
        );
    }
}

#[test]
fn patches_never_interpolate_across_a_shadow_edge_and_methods_agree_on_shadows() {
    let s = scene(SPHERE_OVER_PLANE);
    let size = (640, 360);
    let truth = draw(&s, Method::Sphere, SHADOWS, size, DebugView::Shaded);
    let n = truth.depth.len();
    for method in Method::ALL {
        let f = draw(&s, method, SHADOWS, size, DebugView::Shaded);
        // Floor pixels both see: the shadow drawn agrees with the per-pixel one.
        let (mut floor, mut differ) = (0u32, 0u32);
        for i in 0..n {
            if truth.object[i] != f.object[i] || !truth.depth[i].is_finite() {
                continue;
            }
            floor += 1;
            differ += ((red(&f, i) - red(&truth, i)).abs() > 0.1) as u32;
        }
        let frac = differ as f64 / floor as f64;
        assert!(
            frac < 0.002,
            "{method}: {differ} of {floor} pixels differ in shadow from sphere"
        );
    }
    // Interpolated pixels (tinted green in the patches view: half the colour plus half green) are
    // within the corners' agreement (a tenth of the sun's light, and rounding) of the traced
    // image: no patch spans the shadow's edge, where it would be off by up to the full 0.87.
    let p = draw(&s, Method::ConeLerp, SHADOWS, size, DebugView::Patches);
    let mut interpolated = 0;
    for i in 0..n {
        let [r, g, _, _] = [p.rgba[4 * i], p.rgba[4 * i + 1], p.rgba[4 * i + 2], 0];
        if (g as i32 - r as i32) < 100 || truth.object[i] != p.object[i] {
            continue;
        }
        interpolated += 1;
        let shown = r as f32 / 255.0 * 2.0;
        let want = red(&truth, i);
        assert!(
            (shown - want).abs() < 0.12,
            "interpolated pixel {i} is {shown:.3}, traced {want:.3}"
        );
    }
    assert!(
        interpolated > n / 4,
        "most of the floor is interpolated: {interpolated}"
    );
}

#[test]
fn a_levels_choice_wins_over_the_preset_and_the_command_line_over_both() {
    let s = scene("add(sphere(1));\nlighting(#{ shadows: false, aa: true });\n");
    let e = EffectChoice::default().resolve(&s, Some(Preset::High));
    assert_eq!(
        (e.shadows, e.ao, e.aa),
        (false, Preset::High.effects().ao, true)
    );
    let low = EffectChoice::default().resolve(&s, Some(Preset::Low));
    assert_eq!((low.shadows, low.aa), (false, true));
    let cli = EffectChoice {
        shadows: Some(true),
        ..Default::default()
    };
    assert!(cli.resolve(&s, Some(Preset::Low)).shadows);
    // Without a preset or a choice: the level default.
    let plain = scene("add(sphere(1));\n");
    assert_eq!(
        EffectChoice::default().resolve(&plain, None),
        Effects::LEVEL_DEFAULT
    );
}

#[test]
fn lighting_keys_are_checked() {
    for (src, want) in [
        ("lighting(#{ shadow: true });", "unknown key 'shadow'"),
        ("lighting(#{ shadows: 1 });", "must be true or false"),
        ("lighting(#{ softness: 0 });", "softness must be between"),
        (
            "lighting(#{ ao_distance: -1 });",
            "ao_distance must be between",
        ),
    ] {
        let err = engine::script::load_str(&format!("add(sphere(1));\n{src}\n"), "bad.rhai")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains(want), "{src}: {err}");
        assert!(err.starts_with("bad.rhai:2:"), "{src}: {err}");
    }
}

/// A lit white slab against a black background with a straight edge tilted 20° from the vertical.
const TILTED_EDGE: &str = r#"
add(box(2, 0.1, 2).rotate_y(20).color(1, 1, 1));
sun(0, -1, 0);
ambient(0.0);
background(0, 0, 0);
lighting(#{ srgb: false });
camera(#{ pos: [2, -10, 0], look_at: [2, 0, 0], fov: 20 });
"#;

#[test]
fn anti_aliasing_covers_a_tilted_edge_monotonically_and_leaves_interiors_alone() {
    let s = scene(TILTED_EDGE);
    let aa = Effects {
        aa: true,
        ..Effects::default()
    };
    let size = (320, 180);
    let on = draw(&s, Method::ConeLerp, aa, size, DebugView::Shaded);
    let off = draw(
        &s,
        Method::ConeLerp,
        Effects::default(),
        size,
        DebugView::Shaded,
    );
    let (w, h) = (size.0 as usize, size.1 as usize);
    let mut grey = 0;
    for y in 20..h - 20 {
        let row: Vec<u8> = (0..w).map(|x| on.rgba[4 * (y * w + x)]).collect();
        // From the slab (left) into the background (right) the coverage only falls.
        let first = row
            .iter()
            .position(|&v| v < 250)
            .expect("the edge is in view");
        assert!(row[..first].iter().all(|&v| v >= 250), "row {y}");
        for x in first..w - 1 {
            assert!(
                row[x + 1] <= row[x],
                "row {y}: {} then {} at {x}",
                row[x],
                row[x + 1]
            );
        }
        grey += row.iter().filter(|&&v| v > 5 && v < 250).count();
    }
    assert!(grey > h / 2, "the edge has partly covered pixels: {grey}");
    // Away from the edge (no neighbour of another colour) the image is the one-sample image.
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            let near = [i - 1, i + 1, i - w, i + w, i]
                .iter()
                .map(|&j| off.rgba[4 * j])
                .collect::<Vec<_>>();
            if near.iter().all(|&v| v == near[0]) {
                assert_eq!(on.rgba[4 * i], off.rgba[4 * i], "pixel {x},{y}");
            }
        }
    }
}

/// `frame` box-filtered down by `n` (its levels are linear light: the level's look).
fn downsampled(frame: &Frame, n: u32) -> Vec<u8> {
    let (w, h) = (frame.width / n, frame.height / n);
    let mut out = vec![255u8; (4 * w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let sum: u32 = (0..n * n)
                    .map(|k| {
                        let (sx, sy) = (x * n + k % n, y * n + k / n);
                        frame.rgba[(4 * (sy * frame.width + sx) + c) as usize] as u32
                    })
                    .sum();
                out[(4 * (y * w + x) + c) as usize] = (sum as f64 / (n * n) as f64).round() as u8;
            }
        }
    }
    out
}

/// Anti-aliasing samples the sides edge pixels share, each once: on the turned seed solid it
/// brings the image from 36 dB to within 42 dB of a 4x4-supersampled per-pixel render (45.5 dB
/// at 1280x720) with fewer than one and a half extra rays per edge pixel (four each before,
/// for 45.1 dB).
#[test]
fn anti_aliasing_brings_a_turned_solid_close_to_a_supersampled_image_sharing_its_samples() {
    let s = scenes::turned_seed_solid();
    let (w, h) = (1280, 720);
    let run = |method: Method, aa: bool, n: u32| {
        let settings = RenderSettings {
            method,
            quality: s.env.quality,
            debug: DebugView::Shaded,
            effects: Effects {
                aa,
                ..EffectChoice::default().resolve(&s, None)
            },
        };
        let mut frame = Frame::image_only(w * n, h * n);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let stats = pool
            .install(|| render(&s, &s.env.camera, &settings, &mut frame))
            .expect("renders");
        (frame, stats)
    };
    let reference = downsampled(&run(Method::Sphere, false, 4).0, 4);
    let (off, off_stats) = run(Method::ConeLerp, false, 1);
    let (on, on_stats) = run(Method::ConeLerp, true, 1);
    let (p_off, p_on) = (psnr(&off.rgba, &reference), psnr(&on.rgba, &reference));
    // The edge pixels, by the rule: a neighbour differs by more than the contrast (8 levels) in
    // some channel.
    let (wu, hu) = (w as usize, h as usize);
    let px = |x: usize, y: usize| &off.rgba[4 * (y * wu + x)..4 * (y * wu + x) + 3];
    let differ = |a: &[u8], b: &[u8]| (0..3).any(|c| a[c].abs_diff(b[c]) > 8);
    let edge_pixels = (0..hu)
        .flat_map(|y| (0..wu).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            (x + 1 < wu && differ(px(x, y), px(x + 1, y)))
                || (x > 0 && differ(px(x, y), px(x - 1, y)))
                || (y + 1 < hu && differ(px(x, y), px(x, y + 1)))
                || (y > 0 && differ(px(x, y), px(x, y - 1)))
        })
        .count();
    let rays = on_stats.traced_pixels - off_stats.traced_pixels;
    println!(
        "{p_off:.2} dB without, {p_on:.2} dB with {rays} extra rays for {edge_pixels} edge pixels"
    );
    assert!(p_on >= 42.0, "{p_on:.2} dB from the supersampled image");
    assert!(
        p_on > p_off + 4.0,
        "{p_on:.2} dB with, {p_off:.2} dB without"
    );
    assert!(edge_pixels > 1000, "{edge_pixels} edge pixels");
    assert!(
        (rays as f64) < 1.5 * edge_pixels as f64,
        "{rays} rays for {edge_pixels} edge pixels"
    );
}

/// A small ball high over a wide floor, seen from above: its shadow is a disc of about twenty
/// pixels, far smaller than the flat quads the marcher proves and interpolates whole, whose four
/// corners all see the sun. The disc must still be drawn: a proved quad is only filled where the
/// light of points across its face agrees with its corners'.
#[test]
fn a_small_shadow_inside_a_wide_flat_face_is_not_interpolated_away() {
    let s = scene(
        r#"
add(plane(0, 0, 1, 0).color(1, 1, 1));
add(sphere(0.2).at(0, 0, 4).color(1, 1, 1));
sun(0.3, 0.2, 1);
ambient(0.0);
diffuse(1.0);
background(0, 0, 0);
lighting(#{ softness: 0.002, srgb: false });
camera(#{ pos: [3, -6, 8], look_at: [1.0, 0.5, 0], fov: 60 });
"#,
    );
    let size = (640, 360);
    let truth = draw(&s, Method::Sphere, SHADOWS, size, DebugView::Shaded);
    let f = draw(&s, Method::ConeLerp, SHADOWS, size, DebugView::Shaded);
    let floor = |fr: &Frame, i: usize| fr.depth[i].is_finite() && fr.depth[i] > 5.0;
    let (mut dark, mut differ) = (0u32, 0u32);
    for i in 0..truth.depth.len() {
        if !floor(&truth, i) || !floor(&f, i) {
            continue;
        }
        let want = red(&truth, i);
        dark += (want < 0.3) as u32;
        differ += ((red(&f, i) - want).abs() > 0.1) as u32;
    }
    assert!(dark > 100, "the ball casts a shadow of {dark} pixels");
    assert!(
        differ * 10 < dark,
        "{differ} floor pixels differ from the traced image, against a shadow of {dark}"
    );
}
