//! A scene: top-level objects (shape + material + bounding box) in a BVH, plus camera, lighting,
//! background, fog, named camera paths and the level's render-quality defaults.
//!
//! Adding a union splits it into separate objects (each keeps its own material and box), so culling works
//! per part; translations, rotations and scales above a union are distributed over its parts. A
//! ring of copies (`repeat_polar`, up to [`SPLIT_POLAR`]) is split the same way, one object per copy.
//!
//! A scene can change after it is built, always one object at a time so that everything else
//! keeps its compiled state. **Movers** ([`Mover`], [`crate::motion`]) are objects placed by
//! the scene's clock ([`Scene::set_time`]): one that only slides keeps the tape compiled when
//! it was added (its anchor moves with it, so the tape sees the same numbers), and only its box,
//! outline and place in the BVH's short list of moving objects change; one that turns is
//! compiled again at each new angle (a door or a lift: a few nodes, microseconds). Movers get no
//! cell grid, since a grid's cells are fixed in the world. **Edits** (carving and adding
//! material, [`crate::edit`]) rebuild the objects whose box they reach and clear only the cells
//! whose tapes they can change.

use crate::bounds::{shape_bounds, Aabb};
use crate::bvh::Bvh;
use crate::camera::{Camera, CameraPath};
use crate::render::Quality;
use crate::shape::{Material, Node, Shape, ShapeError};
use crate::tape::{self, Tape};
use glam::{DVec3, Vec3};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// Most top-level objects a scene may hold.
pub const MAX_OBJECTS: usize = 100_000;

/// One top-level object.
#[derive(Clone, Debug)]
pub struct Object {
    pub shape: Shape,
    pub material: Material,
    /// World-space box around the whole solid.
    pub bounds: Aabb,
    /// What the solid is inside a given box (for certifying interpolated patches).
    pub outline: Arc<crate::outline::Outline>,
    /// The shape compiled once, when the scene is built, for points relative to `anchor`
    /// (world = point + anchor): every frame and the collision queries reuse it, adding the
    /// offset from their own origin to the anchor. `None` for an unbounded object, which has no
    /// place of its own to be anchored at (see [`Scene::unbounded_tapes`]).
    pub tape: Option<Arc<Tape>>,
    /// Where `tape`'s coordinates are zero: the object's own placement (its top-level
    /// translation, so the tape adds none of its own) or else its box's centre, so points near
    /// the object are small numbers wherever it stands in the world.
    pub anchor: DVec3,
    /// The tape is never below the box's signed distance
    /// ([`crate::bounds::distance_above_bounds`]), so evaluations need not take that maximum.
    pub tight: bool,
    /// The tape pruned cell by cell over the object's box (see [`crate::cells`]), where the
    /// shape has enough structure for that to pay.
    pub cells: Option<Arc<crate::cells::Cells>>,
    /// The level script's `add` call that made the object (`None` for objects built in code,
    /// such as the procedural level's).
    pub source: Option<Source>,
}

/// Where in a level script an object was made: the file, line and column of its `add` call,
/// shown as `file:line:col` (what `check --objects` and the game's inspect overlay print).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Source {
    pub file: Arc<str>,
    pub line: usize,
    pub col: usize,
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.col)
    }
}

