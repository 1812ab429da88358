//! Hostile and broken input: every script in `tests/corpus/` fails with a `file:line:col: message` error
//! naming the problem, at the right line, without panicking; a proptest-driven fuzz of the loader
//! (random token soups and mutated corpus files) never panics and always reports errors in that form;
//! and a soak test renders 10^4 random cameras (inside and outside solids, plus NaN/Inf cameras that
//! must be rejected) with zero panics and zero NaN pixels.

use engine::script::{load_file, load_str_with, Limits};
use engine::{Camera, Frame, Method, Quality};
use glam::{DVec3, Vec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use sdf_tests::{assert_sane, is_file_line_col, load_level, render_with};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("corpus")
}

/// Each corpus file, the line its error must point at, and a phrase its message must contain.
const EXPECTED: &[(&str, usize, &str)] = &[
    ("syntax_error.rhai", 2, "syntax error"),
    (
        "unknown_function.rhai",
        2,
        "unknown function or wrong argument types: spheer",
    ),
    ("wrong_type.rhai", 1, "must be a number, got string"),
    ("nan_size.rhai", 2, "sphere radius must be a finite number"),
    ("inf_size.rhai", 2, "must be a finite number"),
    ("negative_size.rhai", 1, "must be positive, got -2"),
    ("infinite_loop.rhai", 3, "an endless loop?"),
    ("deep_recursion.rhai", 4, "nested too deeply"),
    ("huge_array.rhai", 3, "array too large"),
    ("huge_string.rhai", 3, "string too long"),
    ("million_objects.rhai", 2, "too many objects"),
    ("deep_shape.rhai", 3, "nested too deeply"),
    ("camera_straight_up.rhai", 2, "parallel to its up vector"),
    ("unknown_key.rhai", 2, "unknown key 'target'"),
    ("import.rhai", 1, "'import' is a reserved keyword"),
    (
        "negative_quality.rhai",
        2,
        "max_steps must be between 1 and 100000",
    ),
    ("empty_union.rhai", 1, "the array is empty"),
    (
        "unterminated_string.rhai",
        1,
        "Open string is not terminated",
    ),
    (
        "nan_camera.rhai",
        2,
        "pos x must be a finite number, got NaN",
    ),
    ("int_overflow.rhai", 2, "Addition overflow"),
    ("too_many_copies.rhai", 1, "at most 1000000"),
    ("self_doubling.rhai", 3, "too many nodes"),
    ("eval.rhai", 1, "'eval' is disabled"),
];

#[test]
fn every_corpus_script_fails_with_a_placed_message() {
    let mut files: Vec<String> = std::fs::read_dir(corpus_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".rhai"))
        .collect();
    files.sort();
    let listed: Vec<&str> = EXPECTED.iter().map(|e| e.0).collect();
    for f in &files {
        assert!(
            listed.contains(&f.as_str()),
            "{f} has no expectation in EXPECTED"
        );
    }
    assert_eq!(
        files.len(),
        EXPECTED.len(),
        "corpus files missing: {files:?}"
    );
    for &(name, line, phrase) in EXPECTED {
        let path = corpus_dir().join(name);
        let start = std::time::Instant::now();
        let e = match load_file(&path) {
            Ok(_) => panic!("{name}: loaded without error"),
            Err(e) => e,
        };
        let shown = e.to_string();
        println!("{name} ({:.2} s): {shown}", start.elapsed().as_secs_f64());
        assert!(
            is_file_line_col(&shown),
            "{name}: not file:line:col: {shown}"
        );
        assert!(shown.starts_with(&path.display().to_string()), "{shown}");
        assert!(
            !e.message.contains("internal error"),
            "{name} panicked inside: {shown}"
        );
        assert_eq!(e.line, line, "{name}: wrong line in {shown}");
        assert!(e.col >= 1, "{name}: no column in {shown}");
        assert!(
            e.message.contains(phrase),
            "{name}: expected {phrase:?} in {shown}"
        );
    }
}

