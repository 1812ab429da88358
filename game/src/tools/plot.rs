//! Small PNG charts for the tools, drawn with plotters' bitmap backend: axes with "nice" ticks, grid,
//! line and point series, and text.
//!
//! The workspace builds plotters without a font backend (no system fonts on a headless box), and its
//! text drawing panics without one, so this module never asks plotters for text: labels are drawn with
//! a built-in 5×7 pixel font ([`GLYPHS`]) as filled rectangles. Lower-case letters are drawn as capitals.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

/// The drawing area of a whole image.
pub type Root<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// A chart with `f64` axes.
pub type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A 5×7 glyph: seven rows, bit 4 is the leftmost column.
type Glyph = [u8; 7];

/// The pixel font: upper-case letters, digits and the punctuation the charts use.
pub const GLYPHS: &[(char, Glyph)] = &[
    ('0', [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E]),
    ('1', [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E]),
    ('2', [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F]),
    ('3', [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E]),
    ('4', [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02]),
    ('5', [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E]),
    ('6', [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E]),
    ('7', [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08]),
    ('8', [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E]),
    ('9', [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C]),
    ('A', [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11]),
    ('B', [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E]),
    ('C', [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E]),
    ('D', [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C]),
    ('E', [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F]),
    ('F', [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10]),
    ('G', [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F]),
    ('H', [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11]),
    ('I', [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E]),
    ('J', [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C]),
    ('K', [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11]),
    ('L', [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F]),
    ('M', [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11]),
    ('N', [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11]),
    ('O', [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E]),
    ('P', [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10]),
    ('Q', [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D]),
    ('R', [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11]),
    ('S', [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E]),
    ('T', [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04]),
    ('U', [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E]),
    ('V', [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04]),
    ('W', [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A]),
    ('X', [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11]),
    ('Y', [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04]),
    ('Z', [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F]),
    ('.', [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C]),
    ('-', [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00]),
    (':', [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00]),
    ('/', [0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00]),
    ('%', [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03]),
    ('(', [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02]),
    (')', [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08]),
    ('=', [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00]),
    (',', [0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08]),
    ('_', [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F]),
    ('+', [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00]),
    (' ', [0x00; 7]),
    ('?', [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04]),
];

fn glyph(c: char) -> Glyph {
    let c = c.to_ascii_uppercase();
    GLYPHS
        .iter()
        .find(|(g, _)| *g == c)
        .or_else(|| GLYPHS.iter().find(|(g, _)| *g == '?'))
        .map(|(_, g)| *g)
        .unwrap_or([0; 7])
}

/// Width in pixels of `s` drawn at `scale` (6 columns per character, including the gap).
pub fn text_width(s: &str, scale: i32) -> i32 {
    s.chars().count() as i32 * 6 * scale
}

fn err(e: impl std::fmt::Display) -> String {
    format!("cannot draw the chart: {e}")
}

/// Draw `s` with its top-left corner at `(x, y)`, each font pixel `scale × scale` image pixels.
pub fn text(
    root: &Root,
    (x, y): (i32, i32),
    s: &str,
    scale: i32,
    color: RGBColor,
) -> Result<(), String> {
    for (k, c) in s.chars().enumerate() {
        let g = glyph(c);
        let cx = x + k as i32 * 6 * scale;
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) != 0 {
                    let px = cx + col * scale;
                    let py = y + row as i32 * scale;
                    for (dx, dy) in (0..scale).flat_map(|a| (0..scale).map(move |b| (a, b))) {
                        root.draw_pixel((px + dx, py + dy), &color).map_err(err)?;
                    }
                }
            }
        }
    }
    Ok(())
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
/// draws into the chart, then `legend` lines (colour, text) at the top right.
pub fn chart(
    path: &Path,
    size: (u32, u32),
    axes: &Axes,
    legend: &[(RGBColor, String)],
    series: impl FnOnce(&mut Chart) -> Result<(), String>,
) -> Result<(), String> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = size;
    text(
        &root,
        ((w as i32 - text_width(axes.title, 2)) / 2, 10),
        axes.title,
        2,
        INK,
    )?;
    let mut c = ChartBuilder::on(&root)
        .margin_top(36)
        .margin_right(24)
        .margin_left(12)
        .margin_bottom(12)
        .x_label_area_size(34)
        .y_label_area_size(58)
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
        text(&root, (px - text_width(&s, 1) / 2, py + 6), &s, 1, INK)?;
    }
    for &y in &ys {
        let (px, py) = c.backend_coord(&(x0, y));
        let s = tick_label(y);
        text(&root, (px - text_width(&s, 1) - 6, py - 3), &s, 1, INK)?;
    }
    let (bl, br) = (c.backend_coord(&(x0, y0)), c.backend_coord(&(x1, y0)));
    let mid = (bl.0 + br.0) / 2;
    text(
        &root,
        (mid - text_width(axes.x_label, 1) / 2, bl.1 + 20),
        axes.x_label,
        1,
        INK,
    )?;
    let top = c.backend_coord(&(x0, y1));
    text(&root, (top.0 - 50, top.1 - 14), axes.y_label, 1, INK)?;
    series(&mut c)?;
    let right = c.backend_coord(&(x1, y1));
    let lw = legend
        .iter()
        .map(|(_, s)| text_width(s, 1))
        .max()
        .unwrap_or(0)
        + 20;
    for (k, (color, s)) in legend.iter().enumerate() {
        let (lx, ly) = (right.0 - lw - 6, right.1 + 8 + 12 * k as i32);
        root.draw(&Rectangle::new(
            [(lx, ly), (lx + 10, ly + 6)],
            color.filled(),
        ))
        .map_err(err)?;
        text(&root, (lx + 16, ly), s, 1, INK)?;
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
    fn every_glyph_fits_five_columns_and_fallback_exists() {
        assert!(GLYPHS.iter().all(|(_, g)| g.iter().all(|r| *r < 0x20)));
        assert_eq!(glyph('a'), glyph('A'));
        assert_eq!(glyph('~'), glyph('?'));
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
        std::fs::remove_dir_all(&dir).ok();
    }
}
