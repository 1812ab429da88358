//! The SIMD lane types the marcher traces pixel packets with, and what it needs of them beyond a
//! distance formula's [`Lane`] operations: building lanes per ray, reading them back, masks as
//! bits, the least lane, and a field scan that skips idle lanes.
//!
//! Three widths: [`f32x4`] for up to four pixels (a 2x2 quad, a patch's corners), [`f32x8`] for up
//! to eight and [`f32x16`] for up to sixteen (a 4x4 quad, the corners of four child patches). Every
//! lane evaluated counts as an evaluation, so the marcher picks the narrowest type that holds a
//! packet; as its rays finish, [`Packet::scan_active`] evaluates only the halves (down to quarters
//! of four lanes) that still hold an active ray, without moving rays between lanes.

use super::shade::ShadeLane;
use crate::field::{Field, FieldLane, Local};
use crate::primitive::{f32x16, f32x4, f32x8, Lane, V3};
use crate::reach::Ray;

/// Most pixels one packet traces.
pub const MAX_LANES: usize = 16;

/// A lane type packets are traced with (its masks are lanes of all-one or all-zero bits).
pub trait Packet:
    FieldLane<Who = Self>
    + Lane<Mask = Self>
    + ShadeLane
    + std::ops::Not<Output = Self>
    + std::ops::BitAnd<Output = Self>
    + std::ops::BitOr<Output = Self>
{
    /// Lanes.
    const N: usize;
    /// The lanes as an array.
    type Lanes: AsRef<[f32]>;
    /// Lane `k` is `a[k]` (`a` holds at least `N` values).
    fn load(a: &[f32]) -> Self;
    fn lanes(self) -> Self::Lanes;
    /// Bit `k` is set where lane `k` of the mask holds.
    fn bitmask(self) -> u32;
    /// The mask holding in lane `k` where bit `k` of `bits` is set (the inverse of
    /// [`Packet::bitmask`]).
    #[inline(always)]
    fn from_bitmask(bits: u32) -> Self {
        let lanes: [f32; MAX_LANES] = std::array::from_fn(|k| (bits >> k & 1) as f32);
        Self::load(&lanes).cmp_gt(Self::splat(0.5))
    }
    /// The lanes as integers, truncated toward zero (each lane must be in `i32` range).
    fn trunc_lanes(self) -> Self::Ints;
    /// Integer lanes.
    type Ints: AsRef<[i32]>;
    /// The least lane, by [`Lane::min`].
    fn min_lane(self) -> f32;
    /// `self == o` per lane.
    fn cmp_eq(self, o: Self) -> Self;
    /// The gradient of object `who`'s field at the lanes of `p` ([`Field::gradient`]; sixteen
    /// lanes take it as two halves of eight).
    fn gradient(field: &Field, p: V3<Self>, who: Local) -> V3<Self>;
    /// [`Field::scan_reach`] at the lanes of `p` (with `ray`, the reach too; else the distance
    /// again), skipping each half of the lanes whose bits in `active` are all clear (those lanes
    /// hold no value then, and reach 0; with no bit set, the first four lanes are evaluated):
    /// distance, object, reach and the lanes evaluated.
    fn scan_active(
        field: &Field,
        p: V3<Self>,
        ray: Option<&Ray<Self>>,
        list: &[Local],
        active: u32,
    ) -> (Self, Self, Self, u64);
    /// [`Field::scan_below`] at the lanes of `p`, skipping halves of the lanes as
    /// [`Packet::scan_active`] does: `min(distance, cap)` and the lanes evaluated.
    fn scan_below(
        field: &Field,
        p: V3<Self>,
        list: &[Local],
        cap: Self,
        active: u32,
    ) -> (Self, u64);
}

