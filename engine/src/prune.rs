//! Pruning a shape to what a region of space requires: the operands of unions, intersections,
//! differences and smooth blends that provably cannot change the field anywhere in a ball are
//! dropped, and what is left is the same field there, bit for bit.
//!
//! The idea is Barbier et al.'s *Lipschitz pruning* (Eurographics 2025): every leaf's value is a
//! 1-Lipschitz function of the world point (the engine's primitives are exact distances, folded
//! maps are similarities or, for per-axis scales, divided by their largest stretch, a mirror
//! folds space without stretching it), so over a ball of radius `r` around a centre `c` a leaf
//! lies in `[v(c) − r, v(c) + r]`. Intervals then go up the tree through monotone operators:
//! - a union is `[min lo, min hi]`; an operand whose `lo` is at least another kept operand's `hi`
//!   is dropped (it is never below that operand, so `min` never takes it);
//! - an intersection is `[max lo, max hi]`; an operand whose `hi` is at most another's `lo` goes;
//! - `a − b` is `max(a, −b)`: `b` goes where `−lo_b ≤ lo_a`;
//! - a smooth union of radius `k` drops `b` where `lo_b − hi_a ≥ k` (and `a` likewise): the
//!   blend's weight `max(k − |a − b|, 0)` is then exactly 0, so the value is `min(a, b)`, which
//!   is `a`; a smooth difference drops `b` where `−lo_b ≤ lo_a − k`, a smooth intersection where
//!   `hi_b ≤ lo_a − k`. Their intervals are the sharp operator's, widened by the bulge `k / 4`;
//! - an n-ary smooth union drops an operand whose `lo` is above the second least `hi` of the
//!   others, or `k` above the least (see [`Walk::smooth_union_all`]);
//! - an offset shifts its child's interval, a shell folds it, an elongation moves the ball by a
//!   1-Lipschitz map (their children are pruned inside); a polar repetition, a twist, a bend and a noise
//!   displacement are kept whole, their interval the ball around their value at the centre;
//! - a finite repetition is at most its own copy's value (its bound starts from that copy and
//!   only goes down), so its `hi` is the largest `hi` of the copies whose cells the ball reaches
//!   (at most [`MAX_COPIES`] of them); its `lo` is its box's distance where it never goes below it
//!   ([`crate::bounds::distance_above_bounds`]), else `−∞`. Nothing inside a repetition is
//!   pruned (its child is evaluated for neighbouring copies too).
//!
//! Dropping needs the inequality to hold strictly by a margin above the rounding of both the
//! `f64` walk here and the tape's `f32` evaluation (see [`margin`]), so a dropped operand is
//! never tied with what it loses to: the value trees give the full tape's value, and the gradient
//! trees (which take the gradient of the operand the value takes) its gradient, bit for bit.
//! Reach trees (how far along a ray the field stays positive) do not stop at the ball, so the
//! renderer keeps the full tape for them.
//!
//! [`prune`] returns the pruned shape and a key: one bit per decision in traversal order, equal
//! for two balls exactly when their pruned shapes are equal, so a grid of cells can share one
//! compiled tape per distinct pruning (see [`crate::cells`]).

use crate::bounds::{distance_above_bounds, shape_bounds, Aabb};
use crate::shape::{Node, Shape, Warp};
use crate::tape;
use glam::DVec3;
use std::sync::Arc;

/// Most copies of a repetition whose ranges are taken for its upper bound over a ball.
pub const MAX_COPIES: f64 = 8.0;

/// What [`prune`] found for one ball.
#[derive(Clone, Debug)]
pub struct Pruned {
    /// The shape with every operand dropped that cannot change the field in the ball.
    pub shape: Shape,
    /// One bit per decision (kept = 1), in traversal order: equal keys, equal shapes.
    pub key: Vec<u64>,
    /// How many operands were dropped.
    pub dropped: usize,
    /// The field's range over the ball (a lower and an upper bound).
    pub range: (f64, f64),
}

