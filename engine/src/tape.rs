//! The compiled evaluator: a shape tree turned into a tree of specialised closures (a "tape").
//!
//! Compilation happens relative to an evaluation origin (the camera, for rendering): every translation,
//! rotation and scale above a leaf is folded in `f64` into one affine map stored in that leaf, so a 1-unit
//! object a million units away is evaluated with `f32` coordinates of the size of its distance to the
//! camera, and a leaf costs one closure call plus its formula. Scale factors are folded into leaves and
//! blend radii. Chains of differences (`a - b - c`) become one difference with a union (a union cut
//! away joins that union: `a - (b | c)` is `a - b - c`), chains of unions/intersections are
//! flattened, and the remaining nesting depth is limited so evaluation can never overflow a
//! thread's stack.
//!
//! An operator evaluates its operands that are leaves without children inline, from the same
//! formulas kept as data (`Inline`), and calls closures only for the others: the seed demo's shape
//! (a box minus three cylinders) is one closure call instead of six (`eval16` 26 → 19 µs per 256
//! sixteen-lane evaluations, against 14 µs for the formula written out by hand; seed demo `cone`
//! and `cone-lerp` 0.92–0.93x frame time, images identical).
//!
//! Operators whose operands are all primitives under one translation (an object placed in the
//! world, seen from the camera) add it once for all of them, bit for bit as each leaf would (seed
//! demo `cone` 91.21M → 88.03M instructions per frame, `cone-lerp` 36.92M → 35.94M), and folds
//! of up to three inline operands are written out, each leaf with a dispatch of its own (`cone`
//! 84.04M → 82.51M, `cone-lerp` 34.48M → 34.13M); images identical.
//!
//! One traversal builds four closure trees from the same generic code (every leaf and operator is
//! written once over a [`Lane`]): [`Tape::eval`] for one point in `f32` (single rays, the hot path),
//! [`Tape::eval4`] for four points at a time in [`f32x4`] lanes, eight in [`f32x8`] lanes and
//! [`Tape::eval16`] for sixteen in [`f32x16`] lanes (the marcher's pixel packets,
//! through [`Tape::eval_lanes`]; inside the tree those sixteen
//! lanes travel as two halves, [`f32x8x2`], see [`crate::wide16`]). Every lane equals `eval` at that
//! lane's point bit for bit (same operations in the same order, see [`crate::primitive`]), finite
//! repetition too: each lane finds its own cell with lane operations.
//!
//! The same traversal builds four more trees that return each value with its
//! [reach](crate::reach) along a ray ([`Tape::reach`], [`Tape::reach_lanes`]): each node is
//! compiled for the polarity it has under the subtractions above it, leaves with directional
//! bounds (planes, boxes, cylinders) give their lines, and smooth blends, mirrors and repetitions
//! their ball. Their values equal the value trees' bit for bit.
//!
//! Three more trees return each value with its gradient ([`Tape::gradient_lanes`], on `f32`,
//! [`f32x4`] and [`f32x8`]; see [`crate::dual`]): the surface normals, one evaluation where
//! finite differences took three. A leaf takes its formula's gradient (written out for the common
//! primitives in [`crate::gradient`]) back through its map, and operators join them as they join
//! values, on [`Dual`] lanes. Seed demo `cone-lerp` 33.45M → 32.07M instructions per frame.

use crate::bounds::{distance_above_bounds, shape_bounds, Aabb32};
use crate::dual::Dual;
use crate::gradient as grad;
use crate::guard::Guard;
use crate::primitive::{self as prim, f32x16, f32x4, f32x8, f32x8x2, Lane, M3, V3};
use crate::reach::{self, Ray};
use crate::shape::{Node, Shape, ShapeError};
use glam::{DMat3, DVec3, Vec3};
use std::sync::Arc;

/// Deepest operator nesting a compiled shape may have.
pub const MAX_DEPTH: usize = 200;

/// Points are passed as three lanes so they travel in registers through the indirect calls.
type Sdf<L> = Arc<dyn Fn(L, L, L) -> L + Send + Sync>;

/// The value and the [reach](crate::reach) along a ray, for the polarity the node was compiled
/// with.
type Reach<L> = Arc<dyn Fn(L, L, L, &Ray<L>) -> (L, L) + Send + Sync>;

/// The value with its gradient (see [`crate::dual`]).
type Grad<L> = Arc<dyn Fn(L, L, L) -> Dual<L> + Send + Sync>;

/// A compiled shape: call [`Tape::eval`] (one point) or [`Tape::eval4`] (four).
#[derive(Clone)]
pub struct Tape {
    f: Sdf<f32>,
    f4: Sdf<f32x4>,
    f8: Sdf<f32x8>,
    f16: Sdf<f32x8x2>,
    /// The value and reach trees, one per lane type like the value trees.
    r: Reach<f32>,
    r4: Reach<f32x4>,
    r8: Reach<f32x8>,
    r16: Reach<f32x8x2>,
    /// The gradient trees, on the lane types that have them (see [`GradLane`]).
    d: Grad<f32>,
    d4: Grad<f32x4>,
    d8: Grad<f32x8>,
    /// The same leaf as data, when this tape is a plain leaf: operators over leaves evaluate them
    /// inline rather than through a closure call each (see [`Inline`]).
    inline: Option<Arc<Inline>>,
}

impl Default for Tape {
    /// The empty shape (infinitely far everywhere).
    fn default() -> Self {
        Tape {
            f: Arc::new(|_, _, _| f32::INFINITY),
            f4: Arc::new(|_, _, _| f32x4::splat(f32::INFINITY)),
            f8: Arc::new(|_, _, _| f32x8::splat(f32::INFINITY)),
            f16: Arc::new(|_, _, _| f32x8x2::splat(f32::INFINITY)),
            r: Arc::new(|_, _, _, _| (f32::INFINITY, f32::INFINITY)),
            r4: Arc::new(|_, _, _, _| (f32x4::splat(f32::INFINITY), f32x4::splat(f32::INFINITY))),
            r8: Arc::new(|_, _, _, _| (f32x8::splat(f32::INFINITY), f32x8::splat(f32::INFINITY))),
            r16: Arc::new(|_, _, _, _| {
                let inf = f32x8x2::splat(f32::INFINITY);
                (inf, inf)
            }),
            d: Arc::new(|_, _, _| Dual::constant(f32::INFINITY)),
            d4: Arc::new(|_, _, _| Dual::constant(f32x4::splat(f32::INFINITY))),
            d8: Arc::new(|_, _, _| Dual::constant(f32x8::splat(f32::INFINITY))),
            inline: None,
        }
    }
}

impl std::fmt::Debug for Tape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Tape")
    }
}

impl Tape {
    /// Distance bound at `p` (relative to the origin the tape was compiled for).
    #[inline]
    pub fn eval(&self, p: Vec3) -> f32 {
        (self.f)(p.x, p.y, p.z)
    }

