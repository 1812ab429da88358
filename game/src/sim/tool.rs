//! The carving tool: aimed along the player's view, it carves a ball out of whatever the
//! crosshair hits, or (the second mode) adds a ball of material blended into it. Held down, it
//! fires every [`REPEAT`] seconds of simulation time, so carving is as deterministic as walking.
//!
//! The edit goes to the engine ([`engine::Scene::apply_edit`]), which rebuilds only the pieces
//! of the world the ball reaches; the collider follows the same objects. A carve is big enough
//! for the player to dig through a wall: a carve at head height and one at the wall's foot open
//! a passage the capsule walks through. Added material is never placed where it would bury the
//! player: a ball that would reach the capsule is refused; nor does a carve reach the level's
//! bottom ([`KEEP_BOTTOM`]), so no one digs out of the world.

use engine::edit::{Edit, EditError, EditKind};
use glam::{DVec3, Vec3};

/// Radius of a carved ball (m). Two, at head height and at the foot of a wall, open a passage
/// the 0.6 m wide, 1.75 m tall capsule walks through. It has to be this large because inside a
/// hole the field is a bound, `max(wall, −ball)`: near the hole's mouth the wall's own distance
/// is small, so the capsule only passes where it is within `radius − 0.3` of a carve's centre
/// (at 0.75 or 0.9 m the player stuck at the mouth).
pub const CARVE_RADIUS: f32 = 1.1;
/// Radius and blend radius of an added ball (m).
pub const ADD_RADIUS: f32 = 0.45;
pub const ADD_SMOOTH: f32 = 0.25;
/// Farthest the tool reaches along the view (m).
pub const RANGE: f32 = 12.0;
/// Least thickness the tool leaves at the bottom of the level (m): no carve reaches lower
/// than this above the lowest surface, so digging down never opens a way out of the world.
pub const KEEP_BOTTOM: f64 = 0.25;

/// Seconds between shots while the button is held.
pub const REPEAT: f64 = 0.15;

/// What the tool does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Carve,
    Add,
}

/// What one shot did.
#[derive(Clone, Debug, PartialEq)]
pub enum Shot {
    /// Nothing in range under the crosshair.
    Miss,
    /// The edit was made at `at` (world).
    Done { at: Vec3, mode: Mode },
    /// The engine refused it (budget full, nothing to add to), or it would bury the player.
    Refused(String),
}

/// How far into the surface a carve's centre goes (m): half a wall's thickness, so a carve
/// opens a wall equally wide on both faces.
pub const BITE: f32 = 0.15;

/// The edit a shot makes where it hits a surface with this normal: a carve centred [`BITE`]
/// into the surface, an addition pushed out of it by half its radius.
pub fn aim(mode: Mode, hit: Vec3, normal: Vec3) -> Edit {
    match mode {
        Mode::Carve => Edit {
            kind: EditKind::Carve,
            centre: (hit - normal * BITE).as_dvec3(),
            radius: CARVE_RADIUS,
        },
        Mode::Add => Edit {
            kind: EditKind::Add { smooth: ADD_SMOOTH },
            centre: (hit + normal * (ADD_RADIUS * 0.5)).as_dvec3(),
            radius: ADD_RADIUS,
        },
    }
}

/// Would an addition's ball (grown by its blend) reach the capsule `a`–`b` of `radius`?
pub fn buries(edit: &Edit, a: Vec3, b: Vec3, radius: f32) -> bool {
    let reach = match edit.kind {
        EditKind::Add { smooth } => edit.radius + smooth,
        EditKind::Carve => return false,
    };
    let c: DVec3 = edit.centre;
    super::pickups::segment_distance(c.as_vec3(), a, b) < reach + radius + 0.05
}

/// The message for a refused edit.
pub fn refusal(e: &EditError) -> String {
    match e {
        EditError::BudgetFull => format!("{e}"),
        _ => format!("cannot edit here: {e}"),
    }
}
