//! Geometry from a [`Layout`]: floors, walls with arched doorways, corridors with ramps or stairs,
//! pillars, arches, platforms, planters, beams and lamps, as many small top-level shapes (so that
//! culling has work to do), plus the pickup positions.
//!
//! Everything is made of boxes, cylinders, spheres and a few differences and intersections; no
//! rotations, so every coordinate comes from basic arithmetic on the seed's numbers.

use super::layout::{
    Climb, Corridor, Kind, Layout, Room, CORRIDOR_HALF, DOOR_HALF, DOOR_SPRING, WALL, WALL_H,
};
use super::rng::Rng;
use engine::{Axis, Material, Shape, ShapeError};
use glam::{DVec3, Vec3};

type R<T> = Result<T, ShapeError>;

/// Height of the corridor ceiling above the higher of its two floors (m).
pub const CORRIDOR_H: f64 = 3.6;
/// Stair rise (m): below the player's step height.
pub const STAIR_RISE: f64 = 0.25;
/// Platform height above its room's floor (m).
pub const PLATFORM_H: f64 = 1.5;
/// How far the ground reaches beyond the outermost walls (m).
pub const GROUND_MARGIN: f64 = 40.0;
/// Pickups float this high above the floor they belong to (m).
pub const PICKUP_LIFT: f64 = 1.0;

/// Shapes and markers being collected.
#[derive(Default)]
pub struct Builder {
    pub shapes: Vec<Shape>,
    pub pickups: Vec<DVec3>,
}

/// A material of display colour `c` (the palettes are written as sRGB, as a colour picker shows
/// them; the renderer lights in linear light).
fn material(c: [f32; 3], emissive: f32) -> Material {
    Material {
        color: Vec3::from(c.map(linear)),
        emissive,
    }
}

/// The linear value of an sRGB channel.
pub fn linear(c: f32) -> f32 {
    engine::render::srgb::decode_exact(c as f64) as f32
}

/// Box between two corners.
pub(super) fn slab(lo: DVec3, hi: DVec3) -> R<Shape> {
    let half = ((hi - lo) * 0.5).abs().as_vec3();
    Shape::cuboid(half)?.translate((lo + hi) * 0.5)
}

/// Box from `(u, v, z)` ranges along X or Y (`along_x` false swaps u and v onto y and x).
pub(super) fn uv_slab(along_x: bool, u: (f64, f64), v: (f64, f64), z: (f64, f64)) -> R<Shape> {
    if along_x {
        slab(DVec3::new(u.0, v.0, z.0), DVec3::new(u.1, v.1, z.1))
    } else {
        slab(DVec3::new(v.0, u.0, z.0), DVec3::new(v.1, u.1, z.1))
    }
}

impl Builder {
    fn add(&mut self, s: Shape, c: [f32; 3]) -> R<()> {
        self.shapes.push(s.with_material(material(c, 0.0))?);
        Ok(())
    }

    fn glow(&mut self, s: Shape, c: [f32; 3]) -> R<()> {
        self.shapes.push(s.with_material(material(c, 1.0))?);
        Ok(())
    }

    /// The whole level.
    pub fn level(&mut self, layout: &Layout, rng: &mut Rng) -> R<()> {
        // Ground under everything, seen between rooms from above, reaching well beyond the outer
        // walls: a player who digs out through one does not walk off the world at once (with a
        // 6 m margin the headless bot did, 15 s after carving its way out).
        let ext = layout.rooms.iter().fold(0.0f64, |m, r| {
            m.max(r.cx.abs() + r.hx).max(r.cy.abs() + r.hy)
        }) + GROUND_MARGIN;
        self.add(
            slab(DVec3::new(-ext, -ext, -1.2), DVec3::new(ext, ext, -0.45))?,
            [0.24, 0.3, 0.2],
        )?;
        for (i, room) in layout.rooms.iter().enumerate() {
            let doors = [0, 1, 2, 3].map(|s| layout.door(i, s));
            self.room(room, doors, rng)?;
        }
        for c in &layout.corridors {
            self.corridor(layout, c, rng)?;
        }
        Ok(())
    }

