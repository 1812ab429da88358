//! Conservative axis-aligned bounding boxes of shapes, and the cone-versus-box test used for culling.
//!
//! Every top-level object gets a box that contains its whole solid (interior included). Infinite shapes
//! (planes, infinite cylinders) get infinite extents on the unbounded axes; all code here handles infinite
//! bounds without producing NaN.

use crate::primitive::{Lane, V3};
use crate::shape::{Node, Shape, Sweep, Warp};
use glam::{DMat3, DVec3, Vec3};

/// A box in world coordinates (`f64`), possibly infinite or empty (`lo > hi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub lo: DVec3,
    pub hi: DVec3,
}

impl Aabb {
    /// The box containing nothing.
    pub const EMPTY: Aabb = Aabb {
        lo: DVec3::splat(f64::INFINITY),
        hi: DVec3::splat(f64::NEG_INFINITY),
    };
    /// The box containing everything.
    pub const EVERYTHING: Aabb = Aabb {
        lo: DVec3::splat(f64::NEG_INFINITY),
        hi: DVec3::splat(f64::INFINITY),
    };

    /// Box centred at `c` with half-extents `h`.
    pub fn centred(c: DVec3, h: DVec3) -> Aabb {
        Aabb {
            lo: c - h,
            hi: c + h,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.lo.cmpgt(self.hi).any()
    }

    pub fn is_finite(&self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    pub fn intersect(&self, o: &Aabb) -> Aabb {
        Aabb {
            lo: self.lo.max(o.lo),
            hi: self.hi.min(o.hi),
        }
    }

    /// Grown by `r` on every side.
    pub fn expand(&self, r: f64) -> Aabb {
        Aabb {
            lo: self.lo - DVec3::splat(r),
            hi: self.hi + DVec3::splat(r),
        }
    }

    /// Moved by `o`.
    pub fn translated(&self, o: DVec3) -> Aabb {
        Aabb {
            lo: self.lo + o,
            hi: self.hi + o,
        }
    }

    /// Scaled about the origin by the positive factors `s`.
    pub fn scaled(&self, s: DVec3) -> Aabb {
        Aabb {
            lo: self.lo * s,
            hi: self.hi * s,
        }
    }

    pub fn center(&self) -> DVec3 {
        (self.lo + self.hi) * 0.5
    }

    /// Does the box contain `p`?
    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.lo).all() && p.cmple(self.hi).all()
    }

    /// Distance from `p` to the box (0 inside).
    pub fn distance(&self, p: DVec3) -> f64 {
        (self.lo - p).max(p - self.hi).max(DVec3::ZERO).length()
    }

    /// The box of the image of this box under `p -> m p + t` (exact for boxes, conservative for shapes).
    pub fn transformed(&self, m: DMat3, t: DVec3) -> Aabb {
        if self.is_empty() {
            return *self;
        }
        let mut lo = t;
        let mut hi = t;
        for col in 0..3 {
            for row in 0..3 {
                let a = m.col(col)[row];
                if a == 0.0 {
                    continue;
                }
                let e = a * self.lo[col];
                let f = a * self.hi[col];
                lo[row] += e.min(f);
                hi[row] += e.max(f);
            }
        }
        Aabb { lo, hi }
    }

    /// Relative to `origin`, in `f32`: the form the compiled evaluator uses.
    pub fn relative_to(&self, origin: DVec3) -> Aabb32 {
        Aabb32 {
            lo: (self.lo - origin).as_vec3(),
            hi: (self.hi - origin).as_vec3(),
        }
    }
}