    /// Distance bounds at four points (lane `i` of `x`, `y`, `z`): lane `i` of the result is exactly
    /// [`Tape::eval`] at that point.
    #[inline]
    pub fn eval4(&self, x: f32x4, y: f32x4, z: f32x4) -> f32x4 {
        (self.f4)(x, y, z)
    }

    /// Distance bounds at sixteen points, as [`Tape::eval4`].
    #[inline]
    pub fn eval16(&self, x: f32x16, y: f32x16, z: f32x16) -> f32x16 {
        (self.f16)(x.into(), y.into(), z.into()).into()
    }

    /// [`Tape::eval`] or [`Tape::eval4`], by lane type (for code written once over both).
    #[inline(always)]
    pub fn eval_lanes<L: TapeLane>(&self, p: V3<L>) -> L {
        L::eval_tape(self, p.x, p.y, p.z)
    }

    /// The distance bound at the lanes of `p` (exactly [`Tape::eval_lanes`]) with its gradient.
    #[inline(always)]
    pub fn gradient_lanes<L: GradLane>(&self, p: V3<L>) -> Dual<L> {
        L::grad_tape(self, p.x, p.y, p.z)
    }

    /// The distance bound at `p` (exactly [`Tape::eval`]) and its [reach](crate::reach) along
    /// `ray`.
    #[inline]
    pub fn reach(&self, p: Vec3, ray: &Ray<f32>) -> (f32, f32) {
        (self.r)(p.x, p.y, p.z, ray)
    }

