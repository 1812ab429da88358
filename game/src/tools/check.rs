//! `check LEVEL`: load a level and print a one-line summary, or the script error; with
//! `--objects`, a table of every object with the script line that made it, its box, its node
//! count and what it costs the level's camera view ([`engine::cost`]), so a designer sees which
//! `add` call makes a hall slow.

use clap::{Args, ValueEnum};
use engine::cost::{CostConfig, ViewCost};
use engine::Scene;

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// Level script (`levels/*.rhai`) or `proc:SEED`.
    pub level: String,
    /// List every object: the `file:line:col` of its `add` call, box, nodes, pruned-cell grid and
    /// its cost in the level's camera view (tape runs per pixel and share of nodes evaluated).
    #[arg(long)]
    pub objects: bool,
    /// Order of the `--objects` table.
    #[arg(long, value_enum, default_value_t = Order::Script)]
    pub sort: Order,
}

/// Order of the object table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Order {
    /// As the script added them.
    Script,
    /// Costliest first.
    Cost,
}

pub fn run(args: &CheckArgs) -> Result<(), String> {
    let scene = crate::level::load(&args.level)?;
    let mut text = summary(&args.level, &scene) + "\n";
    if args.objects {
        let config = CostConfig::default();
        let cost = engine::cost::run(&scene, &scene.env.camera, &config);
        text += &table(&scene, &cost, &config, args.sort);
    }
    // A reader that stops early (`| head`) is not an error.
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(format!("stdout: {e}")),
        _ => Ok(()),
    }
}

/// The one-line summary: objects, nodes, bounds, camera paths.
fn summary(level: &str, scene: &Scene) -> String {
    let b = scene.finite_bounds();
    let unbounded = scene
        .objects()
        .iter()
        .filter(|o| !o.bounds.is_finite())
        .count();
    let nodes: usize = scene.objects().iter().map(|o| o.shape.node_count()).sum();
    let bounds = if b.is_empty() {
        "none".to_string()
    } else {
        format!(
            "({:.3}, {:.3}, {:.3})..({:.3}, {:.3}, {:.3})",
            b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z
        )
    };
    format!(
        "{}: ok: {} objects ({} unbounded), {} nodes, bounds {}, {} camera paths",
        level,
        scene.objects().len(),
        unbounded,
        nodes,
        bounds,
        scene.env.paths.len()
    )
}

/// The `--objects` table, one row per object, with a header saying how the cost was measured.
fn table(scene: &Scene, cost: &ViewCost, config: &CostConfig, order: Order) -> String {
    use std::fmt::Write;
    let mut rows: Vec<usize> = (0..scene.objects().len()).collect();
    if order == Order::Cost {
        rows.sort_by(|&a, &b| cost.objects[b].share.total_cmp(&cost.objects[a].share));
    }
    let sources: Vec<String> = scene
        .objects()
        .iter()
        .map(|o| {
            o.source
                .as_ref()
                .map_or_else(|| "(built in code)".into(), |s| s.to_string())
        })
        .collect();
    let wide = sources.iter().map(|s| s.len()).max().unwrap_or(0).max(6);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "cost in the level's camera view, one ray per pixel at {}x{}: {:.1} field scans per \
         pixel, {} of {} objects in view",
        config.width,
        config.height,
        cost.steps_per_pixel,
        cost.visible,
        scene.objects().len()
    );
    let _ = writeln!(
        out,
        "{:>5}  {:<wide$}  {:>5}  {:>5}  {:>8}  {:>6}  box",
        "#", "source", "nodes", "cells", "evals/px", "share"
    );
    for i in rows {
        let o = &scene.objects()[i];
        let c = &cost.objects[i];
        let b = o.bounds;
        let bounds = if b.is_finite() {
            format!(
                "({:.2}, {:.2}, {:.2})..({:.2}, {:.2}, {:.2})",
                b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z
            )
        } else {
            "unbounded".into()
        };
        let _ = writeln!(
            out,
            "{:>5}  {:<wide$}  {:>5}  {:>5}  {:>8.2}  {:>5.1}%  {}",
            i,
            sources[i],
            o.shape.node_count(),
            if o.cells.is_some() { "grid" } else { "-" },
            c.evals_per_pixel,
            c.share * 100.0,
            bounds
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_object_of_a_script_names_its_add_call() {
        let dir = std::env::temp_dir().join(format!("check-objects-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("two.rhai");
        std::fs::write(
            &file,
            "camera(#{ pos: [0, -8, 1], look_at: [0, 0, 0] });\n\
             add(sphere(1.0).at(-1.5, 0, 0));\n\
             let b = box(1, 1, 1);\n   add(b.at(1.5, 0, 0) | sphere(0.2).at(0, 0, 1.5));\n",
        )
        .unwrap();
        let level = file.display().to_string();
        let scene = crate::level::load(&level).unwrap();
        let cost = engine::cost::run(&scene, &scene.env.camera, &CostConfig::default());
        let t = table(&scene, &cost, &CostConfig::default(), Order::Script);
        // The union is split into two objects, both made by the `add` on line 4, column 4.
        assert_eq!(scene.objects().len(), 3);
        assert_eq!(t.matches(&format!("{level}:2:1")).count(), 1, "{t}");
        assert_eq!(t.matches(&format!("{level}:4:4")).count(), 2, "{t}");
        // Every visible object costs something, and the costliest-first order starts with one
        // that costs at least as much as the last row.
        assert!(cost.objects.iter().all(|c| c.evals_per_pixel > 0.0), "{t}");
        let sorted = table(&scene, &cost, &CostConfig::default(), Order::Cost);
        let shares: Vec<f64> = sorted
            .lines()
            .skip(2)
            .map(|l| {
                let pct = l.split_whitespace().nth(5).unwrap();
                pct.trim_end_matches('%').parse().unwrap()
            })
            .collect();
        assert!(shares.windows(2).all(|w| w[0] >= w[1]), "{sorted}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn every_object_of_every_shipped_level_script_names_its_line() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../levels");
        let mut levels = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "rhai") {
                continue;
            }
            let level = path.display().to_string();
            let scene = crate::level::load(&level).unwrap();
            let lines = std::fs::read_to_string(&path).unwrap().lines().count();
            for (i, o) in scene.objects().iter().enumerate() {
                let s = o
                    .source
                    .as_ref()
                    .unwrap_or_else(|| panic!("{level}: object {i}"));
                assert_eq!(&*s.file, level.as_str());
                assert!(s.line >= 1 && s.line <= lines && s.col >= 1, "{level}: {s}");
            }
            levels += 1;
        }
        assert!(levels >= 4, "{levels} level scripts in {}", dir.display());
    }
}
