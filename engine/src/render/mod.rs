//! Rendering a scene into a [`Frame`]: method and quality settings, per-frame statistics, and the frame
//! driver that culls, compiles and runs the tiles on all cores.
//!
//! A frame goes through three stages, timed separately in [`Stats`]:
//! 1. **cull** — objects outside the view frustum are dropped and the rest compiled into a [`Field`]
//!    relative to the camera (so precision follows the camera, not the world origin);
//! 2. **march** — the image is cut into bands of tiles, which the threads take one at a time,
//!    costliest first by the frame's last render (see [`Frame`]); each tile keeps
//!    only the objects its cone can reach (narrowed from its group's list, which is narrowed from its
//!    region's) and is marched by the chosen [`Method`] into a small G-buffer
//!    (depth, object, colour, step count). Traced pixels are lit as they are found and patches
//!    interpolate their corners' colours, so lighting is part of this stage;
//! 3. **shade** — the tile's G-buffer written into the frame (three row copies, their lines
//!    prefetched as the tile starts marching), or a debug view.
//!
//! Every tile depends only on its own pixels, so the image is bit-identical for any thread count
//! and any order of the bands.

mod cull;
mod lanes;
mod march;
mod prefetch;
pub mod preset;
mod shade;
pub mod srgb;

use crate::camera::Camera;
use crate::field::Field;
use crate::scene::Scene;
use lanes::MAX_LANES;
use rayon::prelude::*;
use std::time::Instant;

pub use cull::{visible, Frustum};
pub use preset::Preset;

/// How rays are marched.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Per-pixel sphere tracing (the accuracy reference).
    Sphere,
    /// Over-relaxed sphere tracing with the safe fallback.
    Relaxed,
    /// Recursive quad cone marching.
    Cone,
    /// Cone marching plus interpolated shading of patches that are provably inside one surface.
    #[default]
    ConeLerp,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::Sphere,
        Method::Relaxed,
        Method::Cone,
        Method::ConeLerp,
    ];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Sphere => "sphere",
            Method::Relaxed => "relaxed",
            Method::Cone => "cone",
            Method::ConeLerp => "cone-lerp",
        }
    }

    pub fn parse(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The quality knobs shared by all methods.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Quality {
    /// Hit when `d < max(t · pixel_size · eps_scale, eps_min)`.
    pub eps_scale: f32,
    /// Smallest hit epsilon (world units).
    pub eps_min: f32,
    /// Most steps per ray (and per quad level).
    pub max_steps: u32,
    /// Rays that travel farther miss.
    pub max_distance: f32,
    /// Over-relaxation ω of the `relaxed` method (step `(1 + ω) · d`).
    pub relax_omega: f32,
    /// Largest patch side (pixels) shaded by interpolation in `cone-lerp`; 0 disables.
    pub patch_max: u32,
    /// Corner normals of an interpolated patch must agree to this dot product.
    pub patch_normal_dot: f32,
    /// Largest side (pixels) of a *proved* patch (`cone-lerp`, with `patch_max` at least 2): a quad
    /// larger than `patch_max` is interpolated when its four corners hit one flat face and the
    /// scene's solid around its rays is provably that one convex solid (see [`crate::outline`]),
    /// so every pixel between sees that face. 0 disables.
    pub proved_patch_max: u32,
    /// A quad keeps advancing while `d > (1 + split) · cone radius + eps`; larger splits earlier.
    pub split: f32,
    /// Side of the square tiles the image is cut into (the largest quad).
    pub tile: u32,
}

impl Default for Quality {
    fn default() -> Self {
        Quality {
            eps_scale: 1.0,
            eps_min: 1e-3,
            max_steps: 128,
            max_distance: 1000.0,
            relax_omega: 0.6,
            patch_max: 8,
            patch_normal_dot: 0.9,
            proved_patch_max: 64,
            split: 0.5,
            tile: 32,
        }
    }
}

impl Quality {
    /// The same knobs, clamped into their valid ranges (NaN becomes the default).
    pub fn sanitized(&self) -> Quality {
        let d = Quality::default();
        let f = |v: f32, lo: f32, hi: f32, def: f32| if v.is_nan() { def } else { v.clamp(lo, hi) };
        Quality {
            eps_scale: f(self.eps_scale, 1e-4, 1e3, d.eps_scale),
            eps_min: f(self.eps_min, 1e-7, 1e3, d.eps_min),
            max_steps: self.max_steps.clamp(1, 100_000),
            max_distance: f(self.max_distance, 1e-3, 1e9, d.max_distance),
            relax_omega: f(self.relax_omega, 0.0, 0.99, d.relax_omega),
            patch_max: self.patch_max.min(64),
            patch_normal_dot: f(self.patch_normal_dot, -1.0, 1.0, d.patch_normal_dot),
            proved_patch_max: self.proved_patch_max.min(256),
            split: f(self.split, 0.0, 100.0, d.split),
            tile: self.tile.clamp(1, 256),
        }
    }
}

/// What a pixel shows instead of its shaded colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum DebugView {
    /// Normal flat shading.
    #[default]
    Shaded,
    /// Steps per pixel as a heat map (blue → red at 64 steps).
    Steps,
    /// Shading with interpolated patches tinted green.
    Patches,
    /// Normals as colours.
    Normals,
    /// Objects considered at the pixel after culling, as a heat map (blue → red at 16).
    Objects,
}