    /// [`Tape::reach`] on any lane type: each lane's value equals the `f32` one bit for bit, its
    /// reach is the `f32` one or up to `2⁻¹⁰` shorter (SIMD lanes take reciprocals from below).
    #[inline(always)]
    pub fn reach_lanes<L: TapeLane>(&self, p: V3<L>, ray: &Ray<L>) -> (L, L) {
        L::reach_tape(self, p.x, p.y, p.z, ray)
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for super::f32x4 {}
    impl Sealed for super::f32x8 {}
    impl Sealed for super::f32x16 {}
    impl Sealed for super::f32x8x2 {}
}

/// The lane types a [`Tape`] runs on: `f32`, [`f32x4`], and [`f32x16`] (through its tree of
/// [`f32x8x2`] halves).
pub trait TapeLane: Lane + sealed::Sealed {
    /// The lane type that long inline formulas (finite repetition) run on: the type itself, except
    /// that the halves of [`f32x8x2`] are joined into one [`f32x16`] (fewer instructions, and no
    /// closure call crosses between).
    type Wide: TapeLane;
    /// Run the tape's closure tree for this lane type.
    fn eval_tape(t: &Tape, x: Self, y: Self, z: Self) -> Self;
    /// Run the tape's value and reach tree for this lane type.
    fn reach_tape(t: &Tape, x: Self, y: Self, z: Self, ray: &Ray<Self>) -> (Self, Self);
    fn to_wide(self) -> Self::Wide;
    fn from_wide(w: Self::Wide) -> Self;
}

/// A [`TapeLane`] impl: the lane type `$t`, the type its long formulas run on, and the closure tree
/// of the [`Tape`] it evaluates (converting where those types differ; `into` is the identity
/// elsewhere).
macro_rules! tape_lane {
    ($t:ty, wide $w:ty, tree $f:ident, reach $r:ident) => {
        impl TapeLane for $t {
            type Wide = $w;
            #[inline(always)]
            fn eval_tape(t: &Tape, x: $t, y: $t, z: $t) -> $t {
                (t.$f)(x.into(), y.into(), z.into()).into()
            }
            #[inline(always)]
            fn reach_tape(t: &Tape, x: $t, y: $t, z: $t, ray: &Ray<$t>) -> ($t, $t) {
                let (v, r) = (t.$r)(x.into(), y.into(), z.into(), &ray.map(Into::into));
                (v.into(), r.into())
            }
            #[inline(always)]
            fn to_wide(self) -> $w {
                self.into()
            }
            #[inline(always)]
            fn from_wide(w: $w) -> $t {
                w.into()
            }
        }
    };
}

tape_lane!(f32, wide f32, tree f, reach r);
tape_lane!(f32x4, wide f32x4, tree f4, reach r4);
tape_lane!(f32x8, wide f32x8, tree f8, reach r8);
// Sixteen lanes cross the closure tree as two halves (see [`crate::wide16`] for why).
tape_lane!(f32x16, wide f32x16, tree f16, reach r16);
tape_lane!(f32x8x2, wide f32x16, tree f16, reach r16);

/// The lane types a [`Tape`] has gradient trees for: `f32`, [`f32x4`] and [`f32x8`]. (On sixteen
/// lanes a value with its gradient would be eight vectors, more than the registers hold: take
/// two halves.)
pub trait GradLane: TapeLane {
    /// Run the tape's gradient tree for this lane type.
    fn grad_tape(t: &Tape, x: Self, y: Self, z: Self) -> Dual<Self>;
}

macro_rules! grad_lane {
    ($t:ty, tree $d:ident) => {
        impl GradLane for $t {
            #[inline(always)]
            fn grad_tape(t: &Tape, x: $t, y: $t, z: $t) -> Dual<$t> {
                (t.$d)(x, y, z)
            }
        }
    };
}

grad_lane!(f32, tree d);
grad_lane!(f32x4, tree d4);
grad_lane!(f32x8, tree d8);

/// A finite grid of copies of one child.
struct Repeat {
    spacing: Vec3,
    /// Copies per axis.
    count: [i32; 3],
    /// Centre of copy `k` along axis `i` is `(k - mid[i]) * spacing[i]`.
    mid: Vec3,
    child: Tape,
    /// The child's (finite) box in its own frame, and as centre and half-extent.
    child_box: Aabb32,
    box_centre: Vec3,
    box_half: Vec3,
    /// The child's distance is never below its box's signed distance
    /// ([`distance_above_bounds`]): a copy's value is the child's, without the box's maximum.
    child_tight: bool,
    /// Per axis, how many cells beyond its own a copy's box reaches (0 when copies fit their cells).
    reach: [i32; 3],
}

/// Most neighbouring cells a copy of a repetition may overlap, per axis.
pub const MAX_REPEAT_OVERLAP: i32 = 8;

/// The map from the evaluation point to the current node's frame, not yet applied.
#[derive(Clone, Copy)]
struct Pending {
    m: DMat3,
    t: DVec3,
    /// Distance scale accumulated from scale nodes.
    scale: f64,
    /// Is `m` the identity (translation only)?
    pure_translation: bool,
}

impl Pending {
    const IDENTITY: Pending = Pending {
        m: DMat3::IDENTITY,
        t: DVec3::ZERO,
        scale: 1.0,
        pure_translation: true,
    };
}

/// Compile `shape` for evaluation at points relative to `origin` (world = point + origin).
pub fn compile(shape: &Shape, origin: DVec3) -> Result<Tape, ShapeError> {
    let p = Pending {
        t: origin,
        ..Pending::IDENTITY
    };
    node(shape, p, 0, false)
}

/// A leaf formula at the origin of its own frame, for any lane type.
trait Formula: Clone + Send + Sync + 'static {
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
        struct $name { $($f: $t),* }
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
enum Basic {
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
enum Map {
    Identity,
    Translate(Vec3),
    Affine(glam::Mat3, Vec3),
}

/// A leaf as data: its formula, the map into its frame and the distance scale, evaluated with
/// exactly the operations of its closure from [`leaf_lanes`] (so the values agree bit for bit).
/// An operator whose operands include leaves evaluates them in a loop over this enum, with no
/// closure call per leaf, the point staying in registers.
struct Inline {
    formula: Basic,
    map: Map,
    /// Distance scale, `None` for 1.
    scale: Option<f32>,
    /// The polarity its reach is for (see [`leaf_reach`]).
    neg: bool,
}

impl Inline {
    fn new(formula: Basic, p: &Pending, neg: bool) -> Inline {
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
    fn reach<L: TapeLane>(&self, x: L, y: L, z: L, ray: &Ray<L>) -> (L, L) {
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
    fn local<L: TapeLane>(&self, x: L, y: L, z: L) -> V3<L> {
        let p = V3::new(x, y, z);
        match self.map {
            Map::Identity => p,
            Map::Translate(t) => p + V3::splat(t),
            Map::Affine(m, t) => M3::splat(m) * p + V3::splat(t),
        }
    }

    #[inline(always)]
    fn at<L: TapeLane>(&self, x: L, y: L, z: L) -> L {
        let d = on_basic!(&self.formula, f => f.at(self.local(x, y, z)));
        match self.scale {
            None => d,
            Some(s) => d * L::splat(s),
        }
    }

    /// The value (exactly [`Inline::at`]) with its gradient, as [`leaf_grad`]'s closure.
    #[inline(always)]
    fn grad<L: GradLane>(&self, x: L, y: L, z: L) -> Dual<L> {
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
fn back<L: Lane>(m: glam::Mat3, d: Dual<L>) -> Dual<L> {
    let row = |c: Vec3| V3::splat(c).dot(d.g);
    Dual {
        v: d.v,
        g: V3::new(row(m.x_axis), row(m.y_axis), row(m.z_axis)),
    }
}

/// `d` times the distance scale `s` (the value as the value trees scale it).
#[inline(always)]
fn scaled<L: Lane>(d: Dual<L>, s: f32) -> Dual<L> {
    let s = L::splat(s);
    Dual {
        v: d.v * s,
        g: d.g * s,
    }
}

/// An operator's operand: its closure for one kind of tree (values [`Sdf`], reaches [`Reach`]
/// or gradients [`Grad`]), and the leaf itself when it is one (evaluated inline).
struct Operand<F> {
    f: F,
    leaf: Option<Arc<Inline>>,
}

/// The operands `cs` with their closures for one kind of tree and lane type (`f` picks it).
fn operands<F>(cs: &[Tape], f: impl Fn(&Tape) -> F) -> Vec<Operand<F>> {
    cs.iter()
        .map(|c| Operand {
            f: f(c),
            leaf: c.inline.clone(),
        })
        .collect()
}

impl<L: GradLane> Operand<Grad<L>> {
    #[inline(always)]
    fn at(&self, x: L, y: L, z: L) -> Dual<L> {
        match &self.leaf {
            Some(l) => l.grad(x, y, z),
            None => (self.f)(x, y, z),
        }
    }
}

/// The operands' values with their gradients at one point, joined in order by `join` (leaves
/// evaluated inline), as [`fold`].
#[inline(always)]
fn fold_grad<L: GradLane>(
    cs: &[Operand<Grad<L>>],
    x: L,
    y: L,
    z: L,
    join: impl Fn(Dual<L>, Dual<L>) -> Dual<L>,
) -> Dual<L> {
    let mut acc = cs[0].at(x, y, z);
    for c in &cs[1..] {
        acc = join(acc, c.at(x, y, z));
    }
    acc
}

impl<L: TapeLane> Operand<Reach<L>> {
    #[inline(always)]
    fn at(&self, x: L, y: L, z: L, ray: &Ray<L>) -> (L, L) {
        match &self.leaf {
            Some(l) => l.reach(x, y, z, ray),
            None => (self.f)(x, y, z, ray),
        }
    }
}

impl<L: TapeLane> Operand<Sdf<L>> {
    #[inline(always)]
    fn at(&self, x: L, y: L, z: L) -> L {
        match &self.leaf {
            Some(l) => l.at(x, y, z),
            None => (self.f)(x, y, z),
        }
    }
}

/// The pending map's distance scale and translation, as they are and splatted to lanes, and its
/// linear part splatted.
fn map_lanes<L: TapeLane>(p: &Pending) -> (f32, Vec3, L, V3<L>, M3<L>) {
    let (s, t) = (p.scale as f32, p.t.as_vec3());
    (s, t, L::splat(s), V3::splat(t), M3::splat(p.m.as_mat3()))
}

/// Wrap a leaf formula with its transform and distance scale, specialised per case, for one lane type.
fn leaf_lanes<L: TapeLane, F: Formula>(f: F, p: &Pending) -> Sdf<L> {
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
fn leaf_grad<L: GradLane, F: Formula>(f: F, p: &Pending) -> Grad<L> {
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
fn leaf_reach<L: TapeLane, F: Formula>(f: F, p: &Pending, neg: bool) -> Reach<L> {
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
fn leaf<F: Formula>(f: F, p: &Pending, neg: bool) -> Tape {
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
fn basic(b: Basic, p: &Pending, neg: bool) -> Tape {
    Tape {
        inline: Some(Arc::new(Inline::new(b.clone(), p, neg))),
        ..on_basic!(b, f => leaf(f, p, neg))
    }
}

/// Apply the pending map to the point before `f` (for operators that need the local point).
fn pre<F: Formula>(f: F, p: &Pending, neg: bool) -> Tape {
    leaf(f, &Pending { scale: 1.0, ..*p }, neg)
}

/// The formula of a primitive node without children (one an operator evaluates inline), or
/// `None` for any other node: the one list of what compiles to a [`basic`] leaf.
fn basic_formula(s: &Shape) -> Option<Basic> {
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
        | Node::Material(..) => return None,
    })
}

/// The value of `s` at `q` in its own frame if it is a primitive (a leaf without children, or a
/// plane): the formula its tape evaluates, on one `f32` point.
pub(crate) fn primitive_at(s: &Shape, q: Vec3) -> Option<f32> {
    if let Some(b) = basic_formula(s) {
        let q = V3::new(q.x, q.y, q.z);
        return Some(on_basic!(&b, f => f.at(q)));
    }
    match s.node() {
        Node::Plane { normal, offset } => {
            Some((normal.as_dvec3().dot(q.as_dvec3()) - offset) as f32)
        }
        _ => None,
    }
}

/// Operands of a chain of the same binary operator, flattened (`(a - b) - c` → `a`, `[b, c]`).
fn subtract_chain(s: &Shape) -> (Shape, Vec<Shape>) {
    let mut cut = Vec::new();
    let mut cur = s.clone();
    while let Node::Subtract(a, b) = cur.node() {
        cut.push(b.clone());
        let next = a.clone();
        cur = next;
    }
    (cur, cut)
}

fn intersect_chain(s: &Shape, out: &mut Vec<Shape>) {
    match s.node() {
        Node::Intersect(a, b) => {
            intersect_chain(a, out);
            intersect_chain(b, out);
        }
        _ => out.push(s.clone()),
    }
}

/// A half-space with the whole map folded in: `nn · q - h`, times `sc`.
fn plane_lanes<L: TapeLane>(nn: Vec3, h: f32, sc: f32) -> Sdf<L> {
    let scl = L::splat(sc);
    if sc == 1.0 {
        Arc::new(move |x, y, z| prim::plane(V3::new(x, y, z), nn, h))
    } else {
        Arc::new(move |x, y, z| prim::plane(V3::new(x, y, z), nn, h) * scl)
    }
}

/// [`plane_lanes`] with its gradient, `sc·nn` everywhere.
fn plane_grad<L: TapeLane>(nn: Vec3, h: f32, sc: f32) -> Grad<L> {
    let value = plane_lanes::<L>(nn, h, sc);
    let g = V3::splat(nn * sc);
    Arc::new(move |x, y, z| Dual {
        v: value(x, y, z),
        g,
    })
}

/// [`plane_lanes`] with its reach for polarity `neg`: the plane's value changes at `sc·|n·u|`
/// along the ray, so a ray is certified up to where it could meet the plane.
fn plane_reach<L: TapeLane>(nn: Vec3, h: f32, sc: f32, neg: bool) -> Reach<L> {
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

/// The operators over children, each defined once for every lane type in [`Op::build`].
enum Op {
    /// Union of all operands.
    Min,
    /// Intersection of all operands.
    Max,
    /// The first operand minus the union of the others.
    Subtract,
    SmoothMin(f32),
    SmoothMax(f32),
    SmoothSubtract(f32),
}

impl Op {
    /// The operator's value tree over the children's (`cs`), skipping an operand where its guard
    /// (`guards[i]` for `cs[i]`, see [`crate::guard`]) shows it cannot change the value.
    fn build<L: TapeLane>(
        &self,
        mut cs: Vec<Operand<Sdf<L>>>,
        guards: &[Option<Guard>],
        shift: Option<Vec3>,
    ) -> Sdf<L> {
        debug_assert!(shift.is_none() || cs.iter().all(|c| c.leaf.is_some()));
        debug_assert_eq!(cs.len(), guards.len());
        if guards.iter().skip(1).any(Option::is_some) {
            return self.build_guarded(cs, guards.to_vec(), shift);
        }
        match *self {
            Op::Min => min_all(cs, shift),
            Op::Max => max_all(cs, shift),
            Op::Subtract => {
                let b = cs.split_off(1);
                let a = cs.pop().expect("a base");
                if a.leaf.is_none() && b.iter().all(|c| c.leaf.is_none()) {
                    let (a, b) = (a.f, min_all(b, None));
                    return Arc::new(move |x, y, z| a(x, y, z).max(-b(x, y, z)));
                }
                // Leaves inline, the cut in `min_all`'s order, in one closure.
                let sh = Shift::new(shift);
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    a.at(x, y, z).max(-fold(&b, x, y, z, L::min))
                })
            }
            Op::SmoothMin(r) => {
                let [a, b] = two(cs);
                let sh = Shift::new(shift);
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    prim::smooth_min(a.at(x, y, z), b.at(x, y, z), r)
                })
            }
            Op::SmoothMax(r) => {
                let [a, b] = two(cs);
                let sh = Shift::new(shift);
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    prim::smooth_max(a.at(x, y, z), b.at(x, y, z), r)
                })
            }
            Op::SmoothSubtract(r) => {
                let [a, b] = two(cs);
                let sh = Shift::new(shift);
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    prim::smooth_max(a.at(x, y, z), -b.at(x, y, z), r)
                })
            }
        }
    }

