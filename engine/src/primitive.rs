//! Distance formulas of the primitives and of the CSG blends, each at the origin of its own frame, written
//! once over a [`Lane`]: `f32` for one point, or [`f32x4`] / [`f32x8`] / [`f32x16`] for four, eight or
//! sixteen points at a time (one per lane).
//!
//! These are the closed forms (after Inigo Quilez's catalogue) that the compiled tape calls; the tests
//! compare them against brute-force distances and check that each is Lipschitz-1.
//!
//! Every [`Lane`] operation is an IEEE operation applied lane by lane (`+ - * /`, `sqrt`, `abs`, negation,
//! comparisons, and `min`/`max` with one fixed NaN rule), evaluated in the same order for both lane types
//! and never fused into an FMA, so a formula evaluated on SIMD lanes gives in every lane *exactly* the
//! bits it gives on that lane's point as `f32`. Points are a [`V3`] of lanes; the formulas also accept a
//! glam [`Vec3`] (see [`Point`]), evaluated with the same `f32` code.

pub use crate::wide16::f32x8x2;
use glam::{Mat3, Vec3};
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Sub};
pub use wide::{f32x16, f32x4, f32x8};

/// A number type the formulas run on: `f32` (one point), or [`f32x4`] / [`f32x8`] / [`f32x16`] (four,
/// eight or sixteen points, one per lane).
///
/// `min` and `max` follow one rule for both types (the x86 `minps`/`maxps` one, which is also glam's
/// `Vec3::min`/`max`): `a.min(b)` is `if a < b { a } else { b }`, so a NaN in either operand gives `b`, and
/// `min(-0.0, 0.0)` is `0.0`. (That differs from `f32::min` only for NaN and signed zeros, and is one
/// instruction instead of four.)
pub trait Lane:
    Copy
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Per-lane truth values: `bool` for `f32`, an all-ones/all-zeros lane mask for [`f32x4`].
    type Mask: Copy + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask>;

    /// `v` in every lane.
    fn splat(v: f32) -> Self;
    /// `if self < o { self } else { o }` per lane.
    fn min(self, o: Self) -> Self;
    /// `if self > o { self } else { o }` per lane.
    fn max(self, o: Self) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    fn cmp_lt(self, o: Self) -> Self::Mask;
    fn cmp_gt(self, o: Self) -> Self::Mask;
    fn cmp_le(self, o: Self) -> Self::Mask;
    fn cmp_ge(self, o: Self) -> Self::Mask;
    /// Per lane, `a` where `m` holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Does `m` hold in every lane?
    fn all(m: Self::Mask) -> bool;
    /// Does `m` hold in some lane?
    fn any(m: Self::Mask) -> bool;
    /// The largest integer not above `self`, per lane (exact).
    fn floor(self) -> Self;
    /// `1 / self` from below, within `2⁻¹⁰` of it, for `self` positive and finite: SIMD lanes use
    /// the approximate reciprocal instruction (relative error below `1.5·2⁻¹²`) scaled down by
    /// `1 − 2⁻¹¹`; `f32` divides (the correctly rounded quotient, within half an ulp).
    fn recip_below(self) -> Self;

    /// `√(x² + y²)`, summed left to right: the formulas' lengths go through this (and
    /// [`Lane::hypot3`]) so that a [`crate::dual::Dual`] can take their derivative in one step
    /// rather than through each square.
    #[inline(always)]
    fn hypot2(x: Self, y: Self) -> Self {
        (x * x + y * y).sqrt()
    }
    /// `√(x² + y² + z²)`, summed left to right (as [`Lane::hypot2`]).
    #[inline(always)]
    fn hypot3(x: Self, y: Self, z: Self) -> Self {
        (x * x + y * y + z * z).sqrt()
    }

    /// `table[i]` per lane, for whole-number lane values `i` (a NaN or out-of-range index reads
    /// `table[0]` or the last entry: a table lookup never fails).
    fn gather(table: &[f32], i: Self) -> Self;

    /// `self` limited to `[lo, hi]`; exactly `f32::clamp` (a NaN stays NaN).
    #[inline(always)]
    fn clamp(self, lo: f32, hi: f32) -> Self {
        Self::splat(hi).min(Self::splat(lo).max(self))
    }
}