// ---- fuzz ----------------------------------------------------------------------------------------

const TOKENS: &[&str] = &[
    "let",
    "x",
    "y",
    "s",
    "=",
    ";",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    "#{",
    ",",
    ".",
    ":",
    "+",
    "-",
    "*",
    "/",
    "%",
    "|",
    "&",
    "!",
    "==",
    "<",
    ">",
    "fn",
    "if",
    "else",
    "for",
    "in",
    "..",
    "..=",
    "while",
    "loop",
    "break",
    "return",
    "0",
    "1",
    "-1",
    "2.5",
    "1e30",
    "0.0",
    "1e-30",
    "2147483647",
    "\"str\"",
    "'c'",
    "true",
    "false",
    "sphere",
    "box",
    "round_box",
    "plane",
    "capsule",
    "cylinder",
    "cylinder_x",
    "torus",
    "cone",
    "union_all",
    "smooth_union",
    "smooth_subtract",
    "add",
    "camera",
    "path",
    "quality",
    "fog",
    "sun",
    "background",
    "at",
    "rotate_z",
    "scale",
    "scale_xyz",
    "repeat",
    "mirror",
    "color",
    "glow",
    "color_hex",
    "pos",
    "look_at",
    "fov",
    "max_steps",
    "eps_scale",
    "to_float",
    "to_int",
    "sqrt",
    "PI",
    "\n",
];

fn limits() -> Limits {
    Limits {
        max_operations: 200_000,
        max_seconds: 0.5,
        ..Limits::default()
    }
}

/// Run one input; panics (failing the case) unless it loads or fails with a clean placed error.
fn check_input(src: &str, ok: &AtomicUsize, err: &AtomicUsize) -> Result<(), TestCaseError> {
    match load_str_with(src, "fuzz.rhai", &limits()) {
        Ok(_) => {
            ok.fetch_add(1, Ordering::Relaxed);
        }
        Err(e) => {
            let shown = e.to_string();
            prop_assert!(
                is_file_line_col(&shown),
                "not file:line:col: {shown}\n{src}"
            );
            prop_assert!(
                !e.message.contains("internal error"),
                "panic inside the loader: {shown}\n--- input ---\n{src}"
            );
            err.fetch_add(1, Ordering::Relaxed);
        }
    }
    Ok(())
}

fn corpus_and_levels() -> Vec<String> {
    let mut v: Vec<String> = EXPECTED
        .iter()
        .map(|e| std::fs::read_to_string(corpus_dir().join(e.0)).unwrap())
        .collect();
    for l in [
        "seed_demo.rhai",
        "colonnade.rhai",
        "city_block.rhai",
        "grotto.rhai",
    ] {
        v.push(std::fs::read_to_string(sdf_tests::level_path(l)).unwrap());
    }
    v
}