    /// [`Op::build`] where some operand after the first has a guard: the operands in order, each
    /// guarded one evaluated only where its guard does not already show the value (at the point
    /// as the operator receives it, before any `shift`).
    fn build_guarded<L: TapeLane>(
        &self,
        mut cs: Vec<Operand<Sdf<L>>>,
        guards: Vec<Option<Guard>>,
        shift: Option<Vec3>,
    ) -> Sdf<L> {
        let sh = Shift::new(shift);
        match *self {
            Op::Min => Arc::new(move |x, y, z| {
                let (sx, sy, sz) = sh.apply(x, y, z);
                let mut acc = cs[0].at(sx, sy, sz);
                for (c, g) in cs[1..].iter().zip(&guards[1..]) {
                    if !g.is_some_and(|g| g.above(x, y, z, acc)) {
                        acc = acc.min(c.at(sx, sy, sz));
                    }
                }
                acc
            }),
            Op::Subtract => {
                let cut = cs.split_off(1);
                let a = cs.pop().expect("a base");
                Arc::new(move |x, y, z| {
                    let (sx, sy, sz) = sh.apply(x, y, z);
                    let a = a.at(sx, sy, sz);
                    // (`min_all`'s order: the cut's union, then its negation against the base.)
                    let mut u = L::splat(f32::INFINITY);
                    for (c, g) in cut.iter().zip(&guards[1..]) {
                        if !g.is_some_and(|g| g.above(x, y, z, -a)) {
                            u = u.min(c.at(sx, sy, sz));
                        }
                    }
                    a.max(-u)
                })
            }
            Op::SmoothMin(r) => {
                let [a, b] = two(cs);
                let g = guards[1].expect("a guard");
                Arc::new(move |x, y, z| {
                    let (sx, sy, sz) = sh.apply(x, y, z);
                    let a = a.at(sx, sy, sz);
                    if g.above(x, y, z, a + L::splat(r)) {
                        return a;
                    }
                    prim::smooth_min(a, b.at(sx, sy, sz), r)
                })
            }
            Op::SmoothSubtract(r) => {
                let [a, b] = two(cs);
                let g = guards[1].expect("a guard");
                Arc::new(move |x, y, z| {
                    let (sx, sy, sz) = sh.apply(x, y, z);
                    let a = a.at(sx, sy, sz);
                    if g.above(x, y, z, L::splat(r) - a) {
                        return a;
                    }
                    prim::smooth_max(a, -b.at(sx, sy, sz), r)
                })
            }
            // Intersections take no guards (a box bounds an operand from below, not above).
            Op::Max | Op::SmoothMax(_) => unreachable!("intersections have no guards"),
        }
    }

