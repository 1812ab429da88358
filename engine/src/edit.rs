//! Editing a built scene: carving a ball out of the world, or adding a ball of material blended
//! smoothly into what it touches, with every compiled structure kept exact and only what the
//! edit reaches rebuilt.
//!
//! An edit is one more CSG node on the objects it reaches: a carve subtracts its ball from every
//! still object whose box meets the ball; an addition smooth-unions its ball into the nearest
//! one (whose material it takes). The node goes *inside* the object's top-level translation, so
//! the object keeps its anchor, and a scene built from scratch out of the edited shapes anchors
//! and compiles them identically: the same field, bit for bit.
//!
//! Large objects are cut into pieces where an edit reaches them, first: the object is halved
//! (on the world grid of [`PIECE`] metres where it can be), and the halves the edit reaches are
//! halved again until they are at most a piece and a half across; each piece is the object
//! intersected with its box, and the pieces' union is the object again. Only the small pieces
//! near the edit take its ball. That keeps an edit's cost local, as Dreams does with the bricks
//! of its edit lists and Claybook with those of its edited volume: without it a wall carved 50
//! times runs 50 balls everywhere along it, and a cone march's reaches (which take an object's
//! whole tape) pay for every one of them. Halving rather than cutting the whole object into a
//! grid keeps a first edit's cost to a dozen small objects even for the 110 m ground under a
//! procedural level (a grid made 3,000 pieces of it and took 100 ms).
//!
//! What carving costs the renderer (`proc:1 --carves 500`, 640x360, 1 thread; see
//! `docs/performance.md`, 2026-12-24): 10.7x the instructions per frame of the same view before
//! the carves with shadows and occlusion (89.9M → 963.9M), 11.7x without (44.4M → 518.5M).
//! The view itself changes: the camera's room becomes see-through, so 1,337 objects are visible
//! instead of 420, a ray's lists hold more objects, and evaluations per pixel grow 2.2x (4.5x
//! without shadows). Per object the carves are few (1,590 of the 1,849 objects have at most four
//! cuts), so grouping a piece's cuts under box guards ([`crate::tape`]) saved under 1 %.
//!
//! **Cells.** An edited piece keeps its grid of pruned cells ([`crate::cells`]) except for the
//! cells the edit can change. A carve `max(f, −b)` leaves `f` exactly where `−b < f`: outside
//! the solid wherever the point is outside the ball, and inside it where the point is farther
//! from the ball than the solid is deep, which is at most half the box's smallest side (a
//! Lipschitz bound is non-negative on the box's faces). So the cells whose balls come within
//! that depth of the carve are cleared and re-prune on their next sample, and all others keep
//! their tapes. A smooth addition changes the field wherever its ball is within the blend radius
//! of being the nearer surface, which is not local, so its piece's grid starts over.
//!
//! Carving and adding leave moving objects and unbounded objects (ground planes) alone: a
//! mover's shape is rebuilt at every pose, and an unbounded object has no box to keep the
//! cost of its carves local. The scene takes at most [`MAX_EDITS`] edits; past that an edit is
//! refused with [`EditError::BudgetFull`] until the level is loaded again. [`snippet`] writes
//! the edits as the script calls that redo them.

use crate::bounds::{distance_above_bounds, shape_bounds, Aabb};
use crate::outline::{Outline, Solid};
use crate::scene::{placement, Object, Scene};
use crate::shape::{Node, Shape, ShapeError};
use crate::tape;
use glam::{DVec3, Vec3};
use std::sync::Arc;

/// Most edits one scene takes.
pub const MAX_EDITS: usize = 10_000;

/// Side of the world grid that large objects are cut into before their first edit (m).
pub const PIECE: f64 = 2.0;

/// Smallest and largest radius of an edit's ball (m), and largest blend radius.
pub const MIN_RADIUS: f32 = 0.01;
pub const MAX_RADIUS: f32 = 20.0;
pub const MAX_SMOOTH: f32 = 5.0;

/// What an edit does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EditKind {
    /// Subtract the ball from every still object it reaches.
    Carve,
    /// Smooth-union the ball into the nearest still object, with blend radius `smooth`.
    Add { smooth: f32 },
}

/// One edit: a ball of `radius` around `centre` (world metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edit {
    pub kind: EditKind,
    pub centre: DVec3,
    pub radius: f32,
}

