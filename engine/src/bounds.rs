//! Conservative axis-aligned bounding boxes of shapes, and the cone-versus-box test used for culling.
//!
//! Every top-level object gets a box that contains its whole solid (interior included). Infinite shapes
//! (planes, infinite cylinders) get infinite extents on the unbounded axes; all code here handles infinite
//! bounds without producing NaN.

use crate::primitive::Lane;
use crate::shape::{Node, Shape};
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
        let (mut a, mut b) = self.slab(dir, inv_dir, t1 * s + pad, t0, t1)?;
        if b < t1 {
            (a, b) = self.slab(dir, inv_dir, b * s + pad, a, b)?;
        }
        Some((a, b))
    }

    /// Ray from the origin against the box grown by `r`, clipped to `[t0, t1]`.
    #[inline]
    fn slab(&self, dir: Vec3, inv_dir: Vec3, r: f32, t0: f32, t1: f32) -> Option<(f32, f32)> {
        let lo = self.lo - Vec3::splat(r);
        let hi = self.hi + Vec3::splat(r);
        let mut a = t0;
        let mut b = t1;
        for i in 0..3 {
            if dir[i].abs() < 1e-9 {
                if lo[i] > 0.0 || hi[i] < 0.0 {
                    return None;
                }
                continue;
            }
            let u = lo[i] * inv_dir[i];
            let v = hi[i] * inv_dir[i];
            // u or v can be ±inf for infinite boxes, never NaN (lo/hi are not 0 * inf here), so the
            // plain compare-and-select min/max (one instruction each) are exact.
            a = Lane::max(a, Lane::min(u, v));
            b = Lane::min(b, Lane::max(u, v));
        }
        (a <= b).then_some((a, b))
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
        // The polynomial smooth union bulges at most k/4 beyond the sharp union.
        Node::SmoothUnion(a, c, k) => shape_bounds(a)
            .union(&shape_bounds(c))
            .expand(*k as f64 * 0.25),
        Node::SmoothIntersect(a, c, _) => shape_bounds(a).intersect(&shape_bounds(c)),
        Node::SmoothSubtract(a, _, _) => shape_bounds(a),
        Node::Translate(o, c) => {
            let cb = shape_bounds(c);
            Aabb {
                lo: cb.lo + *o,
                hi: cb.hi + *o,
            }
        }
        Node::Rotate(q, c) => {
            let cb = shape_bounds(c);
            if cb.is_finite() {
                cb.transformed(DMat3::from_quat(*q), DVec3::ZERO)
            } else {
                rotate_infinite(&cb, DMat3::from_quat(*q))
            }
        }
        Node::Scale(s, c) => {
            let cb = shape_bounds(c);
            Aabb {
                lo: cb.lo * *s as f64,
                hi: cb.hi * *s as f64,
            }
        }
        Node::ScaleXyz(s, c) => {
            let cb = shape_bounds(c);
            Aabb {
                lo: cb.lo * s.as_dvec3(),
                hi: cb.hi * s.as_dvec3(),
            }
        }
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