/// Directional light plus ambient term, in linear light:
/// `colour × min(1, ambient · ao + diffuse · shadow · max(0, n · sun)) + emissive · colour`, where `shadow`
/// (sun visibility, soft) and `ao` (ambient occlusion) are 1 where those effects are off. With
/// `srgb` the result is encoded to sRGB for display; without it (the seed demo's look) the linear
/// value is written as it is.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lighting {
    /// Unit direction toward the light.
    pub sun: Vec3,
    pub ambient: f32,
    pub diffuse: f32,
    /// The level's own choice of shadows, occlusion and anti-aliasing (`None`: the preset's).
    pub choice: crate::render::EffectChoice,
    /// Penumbra width per unit of distance from the occluder (the shadow ray's `k` is its inverse).
    pub softness: f32,
    /// How far shadow rays look for occluders (world units).
    pub shadow_distance: f32,
    /// How far along the normal occlusion is sampled (world units), and how dark it gets.
    pub ao_distance: f32,
    pub ao_strength: f32,
    /// Encode the linear result to sRGB (else write linear values, the seed demo's look).
    pub srgb: bool,
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            sun: Vec3::new(-1.0, -1.3, 1.0).normalize(),
            ambient: 0.2,
            diffuse: 1.0,
            choice: crate::render::EffectChoice::default(),
            softness: 0.05,
            shadow_distance: 60.0,
            ao_distance: 0.6,
            ao_strength: 1.0,
            srgb: true,
        }
    }
}

/// Exponential distance fog: `mix(colour, fog, 1 − exp(−density · t))`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fog {
    pub color: Vec3,
    pub density: f32,
}

/// Everything but the objects: what a level sets besides geometry.
#[derive(Clone, Debug)]
pub struct Environment {
    pub camera: Camera,
    pub lighting: Lighting,
    /// Linear RGB of rays that hit nothing.
    pub background: Vec3,
    pub fog: Option<Fog>,
    pub paths: BTreeMap<String, CameraPath>,
    /// The level's defaults for the render-quality knobs (e.g. its far distance).
    pub quality: Quality,
    /// Where the player starts: feet position and yaw in degrees (the [`Camera::from_yaw_pitch`]
    /// convention: 0 looks along +Y, positive turns left). `None`: the game picks a floor point.
    pub spawn: Option<(DVec3, f32)>,
    /// Centres of the collectable pickups, in script order.
    pub pickups: Vec<DVec3>,
}

impl Default for Environment {
    fn default() -> Self {
        Environment {
            camera: Camera::default(),
            lighting: Lighting::default(),
            background: Vec3::splat(25.0 / 255.0),
            fog: None,
            paths: BTreeMap::new(),
            quality: Quality::default(),
            spawn: None,
            pickups: Vec::new(),
        }
    }
}

/// An object placed by the scene's clock.
#[derive(Clone, Debug)]
pub struct Mover {
    /// The object's id in the scene.
    pub object: u32,
    /// The object's shape at rest (where the script wrote it) with its top-level translation
    /// taken off (`home`), and its material.
    local: Shape,
    home: DVec3,
    pub material: Material,
    pub motion: crate::motion::Motion,
    /// `local` compiled relative to the origin: the tape of the shape at any offset relative to
    /// its placement (for motions that never turn).
    tape: Arc<Tape>,
    /// The pose the object is built at now.
    pose: crate::motion::Pose,
}

impl Mover {
    /// The object's shape at `pose`: rest shape turned about the pivot, then moved by the offset.
    pub fn shape_at(&self, pose: &crate::motion::Pose) -> Result<Shape, ShapeError> {
        let m = &self.motion;
        if !m.turns() {
            return self.local.translate(self.home + pose.offset);
        }
        let q = m.rotation(pose);
        let rest = self.local.translate(self.home - m.pivot)?;
        Shape(Arc::new(Node::Rotate(q, rest))).translate(m.pivot + pose.offset)
    }
}

/// A scene ready to render.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    objects: Vec<Object>,
    bvh: Bvh,
    /// Moving objects, by ascending object id.
    movers: Vec<Mover>,
    /// The clock the movers are placed by (s).
    time: f64,
    /// The edits applied so far, in order (see [`crate::edit`]).
    pub(crate) edits: Vec<crate::edit::Edit>,
    /// The unbounded objects' tapes for the last few anchors asked for (shared by clones).
    unbounded: Arc<Mutex<Vec<UnboundedTapes>>>,
    pub env: Environment,
}

