//! What an object's solid is inside a box: nothing, part of one convex solid, or unknown — proved
//! from the shape tree and the boxes of its parts, without evaluating a distance.
//!
//! The renderer uses this to certify large interpolated patches (see
//! [`crate::render::Quality::proved_patch_max`]): where the solid inside the region around a patch's
//! rays is one convex solid and every other object is absent there, four corner rays that hit the
//! same flat face prove that every ray between them hits that face too.
//!
//! An [`Outline`] mirrors the shape tree, each node with the box of its solid (from
//! [`crate::bounds::shape_bounds`], in its parent's frame) and whether its distance is never below
//! that box's signed distance ([`crate::bounds::distance_above_bounds`]). [`Outline::solid_in`]
//! walks it with the region mapped into each node's frame, dropping the parts whose boxes miss it:
//! - a union is the one operand present in the region (two or more present: unknown);
//! - `a − b` is `a` where `b` is absent, and absent where `a` is;
//! - an intersection is absent where either operand is, and convex where both are convex (a sharp
//!   intersection of convex solids is convex; a smooth one is unknown);
//! - a smooth union or difference is its first operand where the other's distance is at least the
//!   blend radius `k` throughout the region (its distance is above its box's, and the box grown by
//!   `k` misses the region): there the blend does not move the first operand's surface;
//! - a repetition is the one copy present; a mirror is its child on the side of the plane the
//!   region lies on (on both sides: each half separately, as a union);
//! - transforms map the region into the child's frame (the box of its image);
//! - sphere, box, rounded box, half-space, capsule, cylinder (capped or infinite) and capped cone
//!   are convex; a torus is unknown. A sphere or a cylinder is absent where the region's nearest
//!   point to its centre (axis) is beyond its radius, even inside its box: so the corners of a
//!   cylinder's square box, which a tunnel's mouth leaves solid (the seed demo's face around
//!   it), are proved too.

use crate::bounds::{distance_above_bounds, shape_bounds, Aabb};
use crate::shape::{Node, Shape};
use glam::{DMat3, DVec3};

/// An object's solid inside a region.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solid {
    /// No point of the solid is in the region.
    Absent,
    /// Inside the region the solid is that of one convex solid (maybe empty there too).
    Convex,
    /// Neither could be shown.
    Unknown,
}

impl Solid {
    /// The solid of a union of two parts with these solids.
    fn union(self, o: Solid) -> Solid {
        match (self, o) {
            (Solid::Absent, x) | (x, Solid::Absent) => x,
            _ => Solid::Unknown,
        }
    }
}

/// Most copies of a repetition examined in one region before giving up (unknown).
const MAX_COPIES: i64 = 64;

/// A convex primitive's solid, where a test tighter than its box is known.
#[derive(Clone, Copy, Debug)]
enum Round {
    /// Only the box.
    Boxed,
    /// Within this radius of the origin.
    Sphere(f64),
    /// Within this radius of the coordinate axis (capped cylinders also within their box).
    Axis(usize, f64),
}

impl Round {
    /// Does no point of the (non-empty) region lie within the radius? (It is farther from the
    /// centre, or from the axis: from the axis' point level with the region, where the axis
    /// adds nothing to the distance.)
    fn misses(self, r: &Aabb) -> bool {
        match self {
            Round::Boxed => false,
            Round::Sphere(radius) => r.distance(DVec3::ZERO) > radius,
            Round::Axis(axis, radius) => {
                let mut level = DVec3::ZERO;
                level[axis] = r.center()[axis];
                r.distance(level) > radius
            }
        }
    }
}

/// How a node's solid derives from its children's.
#[derive(Clone, Debug)]
enum Kind {
    Convex(Round),
    Unknown,
    Union(Vec<usize>),
    Subtract(usize, usize),
    /// Sharp (`true`) or smooth intersection.
    Intersect(usize, usize, bool),
    SmoothUnion(usize, usize, f64),
    SmoothSubtract(usize, usize, f64),
    /// The child evaluated at `m (p − offset)`.
    Map {
        m: DMat3,
        offset: DVec3,
        child: usize,
    },
    Repeat {
        spacing: DVec3,
        count: [u32; 3],
        child: usize,
    },
    Mirror([bool; 3], usize),
}

