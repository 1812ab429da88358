//! The primitives' distance formulas with their gradients, written out where the primitive is
//! common and its gradient short (sphere, box, cylinders): each returns the formula's value, bit
//! for bit as [`crate::primitive`] computes it, with its gradient (the one [`Dual`] lanes give it
//! wherever the formula is smooth) for a fraction of the operations (no derivative is carried
//! through a constant, and a box's gradient is one face's axis or one direction, not three
//! coordinates' worth of selections).
//! The other primitives run their formula on [`Dual`] lanes (see [`Dual::point`]).
//!
//! Where a formula has a kink, the gradient is one side's: the side the value takes, and on a
//! box's or capped cylinder's surface (where no side is outside) the nearest face's; where it
//! has no direction (a sphere's centre, a cylinder's axis), it is zero.

use crate::dual::{inverse, Dual};
use crate::primitive::{self as prim, Lane, V3};
use glam::Vec3;

/// Per lane, the derivative of `|v|`: −1 where `v < 0`, else 1 (as [`Dual`]'s `abs`).
#[inline(always)]
fn sign<L: Lane>(v: L) -> L {
    L::select(v.cmp_lt(L::splat(0.0)), L::splat(-1.0), L::splat(1.0))
}

/// `1` where `m` holds, else `0`.
#[inline(always)]
fn one_if<L: Lane>(m: L::Mask) -> L {
    L::select(m, L::splat(1.0), L::splat(0.0))
}

/// [`prim::sphere`] with its gradient.
#[inline(always)]
pub fn sphere<L: Lane>(q: V3<L>, r: f32) -> Dual<L> {
    let l = q.length();
    Dual {
        v: l - L::splat(r),
        g: q * inverse(l),
    }
}

/// [`prim::cuboid`] with its gradient: outside, the direction from the box's nearest point;
/// inside or on it, the axis of the nearest face (the one `max_element` takes, ties to the
/// later axis).
#[inline(always)]
pub fn cuboid<L: Lane>(p: V3<L>, b: Vec3) -> Dual<L> {
    let zero = L::splat(0.0);
    let q = p.abs() - V3::splat(b);
    let m = q.max(V3::zero());
    let l = m.length();
    let v = l + q.max_element().min(zero);
    // `max_element` is `x.max(y.max(z))`: x where it is above the larger of y and z.
    let (yz, x_wins) = (q.y.cmp_gt(q.z), q.x.cmp_gt(q.y.max(q.z)));
    let face = V3::new(
        one_if::<L>(x_wins),
        L::select(x_wins, zero, one_if::<L>(yz)),
        L::select(x_wins | yz, zero, L::splat(1.0)),
    );
    let out = l.cmp_gt(zero);
    let inv = L::splat(1.0) / l;
    let axis = |m: L, f: L, p: L| L::select(out, m * inv, f) * sign(p);
    Dual {
        v,
        g: V3::new(
            axis(m.x, face.x, p.x),
            axis(m.y, face.y, p.y),
            axis(m.z, face.z, p.z),
        ),
    }
}

/// [`prim::round_box`] with its gradient.
#[inline(always)]
pub fn round_box<L: Lane>(p: V3<L>, b: Vec3, r: f32) -> Dual<L> {
    let d = cuboid(p, b - Vec3::splat(r));
    Dual {
        v: d.v - L::splat(r),
        g: d.g,
    }
}

/// [`prim::infinite_cylinder`] with its gradient.
#[inline(always)]
pub fn infinite_cylinder<L: Lane>(p: V3<L>, axis: usize, r: f32) -> Dual<L> {
    let zero = L::splat(0.0);
    let (a, b) = match axis {
        0 => (p.y, p.z),
        1 => (p.x, p.z),
        _ => (p.x, p.y),
    };
    let l = L::hypot2(a, b);
    let inv = inverse(l);
    let (ga, gb) = (a * inv, b * inv);
    Dual {
        v: l - L::splat(r),
        g: match axis {
            0 => V3::new(zero, ga, gb),
            1 => V3::new(ga, zero, gb),
            _ => V3::new(ga, gb, zero),
        },
    }
}

/// [`prim::cylinder`] (capped, along Z) with its gradient: outside, the direction from the
/// nearest point of the rim's profile; inside or on it, the side or cap that is nearest.
#[inline(always)]
pub fn cylinder<L: Lane>(p: V3<L>, r: f32, half_h: f32) -> Dual<L> {
    let zero = L::splat(0.0);
    let l = L::hypot2(p.x, p.y);
    let (dx, dy) = (l - L::splat(r), p.z.abs() - L::splat(half_h));
    let (ox, oy) = (dx.max(zero), dy.max(zero));
    let lo = L::hypot2(ox, oy);
    let v = dx.max(dy).min(zero) + lo;
    // The derivatives by `dx` (the radial distance) and `dy` (the height).
    let (out, side) = (lo.cmp_gt(zero), dx.cmp_gt(dy));
    let inv = L::splat(1.0) / lo;
    let cx = L::select(out, ox * inv, one_if::<L>(side));
    let cy = L::select(out, oy * inv, L::select(side, zero, L::splat(1.0)));
    let radial = inverse(l) * cx;
    Dual {
        v,
        g: V3::new(p.x * radial, p.y * radial, sign(p.z) * cy),
    }
}

/// [`prim::capsule`] with its gradient, on [`Dual`] lanes.
#[inline(always)]
pub fn capsule<L: Lane>(q: V3<L>, a: Vec3, b: Vec3, r: f32) -> Dual<L> {
    prim::capsule(Dual::point(q), a, b, r)
}

/// [`prim::torus`] with its gradient, on [`Dual`] lanes.
#[inline(always)]
pub fn torus<L: Lane>(q: V3<L>, major: f32, minor: f32) -> Dual<L> {
    prim::torus(Dual::point(q), major, minor)
}

