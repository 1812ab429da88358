//! `render LEVEL`: render frames headlessly from the level's camera, write a PNG and a stats JSON.
//!
//! Frame `i` shows the level's movers at time `i / 60` s (`--freeze` holds them at 0), each frame's
//! mover update timed apart from its render. `--carves N` first applies `N` seeded carves aimed
//! at what the camera sees ([`super::carves`]) and reports their update times.

use super::effects::EffectArgs;
use super::metrics::median;
use clap::Args;
use engine::{render, DebugView, Frame, Method, Preset, RenderSettings, Stats};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Level script (`levels/*.rhai`) or `proc:SEED`.
    pub level: String,
    /// sphere | relaxed | cone | cone-lerp (default: the preset's, else cone-lerp).
    #[arg(long, value_parser = parse_method)]
    pub method: Option<Method>,
    /// low | medium | high | ultra: the preset's knobs and effects at the size given (default:
    /// the level's knobs).
    #[arg(long, value_parser = super::capture::parse_preset)]
    pub preset: Option<Preset>,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Frames to render (timings are reported per frame).
    #[arg(long, default_value_t = 1)]
    pub frames: usize,
    /// Write the last frame as PNG.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Debug view instead of shading: steps | patches | normals | objects.
    #[arg(long, value_parser = parse_debug)]
    pub debug: Option<DebugView>,
    /// Prune objects cell by cell (on) or run every object's whole tape (off): the images are
    /// the same, the speed is not.
    #[arg(long, default_value = "on", value_parser = parse_switch, action = clap::ArgAction::Set)]
    pub prune: bool,
    #[command(flatten)]
    pub effects: EffectArgs,
    /// Render N×N samples per pixel (at N times the size) and box-filter them down in linear
    /// light: the reference image for accuracy, not a way to play.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub supersample: u32,
    /// Hold every mover at time 0 (else frame `i` is at `i / 60` s).
    #[arg(long)]
    pub freeze: bool,
    /// Seeded carves aimed at what the level camera sees, applied before timing.
    #[arg(long, default_value_t = 0)]
    pub carves: usize,
    #[arg(long, default_value_t = 1)]
    pub carve_seed: u64,
    /// Radius of those carves (m); the game's carving tool's by default.
    #[arg(long, default_value_t = crate::sim::tool::CARVE_RADIUS)]
    pub carve_radius: f32,
}

/// `on` or `off`.
pub fn parse_switch(s: &str) -> Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err(format!("expected on or off, got {s:?}")),
    }
}

pub fn parse_debug(s: &str) -> Result<DebugView, String> {
    Ok(match s {
        "shaded" => DebugView::Shaded,
        "steps" => DebugView::Steps,
        "patches" => DebugView::Patches,
        "normals" => DebugView::Normals,
        "objects" => DebugView::Objects,
        _ => {
            return Err(format!(
                "unknown debug view `{s}` (shaded, steps, patches, normals, objects)"
            ))
        }
    })
}

pub fn parse_method(s: &str) -> Result<Method, String> {
    Method::parse(s)
        .ok_or_else(|| format!("unknown method `{s}` (sphere, relaxed, cone, cone-lerp)"))
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let err = || format!("size must look like 1280x720, got `{s}`");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(err)?;
    let w: u32 = w.trim().parse().map_err(|_| err())?;
    let h: u32 = h.trim().parse().map_err(|_| err())?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!(
            "size must be between 1x1 and 16384x16384, got {w}x{h}"
        ));
    }
    Ok((w, h))
}

/// A rayon pool with `threads` workers (all cores if `None`).
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, String> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err("--threads must be at least 1".into());
        }
        b = b.num_threads(n);
    }
    b.build()
        .map_err(|e| format!("cannot start worker threads: {e}"))
}

/// Write a frame as PNG.
pub fn save_png(frame: &Frame, path: &std::path::Path) -> Result<(), String> {
    image::save_buffer(
        path,
        &frame.rgba,
        frame.width,
        frame.height,
        image::ColorType::Rgba8,
    )
    .map_err(|e| format!("{}: cannot write PNG: {e}", path.display()))
}

