//! The leaves of a tape: each primitive's formula with its gradient and reach, declared once
//! ([`formulas!`]) and wrapped per lane type with the map into its frame ([`leaf`]); the
//! primitives without children also as data ([`Inline`]), which an operator evaluates in a loop
//! rather than through a closure call each (the seed demo's shape: one call instead of six).

use super::repeat::Repeat;
use super::{Grad, GradLane, Pending, Reach, Sdf, Tape, TapeLane};
use crate::dual::Dual;
use crate::gradient as grad;
use crate::primitive::{self as prim, Lane, M3, V3};
use crate::reach::{self, Ray};
use crate::shape::{Node, Shape};
use glam::Vec3;
use std::sync::Arc;

/// A leaf formula at the origin of its own frame, for any lane type.
pub(super) trait Formula: Clone + Send + Sync + 'static {
    fn at<L: TapeLane>(&self, q: V3<L>) -> L;

    /// The value (exactly [`Formula::at`]) with its gradient in the leaf's frame.
    fn grad<L: GradLane>(&self, q: V3<L>) -> Dual<L>;

    /// The [reach](crate::reach) of this leaf with value `v` (in world units: the formula at `q`
    /// times the distance scale `sc`) along the ray's direction `w` in the leaf's frame, times
    /// `sc` (the rate of change of a formula's term per unit along the ray, before `sc`). Unless
    /// a leaf knows better, its ball.
    #[inline(always)]
    fn reach<L: TapeLane>(&self, q: V3<L>, w: V3<L>, sc: f32, v: L, neg: bool, ray: &Ray<L>) -> L {
        let _ = (q, w, sc);
        reach::ball(v, neg, ray)
    }
}

/// Declare a [`Formula`] per leaf: a struct of its parameters, its body and its gradient (which
/// see them by reference), and optionally its reach.
macro_rules! formulas {
    ($($name:ident($($f:ident: $t:ty),*) => |$q:ident| $body:expr,
        grad |$gq:ident| $grad:expr
        $(, reach |$this:ident, $rq:ident, $rw:ident, $rs:ident, $rv:ident, $rn:ident, $rr:ident| $reach:expr)?;)*) => {$(
        #[derive(Clone)]
        pub(super) struct $name { $(pub(super) $f: $t),* }
        impl Formula for $name {
            #[inline(always)]
            fn at<L: TapeLane>(&self, $q: V3<L>) -> L {
                let $name { $($f),* } = self;
                $body
            }
            #[inline(always)]
            fn grad<L: GradLane>(&self, $gq: V3<L>) -> Dual<L> {
                let $name { $($f),* } = self;
                $grad
            }
            $(
            #[inline(always)]
            fn reach<L: TapeLane>(
                &self, $rq: V3<L>, $rw: V3<L>, $rs: f32, $rv: L, $rn: bool, $rr: &Ray<L>,
            ) -> L {
                let $this = self;
                $reach
            }
            )?
        }
    )*};
}