/// Prune `shape` (in world coordinates) for the ball of radius `r` around `centre`.
pub fn prune(shape: &Shape, centre: DVec3, r: f64) -> Pruned {
    let mut walk = Walk::new(r);
    let (shape, lo, hi) = walk.node(shape, centre, 1.0);
    Pruned {
        shape,
        key: walk.key,
        dropped: walk.dropped,
        range: (lo, hi),
    }
}

/// The slack every drop must clear: far above the rounding of the leaves' `f32` formulas at
/// points of size `|q|` (in their frames, times `scale`) and of this walk's `f64` maps, and
/// small against a cell.
fn margin(r: f64, q: DVec3, scale: f64, v: f64) -> f64 {
    1e-6 + 1e-4 * r + 1e-5 * (q.length() * scale + v.abs())
}

struct Walk {
    /// The ball's radius (world units).
    r: f64,
    key: Vec<u64>,
    /// Decisions so far.
    bits: usize,
    dropped: usize,
}

/// A node's pruned shape and its range over the ball.
type Out = (Shape, f64, f64);

fn make(n: Node) -> Shape {
    Shape(Arc::new(n))
}

impl Walk {
    fn new(r: f64) -> Walk {
        Walk {
            r,
            key: Vec::new(),
            bits: 0,
            dropped: 0,
        }
    }

    /// Record one decision.
    fn decide(&mut self, keep: bool) -> bool {
        if self.bits.is_multiple_of(64) {
            self.key.push(0);
        }
        if keep {
            *self.key.last_mut().expect("pushed above") |= 1 << (self.bits % 64);
        } else {
            self.dropped += 1;
        }
        self.bits += 1;
        keep
    }

