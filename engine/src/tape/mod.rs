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
//!
//! A difference of many cuts (a carved piece: its box minus every ball carved into it) groups
//! them, from eight on, into about `√n` unions of neighbouring cuts, which the value and reach
//! trees guard with their boxes: a sample skips a group whose box is beyond what it could
//! change (see `group_cuts` and `Op::build_reach`). Values, reaches and gradients are the
//! ungrouped ones bit for bit, so images are identical. Measured on `proc:1 --carves 500`
//! (640x360, `--freeze`, 1 thread): 545.34M → 540.89M instructions per frame without shadows,
//! 1183.69M → 1176.08M with them; little, because the tool's balls (1.1 m) are as large as the
//! pieces (at most 3 m) and most pieces hold few of them: after 500 carves 1,590 of the 1,849
//! objects have at most four cuts, 226 five to nine, 33 ten to nineteen. The cost of carving is
//! in how many objects a ray's samples meet, not in the carves each one runs.
//!
//! Submodules: `leaves` holds the primitives' formulas and their wrapping, `operators` the
//! operators over children, `repeat` finite repetition, `warps` the one-operand operators and
//! swept profiles.

#[macro_use]
mod leaves;
mod operators;
mod repeat;
mod warps;

use crate::bounds::{distance_above_bounds, shape_bounds};
use crate::dual::Dual;
use crate::guard::Guard;
use crate::primitive::{f32x16, f32x4, f32x8, f32x8x2, Lane, V3};
use crate::reach::Ray;
use crate::shape::{Node, Shape, ShapeError, Warp};
use glam::{DMat3, DVec3, Vec3};
use leaves::{
    basic, basic_formula, leaf, plane_grad, plane_lanes, plane_reach, pre, Basic, Formula, Inline,
    Mirror, Repeated,
};
use operators::Op;
use repeat::Repeat;
pub use repeat::MAX_REPEAT_OVERLAP;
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
        Node::Sweep(sweep, profile) => Some(crate::profile::swept(
            *sweep,
            profile,
            V3::new(q.x, q.y, q.z),
        )),
        Node::Heightfield(h) => Some(h.eval(V3::new(q.x, q.y, q.z))),
        _ => None,
    }
}

/// Fewest cuts of one difference that are grouped (see [`group_cuts`]).
pub const GROUP_CUTS_FROM: usize = 8;

/// The cuts of a difference, `n` of them from [`GROUP_CUTS_FROM`] on, as about `√n` unions of
/// about `√n` neighbours each (halving along the longest axis of their centres' box); fewer
/// are left as they are. Each union is compound, so the difference's value and reach trees
/// guard it with its box ([`crate::guard`]) and skip it where it cannot change the value or
/// the reach: a sample of a carved piece runs only the groups of balls near it, not every
/// ball carved into the piece (`proc:1 --carves 500` at 640x360, measured in
/// `docs/performance.md`). The value is the same bit for bit (a minimum is exact in any
/// grouping), and so is the reach (see `Op::build_reach`).
fn group_cuts(cuts: Vec<Shape>) -> Vec<Shape> {
    #[cfg(test)]
    if tests::UNGROUPED.get() {
        return cuts;
    }
    if cuts.len() < GROUP_CUTS_FROM {
        return cuts;
    }
    let size = (cuts.len() as f64).sqrt().ceil() as usize;
    let boxed: Vec<(DVec3, Shape)> = cuts
        .into_iter()
        .map(|c| {
            let b = shape_bounds(&c);
            let centre = if b.is_finite() {
                (b.lo + b.hi) * 0.5
            } else {
                DVec3::ZERO
            };
            (centre, c)
        })
        .collect();
    let mut groups = Vec::new();
    split_cuts(boxed, size, &mut groups);
    groups
}

/// Halve `cuts` along the longest axis of their centres' box until each part holds at most
/// `size`, and push each part as one union (or the cut itself).
fn split_cuts(mut cuts: Vec<(DVec3, Shape)>, size: usize, out: &mut Vec<Shape>) {
    if cuts.len() <= size {
        if cuts.len() == 1 {
            out.extend(cuts.into_iter().map(|(_, c)| c));
        } else if !cuts.is_empty() {
            out.push(Shape(Arc::new(Node::Union(
                cuts.into_iter().map(|(_, c)| c).collect(),
            ))));
        }
        return;
    }
    let (lo, hi) = cuts.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), (c, _)| (lo.min(*c), hi.max(*c)),
    );
    let size3 = hi - lo;
    let axis = if size3.x >= size3.y && size3.x >= size3.z {
        0
    } else if size3.y >= size3.z {
        1
    } else {
        2
    };
    // A stable sort keeps equal centres in their order, so the groups do not depend on more
    // than the cuts and their order.
    cuts.sort_by(|a, b| a.0[axis].total_cmp(&b.0[axis]));
    let rest = cuts.split_off(cuts.len() / 2);
    split_cuts(cuts, size, out);
    split_cuts(rest, size, out);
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