formulas! {
    Sphere(r: f32) => |q| prim::sphere(q, *r), grad |q| grad::sphere(q, *r),
        reach |s, q, w, sc, v, neg, ray| reach::sphere(q, w, s.r, sc, v, neg, ray);
    Cuboid(h: Vec3) => |q| prim::cuboid(q, *h), grad |q| grad::cuboid(q, *h),
        reach |s, q, w, sc, v, neg, ray| reach::cuboid(q, w, s.h, sc, v, neg, ray);
    // Inside a round box is not inside its box's slabs' corners: its ball there.
    RoundBox(h: Vec3, r: f32) => |q| prim::round_box(q, *h, *r),
        grad |q| grad::round_box(q, *h, *r),
        reach |s, q, w, sc, v, neg, ray| if neg {
            reach::ball(v, neg, ray)
        } else {
            reach::cuboid(q, w, s.h, sc, v, neg, ray)
        };
    Capsule(a: Vec3, b: Vec3, r: f32) => |q| prim::capsule(q, *a, *b, *r),
        grad |q| grad::capsule(q, *a, *b, *r);
    Cylinder(r: f32, h: f32) => |q| prim::cylinder(q, *r, *h), grad |q| grad::cylinder(q, *r, *h),
        reach |s, q, w, sc, v, neg, ray| reach::cylinder(q, w, s.r, s.h, sc, v, neg, ray);
    InfiniteCylinderX(r: f32) => |q| prim::infinite_cylinder(q, 0, *r),
        grad |q| grad::infinite_cylinder(q, 0, *r),
        reach |s, q, w, sc, v, neg, ray| reach::infinite_cylinder(q, w, 0, s.r, sc, v, neg, ray);
    InfiniteCylinderY(r: f32) => |q| prim::infinite_cylinder(q, 1, *r),
        grad |q| grad::infinite_cylinder(q, 1, *r),
        reach |s, q, w, sc, v, neg, ray| reach::infinite_cylinder(q, w, 1, s.r, sc, v, neg, ray);
    InfiniteCylinderZ(r: f32) => |q| prim::infinite_cylinder(q, 2, *r),
        grad |q| grad::infinite_cylinder(q, 2, *r),
        reach |s, q, w, sc, v, neg, ray| reach::infinite_cylinder(q, w, 2, s.r, sc, v, neg, ray);
    Torus(a: f32, b: f32) => |q| prim::torus(q, *a, *b), grad |q| grad::torus(q, *a, *b);
    Cone(h: f32, r1: f32, r2: f32) => |q| prim::cone(q, *h, *r1, *r2),
        grad |q| grad::cone(q, *h, *r1, *r2);
    // Per flagged axis |x|, others unchanged (the flags are fixed per node, so the branches predict).
    Mirror(axes: [bool; 3], child: Tape) => |q| {
        let m = |on: bool, v: L| if on { v.abs() } else { v };
        L::eval_tape(child, m(axes[0], q.x), m(axes[1], q.y), m(axes[2], q.z))
    },
        // The child's gradient at the mirrored point, each flagged axis's part turned back
        // where the point was mirrored (the derivative of |x|, as on `Dual` lanes).
        grad |q| {
            let m = |on: bool, v: L| if on { v.abs() } else { v };
            let d = child.gradient_lanes(V3::new(m(axes[0], q.x), m(axes[1], q.y), m(axes[2], q.z)));
            let unmirror = |on: bool, p: L, g: L| {
                if on {
                    L::select(p.cmp_lt(L::splat(0.0)), -g, g)
                } else {
                    g
                }
            };
            Dual {
                v: d.v,
                g: V3::new(
                    unmirror(axes[0], q.x, d.g.x),
                    unmirror(axes[1], q.y, d.g.y),
                    unmirror(axes[2], q.z, d.g.z),
                ),
            }
        };
    // On the widest lanes: its long formula runs in one closure (city block 0.89–0.96x and
    // colonnade 0.95x frame time against halves).
    Repeated(rep: Arc<Repeat>) => |q| {
        L::from_wide(rep.eval(V3::new(q.x.to_wide(), q.y.to_wide(), q.z.to_wide())))
    },
        grad |q| rep.grad(q);
}

/// The leaf formulas without children, as one type: what an operator can evaluate inline.
#[derive(Clone)]
pub(super) enum Basic {
    Sphere(Sphere),
    Cuboid(Cuboid),
    RoundBox(RoundBox),
    Capsule(Capsule),
    Cylinder(Cylinder),
    InfiniteCylinderX(InfiniteCylinderX),
    InfiniteCylinderY(InfiniteCylinderY),
    InfiniteCylinderZ(InfiniteCylinderZ),
    Torus(Torus),
    Cone(Cone),
}

/// `$m` on the formula a [`Basic`] holds, bound to `$f`.
macro_rules! on_basic {
    ($b:expr, $f:ident => $m:expr) => {
        match $b {
            Basic::Sphere($f) => $m,
            Basic::Cuboid($f) => $m,
            Basic::RoundBox($f) => $m,
            Basic::Capsule($f) => $m,
            Basic::Cylinder($f) => $m,
            Basic::InfiniteCylinderX($f) => $m,
            Basic::InfiniteCylinderY($f) => $m,
            Basic::InfiniteCylinderZ($f) => $m,
            Basic::Torus($f) => $m,
            Basic::Cone($f) => $m,
        }
    };
}

/// How a leaf's point is mapped into its frame: the cases [`leaf_lanes`] specialises.
#[derive(Clone, Copy)]
pub(super) enum Map {
    Identity,
    Translate(Vec3),
    Affine(glam::Mat3, Vec3),
}