#[derive(Clone, Debug)]
struct Part {
    /// Box of the part's solid, in its parent's frame.
    bounds: Aabb,
    /// The part's distance is never below the signed distance to `bounds`.
    tight: bool,
    kind: Kind,
}

/// The outline of one object's shape, in world coordinates.
#[derive(Clone, Debug)]
pub struct Outline {
    parts: Vec<Part>,
    root: usize,
    /// See [`Outline::convex()`].
    convex: bool,
}

impl Outline {
    pub fn new(shape: &Shape) -> Outline {
        let mut parts = Vec::new();
        let root = build(shape, &mut parts);
        let mut outline = Outline {
            parts,
            root,
            convex: false,
        };
        let whole = outline.parts[root].bounds;
        outline.convex = !whole.is_empty() && outline.solid_in(&whole.expand(1.0)) == Solid::Convex;
        outline
    }

    /// Is the whole solid one convex solid (its solid in a box around all of it is)? Light uses
    /// this to leave an object out of its own points' shadow rays and occlusion samples.
    pub fn convex(&self) -> bool {
        self.convex
    }

    /// The solid inside `region` (world coordinates).
    pub fn solid_in(&self, region: &Aabb) -> Solid {
        self.solid(self.root, region)
    }

    fn solid(&self, i: usize, r: &Aabb) -> Solid {
        let part = &self.parts[i];
        if part.bounds.intersect(r).is_empty() {
            return Solid::Absent;
        }
        // Far from `r` by at least `k` in distance (see the module docs).
        let far = |j: usize, k: f64| {
            let p = &self.parts[j];
            p.tight && p.bounds.intersect(&r.expand(k)).is_empty()
        };
        match &part.kind {
            Kind::Convex(round) if round.misses(r) => Solid::Absent,
            Kind::Convex(_) => Solid::Convex,
            Kind::Unknown => Solid::Unknown,
            Kind::Union(children) => {
                let mut acc = Solid::Absent;
                for &c in children {
                    acc = acc.union(self.solid(c, r));
                    if acc == Solid::Unknown {
                        break;
                    }
                }
                acc
            }
            Kind::Subtract(a, b) => match self.solid(*a, r) {
                Solid::Absent => Solid::Absent,
                sa if self.solid(*b, r) == Solid::Absent => sa,
                _ => Solid::Unknown,
            },
            Kind::Intersect(a, b, sharp) => match (self.solid(*a, r), self.solid(*b, r)) {
                (Solid::Absent, _) | (_, Solid::Absent) => Solid::Absent,
                (Solid::Convex, Solid::Convex) if *sharp => Solid::Convex,
                _ => Solid::Unknown,
            },
            Kind::SmoothUnion(a, b, k) => match (far(*a, *k), far(*b, *k)) {
                (true, true) => Solid::Absent,
                (false, true) => self.solid(*a, r),
                (true, false) => self.solid(*b, r),
                (false, false) => Solid::Unknown,
            },
            Kind::SmoothSubtract(a, b, k) => match self.solid(*a, r) {
                Solid::Absent => Solid::Absent,
                sa if far(*b, *k) => sa,
                _ => Solid::Unknown,
            },
            Kind::Map { m, offset, child } => {
                let local = Aabb {
                    lo: r.lo - *offset,
                    hi: r.hi - *offset,
                };
                self.solid(*child, &local.transformed(*m, DVec3::ZERO))
            }
            Kind::Repeat {
                spacing,
                count,
                child,
            } => self.copies(*spacing, *count, *child, r),
            Kind::Mirror(axes, child) => self.mirrored(*axes, *child, r, 0),
        }
    }

