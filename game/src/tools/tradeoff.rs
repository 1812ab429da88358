//! `tradeoff LEVEL --out DIR`: the speed–accuracy sweep. Every method is rendered along the level's
//! camera path at its default knobs and with one knob at a time swept (hit-epsilon scale, max steps,
//! over-relaxation, patch size, patch normal threshold, resolution scale), plus the four presets, and
//! each frame is compared with a tight reference (per-pixel sphere tracing, `eps_scale` 0.25, `eps_min`
//! 1e-5, 2000 steps, per-pixel normals): PSNR, silhouette mismatch, relative depth error, evaluations
//! per pixel and median frame time. The report (CSV, Markdown, Pareto plot) is written by
//! [`super::tradeoff_report`].

use super::capture::resolve_views;

use super::metrics::{self, DepthError};
use super::render::{parse_size, pool};
use super::tradeoff_report::{self, Row};
use clap::Args;
use engine::{render, Camera, Effects, Frame, Method, Preset, Quality, RenderSettings, Scene};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct TradeoffArgs {
    /// Level script (`levels/*.rhai`) or `proc:SEED`.
    pub level: String,
    /// Camera path of the level (default: its first path).
    #[arg(long)]
    pub path: Option<String>,
    /// Camera recording (`play --record-path`; this many of its views spread evenly) or JSON keyframe
    /// path, instead of a level path.
    #[arg(long, conflicts_with = "path")]
    pub path_file: Option<PathBuf>,
    /// Output directory for report.csv, report.md and pareto.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Frames along the path.
    #[arg(long, default_value_t = 8)]
    pub frames: usize,
    /// Image size, WIDTHxHEIGHT (resolution-scaled configurations are upscaled to it).
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Renders of each frame; the fastest counts (reduces noise on a busy machine).
    #[arg(long, default_value_t = 1)]
    pub repeats: usize,
    /// Sweep only the ends and middle of each knob (about half the configurations).
    #[arg(long)]
    pub quick: bool,
    /// Samples per pixel of the reference, N×N (rendered at N times the size and box-filtered in
    /// linear light): the true image configurations are measured against.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub reference_supersample: u32,
    #[command(flatten)]
    pub effects: super::effects::EffectArgs,
}

/// One configuration of the sweep.
#[derive(Clone, Debug)]
pub struct Config {
    pub method: Method,
    /// Which knob differs from the level's defaults (`default`, `preset`, or a knob name).
    pub knob: &'static str,
    /// The knob's value (the preset's index for `preset`).
    pub value: f64,
    /// Text for the tables (`0.5`, `high`, …).
    pub label: String,
    pub quality: Quality,
    /// Shadows, occlusion and anti-aliasing.
    pub effects: Effects,
    /// Fraction of the image size rendered.
    pub scale: f32,
}

/// The tight reference every configuration is compared against.
pub fn reference_quality(base: Quality) -> Quality {
    Quality {
        eps_scale: 0.25,
        eps_min: base.eps_min.min(1e-5),
        max_steps: 2000,
        ..base
    }
}

