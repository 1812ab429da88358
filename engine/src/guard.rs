//! Box guards: letting a union or a difference skip an operand that cannot change its value at a
//! point, from the distance to the operand's box alone.
//!
//! An operand whose distance is never below the signed distance to its box
//! ([`crate::bounds::distance_above_bounds`]) is at least that box distance everywhere. Where the
//! box is at least as far as what the operator has so far, the operand cannot lower it:
//! - a union keeps `acc` where the operand's box distance is at least `acc` (`min(acc, c) = acc`);
//! - a difference keeps its base `a` where a cut's box distance is at least `−a`
//!   (`max(a, −c) = a`);
//! - a smooth union (radius `k`) keeps `a` where the other operand's box is at least `a + k`
//!   away, and a smooth difference where the cut's is at least `k − a` (the blend's weight is
//!   then exactly 0).
//!
//! Each is the operator's value bit for bit, so the value trees that skip agree with the reach
//! and gradient trees that do not. The guard's box is the operand's box seen from the frame the
//! operator's closure receives its points in, grown by a margin far above the rounding of either
//! side, and only where that frame is a similarity of the operand's (rotation, translation,
//! uniform scale: distances scale alike along every direction). A guard costs about a dozen lane
//! operations, so plain primitives, which cost about as much, get none: guards pay off for
//! compound operands (a repetition of columns blended with beams and arches).

use crate::bounds::{distance_above_bounds, shape_bounds, Aabb};
use crate::primitive::{Lane, V3};
use crate::shape::{Node, Shape};
use glam::{DMat3, DVec3, Vec3};

/// An operand's box in the frame of its operator's points: centre and half-extent (an infinite
/// half-extent along an axis the box does not bound, centred at 0).
#[derive(Clone, Copy, Debug)]
pub struct Guard {
    centre: Vec3,
    half: Vec3,
}

impl Guard {
    /// The guard of `operand` compiled under the map `u = m·x + t` from the operator's points `x`
    /// to the operand's frame, its values scaled by `scale` — or `None` where a guard would not be
    /// sound (the operand's distance may fall below its box's, or the map is not a similarity) or
    /// would not pay (a primitive, whose evaluation costs about what the guard does).
    pub fn new(operand: &Shape, m: DMat3, t: DVec3, scale: f64) -> Option<Guard> {
        if !compound(operand) || !distance_above_bounds(operand) {
            return None;
        }
        // A similarity: `m` is a rotation scaled by `1 / scale`.
        let g = m * m.transpose() * (scale * scale);
        if !g.abs_diff_eq(DMat3::IDENTITY, 1e-9) {
            return None;
        }
        let b = shape_bounds(operand);
        let inv = m.inverse();
        let pre = if b.is_finite() {
            // The box around the preimage of the box's corners.
            let mut out = Aabb::EMPTY;
            for k in 0..8 {
                let c = DVec3::new(
                    if k & 1 == 0 { b.lo.x } else { b.hi.x },
                    if k & 2 == 0 { b.lo.y } else { b.hi.y },
                    if k & 4 == 0 { b.lo.z } else { b.hi.z },
                );
                let x = inv * (c - t);
                out = out.union(&Aabb { lo: x, hi: x });
            }
            out
        } else if m.abs_diff_eq(DMat3::IDENTITY, 0.0) {
            Aabb {
                lo: b.lo - t,
                hi: b.hi - t,
            }
        } else {
            return None;
        };
        // Far above the rounding of a box distance or of an operand's value at these coordinates.
        let size = pre.lo.abs().max(pre.hi.abs());
        let size = if size.is_finite() {
            size.max_element()
        } else {
            0.0
        };
        let pre = pre.expand(1e-4 * (1.0 + size));
        let centre = |lo: f64, hi: f64| {
            if lo.is_finite() && hi.is_finite() {
                ((lo + hi) * 0.5) as f32
            } else {
                0.0
            }
        };
        let half = |lo: f64, hi: f64| {
            if lo.is_finite() && hi.is_finite() {
                ((hi - lo) * 0.5) as f32
            } else {
                f32::INFINITY
            }
        };
        Some(Guard {
            centre: Vec3::new(
                centre(pre.lo.x, pre.hi.x),
                centre(pre.lo.y, pre.hi.y),
                centre(pre.lo.z, pre.hi.z),
            ),
            half: Vec3::new(
                half(pre.lo.x, pre.hi.x),
                half(pre.lo.y, pre.hi.y),
                half(pre.lo.z, pre.hi.z),
            ),
        })
    }