/// Why an edit was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum EditError {
    /// The scene has taken [`MAX_EDITS`] edits.
    BudgetFull,
    /// The ball of an addition reaches no still object.
    NothingThere,
    /// A bad number (non-finite, out of range).
    Invalid(String),
}

impl std::fmt::Display for EditError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EditError::BudgetFull => write!(
                f,
                "edit budget full: the level has taken {MAX_EDITS} edits; reload it to edit again"
            ),
            EditError::NothingThere => write!(f, "nothing there to add material to"),
            EditError::Invalid(m) => write!(f, "{m}"),
        }
    }
}

/// What one edit rebuilt.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EditReport {
    /// Objects whose shape changed, by id (pieces included).
    pub objects: Vec<u32>,
    /// Objects cut into pieces, and pieces made.
    pub split: usize,
    pub pieces: usize,
    /// Cells cleared and cells kept in the changed objects' grids.
    pub cells_cleared: usize,
    pub cells_kept: usize,
}

impl Edit {
    fn validate(&self) -> Result<(), EditError> {
        let bad = |m: String| Err(EditError::Invalid(m));
        if !self.centre.is_finite() || self.centre.abs().max_element() > crate::shape::MAX_EXTENT {
            return bad(format!(
                "the centre must be finite and within {:e}, got {}",
                crate::shape::MAX_EXTENT,
                self.centre
            ));
        }
        if !(MIN_RADIUS..=MAX_RADIUS).contains(&self.radius) {
            return bad(format!(
                "the radius must be between {MIN_RADIUS} and {MAX_RADIUS} m, got {}",
                self.radius
            ));
        }
        if let EditKind::Add { smooth } = self.kind {
            if !(0.0..=MAX_SMOOTH).contains(&smooth) {
                return bad(format!(
                    "the blend radius must be between 0 and {MAX_SMOOTH} m, got {smooth}"
                ));
            }
        }
        Ok(())
    }

    /// The blend radius (0 for a carve).
    fn smooth(&self) -> f64 {
        match self.kind {
            EditKind::Add { smooth } => smooth as f64,
            EditKind::Carve => 0.0,
        }
    }

    /// The ball's box.
    pub fn bounds(&self) -> Aabb {
        let r = DVec3::splat(self.radius as f64);
        Aabb {
            lo: self.centre - r,
            hi: self.centre + r,
        }
    }

    /// The script call that makes this edit.
    pub fn script(&self) -> String {
        // Centres are kept to `f32` (see `Scene::apply_edit`), which scripts read exactly.
        let c = self.centre.as_vec3();
        match self.kind {
            EditKind::Carve => format!("carve([{}, {}, {}], {});", c.x, c.y, c.z, self.radius),
            EditKind::Add { smooth } => format!(
                "blob([{}, {}, {}], {}, {});",
                c.x, c.y, c.z, self.radius, smooth
            ),
        }
    }
}

/// The edits as script lines a designer can paste into the level to make them again.
pub fn snippet(edits: &[Edit]) -> String {
    let mut s = format!("// {} edits made in the game\n", edits.len());
    for e in edits {
        s += &e.script();
        s.push('\n');
    }
    s
}

impl Scene {
    /// The edits applied so far, in order.
    pub fn edits(&self) -> &[Edit] {
        &self.edits
    }

    /// Edits the scene will still take.
    pub fn edits_left(&self) -> usize {
        MAX_EDITS.saturating_sub(self.edits.len())
    }

