//! `capture LEVEL`: frame-time capture along a camera path. Renders `--frames` cameras spread evenly
//! along a named path of the level (the first one by default), or replays a path file: a camera
//! recording from the game or the headless player ([`game::recording`]), every recorded view at
//! its recorded time, so a test measures the views players actually see; or a JSON keyframe path.
//! Writes one CSV row per frame (with its time `t_s`), a summary JSON (mean, median, p95, p99, max,
//! fps and the settings used) and optionally a frame-time plot with median and p99 lines. A
//! progress bar shows when stderr is a terminal. The rendering core is in [`super::frametime`].

use super::frametime::{self, CaptureSettings, FrameRecord, Summary, View};
use super::plot;
use super::render::{parse_method, parse_size, pool, save_png};
use clap::Args;
use engine::{CameraPath, Keyframe, Method, Preset, Scene};
use game::compare::{self, Budget, Change, CompareConfig, Comparison};
use game::recording::{PathFile, Recording, Sample};
use serde_json::Value;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct CaptureArgs {
    /// Level script (`levels/*.rhai`) or `proc:SEED`.
    pub level: String,
    /// Camera path of the level (default: its first path, by name).
    #[arg(long)]
    pub path: Option<String>,
    /// Camera recording (`play --record-path`) replayed at its recorded times, or a JSON keyframe
    /// path (`{"keys": [{"position", "target"}]}`), instead of a level path.
    #[arg(long, conflicts_with = "path")]
    pub path_file: Option<PathBuf>,
    /// Also write the views rendered as a camera recording (a level path becomes a path file).
    #[arg(long)]
    pub save_recording: Option<PathBuf>,
    /// sphere | relaxed | cone | cone-lerp (default: the preset's, else cone-lerp).
    #[arg(long, value_parser = parse_method)]
    pub method: Option<Method>,
    /// low | medium | high | ultra: the preset's knobs and resolution scale (default: the level's knobs).
    #[arg(long, value_parser = parse_preset)]
    pub preset: Option<Preset>,
    /// Window size, WIDTHxHEIGHT (a preset renders at its resolution scale of it).
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Frames along the path [default: 120]; of a recording, this many of its views spread evenly
    /// (default: every recorded view, at its recorded time).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Per-frame CSV output.
    #[arg(long)]
    pub csv: PathBuf,
    /// Summary JSON output.
    #[arg(long)]
    pub summary: PathBuf,
    /// Frame-time plot (PNG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also write every frame as `DIR/frame_NNNN.png`.
    #[arg(long)]
    pub frames_dir: Option<PathBuf>,
    /// Fail (exit non-zero, with a one-line verdict) when the p99 frame time exceeds this (ms).
    #[arg(long)]
    pub budget_p99_ms: Option<f64>,
    /// Fail when the median frame time exceeds this (ms).
    #[arg(long)]
    pub budget_median_ms: Option<f64>,
    /// Compare with an earlier capture's summary JSON: says whether the median moved beyond
    /// run-to-run noise (bootstrap interval of the ratio of medians); fails when slower. With
    /// `--plot`, both series are drawn on one chart.
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// Relative change of the median treated as run-to-run noise by `--baseline`, in percent.
    #[arg(long, default_value_t = 5.0)]
    pub noise_pct: f64,
    #[command(flatten)]
    pub effects: super::effects::EffectArgs,
}

pub fn parse_preset(s: &str) -> Result<Preset, String> {
    Preset::parse(s).ok_or_else(|| format!("unknown preset `{s}` (low, medium, high, ultra)"))
}

/// A capture resolved from its arguments: the scene, the views and the render settings.
pub struct Capture {
    pub scene: Scene,
    /// Name of the path (`file:NAME` for a path file, `camera` for the level camera).
    pub path_name: String,
    pub views: Vec<View>,
    pub settings: CaptureSettings,
}

/// Frames along a level or keyframe path when `--frames` is not given.
pub const DEFAULT_FRAMES: usize = 120;