/// Side of the grid that unbounded objects are anchored on: an evaluation origin is rounded to
/// its nearest node, so points near it stay within `ANCHOR_GRID` of the anchor and keep their
/// precision however far from the world origin (a plane's value is exact to a few ulps of that).
pub const ANCHOR_GRID: f64 = 16.0;

/// Anchors whose unbounded tapes are kept: a camera pacing across a grid line does not
/// recompile them every time it crosses.
const UNBOUNDED_ANCHORS: usize = 8;

/// The unbounded objects' tapes at one anchor: `(object id, tape)` by ascending id.
pub type AnchoredTapes = Arc<Vec<(u32, Arc<Tape>)>>;

/// The unbounded objects' tapes at one anchor.
#[derive(Debug)]
struct UnboundedTapes {
    anchor: DVec3,
    tapes: AnchoredTapes,
}

impl Scene {
    /// Build a scene from top-level shapes.
    pub fn new(
        shapes: impl IntoIterator<Item = Shape>,
        env: Environment,
    ) -> Result<Scene, ShapeError> {
        let mut objects = Vec::new();
        for s in shapes {
            split_object(&s, None, &mut objects)?;
        }
        Ok(Scene::from_objects(objects, env))
    }

    /// Build from already-split objects.
    pub fn from_objects(objects: Vec<Object>, env: Environment) -> Scene {
        let boxes: Vec<Aabb> = objects.iter().map(|o| o.bounds).collect();
        Scene {
            bvh: Bvh::build(&boxes),
            objects,
            movers: Vec::new(),
            time: 0.0,
            edits: Vec::new(),
            unbounded: Arc::default(),
            env,
        }
    }

    /// Add `shape` (split at unions like any object) as moving objects that follow `motion`,
    /// placed at the scene's current time. Moving objects must be bounded.
    pub fn add_mover(
        &mut self,
        shape: &Shape,
        material: Option<Material>,
        motion: crate::motion::Motion,
    ) -> Result<(), ShapeError> {
        motion
            .validate()
            .map_err(|e| ShapeError(format!("mover: {e}")))?;
        let parts = split_parts(shape, material)?;
        if self.objects.len() + parts.len() > MAX_OBJECTS {
            return Err(ShapeError(format!(
                "too many objects (at most {MAX_OBJECTS})"
            )));
        }
        for (shape, material) in parts {
            if !shape_bounds(&shape).is_finite() {
                return Err(ShapeError(
                    "mover: a moving object must be bounded (no planes or infinite cylinders)"
                        .into(),
                ));
            }
            let (home, local) = match shape.node() {
                Node::Translate(o, c) => (*o, c.clone()),
                _ => (DVec3::ZERO, shape.clone()),
            };
            let mut mover = Mover {
                object: self.objects.len() as u32,
                tape: Arc::new(tape::compile(&local, DVec3::ZERO)?),
                local,
                home,
                material,
                pose: motion.pose(self.time),
                motion: motion.clone(),
            };
            let object = mover.build(&mover.pose)?;
            mover.object = self.objects.len() as u32;
            self.objects.push(object);
            self.movers.push(mover);
        }
        self.rebuild_bvh();
        Ok(())
    }

    /// The BVH over the objects as they are now, with the movers kept aside.
    pub(crate) fn rebuild_bvh(&mut self) {
        let boxes: Vec<Aabb> = self.objects.iter().map(|o| o.bounds).collect();
        let dynamic: Vec<u32> = self.movers.iter().map(|m| m.object).collect();
        self.bvh = Bvh::build_with(&boxes, &dynamic);
    }

    /// The moving objects.
    pub fn movers(&self) -> &[Mover] {
        &self.movers
    }

    /// The mover that object `id` is, if it is one.
    pub fn mover(&self, id: u32) -> Option<&Mover> {
        self.movers
            .binary_search_by_key(&id, |m| m.object)
            .ok()
            .map(|i| &self.movers[i])
    }