/// A box relative to the evaluation origin, in `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb32 {
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Aabb32 {
    /// Distance from `p` to the box (0 inside).
    #[inline]
    pub fn distance(&self, p: Vec3) -> f32 {
        crate::primitive::box_exterior(p, self.lo, self.hi)
    }

    /// Signed distance to the box (negative inside); the box must be finite.
    #[inline]
    pub fn signed_distance(&self, p: Vec3) -> f32 {
        let c = (self.lo + self.hi) * 0.5;
        crate::primitive::cuboid(p - c, (self.hi - self.lo) * 0.5)
    }

    /// The parameter range `[t_in, t_out]` within `[t0, t1]` over which a cone of apex at the origin,
    /// unit axis `dir` and radius `t * s + pad` at distance `t` can touch the box, or `None` if it never
    /// does. Conservative: the box is grown by the largest radius over the range (twice, narrowing).
    #[inline]
    pub fn cone_range(
        &self,
        dir: Vec3,
        inv_dir: Vec3,
        s: f32,
        pad: f32,
        t0: f32,
        t1: f32,
    ) -> Option<(f32, f32)> {
        let v = |p: Vec3| V3::new(p.x, p.y, p.z);
        let cone = CullCone {
            dir,
            inv_dir,
            s,
            pad,
        };
        let (a, b, ok) = cone.ranges(v(self.lo), v(self.hi), t0, t1);
        ok.then_some((a, b))
    }

    /// Rays from the origin, one per lane (`inv`: the reciprocals of their unit directions, every
    /// component finite and nonzero), against this box grown by `t·k + pad` at ray distance `t`:
    /// each lane's range within `[t0, t1]` over which its ray can come that close to the box, empty
    /// (`a > b`) if it never does. Conservative as [`Aabb32::cone_range`]: the box is grown by the
    /// largest radius over the range, twice, narrowing. An infinite box gives `[t0, t1]`.
    #[inline(always)]
    pub fn ray_ranges<L: Lane>(&self, inv: V3<L>, k: f32, pad: f32, t0: L, t1: L) -> (L, L) {
        let (a, b) = self.ray_slab(inv, t1 * L::splat(k) + L::splat(pad), t0, t1);
        self.ray_slab(inv, b * L::splat(k) + L::splat(pad), a, b)
    }

    #[inline(always)]
    fn ray_slab<L: Lane>(&self, inv: V3<L>, r: L, t0: L, t1: L) -> (L, L) {
        let (mut a, mut b) = (t0, t1);
        for (lo, hi, inv) in [
            (self.lo.x, self.hi.x, inv.x),
            (self.lo.y, self.hi.y, inv.y),
            (self.lo.z, self.hi.z, inv.z),
        ] {
            // `inv` is finite and nonzero, so neither product is NaN (an infinite side gives ±inf).
            let (u, v) = ((L::splat(lo) - r) * inv, (L::splat(hi) + r) * inv);
            a = a.max(u.min(v));
            b = b.min(u.max(v));
        }
        (a, b)
    }
}

/// A cone with its apex at the origin, unit axis `dir` (and its reciprocal) and radius `t * s + pad`
/// at distance `t`, for [`Aabb32::cone_range`] and its lane form [`CullCone::ranges`].
#[derive(Clone, Copy)]
pub struct CullCone {
    pub dir: Vec3,
    pub inv_dir: Vec3,
    pub s: f32,
    pub pad: f32,
}

impl CullCone {
    /// [`Aabb32::cone_range`] for one box per lane (lane `k` of `lo` and `hi`): each lane's range, and
    /// the mask of the boxes the cone touches. Both passes run on every lane and the second is kept
    /// where it applies, so every lane equals `cone_range` of its box bit for bit.
    #[inline(always)]
    pub fn ranges<L: Lane>(&self, lo: V3<L>, hi: V3<L>, t0: f32, t1: f32) -> (L, L, L::Mask)
    where
        L::Mask: std::ops::Not<Output = L::Mask>,
    {
        let k = L::splat;
        let (a, b, ok) = self.slab(lo, hi, k(t1 * self.s + self.pad), k(t0), k(t1));
        // Narrow again with the radius at the far end found, where that end moved in.
        let again = ok & b.cmp_lt(k(t1));
        let (a2, b2, ok2) = self.slab(lo, hi, b * k(self.s) + k(self.pad), a, b);
        let a = L::select(again, a2, a);
        let b = L::select(again, b2, b);
        (a, b, (again & ok2) | (ok & !again))
    }