    /// The union of the copies of `child` whose boxes meet `r`.
    fn copies(&self, spacing: DVec3, count: [u32; 3], child: usize, r: &Aabb) -> Solid {
        let cb = self.parts[child].bounds;
        // Copy `j` sits at `(j − mid)·spacing`.
        let mid = count.map(|n| (n as f64 - 1.0) * 0.5);
        let mut lo = [0i64; 3];
        let mut hi = [0i64; 3];
        for i in 0..3 {
            if count[i] <= 1 {
                continue;
            }
            // The copies whose boxes overlap `r` along this axis.
            let a = ((r.lo[i] - cb.hi[i]) / spacing[i] + mid[i]).ceil();
            let b = ((r.hi[i] - cb.lo[i]) / spacing[i] + mid[i]).floor();
            lo[i] = a.max(0.0) as i64;
            hi[i] = b.min(count[i] as f64 - 1.0) as i64;
            if lo[i] > hi[i] {
                return Solid::Absent;
            }
        }
        if (0..3).map(|i| hi[i] - lo[i] + 1).product::<i64>() > MAX_COPIES {
            return Solid::Unknown;
        }
        let mut acc = Solid::Absent;
        for jz in lo[2]..=hi[2] {
            for jy in lo[1]..=hi[1] {
                for jx in lo[0]..=hi[0] {
                    let j = [jx, jy, jz];
                    let o = DVec3::from_array(std::array::from_fn(|i| {
                        (j[i] as f64 - mid[i]) * spacing[i]
                    }));
                    let local = Aabb {
                        lo: r.lo - o,
                        hi: r.hi - o,
                    };
                    acc = acc.union(self.solid(child, &local));
                    if acc == Solid::Unknown {
                        return acc;
                    }
                }
            }
        }
        acc
    }

    /// The child of a mirror across the flagged axes' planes, over `r` from axis `axis` on: on the
    /// positive side the child itself, on the negative side its reflection.
    fn mirrored(&self, axes: [bool; 3], child: usize, r: &Aabb, axis: usize) -> Solid {
        if axis == 3 {
            return self.solid(child, r);
        }
        if !axes[axis] || r.lo[axis] >= 0.0 {
            return self.mirrored(axes, child, r, axis + 1);
        }
        let part = |lo: f64, hi: f64| {
            let mut f = *r;
            (f.lo[axis], f.hi[axis]) = (lo, hi);
            f
        };
        // The part on the negative side, `[lo, min(hi, 0)]`, reflected.
        let below = self.mirrored(
            axes,
            child,
            &part((-r.hi[axis]).max(0.0), -r.lo[axis]),
            axis + 1,
        );
        if r.hi[axis] <= 0.0 {
            return below;
        }
        below.union(self.mirrored(axes, child, &part(0.0, r.hi[axis]), axis + 1))
    }
}