    /// `s` with the ball's centre at `q` in its frame, its values scaled by `scale`.
    fn node(&mut self, s: &Shape, q: DVec3, scale: f64) -> Out {
        let r = self.r;
        if let Some(v) = tape::primitive_at(s, q.as_vec3()) {
            let v = v as f64 * scale;
            let m = r + margin(r, q, scale, v);
            return (s.clone(), v - m, v + m);
        }
        match s.node() {
            Node::Union(cs) => {
                let outs: Vec<Out> = cs.iter().map(|c| self.node(c, q, scale)).collect();
                self.union(outs, s)
            }
            Node::Intersect(a, b) => {
                let (a, b) = (self.node(a, q, scale), self.node(b, q, scale));
                // `max(a, b)` is `a` where `b` never exceeds it, and `b` likewise.
                let keep_b = self.decide(b.2 > a.1);
                let keep_a = self.decide(!keep_b || a.2 > b.1);
                let (lo, hi) = (a.1.max(b.1), a.2.max(b.2));
                match (keep_a, keep_b) {
                    (true, true) => (make(Node::Intersect(a.0, b.0)), lo, hi),
                    (true, false) => (a.0, lo, hi),
                    (false, _) => (b.0, lo, hi),
                }
            }
            Node::Subtract(a, b) => {
                let (a, b) = (self.node(a, q, scale), self.node(b, q, scale));
                let (lo, hi) = (a.1.max(-b.2), a.2.max(-b.1));
                if self.decide(-b.1 > a.1) {
                    (make(Node::Subtract(a.0, b.0)), lo, hi)
                } else {
                    (a.0, lo, hi)
                }
            }
            Node::SmoothUnion(a, b, k) => {
                let kw = *k as f64 * scale;
                let (a, b) = (self.node(a, q, scale), self.node(b, q, scale));
                let (lo, hi) = (a.1.min(b.1) - kw / 4.0, a.2.min(b.2));
                // The weight is 0 where the operands are `k` apart; then `min` decides.
                let keep_b = self.decide(b.1 - a.2 < kw);
                let keep_a = self.decide(!keep_b || a.1 - b.2 < kw);
                match (keep_a, keep_b) {
                    (true, true) => (make(Node::SmoothUnion(a.0, b.0, *k)), lo, hi),
                    (true, false) => (a.0, lo, hi),
                    (false, _) => (b.0, lo, hi),
                }
            }
            Node::SmoothIntersect(a, b, k) => {
                let kw = *k as f64 * scale;
                let (a, b) = (self.node(a, q, scale), self.node(b, q, scale));
                let (lo, hi) = (a.1.max(b.1), a.2.max(b.2) + kw / 4.0);
                let keep_b = self.decide(b.2 > a.1 - kw);
                let keep_a = self.decide(!keep_b || a.2 > b.1 - kw);
                match (keep_a, keep_b) {
                    (true, true) => (make(Node::SmoothIntersect(a.0, b.0, *k)), lo, hi),
                    (true, false) => (a.0, lo, hi),
                    (false, _) => (b.0, lo, hi),
                }
            }
            Node::SmoothSubtract(a, b, k) => {
                let kw = *k as f64 * scale;
                let (a, b) = (self.node(a, q, scale), self.node(b, q, scale));
                let (lo, hi) = (a.1.max(-b.2), a.2.max(-b.1) + kw / 4.0);
                if self.decide(-b.1 > a.1 - kw) {
                    (make(Node::SmoothSubtract(a.0, b.0, *k)), lo, hi)
                } else {
                    (a.0, lo, hi)
                }
            }
            Node::Translate(o, c) => {
                let (c, lo, hi) = self.node(c, q - *o, scale);
                (make(Node::Translate(*o, c)), lo, hi)
            }
            Node::Rotate(rot, c) => {
                let (c, lo, hi) = self.node(c, rot.inverse() * q, scale);
                (make(Node::Rotate(*rot, c)), lo, hi)
            }
            Node::Scale(f, c) => {
                let f64_ = *f as f64;
                let (c, lo, hi) = self.node(c, q / f64_, scale * f64_);
                (make(Node::Scale(*f, c)), lo, hi)
            }
            Node::ScaleXyz(f, c) => {
                let fd = f.as_dvec3();
                let (c, lo, hi) = self.node(c, q / fd, scale * fd.min_element());
                (make(Node::ScaleXyz(*f, c)), lo, hi)
            }
            Node::Mirror(axes, c) => {
                // The fold `|x|` on the flagged axes stretches nothing: the ball's image lies in
                // the ball of the same radius around the folded centre.
                let f = DVec3::new(
                    if axes[0] { q.x.abs() } else { q.x },
                    if axes[1] { q.y.abs() } else { q.y },
                    if axes[2] { q.z.abs() } else { q.z },
                );
                let (c, lo, hi) = self.node(c, f, scale);
                (make(Node::Mirror(*axes, c)), lo, hi)
            }
            Node::Material(m, c) => {
                let (c, lo, hi) = self.node(c, q, scale);
                (make(Node::Material(*m, c)), lo, hi)
            }
            Node::Repeat {
                spacing,
                count,
                child,
            } => self.repeat(s, q, scale, spacing.as_dvec3(), *count, child),
            Node::SmoothUnionAll(cs, k) => {
                let outs: Vec<Out> = cs.iter().map(|c| self.node(c, q, scale)).collect();
                self.smooth_union_all(outs, s, *k, scale)
            }
            Node::Warp(w, c) => self.warp(s, w, c, q, scale),
            Node::Sweep(..) | Node::Heightfield(_) => {
                unreachable!("swept profiles and terrain are evaluated by `primitive_at`")
            }
            Node::Sphere { .. }
            | Node::Box { .. }
            | Node::RoundBox { .. }
            | Node::Plane { .. }
            | Node::Capsule { .. }
            | Node::Cylinder { .. }
            | Node::InfiniteCylinder { .. }
            | Node::Torus { .. }
            | Node::Cone { .. } => unreachable!("primitives are evaluated by `primitive_at`"),
        }
    }