    /// Rays from the origin against the boxes grown by `r`, clipped to `[t0, t1]`.
    #[inline(always)]
    fn slab<L: Lane>(&self, lo: V3<L>, hi: V3<L>, r: L, t0: L, t1: L) -> (L, L, L::Mask) {
        let (lo, hi) = (
            [lo.x - r, lo.y - r, lo.z - r],
            [hi.x + r, hi.y + r, hi.z + r],
        );
        let zero = L::splat(0.0);
        let (mut a, mut b) = (t0, t1);
        // Axes the cone runs parallel to: the box must straddle the axis there.
        let mut ok: Option<L::Mask> = None;
        for i in 0..3 {
            if self.dir[i].abs() < 1e-9 {
                let m = lo[i].cmp_le(zero) & hi[i].cmp_ge(zero);
                ok = Some(ok.map_or(m, |o| o & m));
                continue;
            }
            let inv = L::splat(self.inv_dir[i]);
            let (u, v) = (lo[i] * inv, hi[i] * inv);
            // u or v can be ±inf for infinite boxes, never NaN (lo/hi are not 0 * inf here), so the
            // plain compare-and-select min/max (one instruction each) are exact.
            a = a.max(u.min(v));
            b = b.min(u.max(v));
        }
        let hit = a.cmp_le(b);
        (a, b, ok.map_or(hit, |o| o & hit))
    }
}

/// A conservative box around the solid of `shape` in its parent's frame.
pub fn shape_bounds(shape: &Shape) -> Aabb {
    let b = |h: Vec3| Aabb::centred(DVec3::ZERO, h.as_dvec3());
    match shape.node() {
        Node::Sphere { r } => b(Vec3::splat(*r)),
        Node::Box { half } | Node::RoundBox { half, .. } => b(*half),
        Node::Plane { normal, offset } => {
            // Solid is `n·p <= offset`; bounded only along an axis the normal is aligned with.
            let mut bx = Aabb::EVERYTHING;
            for i in 0..3 {
                if (normal[i].abs() - 1.0).abs() < 1e-7 {
                    if normal[i] > 0.0 {
                        bx.hi[i] = *offset;
                    } else {
                        bx.lo[i] = -*offset;
                    }
                }
            }
            bx
        }
        Node::Capsule { a, b: e, r } => Aabb {
            lo: a.min(*e).as_dvec3() - DVec3::splat(*r as f64),
            hi: a.max(*e).as_dvec3() + DVec3::splat(*r as f64),
        },
        Node::Cylinder { r, half_h } => b(Vec3::new(*r, *r, *half_h)),
        Node::InfiniteCylinder { axis, r } => {
            let mut h = DVec3::splat(*r as f64);
            h[axis.index()] = f64::INFINITY;
            Aabb::centred(DVec3::ZERO, h)
        }
        Node::Torus { major, minor } => b(Vec3::new(major + minor, major + minor, *minor)),
        Node::Cone {
            half_h,
            r_bottom,
            r_top,
        } => {
            let r = r_bottom.max(*r_top);
            b(Vec3::new(r, r, *half_h))
        }
        Node::Union(children) => children
            .iter()
            .fold(Aabb::EMPTY, |acc, c| acc.union(&shape_bounds(c))),
        Node::Intersect(a, c) => shape_bounds(a).intersect(&shape_bounds(c)),
        Node::Subtract(a, _) => shape_bounds(a),
        // The polynomial smooth union is never below `min(a, c) − k/4`: it is solid only where an
        // operand's value is below `k/4`.
        Node::SmoothUnion(a, c, k) => {
            let k4 = *k as f64 * 0.25;
            bounds_within(a, k4).union(&bounds_within(c, k4))
        }
        Node::SmoothIntersect(a, c, _) => shape_bounds(a).intersect(&shape_bounds(c)),
        Node::SmoothSubtract(a, _, _) => shape_bounds(a),
        Node::Translate(o, c) => shape_bounds(c).translated(*o),
        Node::Rotate(q, c) => rotated(&shape_bounds(c), DMat3::from_quat(*q)),
        Node::Scale(s, c) => shape_bounds(c).scaled(DVec3::splat(*s as f64)),
        Node::ScaleXyz(s, c) => shape_bounds(c).scaled(s.as_dvec3()),
        Node::Repeat {
            spacing,
            count,
            child,
        } => {
            let cb = shape_bounds(child);
            let span = (DVec3::new(count[0] as f64, count[1] as f64, count[2] as f64) - 1.0)
                * spacing.as_dvec3()
                * 0.5;
            Aabb {
                lo: cb.lo - span,
                hi: cb.hi + span,
            }
        }
        Node::Mirror(axes, c) => {
            let mut cb = shape_bounds(c);
            for (i, &flip) in axes.iter().enumerate() {
                if flip {
                    let m = cb.lo[i].abs().max(cb.hi[i].abs());
                    cb.lo[i] = -m;
                    cb.hi[i] = m;
                }
            }
            cb
        }
        Node::Material(_, c) => shape_bounds(c),
        Node::SmoothUnionAll(children, k) => children.iter().fold(Aabb::EMPTY, |acc, c| {
            acc.union(&bounds_within(c, *k as f64 * 0.25))
        }),
        // Solid where the child's value is at most `r` (`t`, `a·N`): see `bounds_within`.
        Node::Warp(Warp::Offset(r), c) => bounds_within(c, *r as f64),
        Node::Warp(Warp::Shell(t), c) => bounds_within(c, *t as f64),
        Node::Warp(Warp::Noise { amplitude, .. }, c) => {
            bounds_within(c, (*amplitude * crate::warp::NOISE_BOUND) as f64)
        }
        Node::Warp(w, c) => warp_bounds(w, &shape_bounds(c)),
        Node::Heightfield(h) => {
            let (lo, hi) = h.bounds();
            Aabb {
                lo: lo.as_dvec3(),
                hi: hi.as_dvec3(),
            }
        }
        Node::Sweep(sweep, profile) => {
            let (lo, hi) = profile.bounds();
            let (lo, hi) = (lo.as_dvec2(), hi.as_dvec2());
            match sweep {
                Sweep::Extrude(h) => Aabb {
                    lo: lo.extend(-*h as f64),
                    hi: hi.extend(*h as f64),
                },
                Sweep::Revolve(o) => {
                    let r = (lo.x + *o as f64).abs().max((hi.x + *o as f64).abs());
                    Aabb {
                        lo: DVec3::new(-r, -r, lo.y),
                        hi: DVec3::new(r, r, hi.y),
                    }
                }
            }
        }
    }
}