/// A leaf as data: its formula, the map into its frame and the distance scale, evaluated with
/// exactly the operations of its closure from [`leaf_lanes`] (so the values agree bit for bit).
/// An operator whose operands include leaves evaluates them in a loop over this enum, with no
/// closure call per leaf, the point staying in registers.
pub(super) struct Inline {
    formula: Basic,
    map: Map,
    /// Distance scale, `None` for 1.
    scale: Option<f32>,
    /// The polarity its reach is for (see [`leaf_reach`]).
    neg: bool,
}

impl Inline {
    pub(super) fn new(formula: Basic, p: &Pending, neg: bool) -> Inline {
        let (s, t) = (p.scale as f32, p.t.as_vec3());
        let map = match (p.pure_translation, t == Vec3::ZERO) {
            (true, true) => Map::Identity,
            (true, false) => Map::Translate(t),
            (false, _) => Map::Affine(p.m.as_mat3(), t),
        };
        Inline {
            formula,
            map,
            scale: (s != 1.0).then_some(s),
            neg,
        }
    }

    /// The value and reach, with exactly the operations of [`leaf_reach`]'s closure.
    #[inline(always)]
    pub(super) fn reach<L: TapeLane>(&self, x: L, y: L, z: L, ray: &Ray<L>) -> (L, L) {
        let q = self.local(x, y, z);
        let w = match self.map {
            Map::Affine(m, _) => M3::splat(m) * ray.dir,
            _ => ray.dir,
        };
        on_basic!(&self.formula, f => {
            let (d, w, s) = match self.scale {
                None => (f.at(q), w, 1.0),
                Some(s) => (f.at(q) * L::splat(s), w * L::splat(s), s),
            };
            (d, f.reach(q, w, s, d, self.neg, ray))
        })
    }

    /// The point in the leaf's frame.
    #[inline(always)]
    pub(super) fn local<L: TapeLane>(&self, x: L, y: L, z: L) -> V3<L> {
        let p = V3::new(x, y, z);
        match self.map {
            Map::Identity => p,
            Map::Translate(t) => p + V3::splat(t),
            Map::Affine(m, t) => M3::splat(m) * p + V3::splat(t),
        }
    }

    #[inline(always)]
    pub(super) fn at<L: TapeLane>(&self, x: L, y: L, z: L) -> L {
        let d = on_basic!(&self.formula, f => f.at(self.local(x, y, z)));
        match self.scale {
            None => d,
            Some(s) => d * L::splat(s),
        }
    }

    /// The value (exactly [`Inline::at`]) with its gradient, as [`leaf_grad`]'s closure.
    #[inline(always)]
    pub(super) fn grad<L: GradLane>(&self, x: L, y: L, z: L) -> Dual<L> {
        let d = on_basic!(&self.formula, f => f.grad(self.local(x, y, z)));
        let d = match self.map {
            Map::Affine(m, _) => back(m, d),
            _ => d,
        };
        match self.scale {
            None => d,
            Some(s) => scaled(d, s),
        }
    }
}

/// A gradient `d` taken in a leaf's frame `q = m·p + t`, by `p` instead: `mᵀ` times it.
#[inline(always)]
pub(super) fn back<L: Lane>(m: glam::Mat3, d: Dual<L>) -> Dual<L> {
    let row = |c: Vec3| V3::splat(c).dot(d.g);
    Dual {
        v: d.v,
        g: V3::new(row(m.x_axis), row(m.y_axis), row(m.z_axis)),
    }
}

/// `d` times the distance scale `s` (the value as the value trees scale it).
#[inline(always)]
pub(super) fn scaled<L: Lane>(d: Dual<L>, s: f32) -> Dual<L> {
    let s = L::splat(s);
    Dual {
        v: d.v * s,
        g: d.g * s,
    }
}

/// The pending map's distance scale and translation, as they are and splatted to lanes, and its
/// linear part splatted.
pub(super) fn map_lanes<L: TapeLane>(p: &Pending) -> (f32, Vec3, L, V3<L>, M3<L>) {
    let (s, t) = (p.scale as f32, p.t.as_vec3());
    (s, t, L::splat(s), V3::splat(t), M3::splat(p.m.as_mat3()))
}