/// The views a capture renders, and the name of where they came from: a path file (a recording,
/// replayed at its recorded times, or keyframes), the named level path, the first level path, or
/// (for a level without paths) its start camera held still. `frames` is how many views to take
/// along a path ([`DEFAULT_FRAMES`] if `None`); of a recording, `None` takes every recorded view
/// and `Some(n)` takes `n` of them evenly spread, each at its own recorded time.
pub fn resolve_views(
    scene: &Scene,
    name: Option<&str>,
    file: Option<&Path>,
    frames: Option<usize>,
) -> Result<(String, Vec<View>), String> {
    if frames == Some(0) {
        return Err("--frames must be at least 1".into());
    }
    let hfov = scene.env.camera.hfov_deg;
    let along = |label: String, path: &CameraPath| {
        frametime::cameras(path, frames.unwrap_or(DEFAULT_FRAMES), hfov)
            .map(|v| (label.clone(), v))
            .map_err(|e| format!("{label}: {e}"))
    };
    if let Some(file) = file {
        let label = format!("file:{}", file.display());
        return match PathFile::load(file)? {
            PathFile::Recording(rec) => Ok((label, recorded_views(&rec, frames))),
            PathFile::Keys(path) => along(label, &path),
        };
    }
    let paths = &scene.env.paths;
    match name {
        Some(n) => match paths.get(n) {
            Some(p) => along(n.to_string(), p),
            None => {
                let known: Vec<&str> = paths.keys().map(String::as_str).collect();
                Err(format!(
                    "no camera path `{n}` in the level (it has: {})",
                    known.join(", ")
                ))
            }
        },
        None => match paths.iter().next() {
            Some((n, p)) => along(n.clone(), p),
            None => {
                let c = scene.env.camera;
                let key = Keyframe {
                    position: c.position,
                    target: c.position + c.forward.as_dvec3(),
                };
                along("camera".into(), &CameraPath { keys: vec![key] })
            }
        },
    }
}

/// A recording's views at their recorded times: all of them, or `frames` spread evenly by index
/// (first and last included).
pub fn recorded_views(rec: &Recording, frames: Option<usize>) -> Vec<View> {
    let all = rec.samples.iter().map(|s| View {
        t_s: s.t,
        camera: s.camera,
    });
    let n = rec.samples.len();
    match frames {
        Some(k) if k < n => {
            let pick = |i: usize| if k == 1 { 0 } else { i * (n - 1) / (k - 1) };
            let all: Vec<View> = all.collect();
            (0..k).map(|i| all[pick(i)]).collect()
        }
        _ => all.collect(),
    }
}

/// The views of a capture as a recording of `level` (for `--save-recording`).
pub fn views_as_recording(level: &str, views: &[View]) -> Recording {
    let mut rec = Recording::new(level);
    rec.samples = views
        .iter()
        .map(|v| Sample {
            t: v.t_s,
            camera: v.camera,
        })
        .collect();
    rec
}

impl Capture {
    pub fn from_args(args: &CaptureArgs) -> Result<Capture, String> {
        let scene = crate::level::load(&args.level)?;
        let (path_name, views) = resolve_views(
            &scene,
            args.path.as_deref(),
            args.path_file.as_deref(),
            args.frames,
        )
        .map_err(|e| format!("{}: {e}", args.level))?;
        let base = scene.env.quality;
        let (method, quality, scale) = match args.preset {
            Some(p) => (p.method(), p.apply(base), p.resolution_scale()),
            None => (Method::ConeLerp, base, 1.0),
        };
        let scaled = |v: u32| ((v as f32 * scale).round() as u32).max(1);
        let settings = CaptureSettings {
            method: args.method.unwrap_or(method),
            quality,
            effects: args.effects.choice().resolve(&scene, args.preset),
            width: scaled(args.size.0),
            height: scaled(args.size.1),
        };
        Ok(Capture {
            scene,
            path_name,
            views,
            settings,
        })
    }
}

/// The frame-time series of a baseline summary, for the plot beside the new one.
pub struct BaselineSeries<'a> {
    pub frame_ms: &'a [f64],
    pub median_ms: f64,
}