/// Steps per pixel that the steps view shows as full red.
pub const HEAT_FULL_STEPS: f32 = 64.0;
/// Objects considered per pixel that the objects view shows as full red.
pub const HEAT_FULL_OBJECTS: f32 = 16.0;

/// Colour of the debug views' heat maps at `x` in `0..=1` (blue, green, red; linear RGB).
pub fn heat_color(x: f32) -> glam::Vec3 {
    shade::heat(x)
}

/// What a debug view's colours mean, for a legend drawn next to it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Legend {
    /// A heat map from blue (0) to red (`full` and above) of `what` per pixel.
    Heat { what: &'static str, full: f32 },
    /// Named colours.
    Swatches(&'static [(&'static str, [u8; 3])]),
}

impl DebugView {
    /// The legend of this view (`None` for the shaded image).
    pub fn legend(self) -> Option<Legend> {
        match self {
            DebugView::Shaded => None,
            DebugView::Steps => Some(Legend::Heat {
                what: "marching steps per pixel",
                full: HEAT_FULL_STEPS,
            }),
            DebugView::Objects => Some(Legend::Heat {
                what: "objects considered per pixel",
                full: HEAT_FULL_OBJECTS,
            }),
            DebugView::Patches => Some(Legend::Swatches(&[
                ("green tint: interpolated across a patch", [60, 190, 60]),
                ("untinted: traced ray by ray", [200, 200, 200]),
            ])),
            DebugView::Normals => Some(Legend::Swatches(&[
                ("normal +x (red)", [255, 128, 128]),
                ("normal +y (green)", [128, 255, 128]),
                ("normal +z, up (blue)", [128, 128, 255]),
            ])),
        }
    }
}

/// The lighting effects a frame draws (all off by default: plain `ambient + diffuse` lighting,
/// one sample per pixel).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(default)]
pub struct Effects {
    /// Soft sun shadows.
    pub shadows: bool,
    /// Ambient occlusion.
    pub ao: bool,
    /// Silhouette anti-aliasing.
    pub aa: bool,
}

impl Effects {
    /// What a level gets when neither a preset nor the level itself chooses: shadows and
    /// occlusion on, anti-aliasing off.
    pub const LEVEL_DEFAULT: Effects = Effects {
        shadows: true,
        ao: true,
        aa: false,
    };

    /// "shadows ao aa" as words, `-` for none.
    pub fn describe(self) -> String {
        let on: Vec<&str> = [(self.shadows, "shadows"), (self.ao, "ao"), (self.aa, "aa")]
            .into_iter()
            .filter_map(|(b, n)| b.then_some(n))
            .collect();
        if on.is_empty() {
            "-".into()
        } else {
            on.join("+")
        }
    }
}