/// The box of a warped child whose box is `cb`.
fn warp_bounds(w: &Warp, cb: &Aabb) -> Aabb {
    // The child's box turned about Z: its farthest corner's radius.
    let about_z = |cb: &Aabb| {
        let r = cb.lo.truncate().abs().max(cb.hi.truncate().abs()).length();
        Aabb {
            lo: DVec3::new(-r, -r, cb.lo.z),
            hi: DVec3::new(r, r, cb.hi.z),
        }
    };
    match w {
        Warp::Elongate(h) => Aabb {
            lo: cb.lo - h.as_dvec3(),
            hi: cb.hi + h.as_dvec3(),
        },
        Warp::RepeatPolar(_) | Warp::Twist(_) => about_z(cb),
        // Turned about Y: the farthest corner's distance from the Y axis.
        Warp::Bend(_) => {
            let r = DVec3::new(
                cb.lo.x.abs().max(cb.hi.x.abs()),
                0.0,
                cb.lo.z.abs().max(cb.hi.z.abs()),
            )
            .length();
            Aabb {
                lo: DVec3::new(-r, cb.lo.y, -r),
                hi: DVec3::new(r, cb.hi.y, r),
            }
        }
        // Offsets, shells and noise move the surface, not the points: see `bounds_within`.
        Warp::Offset(_) | Warp::Shell(_) | Warp::Noise { .. } => *cb,
    }
}