    /// The operator's value (exactly [`Op::build`]'s) with its gradient, over the children's
    /// (`cs`): the same operations on [`Dual`] lanes, in the same order.
    fn build_grad<L: GradLane>(
        &self,
        mut cs: Vec<Operand<Grad<L>>>,
        shift: Option<Vec3>,
    ) -> Grad<L> {
        let sh = Shift::new(shift);
        match *self {
            Op::Min => Arc::new(move |x, y, z| {
                let (x, y, z) = sh.apply(x, y, z);
                fold_grad(&cs, x, y, z, Lane::min)
            }),
            Op::Max => Arc::new(move |x, y, z| {
                let (x, y, z) = sh.apply(x, y, z);
                fold_grad(&cs, x, y, z, Lane::max)
            }),
            Op::Subtract => {
                let b = cs.split_off(1);
                let a = cs.pop().expect("a base");
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    a.at(x, y, z).max(-fold_grad(&b, x, y, z, Lane::min))
                })
            }
            Op::SmoothMin(r) => {
                let [a, b] = two(cs);
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    prim::smooth_min(a.at(x, y, z), b.at(x, y, z), r)
                })
            }
            Op::SmoothMax(r) => {
                let [a, b] = two(cs);
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    prim::smooth_max(a.at(x, y, z), b.at(x, y, z), r)
                })
            }
            Op::SmoothSubtract(r) => {
                let [a, b] = two(cs);
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    prim::smooth_max(a.at(x, y, z), -b.at(x, y, z), r)
                })
            }
        }
    }

    /// The value and reach of the operator over the children's (`cs`, compiled with the
    /// polarities the operator gives them), for polarity `neg`; `value` is the operator's value
    /// tree, which the smooth operators certify with its ball.
    fn build_reach<L: TapeLane>(
        &self,
        mut cs: Vec<Operand<Reach<L>>>,
        value: Sdf<L>,
        neg: bool,
        shift: Option<Vec3>,
    ) -> Reach<L> {
        match *self {
            Op::Min => fold_reach(cs, false, neg, shift),
            Op::Max => fold_reach(cs, true, neg, shift),
            Op::Subtract => {
                // a − (b ∪ c …) = max(a, −(b ∪ c …)): the cut has the other polarity (its union
                // takes its least reach where `neg` is, as `fold_reach` does).
                let cut = cs.split_off(1);
                let a = cs.pop().expect("a base");
                let join = move |(va, ra): (L, L), (vb, rb): (L, L)| {
                    let r = if neg { ra.min(rb) } else { ra.max(rb) };
                    (va.max(-vb), r)
                };
                if a.leaf.is_none() && cut.iter().all(|c| c.leaf.is_none()) {
                    let (a, b) = (a.f, fold_reach(cut, false, !neg, None));
                    return Arc::new(move |x, y, z, ray: &Ray<L>| {
                        join(a(x, y, z, ray), b(x, y, z, ray))
                    });
                }
                let sh = Shift::new(shift);
                Arc::new(move |x, y, z, ray: &Ray<L>| {
                    let (x, y, z) = sh.apply(x, y, z);
                    let (mut vb, mut rb) = cut[0].at(x, y, z, ray);
                    for c in &cut[1..] {
                        let (v, r) = c.at(x, y, z, ray);
                        vb = vb.min(v);
                        rb = if neg { rb.min(r) } else { rb.max(r) };
                    }
                    join(a.at(x, y, z, ray), (vb, rb))
                })
            }
            Op::SmoothMin(_) | Op::SmoothMax(_) | Op::SmoothSubtract(_) => {
                Arc::new(move |x, y, z, ray: &Ray<L>| {
                    let v = value(x, y, z);
                    (v, reach::ball(v, neg, ray))
                })
            }
        }
    }

    /// The operator over `cs`, for every lane type, its reach for polarity `neg`; with a `shift`,
    /// at the point moved by it (see [`Shift`]).
    fn apply(
        &self,
        cs: Vec<Tape>,
        guards: &[Option<Guard>],
        neg: bool,
        shift: Option<Vec3>,
    ) -> Tape {
        let f = self.build(operands(&cs, |c| c.f.clone()), guards, shift);
        let f4 = self.build(operands(&cs, |c| c.f4.clone()), guards, shift);
        let f8 = self.build(operands(&cs, |c| c.f8.clone()), guards, shift);
        let f16 = self.build(operands(&cs, |c| c.f16.clone()), guards, shift);
        Tape {
            r: self.build_reach(operands(&cs, |c| c.r.clone()), f.clone(), neg, shift),
            r4: self.build_reach(operands(&cs, |c| c.r4.clone()), f4.clone(), neg, shift),
            r8: self.build_reach(operands(&cs, |c| c.r8.clone()), f8.clone(), neg, shift),
            r16: self.build_reach(operands(&cs, |c| c.r16.clone()), f16.clone(), neg, shift),
            f,
            f4,
            f8,
            f16,
            d: self.build_grad(operands(&cs, |c| c.d.clone()), shift),
            d4: self.build_grad(operands(&cs, |c| c.d4.clone()), shift),
            d8: self.build_grad(operands(&cs, |c| c.d8.clone()), shift),
            inline: None,
        }
    }
}

/// Values and reaches of a union (`max` false) or an intersection (`max` true) of `cs`, for
/// polarity `neg`: the whole is certified as far as its least child's reach for a union (or a
/// negated intersection), its greatest otherwise. Values combine in [`min_all`]'s and
/// [`max_all`]'s order, so they equal them bit for bit.
fn fold_reach<L: TapeLane>(
    cs: Vec<Operand<Reach<L>>>,
    max: bool,
    neg: bool,
    shift: Option<Vec3>,
) -> Reach<L> {
    match (max, max == neg) {
        (false, true) => fold_reach_as::<L, false, true>(cs, shift),
        (false, false) => fold_reach_as::<L, false, false>(cs, shift),
        (true, true) => fold_reach_as::<L, true, true>(cs, shift),
        (true, false) => fold_reach_as::<L, true, false>(cs, shift),
    }
}

fn fold_reach_as<L: TapeLane, const MAX: bool, const LEAST: bool>(
    cs: Vec<Operand<Reach<L>>>,
    shift: Option<Vec3>,
) -> Reach<L> {
    #[inline(always)]
    fn join<L: Lane, const MAX: bool, const LEAST: bool>(
        (va, ra): (L, L),
        (vb, rb): (L, L),
    ) -> (L, L) {
        let v = if MAX { va.max(vb) } else { va.min(vb) };
        let r = if LEAST { ra.min(rb) } else { ra.max(rb) };
        (v, r)
    }
    let j = join::<L, MAX, LEAST>;
    if cs.iter().any(|c| c.leaf.is_some()) {
        // Leaves inline, in the same order.
        let sh = Shift::new(shift);
        return Arc::new(move |x, y, z, ray: &Ray<L>| {
            let (x, y, z) = sh.apply(x, y, z);
            let mut acc = cs[0].at(x, y, z, ray);
            for c in &cs[1..] {
                acc = j(acc, c.at(x, y, z, ray));
            }
            acc
        });
    }
    let cs: Vec<Reach<L>> = cs.into_iter().map(|c| c.f).collect();
    match cs.len() {
        1 => cs[0].clone(),
        2 => {
            let (a, b) = (cs[0].clone(), cs[1].clone());
            Arc::new(move |x, y, z, ray: &Ray<L>| j(a(x, y, z, ray), b(x, y, z, ray)))
        }
        3 => {
            let (a, b, c) = (cs[0].clone(), cs[1].clone(), cs[2].clone());
            Arc::new(move |x, y, z, ray: &Ray<L>| {
                j(j(a(x, y, z, ray), b(x, y, z, ray)), c(x, y, z, ray))
            })
        }
        _ => Arc::new(move |x, y, z, ray: &Ray<L>| {
            let v0 = L::splat(if MAX {
                f32::NEG_INFINITY
            } else {
                f32::INFINITY
            });
            let r0 = L::splat(if LEAST { f32::INFINITY } else { 0.0 });
            cs.iter().fold((v0, r0), |acc, c| j(acc, c(x, y, z, ray)))
        }),
    }
}