impl Lane for f32 {
    type Mask = bool;

    #[inline(always)]
    fn splat(v: f32) -> f32 {
        v
    }
    #[inline(always)]
    fn min(self, o: f32) -> f32 {
        if self < o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn max(self, o: f32) -> f32 {
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn abs(self) -> f32 {
        f32::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn cmp_lt(self, o: f32) -> bool {
        self < o
    }
    #[inline(always)]
    fn cmp_gt(self, o: f32) -> bool {
        self > o
    }
    #[inline(always)]
    fn cmp_le(self, o: f32) -> bool {
        self <= o
    }
    #[inline(always)]
    fn cmp_ge(self, o: f32) -> bool {
        self >= o
    }
    #[inline(always)]
    fn select(m: bool, a: f32, b: f32) -> f32 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn recip_below(self) -> f32 {
        1.0 / self
    }
    #[inline(always)]
    fn floor(self) -> f32 {
        f32::floor(self)
    }
    #[inline(always)]
    fn gather(table: &[f32], i: f32) -> f32 {
        table[(i as usize).min(table.len() - 1)]
    }
}

/// The [`Lane`] impl of a `wide` SIMD float type (every one follows the same rules, see the trait).
macro_rules! simd_lane {
    ($t:ident) => {
        impl Lane for $t {
            type Mask = $t;

            #[inline(always)]
            fn splat(v: f32) -> $t {
                $t::splat(v)
            }
            #[inline(always)]
            fn min(self, o: $t) -> $t {
                // `minps` is exactly `self < o ? self : o`; elsewhere spell it out.
                #[cfg(target_feature = "sse")]
                return self.fast_min(o);
                #[cfg(not(target_feature = "sse"))]
                return self.cmp_lt(o).select(self, o);
            }
            #[inline(always)]
            fn max(self, o: $t) -> $t {
                #[cfg(target_feature = "sse")]
                return self.fast_max(o);
                #[cfg(not(target_feature = "sse"))]
                return self.cmp_gt(o).select(self, o);
            }
            #[inline(always)]
            fn abs(self) -> $t {
                $t::abs(self)
            }
            #[inline(always)]
            fn sqrt(self) -> $t {
                $t::sqrt(self)
            }
            #[inline(always)]
            fn cmp_lt(self, o: $t) -> $t {
                self.simd_lt(o)
            }
            #[inline(always)]
            fn cmp_gt(self, o: $t) -> $t {
                self.simd_gt(o)
            }
            #[inline(always)]
            fn cmp_le(self, o: $t) -> $t {
                self.simd_le(o)
            }
            #[inline(always)]
            fn cmp_ge(self, o: $t) -> $t {
                self.simd_ge(o)
            }
            #[inline(always)]
            fn select(m: $t, a: $t, b: $t) -> $t {
                m.select(a, b)
            }
            #[inline(always)]
            fn all(m: $t) -> bool {
                m.all()
            }
            #[inline(always)]
            fn any(m: $t) -> bool {
                m.any()
            }
            #[inline(always)]
            fn floor(self) -> $t {
                $t::floor(self)
            }
            #[inline(always)]
            fn recip_below(self) -> $t {
                self.recip() * $t::splat(1.0 - 1.0 / 2048.0)
            }
            #[inline(always)]
            fn gather(table: &[f32], i: $t) -> $t {
                $t::new(i.to_array().map(|i| <f32 as Lane>::gather(table, i)))
            }
        }
    };
}

simd_lane!(f32x4);
simd_lane!(f32x8);
simd_lane!(f32x16);
simd_lane!(f32x8x2);

/// A 3-vector of lanes: one point (`V3<f32>`) or four (`V3<f32x4>`, lane `i` of each coordinate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<L> {
    pub x: L,
    pub y: L,
    pub z: L,
}

impl<L: Lane> V3<L> {
    #[inline(always)]
    pub fn new(x: L, y: L, z: L) -> Self {
        V3 { x, y, z }
    }
    /// `v` in every lane.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Self {
        V3::new(L::splat(v.x), L::splat(v.y), L::splat(v.z))
    }
    #[inline(always)]
    pub fn zero() -> Self {
        V3::splat(Vec3::ZERO)
    }
    /// `x·x' + y·y' + z·z'`, summed left to right (as glam does).
    #[inline(always)]
    pub fn dot(self, o: Self) -> L {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn length_squared(self) -> L {
        self.dot(self)
    }
    #[inline(always)]
    pub fn length(self) -> L {
        L::hypot3(self.x, self.y, self.z)
    }
    #[inline(always)]
    pub fn abs(self) -> Self {
        V3::new(self.x.abs(), self.y.abs(), self.z.abs())
    }
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        V3::new(self.x.max(o.x), self.y.max(o.y), self.z.max(o.z))
    }
    #[inline(always)]
    pub fn max_element(self) -> L {
        self.x.max(self.y.max(self.z))
    }
}

impl<L: Lane> Add for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<L: Lane> Sub for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<L: Lane> Mul<L> for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: L) -> Self {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}