/// A partial choice of [`Effects`] (a level's, or the command line's): each `Some` wins over what
/// it is laid over.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(default)]
pub struct EffectChoice {
    pub shadows: Option<bool>,
    pub ao: Option<bool>,
    pub aa: Option<bool>,
}

impl EffectChoice {
    /// `base` with this choice's settings in place of its own.
    pub fn over(self, base: Effects) -> Effects {
        Effects {
            shadows: self.shadows.unwrap_or(base.shadows),
            ao: self.ao.unwrap_or(base.ao),
            aa: self.aa.unwrap_or(base.aa),
        }
    }

    /// This choice, and `other`'s where this one has none.
    pub fn or(self, other: EffectChoice) -> EffectChoice {
        EffectChoice {
            shadows: self.shadows.or(other.shadows),
            ao: self.ao.or(other.ao),
            aa: self.aa.or(other.aa),
        }
    }

    /// The effects a frame of `scene` draws: the command line's `self` over the level's choice over
    /// the preset's effects (or [`Effects::LEVEL_DEFAULT`] without a preset).
    pub fn resolve(self, scene: &Scene, preset: Option<Preset>) -> Effects {
        let base = preset.map_or(Effects::LEVEL_DEFAULT, Preset::effects);
        self.over(scene.env.lighting.choice.over(base))
    }
}

/// Everything that selects how a frame is rendered.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderSettings {
    pub method: Method,
    pub quality: Quality,
    pub debug: DebugView,
    pub effects: Effects,
}

/// A rendered image with its depth and object buffers.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Row-major RGBA8.
    pub rgba: Vec<u8>,
    /// Distance along each pixel's ray to its hit, `f32::INFINITY` for a miss (empty for a frame made
    /// by [`Frame::image_only`]).
    pub depth: Vec<f32>,
    /// Scene index of the object hit, [`Frame::MISS`] for a miss (empty like `depth`).
    pub object: Vec<u32>,
    /// How long each band of tiles took when this frame was last rendered: the next render into
    /// it starts the costliest bands first (see [`render`]).
    costs: BandCosts,
}

/// The time each band took in a frame's last render, in nanoseconds. Only a scheduling hint: it
/// never changes an image, so frames equal in their images are equal.
#[derive(Clone, Debug, Default)]
struct BandCosts(Vec<u64>);

impl PartialEq for BandCosts {
    fn eq(&self, _: &BandCosts) -> bool {
        true
    }
}

impl BandCosts {
    /// Sort `bands` costliest first by the last render (stable: ties, and every band of a first
    /// render, stay top to bottom).
    fn costliest_first(&self, bands: &mut [Band]) {
        if self.0.len() == bands.len() {
            bands.sort_by_key(|b| std::cmp::Reverse(self.0[b.band]));
        }
    }
}

impl Frame {
    /// Object id of a pixel that hit nothing.
    pub const MISS: u32 = u32::MAX;

    /// A frame with all three buffers.
    pub fn new(width: u32, height: u32) -> Frame {
        let n = width as usize * height as usize;
        Frame {
            depth: vec![f32::INFINITY; n],
            object: vec![Frame::MISS; n],
            ..Frame::image_only(width, height)
        }
    }

    /// A frame with the image only: `depth` and `object` stay empty and are not written (what a
    /// player sees needs neither, and writing them costs memory bandwidth on every frame).
    pub fn image_only(width: u32, height: u32) -> Frame {
        let n = width as usize * height as usize;
        Frame {
            width,
            height,
            rgba: vec![0; n * 4],
            depth: Vec::new(),
            object: Vec::new(),
            costs: BandCosts::default(),
        }
    }

    /// Does this frame carry depth and object buffers?
    pub fn has_aux(&self) -> bool {
        !self.depth.is_empty()
    }
}