/// Append the parts of `shape` (children first) and return the index of its own.
fn build(shape: &Shape, parts: &mut Vec<Part>) -> usize {
    let kind = match shape.node() {
        Node::Sphere { r } => Kind::Convex(Round::Sphere(*r as f64)),
        Node::Cylinder { r, .. } => Kind::Convex(Round::Axis(2, *r as f64)),
        Node::InfiniteCylinder { axis, r } => Kind::Convex(Round::Axis(axis.index(), *r as f64)),
        Node::Box { .. }
        | Node::RoundBox { .. }
        | Node::Plane { .. }
        | Node::Capsule { .. }
        | Node::Cone { .. } => Kind::Convex(Round::Boxed),
        Node::Torus { .. }
        | Node::Sweep(..)
        | Node::Heightfield(_)
        | Node::SmoothUnionAll(..)
        | Node::Warp(..) => Kind::Unknown,
        Node::Union(children) => Kind::Union(children.iter().map(|c| build(c, parts)).collect()),
        Node::Subtract(a, b) => Kind::Subtract(build(a, parts), build(b, parts)),
        Node::Intersect(a, b) => Kind::Intersect(build(a, parts), build(b, parts), true),
        Node::SmoothIntersect(a, b, _) => Kind::Intersect(build(a, parts), build(b, parts), false),
        Node::SmoothUnion(a, b, k) => {
            Kind::SmoothUnion(build(a, parts), build(b, parts), *k as f64)
        }
        Node::SmoothSubtract(a, b, k) => {
            Kind::SmoothSubtract(build(a, parts), build(b, parts), *k as f64)
        }
        Node::Translate(o, c) => Kind::Map {
            m: DMat3::IDENTITY,
            offset: *o,
            child: build(c, parts),
        },
        Node::Rotate(q, c) => Kind::Map {
            m: DMat3::from_quat(q.inverse()),
            offset: DVec3::ZERO,
            child: build(c, parts),
        },
        Node::Scale(s, c) => Kind::Map {
            m: DMat3::from_diagonal(DVec3::splat(1.0 / *s as f64)),
            offset: DVec3::ZERO,
            child: build(c, parts),
        },
        Node::ScaleXyz(s, c) => Kind::Map {
            m: DMat3::from_diagonal(s.as_dvec3().recip()),
            offset: DVec3::ZERO,
            child: build(c, parts),
        },
        Node::Repeat {
            spacing,
            count,
            child,
        } => Kind::Repeat {
            spacing: spacing.as_dvec3(),
            count: *count,
            child: build(child, parts),
        },
        Node::Mirror(axes, c) => Kind::Mirror(*axes, build(c, parts)),
        Node::Material(_, c) => return build(c, parts),
    };
    parts.push(Part {
        bounds: shape_bounds(shape),
        tight: distance_above_bounds(shape),
        kind,
    });
    parts.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Axis;
    use glam::Vec3;

    fn region(c: [f64; 3], h: f64) -> Aabb {
        Aabb::centred(DVec3::from_array(c), DVec3::splat(h))
    }

    fn at(s: Shape, x: f64, y: f64, z: f64) -> Shape {
        s.translate(DVec3::new(x, y, z)).unwrap()
    }

    /// The seed demo's solid: a box of half-extent 40 minus three tunnels of radius 25.
    fn seed() -> Shape {
        let tunnels = Shape::infinite_cylinder(Axis::X, 25.0)
            .unwrap()
            .union(&Shape::infinite_cylinder(Axis::Y, 25.0).unwrap())
            .union(&Shape::infinite_cylinder(Axis::Z, 25.0).unwrap());
        Shape::cuboid(Vec3::splat(40.0)).unwrap().subtract(&tunnels)
    }

    #[test]
    fn the_seed_demo_face_is_convex_away_from_its_tunnels() {
        let o = Outline::new(&seed());
        // On the front face (y = −40), outside the square the tunnel along y passes through.
        assert_eq!(o.solid_in(&region([32.0, -40.0, 32.0], 2.0)), Solid::Convex);
        // Above the tunnel's mouth but inside its box: the tunnel is not provably absent.
        assert_eq!(o.solid_in(&region([0.0, -40.0, 20.0], 2.0)), Solid::Unknown);
        // Above the mouth and outside every tunnel's box.
        assert_eq!(o.solid_in(&region([0.0, -40.0, 30.0], 2.0)), Solid::Convex);
        // Beside the mouth's edge, inside the tunnel's box but clear of the tunnel itself (its
        // nearest point is 21√2 ≈ 29.7 from the axis), and just not clear (24.9 from it).
        assert_eq!(o.solid_in(&region([22.0, -40.0, 22.0], 1.0)), Solid::Convex);
        assert_eq!(
            o.solid_in(&region([18.6, -40.0, 18.6], 1.0)),
            Solid::Unknown
        );
        // In front of the box.
        assert_eq!(o.solid_in(&region([0.0, -60.0, 0.0], 5.0)), Solid::Absent);
    }

    #[test]
    fn spheres_and_cylinders_are_absent_in_the_corners_of_their_boxes() {
        let sphere = Outline::new(&Shape::sphere(1.0).unwrap());
        let capped = Outline::new(&Shape::cylinder(1.0, 2.0).unwrap());
        let along_x = Outline::new(&Shape::infinite_cylinder(Axis::X, 1.0).unwrap());
        for (what, o, centre, half, want) in [
            // Nearest point (0.85, 0.85, 0.85): 1.47 from the centre; (0.55, 0.55, 0.55): 0.95.
            ("sphere", &sphere, [0.9, 0.9, 0.9], 0.05, Solid::Absent),
            ("sphere", &sphere, [0.6, 0.6, 0.6], 0.05, Solid::Convex),
            // A capped cylinder along z: round across, its box along.
            ("capped", &capped, [0.9, 0.9, 0.0], 0.05, Solid::Absent),
            ("capped", &capped, [0.6, 0.6, 1.9], 0.05, Solid::Convex),
            ("capped", &capped, [0.0, 0.0, 2.2], 0.1, Solid::Absent),
            ("infinite", &along_x, [50.0, 0.9, 0.9], 0.05, Solid::Absent),
            ("infinite", &along_x, [50.0, 0.0, 0.9], 0.05, Solid::Convex),
        ] {
            assert_eq!(
                o.solid_in(&region(centre, half)),
                want,
                "{what} at {centre:?}"
            );
        }
    }

    #[test]
    fn whole_objects_are_convex_only_when_one_convex_solid() {
        let sphere = || Shape::sphere(1.0).unwrap();
        let cube = || Shape::cuboid(Vec3::splat(1.0)).unwrap();
        for (what, s, want) in [
            ("sphere", sphere(), true),
            ("moved box", at(cube(), 5.0, 0.0, 0.0), true),
            ("box ∩ sphere", cube().intersect(&sphere()), true),
            ("ground plane", Shape::plane(Vec3::Z, 0.0).unwrap(), true),
            ("torus", Shape::torus(2.0, 0.5).unwrap(), false),
            (
                "two spheres",
                sphere().union(&at(sphere(), 3.0, 0.0, 0.0)),
                false,
            ),
            ("box − sphere", cube().subtract(&sphere()), false),
            ("seed solid", seed(), false),
        ] {
            assert_eq!(Outline::new(&s).convex(), want, "{what}");
        }
    }

    #[test]
    fn a_union_is_its_one_operand_present() {
        let s = at(Shape::sphere(1.0).unwrap(), -3.0, 0.0, 0.0).union(&at(
            Shape::sphere(1.0).unwrap(),
            3.0,
            0.0,
            0.0,
        ));
        let o = Outline::new(&s);
        assert_eq!(o.solid_in(&region([-3.0, 0.0, 0.0], 1.5)), Solid::Convex);
        assert_eq!(o.solid_in(&region([0.0, 0.0, 0.0], 1.5)), Solid::Absent);
        assert_eq!(o.solid_in(&region([0.0, 0.0, 0.0], 2.5)), Solid::Unknown);
    }

    #[test]
    fn a_smooth_blend_is_pruned_only_beyond_its_radius_and_only_for_tight_operands() {
        let a = Shape::cuboid(Vec3::new(10.0, 10.0, 1.0)).unwrap();
        let b = at(Shape::sphere(1.0).unwrap(), 8.0, 0.0, 2.0);
        let o = Outline::new(&a.smooth_union(&b, 1.0).unwrap());
        // 3 from the sphere's box: beyond the radius 1.
        assert_eq!(o.solid_in(&region([0.0, 0.0, 1.0], 0.5)), Solid::Convex);
        // Half a unit from its box: the blend may bulge there.
        assert_eq!(o.solid_in(&region([6.0, 0.0, 1.0], 0.5)), Solid::Unknown);
        // An intersection's distance may fall below its box's: never pruned.
        let loose = b.intersect(&Shape::sphere(100.0).unwrap());
        let o = Outline::new(&a.smooth_union(&loose, 1.0).unwrap());
        assert_eq!(o.solid_in(&region([0.0, 0.0, 1.0], 0.5)), Solid::Unknown);
        // A smooth difference is its base where the cut is far.
        let o = Outline::new(&a.smooth_subtract(&b, 1.0).unwrap());
        assert_eq!(o.solid_in(&region([0.0, 0.0, 1.0], 0.5)), Solid::Convex);
        assert_eq!(o.solid_in(&region([7.0, 0.0, 1.0], 0.5)), Solid::Unknown);
    }

    #[test]
    fn intersections_of_convex_solids_are_convex_when_sharp() {
        let (a, b) = (
            Shape::sphere(2.0).unwrap(),
            Shape::cuboid(Vec3::ONE).unwrap(),
        );
        let r = region([0.5, 0.0, 0.0], 1.0);
        assert_eq!(Outline::new(&a.intersect(&b)).solid_in(&r), Solid::Convex);
        let smooth = a.smooth_intersect(&b, 0.5).unwrap();
        assert_eq!(Outline::new(&smooth).solid_in(&r), Solid::Unknown);
        let far = at(Shape::sphere(1.0).unwrap(), 10.0, 0.0, 0.0);
        assert_eq!(
            Outline::new(&smooth.intersect(&far)).solid_in(&r),
            Solid::Absent
        );
    }

    #[test]
    fn a_repetition_is_its_one_copy_present() {
        let s = Shape::cuboid(Vec3::splat(0.5))
            .unwrap()
            .repeat(Vec3::splat(3.0), [4, 1, 1])
            .unwrap();
        let o = Outline::new(&s);
        // Copies at x = −4.5, −1.5, 1.5, 4.5.
        assert_eq!(o.solid_in(&region([1.5, 0.0, 0.0], 0.8)), Solid::Convex);
        assert_eq!(o.solid_in(&region([3.0, 0.0, 0.0], 0.8)), Solid::Absent);
        assert_eq!(o.solid_in(&region([3.0, 0.0, 0.0], 1.2)), Solid::Unknown);
        assert_eq!(o.solid_in(&region([7.5, 0.0, 0.0], 1.0)), Solid::Absent);
    }

    #[test]
    fn a_mirror_is_its_child_on_either_side() {
        let s = at(Shape::sphere(1.0).unwrap(), 3.0, 0.0, 0.0).mirror([true, false, false]);
        let o = Outline::new(&s);
        assert_eq!(o.solid_in(&region([-3.0, 0.0, 0.0], 1.5)), Solid::Convex);
        assert_eq!(o.solid_in(&region([3.0, 0.0, 0.0], 1.5)), Solid::Convex);
        assert_eq!(o.solid_in(&region([0.0, 0.0, 0.0], 1.5)), Solid::Absent);
        assert_eq!(o.solid_in(&region([0.0, 0.0, 0.0], 2.5)), Solid::Unknown);
        // A child reaching across the plane: only its positive side counts, on both sides.
        let wide = Shape::cuboid(Vec3::splat(1.0))
            .unwrap()
            .mirror([true, false, false]);
        assert_eq!(
            Outline::new(&wide).solid_in(&region([-0.5, 0.0, 0.0], 0.2)),
            Solid::Convex
        );
    }

    #[test]
    fn transforms_map_the_region_and_a_torus_is_unknown() {
        let s = Shape::cuboid(Vec3::new(4.0, 0.5, 0.5))
            .unwrap()
            .rotate(Vec3::Z, 90.0)
            .unwrap()
            .scale(2.0)
            .unwrap();
        let o = Outline::new(&s);
        // Rotated onto the y axis and doubled: it reaches y = ±8.
        assert_eq!(o.solid_in(&region([0.0, 7.0, 0.0], 0.5)), Solid::Convex);
        assert_eq!(o.solid_in(&region([7.0, 0.0, 0.0], 0.5)), Solid::Absent);
        let torus = Shape::torus(2.0, 0.5).unwrap();
        assert_eq!(
            Outline::new(&torus).solid_in(&region([2.0, 0.0, 0.0], 0.2)),
            Solid::Unknown
        );
    }
}