/// A box holding every point where `shape`'s value is below `delta` (its solid grown to the
/// level `delta`), for operators whose solid reaches where an operand's value is small but
/// positive: a smooth union (`k/4`), an offset, a shell, a noise displacement. For a shape whose
/// distance is never below its box's ([`distance_above_bounds`]) that is its box grown by
/// `delta`; for any other it follows the tree, as its value may stay small far beyond its box (a
/// non-uniform scale divides distances by its largest stretch: a thin rod scaled long stays
/// within a blend's reach of a box far past the rod's end):
/// - a union is below `delta` where an operand is; an intersection (sharp or smooth, never below
///   `max(a, c)`) where both are; a difference (never below `a`) where its base is;
/// - a smooth union (never below `min(a, c) − k/4`) where an operand is below `delta + k/4`;
/// - a translation, rotation or mirror maps its child's box; a uniform scale `s` its child's at
///   `delta / s`; a non-uniform one, whose value is the child's times its least factor `m`, its
///   child's at `delta / m`;
/// - an offset by `r` or a shell of `t` is its child's at `delta + r` (`+ t`); noise, never below
///   `d − a·N` ([`crate::warp::displaced`]), its child's at `delta + a·N`;
/// - an elongation or a polar repetition (each copy the child's value, the bound beyond no less
///   than the distance to the ring of copies) maps its child's box, grown for the ring; a twist
///   or bend (the child's value over the warp's Lipschitz constant `λ` inside its cylinder, at
///   least the distance to it outside) maps its child's box at `λ·delta`, grown by `delta`;
/// - a repetition whose copies fit their cells is never below the distance to its box (each copy
///   is at least its own box's distance, see [`distance_above_bounds`]); one whose copies overlap
///   bounds far copies by their gaps along one axis, so nothing finite is claimed.
pub fn bounds_within(shape: &Shape, delta: f64) -> Aabb {
    if delta <= 0.0 {
        return shape_bounds(shape);
    }
    if distance_above_bounds(shape) {
        return shape_bounds(shape).expand(delta);
    }
    let within = |c: &Shape| bounds_within(c, delta);
    match shape.node() {
        Node::Union(children) => children
            .iter()
            .fold(Aabb::EMPTY, |acc, c| acc.union(&within(c))),
        Node::Intersect(a, c) | Node::SmoothIntersect(a, c, _) => within(a).intersect(&within(c)),
        Node::Subtract(a, _) | Node::SmoothSubtract(a, _, _) => within(a),
        Node::SmoothUnion(a, c, k) => {
            let d = delta + *k as f64 * 0.25;
            bounds_within(a, d).union(&bounds_within(c, d))
        }
        Node::SmoothUnionAll(children, k) => {
            let d = delta + *k as f64 * 0.25;
            children
                .iter()
                .fold(Aabb::EMPTY, |acc, c| acc.union(&bounds_within(c, d)))
        }
        Node::Translate(o, c) => within(c).translated(*o),
        Node::Rotate(q, c) => rotated(&within(c), DMat3::from_quat(*q)),
        Node::Scale(s, c) => bounds_within(c, delta / *s as f64).scaled(DVec3::splat(*s as f64)),
        Node::ScaleXyz(s, c) => {
            bounds_within(c, delta / s.min_element() as f64).scaled(s.as_dvec3())
        }
        Node::Mirror(axes, c) => {
            let mut cb = within(c);
            for (i, &flip) in axes.iter().enumerate() {
                if flip {
                    let m = cb.lo[i].abs().max(cb.hi[i].abs());
                    (cb.lo[i], cb.hi[i]) = (-m, m);
                }
            }
            cb
        }
        Node::Material(_, c) => within(c),
        Node::Warp(Warp::Offset(r), c) => bounds_within(c, delta + *r as f64),
        Node::Warp(Warp::Shell(t), c) => bounds_within(c, delta + *t as f64),
        Node::Warp(Warp::Noise { amplitude, .. }, c) => {
            bounds_within(c, delta + (*amplitude * crate::warp::NOISE_BOUND) as f64)
        }
        Node::Warp(w @ Warp::Elongate(_), c) => warp_bounds(w, &within(c)),
        Node::Warp(w @ Warp::RepeatPolar(_), c) => {
            warp_bounds(w, &within(c)).union(&warp_bounds(w, &shape_bounds(c)).expand(delta))
        }
        Node::Warp(w @ (Warp::Twist(_) | Warp::Bend(_)), c) => {
            let b = shape_bounds(c);
            let lipschitz = match w {
                Warp::Twist(rate) => {
                    let radius = b.lo.truncate().abs().max(b.hi.truncate().abs()).length();
                    crate::warp::twist_lipschitz(*rate, radius)
                }
                Warp::Bend(rate) => {
                    let (x, z) = (
                        b.lo.x.abs().max(b.hi.x.abs()),
                        b.lo.z.abs().max(b.hi.z.abs()),
                    );
                    crate::warp::bend_lipschitz(*rate, DVec3::new(x, 0.0, z).length())
                }
                _ => unreachable!(),
            };
            warp_bounds(w, &bounds_within(c, delta * lipschitz)).expand(delta)
        }
        Node::Repeat { .. } if repeat_fits(shape) => shape_bounds(shape).expand(delta),
        // (Primitives, sweeps and heightfields are never below their boxes' distance: above.)
        _ => Aabb::EVERYTHING,
    }
}