/// A 3×3 matrix of lanes, by columns (the same matrix in every lane).
#[derive(Clone, Copy, Debug)]
pub struct M3<L> {
    pub cols: [V3<L>; 3],
}

impl<L: Lane> M3<L> {
    #[inline(always)]
    pub fn splat(m: Mat3) -> Self {
        // (Spelt out: `array::map` over wide lanes can be left as a call per column, see
        // `tape::repeat::by_axis`.)
        M3 {
            cols: [
                V3::splat(m.x_axis),
                V3::splat(m.y_axis),
                V3::splat(m.z_axis),
            ],
        }
    }
}

impl<L: Lane> Mul<V3<L>> for M3<L> {
    type Output = V3<L>;
    /// Column by column, summed left to right (as glam does).
    #[inline(always)]
    fn mul(self, v: V3<L>) -> V3<L> {
        let [a, b, c] = self.cols;
        a * v.x + b * v.y + c * v.z
    }
}

/// What the formulas accept as a point: a [`V3`] of lanes, or a glam [`Vec3`] (one `f32` point).
pub trait Point: Copy {
    type L: Lane;
    fn v3(self) -> V3<Self::L>;
}

impl<L: Lane> Point for V3<L> {
    type L = L;
    #[inline(always)]
    fn v3(self) -> V3<L> {
        self
    }
}

impl Point for Vec3 {
    type L = f32;
    #[inline(always)]
    fn v3(self) -> V3<f32> {
        V3::new(self.x, self.y, self.z)
    }
}

/// `v` in every lane (shorthand inside the formulas).
#[inline(always)]
fn k<L: Lane>(v: f32) -> L {
    L::splat(v)
}

/// Length of `(x, y)`.
#[inline(always)]
fn len2<L: Lane>(x: L, y: L) -> L {
    L::hypot2(x, y)
}

/// Sphere of radius `r`.
#[inline(always)]
pub fn sphere<P: Point>(p: P, r: f32) -> P::L {
    p.v3().length() - k(r)
}

/// Axis-aligned box with half-extents `b`.
#[inline(always)]
pub fn cuboid<P: Point>(p: P, b: Vec3) -> P::L {
    let q = p.v3().abs() - V3::splat(b);
    q.max(V3::zero()).length() + q.max_element().min(k(0.0))
}

/// Box with half-extents `b` and edges rounded by `r`.
#[inline(always)]
pub fn round_box<P: Point>(p: P, b: Vec3, r: f32) -> P::L {
    cuboid(p, b - Vec3::splat(r)) - k(r)
}

/// Half-space `n · p <= h` (`n` unit length).
#[inline(always)]
pub fn plane<P: Point>(p: P, n: Vec3, h: f32) -> P::L {
    V3::splat(n).dot(p.v3()) - k(h)
}