/// The frame-time plot: ms per frame, with the median and p99 as horizontal lines; with a
/// baseline, its series and median in grey on the same axes.
pub fn plot_frame_times(
    path: &Path,
    records: &[FrameRecord],
    s: &Summary,
    title: &str,
    baseline: Option<&BaselineSeries>,
) -> Result<(), String> {
    use plotters::prelude::*;
    let base_n = baseline.map_or(0, |b| b.frame_ms.len());
    let n = records.len().max(base_n).max(2) as f64;
    let base_max = baseline.map_or(0.0, |b| b.frame_ms.iter().copied().fold(0.0, f64::max));
    let top = s.max_ms.max(s.p99_ms).max(base_max).max(1e-3) * 1.15;
    let axes = plot::Axes {
        title,
        x_label: "frame",
        y_label: "frame time (ms)",
        x: 0.0..(n - 1.0),
        y: 0.0..top,
    };
    let (median, p99) = (RGBColor(220, 120, 0), RGBColor(200, 0, 0));
    let grey = RGBColor(150, 150, 150);
    let mut legend = vec![
        (BLUE, "frame time".to_string()),
        (median, format!("median {:.2} ms", s.median_ms)),
        (p99, format!("p99 {:.2} ms", s.p99_ms)),
    ];
    if let Some(b) = baseline {
        legend.push((grey, format!("baseline, median {:.2} ms", b.median_ms)));
    }
    plot::chart(path, (960, 480), &axes, &legend, |c| {
        let e = |e: DrawingAreaErrorKind<_>| format!("{}: cannot draw: {e}", path.display());
        if let Some(b) = baseline {
            let pts = b.frame_ms.iter().enumerate().map(|(i, &v)| (i as f64, v));
            c.draw_series(LineSeries::new(pts, grey.stroke_width(2)))
                .map_err(e)?;
            c.draw_series(LineSeries::new(
                [(0.0, b.median_ms), (n - 1.0, b.median_ms)],
                grey.stroke_width(1),
            ))
            .map_err(e)?;
        }
        let pts: Vec<(f64, f64)> = records
            .iter()
            .map(|r| (r.frame as f64, r.stats.total_ms))
            .collect();
        c.draw_series(LineSeries::new(pts.iter().copied(), BLUE.stroke_width(2)))
            .map_err(e)?;
        c.draw_series(pts.iter().map(|&p| Circle::new(p, 2, BLUE.filled())))
            .map_err(e)?;
        for (v, col) in [(s.median_ms, median), (s.p99_ms, p99)] {
            c.draw_series(LineSeries::new(
                [(0.0, v), (n - 1.0, v)],
                col.stroke_width(2),
            ))
            .map_err(e)?;
        }
        Ok(())
    })
    .map_err(|e| format!("{}: {e}", path.display()))
}

/// A baseline summary: its frame times (the `frame_ms` series) and what they were rendered along.
pub struct Baseline {
    pub frame_ms: Vec<f64>,
    /// `settings.level` and `settings.path` of the baseline run.
    pub level: Option<String>,
    pub path: Option<String>,
}

/// Read a baseline summary written by `capture --summary`.
pub fn read_baseline(path: &Path) -> Result<Baseline, String> {
    let name = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{name}: cannot read the baseline: {e}"))?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| format!("{name}: not a summary JSON: {e}"))?;
    let series = v.get("frame_ms").and_then(Value::as_array).ok_or_else(|| {
        format!("{name}: no `frame_ms` series (write the baseline with `capture --summary`)")
    })?;
    let frame_ms = series
        .iter()
        .map(|x| {
            x.as_f64()
                .ok_or_else(|| format!("{name}: `frame_ms` holds {x}, not a number"))
        })
        .collect::<Result<_, _>>()?;
    let text_of = |k: &str| v["settings"][k].as_str().map(String::from);
    Ok(Baseline {
        frame_ms,
        level: text_of("level"),
        path: text_of("path"),
    })
}

