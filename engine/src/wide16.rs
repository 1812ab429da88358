//! [`f32x8x2`]: sixteen `f32` lanes held as two eight-lane halves ([`wide::f32x8`]), the lane type
//! the tape's sixteen-lane closure tree runs on.
//!
//! Why not [`wide::f32x16`] there too? With AVX-512 that type is one 64-byte register, and the tape
//! passes lanes by value through its closures. LLVM copies such 64-byte values as two 32-byte moves
//! on this CPU (it prefers 256-bit vectors), and a 64-byte load of a value stored as two halves
//! cannot be forwarded from the store buffer, so closure arguments stalled. Halves keep every store
//! and load the same size: `cargo bench -p engine --bench eval` went from 18.6 µs to 7.9 µs for its
//! 256 sixteen-lane evaluations (the four-lane case, a control, stayed at 16.9 µs). Code that stays
//! inlined keeps the single register, which is faster there, and converts at the tape's door: the
//! marcher, the box tests of the field's object scan, and a finite repetition's cell search
//! inside the tape (see `TapeLane::Wide`). Each operation is the `f32x8` operation on both halves,
//! so the lane-by-lane IEEE rules of [`crate::primitive`] hold unchanged.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Sub};
use wide::{f32x16, f32x8};

/// Sixteen `f32` lanes (lanes 0–7 in `lo`, 8–15 in `hi`); masks are lanes of all-one or all-zero bits.
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct f32x8x2 {
    lo: f32x8,
    hi: f32x8,
}

/// Both halves through `f32x8::$f`.
macro_rules! halves {
    ($($f:ident),*) => {$(
        #[inline(always)]
        pub fn $f(self) -> f32x8x2 {
            f32x8x2 { lo: self.lo.$f(), hi: self.hi.$f() }
        }
    )*};
}

/// Both halves through `f32x8::$f` with a second operand.
macro_rules! halves2 {
    ($($f:ident),*) => {$(
        #[inline(always)]
        pub fn $f(self, o: f32x8x2) -> f32x8x2 {
            f32x8x2 { lo: self.lo.$f(o.lo), hi: self.hi.$f(o.hi) }
        }
    )*};
}

impl From<f32x16> for f32x8x2 {
    #[inline(always)]
    fn from(v: f32x16) -> f32x8x2 {
        let [lo, hi]: [f32x8; 2] = bytemuck::cast(v);
        f32x8x2 { lo, hi }
    }
}

impl From<f32x8x2> for f32x16 {
    #[inline(always)]
    fn from(v: f32x8x2) -> f32x16 {
        bytemuck::cast([v.lo, v.hi])
    }
}

impl f32x8x2 {
    #[inline(always)]
    pub fn splat(v: f32) -> f32x8x2 {
        let h = f32x8::splat(v);
        f32x8x2 { lo: h, hi: h }
    }

    #[inline(always)]
    pub fn new(a: [f32; 16]) -> f32x8x2 {
        let lo: [f32; 8] = a[..8].try_into().expect("8 lanes");
        let hi: [f32; 8] = a[8..].try_into().expect("8 lanes");
        f32x8x2 {
            lo: f32x8::new(lo),
            hi: f32x8::new(hi),
        }
    }

    #[inline(always)]
    pub fn to_array(self) -> [f32; 16] {
        let (a, b) = (self.lo.to_array(), self.hi.to_array());
        std::array::from_fn(|i| if i < 8 { a[i] } else { b[i - 8] })
    }

    halves!(abs, sqrt, floor, recip);
    // Comparisons give masks: lanes of all-one or all-zero bits.
    halves2!(fast_min, fast_max, simd_lt, simd_gt, simd_le, simd_ge);

    /// Per lane, `t` where this mask holds, else `f`.
    #[inline(always)]
    pub fn select(self, t: f32x8x2, f: f32x8x2) -> f32x8x2 {
        f32x8x2 {
            lo: self.lo.select(t.lo, f.lo),
            hi: self.hi.select(t.hi, f.hi),
        }
    }

    /// Bit `k` set where lane `k`'s sign bit is (a mask lane that holds).
    #[inline(always)]
    pub fn to_bitmask(self) -> u32 {
        self.lo.to_bitmask() | self.hi.to_bitmask() << 8
    }

    #[inline(always)]
    pub fn all(self) -> bool {
        self.to_bitmask() == 0xffff
    }

    #[inline(always)]
    pub fn any(self) -> bool {
        self.to_bitmask() != 0
    }
}

