//! The level's plan before any geometry: a grid of rooms (size, floor height, kind, palette) and the
//! corridors joining neighbours — a random spanning tree of the grid plus a few extra edges for loops,
//! so every room is reachable.

use super::rng::Rng;

/// Rooms per side of the grid.
pub const GRID: usize = 4;
/// Distance between room centres (m).
pub const CELL: f64 = 26.0;
/// Wall thickness (m).
pub const WALL: f64 = 0.3;
/// Wall height above a room's floor (m).
pub const WALL_H: f64 = 6.0;
/// Half-width of a corridor's walkable floor (m).
pub const CORRIDOR_HALF: f64 = 1.5;
/// Half-width of a doorway (m); its arch springs at `DOOR_SPRING` and peaks `DOOR_HALF` higher.
pub const DOOR_HALF: f64 = 1.2;
pub const DOOR_SPRING: f64 = 2.2;
/// The floor heights rooms are built at (m).
pub const FLOOR_LEVELS: [f64; 3] = [0.0, 1.5, 3.0];
/// Extra corridors beyond the spanning tree.
pub const LOOPS: usize = 3;

/// What fills a room.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Four pillars joined by arches, roof beams.
    Hall,
    /// Eight slender columns in two rings.
    Gallery,
    /// A raised platform in a corner, reached by stairs.
    Platform,
    /// An open court with planters along the walls.
    Court,
}

/// Colours of one room (linear RGB).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Palette {
    pub floor: [f32; 3],
    pub inlay: [f32; 3],
    pub wall: [f32; 3],
    pub trim: [f32; 3],
    pub accent: [f32; 3],
}

pub const PALETTES: [Palette; 6] = [
    // sandstone
    Palette {
        floor: [0.72, 0.62, 0.48],
        inlay: [0.45, 0.2, 0.15],
        wall: [0.85, 0.74, 0.58],
        trim: [0.95, 0.9, 0.8],
        accent: [0.7, 0.35, 0.2],
    },
    // slate and brass
    Palette {
        floor: [0.3, 0.32, 0.36],
        inlay: [0.75, 0.6, 0.3],
        wall: [0.55, 0.58, 0.62],
        trim: [0.8, 0.66, 0.35],
        accent: [0.25, 0.35, 0.55],
    },
    // terracotta
    Palette {
        floor: [0.62, 0.36, 0.25],
        inlay: [0.9, 0.85, 0.7],
        wall: [0.82, 0.55, 0.4],
        trim: [0.92, 0.85, 0.72],
        accent: [0.3, 0.5, 0.35],
    },
    // marble
    Palette {
        floor: [0.88, 0.88, 0.86],
        inlay: [0.2, 0.22, 0.3],
        wall: [0.92, 0.9, 0.86],
        trim: [0.6, 0.62, 0.68],
        accent: [0.65, 0.2, 0.25],
    },
    // jade
    Palette {
        floor: [0.35, 0.5, 0.42],
        inlay: [0.85, 0.8, 0.6],
        wall: [0.6, 0.72, 0.62],
        trim: [0.9, 0.9, 0.82],
        accent: [0.8, 0.55, 0.2],
    },
    // basalt and copper
    Palette {
        floor: [0.22, 0.2, 0.2],
        inlay: [0.72, 0.4, 0.25],
        wall: [0.4, 0.37, 0.36],
        trim: [0.75, 0.45, 0.3],
        accent: [0.35, 0.65, 0.7],
    },
];

/// One room: interior half-extents around its cell centre, floor height, contents.
#[derive(Clone, Debug, PartialEq)]
pub struct Room {
    pub gx: usize,
    pub gy: usize,
    pub cx: f64,
    pub cy: f64,
    pub hx: f64,
    pub hy: f64,
    pub floor: f64,
    pub kind: Kind,
    pub palette: Palette,
    /// Which corner the platform is in (signs of x and y), for [`Kind::Platform`].
    pub corner: (f64, f64),
    pub beams: bool,
    /// Does this room hold a pickup?
    pub pickup: bool,
}

/// How a corridor handles a difference in floor height.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Climb {
    Flat,
    Ramp,
    Stairs,
}