/// Is `shape`'s distance never below the signed distance to its [`shape_bounds`] box? Then a field
/// that takes `max(distance, box distance)` can skip the box: the maximum is the distance itself.
/// True for:
/// - exact distances (the box holds the shape, so it is never farther, and inside the shape its
///   surface is never farther than the box's);
/// - unions of such shapes (their box holds every operand's), and differences whose base is one
///   (`max(a, −b) ≥ a`, and their box is the base's);
/// - smooth unions of two such shapes: the polynomial smooth minimum is never below
///   `min(a, c) − k/4`, each operand never below its box's distance, the distance to a box never
///   below the distance to a box holding it, and growing a box by `δ` per side lowers its signed
///   distance by at least `δ` everywhere (inside by exactly `δ`; outside, the grown box holds the
///   `δ`-neighbourhood of the box) — and their box is the operands' union grown by `k/4`;
/// - n-ary smooth unions of such shapes, by the same argument (their value is the smooth minimum
///   of two operands' values);
/// - offsets and shells of such shapes (see the match);
/// - smooth differences whose base is one: the smooth maximum is never below `max(a, −b) ≥ a`,
///   and their box is the base's;
/// - translated, rotated or uniformly scaled such shapes (rotation only grows the box);
/// - mirrors of such shapes: their box holds the child's and its reflection, and is symmetric;
/// - repetitions of such a shape whose copies fit their cells: each term of the bound (the own
///   copy, the box distances of its neighbours, and per-axis gaps to the boxes beyond, each no less
///   than the gap to the whole repetition's box along that axis) is at least the distance to the
///   box holding every copy.
///
/// Not classified (false): intersections, also smooth ones (the box of an intersection can be
/// farther than either operand's), non-uniform scales, and repetitions whose copies reach into
/// neighbouring cells (their bound beyond the copies looked at counts the gap along one axis only).
pub fn distance_above_bounds(shape: &Shape) -> bool {
    match shape.node() {
        Node::Sphere { .. }
        | Node::Box { .. }
        | Node::RoundBox { .. }
        | Node::Plane { .. }
        | Node::Capsule { .. }
        | Node::Cylinder { .. }
        | Node::InfiniteCylinder { .. }
        | Node::Torus { .. }
        | Node::Cone { .. }
        | Node::Sweep(..)
        // (Its value is the maximum of a bound and its box's distance.)
        | Node::Heightfield(_) => true,
        Node::Union(children) | Node::SmoothUnionAll(children, _) => {
            children.iter().all(distance_above_bounds)
        }
        // `d − r ≥ box(B) − r ≥ box(B grown by r)` (and shrinking only raises `d`); `|d| − t ≥
        // d − t` likewise against the box grown by `t`.
        Node::Warp(Warp::Offset(_) | Warp::Shell(_), c) => distance_above_bounds(c),
        Node::Warp(..) => false,
        Node::Subtract(a, _) | Node::SmoothSubtract(a, _, _) => distance_above_bounds(a),
        Node::SmoothUnion(a, c, _) => distance_above_bounds(a) && distance_above_bounds(c),
        Node::Translate(_, c) | Node::Rotate(_, c) | Node::Scale(_, c) | Node::Material(_, c) => {
            distance_above_bounds(c)
        }
        Node::Mirror(_, c) => distance_above_bounds(c),
        Node::Repeat { child, .. } => repeat_fits(shape) && distance_above_bounds(child),
        Node::Intersect(..) | Node::SmoothIntersect(..) | Node::ScaleXyz(..) => false,
    }
}

/// Is `shape` a repetition whose copies fit their cells (each copy's box within its own cell, as
/// the evaluator counts cells: none reached beyond)?
fn repeat_fits(shape: &Shape) -> bool {
    let Node::Repeat {
        spacing,
        count,
        child,
    } = shape.node()
    else {
        return false;
    };
    let cb = shape_bounds(child);
    (0..3).all(|i| count[i] <= 1 || cb.lo[i].abs().max(cb.hi[i].abs()) <= 0.5 * spacing[i] as f64)
}

/// A box turned by `m` (a rotation): the box around its turned corners, or for a box with
/// infinite extents, see [`rotate_infinite`].
fn rotated(b: &Aabb, m: DMat3) -> Aabb {
    if b.is_finite() {
        b.transformed(m, DVec3::ZERO)
    } else {
        rotate_infinite(b, m)
    }
}

