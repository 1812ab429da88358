//! `heightfield(#{ ... })`: terrain from seeded noise or from a grayscale PNG in the level's own
//! folder. The image is the one file a level may read: a plain file name (no folders, no `..`),
//! ending in `.png`, next to the level script, at most [`MAX_SAMPLES`] pixels a side.

use super::args::{self, fail, finite, RResult};
use super::shapes::Rules;
use crate::heightfield::{Heightfield, MAX_SAMPLES};
use crate::shape::Shape;
use glam::Vec2;
use rhai::{Dynamic, Engine};
use std::path::{Path, PathBuf};
use std::sync::Arc;

const KEYS: &[&str] = &[
    "half", "height", "seed", "scale", "samples", "image", "depth",
];

pub fn register(engine: &mut Engine, rules: Rules, dir: PathBuf) {
    engine.register_fn("heightfield", move |m: Dynamic| {
        let h = build(&m, &dir)?;
        rules.leaf("heightfield", Ok(Shape::heightfield(h)))
    });
}

/// A positive finite number under `key`, or `default` when the key is absent.
fn positive(m: &rhai::Map, key: &str, default: Option<f32>) -> RResult<f32> {
    let v = match (m.get(key), default) {
        (Some(v), _) => finite(v, "heightfield", key)?,
        (None, Some(d)) => return Ok(d),
        (None, None) => return fail(format!("heightfield: missing key '{key}'")),
    };
    if v <= 0.0 || v > 1e6 {
        return fail(format!(
            "heightfield: {key} must be positive and at most 1e6, got {v}"
        ));
    }
    Ok(v)
}

fn build(m: &Dynamic, dir: &Path) -> RResult<Arc<Heightfield>> {
    let m = args::map(m, "heightfield", KEYS)?;
    let half = match m.get("half") {
        Some(v) => {
            let a = args::array(v, "heightfield", "half")?;
            if a.len() != 2 {
                return fail("heightfield: half must be [hx, hy]");
            }
            Vec2::new(
                finite(&a[0], "heightfield", "half x")?,
                finite(&a[1], "heightfield", "half y")?,
            )
        }
        None => return fail("heightfield: missing key 'half' ([hx, hy], the half-extents)"),
    };
    if half.min_element() <= 0.0 || half.max_element() > 1e6 {
        return fail(format!(
            "heightfield: half-extents must be positive and at most 1e6, got {half}"
        ));
    }
    let height = positive(&m, "height", None)?;
    let depth = positive(&m, "depth", Some(1.0))?;
    let made = match (m.get("image"), m.get("seed")) {
        (Some(_), Some(_)) => return fail("heightfield: give either image or seed, not both"),
        (Some(file), None) => {
            if let Some(key) = ["scale", "samples"]
                .into_iter()
                .find(|k| m.contains_key(*k))
            {
                return fail(format!(
                    "heightfield: {key} is for noise (with seed); an image gives its own samples"
                ));
            }
            let name = args::string(file, "heightfield", "image")?;
            let (nx, ny, h) = image(&name, dir, height)?;
            Heightfield::new(nx, ny, h, half, depth)
        }
        (None, Some(seed)) => {
            let seed = args::seed(seed, "heightfield")?;
            let scale = positive(&m, "scale", Some(half.min_element() * 0.5))?;
            let n = match m.get("samples") {
                Some(v) => args::count(v, "heightfield", "samples")? as usize,
                None => 129,
            };
            if !(2..=1025).contains(&n) {
                return fail(format!(
                    "heightfield: samples must be between 2 and 1025, got {n}"
                ));
            }
            Heightfield::noise(n, half, height, scale, seed, depth)
        }
        (None, None) => {
            return fail("heightfield: give image (a PNG next to the level) or seed (noise)")
        }
    };
    match made {
        Some(h) => Ok(Arc::new(h)),
        None => fail("heightfield: the heights do not make a terrain (at least 2 x 2 samples)"),
    }
}

/// The grayscale heights of the PNG `name` in `dir`, scaled to `0..=height`.
fn image(name: &str, dir: &Path, height: f32) -> RResult<(usize, usize, Vec<f32>)> {
    let plain = !name.is_empty()
        && !name.contains(['/', '\\'])
        && name != ".."
        && !name.starts_with('.')
        && name.to_ascii_lowercase().ends_with(".png");
    if !plain {
        return fail(format!(
            "heightfield: image must be the name of a .png file next to the level, got \"{name}\""
        ));
    }
    let path = dir.join(name);
    let img = image::open(&path).or_else(|e| {
        fail(format!(
            "heightfield: cannot read image {}: {e}",
            path.display()
        ))
    })?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w < 2 || h < 2 || w > MAX_SAMPLES || h > MAX_SAMPLES {
        return fail(format!(
            "heightfield: image must be 2 to {MAX_SAMPLES} pixels a side, got {w} x {h}"
        ));
    }
    let luma = img.into_luma16();
    // Row 0 of an image is its top: the terrain's +y edge.
    let mut out = Vec::with_capacity(w * h);
    for j in 0..h {
        for i in 0..w {
            let v = luma.get_pixel(i as u32, (h - 1 - j) as u32).0[0];
            out.push(v as f32 / 65535.0 * height);
        }
    }
    Ok((w, h, out))
}