/// Compile `s` under the pending map `p`, its reach for polarity `neg` (`true` under an odd number
/// of subtractions: the reach of `−f`).
fn node(s: &Shape, p: Pending, depth: usize, neg: bool) -> Result<Tape, ShapeError> {
    if depth > MAX_DEPTH {
        return Err(ShapeError(format!(
            "shape is nested too deeply (more than {MAX_DEPTH} levels of operators); combine many shapes with union_all, smooth_union_all or intersect_all, one level for any number"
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
            let mut cuts = Vec::new();
            for c in &cut {
                match c.node() {
                    Node::Union(us) => cuts.extend(us.iter().cloned()),
                    _ => cuts.push(c.clone()),
                }
            }
            // Many cuts (a carved piece's balls) go in groups of neighbours, each guarded.
            let cuts = group_cuts(cuts);
            let parts: Vec<&Shape> = std::iter::once(&base).chain(&cuts).collect();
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
                axes: repeat::axes_of(count),
            };
            leaf(Repeated { rep: Arc::new(rep) }, &p, neg)
        }
        Node::Material(_, c) => node(c, p, depth, neg)?,
        Node::SmoothUnionAll(cs, r) => {
            let (cs, shift) = all(cs)?;
            let n = cs.len();
            Op::SmoothMinAll(k(*r)).apply(cs, &vec![None; n], neg, shift)
        }
        Node::Sweep(sweep, profile) => leaf(
            warps::Swept {
                sweep: *sweep,
                profile: profile.clone(),
            },
            &p,
            neg,
        ),
        Node::Heightfield(h) => leaf(warps::Terrain { h: h.clone() }, &p, neg),
        Node::Warp(w, c) => {
            let child = node(
                c,
                Pending {
                    scale: p.scale,
                    ..Pending::IDENTITY
                },
                d,
                false,
            )?;
            let sc = p.scale as f32;
            let kind = match w {
                Warp::Offset(r) => warps::Kind::Offset(k(*r)),
                Warp::Shell(t) => warps::Kind::Shell(k(*t)),
                Warp::Elongate(h) => warps::Kind::Elongate(*h),
                Warp::RepeatPolar(n) => {
                    let b = shape_bounds(c);
                    let fits = crate::warp::sector_fits(b.lo.truncate(), b.hi.truncate(), *n);
                    warps::Kind::Polar(Arc::new(crate::warp::Polar::new(
                        *n,
                        fits,
                        sc,
                        b.lo.as_vec3(),
                        b.hi.as_vec3(),
                    )))
                }
                Warp::Twist(rate) => {
                    let b = shape_bounds(c);
                    let radius = b.lo.truncate().abs().max(b.hi.truncate().abs()).length();
                    warps::Kind::Twist(Arc::new(crate::warp::Twist {
                        rate: *rate,
                        radius: radius as f32,
                        z: (b.lo.z as f32, b.hi.z as f32),
                        inv_lipschitz: (1.0 / crate::warp::twist_lipschitz(*rate, radius)) as f32,
                        scale: sc,
                    }))
                }
                Warp::Bend(rate) => {
                    let b = shape_bounds(c);
                    let radius = DVec3::new(
                        b.lo.x.abs().max(b.hi.x.abs()),
                        0.0,
                        b.lo.z.abs().max(b.hi.z.abs()),
                    )
                    .length();
                    warps::Kind::Bend(Arc::new(crate::warp::Bend {
                        rate: *rate,
                        radius: radius as f32,
                        y: (b.lo.y as f32, b.hi.y as f32),
                        inv_lipschitz: (1.0 / crate::warp::bend_lipschitz(*rate, radius)) as f32,
                        scale: sc,
                    }))
                }
                Warp::Noise {
                    amplitude,
                    scale,
                    seed,
                } => warps::Kind::Noise {
                    amplitude: k(*amplitude),
                    inv_scale: 1.0 / scale,
                    seed: *seed,
                    inv_lipschitz: 1.0 / (1.0 + amplitude * crate::warp::NOISE_LIPSCHITZ / scale),
                },
            };
            pre(warps::Warped { kind, child }, &p, neg)
        }
        _ => unreachable!("primitives are compiled by `basic_formula` above"),
    })
}

#[cfg(test)]
mod tests {
    use super::{compile, group_cuts, Tape};
    use crate::primitive::{f32x4, V3};
    use crate::reach::Ray;
    use crate::shape::{Node, Shape};
    use glam::{DVec3, Vec3};
    use std::cell::Cell;