    /// The time the movers are placed at (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Place every mover at time `t` (s); returns the ids of the objects that moved. Only those
    /// change: their box, outline and place in the BVH, and for turning movers their tape.
    pub fn set_time(&mut self, t: f64) -> Vec<u32> {
        self.time = t;
        let mut moved = Vec::new();
        for i in 0..self.movers.len() {
            let pose = self.movers[i].motion.pose(t);
            if pose == self.movers[i].pose {
                continue;
            }
            // A valid mover stays valid at any pose of a valid motion; should a pose not build
            // (an offset beyond the extent limit), the object stays where it was.
            let Ok(object) = self.movers[i].build(&pose) else {
                continue;
            };
            let id = self.movers[i].object;
            self.movers[i].pose = pose;
            self.bvh.set_box(id, object.bounds);
            self.objects[id as usize] = object;
            moved.push(id);
        }
        moved
    }

    /// Replace object `id` (a still object; its box may have grown) and refit the BVH.
    pub(crate) fn replace_object(&mut self, id: u32, object: Object) {
        let grew = object.bounds != self.objects[id as usize].bounds;
        let unbounded = object.tape.is_none();
        self.objects[id as usize] = object;
        if grew {
            self.bvh.set_box(id, self.objects[id as usize].bounds);
        }
        if unbounded {
            // Clones of the scene share the old cache; this scene gets its own.
            self.unbounded = Arc::default();
        }
    }

    /// Append a still object (a piece an edit split off) and rebuild the BVH.
    pub(crate) fn push_objects(&mut self, objects: Vec<Object>) -> Result<Vec<u32>, ShapeError> {
        if self.objects.len() + objects.len() > MAX_OBJECTS {
            return Err(ShapeError(format!(
                "too many objects (at most {MAX_OBJECTS})"
            )));
        }
        let first = self.objects.len() as u32;
        let ids = (first..first + objects.len() as u32).collect();
        self.objects.extend(objects);
        self.rebuild_bvh();
        Ok(ids)
    }

    /// The unbounded objects' tapes (by object id) for evaluation at points relative to
    /// `origin`, and the anchor they are compiled at: `origin` rounded to the [`ANCHOR_GRID`].
    /// Compiled the first time an anchor is asked for, and kept for the last few anchors.
    pub fn unbounded_tapes(&self, origin: DVec3) -> (DVec3, AnchoredTapes) {
        let anchor = (origin / ANCHOR_GRID).round() * ANCHOR_GRID;
        let mut cache = self.unbounded.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = cache.iter().position(|u| u.anchor == anchor) {
            let hit = cache.remove(i);
            let tapes = hit.tapes.clone();
            cache.push(hit);
            return (anchor, tapes);
        }
        let tapes: AnchoredTapes = Arc::new(
            self.bvh
                .unbounded()
                .iter()
                .map(|&id| {
                    let shape = &self.objects[id as usize].shape;
                    // Every object compiled when the scene was built, so this cannot fail.
                    (
                        id,
                        Arc::new(tape::compile(shape, anchor).unwrap_or_default()),
                    )
                })
                .collect(),
        );
        if cache.len() >= UNBOUNDED_ANCHORS {
            cache.remove(0);
        }
        cache.push(UnboundedTapes {
            anchor,
            tapes: tapes.clone(),
        });
        (anchor, tapes)
    }

    /// This scene with its objects' cell grids (see [`crate::cells`]) built, or dropped: the
    /// same images either way, bit for bit; without them every sample runs an object's whole
    /// tape (to measure what pruning saves). Scenes are built with them.
    pub fn with_pruning(mut self, on: bool) -> Scene {
        for o in &mut self.objects {
            o.cells = if on { o.grid() } else { None };
        }
        self
    }