pub fn run(args: &RenderArgs) -> Result<(), String> {
    if args.frames == 0 {
        return Err("--frames must be at least 1".into());
    }
    let mut scene = crate::level::load(&args.level)?.with_pruning(args.prune);
    let pool = pool(args.threads)?;
    let base = scene.env.quality;
    let method = args
        .method
        .unwrap_or(args.preset.map_or(Method::ConeLerp, Preset::method));
    let camera = scene.env.camera;
    let carve_ms = if args.carves > 0 {
        let t = super::carves::carve_visible(
            &mut scene,
            &camera,
            args.carves,
            args.carve_seed,
            args.carve_radius,
        )?;
        let (med, p99) = (median(&t), super::metrics::percentile(&t, 99.0));
        let max = t.iter().copied().fold(0.0, f64::max);
        println!(
            "{} carves: update median {med:.3} ms, p99 {p99:.3} ms, max {max:.3} ms; {} objects now",
            t.len(),
            scene.objects().len()
        );
        t
    } else {
        Vec::new()
    };
    let settings = RenderSettings {
        method,
        quality: args.preset.map_or(base, |p| p.apply(base)),
        debug: args.debug.unwrap_or_default(),
        effects: args.effects.choice().resolve(&scene, args.preset),
    };
    // The image is all this tool writes out.
    let n = args.supersample;
    let mut frame = Frame::image_only(args.size.0 * n, args.size.1 * n);
    let mut all: Vec<Stats> = Vec::with_capacity(args.frames);
    let mut move_ms = Vec::with_capacity(args.frames);
    for i in 0..args.frames {
        if !args.freeze {
            let start = std::time::Instant::now();
            scene.set_time(i as f64 / 60.0);
            move_ms.push(start.elapsed().as_secs_f64() * 1e3);
        }
        let s = pool
            .install(|| render(&scene, &camera, &settings, &mut frame))
            .map_err(|e| format!("{}: {e}", args.level))?;
        all.push(s);
    }
    let ms: Vec<f64> = all.iter().map(|s| s.total_ms).collect();
    let last = all[all.len() - 1];
    let med = median(&ms);
    println!(
        "{} {} {} {}x{} threads={} frames={}: median {:.2} ms, {:.3} SDF evals/pixel, {:.3} steps/pixel, {:.1}% interpolated, {} of {} objects visible",
        args.level,
        method,
        settings.effects.describe(),
        args.size.0,
        args.size.1,
        last.threads,
        args.frames,
        med,
        last.evals_per_pixel(),
        last.steps_per_pixel(),
        100.0 * last.interpolated_pixels as f64 / last.pixels as f64,
        last.visible_objects,
        last.scene_objects,
    );
    let cells = scene.pruning_stats();
    if cells.grids > 0 {
        println!(
            "pruned cells: {} of {} built over {} objects, {} distinct pruned tapes",
            cells.built, cells.cells, cells.grids, cells.variants
        );
    }
    if let Some(out) = &args.out {
        if n > 1 {
            let small = super::metrics::downsample(&frame, n, scene.env.lighting.srgb);
            save_png(&small, out)?;
        } else {
            save_png(&frame, out)?;
        }
    }
    if let Some(path) = &args.stats {
        let stage = |f: fn(&Stats) -> f64| all.iter().map(f).collect::<Vec<_>>();
        let (cull, march, shade) = (
            stage(|s| s.cull_ms),
            stage(|s| s.march_ms),
            stage(|s| s.shade_ms),
        );
        let json = serde_json::json!({
            "level": args.level,
            "method": method.name(),
            "preset": args.preset.map(|p| p.name()),
            "effects": settings.effects,
            "width": args.size.0,
            "height": args.size.1,
            "threads": last.threads,
            "frames": args.frames,
            "frame_ms": ms,
            "frame_ms_median": med,
            "cull_ms": cull,
            "march_ms": march,
            "shade_ms": shade,
            "cull_ms_median": median(&cull),
            "march_ms_median": median(&march),
            "shade_ms_median": median(&shade),
            "sdf_evals_per_pixel": last.evals_per_pixel(),
            "steps_per_pixel": last.steps_per_pixel(),
            "interpolated_fraction": last.interpolated_pixels as f64 / last.pixels as f64,
            "traced_fraction": last.traced_pixels as f64 / last.pixels as f64,
            "visible_objects": last.visible_objects,
            "scene_objects": last.scene_objects,
            "movers": scene.movers().len(),
            "frozen": args.freeze,
            "move_ms": move_ms,
            "carves": carve_ms.len(),
            "carve_update_ms": carve_ms,
            "carve_update_ms_median": if carve_ms.is_empty() { 0.0 } else { median(&carve_ms) },
        });
        std::fs::write(path, serde_json::to_string_pretty(&json).unwrap())
            .map_err(|e| format!("{}: cannot write stats: {e}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_json_holds_the_contract_keys_and_one_time_per_frame_and_stage() {
        let dir = std::env::temp_dir().join(format!("render-stats-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let level = dir.join("ball.rhai");
        std::fs::write(
            &level,
            "add(sphere(1.0));\ncamera(#{ pos: [0, -5, 0], look_at: [0, 0, 0], fov: 60 });\n",
        )
        .unwrap();
        let stats = dir.join("s.json");
        let args = RenderArgs {
            level: level.display().to_string(),
            method: Some(Method::Cone),
            preset: None,
            size: (48, 27),
            threads: Some(2),
            frames: 3,
            out: None,
            stats: Some(stats.clone()),
            debug: None,
            prune: true,
            freeze: false,
            carves: 0,
            carve_seed: 1,
            carve_radius: 1.0,
            effects: EffectArgs::default(),
            supersample: 1,
        };
        run(&args).unwrap();
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(s["method"], "cone");
        assert_eq!(
            (s["width"].as_u64(), s["height"].as_u64()),
            (Some(48), Some(27))
        );
        assert_eq!(
            (s["threads"].as_u64(), s["frames"].as_u64()),
            (Some(2), Some(3))
        );
        assert!(s["sdf_evals_per_pixel"].as_f64().unwrap() > 0.0);
        for key in ["frame_ms", "cull_ms", "march_ms", "shade_ms"] {
            let times: Vec<f64> = s[key]
                .as_array()
                .unwrap_or_else(|| panic!("{key} is not an array"))
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(times.len(), 3, "{key}");
            // Of three values, the median is the middle one.
            let mut sorted = times.clone();
            sorted.sort_by(f64::total_cmp);
            let median = s[format!("{key}_median")].as_f64().unwrap();
            assert_eq!(median, sorted[1], "{key}: {times:?}");
        }
        // Every frame took time, and its stages are parts of it.
        let at = |key: &str, i: usize| s[key][i].as_f64().unwrap();
        for i in 0..3 {
            let stages = at("cull_ms", i) + at("march_ms", i) + at("shade_ms", i);
            assert!(at("frame_ms", i) > 0.0, "frame {i}: {s}");
            assert!(stages <= at("frame_ms", i), "frame {i}: {s}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