/// [`prim::cone`] with its gradient, on [`Dual`] lanes.
#[inline(always)]
pub fn cone<L: Lane>(q: V3<L>, h: f32, r1: f32, r2: f32) -> Dual<L> {
    prim::cone(Dual::point(q), h, r1, r2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitive::f32x8;

    /// Points around and inside a unit-ish shape, on and off the axes and the diagonals.
    fn points() -> Vec<Vec3> {
        let mut out = Vec::new();
        let vals = [-1.7, -1.0, -0.6, -0.25, 0.0, 0.3, 0.5, 0.9, 1.0, 1.4];
        for &x in &vals {
            for &y in &vals {
                for &z in &vals {
                    out.push(Vec3::new(x, y + 0.013 * x, z - 0.007 * y));
                }
            }
        }
        out
    }

    /// Each written-out gradient: its value equals the formula's bit for bit, and so does the
    /// formula's on [`Dual`] lanes; eight lanes equal `f32` bit for bit; and both gradients agree
    /// with a central difference wherever the formula is smooth over it (its one-sided
    /// differences agree), which most of the points are.
    fn check(
        name: &str,
        plain: impl Fn(V3<f32>) -> f32,
        written: impl Fn(V3<f32>) -> Dual<f32>,
        dual: impl Fn(V3<Dual<f32>>) -> Dual<f32>,
        lanes: impl Fn(V3<f32x8>) -> Dual<f32x8>,
    ) {
        let pts = points();
        let mut smooth = 0;
        for (i, p) in pts.iter().enumerate() {
            let q = V3::new(p.x, p.y, p.z);
            let w = written(q);
            assert_eq!(w.v.to_bits(), plain(q).to_bits(), "{name} value at {p}");
            let d = dual(Dual::point(q));
            assert_eq!(d.v.to_bits(), w.v.to_bits(), "{name} dual value at {p}");
            // A central difference, where the formula is smooth over it (the two one-sided
            // differences agree).
            let h = 1e-3;
            let f = |p: Vec3| plain(V3::new(p.x, p.y, p.z)) as f64;
            let mut fd = [0.0; 3];
            let mut ok = true;
            for (a, e) in [Vec3::X, Vec3::Y, Vec3::Z].into_iter().enumerate() {
                let (fp, f0, fm) = (f(*p + e * h), f(*p), f(*p - e * h));
                let (fwd, back) = ((fp - f0) / h as f64, (f0 - fm) / h as f64);
                ok &= (fwd - back).abs() < 1e-2;
                fd[a] = (fp - fm) / (2.0 * h as f64);
            }
            if ok {
                smooth += 1;
                for (a, (gw, gd)) in [(w.g.x, d.g.x), (w.g.y, d.g.y), (w.g.z, d.g.z)]
                    .into_iter()
                    .enumerate()
                {
                    assert!(
                        (gw as f64 - fd[a]).abs() < 2e-2,
                        "{name} at {p}: {gw} vs {fd:?}"
                    );
                    assert!((gd as f64 - fd[a]).abs() < 2e-2, "{name} dual at {p}: {gd}");
                }
            }
            // Eight lanes at once equal `f32` bit for bit.
            if i % 8 == 0 && i + 8 <= pts.len() {
                let lane =
                    |c: fn(&Vec3) -> f32| f32x8::new(std::array::from_fn(|k| c(&pts[i + k])));
                let got = lanes(V3::new(lane(|p| p.x), lane(|p| p.y), lane(|p| p.z)));
                for k in 0..8 {
                    let p = pts[i + k];
                    let one = written(V3::new(p.x, p.y, p.z));
                    let at = |v: f32x8| v.to_array()[k].to_bits();
                    assert_eq!(at(got.v), one.v.to_bits(), "{name} lanes at {p}");
                    assert_eq!(at(got.g.x), one.g.x.to_bits(), "{name} lanes at {p}");
                    assert_eq!(at(got.g.y), one.g.y.to_bits(), "{name} lanes at {p}");
                    assert_eq!(at(got.g.z), one.g.z.to_bits(), "{name} lanes at {p}");
                }
            }
        }
        assert!(smooth > pts.len() / 2, "{name}: {smooth} smooth points");
    }

    /// [`check`] of the formula `$prim` and its written-out gradient `$written`, with the
    /// parameters after the point (the formula runs on `f32` and on [`Dual`] lanes, the gradient
    /// on `f32` and on eight lanes).
    macro_rules! check {
        ($name:expr, $prim:path, $written:path, $($arg:expr),*) => {
            check(
                $name,
                |q| $prim(q, $($arg),*),
                |q| $written(q, $($arg),*),
                |q| $prim(q, $($arg),*),
                |q| $written(q, $($arg),*),
            )
        };
    }

    #[test]
    fn written_out_gradients_match_their_formulas_and_differences() {
        let b = Vec3::new(0.8, 0.5, 1.1);
        check!("sphere", prim::sphere, sphere, 0.9);
        check!("box", prim::cuboid, cuboid, b);
        check!("round box", prim::round_box, round_box, b, 0.2);
        for axis in 0..3 {
            check!(
                "infinite cylinder",
                prim::infinite_cylinder,
                infinite_cylinder,
                axis,
                0.7
            );
        }
        check!("cylinder", prim::cylinder, cylinder, 0.7, 0.6);
        let (a, c) = (Vec3::new(-0.3, 0.1, -0.5), Vec3::new(0.4, -0.2, 0.6));
        check!("capsule", prim::capsule, capsule, a, c, 0.3);
        check!("torus", prim::torus, torus, 0.8, 0.25);
        check!("cone", prim::cone, cone, 0.7, 0.6, 0.2);
    }
}
