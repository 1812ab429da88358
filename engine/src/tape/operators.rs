//! The operators of a tape: unions, intersections, differences and smooth blends over operand
//! trees, each written once for every lane type ([`Op::build`]) and for the reach and gradient
//! trees, with operands that are leaves evaluated inline and a translation all of them share
//! added once ([`Shift`]; seed demo `cone` 91.21M → 88.03M instructions per frame).

use super::leaves::Inline;
use super::{Grad, GradLane, Reach, Sdf, Tape, TapeLane};
use crate::dual::Dual;
use crate::guard::Guard;
use crate::primitive::{self as prim, Lane, V3};
use crate::reach::{self, Ray};
use glam::Vec3;
use std::sync::Arc;

/// An operator's operand: its closure for one kind of tree (values [`Sdf`], reaches [`Reach`]
/// or gradients [`Grad`]), and the leaf itself when it is one (evaluated inline).
pub(super) struct Operand<F> {
    f: F,
    leaf: Option<Arc<Inline>>,
}

/// The operands `cs` with their closures for one kind of tree and lane type (`f` picks it).
pub(super) fn operands<F>(cs: &[Tape], f: impl Fn(&Tape) -> F) -> Vec<Operand<F>> {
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
pub(super) fn fold_grad<L: GradLane>(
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

/// The operators over children, each defined once for every lane type in [`Op::build`].
pub(super) enum Op {
    /// Union of all operands.
    Min,
    /// Intersection of all operands.
    Max,
    /// The first operand minus the union of the others.
    Subtract,
    SmoothMin(f32),
    SmoothMax(f32),
    SmoothSubtract(f32),
    /// The smooth union of all operands ([`prim::smooth_min_all`]).
    SmoothMinAll(f32),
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
            Op::SmoothMinAll(r) => {
                let sh = Shift::new(shift);
                Arc::new(move |x, y, z| {
                    let (x, y, z) = sh.apply(x, y, z);
                    prim::smooth_min_all(cs.len(), r, |i| cs[i].at(x, y, z))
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
            // Intersections take no guards (a box bounds an operand from below, not above), nor
            // n-ary blends (region pruning drops their operands instead).
            Op::Max | Op::SmoothMax(_) | Op::SmoothMinAll(_) => {
                unreachable!("no guards here")
            }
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
            Op::SmoothMinAll(r) => Arc::new(move |x, y, z| {
                let (x, y, z) = sh.apply(x, y, z);
                prim::smooth_min_all(cs.len(), r, |i| cs[i].at(x, y, z))
            }),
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
        guards: &[Option<Guard>],
        value: Sdf<L>,
        neg: bool,
        shift: Option<Vec3>,
    ) -> Reach<L> {
        match *self {
            Op::Min => fold_reach(cs, false, neg, shift),
            Op::Max => fold_reach(cs, true, neg, shift),
            Op::Subtract if !neg && guards.iter().skip(1).any(Option::is_some) => {
                // A guarded cut is skipped where its box is at least `−a` away (it cannot raise
                // the value, as in `build_guarded`) and at least `−c0` (so every point of it is
                // at least `−c0`: the cut's negation is not above the threshold, its reach is
                // 0, and `max` with the base's reach, never negative, leaves that). So the
                // value and reach are the unguarded ones bit for bit: the cut's least value
                // starts at infinity and its greatest reach at 0, which neither `min` nor
                // `max` with a kept cut changes.
                let cut = cs.split_off(1);
                let a = cs.pop().expect("a base");
                let guards = guards[1..].to_vec();
                let sh = Shift::new(shift);
                Arc::new(move |x, y, z, ray: &Ray<L>| {
                    let (sx, sy, sz) = sh.apply(x, y, z);
                    let (va, ra) = a.at(sx, sy, sz, ray);
                    let floor = (-va).max(-ray.c0);
                    let (mut vb, mut rb) = (L::splat(f32::INFINITY), L::splat(0.0));
                    for (c, g) in cut.iter().zip(&guards) {
                        if !g.is_some_and(|g| g.above(x, y, z, floor)) {
                            let (v, r) = c.at(sx, sy, sz, ray);
                            vb = vb.min(v);
                            rb = rb.max(r);
                        }
                    }
                    (va.max(-vb), ra.max(rb))
                })
            }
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
            Op::SmoothMin(_) | Op::SmoothMax(_) | Op::SmoothSubtract(_) | Op::SmoothMinAll(_) => {
                Arc::new(move |x, y, z, ray: &Ray<L>| {
                    let v = value(x, y, z);
                    (v, reach::ball(v, neg, ray))
                })
            }
        }
    }

    /// The operator over `cs`, for every lane type, its reach for polarity `neg`; with a `shift`,
    /// at the point moved by it (see [`Shift`]).
    pub(super) fn apply(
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
            r: self.build_reach(
                operands(&cs, |c| c.r.clone()),
                guards,
                f.clone(),
                neg,
                shift,
            ),
            r4: self.build_reach(
                operands(&cs, |c| c.r4.clone()),
                guards,
                f4.clone(),
                neg,
                shift,
            ),
            r8: self.build_reach(
                operands(&cs, |c| c.r8.clone()),
                guards,
                f8.clone(),
                neg,
                shift,
            ),
            r16: self.build_reach(
                operands(&cs, |c| c.r16.clone()),
                guards,
                f16.clone(),
                neg,
                shift,
            ),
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
pub(super) fn fold_reach<L: TapeLane>(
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

pub(super) fn fold_reach_as<L: TapeLane, const MAX: bool, const LEAST: bool>(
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
pub(super) fn two<T>(cs: Vec<T>) -> [T; 2] {
    cs.try_into().ok().expect("two operands")
}

/// The operands' values at one point, joined in order by `join` (leaves evaluated inline).
#[inline(always)]
pub(super) fn fold<L: TapeLane>(
    cs: &[Operand<Sdf<L>>],
    x: L,
    y: L,
    z: L,
    join: impl Fn(L, L) -> L,
) -> L {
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

/// The translation that every leaf of an operator shares, when they do (see [`super::node`]): the
/// operator's closure adds it to the point once for all of them. (A branch in the closure rather
/// than a closure wrapped around it: the wrapper's call cost more than the additions it saved.)
#[derive(Clone, Copy)]
pub(super) struct Shift<L>(Option<V3<L>>);

impl<L: TapeLane> Shift<L> {
    fn new(shift: Option<Vec3>) -> Shift<L> {
        Shift(shift.map(V3::splat))
    }

    #[inline(always)]
    pub(super) fn apply(&self, x: L, y: L, z: L) -> (L, L, L) {
        match &self.0 {
            Some(t) => (x + t.x, y + t.y, z + t.z),
            None => (x, y, z),
        }
    }
}

/// The union of `cs`, folded in order; operands that are leaves are evaluated inline (at the point
/// moved by `shift`, see [`Shift`]).
pub(super) fn min_all<L: TapeLane>(cs: Vec<Operand<Sdf<L>>>, shift: Option<Vec3>) -> Sdf<L> {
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
pub(super) fn max_all<L: TapeLane>(cs: Vec<Operand<Sdf<L>>>, shift: Option<Vec3>) -> Sdf<L> {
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