/// Capsule around segment `a`–`b`.
#[inline(always)]
pub fn capsule<P: Point>(p: P, a: Vec3, b: Vec3, r: f32) -> P::L {
    let pa = p.v3() - V3::splat(a);
    let ba = b - a;
    let len2 = ba.length_squared();
    let ba = V3::splat(ba);
    let h = if len2 > 0.0 {
        (pa.dot(ba) / k(len2)).clamp(0.0, 1.0)
    } else {
        k(0.0)
    };
    (pa - ba * h).length() - k(r)
}

/// Capped cylinder along Z.
#[inline(always)]
pub fn cylinder<P: Point>(p: P, r: f32, half_h: f32) -> P::L {
    let p = p.v3();
    let (dx, dy) = (len2(p.x, p.y) - k(r), p.z.abs() - k(half_h));
    dx.max(dy).min(k(0.0)) + len2(dx.max(k(0.0)), dy.max(k(0.0)))
}

/// Infinite cylinder of radius `r` along the axis with index `axis`.
#[inline(always)]
pub fn infinite_cylinder<P: Point>(p: P, axis: usize, r: f32) -> P::L {
    let p = p.v3();
    let (a, b) = match axis {
        0 => (p.y, p.z),
        1 => (p.x, p.z),
        _ => (p.x, p.y),
    };
    len2(a, b) - k(r)
}

/// Torus in the XY plane.
#[inline(always)]
pub fn torus<P: Point>(p: P, major: f32, minor: f32) -> P::L {
    let p = p.v3();
    len2(len2(p.x, p.y) - k(major), p.z) - k(minor)
}

/// Capped cone along Z, radius `r1` at `z = -h` and `r2` at `z = +h` (exact).
#[inline(always)]
pub fn cone<P: Point>(p: P, h: f32, r1: f32, r2: f32) -> P::L {
    let p = p.v3();
    let zero = k(0.0);
    // q = (radial distance, height); k1 = (r2, h); k2 = (r2 - r1, 2h).
    let (qx, qy) = (len2(p.x, p.y), p.z);
    let (k2x, k2y) = (r2 - r1, 2.0 * h);
    let r = P::L::select(qy.cmp_lt(zero), k(r1), k(r2));
    let (cax, cay) = (qx - qx.min(r), qy.abs() - k(h));
    let k2len2 = k2x * k2x + k2y * k2y;
    let (r2, h, k2x, k2y) = (k::<P::L>(r2), k::<P::L>(h), k::<P::L>(k2x), k::<P::L>(k2y));
    let t = (((r2 - qx) * k2x + (h - qy) * k2y) / k(k2len2)).clamp(0.0, 1.0);
    let (cbx, cby) = (qx - r2 + k2x * t, qy - h + k2y * t);
    let s = P::L::select(cbx.cmp_lt(zero) & cay.cmp_lt(zero), k(-1.0), k(1.0));
    s * (cax * cax + cay * cay).min(cbx * cbx + cby * cby).sqrt()
}

/// Polynomial smooth minimum with blend radius `r > 0` (Lipschitz-1: its weights sum to one).
#[inline(always)]
pub fn smooth_min<L: Lane>(a: L, b: L, r: f32) -> L {
    let h = (k::<L>(r) - (a - b).abs()).max(k(0.0)) / k(r);
    a.min(b) - h * h * k(r) * k(0.25)
}

/// The smooth union of `n` operands (`d(i)` the value of operand `i`, in order) with blend radius
/// `r`: [`smooth_min`] of the least two values. That is 1-Lipschitz (the two least of 1-Lipschitz
/// functions are, and the blend's weights sum to one), continuous where operands swap places,
/// exactly [`smooth_min`] of two operands, and an operand farther than the second nearest, or `r`
/// beyond the nearest, changes nothing (what region pruning drops).
#[inline(always)]
pub fn smooth_min_all<L: Lane>(n: usize, r: f32, d: impl Fn(usize) -> L) -> L {
    let inf = k::<L>(f32::INFINITY);
    let (mut m1, mut m2) = (inf, inf);
    for i in 0..n {
        let v = d(i);
        m2 = m2.min(m1.max(v));
        m1 = m1.min(v);
    }
    smooth_min(m1, m2, r)
}

