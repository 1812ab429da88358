//! Finite repetition: a grid of copies of one child evaluated as one leaf, the own cell's copy
//! exactly and the others bounded by their boxes, so a colonnade of a thousand columns costs about
//! one column where copies fit their cells.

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
        self.eval_with(p, |q| L::eval_tape(&self.child, q.x, q.y, q.z))
    }

    /// [`Repeat::eval`] with its gradient: the same operations on [`Dual`] lanes, the child's
    /// gradient from its own tree (the point relative to a copy is the point less a constant,
    /// so the child's gradient there is the gradient by the point).
    pub(super) fn grad<L: GradLane>(&self, p: V3<L>) -> Dual<L> {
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
