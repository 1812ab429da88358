//! The leaves of a tape that wrap a child or sweep a profile: the one-operand operators of
//! [`crate::warp`] around a child's tree, and the swept 2D profiles of [`crate::profile`]. Each
//! is one formula over lanes, evaluated on [`Dual`] lanes for its gradient (the child's gradient
//! taken through the warp by the chain rule), its reach the ball of its value; and heightfield
//! terrain ([`crate::heightfield`]).

use super::leaves::Formula;
use super::{GradLane, Tape, TapeLane};
use crate::dual::Dual;
use crate::primitive::{Lane, V3};
use crate::profile;
use crate::shape::{Profile, Sweep};
use crate::warp::{self, Bend, Polar, Twist};
use glam::Vec3;
use std::sync::Arc;

/// A warp with its numbers in the units it is evaluated in (distances in world units, points in
/// the node's frame).
#[derive(Clone)]
pub(super) enum Kind {
    Offset(f32),
    Shell(f32),
    Elongate(Vec3),
    Polar(Arc<Polar>),
    Twist(Arc<Twist>),
    Bend(Arc<Bend>),
    Noise {
        /// World units.
        amplitude: f32,
        /// One over the feature size (frame units).
        inv_scale: f32,
        seed: u32,
        /// One over the displaced field's Lipschitz constant.
        inv_lipschitz: f32,
    },
}

impl Kind {
    /// The warp at `p`, the child evaluated by `child`: written once for values and gradients.
    #[inline(always)]
    fn eval<M: Lane>(&self, p: V3<M>, child: impl Fn(V3<M>) -> M) -> M {
        let k = M::splat;
        match self {
            Kind::Offset(r) => child(p) - k(*r),
            Kind::Shell(t) => child(p).abs() - k(*t),
            Kind::Elongate(h) => child(V3::new(
                p.x - p.x.clamp(-h.x, h.x),
                p.y - p.y.clamp(-h.y, h.y),
                p.z - p.z.clamp(-h.z, h.z),
            )),
            Kind::Polar(polar) => polar.eval(p, child),
            Kind::Twist(t) => t.eval(p, child),
            Kind::Bend(b) => b.eval(p, child),
            Kind::Noise {
                amplitude,
                inv_scale,
                seed,
                inv_lipschitz,
            } => {
                let d = child(p);
                match warp::displaced_far(d, *amplitude, *inv_lipschitz) {
                    Some(v) => v,
                    None => {
                        let n = warp::noise(p * k(*inv_scale), *seed);
                        warp::displaced(d, n, *amplitude, *inv_lipschitz)
                    }
                }
            }
        }
    }
}

/// A warp around its child's tree.
#[derive(Clone)]
pub(super) struct Warped {
    pub(super) kind: Kind,
    pub(super) child: Tape,
}

/// The child's value and gradient at a point given with its gradient (`q`, the warped point as
/// a function of the evaluation point): the chain rule, `∇(f∘q) = Σᵢ ∂f/∂qᵢ ∇qᵢ`.
#[inline(always)]
fn chain<L: GradLane>(child: &Tape, q: V3<Dual<L>>) -> Dual<L> {
    let d = child.gradient_lanes(V3::new(q.x.v, q.y.v, q.z.v));
    Dual {
        v: d.v,
        g: q.x.g * d.g.x + q.y.g * d.g.y + q.z.g * d.g.z,
    }
}

impl Formula for Warped {
    #[inline(always)]
    fn at<L: TapeLane>(&self, q: V3<L>) -> L {
        self.kind
            .eval(q, |q| L::eval_tape(&self.child, q.x, q.y, q.z))
    }

    #[inline(always)]
    fn grad<L: GradLane>(&self, q: V3<L>) -> Dual<L> {
        self.kind.eval(Dual::point(q), |q| chain(&self.child, q))
    }
}

/// A heightfield terrain (a primitive).
#[derive(Clone)]
pub(super) struct Terrain {
    pub(super) h: Arc<crate::heightfield::Heightfield>,
}

impl Formula for Terrain {
    #[inline(always)]
    fn at<L: TapeLane>(&self, q: V3<L>) -> L {
        self.h.eval(q)
    }

    #[inline(always)]
    fn grad<L: GradLane>(&self, q: V3<L>) -> Dual<L> {
        self.h.eval(Dual::point(q))
    }
}

/// A swept profile (a primitive: no child).
#[derive(Clone)]
pub(super) struct Swept {
    pub(super) sweep: Sweep,
    pub(super) profile: Arc<Profile>,
}

impl Formula for Swept {
    #[inline(always)]
    fn at<L: TapeLane>(&self, q: V3<L>) -> L {
        profile::swept(self.sweep, &self.profile, q)
    }

    #[inline(always)]
    fn grad<L: GradLane>(&self, q: V3<L>) -> Dual<L> {
        profile::swept(self.sweep, &self.profile, Dual::point(q))
    }
}