/// Every configuration of the sweep for a level whose knobs default to `base`, drawn with
/// `effects` (the level's, under the command line's switches), and with `preset(p)` for preset
/// `p`'s row; plus `cone-lerp` with each combination of effects.
pub fn configs(
    base: Quality,
    quick: bool,
    effects: Effects,
    preset: impl Fn(Preset) -> Effects,
) -> Vec<Config> {
    let pick = |v: &[f64]| -> Vec<f64> {
        if quick && v.len() > 3 {
            vec![v[0], v[v.len() / 2], v[v.len() - 1]]
        } else {
            v.to_vec()
        }
    };
    let mut out = Vec::new();
    for method in Method::ALL {
        let mut add = |knob: &'static str, value: f64, quality: Quality, scale: f32| {
            out.push(Config {
                method,
                knob,
                value,
                label: format!("{value}"),
                quality,
                effects,
                scale,
            })
        };
        add("default", 0.0, base, 1.0);
        let sweep: [(&'static str, Vec<f64>); 5] = [
            ("eps_scale", vec![0.5, 1.0, 2.0, 4.0, 8.0]),
            ("max_steps", vec![16.0, 32.0, 64.0, 128.0, 256.0]),
            ("relax_omega", vec![0.2, 0.4, 0.6, 0.8, 0.95]),
            ("patch_max", vec![0.0, 4.0, 8.0, 16.0, 32.0]),
            ("patch_normal_dot", vec![0.5, 0.8, 0.9, 0.95, 0.99]),
        ];
        for (knob, values) in sweep {
            let applies = match knob {
                "relax_omega" => method == Method::Relaxed,
                "patch_max" | "patch_normal_dot" => method == Method::ConeLerp,
                _ => true,
            };
            if !applies {
                continue;
            }
            for v in pick(&values) {
                let mut q = base;
                let current = match knob {
                    "eps_scale" => std::mem::replace(&mut q.eps_scale, v as f32) as f64,
                    "max_steps" => std::mem::replace(&mut q.max_steps, v as u32) as f64,
                    "relax_omega" => std::mem::replace(&mut q.relax_omega, v as f32) as f64,
                    "patch_max" => std::mem::replace(&mut q.patch_max, v as u32) as f64,
                    _ => std::mem::replace(&mut q.patch_normal_dot, v as f32) as f64,
                };
                if (current - v).abs() > 1e-6 {
                    add(knob, v, q, 1.0);
                }
            }
        }
        for s in pick(&[0.25, 0.5, 0.75]) {
            add("resolution", s, base, s as f32);
        }
    }
    let combos = [
        (false, false, false),
        (true, false, false),
        (false, true, false),
        (true, true, false),
        (true, true, true),
    ];
    for (i, (shadows, ao, aa)) in combos.into_iter().enumerate() {
        let e = Effects { shadows, ao, aa };
        out.push(Config {
            method: Method::ConeLerp,
            knob: "effects",
            value: i as f64,
            label: e.describe(),
            quality: base,
            effects: e,
            scale: 1.0,
        });
    }
    for (i, p) in Preset::ALL.into_iter().enumerate() {
        out.push(Config {
            method: p.method(),
            knob: "preset",
            value: i as f64,
            label: p.name().to_string(),
            quality: p.apply(base),
            effects: preset(p),
            scale: p.resolution_scale(),
        });
    }
    out
}

/// Render size of a configuration for an output of `size`.
pub fn scaled_size(size: (u32, u32), scale: f32) -> (u32, u32) {
    let f = |v: u32| ((v as f32 * scale).round() as u32).max(1);
    (f(size.0), f(size.1))
}

/// Accumulated measurements of one configuration over all frames.
#[derive(Default)]
struct Tally {
    ms: Vec<f64>,
    sq_err: f64,
    channels: u64,
    mismatched: u64,
    pixels: u64,
    depth: DepthError,
    evals: u64,
    steps: u64,
}

/// Render `cfg` from every camera and compare each frame with its reference.
fn measure(
    scene: &Scene,
    cameras: &[Camera],
    reference: &[Frame],
    cfg: &Config,
    size: (u32, u32),
    repeats: usize,
    mut tick: impl FnMut(),
) -> Result<Row, String> {
    let rs = RenderSettings {
        method: cfg.method,
        quality: cfg.quality,
        effects: cfg.effects,
        ..RenderSettings::default()
    };
    let (w, h) = scaled_size(size, cfg.scale);
    let mut frame = Frame::new(w, h);
    let mut t = Tally::default();
    for (cam, refr) in cameras.iter().zip(reference) {
        let mut best = f64::INFINITY;
        let mut stats = None;
        for _ in 0..repeats.max(1) {
            let s = render(scene, cam, &rs, &mut frame).map_err(|e| e.to_string())?;
            best = best.min(s.total_ms);
            stats = Some(s);
        }
        let s = stats.expect("at least one render");
        t.ms.push(best);
        t.evals += s.evals;
        t.steps += s.steps;
        let up = metrics::upscale_nearest(&frame, size.0, size.1);
        let (e, n) = metrics::sq_err(&up.rgba, &refr.rgba);
        t.sq_err += e;
        t.channels += n;
        t.mismatched += metrics::silhouette_mismatch(&up.object, &refr.object);
        t.pixels += up.object.len() as u64;
        t.depth.add(&up.depth, &refr.depth, true);
        tick();
    }
    let out_px = t.pixels.max(1) as f64;
    Ok(Row {
        method: cfg.method,
        knob: cfg.knob,
        value: cfg.value,
        label: cfg.label.clone(),
        render_size: (w, h),
        frames: cameras.len(),
        median_ms: metrics::median(&t.ms),
        mean_ms: t.ms.iter().sum::<f64>() / t.ms.len().max(1) as f64,
        psnr_db: metrics::psnr_from_mse(t.sq_err / t.channels.max(1) as f64),
        silhouette_pct: 100.0 * t.mismatched as f64 / out_px,
        depth_mean_rel: t.depth.mean(),
        depth_p99_rel: t.depth.percentile(99.0),
        depth_max_rel: t.depth.max,
        evals_per_pixel: t.evals as f64 / out_px,
        steps_per_pixel: t.steps as f64 / out_px,
        pareto: false,
    })
}