/// Wrap a leaf formula with its transform and distance scale, specialised per case, for one lane type.
pub(super) fn leaf_lanes<L: TapeLane, F: Formula>(f: F, p: &Pending) -> Sdf<L> {
    let (s, t, sl, tl, m) = map_lanes::<L>(p);
    let v = V3::new;
    match (p.pure_translation, t == Vec3::ZERO, s == 1.0) {
        (true, true, true) => Arc::new(move |x, y, z| f.at(v(x, y, z))),
        (true, true, false) => Arc::new(move |x, y, z| f.at(v(x, y, z)) * sl),
        (true, false, true) => Arc::new(move |x, y, z| f.at(v(x, y, z) + tl)),
        (true, false, false) => Arc::new(move |x, y, z| f.at(v(x, y, z) + tl) * sl),
        (false, _, true) => Arc::new(move |x, y, z| f.at(m * v(x, y, z) + tl)),
        (false, _, false) => Arc::new(move |x, y, z| f.at(m * v(x, y, z) + tl) * sl),
    }
}

/// [`leaf_lanes`] with the leaf's gradient (the value the same, bit for bit): the formula's
/// gradient, taken back through the linear part of the map, times the distance scale.
pub(super) fn leaf_grad<L: GradLane, F: Formula>(f: F, p: &Pending) -> Grad<L> {
    let (s, t, _, tl, _) = map_lanes::<L>(p);
    let m = p.m.as_mat3();
    let ml = M3::splat(m);
    let v = V3::new;
    match (p.pure_translation, t == Vec3::ZERO, s == 1.0) {
        (true, true, true) => Arc::new(move |x, y, z| f.grad(v(x, y, z))),
        (true, true, false) => Arc::new(move |x, y, z| scaled(f.grad(v(x, y, z)), s)),
        (true, false, true) => Arc::new(move |x, y, z| f.grad(v(x, y, z) + tl)),
        (true, false, false) => Arc::new(move |x, y, z| scaled(f.grad(v(x, y, z) + tl), s)),
        (false, _, true) => Arc::new(move |x, y, z| back(m, f.grad(ml * v(x, y, z) + tl))),
        (false, _, false) => {
            Arc::new(move |x, y, z| scaled(back(m, f.grad(ml * v(x, y, z) + tl)), s))
        }
    }
}

/// [`leaf_lanes`] with the leaf's reach for polarity `neg` (the value is the same, bit for bit:
/// the same map, specialised the same way). The ray's direction goes through the linear part of
/// the map and the distance scale.
pub(super) fn leaf_reach<L: TapeLane, F: Formula>(f: F, p: &Pending, neg: bool) -> Reach<L> {
    let (s, t, sl, tl, m) = map_lanes::<L>(p);
    let scaled = s != 1.0;
    let v = V3::new;
    let finish = move |f: &F, q: V3<L>, w: V3<L>, ray: &Ray<L>| {
        let (d, w) = if scaled {
            (f.at(q) * sl, w * sl)
        } else {
            (f.at(q), w)
        };
        (d, f.reach(q, w, s, d, neg, ray))
    };
    match (p.pure_translation, t == Vec3::ZERO) {
        (true, true) => Arc::new(move |x, y, z, ray: &Ray<L>| finish(&f, v(x, y, z), ray.dir, ray)),
        (true, false) => {
            Arc::new(move |x, y, z, ray: &Ray<L>| finish(&f, v(x, y, z) + tl, ray.dir, ray))
        }
        (false, _) => {
            Arc::new(move |x, y, z, ray: &Ray<L>| finish(&f, m * v(x, y, z) + tl, m * ray.dir, ray))
        }
    }
}

/// A leaf for every lane type, its reach for polarity `neg`.
pub(super) fn leaf<F: Formula>(f: F, p: &Pending, neg: bool) -> Tape {
    Tape {
        f: leaf_lanes(f.clone(), p),
        f4: leaf_lanes(f.clone(), p),
        f8: leaf_lanes(f.clone(), p),
        f16: leaf_lanes(f.clone(), p),
        r: leaf_reach(f.clone(), p, neg),
        r4: leaf_reach(f.clone(), p, neg),
        r8: leaf_reach(f.clone(), p, neg),
        r16: leaf_reach(f.clone(), p, neg),
        d: leaf_grad(f.clone(), p),
        d4: leaf_grad(f.clone(), p),
        d8: leaf_grad(f, p),
        inline: None,
    }
}