    /// Apply `edit` (see the module doc): only the objects its ball reaches are rebuilt, and in
    /// their grids only the cells it can change are cleared.
    /// The centre is rounded to `f32` first, the precision scripts give, so the edits written as
    /// a snippet ([`snippet`]) and loaded again make the same scene.
    pub fn apply_edit(&mut self, edit: Edit) -> Result<EditReport, EditError> {
        edit.validate()?;
        let edit = Edit {
            centre: edit.centre.as_vec3().as_dvec3(),
            ..edit
        };
        if self.edits.len() >= MAX_EDITS {
            return Err(EditError::BudgetFull);
        }
        let invalid = |e: ShapeError| EditError::Invalid(e.0);
        let reach = match edit.kind {
            EditKind::Carve => edit.bounds(),
            EditKind::Add { smooth } => edit.bounds().expand(smooth as f64),
        };
        let mut report = EditReport::default();
        let mut ids = self.still_objects_in(&reach);
        if let EditKind::Add { .. } = edit.kind {
            let nearest = ids
                .iter()
                .map(|&id| (self.distance_of(id, edit.centre), id))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            match nearest {
                Some((d, id)) if d <= (edit.radius as f64) + edit.smooth() => ids = vec![id],
                _ => return Err(EditError::NothingThere),
            }
        }
        // Cut large objects toward the edit first; it then goes to the small pieces it reaches.
        let mut targets = Vec::new();
        let mut new_objects = Vec::new();
        for id in ids {
            let o = &self.objects()[id as usize];
            if !is_large(o) {
                targets.push(id);
                continue;
            }
            let (near, far) = cut(o, &reach).map_err(invalid)?;
            report.split += 1;
            report.pieces += near.len() + far.len();
            let mut near = near.into_iter();
            let mut far = far.into_iter();
            // The object's own slot takes a near piece (or a far one); the rest are appended.
            if let Some(first) = near.next() {
                self.replace_object(id, first);
                targets.push(id);
            } else if let Some(first) = far.next() {
                self.replace_object(id, first);
            }
            for n in near {
                targets.push((self.objects().len() + new_objects.len()) as u32);
                new_objects.push(n);
            }
            new_objects.extend(far);
        }
        if !new_objects.is_empty() {
            self.push_objects(new_objects).map_err(invalid)?;
        }
        if let EditKind::Add { .. } = edit.kind {
            let best = targets
                .iter()
                .map(|&id| (self.distance_of(id, edit.centre), id))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            targets = best.map(|(_, id)| vec![id]).unwrap_or_default();
        }
        for id in targets {
            let (object, cleared, kept) =
                edited(&self.objects()[id as usize], &edit).map_err(invalid)?;
            report.cells_cleared += cleared;
            report.cells_kept += kept;
            self.replace_object(id, object);
            report.objects.push(id);
        }
        self.edits.push(edit);
        Ok(report)
    }

    /// Still, bounded objects whose box meets `region`.
    fn still_objects_in(&self, region: &Aabb) -> Vec<u32> {
        let mut ids = Vec::new();
        self.bvh()
            .query(|b| !b.intersect(region).is_empty(), &mut ids);
        ids.retain(|&id| {
            let o = &self.objects()[id as usize];
            o.bounds.is_finite() && self.mover(id).is_none()
        });
        ids
    }

    /// Object `id`'s field at `p` (world), from its full tape.
    fn distance_of(&self, id: u32, p: DVec3) -> f64 {
        let o = &self.objects()[id as usize];
        match &o.tape {
            Some(t) => {
                let q = (p - o.anchor).as_vec3();
                let d = t.eval(q) as f64;
                // Lipschitz bounds may be loose far away; the box keeps them honest.
                d.max(o.bounds.distance(p))
            }
            None => f64::INFINITY,
        }
    }
}

/// `s` with `f` applied inside its top-level translation, and that translation (or zero).
fn in_frame(
    s: &Shape,
    f: impl FnOnce(&Shape, DVec3) -> Result<Shape, ShapeError>,
) -> Result<Shape, ShapeError> {
    match s.node() {
        Node::Translate(o, c) => f(c, *o)?.translate(*o),
        _ => f(s, DVec3::ZERO),
    }
}

/// The object with `edit` applied, and the cells of its grid cleared and kept.
fn edited(o: &Object, edit: &Edit) -> Result<(Object, usize, usize), ShapeError> {
    let ball = Shape::sphere(edit.radius)?;
    let shape = in_frame(&o.shape, |c, at| {
        let ball = ball.translate(edit.centre - at)?;
        match edit.kind {
            EditKind::Carve => Ok(c.subtract(&ball)),
            EditKind::Add { smooth } => c.smooth_union(&ball, smooth.max(1e-4)),
        }
    })?;
    let full = shape_bounds(&shape);
    let anchor = placement(&shape).unwrap_or((full.lo + full.hi) * 0.5);
    // A mirrored copy (see `scene::build_object`) answers for its own box only, smaller than its
    // shape's: a carve keeps that box, an addition grows it by the ball and its blend. Any other
    // object takes its new shape's box, as a build from scratch would.
    let bounds = if o.bounds == shape_bounds(&o.shape) {
        full
    } else {
        let r = edit.radius as f64
            + match edit.kind {
                EditKind::Carve => 0.0,
                EditKind::Add { smooth } => smooth as f64,
            };
        let reach = match edit.kind {
            EditKind::Carve => o.bounds,
            EditKind::Add { .. } => o.bounds.union(&Aabb {
                lo: edit.centre - DVec3::splat(r),
                hi: edit.centre + DVec3::splat(r),
            }),
        };
        full.intersect(&reach)
    };
    let tape = Arc::new(tape::compile(&shape, anchor)?);
    let mut object = Object {
        outline: Arc::new(Outline::new(&shape)),
        cells: None,
        source: o.source.clone(),
        tape: Some(tape.clone()),
        anchor,
        // A box smaller than the shape's may be above the tape.
        tight: bounds == full && distance_above_bounds(&shape),
        shape,
        material: o.material,
        bounds,
    };
    let (mut cleared, mut kept) = (0, 0);
    object.cells = match (&o.cells, edit.kind) {
        (Some(cells), EditKind::Carve) if anchor == o.anchor && bounds == o.bounds => {
            // Deepest a point can be inside the solid (see the module doc), plus rounding.
            let size = bounds.hi - bounds.lo;
            let depth = 0.5 * size.min_element() + 1e-3 + 1e-5 * size.max_element();
            let r = edit.radius as f64 + depth;
            let (grid, n) = cells.edited(&object.shape, tape, edit.centre, r);
            cleared = n;
            kept = grid.len() - n;
            Some(Arc::new(grid))
        }
        _ => object.grid(),
    };
    Ok((object, cleared, kept))
}