    fn room(&mut self, r: &Room, doors: [bool; 4], rng: &mut Rng) -> R<()> {
        let p = r.palette;
        let (cx, cy, f) = (r.cx, r.cy, r.floor);
        let (ox, oy) = (r.hx + WALL, r.hy + WALL);
        // Floor with an inlaid frame and a disc in the middle (1 cm proud).
        self.add(
            slab(
                DVec3::new(cx - ox, cy - oy, f - 0.4),
                DVec3::new(cx + ox, cy + oy, f),
            )?,
            p.floor,
        )?;
        let (ix, iy) = (r.hx - 1.5, r.hy - 1.5);
        let strip = |x0: f64, y0: f64, x1: f64, y1: f64| {
            slab(
                DVec3::new(cx + x0, cy + y0, f - 0.01),
                DVec3::new(cx + x1, cy + y1, f + 0.01),
            )
        };
        self.add(strip(-ix, iy - 0.3, ix, iy)?, p.inlay)?;
        self.add(strip(-ix, -iy, ix, -iy + 0.3)?, p.inlay)?;
        self.add(strip(-ix, -iy + 0.3, -ix + 0.3, iy - 0.3)?, p.inlay)?;
        self.add(strip(ix - 0.3, -iy + 0.3, ix, iy - 0.3)?, p.inlay)?;
        self.add(
            Shape::cylinder(1.6, 0.01)?.translate(DVec3::new(cx, cy, f))?,
            p.inlay,
        )?;
        for (side, &door) in doors.iter().enumerate() {
            self.wall(r, side, door)?;
        }
        match r.kind {
            Kind::Hall => self.hall(r)?,
            Kind::Gallery => self.gallery(r)?,
            Kind::Platform => self.platform(r)?,
            Kind::Court => self.court(r)?,
        }
        if r.beams && r.kind != Kind::Court {
            let n = ((2.0 * r.hy) / 3.0).floor().max(1.0);
            let beam = Shape::cuboid(Vec3::new(r.hx as f32, 0.15, 0.2))?
                .repeat(Vec3::new(1.0, 3.0, 1.0), [1, n as u32, 1])?
                .translate(DVec3::new(cx, cy, f + WALL_H - 0.2))?;
            self.add(beam, p.trim)?;
        }
        if r.pickup {
            let at = match r.kind {
                Kind::Platform => DVec3::new(
                    cx + r.corner.0 * (r.hx - 1.5),
                    cy + r.corner.1 * (r.hy - 1.5),
                    f + PLATFORM_H + PICKUP_LIFT,
                ),
                _ => {
                    // On one of the clear axes through the centre, away from the middle.
                    let k = rng.range(0.45, 0.7);
                    let (dx, dy) = match rng.below(4) {
                        0 => (k * r.hx, 0.0),
                        1 => (0.0, k * r.hy),
                        2 => (-k * r.hx, 0.0),
                        _ => (0.0, -k * r.hy),
                    };
                    DVec3::new(cx + dx, cy + dy, f + PICKUP_LIFT)
                }
            };
            self.pickups.push(at);
        }
        Ok(())
    }

    /// One wall of a room (0 east, 1 north, 2 west, 3 south), with an arched doorway if `door`.
    fn wall(&mut self, r: &Room, side: usize, door: bool) -> R<()> {
        let p = r.palette;
        let f = r.floor;
        // u runs along the wall, v across it; east/west walls run along Y and include the corners.
        let along_x = side % 2 == 1;
        let (cu, hu, cv, hv) = if along_x {
            (r.cx, r.hx, r.cy, r.hy)
        } else {
            (r.cy, r.hy + WALL, r.cx, r.hx)
        };
        let sign = if side < 2 { 1.0 } else { -1.0 };
        let v = if sign > 0.0 {
            (cv + hv, cv + hv + WALL)
        } else {
            (cv - hv - WALL, cv - hv)
        };
        let z = (f - 0.4, f + WALL_H);
        if door {
            self.add(uv_slab(along_x, (cu - hu, cu - DOOR_HALF), v, z)?, p.wall)?;
            self.add(uv_slab(along_x, (cu + DOOR_HALF, cu + hu), v, z)?, p.wall)?;
            let over = uv_slab(
                along_x,
                (cu - DOOR_HALF, cu + DOOR_HALF),
                v,
                (f + DOOR_SPRING, f + WALL_H),
            )?;
            let axis = if along_x { Axis::Y } else { Axis::X };
            let centre = if along_x {
                DVec3::new(cu, 0.0, f + DOOR_SPRING)
            } else {
                DVec3::new(0.0, cu, f + DOOR_SPRING)
            };
            let cut = Shape::infinite_cylinder(axis, DOOR_HALF as f32)?.translate(centre)?;
            self.add(over.subtract(&cut), p.wall)?;
            // A keystone-coloured frame around the arch, proud of the inner face.
            let inner = if sign > 0.0 { v.0 - 0.08 } else { v.1 };
            let frame = uv_slab(
                along_x,
                (cu - DOOR_HALF - 0.3, cu + DOOR_HALF + 0.3),
                (inner, inner + 0.08),
                (f + DOOR_SPRING, f + DOOR_SPRING + DOOR_HALF + 0.35),
            )?;
            let hole =
                Shape::infinite_cylinder(axis, DOOR_HALF as f32 + 0.05)?.translate(centre)?;
            self.add(frame.subtract(&hole), p.trim)?;
        } else {
            self.add(uv_slab(along_x, (cu - hu, cu + hu), v, z)?, p.wall)?;
        }
        // Coping along the top.
        self.add(
            uv_slab(
                along_x,
                (cu - hu - 0.1, cu + hu + 0.1),
                (v.0 - 0.1, v.1 + 0.1),
                (f + WALL_H, f + WALL_H + 0.25),
            )?,
            p.trim,
        )?;
        // Two lamps on the inner face, either side of the middle.
        let face = if sign > 0.0 { v.0 } else { v.1 };
        for s in [-1.0, 1.0] {
            let u = cu + s * 0.55 * hu;
            let at = if along_x {
                DVec3::new(u, face, f + 3.4)
            } else {
                DVec3::new(face, u, f + 3.4)
            };
            self.glow(Shape::sphere(0.16)?.translate(at)?, [1.0, 0.85, 0.55])?;
            let bracket = slab(
                at - DVec3::new(0.12, 0.12, 0.45),
                at + DVec3::new(0.12, 0.12, -0.15),
            )?;
            self.add(bracket, p.trim)?;
        }
        Ok(())
    }