/// Token soups and mutated corpus/level files through the loader. Prints how many inputs ran.
#[test]
fn fuzzed_loader_never_panics() {
    let (ok, err) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let cfg = Config {
        cases: 1500,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner = TestRunner::new(cfg.clone());
    let soup = prop::collection::vec(prop::sample::select(TOKENS), 1..60);
    runner
        .run(&soup, |toks| check_input(&toks.join(" "), &ok, &err))
        .unwrap();

    let sources = corpus_and_levels();
    let mut runner = TestRunner::new(cfg);
    let mutation = (
        0..sources.len(),
        prop::collection::vec((any::<prop::sample::Index>(), 0u8..4, any::<u8>()), 1..8),
    );
    runner
        .run(&mutation, |(k, edits)| {
            let mut bytes = sources[k].as_bytes().to_vec();
            for (at, kind, b) in edits {
                if bytes.is_empty() {
                    bytes.push(b);
                    continue;
                }
                let i = at.index(bytes.len());
                match kind {
                    0 => bytes[i] = b, // flip a byte
                    1 => {
                        bytes.remove(i); // delete
                    }
                    2 => bytes.insert(i, b), // insert
                    _ => {
                        let j = (i + 1 + b as usize).min(bytes.len()); // duplicate a span
                        let span = bytes[i..j].to_vec();
                        bytes.splice(i..i, span);
                    }
                }
            }
            let src = String::from_utf8_lossy(&bytes).to_string();
            check_input(&src, &ok, &err)
        })
        .unwrap();
    let (ok, err) = (ok.into_inner(), err.into_inner());
    println!(
        "fuzzed the script loader with {} inputs: 0 panics, {ok} loaded, {err} clean errors",
        ok + err
    );
    assert_eq!(ok + err, 3000);
}

// ---- soak ----------------------------------------------------------------------------------------

/// SplitMix64: a tiny deterministic generator for the soak test.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// 10^4 random cameras on the colonnade at 16x9 with every method: positions anywhere in (and 20 %
/// around) the level's bounds, so many are inside columns, walls or the floor; random directions and
/// fields of view. One camera in 20 is broken (NaN/Inf position or direction, zero direction, FOV 0,
/// 180 or NaN) and must be rejected with an error. Zero panics, zero NaN or negative depths, every
/// frame sane. (Before bb72ea2, 700 of these frames had negative depths: cameras inside solids.)
#[test]
fn soak_ten_thousand_random_cameras() {
    let scene = load_level("colonnade.rhai");
    let q = Quality {
        max_steps: 64,
        ..scene.env.quality
    };
    let b = scene.finite_bounds();
    let (lo, hi) = (b.lo, b.hi);
    let pad = (hi - lo) * 0.2;
    let mut rng = Rng(0x5eed);
    let (mut rendered, mut rejected, mut hits) = (0u32, 0u32, 0u64);
    for i in 0..10_000u32 {
        let pos = DVec3::new(
            rng.range(lo.x - pad.x, hi.x + pad.x),
            rng.range(lo.y - pad.y, hi.y + pad.y),
            rng.range(lo.z - pad.z, hi.z + pad.z),
        );
        let dir = Vec3::new(
            rng.range(-1.0, 1.0) as f32,
            rng.range(-1.0, 1.0) as f32,
            rng.range(-0.9, 0.9) as f32,
        );
        let mut cam = Camera {
            position: pos,
            forward: dir.normalize_or(Vec3::Y),
            up: Vec3::Z,
            hfov_deg: rng.range(5.0, 150.0) as f32,
        };
        let broken = i % 20 == 7;
        if broken {
            match (i / 20) % 6 {
                0 => cam.position.x = f64::NAN,
                1 => cam.position.y = f64::INFINITY,
                2 => cam.forward = Vec3::new(f32::NAN, 0.0, 1.0),
                3 => cam.forward = Vec3::ZERO,
                4 => cam.hfov_deg = if i % 40 == 7 { 0.0 } else { 180.0 },
                _ => cam.hfov_deg = f32::NAN,
            }
        }
        let m = Method::ALL[(i % 4) as usize];
        match render_with(&scene, &cam, m, q, 16, 9) {
            Ok((f, st)) => {
                assert!(!broken, "camera {i} should have been rejected: {cam:?}");
                assert_sane(&f, &st, &q, m, &format!("soak camera {i}"));
                hits += f.object.iter().filter(|&&o| o != Frame::MISS).count() as u64;
                rendered += 1;
            }
            Err(e) => {
                assert!(broken, "camera {i} rejected: {e} ({cam:?})");
                assert!(!e.to_string().is_empty());
                rejected += 1;
            }
        }
    }
    println!(
        "soak: {rendered} frames rendered, {rejected} broken cameras rejected, {hits} hit pixels"
    );
    assert_eq!(rejected, 500);
    assert_eq!(rendered, 9_500);
    assert!(hits > 100_000, "suspiciously few hits: {hits}");
}
