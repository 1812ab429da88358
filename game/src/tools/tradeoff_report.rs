//! Writing the `tradeoff` report: `report.csv` (one row per configuration), `report.md` (the Pareto
//! front, the presets and every configuration as Markdown tables) and `pareto.png` (median frame time
//! against PSNR, every configuration coloured by method, the front joined in red, presets as squares).

use super::metrics::pareto_front;
use super::plot;
use engine::{Method, Quality};
use std::fmt::Write as _;
use std::path::Path;

/// PSNR drawn for configurations identical to the reference (infinite PSNR).
pub const PSNR_CAP: f64 = 60.0;

/// The measurements of one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub method: Method,
    pub knob: &'static str,
    pub value: f64,
    pub label: String,
    pub render_size: (u32, u32),
    pub frames: usize,
    pub median_ms: f64,
    pub mean_ms: f64,
    /// RGB PSNR against the reference over all frames (infinite when identical).
    pub psnr_db: f64,
    /// Percentage of pixels whose hit/miss differs from the reference.
    pub silhouette_pct: f64,
    /// Relative depth error `|t − t_ref| / t_ref` over pixels both hit: mean, 99th percentile, max.
    pub depth_mean_rel: f64,
    pub depth_p99_rel: f64,
    pub depth_max_rel: f64,
    /// Field evaluations and marching steps per output pixel.
    pub evals_per_pixel: f64,
    pub steps_per_pixel: f64,
    pub pareto: bool,
}

impl Row {
    /// `knob=value` (or `default`, or the preset's name).
    pub fn setting(&self) -> String {
        match self.knob {
            "default" => "default".into(),
            "preset" => format!("preset {}", self.label),
            k => format!("{k}={}", self.label),
        }
    }
}

/// What the report says about the run.
pub struct Info {
    pub level: String,
    pub path: String,
    pub size: (u32, u32),
    pub frames: usize,
    pub threads: usize,
    pub reference: Quality,
    pub reference_ms: f64,
    /// Samples per pixel of the reference (N×N) and its effects.
    pub reference_samples: u32,
    pub reference_effects: String,
}

fn psnr_text(p: f64) -> String {
    if p.is_infinite() {
        "inf".into()
    } else {
        format!("{p:.2}")
    }
}

/// Rows that do the same work (the same render size, images, evaluations and steps: a preset
/// whose knobs equal one knob's row, or differ only where nothing reaches them) are one point
/// measured more than once: each takes the median of their median times (and the mean of their
/// means), so that timing noise does not put the same configuration both on and off the front.
pub fn share_equal_work(rows: &mut [Row]) {
    let work = |r: &Row| {
        (
            r.render_size,
            r.frames,
            [
                r.psnr_db,
                r.silhouette_pct,
                r.depth_mean_rel,
                r.depth_p99_rel,
                r.depth_max_rel,
                r.evals_per_pixel,
                r.steps_per_pixel,
            ]
            .map(f64::to_bits),
        )
    };
    for i in 0..rows.len() {
        let group: Vec<usize> = (0..rows.len())
            .filter(|&j| work(&rows[j]) == work(&rows[i]))
            .collect();
        if group.len() < 2 || group[0] < i {
            continue;
        }
        let medians: Vec<f64> = group.iter().map(|&j| rows[j].median_ms).collect();
        let mean = group.iter().map(|&j| rows[j].mean_ms).sum::<f64>() / group.len() as f64;
        let median = super::metrics::median(&medians);
        for &j in &group {
            rows[j].median_ms = median;
            rows[j].mean_ms = mean;
        }
    }
}

/// Mark the Pareto front of `rows` (median ms vs PSNR).
pub fn mark_front(rows: &mut [Row]) {
    let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.median_ms, r.psnr_db)).collect();
    for r in rows.iter_mut() {
        r.pareto = false;
    }
    for i in pareto_front(&pts) {
        rows[i].pareto = true;
    }
}

pub const CSV_HEADER: &str = "method,knob,value,label,render_w,render_h,frames,median_ms,mean_ms,psnr_db,silhouette_pct,depth_mean_rel,depth_p99_rel,depth_max_rel,evals_per_pixel,steps_per_pixel,pareto";

