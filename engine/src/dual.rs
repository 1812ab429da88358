//! Forward-mode differentiation over lanes: a [`Dual`] is a value with its gradient (the partial
//! derivatives by the three coordinates of the evaluation point), and it is itself a [`Lane`], so
//! the formulas and joins written once over lanes also run on it. The tape's gradient trees
//! ([`crate::tape::Tape::gradient_lanes`]) join their operands on it and run the formulas that
//! have no written-out gradient ([`crate::gradient`]) on it: each distance with its gradient,
//! the surface normals, from one evaluation instead of three probes.
//!
//! The value is computed with exactly the lane operations of the plain lane type, in the same
//! order, so it equals the plain evaluation bit for bit; the gradient follows each operation's
//! derivative. At the kinks of `min`, `max` and `abs` it takes one side's: the operand the value
//! is taken from (one surface of a union), or at a tie the first operand (a point exactly on a
//! box's face, where `max(q, 0)` meets its zero, gets the face's axis rather than nothing); and
//! a square root of zero gets a zero gradient (the centre of a sphere, a cylinder's axis), where
//! the derivative does not exist and a distance field's gradient has no direction.

use crate::primitive::{Lane, V3};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A value and its gradient, per lane of `L`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<L> {
    pub v: L,
    /// `(∂v/∂x, ∂v/∂y, ∂v/∂z)`.
    pub g: V3<L>,
}

impl<L: Lane> Dual<L> {
    /// A constant: zero gradient.
    #[inline(always)]
    pub fn constant(v: L) -> Self {
        Dual { v, g: V3::zero() }
    }

    /// The coordinates of the point `p` as duals: each has the gradient of its own axis.
    #[inline(always)]
    pub fn point(p: V3<L>) -> V3<Self> {
        let (o, z) = (L::splat(1.0), L::splat(0.0));
        V3::new(
            Dual {
                v: p.x,
                g: V3::new(o, z, z),
            },
            Dual {
                v: p.y,
                g: V3::new(z, o, z),
            },
            Dual {
                v: p.z,
                g: V3::new(z, z, o),
            },
        )
    }
}

/// `-g`, per component.
#[inline(always)]
fn neg<L: Lane>(g: V3<L>) -> V3<L> {
    V3::new(-g.x, -g.y, -g.z)
}

/// `a` where `m` holds, else `b`, per component.
#[inline(always)]
fn select<L: Lane>(m: L::Mask, a: V3<L>, b: V3<L>) -> V3<L> {
    V3::new(
        L::select(m, a.x, b.x),
        L::select(m, a.y, b.y),
        L::select(m, a.z, b.z),
    )
}

/// `1 / v` where `v` is positive, else 0: the derivative of a square root (or a length) of zero,
/// which does not exist, taken as zero.
#[inline(always)]
pub(crate) fn inverse<L: Lane>(v: L) -> L {
    let zero = L::splat(0.0);
    L::select(v.cmp_gt(zero), L::splat(1.0) / v, zero)
}

impl<L: Lane> Add for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Dual {
            v: self.v + o.v,
            g: self.g + o.g,
        }
    }
}

impl<L: Lane> Sub for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Dual {
            v: self.v - o.v,
            g: self.g - o.g,
        }
    }
}

impl<L: Lane> Mul for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Dual {
            v: self.v * o.v,
            g: self.g * o.v + o.g * self.v,
        }
    }
}

impl<L: Lane> Div for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let v = self.v / o.v;
        Dual {
            v,
            g: (self.g - o.g * v) * (L::splat(1.0) / o.v),
        }
    }
}

impl<L: Lane> Neg for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Dual {
            v: -self.v,
            g: neg(self.g),
        }
    }
}

impl<L: Lane> Lane for Dual<L> {
    type Mask = L::Mask;

    #[inline(always)]
    fn splat(v: f32) -> Self {
        Dual::constant(L::splat(v))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Dual {
            v: self.v.min(o.v),
            g: select(self.v.cmp_le(o.v), self.g, o.g),
        }
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Dual {
            v: self.v.max(o.v),
            g: select(self.v.cmp_ge(o.v), self.g, o.g),
        }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Dual {
            v: self.v.abs(),
            g: select(self.v.cmp_lt(L::splat(0.0)), neg(self.g), self.g),
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let v = self.v.sqrt();
        Dual {
            v,
            g: self.g * (L::splat(0.5) * inverse(v)),
        }
    }
    #[inline(always)]
    fn cmp_lt(self, o: Self) -> L::Mask {
        self.v.cmp_lt(o.v)
    }
    #[inline(always)]
    fn cmp_gt(self, o: Self) -> L::Mask {
        self.v.cmp_gt(o.v)
    }
    #[inline(always)]
    fn cmp_le(self, o: Self) -> L::Mask {
        self.v.cmp_le(o.v)
    }
    #[inline(always)]
    fn cmp_ge(self, o: Self) -> L::Mask {
        self.v.cmp_ge(o.v)
    }
    #[inline(always)]
    fn select(m: L::Mask, a: Self, b: Self) -> Self {
        Dual {
            v: L::select(m, a.v, b.v),
            g: select(m, a.g, b.g),
        }
    }
    #[inline(always)]
    fn all(m: L::Mask) -> bool {
        L::all(m)
    }
    #[inline(always)]
    fn any(m: L::Mask) -> bool {
        L::any(m)
    }
    #[inline(always)]
    fn hypot2(x: Self, y: Self) -> Self {
        let v = L::hypot2(x.v, y.v);
        Dual {
            v,
            g: (x.g * x.v + y.g * y.v) * inverse(v),
        }
    }
    #[inline(always)]
    fn hypot3(x: Self, y: Self, z: Self) -> Self {
        let v = L::hypot3(x.v, y.v, z.v);
        Dual {
            v,
            g: (x.g * x.v + y.g * y.v + z.g * z.v) * inverse(v),
        }
    }
    /// Piecewise constant: zero gradient.
    #[inline(always)]
    fn floor(self) -> Self {
        Dual::constant(self.v.floor())
    }
    /// Table entries are constants: zero gradient (an interpolation's comes from its weights).
    #[inline(always)]
    fn gather(table: &[f32], i: Self) -> Self {
        Dual::constant(L::gather(table, i.v))
    }
    #[inline(always)]
    fn recip_below(self) -> Self {
        let v = self.v.recip_below();
        Dual {
            v,
            g: neg(self.g) * (v * v),
        }
    }
}
