//! Finite repetition: a grid of copies of one child evaluated as one leaf, the own cell's copy
//! exactly and the others bounded by their boxes, so a colonnade of a thousand columns costs about
//! one column where copies fit their cells.
//!
//! The evaluation is compiled once for each set of axes that hold more than one copy, chosen when
//! the tape is built: most repetitions are rows (columns, arches, windows along a wall) or walls
//! (a facade's windows), and along an axis of one copy there is no cell to find, no neighbour and
//! no range to test. Finding the own cell and the neighbours' gaps along all three axes cost
//! about twice the column itself in a colonnade frame; the forms per set of axes give the same
//! values bit for bit (a test compares them with the run-time form) and took the colonnade's
//! frame at 640x360 from 592.6M to 488.8M instructions (x86-64-v3).

use super::{GradLane, Tape, TapeLane};
use crate::bounds::Aabb32;
use crate::dual::Dual;
use crate::primitive::{self as prim, Lane, V3};
use glam::Vec3;

/// A finite grid of copies of one child.
pub(super) struct Repeat {
    pub(super) spacing: Vec3,
    /// Copies per axis.
    pub(super) count: [i32; 3],
    /// Centre of copy `k` along axis `i` is `(k - mid[i]) * spacing[i]`.
    pub(super) mid: Vec3,
    pub(super) child: Tape,
    /// The child's (finite) box in its own frame, and as centre and half-extent.
    pub(super) child_box: Aabb32,
    pub(super) box_centre: Vec3,
    pub(super) box_half: Vec3,
    /// The child's distance is never below its box's signed distance
    /// ([`crate::bounds::distance_above_bounds`]): a copy's value is the child's, without the box's maximum.
    pub(super) child_tight: bool,
    /// Per axis, how many cells beyond its own a copy's box reaches (0 when copies fit their cells).
    pub(super) reach: [i32; 3],
    /// The axes of more than one copy, bit `i` for axis `i` (a row of columns has one, a wall
    /// of windows two), or [`ANY`] to find them at run time.
    pub(super) axes: usize,
}

/// [`Repeat::eval_with`]'s axes parameter that tests each axis' count at run time.
const ANY: usize = 8;

/// The axes along which a repetition of `count` copies has more than one, as bits.
pub(super) fn axes_of(count: &[u32; 3]) -> usize {
    #[cfg(test)]
    if tests::GENERAL.get() {
        return ANY;
    }
    (0..3).filter(|&i| count[i] > 1).fold(0, |m, i| m | 1 << i)
}

/// `$f::<L, M>` for the repetition's axes `M` known at compile time.
macro_rules! by_axes {
    ($rep:expr, $f:ident, $l:ty, $($arg:expr),*) => {
        match $rep.axes {
            0 => $rep.$f::<$l, 0>($($arg),*),
            1 => $rep.$f::<$l, 1>($($arg),*),
            2 => $rep.$f::<$l, 2>($($arg),*),
            3 => $rep.$f::<$l, 3>($($arg),*),
            4 => $rep.$f::<$l, 4>($($arg),*),
            5 => $rep.$f::<$l, 5>($($arg),*),
            6 => $rep.$f::<$l, 6>($($arg),*),
            7 => $rep.$f::<$l, 7>($($arg),*),
            _ => $rep.$f::<$l, ANY>($($arg),*),
        }
    };
}