pub fn to_csv(rows: &[Row]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.3},{:.3},{},{:.4},{:.6},{:.6},{:.6},{:.4},{:.4},{}",
            r.method,
            r.knob,
            r.value,
            r.label,
            r.render_size.0,
            r.render_size.1,
            r.frames,
            r.median_ms,
            r.mean_ms,
            psnr_text(r.psnr_db),
            r.silhouette_pct,
            r.depth_mean_rel,
            r.depth_p99_rel,
            r.depth_max_rel,
            r.evals_per_pixel,
            r.steps_per_pixel,
            r.pareto
        );
    }
    s
}

const TABLE_HEAD: &str = "| method | setting | render | median ms | PSNR dB | silhouette % | depth err mean | depth err p99 | depth err max | evals/px | steps/px |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";

fn table_row(s: &mut String, r: &Row) {
    let _ = writeln!(
        s,
        "| {} | {}{} | {}x{} | {:.2} | {} | {:.3} | {:.2e} | {:.2e} | {:.2e} | {:.2} | {:.2} |",
        r.method,
        r.setting(),
        if r.pareto { " **(front)**" } else { "" },
        r.render_size.0,
        r.render_size.1,
        r.median_ms,
        psnr_text(r.psnr_db),
        r.silhouette_pct,
        r.depth_mean_rel,
        r.depth_p99_rel,
        r.depth_max_rel,
        r.evals_per_pixel,
        r.steps_per_pixel
    );
}

pub fn to_markdown(info: &Info, rows: &[Row]) -> String {
    let q = &info.reference;
    let mut s = format!(
        "# Speed–accuracy trade-off: `{}`\n\nPath `{}`, {} frames at {}x{}, {} threads. Reference: per-pixel sphere \
         tracing, eps_scale {}, eps_min {:e}, max_steps {}, max_distance {}, {n}x{n} samples per pixel averaged in \
         linear light, effects {} (median {:.1} ms/frame).\n\n\
         PSNR is over the RGB channels of all frames; silhouette % counts pixels whose hit/miss differs from the \
         reference; depth error is relative, `|t - t_ref| / t_ref`, over pixels both hit (its max is usually an edge \
         pixel that hits a different object); evals/px and steps/px are per output pixel; resolution-scaled \
         configurations are upscaled (nearest) before comparing. Times are wall-clock medians on a shared machine.\n\n",
        info.level,
        info.path,
        info.frames,
        info.size.0,
        info.size.1,
        info.threads,
        q.eps_scale,
        q.eps_min,
        q.max_steps,
        q.max_distance,
        info.reference_effects,
        info.reference_ms,
        n = info.reference_samples,
    );
    s.push_str("## Pareto front (median ms vs PSNR)\n\n");
    s.push_str(TABLE_HEAD);
    let mut front: Vec<&Row> = rows.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| a.median_ms.total_cmp(&b.median_ms));
    for r in front {
        table_row(&mut s, r);
    }
    s.push_str("\n## Presets\n\n");
    s.push_str(TABLE_HEAD);
    for r in rows.iter().filter(|r| r.knob == "preset") {
        table_row(&mut s, r);
    }
    s.push_str("\n## All configurations\n\n");
    s.push_str(TABLE_HEAD);
    for r in rows.iter().filter(|r| r.knob != "preset") {
        table_row(&mut s, r);
    }
    s
}

fn method_color(m: Method) -> plotters::style::RGBColor {
    use plotters::style::RGBColor;
    match m {
        Method::Sphere => RGBColor(40, 90, 200),
        Method::Relaxed => RGBColor(30, 150, 60),
        Method::Cone => RGBColor(230, 140, 0),
        Method::ConeLerp => RGBColor(150, 60, 190),
    }
}

