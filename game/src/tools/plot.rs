//! Small PNG charts for the tools, drawn with plotters' bitmap backend: axes with "nice" ticks and
//! units, grid, line and point series, and a legend in its own band below the plot, so it never
//! covers data.
//!
//! Text is TrueType, rendered by plotters' `ab_glyph` backend from a font compiled into the binary
//! (Ubuntu Light, from the `epaint_default_fonts` crate the window already links): no system fonts
//! or fontconfig are needed, so charts look the same on a headless box as on a desktop, and plotters
//! is never asked for a font it cannot find (which would panic).

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, TextStyle};
use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

/// The drawing area of a whole image.
pub type Root<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// A chart with `f64` axes.
pub type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The font family the charts register and use.
pub const FONT: &str = "sans-serif";

/// Register the chart font with plotters (once per process).
pub fn font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(
                FONT,
                FontStyle::Normal,
                epaint_default_fonts::UBUNTU_LIGHT,
            )
            .map_err(|_| "the chart font does not load".to_string())
        })
        .clone()
}

fn style(size: u32, color: &RGBColor) -> TextStyle<'_> {
    TextStyle::from((FONT, size as f64).into_font()).color(color)
}

fn err(e: impl std::fmt::Display) -> String {
    format!("cannot draw the chart: {e}")
}

/// Width in pixels of `s` at `size` pixels.
pub fn text_width(root: &Root, s: &str, size: u32) -> Result<i32, String> {
    root.estimate_text_size(s, &style(size, &BLACK))
        .map(|(w, _)| w as i32)
        .map_err(err)
}

/// Draw `s` with its top-left corner at `(x, y)`, `size` pixels high.
pub fn text(
    root: &Root,
    (x, y): (i32, i32),
    s: &str,
    size: u32,
    color: RGBColor,
) -> Result<(), String> {
    root.draw_text(s, &style(size, &color), (x, y)).map_err(err)
}

/// About five round tick values covering `r`.
pub fn ticks(r: &Range<f64>) -> Vec<f64> {
    let span = r.end - r.start;
    if !(span.is_finite() && span > 0.0) {
        return vec![r.start];
    }
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let mut v = Vec::new();
    let mut t = (r.start / step).ceil() * step;
    while t <= r.end + step * 1e-9 {
        v.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    v
}

/// A tick value as short text.
pub fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        let s = format!("{v:.1}");
        s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
    } else {
        format!("{v:.2}")
    }
}

/// Axis titles and ranges of a chart.
pub struct Axes<'s> {
    pub title: &'s str,
    pub x_label: &'s str,
    pub y_label: &'s str,
    pub x: Range<f64>,
    pub y: Range<f64>,
}

const GRID: RGBColor = RGBColor(225, 225, 225);
const INK: RGBColor = RGBColor(30, 30, 30);

