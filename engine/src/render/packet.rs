//! The SIMD lane types the marcher traces pixel packets with, and what it needs of them beyond a
//! distance formula's [`Lane`] operations: building lanes per ray, reading them back, and masks as
//! bits.
//!
//! Three widths: [`f32x4`] for up to four pixels (a 2x2 quad, a patch's corners), [`f32x8`] for up
//! to eight and [`f32x16`] for up to sixteen (a 4x4 quad, the corners of four child patches). Every
//! lane counts as an evaluation, so the marcher picks the narrowest type that holds a packet, and
//! narrows it as its rays finish.

use super::shade::ShadeLane;
use crate::field::FieldLane;
use crate::primitive::{f32x16, f32x4, f32x8, Lane};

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
    /// The lanes as integers, truncated toward zero (each lane must be in `i32` range).
    fn trunc_lanes(self) -> Self::Ints;
    /// Integer lanes.
    type Ints: AsRef<[i32]>;
    /// The least lane, by [`Lane::min`].
    fn min_lane(self) -> f32;
    /// `self == o` per lane.
    fn cmp_eq(self, o: Self) -> Self;
}

macro_rules! packet {
    ($t:ident, $n:expr) => {
        impl Packet for $t {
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
            fn min_lane(self) -> f32 {
                self.to_array().into_iter().fold(f32::INFINITY, Lane::min)
            }
            #[inline(always)]
            fn cmp_eq(self, o: $t) -> $t {
                self.simd_eq(o)
            }
        }
    };
}

packet!(f32x4, 4);
packet!(f32x8, 8);
packet!(f32x16, 16);