/// Counters and timings of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Points at which the field was evaluated (a normal's gradient counts as four).
    pub evals: u64,
    /// Marching steps (one per field evaluation while advancing a ray or quad).
    pub steps: u64,
    pub pixels: u64,
    /// Pixels shaded by patch interpolation.
    pub interpolated_pixels: u64,
    /// Pixels whose own ray was traced (the rest were interpolated, or shown as sky because a
    /// quad's cone met nothing), and anti-aliasing's sample rays.
    pub traced_pixels: u64,
    /// Objects in the scene and in the view frustum.
    pub scene_objects: u32,
    pub visible_objects: u32,
    /// Wall time of the cull stage.
    pub cull_ms: f64,
    /// March (including lighting) and shade (writing tiles out, debug views) time per thread (CPU
    /// time summed over tiles ÷ threads).
    pub march_ms: f64,
    pub shade_ms: f64,
    /// Wall time of the whole frame.
    pub total_ms: f64,
    pub threads: u32,
}

impl Stats {
    pub fn evals_per_pixel(&self) -> f64 {
        self.evals as f64 / self.pixels.max(1) as f64
    }

    pub fn steps_per_pixel(&self) -> f64 {
        self.steps as f64 / self.pixels.max(1) as f64
    }
}

/// Why a frame could not be rendered.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderError(pub String);

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RenderError {}

/// Per-tile counters, summed in tile order.
#[derive(Clone, Copy, Debug, Default)]
struct TileStats {
    evals: u64,
    steps: u64,
    interpolated: u64,
    traced: u64,
    march_ns: u64,
    shade_ns: u64,
}

impl std::ops::AddAssign for TileStats {
    fn add_assign(&mut self, o: TileStats) {
        self.evals += o.evals;
        self.steps += o.steps;
        self.interpolated += o.interpolated;
        self.traced += o.traced;
        self.march_ns += o.march_ns;
        self.shade_ns += o.shade_ns;
    }
}

thread_local! {
    /// Each thread's G-buffers (one per tile of a group), kept from band to band and frame to
    /// frame (allocated again only when the tile size changes).
    static GBUFFERS: std::cell::RefCell<Vec<march::GBuffer>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Run `f` with this thread's [`GROUP_TILES`] G-buffers for tiles of `tile` pixels a side. (They
/// are taken out while `f` runs, so a nested call on the same thread would get fresh ones rather
/// than share them.)
fn with_gbuffers<R>(tile: usize, f: impl FnOnce(&mut [march::GBuffer]) -> R) -> R {
    GBUFFERS.with(|slot| {
        let mut gbs = slot.take();
        gbs.retain(|g| g.fits(tile));
        gbs.resize_with(GROUP_TILES as usize, || march::GBuffer::new(tile));
        let r = f(&mut gbs);
        slot.replace(gbs);
        r
    })
}

/// What every band of one frame shares: how to march and shade its tiles, and the regions'
/// lists of objects (found by the first band to need each).
struct Bands<'a> {
    ctx: &'a march::FrameCtx<'a>,
    shader: &'a shade::Shader<'a>,
    regions: &'a [std::sync::OnceLock<march::Candidates>],
    /// Regions across, and a region's width and height in pixels.
    regions_x: u32,
    region_size: (u32, u32),
    /// The image's size and the tiles' side.
    size: (u32, u32),
    tile: usize,
}

