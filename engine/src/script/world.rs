//! The scene half of the script language: `add`, `camera`, lights, background, fog, camera paths,
//! quality defaults and the gameplay markers `spawn_at`/`pickup`, and the [`World`] they fill in while the
//! script runs.

use super::args::{self, fail, finite, RResult};
use super::errors;
use super::shapes::{rgb, ScriptShape};
use super::{Limits, ScriptError};
use crate::camera::{Camera, CameraPath, Keyframe};
use crate::edit::{Edit, EditKind};
use crate::motion::Motion;
use crate::render::Quality;
use crate::scene::{build_object, split_parts, Environment, Fog, Scene, Source};
use crate::shape::{Material, Shape};
use glam::DVec3;
use rayon::prelude::*;
use rhai::{Dynamic, Engine, Map, NativeCallContext, Position};
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

/// What a running script has built so far.
pub struct World {
    limits: Limits,
    /// The top-level objects' shapes so far, with the `add` call that made each: they are
    /// compiled when the script has finished, all at once on every core and outside the
    /// script's time limit (a plaza of 20,000 objects took over 2 s of it to compile one by one
    /// on a loaded machine), and a shape that fails to compile is reported at its `add` call.
    objects: Vec<(Shape, Material, Position)>,
    /// Shape nodes in all added objects.
    nodes: usize,
    env: Environment,
    /// Where the last `camera(...)` call is, for reporting an invalid camera.
    camera_call: Option<Position>,
    /// Moving objects (`mover`) and edits (`carve`, `blob`), with their calls: added and applied
    /// in script order once the still objects are built.
    pub(super) movers: Vec<(Shape, Motion, Position)>,
    pub(super) edits: Vec<(Edit, Position)>,
}

/// The world shared by the registered functions.
pub type SharedWorld = Rc<RefCell<World>>;

impl World {
    pub fn new(limits: &Limits) -> World {
        World {
            limits: limits.clone(),
            objects: Vec::new(),
            nodes: 0,
            env: Environment::default(),
            camera_call: None,
            movers: Vec::new(),
            edits: Vec::new(),
        }
    }

    pub fn shared(limits: &Limits) -> SharedWorld {
        Rc::new(RefCell::new(World::new(limits)))
    }

    /// Count `s` against the node limit (for shapes kept outside `add`, such as movers).
    pub(super) fn count_nodes(&mut self, s: &ScriptShape, func: &str) -> RResult<()> {
        let nodes = self.nodes.saturating_add(s.nodes);
        if nodes > self.limits.max_nodes {
            return fail(format!(
                "{func}: the scene has too many shape nodes ({nodes}; at most {})",
                self.limits.max_nodes
            ));
        }
        self.nodes = nodes;
        Ok(())
    }

    /// Split `s` into top-level objects and append them, within the object and node limits.
    fn add(&mut self, s: &ScriptShape, at: Position) -> RResult<()> {
        let max = self.limits.max_objects;
        if self.objects.len() >= max {
            return fail(format!(
                "add: too many objects in the scene (at most {max})"
            ));
        }
        let nodes = self.nodes.saturating_add(s.nodes);
        if nodes > self.limits.max_nodes {
            return fail(format!(
                "add: the scene has too many shape nodes ({nodes}; at most {})",
                self.limits.max_nodes
            ));
        }
        let parts = split_parts(&s.shape, None).or_else(|e| fail(format!("add: {e}")))?;
        if self.objects.len() + parts.len() > max {
            return fail(format!(
                "add: too many objects in the scene (at most {max})"
            ));
        }
        self.nodes = nodes;
        self.objects
            .extend(parts.into_iter().map(|(shape, m)| (shape, m, at)));
        Ok(())
    }