/// Draw a chart into the PNG `path`: title, grid, tick labels and axis titles, then whatever `series`
/// draws into the chart, then the `legend` entries (colour, text) in rows in a band below the plot.
pub fn chart(
    path: &Path,
    size: (u32, u32),
    axes: &Axes,
    legend: &[(RGBColor, String)],
    series: impl FnOnce(&mut Chart) -> Result<(), String>,
) -> Result<(), String> {
    font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = size;
    // Lay the legend out in rows first: the plot gets what is left above it.
    let mut rows: Vec<Vec<(RGBColor, &str, i32)>> = vec![Vec::new()];
    let mut used = 0;
    for (color, s) in legend {
        let width = text_width(&root, s, 14)? + 34;
        if used + width > w as i32 - 80 && !rows[rows.len() - 1].is_empty() {
            rows.push(Vec::new());
            used = 0;
        }
        used += width;
        let last = rows.len() - 1;
        rows[last].push((*color, s.as_str(), width));
    }
    let band = if legend.is_empty() {
        0
    } else {
        rows.len() as i32 * 20 + 8
    };
    let tw = text_width(&root, axes.title, 20)?;
    text(&root, ((w as i32 - tw) / 2, 8), axes.title, 20, INK)?;
    let mut c = ChartBuilder::on(&root)
        .margin_top(40)
        .margin_right(28)
        .margin_left(12)
        .margin_bottom(12 + band as u32)
        .x_label_area_size(44)
        .y_label_area_size(62)
        .build_cartesian_2d(axes.x.clone(), axes.y.clone())
        .map_err(err)?;
    let (xs, ys) = (ticks(&axes.x), ticks(&axes.y));
    for &x in &xs {
        c.draw_series(LineSeries::new([(x, axes.y.start), (x, axes.y.end)], GRID))
            .map_err(err)?;
    }
    for &y in &ys {
        c.draw_series(LineSeries::new([(axes.x.start, y), (axes.x.end, y)], GRID))
            .map_err(err)?;
    }
    let (x0, y0, x1, y1) = (axes.x.start, axes.y.start, axes.x.end, axes.y.end);
    c.draw_series(LineSeries::new(
        [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)],
        INK,
    ))
    .map_err(err)?;
    for &x in &xs {
        let (px, py) = c.backend_coord(&(x, y0));
        let s = tick_label(x);
        text(
            &root,
            (px - text_width(&root, &s, 13)? / 2, py + 5),
            &s,
            13,
            INK,
        )?;
    }
    for &y in &ys {
        let (px, py) = c.backend_coord(&(x0, y));
        let s = tick_label(y);
        text(
            &root,
            (px - text_width(&root, &s, 13)? - 6, py - 7),
            &s,
            13,
            INK,
        )?;
    }
    let (bl, br) = (c.backend_coord(&(x0, y0)), c.backend_coord(&(x1, y0)));
    let mid = (bl.0 + br.0) / 2;
    let xw = text_width(&root, axes.x_label, 15)?;
    text(&root, (mid - xw / 2, bl.1 + 22), axes.x_label, 15, INK)?;
    let top = c.backend_coord(&(x0, y1));
    text(&root, (top.0 - 56, top.1 - 22), axes.y_label, 15, INK)?;
    series(&mut c)?;
    let below = bl.1 + 46;
    for (k, row) in rows.iter().enumerate() {
        let total: i32 = row.iter().map(|e| e.2).sum();
        let mut lx = mid - total / 2;
        let ly = below + 20 * k as i32;
        for (color, s, width) in row {
            root.draw(&Rectangle::new(
                [(lx, ly + 4), (lx + 14, ly + 12)],
                color.filled(),
            ))
            .map_err(err)?;
            text(&root, (lx + 20, ly), s, 14, INK)?;
            lx += width;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        let t = ticks(&(0.0..10.0));
        assert_eq!(t, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(&(3.2..4.1));
        assert!(
            t.len() >= 3 && t.iter().all(|v| (3.2..=4.1).contains(v)),
            "{t:?}"
        );
        assert_eq!(ticks(&(1.0..1.0)), vec![1.0]);
        assert_eq!(tick_label(2.0), "2");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(250.0), "250");
    }

    #[test]
    fn chart_writes_a_png_with_text() {
        let dir = std::env::temp_dir().join(format!("plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.png");
        let axes = Axes {
            title: "Frame time",
            x_label: "frame",
            y_label: "ms",
            x: 0.0..10.0,
            y: 0.0..5.0,
        };
        chart(&path, (320, 200), &axes, &[(RED, "median".into())], |c| {
            c.draw_series(LineSeries::new((0..10).map(|i| (i as f64, 1.0)), BLUE))
                .map(|_| ())
                .map_err(|e| e.to_string())
        })
        .unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (320, 200));
        // Title pixels (dark ink) exist in the top band.
        let dark = (0..320)
            .flat_map(|x| (8..26).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0[0] < 80)
            .count();
        assert!(dark > 20, "no title drawn");
        // The legend sits below the plot area: its swatch (red) is under the x axis title.
        let red_rows: Vec<u32> = (0..200)
            .filter(|&y| (0..320).any(|x| img.get_pixel(x, y).0 == [255, 0, 0]))
            .collect();
        assert!(
            !red_rows.is_empty() && red_rows[0] > 150,
            "legend rows {red_rows:?}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