/// Most neighbouring cells a copy of a repetition may overlap, per axis.
pub const MAX_REPEAT_OVERLAP: i32 = 8;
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
    pub(super) fn eval<L: TapeLane>(&self, p: V3<L>) -> L {
        let child = |q: V3<L>| L::eval_tape(&self.child, q.x, q.y, q.z);
        by_axes!(self, eval_with, L, p, child)
    }

    /// [`Repeat::eval`] with its gradient: the same operations on [`Dual`] lanes, the child's
    /// gradient from its own tree (the point relative to a copy is the point less a constant,
    /// so the child's gradient there is the gradient by the point).
    pub(super) fn grad<L: GradLane>(&self, p: V3<L>) -> Dual<L> {
        let child = |q: V3<Dual<L>>| self.child.gradient_lanes(V3::new(q.x.v, q.y.v, q.z.v));
        let p = Dual::point(p);
        by_axes!(self, eval_with, Dual<L>, p, child)
    }

    /// [`Repeat::eval`] on any lane type, the child evaluated by `child`, for the repetition's
    /// axes `M` ([`Repeat::axes`]; [`ANY`]: tested at run time). Along an axis of one copy
    /// nothing is computed: there the own cell is 0 and `mid` is 0, so the point relative to the
    /// copy is `p − (0 + 0 − 0) · spacing = p` exactly (the sum is `+0` whatever the sign of the
    /// clamped cell, and `p − (+0) = p` for every `p`, `−0` included), and the copy is real.
    /// Along the others the own copy is real (its cell is clamped into the row) and a neighbour
    /// can only fall off the end it lies toward. So every `M` gives the values of the run-time
    /// form bit for bit at every finite point, without its per-axis work.
    #[inline(always)]
    fn eval_with<L: Lane, const M: usize>(&self, p: V3<L>, child: impl Fn(V3<L>) -> L) -> L {
        let k = L::splat;
        let pa = [p.x, p.y, p.z];
        let inf = k(f32::INFINITY);
        // Axes of more than one copy.
        let many = |i: usize| {
            if M == ANY {
                self.count[i] > 1
            } else {
                M >> i & 1 == 1
            }
        };
        // The own cell per axis, as a float index in 0..count (the nearest copy's centre).
        let own: [L; 3] = by_axis(|i| {
            if M != ANY && !many(i) {
                return k(0.0);
            }
            let c = (pa[i] / k(self.spacing[i]) + k(self.mid[i]) + k(0.5)).floor();
            c.clamp(0.0, (self.count[i] - 1) as f32)
        });
        // Point relative to the copy at `own + o` along axis `i`.
        let rel = |i: usize, o: i32| {
            if M != ANY && !many(i) {
                return pa[i];
            }
            pa[i] - (own[i] + k(o as f32) - k(self.mid[i])) * k(self.spacing[i])
        };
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
            let g = (k(self.child_box.lo[i]) - x)
                .max(x - k(self.child_box.hi[i]))
                .max(k(0.0));
            if M != ANY && !many(i) {
                return g;
            }
            let cell = own[i] + k(o as f32);
            let (low, high) = (
                cell.cmp_ge(k(0.0)),
                cell.cmp_le(k((self.count[i] - 1) as f32)),
            );
            // The own cell is clamped into the row, so its copy is real and a neighbour can only
            // fall off the end it lies toward (tested at run time in the reference form).
            let real = match o.signum() {
                _ if M == ANY => low & high,
                0 => return g,
                -1 => low,
                _ => high,
            };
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
            if many(i) {
                [gap(i, -1), g, gap(i, 1)]
            } else {
                [inf, g, inf]
            }
        });
        let least2: [L; 3] = by_axis(|i| {
            if many(i) && self.reach[i] > 0 {
                return k(0.0);
            }
            if M != ANY && !many(i) {
                // (No neighbours: the own gap, the least of `[inf, g, inf]`.)
                return near[i][1] * near[i][1];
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
            for i in (0..3).filter(|&i| many(i)) {
                let g = near[i][0].min(near[i][2]);
                beyond2 = beyond2.min(floor2(i, g * g));
            }
            if L::all(best.cmp_le(beyond2.sqrt())) {
                return best;
            }
        }
        // Copies within `w` cells of the own one per axis (w = reach + 1, or 0 along an axis with
        // a single copy, which has no neighbours).
        let w = by_axis(|i| if many(i) { self.reach[i] + 1 } else { 0 });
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
        for i in (0..3).filter(|&i| many(i)) {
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
pub(super) fn by_axis<T>(f: impl Fn(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

/// The copies of a repetition at offsets within `w` of the own copy per axis (`N` at least
/// `2·max(w) + 1`), other than the own one: `best` lowered to the exact value of each whose box
/// contains the point, and the least squared distance to the boxes of the others (infinite if
/// none), from their per-axis gaps (`gap(axis, offset)`).
#[inline(always)]
pub(super) fn near_copies<L: Lane, const N: usize>(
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

#[cfg(test)]
mod tests {
    use crate::primitive::{f32x16, f32x4, V3};
    use crate::reach::Ray;
    use crate::shape::Shape;
    use crate::tape::{compile, Tape};
    use glam::{DVec3, Vec3};
    use proptest::prelude::Rng;
    use proptest::test_runner::{RngAlgorithm, TestRng};
    use std::cell::Cell;

    thread_local! {
        /// Compile every repetition in the run-time form (the reference for the others).
        pub(super) static GENERAL: Cell<bool> = const { Cell::new(false) };
    }

    fn general(s: &Shape) -> Tape {
        GENERAL.set(true);
        let t = compile(s, DVec3::ZERO).unwrap();
        GENERAL.set(false);
        t
    }

    /// Each repetition gets the form of its own axes, and the reference the run-time one.
    #[test]
    fn a_repetition_is_compiled_for_its_axes() {
        let axes = super::axes_of;
        assert_eq!(axes(&[1, 1, 1]), 0);
        assert_eq!(axes(&[14, 1, 1]), 1);
        assert_eq!(axes(&[1, 3, 2]), 6);
        assert_eq!(axes(&[13, 1, 3]), 5);
        assert_eq!(axes(&[2, 2, 2]), 7);
        GENERAL.set(true);
        assert_eq!(axes(&[14, 1, 1]), super::ANY);
        GENERAL.set(false);
    }

    /// Repetitions along every set of axes (rows, walls, grids), of copies that fit their cells
    /// and of copies that reach into their neighbours', of a child whose distance is above its
    /// box's and of one whose is not: the form for their axes gives the run-time form's values,
    /// reaches and gradients bit for bit, on one lane, four and sixteen, in and around the copies
    /// (inside overlapping ones) and beyond the last ones.
    #[test]
    fn each_set_of_axes_is_the_general_repetition_bit_for_bit() {
        let ball = Shape::sphere(0.4).unwrap();
        let blend = Shape::cuboid(Vec3::new(0.3, 0.5, 0.2))
            .unwrap()
            .smooth_union(
                &Shape::sphere(0.35)
                    .unwrap()
                    .translate(DVec3::new(0.2, 0.1, 0.3))
                    .unwrap(),
                0.2,
            )
            .unwrap();
        let wide = Shape::cuboid(Vec3::new(1.3, 0.4, 0.6)).unwrap();
        let mut forms = 0;
        for child in [&ball, &blend, &wide] {
            for axes in 0..8usize {
                let count: [u32; 3] =
                    std::array::from_fn(|i| if axes >> i & 1 == 1 { 4 + i as u32 } else { 1 });
                let spacing = Vec3::new(1.1, 1.3, 0.9);
                let s = child.repeat(spacing, count).unwrap();
                let (form, gen) = (compile(&s, DVec3::ZERO).unwrap(), general(&s));
                forms += 1;
                let mut rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
                let mut next = || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32;
                let mid = Vec3::from_array(count.map(|n| (n as f32 - 1.0) * 0.5));
                for i in 0..3000 {
                    let u = Vec3::new(next(), next(), next());
                    // Half anywhere around the copies, half near one of them (inside the
                    // overlapping ones' boxes).
                    let p = if i % 2 == 0 {
                        u * Vec3::new(9.0, 11.0, 9.0) - Vec3::new(4.5, 5.5, 4.5)
                    } else {
                        let cell = Vec3::from_array(std::array::from_fn(|a| {
                            (next() * count[a] as f32).floor()
                        }));
                        (cell - mid) * spacing + (u - Vec3::splat(0.5)) * 1.4
                    };
                    assert_eq!(form.eval(p).to_bits(), gen.eval(p).to_bits(), "{p}");
                    let d = Vec3::new(next(), next(), next()) - Vec3::splat(0.5);
                    let dir = d.normalize_or(Vec3::X);
                    let (c0, c1) = (0.01 * next(), 0.01 * next());
                    let ray = Ray::new(V3::new(dir.x, dir.y, dir.z), c0, c1);
                    let ((vr, rr), (vg, rg)) = (form.reach(p, &ray), gen.reach(p, &ray));
                    assert_eq!(
                        (vr.to_bits(), rr.to_bits()),
                        (vg.to_bits(), rg.to_bits()),
                        "{p}"
                    );
                    let bits4 = |v: f32x4| v.to_array().map(f32::to_bits);
                    let bits16 = |v: f32x16| v.to_array().map(f32::to_bits);
                    let x = f32x4::new([p.x, p.x + 0.3, p.x - 0.7, -p.x]);
                    let y = f32x4::new([p.y, -p.y, p.y + 0.2, p.y - 0.4]);
                    let z = f32x4::new([p.z, p.z + 0.5, -p.z, p.z - 0.1]);
                    assert_eq!(bits4(form.eval4(x, y, z)), bits4(gen.eval4(x, y, z)), "{p}");
                    let (dr, dg) = (
                        form.gradient_lanes(V3::new(x, y, z)),
                        gen.gradient_lanes(V3::new(x, y, z)),
                    );
                    for (a, b) in [
                        (dr.v, dg.v),
                        (dr.g.x, dg.g.x),
                        (dr.g.y, dg.g.y),
                        (dr.g.z, dg.g.z),
                    ] {
                        assert_eq!(bits4(a), bits4(b), "gradient at {p}");
                    }
                    let w = |a: f32, d: f32| f32x16::new(std::array::from_fn(|j| a + d * j as f32));
                    let (x, y, z) = (w(p.x, 0.13), w(p.y, -0.07), w(p.z, 0.05));
                    assert_eq!(
                        bits16(form.eval16(x, y, z)),
                        bits16(gen.eval16(x, y, z)),
                        "{p}"
                    );
                }
            }
        }
        assert_eq!(forms, 24);
    }
}