    /// The finished scene, after checking the camera: every object compiled, on all cores; the
    /// first one in script order that does not compile is reported at its `add` call.
    pub fn finish(self, file: &str) -> Result<Scene, ScriptError> {
        if let Err(e) = self.env.camera.validate() {
            let pos = self.camera_call.unwrap_or(Position::NONE);
            return Err(errors::placed(file, pos, format!("invalid camera: {e}")));
        }
        let built: Vec<_> = self
            .objects
            .into_par_iter()
            .with_min_len(64)
            .map(|(shape, m, at)| build_object(shape, m).map(|o| (o, at)).map_err(|e| (at, e)))
            .collect();
        let mut objects = Vec::with_capacity(built.len());
        let name: Arc<str> = Arc::from(file);
        for b in built {
            match b {
                Ok((o, at)) => objects.extend(o.into_iter().map(|mut o| {
                    o.source = Some(Source {
                        file: name.clone(),
                        line: at.line().unwrap_or(0),
                        col: at.position().unwrap_or(0),
                    });
                    o
                })),
                Err((at, e)) => return Err(errors::placed(file, at, format!("add: {e}"))),
            }
            // Mirrored copies are objects of their own (see `build_object`).
            if objects.len() > self.limits.max_objects {
                let at = objects.last().and_then(|o| o.source.clone());
                let (line, col) = at.map_or((0, 0), |s| (s.line, s.col));
                return Err(ScriptError {
                    file: file.to_string(),
                    line,
                    col,
                    message: format!(
                        "add: too many objects in the scene (at most {}, counting each \
                         mirrored copy)",
                        self.limits.max_objects
                    ),
                });
            }
        }
        let mut scene = Scene::from_objects(objects, self.env);
        for (shape, motion, at) in self.movers {
            scene
                .add_mover(&shape, None, motion)
                .map_err(|e| errors::placed(file, at, format!("mover: {}", e.0)))?;
        }
        for (edit, at) in self.edits {
            let func = match edit.kind {
                EditKind::Carve => "carve",
                EditKind::Add { .. } => "blob",
            };
            scene
                .apply_edit(edit)
                .map_err(|e| errors::placed(file, at, format!("{func}: {e}")))?;
        }
        Ok(scene)
    }
}

/// Register the scene functions, all writing into `world`.
pub fn register(engine: &mut Engine, world: &SharedWorld) {
    let w = world.clone();
    engine.register_fn("add", move |ctx: NativeCallContext, s: Dynamic| {
        let s = args::shape(&s, "add", "argument")?;
        w.borrow_mut().add(&s, ctx.call_position())
    });
    let w = world.clone();
    engine.register_fn(
        "camera",
        move |ctx: NativeCallContext, m: Dynamic| -> RResult<()> {
            let fov = w.borrow().env.camera.hfov_deg;
            let cam = camera(&m, fov)?;
            let mut w = w.borrow_mut();
            w.env.camera = cam;
            w.camera_call = Some(ctx.call_position());
            Ok(())
        },
    );
    register_lighting(engine, world);
    register_markers(engine, world);
    super::dynamic::register(engine, world);
    let w = world.clone();
    engine.register_fn("path", move |name: Dynamic, keys: Dynamic| -> RResult<()> {
        let name = args::string(&name, "path", "name")?;
        if name.is_empty() {
            return fail("path: the name must not be empty");
        }
        let path = camera_path(&keys)?;
        w.borrow_mut().env.paths.insert(name, path);
        Ok(())
    });
    let w = world.clone();
    engine.register_fn("quality", move |m: Dynamic| -> RResult<()> {
        let m = args::map(&m, "quality", QUALITY_KEYS)?;
        let mut q = w.borrow().env.quality;
        for (k, v) in &m {
            set_quality(&mut q, k, v)?;
        }
        w.borrow_mut().env.quality = q;
        Ok(())
    });
}

fn register_lighting(engine: &mut Engine, world: &SharedWorld) {
    let w = world.clone();
    engine.register_fn(
        "sun",
        move |x: Dynamic, y: Dynamic, z: Dynamic| -> RResult<()> {
            let d = args::vec3(&x, &y, &z, "sun", "direction")?;
            if !d.is_finite() || d.length() < 1e-6 {
                return fail(format!(
                    "sun: the direction must be finite and non-zero, got {d}"
                ));
            }
            w.borrow_mut().env.lighting.sun = d.normalize();
            Ok(())
        },
    );
    let w = world.clone();
    engine.register_fn("lighting", move |m: Dynamic| -> RResult<()> {
        let m = args::map(&m, "lighting", LIGHTING_KEYS)?;
        let mut l = w.borrow().env.lighting;
        for (k, v) in &m {
            set_lighting(&mut l, k, v)?;
        }
        w.borrow_mut().env.lighting = l;
        Ok(())
    });
    let w = world.clone();
    engine.register_fn("ambient", move |a: Dynamic| -> RResult<()> {
        w.borrow_mut().env.lighting.ambient = ranged(&a, "ambient", "level", 0.0, 10.0)?;
        Ok(())
    });
    let w = world.clone();
    engine.register_fn("diffuse", move |d: Dynamic| -> RResult<()> {
        w.borrow_mut().env.lighting.diffuse = ranged(&d, "diffuse", "level", 0.0, 10.0)?;
        Ok(())
    });
    let w = world.clone();
    engine.register_fn(
        "background",
        move |r: Dynamic, g: Dynamic, b: Dynamic| -> RResult<()> {
            w.borrow_mut().env.background = rgb(&r, &g, &b, "background")?;
            Ok(())
        },
    );
    let w = world.clone();
    engine.register_fn(
        "fog",
        move |r: Dynamic, g: Dynamic, b: Dynamic, density: Dynamic| -> RResult<()> {
            let color = rgb(&r, &g, &b, "fog")?;
            let density = ranged(&density, "fog", "density", 0.0, 1e3)?;
            w.borrow_mut().env.fog = (density > 0.0).then_some(Fog { color, density });
            Ok(())
        },
    );
}