pub fn run(args: &TradeoffArgs) -> Result<(), String> {
    if args.frames == 0 {
        return Err("--frames must be at least 1".into());
    }
    let scene = crate::level::load(&args.level)?;
    let (path_name, views) = resolve_views(
        &scene,
        args.path.as_deref(),
        args.path_file.as_deref(),
        Some(args.frames),
    )
    .map_err(|e| format!("{}: {e}", args.level))?;
    let cameras: Vec<_> = views.iter().map(|v| v.camera).collect();
    let pool = pool(args.threads)?;
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let base = scene.env.quality;
    let ref_q = reference_quality(base);
    // The true image: every effect the level allows (its own choice, then the switches), on top
    // of per-pixel tracing and supersampling.
    let choice = args.effects.choice();
    let full = choice.resolve(&scene, Some(Preset::Ultra));
    let ref_settings = RenderSettings {
        method: Method::Sphere,
        quality: ref_q,
        effects: Effects { aa: false, ..full },
        ..RenderSettings::default()
    };
    let n = args.reference_supersample;
    let srgb = scene.env.lighting.srgb;
    let configs = configs(base, args.quick, choice.resolve(&scene, None), |p| {
        choice.resolve(&scene, Some(p))
    });
    let bar = super::progress(((configs.len() + 1) * cameras.len()) as u64, "renders");
    let (rows, ref_ms) = pool.install(|| -> Result<_, String> {
        let mut reference = Vec::with_capacity(cameras.len());
        let mut ref_ms = Vec::new();
        for cam in &cameras {
            let mut f = Frame::new(args.size.0 * n, args.size.1 * n);
            let s = render(&scene, cam, &ref_settings, &mut f).map_err(|e| e.to_string())?;
            ref_ms.push(s.total_ms);
            reference.push(metrics::downsample(&f, n, srgb));
            if let Some(b) = &bar {
                b.inc(1);
            }
        }
        let mut rows = Vec::with_capacity(configs.len());
        for cfg in &configs {
            if let Some(b) = &bar {
                b.set_message(format!("{} {} {}", cfg.method, cfg.knob, cfg.label));
            }
            rows.push(measure(
                &scene,
                &cameras,
                &reference,
                cfg,
                args.size,
                args.repeats,
                || {
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                },
            )?);
        }
        Ok((rows, metrics::median(&ref_ms)))
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let info = tradeoff_report::Info {
        level: args.level.clone(),
        path: path_name,
        size: args.size,
        frames: cameras.len(),
        threads: pool.current_num_threads(),
        reference: ref_q,
        reference_ms: ref_ms,
        reference_samples: n,
        reference_effects: ref_settings.effects.describe(),
    };
    let rows = tradeoff_report::write(&args.out, &info, rows)?;
    let front = rows.iter().filter(|r| r.pareto).count();
    println!(
        "{}: {} configurations x {} frames at {}x{}; {} on the Pareto front; wrote {}/report.csv, report.md, pareto.png",
        args.level,
        rows.len(),
        cameras.len(),
        args.size.0,
        args.size.1,
        front,
        args.out.display()
    );
    Ok(())
}