    /// What the objects' cell grids hold so far, summed over the objects that have one.
    pub fn pruning_stats(&self) -> crate::cells::CellStats {
        let mut sum = crate::cells::CellStats::default();
        for c in self.objects.iter().filter_map(|o| o.cells.as_ref()) {
            let s = c.stats();
            sum.grids += 1;
            sum.cells += s.cells;
            sum.built += s.built;
            sum.variants += s.variants;
        }
        sum
    }

    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// World box of all bounded objects (infinite objects ignored).
    pub fn finite_bounds(&self) -> Aabb {
        self.objects
            .iter()
            .filter(|o| o.bounds.is_finite())
            .fold(Aabb::EMPTY, |a, o| a.union(&o.bounds))
    }
}

/// Split `shape` at unions into objects appended to `out`, checking each compiles.
pub fn split_object(
    shape: &Shape,
    material: Option<Material>,
    out: &mut Vec<Object>,
) -> Result<(), ShapeError> {
    let parts = split_parts(shape, material)?;
    if out.len() + parts.len() > MAX_OBJECTS {
        return Err(ShapeError(format!(
            "too many objects (at most {MAX_OBJECTS})"
        )));
    }
    for (shape, material) in parts {
        out.extend(build_object(shape, material)?);
    }
    Ok(())
}

/// Split `shape` at unions into the shapes of its top-level objects, each with its material
/// (transforms above a union distributed over its parts): cheap, nothing is compiled.
pub fn split_parts(
    shape: &Shape,
    material: Option<Material>,
) -> Result<Vec<(Shape, Material)>, ShapeError> {
    let mut parts = Vec::new();
    distribute(shape, &mut Vec::new(), material, &mut parts)?;
    Ok(parts
        .into_iter()
        .map(|(shape, material)| {
            let material = material
                .or_else(|| first_material(&shape))
                .unwrap_or_default();
            (shape, material)
        })
        .collect())
}

/// The top-level objects of `shape`: compiled once (which checks it, e.g. its nesting depth),
/// boxed, outlined and given their cell grids; none if its box is empty (nothing to draw).
///
/// Usually one object. A shape mirrored across planes that its unmirrored part does not cross
/// (`wall.at(0, 9.5, 0).mirror(false, true, false)`: two walls facing each other) is one object
/// per mirrored copy, sharing one tape, each with the box of its own copy: the mirror's single box
/// spans the space between the copies (the colonnade's whole hall), where every step of every ray
/// would run the tape, while the copies' boxes let the scan skip them there. Each copy's value is
/// `max(tape, its box's signed distance)`, so their union is the mirror's field or a tighter bound,
/// never above the true distance (both terms are lower bounds of it).
pub fn build_object(shape: Shape, material: Material) -> Result<Vec<Object>, ShapeError> {
    build_object_in(shape, material, true)
}

/// [`build_object`], splitting mirrors into their copies or not.
fn build_object_in(
    shape: Shape,
    material: Material,
    split_mirrors: bool,
) -> Result<Vec<Object>, ShapeError> {
    let bounds = shape_bounds(&shape);
    let finite = bounds.is_finite();
    let anchor = if finite {
        placement(&shape).unwrap_or((bounds.lo + bounds.hi) * 0.5)
    } else {
        DVec3::ZERO
    };
    // Compiling checks the shape whether or not the tape is kept.
    let tape = tape::compile(&shape, anchor)?;
    if bounds.is_empty() {
        return Ok(Vec::new()); // e.g. an intersection of disjoint boxes.
    }
    let copies = if finite && split_mirrors {
        mirrored_copies(&shape)
    } else {
        None
    };
    let tape = finite.then(|| Arc::new(tape));
    let outline = Arc::new(crate::outline::Outline::new(&shape));
    let tight = crate::bounds::distance_above_bounds(&shape);
    let make = |bounds: Aabb, tight: bool| {
        let mut object = Object {
            outline: outline.clone(),
            cells: None,
            source: None,
            tape: tape.clone(),
            anchor,
            tight,
            shape: shape.clone(),
            material,
            bounds,
        };
        object.cells = object.grid();
        object
    };
    Ok(match copies {
        // A copy's box is smaller than the mirror's, so the tape may be below its distance.
        Some(boxes) => boxes.into_iter().map(|b| make(b, false)).collect(),
        None => vec![make(bounds, tight)],
    })
}

