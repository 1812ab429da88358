//! Cross-crate test helpers (see `tests/*.rs`): loading the shipped levels, rendering with a chosen
//! method and quality, the tight reference, and the checks every extreme case shares (no NaN depth,
//! hit ⇔ finite depth, bounded steps and evaluations, silhouette comparisons).
//!
//! The `game` crate is a binary, so its engine-only tool cores are compiled into this crate from their
//! source files: [`metrics`] (PSNR, silhouette mismatch, depth error, Pareto front) and [`frametime`]
//! (the capture loop, summary, CSV and JSON) are the very code `game capture` and `game tradeoff` run.

#[path = "../../game/src/tools/metrics.rs"]
pub mod metrics;

#[path = "../../game/src/tools/frametime.rs"]
pub mod frametime;

pub mod prerequisite;

use engine::render::RenderError;
use engine::{render, Camera, Frame, Method, Quality, RenderSettings, Scene, Stats};
use std::path::PathBuf;

/// Path of a file in the workspace's `levels/` directory.
pub fn level_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../levels")
        .join(name)
}

/// Load a shipped level (panics with the script error if it does not load).
pub fn load_level(name: &str) -> Scene {
    engine::script::load_file(&level_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// Render one frame of `w × h` pixels on the current rayon pool.
pub fn render_with(
    scene: &Scene,
    camera: &Camera,
    method: Method,
    quality: Quality,
    w: u32,
    h: u32,
) -> Result<(Frame, Stats), RenderError> {
    let mut frame = Frame::new(w, h);
    let settings = RenderSettings {
        method,
        quality,
        ..RenderSettings::default()
    };
    let stats = render(scene, camera, &settings, &mut frame)?;
    Ok((frame, stats))
}

/// The tight reference knobs (as in `game tradeoff`): per-pixel sphere tracing with `eps_scale` 0.25,
/// `eps_min` at most 1e-5 and 2000 steps.
pub fn tight(base: Quality) -> Quality {
    Quality {
        eps_scale: 0.25,
        eps_min: base.eps_min.min(1e-5),
        max_steps: 2000,
        ..base
    }
}

/// Render the tight reference of a view.
pub fn reference(scene: &Scene, camera: &Camera, base: Quality, w: u32, h: u32) -> Frame {
    render_with(scene, camera, Method::Sphere, tight(base), w, h)
        .expect("reference renders")
        .0
}

/// Quad levels a pixel can belong to in a tile of side `tile` (the 1x1 level included).
pub fn levels(tile: u32) -> u64 {
    (32 - (tile.max(1) - 1).leading_zeros()) as u64 + 1
}

/// The most marching steps a frame may take: `max_steps` per pixel ray, and for cone methods also per
/// quad at each level (at most `pixels` quads per level).
pub fn step_bound(pixels: u64, quality: &Quality, method: Method) -> u64 {
    let q = quality.sanitized();
    let per = q.max_steps as u64;
    match method {
        Method::Sphere | Method::Relaxed => pixels * per,
        Method::Cone | Method::ConeLerp => pixels * per * levels(q.tile),
    }
}

/// Checks every rendered frame must pass: sizes match, no NaN depth, a pixel hits iff its depth is
/// finite (and then non-negative), steps within [`step_bound`], evaluations at most four per step (a
/// packet evaluation counts its four lanes and advances at least one ray a step) plus six per pixel
/// (normal probes: three per pixel, or twelve for a packet of at least two pixels) plus one per quad
/// (the occlusion probe), every hit pixel brighter than black (a NaN normal would shade it black: the
/// levels used have ambient > 0), alpha 255.
pub fn assert_sane(frame: &Frame, stats: &Stats, quality: &Quality, method: Method, what: &str) {
    let n = frame.width as usize * frame.height as usize;
    assert_eq!(frame.depth.len(), n, "{what}: depth size");
    assert_eq!(frame.object.len(), n, "{what}: object size");
    assert_eq!(frame.rgba.len(), 4 * n, "{what}: rgba size");
    assert_eq!(stats.pixels, n as u64, "{what}: pixel count");
    for i in 0..n {
        let d = frame.depth[i];
        assert!(!d.is_nan(), "{what}: NaN depth at pixel {i}");
        let hit = frame.object[i] != Frame::MISS;
        assert_eq!(
            hit,
            d.is_finite(),
            "{what}: pixel {i} object {} depth {d}",
            frame.object[i]
        );
        if hit {
            assert!(d >= 0.0, "{what}: negative depth {d} at {i}");
        } else {
            assert_eq!(d, f32::INFINITY, "{what}: miss with depth {d} at {i}");
        }
        assert_eq!(frame.rgba[4 * i + 3], 255, "{what}: alpha at {i}");
    }
    let bound = step_bound(stats.pixels, quality, method);
    assert!(
        stats.steps <= bound,
        "{what}: {} steps > bound {bound}",
        stats.steps
    );
    let quads = stats.pixels * levels(quality.sanitized().tile);
    assert!(
        stats.evals <= 4 * stats.steps + 6 * stats.pixels + quads,
        "{what}: {} evals for {} steps",
        stats.evals,
        stats.steps
    );
}

/// Every hit pixel of `frame` is lit at least this much in its brightest channel (ambient floor of a
/// material whose brightest channel is at least `min_channel`).
pub fn assert_lit(frame: &Frame, ambient: f32, min_channel: f32, what: &str) {
    let floor = (255.0 * ambient * min_channel) as u8;
    for (i, px) in frame.rgba.chunks_exact(4).enumerate() {
        if frame.object[i] != Frame::MISS {
            let m = px[0].max(px[1]).max(px[2]) as u32;
            assert!(
                m + 1 >= floor as u32,
                "{what}: hit pixel {i} is too dark ({px:?}, floor {floor}): NaN or zero normal?"
            );
        }
    }
}

/// Is pixel `i` of a `w × h` hit mask within `r` pixels (Chebyshev) of a pixel with the other status?
pub fn near_edge(object: &[u32], w: u32, h: u32, i: usize, r: i64) -> bool {
    let (x, y) = ((i % w as usize) as i64, (i / w as usize) as i64);
    let hit = object[i] != Frame::MISS;
    for dy in -r..=r {
        for dx in -r..=r {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                continue;
            }
            let j = (ny * w as i64 + nx) as usize;
            if (object[j] != Frame::MISS) != hit {
                return true;
            }
        }
    }
    false
}

/// Is pixel `i` within `r` pixels (Chebyshev) of a pixel showing a different object (or hit/miss)?
pub fn near_id_edge(object: &[u32], w: u32, h: u32, i: usize, r: i64) -> bool {
    let (x, y) = ((i % w as usize) as i64, (i / w as usize) as i64);
    for dy in -r..=r {
        for dx in -r..=r {
            let (nx, ny) = (x + dx, y + dy);
            if nx >= 0
                && ny >= 0
                && nx < w as i64
                && ny < h as i64
                && object[(ny * w as i64 + nx) as usize] != object[i]
            {
                return true;
            }
        }
    }
    false
}

/// Pixels whose hit/miss differs between `a` and `b` and that are *not* within `r` pixels of a silhouette
/// edge of `b` (the reference).
pub fn mismatch_off_edge(a: &Frame, b: &Frame, r: i64) -> usize {
    assert_eq!((a.width, a.height), (b.width, b.height));
    (0..a.object.len())
        .filter(|&i| (a.object[i] == Frame::MISS) != (b.object[i] == Frame::MISS))
        .filter(|&i| !near_edge(&b.object, b.width, b.height, i, r))
        .count()
}

/// Pixels hit in the reference `b` but missed in `a` (holes), and those not within `r` pixels of an edge.
pub fn holes(a: &Frame, b: &Frame, r: i64) -> (usize, usize) {
    let all: Vec<usize> = (0..a.object.len())
        .filter(|&i| a.object[i] == Frame::MISS && b.object[i] != Frame::MISS)
        .collect();
    let off = all
        .iter()
        .filter(|&&i| !near_edge(&b.object, b.width, b.height, i, r))
        .count();
    (all.len(), off)
}

/// Fraction (0..1) of pixels whose hit/miss differs.
pub fn mismatch_fraction(a: &Frame, b: &Frame) -> f64 {
    metrics::silhouette_mismatch(&a.object, &b.object) as f64 / a.object.len().max(1) as f64
}

/// A rayon pool of `n` threads.
pub fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .expect("thread pool")
}

/// Does `s` look like `file:line:col: message` (file non-empty, line and column numbers, a message)?
pub fn is_file_line_col(s: &str) -> bool {
    static RE: std::sync::OnceLock<regex::Regex> = std::sync::OnceLock::new();
    RE.get_or_init(|| regex::Regex::new(r"^(?s)[^\n]+?:\d+:\d+: \S.*$").expect("regex"))
        .is_match(s)
}