/// The Pareto plot: median ms (x) against PSNR (y, capped at [`PSNR_CAP`]).
pub fn plot_pareto(path: &Path, title: &str, rows: &[Row]) -> Result<(), String> {
    use plotters::prelude::*;
    let y = |r: &Row| r.psnr_db.min(PSNR_CAP);
    let xmax = rows.iter().map(|r| r.median_ms).fold(1e-3, f64::max) * 1.05;
    let ymin = rows.iter().map(y).fold(PSNR_CAP, f64::min);
    let axes = plot::Axes {
        title,
        x_label: "median frame time (ms)",
        y_label: "PSNR (dB)",
        x: 0.0..xmax,
        y: (ymin - 2.0).floor()..PSNR_CAP + 2.0,
    };
    let mut legend: Vec<(RGBColor, String)> = Method::ALL
        .iter()
        .map(|&m| (method_color(m), m.name().to_string()))
        .collect();
    legend.push((RED, "pareto front".into()));
    legend.push((BLACK, "presets (squares)".into()));
    plot::chart(path, (960, 600), &axes, &legend, |c| {
        let e = |e: DrawingAreaErrorKind<_>| format!("cannot draw: {e}");
        let mut front: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.pareto)
            .map(|r| (r.median_ms, y(r)))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        c.draw_series(LineSeries::new(front.iter().copied(), RED.stroke_width(2)))
            .map_err(e)?;
        for r in rows {
            let p = (r.median_ms, y(r));
            let col = method_color(r.method);
            if r.knob == "preset" {
                let square =
                    EmptyElement::at(p) + Rectangle::new([(-7, -7), (7, 7)], BLACK.stroke_width(2));
                c.draw_series([square]).map_err(e)?;
            }
            c.draw_series([Circle::new(p, if r.pareto { 5 } else { 3 }, col.filled())])
                .map_err(e)?;
            if r.pareto {
                c.draw_series([Circle::new(p, 7, RED.stroke_width(2))])
                    .map_err(e)?;
            }
        }
        Ok(())
    })
}

/// Mark the front and write `report.csv`, `report.md` and `pareto.png` into `dir`; returns the rows.
pub fn write(dir: &Path, info: &Info, mut rows: Vec<Row>) -> Result<Vec<Row>, String> {
    share_equal_work(&mut rows);
    mark_front(&mut rows);
    let put = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: cannot write: {e}", p.display()))
    };
    put("report.csv", to_csv(&rows))?;
    put("report.md", to_markdown(info, &rows))?;
    let title = format!("{} {}x{}", info.level, info.size.0, info.size.1);
    plot_pareto(&dir.join("pareto.png"), &title, &rows)?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(label: &str, ms: f64, psnr: f64, evals: f64) -> Row {
        Row {
            method: Method::ConeLerp,
            knob: "eps_scale",
            value: 0.0,
            label: label.into(),
            render_size: (1280, 720),
            frames: 2,
            median_ms: ms,
            mean_ms: ms,
            psnr_db: psnr,
            silhouette_pct: 0.1,
            depth_mean_rel: 1e-3,
            depth_p99_rel: 1e-2,
            depth_max_rel: 0.5,
            evals_per_pixel: evals,
            steps_per_pixel: 0.2,
            pareto: false,
        }
    }

    #[test]
    fn rows_of_equal_work_share_their_time_and_the_front() {
        // The same work timed twice (16.3 and 14.5 ms), a faster other point, a slower better one.
        let mut rows = vec![
            row("high", 16.3, 38.4, 2.19),
            row("0.5", 14.5, 38.4, 2.19),
            row("fast", 6.0, 32.4, 0.74),
            row("best", 30.0, 40.0, 3.9),
            // Same image but more evaluations: other work, keeps its own time.
            row("more", 15.0, 38.4, 2.5),
        ];
        share_equal_work(&mut rows);
        assert_eq!(rows[0].median_ms, rows[1].median_ms);
        assert!((rows[0].median_ms - 15.4).abs() < 1e-9);
        assert_eq!(rows[2].median_ms, 6.0);
        assert_eq!(rows[4].median_ms, 15.0);
        mark_front(&mut rows);
        let front: Vec<&str> = rows
            .iter()
            .filter(|r| r.pareto)
            .map(|r| r.label.as_str())
            .collect();
        // `more` does the twins' image faster than their shared time: both are off the front.
        assert_eq!(front, ["fast", "best", "more"]);
        // Without it, both twins are on it together (neither beats the other).
        rows.pop();
        mark_front(&mut rows);
        assert!(rows[0].pareto && rows[1].pareto);
    }
}