/// [`Packet::scan_active`] and [`Packet::min_lane`] for a type of two halves of type `$h` (`$n`
/// lanes each): a half whose lanes are all inactive is not evaluated, and the least lane is the
/// least of the halves' lane minima (a tree of SIMD minima instead of a chain of sixteen scalar
/// ones: `proc:1` `cone` 0.89–0.96x frame time).
macro_rules! halves {
    ($t:ident, $h:ident, $n:expr) => {
        #[inline(always)]
        fn min_lane(self) -> f32 {
            let [lo, hi]: [$h; 2] = bytemuck::cast(self);
            Lane::min(lo, hi).min_lane()
        }

        #[inline(always)]
        fn scan_active(
            field: &Field,
            p: V3<$t>,
            ray: Option<&Ray<$t>>,
            list: &[Local],
            active: u32,
        ) -> ($t, $t, $t, u64) {
            let mask = (1u32 << $n) - 1;
            let (lo, hi) = (active & mask != 0, (active >> $n) & mask != 0);
            if lo && hi {
                let (d, who, r) = field.scan_reach(p, ray, list);
                return (d, who, r, 2 * $n);
            }
            let half = |v: $t| -> [$h; 2] { bytemuck::cast(v) };
            let k = usize::from(hi);
            let p = V3::new(half(p.x)[k], half(p.y)[k], half(p.z)[k]);
            let ray = ray.map(|r| r.map(|v| half(v)[k]));
            let (d, who, r, evaluated) =
                $h::scan_active(field, p, ray.as_ref(), list, active >> (k * $n));
            let none = $h::splat(f32::INFINITY);
            let zero = $h::splat(0.0);
            let (d, who, r) = if hi {
                ([none, d], [none, who], [zero, r])
            } else {
                ([d, none], [who, none], [r, zero])
            };
            (
                bytemuck::cast(d),
                bytemuck::cast(who),
                bytemuck::cast(r),
                evaluated,
            )
        }

        #[inline(always)]
        fn scan_below(field: &Field, p: V3<$t>, list: &[Local], cap: $t, active: u32) -> ($t, u64) {
            let mask = (1u32 << $n) - 1;
            let (lo, hi) = (active & mask != 0, (active >> $n) & mask != 0);
            if lo && hi {
                return (field.scan_below(p, list, cap), 2 * $n);
            }
            let half = |v: $t| -> [$h; 2] { bytemuck::cast(v) };
            let k = usize::from(hi);
            let p = V3::new(half(p.x)[k], half(p.y)[k], half(p.z)[k]);
            let (d, evaluated) = $h::scan_below(field, p, list, half(cap)[k], active >> (k * $n));
            let none = $h::splat(f32::INFINITY);
            let d = if hi { [none, d] } else { [d, none] };
            (bytemuck::cast(d), evaluated)
        }
    };
}

/// The items of a [`Packet`] impl that are the same for every width: `$t` of `$n` lanes.
macro_rules! packet_common {
    ($t:ident, $n:expr) => {
        const N: usize = $n;
        type Lanes = [f32; $n];
        #[inline(always)]
        fn load(a: &[f32]) -> $t {
            let a: [f32; $n] = a[..$n].try_into().expect("N lanes");
            $t::new(a)
        }
        #[inline(always)]
        fn lanes(self) -> [f32; $n] {
            self.to_array()
        }
        #[inline(always)]
        fn bitmask(self) -> u32 {
            self.to_bitmask() as u32
        }
        type Ints = [i32; $n];
        #[inline(always)]
        fn trunc_lanes(self) -> [i32; $n] {
            self.fast_trunc_int().to_array()
        }
        #[inline(always)]
        fn cmp_eq(self, o: $t) -> $t {
            self.simd_eq(o)
        }
    };
}

impl Packet for f32x4 {
    packet_common!(f32x4, 4);

    #[inline(always)]
    fn gradient(field: &Field, p: V3<f32x4>, who: Local) -> V3<f32x4> {
        field.gradient(p, who).g
    }

    #[inline(always)]
    fn scan_active(
        field: &Field,
        p: V3<f32x4>,
        ray: Option<&Ray<f32x4>>,
        list: &[Local],
        _: u32,
    ) -> (f32x4, f32x4, f32x4, u64) {
        let (d, who, r) = field.scan_reach(p, ray, list);
        (d, who, r, 4)
    }

    #[inline(always)]
    fn scan_below(field: &Field, p: V3<f32x4>, list: &[Local], cap: f32x4, _: u32) -> (f32x4, u64) {
        (field.scan_below(p, list, cap), 4)
    }

    #[inline(always)]
    fn min_lane(self) -> f32 {
        let [a, b, c, d] = self.to_array();
        Lane::min(Lane::min(a, b), Lane::min(c, d))
    }
}

impl Packet for f32x8 {
    packet_common!(f32x8, 8);

    #[inline(always)]
    fn gradient(field: &Field, p: V3<f32x8>, who: Local) -> V3<f32x8> {
        field.gradient(p, who).g
    }
    halves!(f32x8, f32x4, 4);
}

impl Packet for f32x16 {
    packet_common!(f32x16, 16);