/// [`leaf`] for a formula without children, which operators can also evaluate inline.
pub(super) fn basic(b: Basic, p: &Pending, neg: bool) -> Tape {
    Tape {
        inline: Some(Arc::new(Inline::new(b.clone(), p, neg))),
        ..on_basic!(b, f => leaf(f, p, neg))
    }
}

/// Apply the pending map to the point before `f` (for operators that need the local point).
pub(super) fn pre<F: Formula>(f: F, p: &Pending, neg: bool) -> Tape {
    leaf(f, &Pending { scale: 1.0, ..*p }, neg)
}

/// The formula of a primitive node without children (one an operator evaluates inline), or
/// `None` for any other node: the one list of what compiles to a [`basic`] leaf.
pub(super) fn basic_formula(s: &Shape) -> Option<Basic> {
    Some(match s.node() {
        Node::Sphere { r } => Basic::Sphere(Sphere { r: *r }),
        Node::Box { half } => Basic::Cuboid(Cuboid { h: *half }),
        Node::RoundBox { half, r } => Basic::RoundBox(RoundBox { h: *half, r: *r }),
        Node::Capsule { a, b, r } => Basic::Capsule(Capsule {
            a: *a,
            b: *b,
            r: *r,
        }),
        Node::Cylinder { r, half_h } => Basic::Cylinder(Cylinder { r: *r, h: *half_h }),
        Node::InfiniteCylinder { axis, r } => match axis.index() {
            0 => Basic::InfiniteCylinderX(InfiniteCylinderX { r: *r }),
            1 => Basic::InfiniteCylinderY(InfiniteCylinderY { r: *r }),
            _ => Basic::InfiniteCylinderZ(InfiniteCylinderZ { r: *r }),
        },
        Node::Torus { major, minor } => Basic::Torus(Torus {
            a: *major,
            b: *minor,
        }),
        Node::Cone {
            half_h,
            r_bottom,
            r_top,
        } => Basic::Cone(Cone {
            h: *half_h,
            r1: *r_bottom,
            r2: *r_top,
        }),
        // (Spelt out, so a new kind of node has to say whether it is one.)
        Node::Plane { .. }
        | Node::Union(_)
        | Node::Intersect(..)
        | Node::Subtract(..)
        | Node::SmoothUnion(..)
        | Node::SmoothIntersect(..)
        | Node::SmoothSubtract(..)
        | Node::Translate(..)
        | Node::Rotate(..)
        | Node::Scale(..)
        | Node::ScaleXyz(..)
        | Node::Repeat { .. }
        | Node::Mirror(..)
        | Node::Material(..)
        | Node::SmoothUnionAll(..)
        | Node::Warp(..)
        | Node::Sweep(..)
        | Node::Heightfield(_) => return None,
    })
}

/// A half-space with the whole map folded in: `nn · q - h`, times `sc`.
pub(super) fn plane_lanes<L: TapeLane>(nn: Vec3, h: f32, sc: f32) -> Sdf<L> {
    let scl = L::splat(sc);
    if sc == 1.0 {
        Arc::new(move |x, y, z| prim::plane(V3::new(x, y, z), nn, h))
    } else {
        Arc::new(move |x, y, z| prim::plane(V3::new(x, y, z), nn, h) * scl)
    }
}

/// [`plane_lanes`] with its gradient, `sc·nn` everywhere.
pub(super) fn plane_grad<L: TapeLane>(nn: Vec3, h: f32, sc: f32) -> Grad<L> {
    let value = plane_lanes::<L>(nn, h, sc);
    let g = V3::splat(nn * sc);
    Arc::new(move |x, y, z| Dual {
        v: value(x, y, z),
        g,
    })
}

/// [`plane_lanes`] with its reach for polarity `neg`: the plane's value changes at `sc·|n·u|`
/// along the ray, so a ray is certified up to where it could meet the plane.
pub(super) fn plane_reach<L: TapeLane>(nn: Vec3, h: f32, sc: f32, neg: bool) -> Reach<L> {
    let scl = L::splat(sc);
    let n = V3::<L>::splat(nn);
    Arc::new(move |x, y, z, ray: &Ray<L>| {
        let p = V3::new(x, y, z);
        let d = if sc == 1.0 {
            prim::plane(p, nn, h)
        } else {
            prim::plane(p, nn, h) * scl
        };
        let rate = n.dot(ray.dir).abs() * scl;
        (d, reach::line(reach::signed(d, neg), rate, ray))
    })
}