    /// A union's operands: each dropped whose `lo` is at least the `hi` of another one kept.
    fn union(&mut self, outs: Vec<Out>, s: &Shape) -> Out {
        let lo = outs.iter().map(|o| o.1).fold(f64::INFINITY, f64::min);
        let hi = outs.iter().map(|o| o.2).fold(f64::INFINITY, f64::min);
        let mut kept = vec![true; outs.len()];
        for i in 0..outs.len() {
            // The least `hi` among the others still kept (dropping in order: whatever a dropped
            // operand lost to is itself kept or lost to one that is, so `min` is unchanged).
            let others = (0..outs.len())
                .filter(|&j| j != i && kept[j])
                .map(|j| outs[j].2)
                .fold(f64::INFINITY, f64::min);
            kept[i] = self.decide(outs[i].1 < others);
        }
        let mut shapes: Vec<Shape> = outs
            .into_iter()
            .zip(&kept)
            .filter(|(_, &k)| k)
            .map(|(o, _)| o.0)
            .collect();
        // (The operand with the least `hi` is always kept: its `lo` is below its own `hi`.)
        let shape = match shapes.len() {
            0 => s.clone(),
            1 => shapes.pop().expect("one left"),
            _ => make(Node::Union(shapes)),
        };
        (shape, lo, hi)
    }

    /// An n-ary smooth union of radius `k` (the smooth minimum of the two least operands): an
    /// operand goes where its `lo` is above the second least `hi` of the others still kept (it
    /// is never one of the two least), or more than `k` above the least (then its weight is 0
    /// wherever it is the second least, and with it gone the second least is farther still).
    /// Dropping in order keeps the value: each drop leaves the blend of what remains unchanged.
    fn smooth_union_all(&mut self, outs: Vec<Out>, s: &Shape, k: f32, scale: f64) -> Out {
        let kw = k as f64 * scale;
        let lo = outs.iter().map(|o| o.1).fold(f64::INFINITY, f64::min) - kw / 4.0;
        let hi = outs.iter().map(|o| o.2).fold(f64::INFINITY, f64::min);
        let mut order: Vec<usize> = (0..outs.len()).collect();
        order.sort_by(|&a, &b| outs[a].2.total_cmp(&outs[b].2));
        let mut kept = vec![true; outs.len()];
        for i in 0..outs.len() {
            let mut least = [f64::INFINITY; 2];
            let mut found = 0;
            for &j in &order {
                if j != i && kept[j] {
                    least[found] = outs[j].2;
                    found += 1;
                    if found == 2 {
                        break;
                    }
                }
            }
            let drop = outs[i].1 > least[1] || outs[i].1 - least[0] > kw;
            kept[i] = self.decide(!drop);
        }
        let mut shapes: Vec<Shape> = outs
            .into_iter()
            .zip(&kept)
            .filter(|(_, &k)| k)
            .map(|(o, _)| o.0)
            .collect();
        let shape = match shapes.len() {
            0 => s.clone(),
            1 => shapes.pop().expect("one left"),
            _ => make(Node::SmoothUnionAll(shapes, k)),
        };
        (shape, lo, hi)
    }

    /// A one-operand operator: offsets and shells shift or fold the child's range, elongation
    /// moves the ball's centre by a 1-Lipschitz map, and the child is pruned inside them; the
    /// others (polar repetition, twist, noise) are kept whole, their range the ball around their
    /// value at the centre (each is a 1-Lipschitz bound).
    fn warp(&mut self, s: &Shape, w: &Warp, c: &Shape, q: DVec3, scale: f64) -> Out {
        let wrap = |c: Shape| make(Node::Warp(w.clone(), c));
        match w {
            Warp::Offset(r) => {
                let (c, lo, hi) = self.node(c, q, scale);
                let r = *r as f64 * scale;
                (wrap(c), lo - r, hi - r)
            }
            Warp::Shell(t) => {
                let (c, lo, hi) = self.node(c, q, scale);
                let t = *t as f64 * scale;
                let (alo, ahi) = if lo >= 0.0 {
                    (lo, hi)
                } else if hi <= 0.0 {
                    (-hi, -lo)
                } else {
                    (0.0, hi.max(-lo))
                };
                (wrap(c), alo - t, ahi - t)
            }
            Warp::Elongate(h) => {
                let h = h.as_dvec3();
                let (c, lo, hi) = self.node(c, q - q.clamp(-h, h), scale);
                (wrap(c), lo, hi)
            }
            Warp::RepeatPolar(_) | Warp::Twist(_) | Warp::Bend(_) | Warp::Noise { .. } => {
                let v = tape::compile(s, DVec3::ZERO)
                    .map(|t| t.eval(q.as_vec3()) as f64 * scale)
                    .unwrap_or(f64::NAN);
                if !v.is_finite() {
                    return (s.clone(), f64::NEG_INFINITY, f64::INFINITY);
                }
                let m = self.r + margin(self.r, q, scale, v);
                (s.clone(), v - m, v + m)
            }
        }
    }