/// Polynomial smooth maximum with blend radius `r > 0`.
#[inline(always)]
pub fn smooth_max<L: Lane>(a: L, b: L, r: f32) -> L {
    -smooth_min(-a, -b, r)
}

/// Distance from `p` to the outside of the box `[lo, hi]` (0 inside). Infinite bounds are allowed.
#[inline(always)]
pub fn box_exterior<P: Point>(p: P, lo: Vec3, hi: Vec3) -> P::L {
    let p = p.v3();
    (V3::splat(lo) - p)
        .max(p - V3::splat(hi))
        .max(V3::zero())
        .length()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lane operations agree bit for bit between `f32` and every lane of `f32x4`, also on the
    /// special values (NaN, signed zeros, infinities) where `min`/`max` rules usually differ.
    #[test]
    fn lane_ops_agree_on_special_values() {
        let vals = [
            f32::NAN,
            -0.0,
            0.0,
            1.0,
            -2.5,
            f32::INFINITY,
            f32::NEG_INFINITY,
            1e-40,
        ];
        let bits4 = |v: f32x4| v.to_array().map(f32::to_bits);
        for &a in &vals {
            for &b in &vals {
                let (a4, b4) = (f32x4::new([a, b, a, b]), f32x4::new([b, a, b, a]));
                let want =
                    |f: fn(f32, f32) -> f32| [f(a, b), f(b, a), f(a, b), f(b, a)].map(f32::to_bits);
                assert_eq!(bits4(Lane::min(a4, b4)), want(Lane::min), "min {a} {b}");
                assert_eq!(bits4(Lane::max(a4, b4)), want(Lane::max), "max {a} {b}");
                assert_eq!(
                    bits4(smooth_min(a4, b4, 0.5)),
                    want(|a, b| smooth_min(a, b, 0.5))
                );
                let sel = <f32x4 as Lane>::select(a4.cmp_lt(b4), a4, b4);
                assert_eq!(bits4(sel), want(|a, b| Lane::select(a < b, a, b)));
            }
            let a4 = f32x4::splat(a);
            assert_eq!(
                bits4(Lane::clamp(a4, 0.0, 1.0)),
                [a.clamp(0.0, 1.0).to_bits(); 4],
                "clamp {a}"
            );
            assert_eq!(bits4(Lane::abs(a4)), [a.abs().to_bits(); 4]);
            assert_eq!(bits4(Lane::sqrt(a4)), [a.sqrt().to_bits(); 4]);
            assert_eq!(bits4(-a4), [(-a).to_bits(); 4]);
        }
        // The 16-lane type: every pair of special values at once, against the scalar rule.
        let pairs: Vec<(f32, f32)> = vals
            .iter()
            .flat_map(|&a| vals.iter().map(move |&b| (a, b)))
            .collect();
        for chunk in pairs.chunks(16) {
            let lanes = |f: &dyn Fn((f32, f32)) -> f32| {
                f32x16::new(std::array::from_fn(|i| f(chunk[i % chunk.len()])))
            };
            let (a16, b16) = (lanes(&|p| p.0), lanes(&|p| p.1));
            let check = |got: f32x16, f: fn(f32, f32) -> f32| {
                let got = got.to_array();
                for i in 0..16 {
                    let (a, b) = chunk[i % chunk.len()];
                    assert_eq!(got[i].to_bits(), f(a, b).to_bits(), "{a} {b}");
                }
            };
            check(Lane::min(a16, b16), Lane::min);
            check(Lane::max(a16, b16), Lane::max);
            check(smooth_min(a16, b16, 0.5), |a, b| smooth_min(a, b, 0.5));
            check(
                <f32x16 as Lane>::select(a16.cmp_lt(b16), a16, b16),
                |a, b| Lane::select(a < b, a, b),
            );
            check(Lane::sqrt(a16), |a, _| a.sqrt());
            check(Lane::clamp(a16, 0.0, 1.0), |a, _| a.clamp(0.0, 1.0));
        }
    }
}