impl Bands<'_> {
    /// March a band into its rows of the frame's buffers, group by group, and time it.
    fn run(&self, job: Band) -> TileStats {
        let Band {
            band,
            rgba,
            depth,
            object,
        } = job;
        let (ctx, shader, tile) = (self.ctx, self.shader, self.tile);
        let ((w, h), (rw, rh)) = (self.size, self.region_size);
        let (regions, regions_x) = (self.regions, self.regions_x);
        let y0 = (band * tile) as u32;
        let rows = (rgba.len() / 4 / w as usize) as u32;
        let mut stats = TileStats::default();
        let group_px = GROUP_TILES * tile as u32;
        // One clock reading per stage boundary: a group's tiles are all marched (after its
        // candidates, which count as march too), then all written out (two readings per group
        // rather than per tile: the clock cost 5 % of a seed demo frame of just the box).
        let mut t0 = Instant::now();
        // Columns `x0..x1` of the band still to be written as sky, and writing them.
        let mut sky: Option<(u32, u32)> = None;
        let flush = |sky: &mut Option<(u32, u32)>,
                     rgba: &mut [u8],
                     depth: &mut [f32],
                     object: &mut [u32]| {
            if let Some((x0, x1)) = sky.take() {
                let out = shade::TileOut {
                    x0,
                    w: x1 - x0,
                    rows,
                    width: w,
                    rgba,
                    depth,
                    object,
                };
                shader.fill_sky(out);
            }
        };
        with_gbuffers(tile, |gbs| {
            for gx in (0..w).step_by(group_px as usize) {
                // The objects this group's cone can see, once for all of its tiles.
                let (rx, ry) = (gx / rw, y0 / rh);
                let region = regions.get((ry * regions_x + rx) as usize).map(|r| {
                    r.get_or_init(|| {
                        let (x, y) = (rx * rw, ry * rh);
                        ctx.candidates((x, y, (w - x).min(rw), (h - y).min(rh)), None)
                    })
                });
                let group = (gx, y0, (w - gx).min(group_px), rows);
                let candidates = ctx.candidates(group, region);
                let tiles = (gx..(gx + group_px).min(w))
                    .step_by(tile)
                    .zip(gbs.iter_mut());
                for (x0, gb) in tiles {
                    let tw = (w - x0).min(tile as u32);
                    // The tile's rows of the frame, on their way in while it marches.
                    let (x, n, rows) = (x0 as usize, tw as usize, rows as usize);
                    prefetch::rows(rgba, 4 * x, 4 * n, 4 * w as usize, rows);
                    prefetch::rows(depth, x, n, w as usize, rows);
                    prefetch::rows(object, x, n, w as usize, rows);
                    stats += ctx.march_tile(x0, y0, tw, rows as u32, &candidates, gb);
                }
                let t1 = Instant::now();
                let gw = (w - gx).min(group_px);
                let count = gw.div_ceil(tile as u32) as usize;
                if gbs[..count].iter().all(|g| g.sky_only) {
                    // All sky: written after the next group with something in it has marched,
                    // when the rows asked for above have come in (a run of such groups together).
                    sky.get_or_insert((gx, gx)).1 = gx + gw;
                } else {
                    for (x0, gb) in (gx..gx + gw).step_by(tile).zip(gbs.iter()) {
                        let out = shade::TileOut {
                            x0,
                            w: (w - x0).min(tile as u32),
                            rows,
                            width: w,
                            rgba: &mut *rgba,
                            depth: &mut *depth,
                            object: &mut *object,
                        };
                        shader.resolve_tile(gb, out);
                    }
                    flush(&mut sky, &mut *rgba, &mut *depth, &mut *object);
                }
                let t2 = Instant::now();
                stats.march_ns += (t1 - t0).as_nanos() as u64;
                stats.shade_ns += (t2 - t1).as_nanos() as u64;
                t0 = t2;
            }
        });
        flush(&mut sky, rgba, depth, object);
        stats.shade_ns += t0.elapsed().as_nanos() as u64;
        stats
    }
}

/// One band of tiles as a job: its index and its rows of each buffer.
struct Band<'b> {
    band: usize,
    rgba: &'b mut [u8],
    depth: &'b mut [f32],
    object: &'b mut [u32],
}

/// Tiles per group along a band: each group narrows its region's objects once for its cone, and
/// its tiles narrow from that shorter list.
const GROUP_TILES: u32 = 4;

/// Groups per region, across and down (bands): each region narrows the frame's objects once for
/// its cone, and its groups narrow from that list.
const REGION_GROUPS: (u32, u32) = (2, 4);