/// A corridor between rooms `a` and `b` (grid neighbours, `a` west or south of `b`).
#[derive(Clone, Debug, PartialEq)]
pub struct Corridor {
    pub a: usize,
    pub b: usize,
    /// True: runs along X (east–west); false: along Y.
    pub along_x: bool,
    pub climb: Climb,
}

/// The plan of a level.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub rooms: Vec<Room>,
    pub corridors: Vec<Corridor>,
}

impl Layout {
    /// Room index of grid cell `(gx, gy)`.
    pub fn index(gx: usize, gy: usize) -> usize {
        gy * GRID + gx
    }

    /// Plan a level from `rng`.
    pub fn generate(rng: &mut Rng) -> Layout {
        let mut rooms = Vec::new();
        for gy in 0..GRID {
            for gx in 0..GRID {
                let half = |r: &mut Rng| 7.0 + 0.5 * r.below(6) as f64;
                let kind = match r_kind(rng) {
                    0 => Kind::Hall,
                    1 => Kind::Gallery,
                    2 => Kind::Platform,
                    _ => Kind::Court,
                };
                let sign = |r: &mut Rng| if r.chance(0.5) { 1.0 } else { -1.0 };
                rooms.push(Room {
                    gx,
                    gy,
                    cx: (gx as f64 - (GRID as f64 - 1.0) / 2.0) * CELL,
                    cy: (gy as f64 - (GRID as f64 - 1.0) / 2.0) * CELL,
                    hx: half(rng),
                    hy: half(rng),
                    floor: FLOOR_LEVELS[rng.below(FLOOR_LEVELS.len())],
                    kind,
                    palette: PALETTES[rng.below(PALETTES.len())],
                    corner: (sign(rng), sign(rng)),
                    beams: rng.chance(0.5),
                    pickup: kind == Kind::Platform || rng.chance(0.7),
                });
            }
        }
        // The spawn room is flat, plain and has no pickup.
        rooms[0].kind = Kind::Court;
        rooms[0].pickup = false;
        rooms[0].floor = 0.0;
        rooms[0].palette = PALETTES[2];

        // Every grid edge, shuffled; Kruskal's algorithm keeps a spanning tree.
        let mut edges = Vec::new();
        for gy in 0..GRID {
            for gx in 0..GRID {
                if gx + 1 < GRID {
                    edges.push((Self::index(gx, gy), Self::index(gx + 1, gy), true));
                }
                if gy + 1 < GRID {
                    edges.push((Self::index(gx, gy), Self::index(gx, gy + 1), false));
                }
            }
        }
        rng.shuffle(&mut edges);
        let mut parent: Vec<usize> = (0..rooms.len()).collect();
        fn root(p: &mut [usize], mut i: usize) -> usize {
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        let mut chosen = Vec::new();
        let mut spare = Vec::new();
        for e in edges {
            let (ra, rb) = (root(&mut parent, e.0), root(&mut parent, e.1));
            if ra != rb {
                parent[ra] = rb;
                chosen.push(e);
            } else {
                spare.push(e);
            }
        }
        chosen.extend(spare.into_iter().take(LOOPS));
        let corridors = chosen
            .into_iter()
            .map(|(a, b, along_x)| {
                let climb = if rooms[a].floor == rooms[b].floor {
                    Climb::Flat
                } else if rng.chance(0.5) {
                    Climb::Ramp
                } else {
                    Climb::Stairs
                };
                Corridor {
                    a,
                    b,
                    along_x,
                    climb,
                }
            })
            .collect();
        Layout { rooms, corridors }
    }

    /// Does room `i` have a door on side `side` (0 east, 1 north, 2 west, 3 south)?
    pub fn door(&self, i: usize, side: usize) -> bool {
        self.corridors.iter().any(|c| {
            (c.a == i && side == if c.along_x { 0 } else { 1 })
                || (c.b == i && side == if c.along_x { 2 } else { 3 })
        })
    }

    /// Rooms joined to room `i`, with the corridor index, in corridor order.
    pub fn neighbours(&self, i: usize) -> Vec<(usize, usize)> {
        self.corridors
            .iter()
            .enumerate()
            .filter_map(|(k, c)| {
                if c.a == i {
                    Some((c.b, k))
                } else if c.b == i {
                    Some((c.a, k))
                } else {
                    None
                }
            })
            .collect()
    }
}

fn r_kind(rng: &mut Rng) -> usize {
    rng.below(4)
}