/// Most pickups one level may place.
const MAX_PICKUPS: usize = 10_000;

/// `spawn_at(x, y, z, yaw_deg)` and `pickup(x, y, z)`: where the player starts and what they collect.
fn register_markers(engine: &mut Engine, world: &SharedWorld) {
    let w = world.clone();
    engine.register_fn(
        "spawn_at",
        move |x: Dynamic, y: Dynamic, z: Dynamic, yaw: Dynamic| -> RResult<()> {
            let p = marker_point(&x, &y, &z, "spawn_at")?;
            let yaw = finite(&yaw, "spawn_at", "yaw")?;
            w.borrow_mut().env.spawn = Some((p, yaw));
            Ok(())
        },
    );
    let w = world.clone();
    engine.register_fn(
        "pickup",
        move |x: Dynamic, y: Dynamic, z: Dynamic| -> RResult<()> {
            let p = marker_point(&x, &y, &z, "pickup")?;
            let mut w = w.borrow_mut();
            if w.env.pickups.len() >= MAX_PICKUPS {
                return fail(format!("pickup: at most {MAX_PICKUPS} pickups per level"));
            }
            w.env.pickups.push(p);
            Ok(())
        },
    );
}

/// Three finite numbers within the shape extent limit, as a world point.
fn marker_point(x: &Dynamic, y: &Dynamic, z: &Dynamic, func: &str) -> RResult<DVec3> {
    let p = args::vec3(x, y, z, func, "position")?;
    if !p.is_finite() || p.abs().max_element() as f64 > crate::shape::MAX_EXTENT {
        return fail(format!(
            "{func}: the position must be finite and within {:e}, got {p}",
            crate::shape::MAX_EXTENT
        ));
    }
    Ok(p.as_dvec3())
}

/// A finite number in `lo..=hi`.
fn ranged(v: &Dynamic, func: &str, what: &str, lo: f32, hi: f32) -> RResult<f32> {
    let x = finite(v, func, what)?;
    if !(lo..=hi).contains(&x) {
        return fail(format!(
            "{func}: {what} must be between {lo} and {hi}, got {x}"
        ));
    }
    Ok(x)
}

/// A whole number in `lo..=hi`.
fn ranged_int(v: &Dynamic, func: &str, what: &str, lo: u32, hi: u32) -> RResult<u32> {
    let x = ranged(v, func, what, lo as f32, hi as f32)?;
    if x.fract() != 0.0 {
        return fail(format!("{func}: {what} must be a whole number, got {x}"));
    }
    Ok(x as u32)
}

/// A required `[x, y, z]` entry of a map.
fn required_point(m: &Map, key: &str, func: &str) -> RResult<DVec3> {
    match m.get(key) {
        Some(v) => args::point(v, func, key),
        None => fail(format!("{func}: missing '{key}: [x, y, z]'")),
    }
}