/// `shape` as one object however it is mirrored (`None` if its box is empty): for the pieces of
/// edits and for movers, whose object is the whole shape.
pub(crate) fn build_whole(shape: Shape, material: Material) -> Result<Option<Object>, ShapeError> {
    Ok(build_object_in(shape, material, false)?.into_iter().next())
}

/// The world boxes of the copies of a top-level mirror (under materials and translations) whose
/// unmirrored part lies on the positive side of every plane it is mirrored across, one per copy
/// (two, four or eight); `None` for any other shape.
fn mirrored_copies(s: &Shape) -> Option<Vec<Aabb>> {
    let mut offset = DVec3::ZERO;
    let mut s = s;
    let (axes, child) = loop {
        match s.node() {
            Node::Material(_, c) => s = c,
            Node::Translate(o, c) => {
                offset += *o;
                s = c;
            }
            Node::Mirror(axes, c) => break (*axes, c),
            _ => return None,
        }
    };
    let cb = shape_bounds(child);
    if !cb.is_finite() || cb.is_empty() || (0..3).any(|i| axes[i] && cb.lo[i] < 0.0) {
        return None;
    }
    let mut boxes = vec![cb];
    for (i, &flip) in axes.iter().enumerate() {
        if flip {
            let flipped: Vec<Aabb> = boxes
                .iter()
                .map(|b| {
                    let mut f = *b;
                    f.lo[i] = -b.hi[i];
                    f.hi[i] = -b.lo[i];
                    f
                })
                .collect();
            boxes.extend(flipped);
        }
    }
    Some(boxes.into_iter().map(|b| b.translated(offset)).collect())
}

impl Mover {
    /// The object at `pose`: for a motion that never turns, the tape compiled when the mover
    /// was added, anchored at the new placement (so it sees the numbers it was compiled for);
    /// else compiled anew.
    fn build(&self, pose: &crate::motion::Pose) -> Result<Object, ShapeError> {
        let shape = self.shape_at(pose)?;
        if self.motion.turns() {
            let mut o = build_whole(shape, self.material)?
                .ok_or_else(|| ShapeError("mover: the shape is empty".into()))?;
            o.cells = None;
            return Ok(o);
        }
        let bounds = shape_bounds(&shape);
        if bounds.is_empty() {
            return Err(ShapeError("mover: the shape is empty".into()));
        }
        Ok(Object {
            outline: Arc::new(crate::outline::Outline::new(&shape)),
            cells: None,
            source: None,
            tape: Some(self.tape.clone()),
            anchor: self.home + pose.offset,
            tight: crate::bounds::distance_above_bounds(&shape),
            shape,
            material: self.material,
            bounds,
        })
    }
}

impl Object {
    /// The object's grid of pruned cells, where it has a tape and a grid pays (see
    /// [`crate::cells::Cells::new`]).
    pub(crate) fn grid(&self) -> Option<Arc<crate::cells::Cells>> {
        let tape = self.tape.as_ref()?;
        crate::cells::Cells::new(&self.shape, &self.bounds, self.anchor, tape.clone()).map(Arc::new)
    }
}

/// Rings of at most this many copies (`repeat_polar` at the top of an object, under unions,
/// materials and placements) are split into one object per copy, like the operands of a union:
/// the scan then skips the copies whose boxes are farther than what it has found, where one
/// object's box around the whole ring made every sample inside the ring evaluate it (the
/// grotto's ten lathe-turned columns, three copies per sample, were 38 % of its instructions per
/// frame; see the performance journal). The union of the copies is also exact where the ring's
/// node bounds the copies beyond a sample's neighbours. Larger rings stay one node, three copies
/// a sample.
pub const SPLIT_POLAR: usize = 64;

