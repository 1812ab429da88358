//! The engine-only core of the `capture` tool: the views to render (cameras sampled along a path, or
//! a recording's cameras at their recorded times), one render per view with its [`Stats`] and an
//! image hash, the summary statistics (mean, median, p95, p99, max) and the CSV and JSON they are
//! written as. No terminal, plotting or argument parsing lives here, so the `tests` crate
//! includes this file (with `metrics.rs` next to it) and checks captures through the same code the
//! tool runs.

// Shared with the `tests` crate, which uses a different subset of these items.
#![allow(dead_code)]

use super::metrics::{median, percentile};
use engine::{render, Camera, CameraPath, Frame, Method, Quality, RenderSettings, Scene, Stats};
use serde_json::{json, Value};
use std::fmt::Write as _;

/// What one capture renders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureSettings {
    pub method: Method,
    pub quality: Quality,
    /// Shadows, occlusion and anti-aliasing.
    pub effects: engine::Effects,
    /// Size of the rendered image.
    pub width: u32,
    pub height: u32,
}

/// One view to render: a camera and the time it is shown at, in seconds from the first view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub t_s: f64,
    pub camera: Camera,
}

/// The frame rate at which a level path's views are timed (`t_s = i / PATH_FPS`).
pub const PATH_FPS: f64 = 60.0;

/// One rendered frame of a capture.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameRecord {
    pub frame: usize,
    /// When the view is shown, in seconds from the first one.
    pub t_s: f64,
    pub camera: Camera,
    pub stats: Stats,
    /// FNV-1a hash of the frame's RGBA, depth and object buffers.
    pub image_hash: u64,
}

/// `frames` cameras at equal steps of the path parameter, first and last key included, timed at
/// [`PATH_FPS`].
pub fn cameras(path: &CameraPath, frames: usize, hfov_deg: f32) -> Result<Vec<View>, String> {
    if frames == 0 {
        return Err("a capture needs at least one frame".into());
    }
    if path.keys.is_empty() {
        return Err("the camera path has no keyframes".into());
    }
    (0..frames)
        .map(|i| {
            let u = if frames == 1 {
                0.0
            } else {
                i as f64 / (frames - 1) as f64
            };
            let cam = path
                .sample(u, hfov_deg)
                .ok_or_else(|| "the camera path has no keyframes".to_string())?;
            cam.validate()
                .map_err(|e| format!("camera {i} of the path: {e}"))?;
            Ok(View {
                t_s: i as f64 / PATH_FPS,
                camera: cam,
            })
        })
        .collect()
}

/// 64-bit FNV-1a of everything a frame holds.
pub fn frame_hash(frame: &Frame) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(&frame.width.to_le_bytes());
    eat(&frame.height.to_le_bytes());
    eat(&frame.rgba);
    for d in &frame.depth {
        eat(&d.to_bits().to_le_bytes());
    }
    for o in &frame.object {
        eat(&o.to_le_bytes());
    }
    h
}

/// Render `scene` from each view on the current rayon pool; `on_frame` sees every record and image.
pub fn capture(
    scene: &Scene,
    views: &[View],
    settings: &CaptureSettings,
    mut on_frame: impl FnMut(&FrameRecord, &Frame),
) -> Result<Vec<FrameRecord>, String> {
    let rs = RenderSettings {
        method: settings.method,
        quality: settings.quality,
        effects: settings.effects,
        ..RenderSettings::default()
    };
    let mut frame = Frame::new(settings.width, settings.height);
    let mut out = Vec::with_capacity(views.len());
    for (i, view) in views.iter().enumerate() {
        let stats =
            render(scene, &view.camera, &rs, &mut frame).map_err(|e| format!("frame {i}: {e}"))?;
        let rec = FrameRecord {
            frame: i,
            t_s: view.t_s,
            camera: view.camera,
            stats,
            image_hash: frame_hash(&frame),
        };
        on_frame(&rec, &frame);
        out.push(rec);
    }
    Ok(out)
}

/// Frame-time statistics of a capture (milliseconds of wall time per frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    pub frames: usize,
    pub mean_ms: f64,
    pub median_ms: f64,
    pub p95_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
    /// `1000 / median_ms`.
    pub fps_median: f64,
    pub mean_evals_per_pixel: f64,
    pub max_evals_per_pixel: f64,
    pub mean_steps_per_pixel: f64,
}

impl Summary {
    pub fn of(records: &[FrameRecord]) -> Summary {
        let ms: Vec<f64> = records.iter().map(|r| r.stats.total_ms).collect();
        let epp: Vec<f64> = records.iter().map(|r| r.stats.evals_per_pixel()).collect();
        let spp: Vec<f64> = records.iter().map(|r| r.stats.steps_per_pixel()).collect();
        let n = records.len().max(1) as f64;
        let median_ms = median(&ms);
        Summary {
            frames: records.len(),
            mean_ms: ms.iter().sum::<f64>() / n,
            median_ms,
            p95_ms: percentile(&ms, 95.0),
            p99_ms: percentile(&ms, 99.0),
            max_ms: ms.iter().copied().fold(0.0, f64::max),
            fps_median: if median_ms > 0.0 {
                1000.0 / median_ms
            } else {
                0.0
            },
            mean_evals_per_pixel: epp.iter().sum::<f64>() / n,
            max_evals_per_pixel: epp.iter().copied().fold(0.0, f64::max),
            mean_steps_per_pixel: spp.iter().sum::<f64>() / n,
        }
    }

    /// The summary JSON: the statistics at the top level, `settings` (anything describing the run) under
    /// `"settings"`.
    pub fn to_json(self, settings: Value) -> Value {
        json!({
            "frames": self.frames,
            "mean_ms": self.mean_ms,
            "median_ms": self.median_ms,
            "p95_ms": self.p95_ms,
            "p99_ms": self.p99_ms,
            "max_ms": self.max_ms,
            "fps_median": self.fps_median,
            "mean_evals_per_pixel": self.mean_evals_per_pixel,
            "max_evals_per_pixel": self.max_evals_per_pixel,
            "mean_steps_per_pixel": self.mean_steps_per_pixel,
            "settings": settings,
        })
    }
}

/// The settings part of the summary JSON.
pub fn settings_json(settings: &CaptureSettings, threads: usize) -> Value {
    json!({
        "method": settings.method.name(),
        "effects": settings.effects,
        "width": settings.width,
        "height": settings.height,
        "threads": threads,
        "quality": serde_json::to_value(settings.quality).unwrap_or(Value::Null),
    })
}

/// Column names of the capture CSV, in order.
pub const CSV_COLUMNS: [&str; 12] = [
    "frame",
    "t_s",
    "ms",
    "cull_ms",
    "march_ms",
    "shade_ms",
    "evals_per_pixel",
    "steps_per_pixel",
    "cam_x",
    "cam_y",
    "cam_z",
    "image_hash",
];

/// The capture as CSV: a header line, then one line per frame.
pub fn to_csv(records: &[FrameRecord]) -> String {
    let mut s = CSV_COLUMNS.join(",");
    s.push('\n');
    for r in records {
        let p = r.camera.position;
        let _ = writeln!(
            s,
            "{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{},{:016x}",
            r.frame,
            r.t_s,
            r.stats.total_ms,
            r.stats.cull_ms,
            r.stats.march_ms,
            r.stats.shade_ms,
            r.stats.evals_per_pixel(),
            r.stats.steps_per_pixel(),
            p.x,
            p.y,
            p.z,
            r.image_hash
        );
    }
    s
}