    /// A column on the floor at `(x, y)`: shaft with a blended base and capital.
    fn column(&mut self, x: f64, y: f64, f: f64, h: f64, radius: f32, c: [f32; 3]) -> R<()> {
        let shaft =
            Shape::cylinder(radius, (h / 2.0) as f32)?.translate(DVec3::new(0.0, 0.0, h / 2.0))?;
        let w = radius + 0.2;
        let base =
            Shape::round_box(Vec3::new(w, w, 0.15), 0.05)?.translate(DVec3::new(0.0, 0.0, 0.15))?;
        let cap = Shape::round_box(Vec3::new(w + 0.05, w + 0.05, 0.15), 0.05)?
            .translate(DVec3::new(0.0, 0.0, h - 0.15))?;
        let col = shaft.smooth_union(&base, 0.12)?.smooth_union(&cap, 0.12)?;
        self.add(col.translate(DVec3::new(x, y, f))?, c)
    }

    /// Four pillars joined by arches along X.
    fn hall(&mut self, r: &Room) -> R<()> {
        let p = r.palette;
        let (ax, ay) = ((0.5 * r.hx).floor(), (0.5 * r.hy).floor());
        let top = 5.2;
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            self.column(r.cx + sx * ax, r.cy + sy * ay, r.floor, top, 0.4, p.trim)?;
        }
        for sy in [-1.0, 1.0] {
            let y = r.cy + sy * ay;
            let panel = slab(
                DVec3::new(r.cx - ax, y - 0.25, r.floor + 4.0),
                DVec3::new(r.cx + ax, y + 0.25, r.floor + top),
            )?;
            let rad = ax - 0.3;
            let cut = Shape::infinite_cylinder(Axis::Y, rad as f32)?.translate(DVec3::new(
                r.cx,
                0.0,
                r.floor + top - 0.35 - rad,
            ))?;
            self.add(panel.subtract(&cut), p.accent)?;
        }
        Ok(())
    }

    /// Eight slender columns topped with lamps.
    fn gallery(&mut self, r: &Room) -> R<()> {
        let p = r.palette;
        let spots = [(0.35, 0.7), (0.7, 0.35)];
        for (kx, ky) in spots {
            for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                let (x, y) = (r.cx + sx * kx * r.hx, r.cy + sy * ky * r.hy);
                self.column(x, y, r.floor, 3.8, 0.28, p.accent)?;
                self.glow(
                    Shape::sphere(0.28)?.translate(DVec3::new(x, y, r.floor + 4.15))?,
                    [1.0, 0.9, 0.65],
                )?;
            }
        }
        Ok(())
    }

    /// A platform in one corner with stairs up along the wall.
    fn platform(&mut self, r: &Room) -> R<()> {
        let p = r.palette;
        let (sx, sy) = r.corner;
        let f = r.floor;
        // Local frame: x toward the corner's x side, y toward its y side.
        let world = |x: f64, y: f64| (r.cx + sx * x, r.cy + sy * y);
        let boxed = |x0: f64, x1: f64, y0: f64, y1: f64, z1: f64| {
            let (ax, ay) = world(x0, y0);
            let (bx, by) = world(x1, y1);
            slab(
                DVec3::new(ax.min(bx), ay.min(by), f - 0.01),
                DVec3::new(ax.max(bx), ay.max(by), f + z1),
            )
        };
        self.add(
            boxed(r.hx - 3.0, r.hx, r.hy - 3.0, r.hy, PLATFORM_H)?,
            p.wall,
        )?;
        // Trim along the platform's open edges.
        self.add(
            boxed(
                r.hx - 3.05,
                r.hx,
                r.hy - 3.05,
                r.hy - 2.95,
                PLATFORM_H + 0.05,
            )?,
            p.trim,
        )?;
        let steps = (PLATFORM_H / STAIR_RISE).round() as usize;
        for k in 1..steps {
            let x1 = r.hx - 3.0 - (steps - 1 - k) as f64 * 0.4;
            self.add(
                boxed(x1 - 0.4, x1, r.hy - 1.6, r.hy, k as f64 * STAIR_RISE)?,
                if k % 2 == 0 { p.trim } else { p.wall },
            )?;
        }
        Ok(())
    }

    /// Planters with shrubs in the corners.
    fn court(&mut self, r: &Room) -> R<()> {
        let p = r.palette;
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            let (x, y) = (r.cx + sx * (r.hx - 1.0), r.cy + sy * (r.hy - 1.0));
            let pot = Shape::round_box(Vec3::new(0.7, 0.7, 0.35), 0.08)?.translate(DVec3::new(
                x,
                y,
                r.floor + 0.35,
            ))?;
            self.add(pot, p.trim)?;
            let bush = Shape::sphere(0.75)?
                .translate(DVec3::new(0.0, 0.0, 0.0))?
                .smooth_union(
                    &Shape::sphere(0.5)?.translate(DVec3::new(0.3, -0.2, 0.55))?,
                    0.3,
                )?
                .translate(DVec3::new(x, y, r.floor + 1.2))?;
            self.add(bush, [0.2, 0.45, 0.18])?;
        }
        Ok(())
    }

    fn corridor(&mut self, layout: &Layout, c: &Corridor, rng: &mut Rng) -> R<()> {
        let (a, b) = (&layout.rooms[c.a], &layout.rooms[c.b]);
        let ax = c.along_x;
        let (u0, u1, vc) = if ax {
            (a.cx + a.hx + WALL, b.cx - b.hx - WALL, a.cy)
        } else {
            (a.cy + a.hy + WALL, b.cy - b.hy - WALL, a.cx)
        };
        let (ha, hb) = (a.floor, b.floor);
        let (lo, hi) = (ha.min(hb), ha.max(hb));
        let p = a.palette;
        let outer = (vc - CORRIDOR_HALF - WALL, vc + CORRIDOR_HALF + WALL);
        let inner = (vc - CORRIDOR_HALF, vc + CORRIDOR_HALF);
        self.add(uv_slab(ax, (u0, u1), outer, (lo - 0.4, lo))?, p.floor)?;
        match c.climb {
            Climb::Flat => {}
            Climb::Ramp => {
                let len = u1 - u0;
                let d = hb - ha;
                let n = if ax {
                    DVec3::new(-d, 0.0, len)
                } else {
                    DVec3::new(0.0, -d, len)
                }
                .normalize();
                let start = if ax {
                    DVec3::new(u0, vc, ha)
                } else {
                    DVec3::new(vc, u0, ha)
                };
                let under = Shape::plane(n.as_vec3(), n.dot(start))?;
                let body = uv_slab(ax, (u0, u1), inner, (lo - 0.2, hi))?;
                self.add(body.intersect(&under), p.inlay)?;
            }
            Climb::Stairs => {
                let n = ((hi - lo) / STAIR_RISE).round().max(1.0) as usize;
                let rise = (hi - lo) / n as f64;
                let tread = (u1 - u0) / (n + 1) as f64;
                for k in 1..=n {
                    // Distance of the step's start from the low end.
                    let s0 = k as f64 * tread;
                    let s1 = if k == n { u1 - u0 } else { s0 + tread };
                    let span = if ha <= hb {
                        (u0 + s0, u0 + s1)
                    } else {
                        (u1 - s1, u1 - s0)
                    };
                    let col = if k % 2 == 0 { p.trim } else { p.floor };
                    self.add(
                        uv_slab(ax, span, inner, (lo - 0.2, lo + k as f64 * rise))?,
                        col,
                    )?;
                }
            }
        }
        let top = hi + CORRIDOR_H;
        for v in [(outer.0, inner.0), (inner.1, outer.1)] {
            self.add(uv_slab(ax, (u0, u1), v, (lo - 0.4, top))?, p.wall)?;
        }
        self.add(uv_slab(ax, (u0, u1), outer, (top, top + 0.3))?, p.trim)?;
        self.glow(
            uv_slab(
                ax,
                (u0 + 0.4, u1 - 0.4),
                (vc - 0.12, vc + 0.12),
                (top - 0.04, top),
            )?,
            [1.0, 0.92, 0.75],
        )?;
        if c.climb == Climb::Flat && rng.chance(0.35) {
            let u = 0.5 * (u0 + u1);
            self.pickups.push(if ax {
                DVec3::new(u, vc, lo + PICKUP_LIFT)
            } else {
                DVec3::new(vc, u, lo + PICKUP_LIFT)
            });
        }
        Ok(())
    }
}