/// A transform above a union, to be re-applied to each part.
enum Wrap {
    Translate(DVec3),
    Rotate(glam::DQuat),
    Scale(f32),
}

/// Does `s` split into several objects (a union, a material over one, or a ring of copies)?
fn splits(s: &Shape) -> bool {
    match s.node() {
        Node::Union(_) | Node::Material(..) => true,
        Node::Warp(crate::shape::Warp::RepeatPolar(n), c) => {
            *n as usize <= SPLIT_POLAR && shape_bounds(c).is_finite()
        }
        _ => false,
    }
}

fn distribute(
    s: &Shape,
    wraps: &mut Vec<Wrap>,
    material: Option<Material>,
    out: &mut Vec<(Shape, Option<Material>)>,
) -> Result<(), ShapeError> {
    let inner = |c: &Shape, w: Wrap, wraps: &mut Vec<Wrap>, out: &mut Vec<_>| {
        wraps.push(w);
        let r = distribute(c, wraps, material, out);
        wraps.pop();
        r
    };
    match s.node() {
        Node::Union(cs) => {
            for c in cs {
                distribute(c, wraps, material, out)?;
            }
        }
        Node::Material(m, c) => distribute(c, wraps, material.or(Some(*m)), out)?,
        Node::Translate(o, c) if splits(c) => inner(c, Wrap::Translate(*o), wraps, out)?,
        Node::Rotate(q, c) if splits(c) => inner(c, Wrap::Rotate(*q), wraps, out)?,
        Node::Scale(k, c) if splits(c) => inner(c, Wrap::Scale(*k), wraps, out)?,
        // A ring of copies is the union of its copies: each its own object, culled by its own
        // box (see [`SPLIT_POLAR`]).
        Node::Warp(crate::shape::Warp::RepeatPolar(n), c) if splits(s) => {
            let step = std::f64::consts::TAU / *n as f64;
            for i in 0..*n {
                let turn = glam::DQuat::from_rotation_z(step * i as f64);
                inner(c, Wrap::Rotate(turn), wraps, out)?;
            }
        }
        _ => {
            let mut shape = s.clone();
            for w in wraps.iter().rev() {
                shape = match w {
                    Wrap::Translate(o) => shape.translate(*o)?,
                    Wrap::Rotate(q) => Shape(std::sync::Arc::new(Node::Rotate(*q, shape))),
                    Wrap::Scale(k) => shape.scale(*k)?,
                };
            }
            out.push((shape, material));
        }
    }
    Ok(())
}

/// The translation that places `s` in the world, if its top is one (through materials): compiled
/// relative to it, the object's tape has no translation of its own left to add.
pub(crate) fn placement(s: &Shape) -> Option<DVec3> {
    match s.node() {
        Node::Translate(o, c) => Some(*o + placement(c).unwrap_or(DVec3::ZERO)),
        Node::Material(_, c) => placement(c),
        _ => None,
    }
}

/// The first material met going down the first operands.
fn first_material(s: &Shape) -> Option<Material> {
    match s.node() {
        Node::Material(m, _) => Some(*m),
        Node::Union(cs) => cs.first().and_then(first_material),
        Node::Intersect(a, _)
        | Node::Subtract(a, _)
        | Node::SmoothUnion(a, _, _)
        | Node::SmoothIntersect(a, _, _)
        | Node::SmoothSubtract(a, _, _) => first_material(a),
        Node::Translate(_, c)
        | Node::Rotate(_, c)
        | Node::Scale(_, c)
        | Node::ScaleXyz(_, c)
        | Node::Mirror(_, c)
        | Node::Warp(_, c) => first_material(c),
        Node::SmoothUnionAll(cs, _) => cs.first().and_then(first_material),
        Node::Repeat { child, .. } => first_material(child),
        _ => None,
    }
}