    thread_local! {
        /// Compile differences with their cuts as they are (the reference for grouping).
        pub(super) static UNGROUPED: Cell<bool> = const { Cell::new(false) };
    }

    fn ungrouped(s: &Shape, origin: DVec3) -> Tape {
        UNGROUPED.set(true);
        let t = compile(s, origin).unwrap();
        UNGROUPED.set(false);
        t
    }

    /// A wall piece carved by `n` balls of 0.6 along and through it.
    fn carved(n: usize) -> (Shape, Vec<Shape>) {
        let wall = Shape::cuboid(Vec3::new(1.5, 0.15, 1.5)).unwrap();
        let piece = wall.intersect(&Shape::cuboid(Vec3::new(1.4, 1.0, 1.4)).unwrap());
        let mut s = piece;
        let mut balls = Vec::new();
        for k in 0..n {
            let f = |m: usize| ((k * m + 3) % 23) as f64 / 23.0;
            let c = DVec3::new(3.0 * f(7) - 1.5, 0.3 * f(5) - 0.15, 3.0 * f(11) - 1.5);
            let b = Shape::sphere(0.6).unwrap().translate(c).unwrap();
            s = s.subtract(&b);
            balls.push(b);
        }
        (s.translate(DVec3::new(40.0, 2.0, -7.0)).unwrap(), balls)
    }

    #[test]
    fn many_cuts_go_in_groups_of_neighbours_and_few_stay_as_they_are() {
        let (_, balls) = carved(40);
        let groups = group_cuts(balls.clone());
        assert_eq!(groups.len(), 8, "40 cuts in groups of at most 7");
        let mut count = 0;
        for g in &groups {
            match g.node() {
                Node::Union(us) => {
                    assert!(us.len() <= 7);
                    count += us.len();
                }
                _ => count += 1,
            }
        }
        assert_eq!(count, 40);
        assert_eq!(group_cuts(balls[..7].to_vec()).len(), 7);
    }

    #[test]
    fn grouped_cuts_give_the_same_values_reaches_and_gradients_bit_for_bit() {
        let (s, _) = carved(40);
        let origin = DVec3::new(38.0, 1.0, -6.0);
        let (g, u) = (compile(&s, origin).unwrap(), ungrouped(&s, origin));
        for i in 0..4000u32 {
            let f = |m: u32| ((i.wrapping_mul(m) + 5) % 101) as f32 / 101.0;
            // Points in and around the piece (relative to the origin), rays every way.
            let p = Vec3::new(
                2.0 + 4.0 * f(7) - 2.0,
                1.0 + 1.6 * f(13) - 0.8,
                -1.0 + 4.0 * f(31) - 2.0,
            );
            let dir = Vec3::new(f(3) - 0.5, f(17) - 0.5, f(41) - 0.5).normalize_or(Vec3::X);
            let ray = Ray::new(
                V3::new(dir.x, dir.y, dir.z),
                0.002 + 0.05 * f(19),
                0.01 * f(23),
            );
            let (vg, rg) = g.reach(p, &ray);
            let (vu, ru) = u.reach(p, &ray);
            assert_eq!(g.eval(p).to_bits(), u.eval(p).to_bits(), "{p}");
            assert_eq!(vg.to_bits(), vu.to_bits(), "{p}");
            assert_eq!(rg, ru, "{p} {dir}");
            let (dg, du) = (
                g.gradient_lanes(V3::new(p.x, p.y, p.z)),
                u.gradient_lanes(V3::new(p.x, p.y, p.z)),
            );
            assert_eq!(dg.v.to_bits(), du.v.to_bits());
            assert_eq!([dg.g.x, dg.g.y, dg.g.z], [du.g.x, du.g.y, du.g.z]);
            // Four lanes at once, spread over a few centimetres.
            let x = f32x4::new([p.x, p.x + 0.01, p.x - 0.02, p.x + 0.03]);
            let y = f32x4::new([p.y, p.y, p.y + 0.01, p.y - 0.01]);
            let z = f32x4::new([p.z, p.z + 0.02, p.z, p.z - 0.01]);
            assert_eq!(g.eval4(x, y, z).to_array(), u.eval4(x, y, z).to_array());
            let ray4 = ray.map(f32x4::splat);
            let (v4g, r4g) = g.reach_lanes(V3::new(x, y, z), &ray4);
            let (v4u, r4u) = u.reach_lanes(V3::new(x, y, z), &ray4);
            assert_eq!(v4g.to_array(), v4u.to_array());
            assert_eq!(r4g.to_array(), r4u.to_array());
        }
    }
}