/// Render `scene` from `camera` into `frame` (its size is the image size), on the current rayon pool.
pub fn render(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    frame: &mut Frame,
) -> Result<Stats, RenderError> {
    let start = Instant::now();
    camera.validate().map_err(RenderError)?;
    let (w, h) = (frame.width, frame.height);
    if w == 0 || h == 0 {
        return Err(RenderError(format!(
            "image size must be at least 1x1, got {w}x{h}"
        )));
    }
    let n = w as usize * h as usize;
    let aux = frame.has_aux();
    if frame.rgba.len() != n * 4 || (aux && (frame.depth.len() != n || frame.object.len() != n)) {
        *frame = if aux {
            Frame::new(w, h)
        } else {
            Frame::image_only(w, h)
        };
    }
    let q = settings.quality.sanitized();
    let view = camera.view(w, h);

    // Cull: view frustum against the BVH, then compile the survivors relative to the camera.
    let frustum = Frustum::new(&view, q.max_distance);
    let origin = camera.position;
    let visible = cull::visible(scene, origin, &frustum);
    let field = Field::compile(scene, origin, &visible);

    // Occluders: what can shadow or occlude a visible point, visible or not.
    let effects = settings.effects;
    let lighting = &scene.env.lighting;
    let lit = effects.shadows || effects.ao;
    let occluders = lit.then(|| {
        let sweep =
            (-lighting.sun * lighting.shadow_distance * effects.shadows as u8 as f32).as_dvec3();
        let grow = (lighting.ao_distance * 1.5) as f64 + 1e-3;
        let mut ids = Vec::new();
        scene.bvh().query(
            |b| {
                let swept = crate::bounds::Aabb {
                    lo: b.lo.min(b.lo + sweep),
                    hi: b.hi.max(b.hi + sweep),
                }
                .expand(grow);
                frustum.touches(&swept.relative_to(origin))
            },
            &mut ids,
        );
        Field::compile(scene, origin, &ids)
    });
    let cull_ms = start.elapsed().as_secs_f64() * 1e3;

    let tile = q.tile as usize;
    let band_px = tile * w as usize;
    let shader = shade::Shader::new(scene, &field, settings.debug, effects);
    let boxes = occluders.as_ref().map(march::light::OccluderBoxes::new);
    let light = occluders
        .as_ref()
        .zip(boxes.as_ref())
        .map(|(f, boxes)| march::light::Light {
            field: f,
            boxes,
            sun: lighting.sun,
            shadows: effects.shadows,
            ao: effects.ao,
            k: 1.0 / lighting.softness.max(1e-3),
            distance: lighting.shadow_distance,
            ao_distance: lighting.ao_distance,
            ao_strength: lighting.ao_strength,
        });
    let ctx = march::FrameCtx {
        field: &field,
        shader: &shader,
        view,
        quality: q,
        method: settings.method,
        aux,
        counters: matches!(
            settings.debug,
            DebugView::Steps | DebugView::Patches | DebugView::Objects
        ),
        light,
    };
    // Each band's slice of the depth and object buffers (empty slices for an image-only frame).
    fn bands<T>(buf: &mut [T], band_px: usize, count: usize) -> Vec<&mut [T]> {
        if buf.is_empty() {
            (0..count).map(|_| <&mut [T]>::default()).collect()
        } else {
            buf.chunks_mut(band_px).collect()
        }
    }
    let count = (h as usize).div_ceil(tile);
    // The objects each region of groups can see, found by the first group to need them (the
    // same list whichever thread that is): groups narrow from their region's list, not from
    // every visible object (`proc:1`, 418 objects: 0.978x instructions per frame). With at most
    // one cone test's worth of objects there are no regions.
    let (rw, rh) = (
        GROUP_TILES * q.tile * REGION_GROUPS.0,
        q.tile * REGION_GROUPS.1,
    );
    let regions_x = w.div_ceil(rw);
    let regions = if field.objects.len() > MAX_LANES {
        (regions_x * h.div_ceil(rh)) as usize
    } else {
        0
    };
    let regions: Vec<std::sync::OnceLock<march::Candidates>> =
        (0..regions).map(|_| std::sync::OnceLock::new()).collect();
    // The bands as jobs, costliest first, taken one at a time by whichever thread is free: the
    // last to run are the cheapest, so the threads finish close together (rayon's halving of
    // the bands in image order left one thread on a costly middle band while the other idled:
    // 4 % of a seed demo `cone-lerp` frame in the host's slow phase).
    let mut queue: Vec<Band> = bands(&mut frame.rgba, band_px * 4, count)
        .into_iter()
        .zip(bands(&mut frame.depth, band_px, count))
        .zip(bands(&mut frame.object, band_px, count))
        .enumerate()
        .map(|(band, ((rgba, depth), object))| Band {
            band,
            rgba,
            depth,
            object,
        })
        .collect();
    frame.costs.costliest_first(&mut queue);
    let queue = std::sync::Mutex::new(queue.into_iter());
    let next = || queue.lock().unwrap_or_else(|e| e.into_inner()).next();
    let bands = Bands {
        ctx: &ctx,
        shader: &shader,
        regions: &regions,
        regions_x,
        region_size: (rw, rh),
        size: (w, h),
        tile,
    };
    let threads = rayon::current_num_threads();
    let per_thread: Vec<Vec<(usize, TileStats)>> = (0..threads)
        .into_par_iter()
        .with_max_len(1)
        .map(|_| {
            let mut done = Vec::new();
            while let Some(job) = next() {
                let band = job.band;
                done.push((band, bands.run(job)));
            }
            done
        })
        .collect();
    let mut costs = vec![0; count];
    let mut sum = TileStats::default();
    for (band, s) in per_thread.into_iter().flatten() {
        costs[band] = s.march_ns + s.shade_ns;
        sum += s;
    }
    frame.costs = BandCosts(costs);
    if effects.aa && shader.shaded() {
        sum += antialias(&ctx, frame);
    }
    let threads = threads as u32;
    Ok(Stats {
        evals: sum.evals,
        steps: sum.steps,
        pixels: n as u64,
        interpolated_pixels: sum.interpolated,
        traced_pixels: sum.traced,
        scene_objects: scene.objects().len() as u32,
        visible_objects: visible.len() as u32,
        cull_ms,
        march_ms: sum.march_ns as f64 / 1e6 / threads as f64,
        shade_ms: sum.shade_ns as f64 / 1e6 / threads as f64,
        total_ms: start.elapsed().as_secs_f64() * 1e3,
        threads,
    })
}