/// The operands of a binary operator.
fn two<T>(cs: Vec<T>) -> [T; 2] {
    cs.try_into().ok().expect("two operands")
}

/// The operands' values at one point, joined in order by `join` (leaves evaluated inline).
#[inline(always)]
fn fold<L: TapeLane>(cs: &[Operand<Sdf<L>>], x: L, y: L, z: L, join: impl Fn(L, L) -> L) -> L {
    match cs {
        [a] => a.at(x, y, z),
        [a, b] => join(a.at(x, y, z), b.at(x, y, z)),
        [a, b, c] => join(join(a.at(x, y, z), b.at(x, y, z)), c.at(x, y, z)),
        _ => {
            let mut m = cs[0].at(x, y, z);
            for c in &cs[1..] {
                m = join(m, c.at(x, y, z));
            }
            m
        }
    }
}

/// The translation that every leaf of an operator shares, when they do (see [`node`]): the
/// operator's closure adds it to the point once for all of them. (A branch in the closure rather
/// than a closure wrapped around it: the wrapper's call cost more than the additions it saved.)
#[derive(Clone, Copy)]
struct Shift<L>(Option<V3<L>>);

impl<L: TapeLane> Shift<L> {
    fn new(shift: Option<Vec3>) -> Shift<L> {
        Shift(shift.map(V3::splat))
    }

    #[inline(always)]
    fn apply(&self, x: L, y: L, z: L) -> (L, L, L) {
        match &self.0 {
            Some(t) => (x + t.x, y + t.y, z + t.z),
            None => (x, y, z),
        }
    }
}

/// The union of `cs`, folded in order; operands that are leaves are evaluated inline (at the point
/// moved by `shift`, see [`Shift`]).
fn min_all<L: TapeLane>(cs: Vec<Operand<Sdf<L>>>, shift: Option<Vec3>) -> Sdf<L> {
    if cs.iter().any(|c| c.leaf.is_some()) {
        let sh = Shift::new(shift);
        return Arc::new(move |x, y, z| {
            let (x, y, z) = sh.apply(x, y, z);
            fold(&cs, x, y, z, L::min)
        });
    }
    let cs: Vec<Sdf<L>> = cs.into_iter().map(|c| c.f).collect();
    match cs.len() {
        1 => cs[0].clone(),
        2 => {
            let (a, b) = (cs[0].clone(), cs[1].clone());
            Arc::new(move |x, y, z| a(x, y, z).min(b(x, y, z)))
        }
        3 => {
            let (a, b, c) = (cs[0].clone(), cs[1].clone(), cs[2].clone());
            Arc::new(move |x, y, z| a(x, y, z).min(b(x, y, z)).min(c(x, y, z)))
        }
        _ => Arc::new(move |x, y, z| {
            cs.iter()
                .fold(L::splat(f32::INFINITY), |m, c| m.min(c(x, y, z)))
        }),
    }
}

/// The intersection of `cs`, as [`min_all`].
fn max_all<L: TapeLane>(cs: Vec<Operand<Sdf<L>>>, shift: Option<Vec3>) -> Sdf<L> {
    if cs.iter().any(|c| c.leaf.is_some()) {
        let sh = Shift::new(shift);
        return Arc::new(move |x, y, z| {
            let (x, y, z) = sh.apply(x, y, z);
            fold(&cs, x, y, z, L::max)
        });
    }
    let cs: Vec<Sdf<L>> = cs.into_iter().map(|c| c.f).collect();
    match cs.len() {
        1 => cs[0].clone(),
        2 => {
            let (a, b) = (cs[0].clone(), cs[1].clone());
            Arc::new(move |x, y, z| a(x, y, z).max(b(x, y, z)))
        }
        _ => Arc::new(move |x, y, z| {
            cs.iter()
                .fold(L::splat(f32::NEG_INFINITY), |m, c| m.max(c(x, y, z)))
        }),
    }
}