/// Rotation of a box with infinite extents: an axis stays bounded only if the rotation maps bounded
/// axes onto it exclusively.
fn rotate_infinite(b: &Aabb, m: DMat3) -> Aabb {
    let mut out = Aabb::EVERYTHING;
    for row in 0..3 {
        let mut lo = 0.0;
        let mut hi = 0.0;
        let mut bounded = true;
        for col in 0..3 {
            let a = m.col(col)[row];
            if a.abs() < 1e-12 {
                continue;
            }
            if !(b.lo[col].is_finite() && b.hi[col].is_finite()) {
                bounded = false;
                break;
            }
            let e = a * b.lo[col];
            let f = a * b.hi[col];
            lo += e.min(f);
            hi += e.max(f);
        }
        if bounded {
            out.lo[row] = lo;
            out.hi[row] = hi;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitive::f32x8;
    use proptest::prelude::*;

    fn unit(x: f32, y: f32, z: f32) -> Option<Vec3> {
        let d = Vec3::new(x, y, z).normalize_or_zero();
        // The contract: no zero component.
        (d.abs().min_element() > 1e-3).then_some(d)
    }

    proptest! {
        /// Every point of a ray that comes within the grown radius of the box is inside the
        /// range `ray_ranges` gives, and eight lanes give what one ray does, bit for bit.
        #[test]
        fn ray_ranges_hold_every_close_point(
            lo in prop::array::uniform3(-10.0f32..10.0),
            size in prop::array::uniform3(0.01f32..8.0),
            d in prop::array::uniform3(-1.0f32..1.0),
            k in 0.0f32..0.01,
            pad in 0.001f32..0.1,
            t0 in 0.0f32..5.0,
            len in 0.0f32..60.0,
        ) {
            let Some(dir) = unit(d[0], d[1], d[2]) else { return Ok(()) };
            let lo = Vec3::from(lo);
            let bx = Aabb32 { lo, hi: lo + Vec3::from(size) };
            let t1 = t0 + len;
            let inv = dir.recip();
            let (a, b) = bx.ray_ranges(V3::new(inv.x, inv.y, inv.z), k, pad, t0, t1);
            for i in 0..=400 {
                let t = t0 + (t1 - t0) * i as f32 / 400.0;
                // Strictly inside the grown radius, beyond rounding.
                if bx.distance(dir * t) < t * k + pad - 1e-4 {
                    prop_assert!(a <= t + 1e-4 && t <= b + 1e-4, "t {t} outside [{a}, {b}]");
                }
            }
            let s = f32x8::splat;
            let (la, lb) = bx.ray_ranges(V3::new(s(inv.x), s(inv.y), s(inv.z)), k, pad, s(t0), s(t1));
            for lane in 0..8 {
                prop_assert_eq!(la.to_array()[lane].to_bits(), a.to_bits());
                prop_assert_eq!(lb.to_array()[lane].to_bits(), b.to_bits());
            }
        }
    }

    #[test]
    fn rays_past_a_box_get_an_empty_range_and_infinite_boxes_all_of_it() {
        let bx = Aabb32 {
            lo: Vec3::new(-1.0, 9.0, -1.0),
            hi: Vec3::new(1.0, 11.0, 1.0),
        };
        let v = |d: Vec3| {
            let inv = d.normalize().recip();
            V3::new(inv.x, inv.y, inv.z)
        };
        // Straight at it: the faces at 9 and 11, less and plus the radius at the far end of the first
        // pass's range (11 + 0.11 for the radius 0.11 at 100), 0.0211.
        let (a, b) = bx.ray_ranges(v(Vec3::new(1e-7, 1.0, 1e-7)), 0.001, 0.01, 0.0, 100.0);
        let r = 11.11 * 0.001 + 0.01;
        assert!(
            (a - (9.0 - r)).abs() < 1e-4 && (b - (11.0 + r)).abs() < 1e-4,
            "[{a}, {b}]"
        );
        // Passing 2 units to the side of it, with a radius of at most 0.11.
        let (a, b) = bx.ray_ranges(v(Vec3::new(0.3, 1.0, 0.0)), 0.001, 0.1, 0.0, 100.0);
        assert!(a > b, "[{a}, {b}]");
        let all = Aabb32 {
            lo: Vec3::NEG_INFINITY,
            hi: Vec3::INFINITY,
        };
        assert_eq!(
            all.ray_ranges(v(Vec3::new(0.3, 1.0, 0.0)), 0.001, 0.1, 2.0, 50.0),
            (2.0, 50.0)
        );
    }
}
