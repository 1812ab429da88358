//! The default camera and the "flythrough" camera path: a depth-first walk through the rooms at eye
//! height, through the middle of each doorway and corridor (keys on room centres and door centres, which
//! line up, so the interpolated curve stays inside the corridors).

use super::layout::{Layout, Room, WALL};
use engine::{CameraPath, Keyframe};
use glam::DVec3;

/// Eye height of the flythrough above the floor (m).
pub const EYE: f64 = 1.7;
/// Most keyframes in the flythrough.
pub const MAX_KEYS: usize = 64;

fn centre(r: &Room) -> DVec3 {
    DVec3::new(r.cx, r.cy, r.floor + EYE)
}

/// The middle of the doorway of room `r` toward room `to`, at eye height.
fn door(r: &Room, to: &Room) -> DVec3 {
    let (dx, dy) = (to.gx as f64 - r.gx as f64, to.gy as f64 - r.gy as f64);
    DVec3::new(
        r.cx + dx * (r.hx + WALL * 0.5),
        r.cy + dy * (r.hy + WALL * 0.5),
        r.floor + EYE,
    )
}

/// Positions of the walk, starting in room 0.
fn walk(layout: &Layout) -> Vec<DVec3> {
    let mut keys = vec![centre(&layout.rooms[0])];
    let mut seen = vec![false; layout.rooms.len()];
    fn visit(l: &Layout, i: usize, seen: &mut [bool], keys: &mut Vec<DVec3>) {
        seen[i] = true;
        for (j, _) in l.neighbours(i) {
            if seen[j] || keys.len() + 4 > MAX_KEYS {
                continue;
            }
            let (a, b) = (&l.rooms[i], &l.rooms[j]);
            keys.extend([door(a, b), door(b, a), centre(b)]);
            visit(l, j, seen, keys);
            if keys.len() + 3 <= MAX_KEYS {
                keys.extend([door(b, a), door(a, b), centre(a)]);
            }
        }
    }
    visit(layout, 0, &mut seen, &mut keys);
    keys
}

/// The flythrough: each key looks at the next one.
pub fn flythrough(layout: &Layout) -> CameraPath {
    let pos = walk(layout);
    let mut path = CameraPath::default();
    for (i, &p) in pos.iter().enumerate() {
        let target = match pos.get(i + 1) {
            Some(&n) if n.distance(p) > 1e-6 => n,
            _ if i > 0 => p + (p - pos[i - 1]),
            _ => p + DVec3::Y,
        };
        path.keys.push(Keyframe {
            position: p,
            target,
        });
    }
    path
}