/// Compile `s` under the pending map `p`, its reach for polarity `neg` (`true` under an odd number
/// of subtractions: the reach of `−f`).
fn node(s: &Shape, p: Pending, depth: usize, neg: bool) -> Result<Tape, ShapeError> {
    if depth > MAX_DEPTH {
        return Err(ShapeError(format!(
            "shape is nested too deeply (more than {MAX_DEPTH} levels of operators)"
        )));
    }
    let d = depth + 1;
    let k = |k: f32| (k as f64 * p.scale) as f32;
    // An operator whose operands are all primitives under a translation (an object placed in
    // the world, seen from the camera) compiles them untranslated and adds the translation once,
    // bit for bit as each leaf would have (the seed demo's shape: one addition instead of four).
    let shared = |cs: &[&Shape]| {
        if p.pure_translation && p.t != DVec3::ZERO && cs.iter().all(|c| basic_formula(c).is_some())
        {
            let untranslated = Pending {
                t: DVec3::ZERO,
                ..p
            };
            (untranslated, Some(p.t.as_vec3()))
        } else {
            (p, None)
        }
    };
    let all = |cs: &[Shape]| -> Result<(Vec<Tape>, Option<Vec3>), ShapeError> {
        let (p, shift) = shared(&cs.iter().collect::<Vec<_>>());
        let tapes = cs
            .iter()
            .map(|c| node(c, p, d, neg))
            .collect::<Result<_, _>>()?;
        Ok((tapes, shift))
    };
    // The operands' guards (see [`crate::guard`]), at the points this node's closure receives.
    let guards = |cs: &[&Shape]| -> Vec<Option<Guard>> {
        cs.iter()
            .map(|c| Guard::new(c, p.m, p.t, p.scale))
            .collect()
    };
    if let Some(b) = basic_formula(s) {
        return Ok(basic(b, &p, neg));
    }
    Ok(match s.node() {
        Node::Plane { normal, offset } => {
            // n·(m q + t) − h = (mᵀn)·q + (n·t − h): fold the whole map into the plane, in f64.
            let n = normal.as_dvec3();
            let nq = p.m.transpose() * n;
            let len = nq.length();
            let nn = (nq / len).as_vec3();
            let h = ((*offset - n.dot(p.t)) / len) as f32;
            let sc = (p.scale * len) as f32;
            Tape {
                f: plane_lanes(nn, h, sc),
                f4: plane_lanes(nn, h, sc),
                f8: plane_lanes(nn, h, sc),
                f16: plane_lanes(nn, h, sc),
                r: plane_reach(nn, h, sc, neg),
                r4: plane_reach(nn, h, sc, neg),
                r8: plane_reach(nn, h, sc, neg),
                r16: plane_reach(nn, h, sc, neg),
                d: plane_grad(nn, h, sc),
                d4: plane_grad(nn, h, sc),
                d8: plane_grad(nn, h, sc),
                inline: None,
            }
        }
        Node::Union(cs) => {
            let gs = guards(&cs.iter().collect::<Vec<_>>());
            let (cs, shift) = all(cs)?;
            Op::Min.apply(cs, &gs, neg, shift)
        }
        Node::Intersect(..) => {
            let mut parts = Vec::new();
            intersect_chain(s, &mut parts);
            let (cs, shift) = all(&parts)?;
            Op::Max.apply(cs, &vec![None; parts.len()], neg, shift)
        }
        Node::Subtract(..) => {
            let (base, cut) = subtract_chain(s);
            // `a − (b ∪ c)` is `a − b − c`: a union's operands join the cut, so leaves among
            // them are evaluated inline by the difference.
            let mut parts = vec![&base];
            for c in &cut {
                match c.node() {
                    Node::Union(us) => parts.extend(us),
                    _ => parts.push(c),
                }
            }
            let gs = guards(&parts);
            let (p, shift) = shared(&parts);
            let cs = parts
                .iter()
                .enumerate()
                .map(|(i, c)| node(c, p, d, neg != (i > 0)))
                .collect::<Result<_, _>>()?;
            Op::Subtract.apply(cs, &gs, neg, shift)
        }
        Node::SmoothUnion(a, b, r) => {
            let gs = guards(&[a, b]);
            let (cs, shift) = all(&[a.clone(), b.clone()])?;
            Op::SmoothMin(k(*r)).apply(cs, &gs, neg, shift)
        }
        Node::SmoothIntersect(a, b, r) => {
            let (cs, shift) = all(&[a.clone(), b.clone()])?;
            Op::SmoothMax(k(*r)).apply(cs, &[None, None], neg, shift)
        }
        Node::SmoothSubtract(a, b, r) => {
            let gs = guards(&[a, b]);
            let (cs, shift) = all(&[a.clone(), b.clone()])?;
            Op::SmoothSubtract(k(*r)).apply(cs, &gs, neg, shift)
        }
        Node::Translate(o, c) => node(c, Pending { t: p.t - *o, ..p }, depth, neg)?,
        Node::Rotate(q, c) => {
            let inv = DMat3::from_quat(q.inverse());
            let next = Pending {
                m: inv * p.m,
                t: inv * p.t,
                pure_translation: false,
                ..p
            };
            node(c, next, depth, neg)?
        }
        Node::Scale(f, c) => {
            let f = *f as f64;
            let next = Pending {
                m: p.m / f,
                t: p.t / f,
                scale: p.scale * f,
                pure_translation: false,
            };
            node(c, next, depth, neg)?
        }
        Node::ScaleXyz(f, c) => {
            let f = f.as_dvec3();
            let inv = DMat3::from_diagonal(1.0 / f);
            let next = Pending {
                m: inv * p.m,
                t: inv * p.t,
                scale: p.scale * f.min_element(),
                pure_translation: false,
            };
            node(c, next, depth, neg)?
        }
        Node::Mirror(axes, c) => {
            let child = node(
                c,
                Pending {
                    scale: p.scale,
                    ..Pending::IDENTITY
                },
                d,
                false,
            )?;
            pre(Mirror { axes: *axes, child }, &p, neg)
        }
        Node::Repeat {
            spacing,
            count,
            child,
        } => {
            let cb = shape_bounds(child);
            if !cb.is_finite() {
                return Err(ShapeError(
                    "cannot repeat an infinite shape (a plane or infinite cylinder)".into(),
                ));
            }
            let reach: [i32; 3] = std::array::from_fn(|i| {
                let half = cb.lo[i].abs().max(cb.hi[i].abs());
                let cells = (half / spacing[i] as f64 - 0.5).max(0.0).ceil() as i32;
                if count[i] > 1 {
                    cells
                } else {
                    0
                }
            });
            if reach.iter().any(|&r| r > MAX_REPEAT_OVERLAP) {
                return Err(ShapeError(format!(
                    "repeat spacing {spacing} is too small for the shape: copies would overlap more than {MAX_REPEAT_OVERLAP} neighbours"
                )));
            }
            let child_box = cb.relative_to(DVec3::ZERO);
            let rep = Repeat {
                spacing: *spacing,
                count: count.map(|n| n as i32),
                mid: Vec3::from_array(count.map(|n| (n as f32 - 1.0) * 0.5)),
                child: node(child, Pending::IDENTITY, d, false)?,
                child_box,
                box_centre: (child_box.lo + child_box.hi) * 0.5,
                box_half: (child_box.hi - child_box.lo) * 0.5,
                child_tight: distance_above_bounds(child),
                reach,
            };
            leaf(Repeated { rep: Arc::new(rep) }, &p, neg)
        }
        Node::Material(_, c) => node(c, p, depth, neg)?,
        _ => unreachable!("primitives are compiled by `basic_formula` above"),
    })
}

impl Repeat {
    /// A bound for the union of all copies: the own cell's copy exactly (`max(child, signed box
    /// distance)`), and so is every other copy whose box contains the point (overlapping copies);
    /// the remaining copies within reach are bounded by the distance to their boxes, and copies beyond
    /// by the distance to their slabs. That is never more than the true distance, is exact wherever the
    /// nearest copy's box contains the point (where rays hit), and costs one child evaluation when the
    /// copies fit their cells.
    ///
    /// Written once over the lane type: each lane has its own cell, the child is evaluated on all
    /// lanes at once, and a neighbour that must be evaluated exactly in some lane is evaluated for
    /// all of them and kept where it applies (so every lane equals the `f32` result bit for bit).
    fn eval<L: TapeLane>(&self, p: V3<L>) -> L {
        self.eval_with(p, |q| L::eval_tape(&self.child, q.x, q.y, q.z))
    }

    /// [`Repeat::eval`] with its gradient: the same operations on [`Dual`] lanes, the child's
    /// gradient from its own tree (the point relative to a copy is the point less a constant,
    /// so the child's gradient there is the gradient by the point).
    fn grad<L: GradLane>(&self, p: V3<L>) -> Dual<L> {
        self.eval_with(Dual::point(p), |q| {
            self.child.gradient_lanes(V3::new(q.x.v, q.y.v, q.z.v))
        })
    }