    /// A repetition: not pruned inside; at most the largest of its own copies' values over the
    /// cells the ball reaches (each point's value is at most its own copy's), and at least its
    /// box's distance where it never goes below it.
    fn repeat(
        &mut self,
        s: &Shape,
        q: DVec3,
        scale: f64,
        spacing: DVec3,
        count: [u32; 3],
        child: &Shape,
    ) -> Out {
        // The ball in the repetition's frame, grown by the rounding of the tape's cell index.
        let r = self.r / scale + margin(self.r / scale, q, 1.0, 0.0);
        let mid = DVec3::from_array(count.map(|n| (n as f64 - 1.0) * 0.5));
        let cell = |x: f64, i: usize| {
            (x / spacing[i] + mid[i] + 0.5)
                .floor()
                .clamp(0.0, count[i] as f64 - 1.0)
        };
        // The copies whose cells the ball reaches, per axis (few: a ball wider than a handful
        // of cells gets no upper bound).
        let range: [(f64, f64); 3] =
            std::array::from_fn(|i| (cell(q[i] - r, i), cell(q[i] + r, i)));
        let copies: f64 = range.iter().map(|(a, b)| b - a + 1.0).product();
        let hi = if copies <= MAX_COPIES {
            let mut hi = f64::NEG_INFINITY;
            let tight = distance_above_bounds(child);
            let child_box = shape_bounds(child);
            let mut k = [range[0].0, range[1].0, range[2].0];
            loop {
                // This copy's value bounds the repetition's wherever it is the own copy.
                let own = DVec3::from_array(std::array::from_fn(|i| (k[i] - mid[i]) * spacing[i]));
                let rel = q - own;
                // (A walk of its own: nothing inside a repetition is pruned, so its decisions
                // are not part of the key.)
                let mut sub = Walk::new(self.r);
                let (_, _, mut h) = sub.node(child, rel, scale);
                if !tight {
                    let b = box_distance(&child_box, rel) * scale;
                    h = h.max(b + self.r + margin(self.r, rel, scale, b));
                }
                hi = hi.max(h);
                // The next copy, axis 0 fastest.
                let mut i = 0;
                while i < 3 {
                    if k[i] < range[i].1 {
                        k[i] += 1.0;
                        break;
                    }
                    k[i] = range[i].0;
                    i += 1;
                }
                if i == 3 {
                    break;
                }
            }
            hi
        } else {
            f64::INFINITY
        };
        let lo = if distance_above_bounds(s) {
            let b = box_distance(&shape_bounds(s), q) * scale;
            b - self.r - margin(self.r, q, scale, b)
        } else {
            f64::NEG_INFINITY
        };
        (s.clone(), lo, hi)
    }
}

/// Signed distance from `q` to the box `b` (`f64`; infinite extents allowed).
fn box_distance(b: &Aabb, q: DVec3) -> f64 {
    let c = (b.lo + b.hi) * 0.5;
    let h = (b.hi - b.lo) * 0.5;
    let d = (q - c).abs() - h;
    let d = DVec3::new(
        if h.x.is_finite() {
            d.x
        } else {
            f64::NEG_INFINITY
        },
        if h.y.is_finite() {
            d.y
        } else {
            f64::NEG_INFINITY
        },
        if h.z.is_finite() {
            d.z
        } else {
            f64::NEG_INFINITY
        },
    );
    d.max(DVec3::ZERO).length() + d.max_element().min(0.0)
}