/// Silhouette anti-aliasing of a marched `frame` (see [`march::resample`]): its edge pixels found,
/// then each band's tiles with edges resampled, on all threads.
fn antialias(ctx: &march::FrameCtx, frame: &mut Frame) -> TileStats {
    let (w, h) = (frame.width, frame.height);
    let tile = ctx.quality.tile;
    let edges = march::resample::Edges::find(&frame.rgba, (w, h));
    let edges = &edges;
    frame
        .rgba
        .par_chunks_mut((tile * w) as usize * 4)
        .enumerate()
        .with_max_len(1)
        .map(|(b, rows)| {
            let y0 = b as u32 * tile;
            let th = (h - y0).min(tile);
            let mut stats = TileStats::default();
            let t0 = Instant::now();
            let mut scratch = march::resample::Scratch::default();
            with_gbuffers(tile as usize, |gbs| {
                for x0 in (0..w).step_by(tile as usize) {
                    let tw = (w - x0).min(tile);
                    let tile = (x0, y0, tw, th);
                    stats += ctx.resample_tile(tile, edges, rows, &mut gbs[0], &mut scratch);
                }
            });
            stats.march_ns += t0.elapsed().as_nanos() as u64;
            stats
        })
        .reduce(TileStats::default, |mut a, b| {
            a += b;
            a
        })
}

#[cfg(test)]
mod tests {
    use super::{Band, BandCosts};

    fn order(costs: Vec<u64>, count: usize) -> Vec<usize> {
        let mut rows = vec![0u8; count];
        let mut bands: Vec<Band> = rows
            .chunks_mut(1)
            .enumerate()
            .map(|(band, rgba)| Band {
                band,
                rgba,
                depth: &mut [],
                object: &mut [],
            })
            .collect();
        BandCosts(costs).costliest_first(&mut bands);
        bands.iter().map(|b| b.band).collect()
    }

    #[test]
    fn bands_start_costliest_first_and_ties_top_to_bottom() {
        assert_eq!(order(vec![5, 9, 1, 9], 4), [1, 3, 0, 2]);
        // A first render, or costs from a frame of another size: top to bottom.
        assert_eq!(order(vec![], 4), [0, 1, 2, 3]);
        assert_eq!(order(vec![1, 2], 4), [0, 1, 2, 3]);
    }
}