pub fn run(args: &CaptureArgs) -> Result<(), String> {
    let budget = Budget {
        p99_ms: args.budget_p99_ms,
        median_ms: args.budget_median_ms,
    };
    budget.validate()?;
    let compare_cfg = CompareConfig {
        noise: args.noise_pct / 100.0,
        ..CompareConfig::default()
    };
    if !(args.noise_pct.is_finite() && (0.0..100.0).contains(&args.noise_pct)) {
        return Err(format!(
            "--noise-pct must be in [0, 100), got {}",
            args.noise_pct
        ));
    }
    // Read the baseline before the long run, so a bad file fails at once.
    let baseline = args.baseline.as_deref().map(read_baseline).transpose()?;
    let cap = Capture::from_args(args)?;
    if let Some(p) = &args.save_recording {
        views_as_recording(&args.level, &cap.views).save(p)?;
    }
    let pool = pool(args.threads)?;
    if let Some(dir) = &args.frames_dir {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let bar = super::progress(cap.views.len() as u64, "frames");
    let mut save_err = None;
    let records = pool.install(|| {
        frametime::capture(&cap.scene, &cap.views, &cap.settings, |rec, frame| {
            if let Some(b) = &bar {
                b.set_message(format!("{:.1} ms", rec.stats.total_ms));
                b.inc(1);
            }
            if let Some(dir) = &args.frames_dir {
                if let Err(e) = save_png(frame, &dir.join(format!("frame_{:04}.png", rec.frame))) {
                    save_err.get_or_insert(e);
                }
            }
        })
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let records = records.map_err(|e| format!("{}: {e}", args.level))?;
    if let Some(e) = save_err {
        return Err(e);
    }
    let summary = Summary::of(&records);
    let mut settings = frametime::settings_json(&cap.settings, pool.current_num_threads());
    settings["level"] = args.level.clone().into();
    settings["path"] = cap.path_name.clone().into();
    settings["preset"] = args.preset.map(|p| p.name()).into();
    settings["window_width"] = args.size.0.into();
    settings["window_height"] = args.size.1.into();
    let frame_ms: Vec<f64> = records.iter().map(|r| r.stats.total_ms).collect();
    let mut json = summary.to_json(settings);
    json["frame_ms"] = frame_ms.clone().into();
    let mut failures = Vec::new();
    let mut verdicts = Vec::new();
    if budget.is_set() {
        let v = budget.check(summary.p99_ms, summary.median_ms);
        json["budget"] = budget.to_json(&v);
        if !v.passed {
            failures.push(v.line.clone());
        }
        verdicts.push(v.line);
    }
    let comparison: Option<Comparison> = match &baseline {
        Some(old) => {
            // Same level, path and frame count: frame i shows the same view in both runs.
            let paired = old.level.as_deref() == Some(args.level.as_str())
                && old.path.as_deref() == Some(cap.path_name.as_str())
                && old.frame_ms.len() == frame_ms.len();
            let cfg = CompareConfig {
                paired,
                ..compare_cfg
            };
            Some(
                compare::compare(&old.frame_ms, &frame_ms, &cfg)
                    .map_err(|e| format!("--baseline: {e}"))?,
            )
        }
        None => None,
    };
    if let (Some(c), Some(p)) = (&comparison, &args.baseline) {
        json["baseline"] = c.to_json(&p.display().to_string());
        if c.change == Change::Slower {
            failures.push(c.line());
        }
        verdicts.push(c.line());
    }
    let write = |p: &Path, text: String| {
        std::fs::write(p, text).map_err(|e| format!("{}: cannot write: {e}", p.display()))
    };
    write(&args.csv, frametime::to_csv(&records))?;
    write(
        &args.summary,
        serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?,
    )?;
    if let Some(p) = &args.plot {
        let title = format!(
            "{} {} {}x{}",
            args.level, cap.settings.method, cap.settings.width, cap.settings.height
        );
        let base = baseline.as_ref().map(|b| BaselineSeries {
            frame_ms: &b.frame_ms,
            median_ms: compare::median(&b.frame_ms),
        });
        plot_frame_times(p, &records, &summary, &title, base.as_ref())?;
    }
    println!(
        "{} ({}) {} {}x{} threads={} frames={}: median {:.2} ms ({:.1} fps), p95 {:.2}, p99 {:.2}, max {:.2} ms, {:.3} evals/pixel",
        args.level,
        cap.path_name,
        cap.settings.method,
        cap.settings.width,
        cap.settings.height,
        pool.current_num_threads(),
        summary.frames,
        summary.median_ms,
        summary.fps_median,
        summary.p95_ms,
        summary.p99_ms,
        summary.max_ms,
        summary.mean_evals_per_pixel,
    );
    for v in &verdicts {
        println!("{v}");
    }
    match failures.len() {
        0 => Ok(()),
        _ => Err(failures.join("\n")),
    }
}