#[cfg(test)]
mod tests {
    use super::prune;
    use crate::shape::Shape;
    use crate::tape::compile;
    use glam::{DVec3, Vec3};

    /// The largest difference between `a` and `b` on a grid through the ball.
    fn worst(a: &Shape, b: &Shape, c: DVec3, r: f64) -> f32 {
        let (ta, tb) = (
            compile(a, DVec3::ZERO).unwrap(),
            compile(b, DVec3::ZERO).unwrap(),
        );
        let n = 9;
        let mut worst = 0f32;
        for i in 0..n * n * n {
            let f = |k: usize| (k as f64 / (n - 1) as f64) * 2.0 - 1.0;
            let d = DVec3::new(f(i % n), f(i / n % n), f(i / (n * n))) * r;
            if d.length() <= r {
                let p = (c + d).as_vec3();
                worst = worst.max((ta.eval(p) - tb.eval(p)).abs());
            }
        }
        worst
    }

    #[test]
    fn far_operands_are_dropped_and_near_ones_kept_and_a_wrong_prune_shows() {
        let ball = Shape::sphere(0.5).unwrap();
        let at = |x: f64| ball.translate(DVec3::new(x, 0.0, 0.0)).unwrap();
        // Two balls 3 apart and a blend of a third far away.
        let s = at(0.0)
            .union(&at(3.0))
            .smooth_union(&at(20.0), 0.5)
            .unwrap();
        // Near the first ball: the second is within reach, the far blend is not.
        let c = DVec3::new(0.8, 0.0, 0.0);
        let p = prune(&s, c, 0.5);
        assert_eq!(p.dropped, 2, "{:?}", p.shape); // the second ball and the far blend
        assert_eq!(worst(&s, &p.shape, c, 0.5), 0.0);
        // Midway between the two balls both stay.
        let mid = prune(&s, DVec3::new(1.5, 0.0, 0.0), 0.5);
        assert_eq!(mid.dropped, 1, "{:?}", mid.shape);
        // A deliberately wrong prune, made for a smaller ball than the one it is used in,
        // drops the second ball midway too, and the field changes where that ball was nearer.
        let wrong = prune(&s, DVec3::new(1.6, 0.0, 0.0), 0.05);
        assert!(wrong.dropped > mid.dropped);
        assert!(worst(&s, &wrong.shape, DVec3::new(1.6, 0.0, 0.0), 0.5) > 0.1);
    }

    #[test]
    fn blends_and_cuts_drop_only_beyond_their_radius() {
        let a = Shape::cuboid(Vec3::new(1.0, 1.0, 1.0)).unwrap();
        let b = Shape::sphere(0.5)
            .unwrap()
            .translate(DVec3::new(3.0, 0.0, 0.0))
            .unwrap();
        let c = DVec3::new(-0.5, 0.0, 0.0);
        // In the ball of radius 0.2 around x = -0.5 the box is at most -0.3 and the sphere at
        // least 2.8, 3.1 apart: a blend of radius 3 drops the sphere, one of radius 3.2 cannot.
        assert_eq!(prune(&a.smooth_union(&b, 3.0).unwrap(), c, 0.2).dropped, 1);
        assert_eq!(prune(&a.smooth_union(&b, 3.2).unwrap(), c, 0.2).dropped, 0);
        // A cut far from the ball goes; one through it stays, and so does one just outside the
        // box where the box is nearer than the cut's inside (`max(a, −b)` is `a` there).
        let bite = Shape::sphere(0.5)
            .unwrap()
            .translate(DVec3::new(1.2, 0.0, 0.0))
            .unwrap();
        assert_eq!(prune(&a.subtract(&bite), c, 0.2).dropped, 1);
        assert_eq!(
            prune(&a.subtract(&bite), DVec3::new(0.8, 0.0, 0.0), 0.2).dropped,
            0
        );
        assert_eq!(
            prune(&a.subtract(&bite), DVec3::new(2.6, 0.0, 0.0), 0.2).dropped,
            1
        );
    }
}
