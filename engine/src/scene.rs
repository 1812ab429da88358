//! A scene: top-level objects (shape + material + bounding box) in a BVH, plus camera, lighting,
//! background, fog, named camera paths and the level's render-quality defaults.
//!
//! Adding a union splits it into separate objects (each keeps its own material and box), so culling works
//! per part; translations, rotations and scales above a union are distributed over its parts.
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
}

/// Directional light plus ambient term: `colour × (ambient + diffuse · max(0, n · sun))`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lighting {
    /// Unit direction toward the light.
    pub sun: Vec3,
    pub ambient: f32,
    pub diffuse: f32,
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            sun: Vec3::new(-1.0, -1.3, 1.0).normalize(),
            ambient: 0.2,
            diffuse: 1.0,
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

/// One top-level object of `shape`: compiled (which checks it, e.g. its nesting depth), boxed,
/// outlined and given its cell grid; `None` if its box is empty (nothing to draw).
pub fn build_object(shape: Shape, material: Material) -> Result<Option<Object>, ShapeError> {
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
        return Ok(None); // e.g. an intersection of disjoint boxes.
    }
    let mut object = Object {
        outline: Arc::new(crate::outline::Outline::new(&shape)),
        cells: None,
        tape: finite.then(|| Arc::new(tape)),
        anchor,
        tight: crate::bounds::distance_above_bounds(&shape),
        shape,
        material,
        bounds,
    };
    object.cells = object.grid();
    Ok(Some(object))
}

impl Mover {
    /// The object at `pose`: for a motion that never turns, the tape compiled when the mover
    /// was added, anchored at the new placement (so it sees the numbers it was compiled for);
    /// else compiled anew.
    fn build(&self, pose: &crate::motion::Pose) -> Result<Object, ShapeError> {
        let shape = self.shape_at(pose)?;
        if self.motion.turns() {
            let mut o = build_object(shape, self.material)?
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

/// A transform above a union, to be re-applied to each part.
enum Wrap {
    Translate(DVec3),
    Rotate(glam::DQuat),
    Scale(f32),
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
        Node::Translate(o, c) if matches!(c.node(), Node::Union(_) | Node::Material(..)) => {
            inner(c, Wrap::Translate(*o), wraps, out)?
        }
        Node::Rotate(q, c) if matches!(c.node(), Node::Union(_) | Node::Material(..)) => {
            inner(c, Wrap::Rotate(*q), wraps, out)?
        }
        Node::Scale(k, c) if matches!(c.node(), Node::Union(_) | Node::Material(..)) => {
            inner(c, Wrap::Scale(*k), wraps, out)?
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
        | Node::Mirror(_, c) => first_material(c),
        Node::Repeat { child, .. } => first_material(child),
        _ => None,
    }
}