    #[inline(always)]
    fn gradient(field: &Field, p: V3<f32x16>, who: Local) -> V3<f32x16> {
        let half = |v: f32x16| -> [f32x8; 2] { bytemuck::cast(v) };
        let (x, y, z) = (half(p.x), half(p.y), half(p.z));
        // (Two calls spelt out: `array::map` over wide lanes can be left as a call per element.)
        let lo = field.gradient(V3::new(x[0], y[0], z[0]), who).g;
        let hi = field.gradient(V3::new(x[1], y[1], z[1]), who).g;
        V3::new(
            bytemuck::cast([lo.x, hi.x]),
            bytemuck::cast([lo.y, hi.y]),
            bytemuck::cast([lo.z, hi.z]),
        )
    }
    halves!(f32x16, f32x8, 8);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Environment, Scene, Shape};
    use glam::{DVec3, Vec3};

    /// Lanes a scan of `active` on `n` lanes evaluates: a half with no active lane is skipped,
    /// down to four lanes.
    fn evaluated(active: u32, n: u32) -> u64 {
        let half = n / 2;
        let mask = (1 << half) - 1;
        match (active & mask != 0, (active >> half) & mask != 0) {
            _ if n == 4 => 4,
            (true, true) => n as u64,
            (false, true) => evaluated(active >> half, half),
            _ => evaluated(active, half),
        }
    }

    fn check<L: Packet>(field: &Field, list: &[Local]) {
        let coord = |c: usize| {
            let a: [f32; MAX_LANES] = std::array::from_fn(|k| (k * (c + 2)) as f32 * 0.37 - 2.0);
            L::load(&a)
        };
        let p = V3::new(coord(0), coord(1), coord(2));
        let u = glam::Vec3::new(0.3, -0.8, 0.5).normalize();
        let ray = Ray::new(
            V3::new(L::splat(u.x), L::splat(u.y), L::splat(u.z)),
            L::splat(0.01),
            L::splat(0.001),
        );
        // Without a ray (the distance alone) and with one (distance and reach).
        for ray in [None, Some(&ray)] {
            let (want, want_who, want_r) = field.scan_reach(p, ray, list);
            let all = (1u32 << L::N) - 1;
            for active in (1..=all)
                .step_by(7)
                .chain([1, 1 << (L::N - 1), 0b11 << 3, all])
            {
                let (d, who, r, lanes) = L::scan_active(field, p, ray, list, active);
                assert_eq!(lanes, evaluated(active, L::N as u32), "{active:#b}");
                for k in (0..L::N).filter(|k| active >> k & 1 != 0) {
                    let lane = |v: L| v.lanes().as_ref()[k].to_bits();
                    let at = format!("{} lanes, {active:#b}, lane {k}", L::N);
                    assert_eq!(lane(d), lane(want), "{at}");
                    assert_eq!(lane(who), lane(want_who), "{at}");
                    assert_eq!(lane(r), lane(want_r), "{at}");
                }
            }
        }
        // Capped: `min(distance, cap)` bit for bit, for caps below, near and above the values.
        let (want, _) = field.scan(p, list);
        for scale in [0.0, 0.5, 1.0, 2.0] {
            let cap = L::load(&std::array::from_fn::<f32, MAX_LANES, _>(|k| {
                0.1 + scale * (k % 5) as f32
            }));
            let all = (1u32 << L::N) - 1;
            for active in [1, 1 << (L::N - 1), 0b11 << 3, all] {
                let (d, lanes) = L::scan_below(field, p, list, cap, active);
                assert_eq!(lanes, evaluated(active, L::N as u32), "{active:#b}");
                for k in (0..L::N).filter(|k| active >> k & 1 != 0) {
                    let lane = |v: L| v.lanes().as_ref()[k];
                    let at = format!("{} lanes, cap x{scale}, {active:#b}, lane {k}", L::N);
                    assert_eq!(
                        lane(d).to_bits(),
                        lane(want).min(lane(cap)).to_bits(),
                        "{at}"
                    );
                }
            }
        }
    }

    fn least<L: Packet>() {
        let mut state = 7u32;
        for round in 0..200 {
            let a: [f32; MAX_LANES] = std::array::from_fn(|k| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                match (state >> 28, round % 3) {
                    (0, _) => f32::INFINITY,
                    (_, 0) => (state >> 8) as f32,
                    _ => (state >> 8) as f32 / 1e6 - (k as f32),
                }
            });
            let want = a[..L::N].iter().copied().fold(f32::INFINITY, Lane::min);
            assert_eq!(L::load(&a).min_lane(), want, "{:?}", &a[..L::N]);
        }
        assert_eq!(L::splat(f32::INFINITY).min_lane(), f32::INFINITY);
    }

    #[test]
    fn least_lane_is_the_minimum_on_every_width() {
        least::<f32x4>();
        least::<f32x8>();
        least::<f32x16>();
    }

    #[test]
    fn active_and_capped_scans_equal_full_scans_on_the_active_lanes() {
        let shapes = vec![
            Shape::sphere(1.0).unwrap(),
            Shape::cuboid(Vec3::splat(0.5))
                .unwrap()
                .translate(DVec3::new(2.0, 0.0, 1.0))
                .unwrap(),
        ];
        let scene = Scene::new(shapes, Environment::default()).unwrap();
        let field = Field::compile(&scene, DVec3::new(0.5, -3.0, 0.0), &[0, 1]);
        for list in [&[0, 1][..], &[1], &[]] {
            check::<f32x4>(&field, list);
            check::<f32x8>(&field, list);
            check::<f32x16>(&field, list);
        }
    }
}