/// Is `o` cut before it is edited (bigger than a piece and a half along some axis)?
fn is_large(o: &Object) -> bool {
    (o.bounds.hi - o.bounds.lo).max_element() > PIECE * 1.5
}

/// `o` cut in two, and the halves the edit's `reach` meets cut again, until those are small:
/// the small pieces `reach` meets, and the other pieces (each large part left whole). A handful
/// of pieces per cut, however large the object: the 110 m ground of a procedural level becomes
/// about a dozen. Cuts fall on the world grid of [`PIECE`] metres where one is inside the box,
/// so pieces of neighbouring edits line up; halves with no solid are dropped.
fn cut(o: &Object, reach: &Aabb) -> Result<(Vec<Object>, Vec<Object>), ShapeError> {
    let source = uncut(&o.shape);
    let (mut near, mut far) = (Vec::new(), Vec::new());
    let mut work = vec![o.bounds];
    while let Some(b) = work.pop() {
        let size = b.hi - b.lo;
        let axis = if size.x >= size.y && size.x >= size.z {
            0
        } else if size.y >= size.z {
            1
        } else {
            2
        };
        let mid = 0.5 * (b.lo[axis] + b.hi[axis]);
        let grid = (mid / PIECE).round() * PIECE;
        let at = if grid > b.lo[axis] + 0.25 * PIECE && grid < b.hi[axis] - 0.25 * PIECE {
            grid
        } else {
            mid
        };
        let (mut lo_half, mut hi_half) = (b, b);
        lo_half.hi[axis] = at;
        hi_half.lo[axis] = at;
        for h in [lo_half, hi_half] {
            if o.outline.solid_in(&h) == Solid::Absent {
                continue;
            }
            let meets = !h.intersect(reach).is_empty();
            let large = (h.hi - h.lo).max_element() > PIECE * 1.5;
            if meets && large {
                work.push(h);
                continue;
            }
            let Some(piece) = piece(&source, &h, o.material)? else {
                continue;
            };
            if meets {
                near.push(piece);
            } else {
                far.push(piece);
            }
        }
    }
    Ok((near, far))
}

/// The shape a piece was cut from (a piece is `Translate(c, Intersect(s, Box))`, whose box is
/// its own region, so cutting `s` by a smaller box gives the same solid there), or `shape`.
fn uncut(shape: &Shape) -> Shape {
    if let Node::Translate(c, inner) = shape.node() {
        if let Node::Intersect(s, b) = inner.node() {
            if matches!(b.node(), Node::Box { .. }) {
                if let Ok(s) = s.translate(*c) {
                    return s;
                }
            }
        }
    }
    shape.clone()
}

/// `source` intersected with the box `region`, anchored at the region's centre.
fn piece(
    source: &Shape,
    region: &Aabb,
    material: crate::shape::Material,
) -> Result<Option<Object>, ShapeError> {
    let centre = (region.lo + region.hi) * 0.5;
    let half = ((region.hi - region.lo) * 0.5).as_vec3();
    let shape = source
        .translate(-centre)?
        .intersect(&Shape::cuboid(half.max(Vec3::splat(1e-4)))?)
        .translate(centre)?;
    crate::scene::build_whole(shape, material)
}
