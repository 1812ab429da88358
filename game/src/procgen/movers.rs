//! The procedural level's moving objects, placed where they matter: in a platform room a lift
//! from the floor up to the platform (whose pickup it serves besides the stairs), in front of
//! the first pickups on the ground a sliding door in one of the room's doorways, and in the
//! spawn room a low shuttle gliding across the floor, the first thing a new player can ride.
//!
//! They take no numbers from the level's generator, so adding them left every other shape of a
//! seed where it was. Every door starts open and every lift at the bottom at time 0, so the
//! playability check (which sees the level at time 0) walks the same floor the player first
//! meets.

use super::build::{slab, PLATFORM_H};
use super::layout::{Kind, Layout, Room, DOOR_HALF, DOOR_SPRING, WALL};
use engine::motion::{Motion, Repeat};
use engine::{Material, Shape, ShapeError};
use glam::{DVec3, Vec3};

/// Most lifts and doors per level.
pub const MAX_LIFTS: usize = 2;
pub const MAX_DOORS: usize = 2;

/// Thickness of a lift's pad (m): low enough to step onto from the floor.
pub const PAD: f64 = 0.15;

/// One moving object.
pub struct Placed {
    pub shape: Shape,
    pub material: Material,
    pub motion: Motion,
}

fn metal(c: [f32; 3]) -> Material {
    Material {
        color: Vec3::from(c),
        emissive: 0.0,
    }
}

/// The level's movers.
pub fn movers(layout: &Layout) -> Result<Vec<Placed>, ShapeError> {
    let mut out = vec![shuttle(&layout.rooms[0])?];
    for r in layout
        .rooms
        .iter()
        .filter(|r| r.kind == Kind::Platform)
        .take(MAX_LIFTS)
    {
        out.push(lift(r)?);
    }
    let doors = layout
        .rooms
        .iter()
        .enumerate()
        .filter(|(_, r)| r.pickup && r.kind != Kind::Platform)
        .filter_map(|(i, r)| (0..4).find(|&s| layout.door(i, s)).map(|s| (r, s)))
        .take(MAX_DOORS);
    for (r, side) in doors {
        out.push(door(r, side)?);
    }
    Ok(out)
}

/// A pad beside the platform's open edge, rising from the floor to the platform's top.
fn lift(r: &Room) -> Result<Placed, ShapeError> {
    let (sx, sy) = r.corner;
    let f = r.floor;
    // Local frame as the platform's: x toward its corner's x side, y toward its y side.
    let (x0, x1) = (r.hx - 2.4, r.hx - 0.6);
    let (y0, y1) = (r.hy - 5.0, r.hy - 3.1);
    let (ax, ay) = (r.cx + sx * x0, r.cy + sy * y0);
    let (bx, by) = (r.cx + sx * x1, r.cy + sy * y1);
    let pad = slab(
        DVec3::new(ax.min(bx), ay.min(by), f),
        DVec3::new(ax.max(bx), ay.max(by), f + PAD),
    )?;
    Ok(Placed {
        shape: pad,
        material: metal([0.75, 0.62, 0.3]),
        motion: Motion {
            keys: vec![DVec3::ZERO, DVec3::new(0.0, 0.0, PLATFORM_H - PAD)],
            period: 3.0,
            pause: 2.0,
            smooth: true,
            repeat: Repeat::PingPong,
            ..Motion::default()
        },
    })
}

/// A panel in the doorway on `side` of `r`, sliding sideways into the wall and back; open at 0.
fn door(r: &Room, side: usize) -> Result<Placed, ShapeError> {
    let along_x = side % 2 == 1;
    let (cu, cv, hv) = if along_x {
        (r.cx, r.cy, r.hy)
    } else {
        (r.cy, r.cx, r.hx)
    };
    let sign = if side < 2 { 1.0 } else { -1.0 };
    let mid = cv + sign * (hv + 0.5 * WALL);
    let f = r.floor;
    let panel = super::build::uv_slab(
        along_x,
        (cu - DOOR_HALF, cu + DOOR_HALF),
        (mid - 0.06, mid + 0.06),
        (f, f + DOOR_SPRING),
    )?;
    let slide = if along_x { DVec3::X } else { DVec3::Y } * (2.0 * DOOR_HALF + 0.05);
    let (period, pause) = (1.5, 2.5);
    Ok(Placed {
        shape: panel,
        material: metal([0.55, 0.32, 0.22]),
        motion: Motion {
            // Closed at the first key, open (inside the wall) at the second; the phase starts it
            // held open.
            keys: vec![DVec3::ZERO, slide],
            period,
            pause,
            phase: period + pause,
            smooth: true,
            ..Motion::default()
        },
    })
}

/// A low slab gliding back and forth across the spawn room, beside the spawn.
fn shuttle(r: &Room) -> Result<Placed, ShapeError> {
    let f = r.floor;
    let c = DVec3::new(r.cx, r.cy + 3.0, f);
    let pad = slab(
        c + DVec3::new(-1.0, -1.0, 0.0),
        c + DVec3::new(1.0, 1.0, PAD),
    )?;
    let reach = (r.hx - 4.0).clamp(1.0, 6.0);
    Ok(Placed {
        shape: pad,
        material: metal([0.4, 0.55, 0.7]),
        motion: Motion {
            keys: vec![DVec3::new(-reach, 0.0, 0.0), DVec3::new(reach, 0.0, 0.0)],
            period: 5.0,
            pause: 1.0,
            smooth: true,
            ..Motion::default()
        },
    })
}