    /// [`Repeat::eval`] on any lane type, the child evaluated by `child`.
    #[inline(always)]
    fn eval_with<L: Lane>(&self, p: V3<L>, child: impl Fn(V3<L>) -> L) -> L {
        let k = L::splat;
        let pa = [p.x, p.y, p.z];
        let inf = k(f32::INFINITY);
        // The own cell per axis, as a float index in 0..count (the nearest copy's centre).
        let own: [L; 3] = by_axis(|i| {
            let c = (pa[i] / k(self.spacing[i]) + k(self.mid[i]) + k(0.5)).floor();
            c.clamp(0.0, (self.count[i] - 1) as f32)
        });
        // Point relative to the copy at `own + o` along axis `i`.
        let rel =
            |i: usize, o: i32| pa[i] - (own[i] + k(o as f32) - k(self.mid[i])) * k(self.spacing[i]);
        let value = |o: [i32; 3]| {
            let q = V3::new(rel(0, o[0]), rel(1, o[1]), rel(2, o[2]));
            let c = child(q);
            if self.child_tight {
                return c;
            }
            c.max(prim::cuboid(q - V3::splat(self.box_centre), self.box_half))
        };
        // Distance along axis `i` to the box of the copy at `own + o`, infinite if there is none.
        let gap = |i: usize, o: i32| {
            let x = rel(i, o);
            let cell = own[i] + k(o as f32);
            let real = cell.cmp_ge(k(0.0)) & cell.cmp_le(k((self.count[i] - 1) as f32));
            let g = (k(self.child_box.lo[i]) - x)
                .max(x - k(self.child_box.hi[i]))
                .max(k(0.0));
            L::select(real, g, inf)
        };
        // Per axis, the gaps to the boxes of the own copy's neighbours and its own, and the least
        // of them, squared: where copies fit their cells along that axis, no copy's box is nearer
        // along it (those farther on are farther still, as the point is in the own copy's cell or
        // past the last one), so that much of any copy's squared distance is known without
        // looking at it. (Where copies reach into other cells, a farther copy's box may be
        // nearer: nothing is known.)
        let near: [[L; 3]; 3] = by_axis(|i| {
            let g = gap(i, 0);
            if self.count[i] > 1 {
                [gap(i, -1), g, gap(i, 1)]
            } else {
                [inf, g, inf]
            }
        });
        let least2: [L; 3] = by_axis(|i| {
            if self.reach[i] > 0 {
                return k(0.0);
            }
            let g = near[i][0].min(near[i][1]).min(near[i][2]);
            g * g
        });
        // At least the squared distance to the box of a copy whose gap along axis `i` is `g2_i`
        // (squared): that and the least gaps along the other axes, summed in axis order as the
        // distances below are (so never more than theirs).
        let floor2 = |i: usize, g2_i: L| {
            let t = |j: usize| if j == i { g2_i } else { least2[j] };
            t(0) + t(1) + t(2)
        };
        let mut best = value([0, 0, 0]);
        if self.reach == [0; 3] {
            // Copies fit their cells: every other copy's box is at least as far as the box of a
            // neighbour along some axis, along that axis, and no nearer than the nearest box
            // along the others (rows of windows seen from across a street, or from the wall
            // between two rows). Where the own copy is no farther than that in every lane, no
            // other copy can lower it (nor, on the boundary, a copy whose box holds the point:
            // its value there is not negative) and the bound is the own copy's value.
            let mut beyond2 = inf;
            for i in (0..3).filter(|&i| self.count[i] > 1) {
                let g = near[i][0].min(near[i][2]);
                beyond2 = beyond2.min(floor2(i, g * g));
            }
            if L::all(best.cmp_le(beyond2.sqrt())) {
                return best;
            }
        }
        // Copies within `w` cells of the own one per axis (w = reach + 1, or 0 along an axis with
        // a single copy, which has no neighbours).
        let w = by_axis(|i| {
            if self.count[i] > 1 {
                self.reach[i] + 1
            } else {
                0
            }
        });
        let d2_min;
        (best, d2_min) = if w.iter().all(|&w| w <= 1) {
            near_copies::<L, 3>(w, &gap, &value, best)
        } else {
            near_copies::<L, { 2 * MAX_REPEAT_OVERLAP as usize + 3 }>(w, &gap, &value, best)
        };
        let finite = |v: L| v.cmp_lt(inf);
        // (Inside a copy, `best` is not positive and no box distance can lower it.)
        let near = finite(d2_min) & best.cmp_gt(k(0.0));
        best = L::select(near, best.min(d2_min.sqrt()), best);
        // Copies beyond the window along some axis (one-copy axes have none): their boxes do not
        // reach the point. (One square root for all: it is monotone.)
        let mut far2 = inf;
        for i in (0..3).filter(|&i| self.count[i] > 1) {
            for o in [-w[i] - 1, w[i] + 1] {
                let g = gap(i, o);
                far2 = far2.min(floor2(i, g * g));
            }
        }
        best.min(far2.sqrt())
    }
}

/// `[f(0), f(1), f(2)]`, spelt out (`std::array::from_fn` over wide lanes was left as a call
/// per element: with the neighbour table's fill, about 19 % of a colonnade frame's instructions).
#[inline(always)]
fn by_axis<T>(f: impl Fn(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

/// The copies of a repetition at offsets within `w` of the own copy per axis (`N` at least
/// `2·max(w) + 1`), other than the own one: `best` lowered to the exact value of each whose box
/// contains the point, and the least squared distance to the boxes of the others (infinite if
/// none), from their per-axis gaps (`gap(axis, offset)`).
#[inline(always)]
fn near_copies<L: Lane, const N: usize>(
    w: [i32; 3],
    gap: &impl Fn(usize, i32) -> L,
    value: &impl Fn([i32; 3]) -> L,
    mut best: L,
) -> (L, L) {
    let (k, inf) = (L::splat, L::splat(f32::INFINITY));
    // Squared per-axis gaps, offset `o` at index `o + N / 2`.
    let mut g2 = [[inf; N]; 3];
    let idx = |o: i32| (o + (N / 2) as i32) as usize;
    for i in 0..3 {
        for o in -w[i]..=w[i] {
            let g = gap(i, o);
            g2[i][idx(o)] = g * g;
        }
    }
    let finite = |v: L| v.cmp_lt(inf);
    // The nearest other copy's box the point is outside of, squared: one square root for all.
    let mut d2_min = inf;
    for ox in -w[0]..=w[0] {
        let gx = g2[0][idx(ox)];
        if !L::any(finite(gx)) {
            continue;
        }
        for oy in -w[1]..=w[1] {
            let gxy = gx + g2[1][idx(oy)];
            if !L::any(finite(gxy)) {
                continue;
            }
            for oz in -w[2]..=w[2] {
                if ox == 0 && oy == 0 && oz == 0 {
                    continue;
                }
                let d2 = gxy + g2[2][idx(oz)];
                let fin = finite(d2);
                // Where this copy's box contains the point, only its exact value will do.
                let inside = fin & d2.cmp_le(k(0.0));
                if L::any(inside) {
                    best = L::select(inside, best.min(value([ox, oy, oz])), best);
                }
                d2_min = L::select(d2.cmp_gt(k(0.0)), d2_min.min(d2), d2_min);
            }
        }
    }
    (best, d2_min)
}