    /// Is the guarded operand at least `floor` in every lane at `(x, y, z)` (its box is that far)?
    #[inline(always)]
    pub fn above<L: Lane>(&self, x: L, y: L, z: L, floor: L) -> bool {
        L::all(self.distance(x, y, z).cmp_ge(floor))
    }

    /// The signed distance to the guard's box at `(x, y, z)`: never more than the operand.
    #[inline(always)]
    pub fn distance<L: Lane>(&self, x: L, y: L, z: L) -> L {
        let k = L::splat;
        let q = V3::new(
            (x - k(self.centre.x)).abs() - k(self.half.x),
            (y - k(self.centre.y)).abs() - k(self.half.y),
            (z - k(self.centre.z)).abs() - k(self.half.z),
        );
        let zero = k(0.0);
        let outside = q.max(V3::zero()).length();
        let inside = q.x.max(q.y).max(q.z).min(zero);
        outside + inside
    }
}

/// Does `s` hold an operator, a repetition or a mirror (more than one primitive under transforms)?
fn compound(s: &Shape) -> bool {
    match s.node() {
        Node::Translate(_, c)
        | Node::Rotate(_, c)
        | Node::Scale(_, c)
        | Node::ScaleXyz(_, c)
        | Node::Material(_, c) => compound(c),
        n => !n.is_primitive(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tape::compile;
    use glam::{DQuat, Vec3};

    /// A guard's box distance is never above its operand's value, however the operator's frame
    /// is rotated, scaled and moved; guards are made only where they are sound and pay.
    #[test]
    fn a_guard_never_exceeds_its_operand_and_is_made_only_where_sound() {
        let ball = Shape::sphere(0.5).unwrap();
        let operand = ball
            .smooth_union(
                &Shape::cuboid(Vec3::new(0.4, 0.3, 0.6))
                    .unwrap()
                    .translate(DVec3::new(0.4, 0.0, 0.2))
                    .unwrap(),
                0.3,
            )
            .unwrap()
            .repeat(Vec3::new(2.0, 2.5, 1.0), [3, 2, 1])
            .unwrap();
        let mut state = 5u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f64 / (1u32 << 24) as f64 * 2.0 - 1.0
        };
        for (axis, deg, f, o) in [
            (DVec3::Z, 0.0f64, 1.0f64, DVec3::ZERO),
            (
                DVec3::new(1.0, 2.0, 0.5),
                37.0,
                1.0,
                DVec3::new(3.0, -1.0, 2.0),
            ),
            (DVec3::X, 120.0, 0.4, DVec3::new(-2.0, 0.5, 0.0)),
            (
                DVec3::new(0.2, 1.0, -0.3),
                71.0,
                2.5,
                DVec3::new(0.0, 4.0, -3.0),
            ),
        ] {
            let q = DQuat::from_axis_angle(axis.normalize(), deg.to_radians());
            let moved = operand
                .scale(f as f32)
                .unwrap()
                .rotate(axis.as_vec3(), deg as f32)
                .unwrap()
                .translate(o)
                .unwrap();
            // The map from the operator's points to the operand's frame: u = m·x + t.
            let m = DMat3::from_quat(q.inverse()) / f;
            let t = -(m * o);
            let g = Guard::new(&operand, m, t, f).expect("a compound operand under a similarity");
            let tape = compile(&moved, DVec3::ZERO).unwrap();
            for _ in 0..4000 {
                let x = (o + DVec3::new(next(), next(), next()) * 8.0).as_vec3();
                let (d, v) = (g.distance(x.x, x.y, x.z), tape.eval(x));
                assert!(d <= v + 1e-5, "guard {d} above the operand's {v} at {x}");
            }
        }
        let m = DMat3::IDENTITY;
        // A primitive (no gain), a per-axis scale (not a similarity) and an operand whose distance
        // may fall below its box's (an intersection) take no guard.
        assert!(Guard::new(&ball.translate(DVec3::X).unwrap(), m, DVec3::ZERO, 1.0).is_none());
        let squashed = DMat3::from_diagonal(DVec3::new(1.0, 0.5, 1.0));
        assert!(Guard::new(&operand, squashed, DVec3::ZERO, 1.0).is_none());
        let cut = ball.intersect(&ball.translate(DVec3::X).unwrap());
        assert!(Guard::new(&cut, m, DVec3::ZERO, 1.0).is_none());
        assert!(Guard::new(&operand, m, DVec3::ZERO, 1.0).is_some());
    }
}