/// `#{ pos, look_at | yaw/pitch, fov }` as a camera (`fov` defaults to `default_fov`).
fn camera(m: &Dynamic, default_fov: f32) -> RResult<Camera> {
    let m = args::map(m, "camera", &["pos", "look_at", "yaw", "pitch", "fov"])?;
    let pos = required_point(&m, "pos", "camera")?;
    let fov = match m.get("fov") {
        Some(v) => finite(v, "camera", "fov")?,
        None => default_fov,
    };
    let angles = m.contains_key("yaw") || m.contains_key("pitch");
    let cam = match (m.get("look_at"), angles) {
        (Some(_), true) => return fail("camera: give either look_at or yaw/pitch, not both"),
        (None, false) => return fail("camera: missing 'look_at: [x, y, z]' (or yaw and pitch)"),
        (Some(_), false) => {
            let target = required_point(&m, "look_at", "camera")?;
            if target == pos {
                return fail("camera: look_at must differ from pos");
            }
            Camera::look_at(pos, target, fov)
        }
        (None, true) => {
            let angle = |k: &str| m.get(k).map_or(Ok(0.0), |v| finite(v, "camera", k));
            Camera::from_yaw_pitch(pos, angle("yaw")?, angle("pitch")?, fov)
        }
    };
    match cam.validate() {
        Ok(()) => Ok(cam),
        Err(e) => fail(format!("camera: {e}")),
    }
}

/// `[ #{ pos, look_at }, ... ]` as a camera path.
fn camera_path(keys: &Dynamic) -> RResult<CameraPath> {
    let items = args::array(keys, "path", "keyframes")?;
    if items.is_empty() {
        return fail("path: needs at least one keyframe");
    }
    let mut path = CameraPath::default();
    for (i, item) in items.iter().enumerate() {
        let func = format!("path: keyframe {i}");
        let m = args::map(item, &func, &["pos", "look_at"])?;
        let position = required_point(&m, "pos", &func)?;
        let target = required_point(&m, "look_at", &func)?;
        if position == target {
            return fail(format!("{func}: look_at must differ from pos"));
        }
        path.keys.push(Keyframe { position, target });
    }
    Ok(path)
}

/// Keys accepted by `lighting(#{...})`.
const LIGHTING_KEYS: &[&str] = &[
    "shadows",
    "ao",
    "aa",
    "softness",
    "shadow_distance",
    "ao_distance",
    "ao_strength",
    "srgb",
];

/// Set one lighting field (`shadows`, `ao` and `aa` are the level's choice over any preset).
fn set_lighting(l: &mut crate::scene::Lighting, key: &str, v: &Dynamic) -> RResult<()> {
    let f = |lo, hi| ranged(v, "lighting", key, lo, hi);
    let b = || args::flag(v, "lighting", key);
    match key {
        "shadows" => l.choice.shadows = Some(b()?),
        "ao" => l.choice.ao = Some(b()?),
        "aa" => l.choice.aa = Some(b()?),
        "softness" => l.softness = f(0.001, 1.0)?,
        "shadow_distance" => l.shadow_distance = f(0.01, 1e5)?,
        "ao_distance" => l.ao_distance = f(0.001, 100.0)?,
        "ao_strength" => l.ao_strength = f(0.0, 4.0)?,
        "srgb" => l.srgb = b()?,
        _ => return fail(format!("lighting: unknown key '{key}'")),
    }
    Ok(())
}

/// Keys accepted by `quality(#{...})`: the fields of [`Quality`].
const QUALITY_KEYS: &[&str] = &[
    "eps_scale",
    "eps_min",
    "max_steps",
    "max_distance",
    "relax_omega",
    "patch_max",
    "patch_normal_dot",
    "proved_patch_max",
    "split",
    "tile",
];

/// Set one quality field, within the range [`Quality::sanitized`] would clamp it to.
fn set_quality(q: &mut Quality, key: &str, v: &Dynamic) -> RResult<()> {
    let f = |lo, hi| ranged(v, "quality", key, lo, hi);
    let n = |lo, hi| ranged_int(v, "quality", key, lo, hi);
    match key {
        "eps_scale" => q.eps_scale = f(1e-4, 1e3)?,
        "eps_min" => q.eps_min = f(1e-7, 1e3)?,
        "max_steps" => q.max_steps = n(1, 100_000)?,
        "max_distance" => q.max_distance = f(1e-3, 1e9)?,
        "relax_omega" => q.relax_omega = f(0.0, 0.99)?,
        "patch_max" => q.patch_max = n(0, 64)?,
        "patch_normal_dot" => q.patch_normal_dot = f(-1.0, 1.0)?,
        "proved_patch_max" => q.proved_patch_max = n(0, 256)?,
        "split" => q.split = f(0.0, 100.0)?,
        "tile" => q.tile = n(1, 256)?,
        _ => return fail(format!("quality: unknown key '{key}'")),
    }
    Ok(())
}