/// Operator `$tr::$f` on both halves.
macro_rules! binop {
    ($($tr:ident::$f:ident),*) => {$(
        impl $tr for f32x8x2 {
            type Output = f32x8x2;
            #[inline(always)]
            fn $f(self, o: f32x8x2) -> f32x8x2 {
                f32x8x2 { lo: self.lo.$f(o.lo), hi: self.hi.$f(o.hi) }
            }
        }
    )*};
}

binop!(
    Add::add,
    Sub::sub,
    Mul::mul,
    Div::div,
    BitAnd::bitand,
    BitOr::bitor
);

impl Neg for f32x8x2 {
    type Output = f32x8x2;
    #[inline(always)]
    fn neg(self) -> f32x8x2 {
        f32x8x2 {
            lo: -self.lo,
            hi: -self.hi,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation, lane by lane, against the same `f32` operation on that lane's values. The
    /// operands differ in every lane but lane 10, where they are equal (so `<` and `<=`, `>` and
    /// `>=` disagree there), and lane `i` of each half holds a different value from lane `i + 8`,
    /// so a swap of the halves shows.
    #[test]
    fn lanes_keep_their_order_through_every_operation() {
        let a = f32x8x2::new(std::array::from_fn(|i| i as f32 - 7.5));
        let b = f32x8x2::new(std::array::from_fn(|i| (15 - i) as f32 * 0.5));
        let (av, bv) = (a.to_array(), b.to_array());
        assert_eq!(av[10], bv[10]);
        let bits = |m: f32x8x2, f: fn(f32, f32) -> bool| {
            let want = (0..16)
                .filter(|&i| f(av[i], bv[i]))
                .map(|i| 1u32 << i)
                .sum::<u32>();
            assert_eq!(m.to_bitmask(), want, "{m:?}");
        };
        bits(a.simd_lt(b), |x, y| x < y);
        bits(a.simd_le(b), |x, y| x <= y);
        bits(a.simd_gt(b), |x, y| x > y);
        bits(a.simd_ge(b), |x, y| x >= y);
        bits(a.simd_lt(b) | a.simd_gt(b), |x, y| x != y);
        bits(a.simd_le(b) & a.simd_ge(b), |x, y| x == y);
        let lanes = |v: f32x8x2, f: &dyn Fn(f32, f32) -> f32, what: &str| {
            let got = v.to_array();
            for i in 0..16 {
                let want = f(av[i], bv[i]);
                assert_eq!(got[i].to_bits(), want.to_bits(), "{what}, lane {i}");
            }
        };
        lanes(a + b, &|x, y| x + y, "add");
        lanes(a - b, &|x, y| x - y, "sub");
        lanes(a * b, &|x, y| x * y, "mul");
        lanes(a / b, &|x, y| x / y, "div");
        lanes(-a, &|x, _| -x, "neg");
        lanes(a.abs(), &|x, _| x.abs(), "abs");
        lanes(a.abs().sqrt(), &|x, _| x.abs().sqrt(), "sqrt");
        lanes(a.floor(), &|x, _| x.floor(), "floor");
        // `recip` is the halves' approximate reciprocal (12 bits with AVX), lane for lane.
        let half = |v: &[f32]| f32x8::new(v.try_into().unwrap()).recip().to_array();
        let want: Vec<f32> = [half(&bv[..8]), half(&bv[8..])].concat();
        assert_eq!(b.recip().to_array().to_vec(), want, "recip");
        for (r, y) in b.recip().to_array().iter().zip(bv) {
            let close = if y == 0.0 {
                *r == f32::INFINITY
            } else {
                (r * y - 1.0).abs() < 1e-3
            };
            assert!(close, "recip of {y}: {r}");
        }
        lanes(a.fast_min(b), &|x, y| x.min(y), "fast_min");
        lanes(a.fast_max(b), &|x, y| x.max(y), "fast_max");
        lanes(
            a.simd_lt(b).select(a, b),
            &|x, y| if x < y { x } else { y },
            "select",
        );
        assert!(a.simd_lt(b + f32x8x2::splat(100.0)).all());
        assert!(!a.simd_lt(b).all() && a.simd_lt(b).any());
        assert_eq!(f32x8x2::splat(2.5).to_array(), [2.5; 16]);
        let wide: f32x16 = a.into();
        assert_eq!(wide.to_array(), av);
        assert_eq!(f32x8x2::from(wide).to_array(), av);
    }
}
