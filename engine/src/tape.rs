//! The compiled evaluator: a shape tree turned into a tree of specialised closures (a "tape").
//!
//! Compilation happens relative to an evaluation origin (the camera, for rendering): every translation,
//! rotation and scale above a leaf is folded in `f64` into one affine map stored in that leaf, so a 1-unit
//! object a million units away is evaluated with `f32` coordinates of the size of its distance to the
//! camera, and a leaf costs one closure call plus its formula. Scale factors are folded into leaves and
//! blend radii. Chains of differences (`a - b - c`) become one difference with a union, chains of
//! unions/intersections are flattened, and the remaining nesting depth is limited so evaluation can
//! never overflow a thread's stack.

use crate::bounds::{shape_bounds, Aabb32};
use crate::primitive as prim;
use crate::shape::{Node, Shape, ShapeError};
use glam::{DMat3, DVec3, Vec3};
use std::sync::Arc;

/// Deepest operator nesting a compiled shape may have.
pub const MAX_DEPTH: usize = 200;

/// Points are passed as three scalars so they travel in registers through the indirect calls.
type Sdf = Arc<dyn Fn(f32, f32, f32) -> f32 + Send + Sync>;

/// A compiled shape: call [`Tape::eval`].
#[derive(Clone)]
pub struct Tape {
    f: Sdf,
}

impl Default for Tape {
    /// The empty shape (infinitely far everywhere).
    fn default() -> Self {
        Tape {
            f: Arc::new(|_, _, _| f32::INFINITY),
        }
    }
}

impl std::fmt::Debug for Tape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Tape")
    }
}

impl Tape {
    /// Distance bound at `p` (relative to the origin the tape was compiled for).
    #[inline]
    pub fn eval(&self, p: Vec3) -> f32 {
        (self.f)(p.x, p.y, p.z)
    }
}

/// A finite grid of copies of one child.
struct Repeat {
    spacing: Vec3,
    /// Copies per axis.
    count: [i32; 3],
    /// Centre of copy `k` along axis `i` is `(k - mid[i]) * spacing[i]`.
    mid: Vec3,
    child: Sdf,
    /// The child's (finite) box in its own frame.
    child_box: Aabb32,
    /// Per axis, how many cells beyond its own a copy's box reaches (0 when copies fit their cells).
    reach: [i32; 3],
}

/// Most neighbouring cells a copy of a repetition may overlap, per axis.
pub const MAX_REPEAT_OVERLAP: i32 = 8;

/// The map from the evaluation point to the current node's frame, not yet applied.
#[derive(Clone, Copy)]
struct Pending {
    m: DMat3,
    t: DVec3,
    /// Distance scale accumulated from scale nodes.
    scale: f64,
    /// Is `m` the identity (translation only)?
    pure_translation: bool,
}

impl Pending {
    const IDENTITY: Pending = Pending {
        m: DMat3::IDENTITY,
        t: DVec3::ZERO,
        scale: 1.0,
        pure_translation: true,
    };
}

/// Compile `shape` for evaluation at points relative to `origin` (world = point + origin).
pub fn compile(shape: &Shape, origin: DVec3) -> Result<Tape, ShapeError> {
    let p = Pending {
        t: origin,
        ..Pending::IDENTITY
    };
    Ok(Tape {
        f: node(shape, p, 0)?,
    })
}

/// Wrap a leaf formula with its transform and distance scale, specialised per case.
fn leaf<F: Fn(Vec3) -> f32 + Send + Sync + 'static>(f: F, p: &Pending) -> Sdf {
    let s = p.scale as f32;
    let t = p.t.as_vec3();
    let m = p.m.as_mat3();
    let v = |x, y, z| Vec3::new(x, y, z);
    match (p.pure_translation, t == Vec3::ZERO, s == 1.0) {
        (true, true, true) => Arc::new(move |x, y, z| f(v(x, y, z))),
        (true, true, false) => Arc::new(move |x, y, z| f(v(x, y, z)) * s),
        (true, false, true) => Arc::new(move |x, y, z| f(v(x, y, z) + t)),
        (true, false, false) => Arc::new(move |x, y, z| f(v(x, y, z) + t) * s),
        (false, _, true) => Arc::new(move |x, y, z| f(m * v(x, y, z) + t)),
        (false, _, false) => Arc::new(move |x, y, z| f(m * v(x, y, z) + t) * s),
    }
}

/// Apply the pending map to the point before `child` (for operators that need the local point).
fn pre<F: Fn(Vec3) -> f32 + Send + Sync + 'static>(f: F, p: &Pending) -> Sdf {
    leaf(f, &Pending { scale: 1.0, ..*p })
}

/// Operands of a chain of the same binary operator, flattened (`(a - b) - c` → `a`, `[b, c]`).
fn subtract_chain(s: &Shape) -> (Shape, Vec<Shape>) {
    let mut cut = Vec::new();
    let mut cur = s.clone();
    while let Node::Subtract(a, b) = cur.node() {
        cut.push(b.clone());
        let next = a.clone();
        cur = next;
    }
    (cur, cut)
}

fn intersect_chain(s: &Shape, out: &mut Vec<Shape>) {
    match s.node() {
        Node::Intersect(a, b) => {
            intersect_chain(a, out);
            intersect_chain(b, out);
        }
        _ => out.push(s.clone()),
    }
}

fn min_all(cs: Vec<Sdf>) -> Sdf {
    match cs.len() {
        1 => cs[0].clone(),
        2 => {
            let (a, b) = (cs[0].clone(), cs[1].clone());
            Arc::new(move |x, y, z| a(x, y, z).min(b(x, y, z)))
        }
        3 => {
            let (a, b, c) = (cs[0].clone(), cs[1].clone(), cs[2].clone());
            Arc::new(move |x, y, z| a(x, y, z).min(b(x, y, z)).min(c(x, y, z)))
        }
        _ => Arc::new(move |x, y, z| cs.iter().fold(f32::INFINITY, |m, c| m.min(c(x, y, z)))),
    }
}

fn max_all(cs: Vec<Sdf>) -> Sdf {
    match cs.len() {
        1 => cs[0].clone(),
        2 => {
            let (a, b) = (cs[0].clone(), cs[1].clone());
            Arc::new(move |x, y, z| a(x, y, z).max(b(x, y, z)))
        }
        _ => Arc::new(move |x, y, z| cs.iter().fold(f32::NEG_INFINITY, |m, c| m.max(c(x, y, z)))),
    }
}

fn node(s: &Shape, p: Pending, depth: usize) -> Result<Sdf, ShapeError> {
    if depth > MAX_DEPTH {
        return Err(ShapeError(format!(
            "shape is nested too deeply (more than {MAX_DEPTH} levels of operators)"
        )));
    }
    let d = depth + 1;
    let k = |k: f32| (k as f64 * p.scale) as f32;
    Ok(match s.node() {
        Node::Sphere { r } => {
            let r = *r;
            leaf(move |q| prim::sphere(q, r), &p)
        }
        Node::Box { half } => {
            let h = *half;
            leaf(move |q| prim::cuboid(q, h), &p)
        }
        Node::RoundBox { half, r } => {
            let (h, r) = (*half, *r);
            leaf(move |q| prim::round_box(q, h, r), &p)
        }
        Node::Plane { normal, offset } => {
            // n·(m q + t) − h = (mᵀn)·q + (n·t − h): fold the whole map into the plane, in f64.
            let n = normal.as_dvec3();
            let nq = p.m.transpose() * n;
            let len = nq.length();
            let nn = (nq / len).as_vec3();
            let h = ((*offset - n.dot(p.t)) / len) as f32;
            let sc = (p.scale * len) as f32;
            if sc == 1.0 {
                Arc::new(move |x, y, z| prim::plane(Vec3::new(x, y, z), nn, h))
            } else {
                Arc::new(move |x, y, z| prim::plane(Vec3::new(x, y, z), nn, h) * sc)
            }
        }
        Node::Capsule { a, b, r } => {
            let (a, b, r) = (*a, *b, *r);
            leaf(move |q| prim::capsule(q, a, b, r), &p)
        }
        Node::Cylinder { r, half_h } => {
            let (r, h) = (*r, *half_h);
            leaf(move |q| prim::cylinder(q, r, h), &p)
        }
        Node::InfiniteCylinder { axis, r } => {
            let r = *r;
            match axis.index() {
                0 => leaf(move |q| prim::infinite_cylinder(q, 0, r), &p),
                1 => leaf(move |q| prim::infinite_cylinder(q, 1, r), &p),
                _ => leaf(move |q| prim::infinite_cylinder(q, 2, r), &p),
            }
        }
        Node::Torus { major, minor } => {
            let (a, b) = (*major, *minor);
            leaf(move |q| prim::torus(q, a, b), &p)
        }
        Node::Cone {
            half_h,
            r_bottom,
            r_top,
        } => {
            let (h, r1, r2) = (*half_h, *r_bottom, *r_top);
            leaf(move |q| prim::cone(q, h, r1, r2), &p)
        }
        Node::Union(cs) => min_all(cs.iter().map(|c| node(c, p, d)).collect::<Result<_, _>>()?),
        Node::Intersect(..) => {
            let mut parts = Vec::new();
            intersect_chain(s, &mut parts);
            max_all(
                parts
                    .iter()
                    .map(|c| node(c, p, d))
                    .collect::<Result<_, _>>()?,
            )
        }
        Node::Subtract(..) => {
            let (base, cut) = subtract_chain(s);
            let a = node(&base, p, d)?;
            let b = min_all(
                cut.iter()
                    .map(|c| node(c, p, d))
                    .collect::<Result<_, _>>()?,
            );
            Arc::new(move |x, y, z| a(x, y, z).max(-b(x, y, z)))
        }
        Node::SmoothUnion(a, b, r) => {
            let (a, b, r) = (node(a, p, d)?, node(b, p, d)?, k(*r));
            Arc::new(move |x, y, z| prim::smooth_min(a(x, y, z), b(x, y, z), r))
        }
        Node::SmoothIntersect(a, b, r) => {
            let (a, b, r) = (node(a, p, d)?, node(b, p, d)?, k(*r));
            Arc::new(move |x, y, z| prim::smooth_max(a(x, y, z), b(x, y, z), r))
        }
        Node::SmoothSubtract(a, b, r) => {
            let (a, b, r) = (node(a, p, d)?, node(b, p, d)?, k(*r));
            Arc::new(move |x, y, z| prim::smooth_max(a(x, y, z), -b(x, y, z), r))
        }
        Node::Translate(o, c) => node(c, Pending { t: p.t - *o, ..p }, depth)?,
        Node::Rotate(q, c) => {
            let inv = DMat3::from_quat(q.inverse());
            let next = Pending {
                m: inv * p.m,
                t: inv * p.t,
                pure_translation: false,
                ..p
            };
            node(c, next, depth)?
        }
        Node::Scale(f, c) => {
            let f = *f as f64;
            let next = Pending {
                m: p.m / f,
                t: p.t / f,
                scale: p.scale * f,
                pure_translation: false,
            };
            node(c, next, depth)?
        }
        Node::ScaleXyz(f, c) => {
            let f = f.as_dvec3();
            let inv = DMat3::from_diagonal(1.0 / f);
            let next = Pending {
                m: inv * p.m,
                t: inv * p.t,
                scale: p.scale * f.min_element(),
                pure_translation: false,
            };
            node(c, next, depth)?
        }
        Node::Mirror(axes, c) => {
            let child = node(
                c,
                Pending {
                    scale: p.scale,
                    ..Pending::IDENTITY
                },
                d,
            )?;
            // Per flagged axis |x|, others unchanged, branch-free.
            let mask = glam::BVec3::new(axes[0], axes[1], axes[2]);
            pre(
                move |q| {
                    let r = Vec3::select(mask, q.abs(), q);
                    child(r.x, r.y, r.z)
                },
                &p,
            )
        }
        Node::Repeat {
            spacing,
            count,
            child,
        } => {
            let cb = shape_bounds(child);
            if !cb.is_finite() {
                return Err(ShapeError(
                    "cannot repeat an infinite shape (a plane or infinite cylinder)".into(),
                ));
            }
            let reach: [i32; 3] = std::array::from_fn(|i| {
                let half = cb.lo[i].abs().max(cb.hi[i].abs());
                let cells = (half / spacing[i] as f64 - 0.5).max(0.0).ceil() as i32;
                if count[i] > 1 {
                    cells
                } else {
                    0
                }
            });
            if reach.iter().any(|&r| r > MAX_REPEAT_OVERLAP) {
                return Err(ShapeError(format!(
                    "repeat spacing {spacing} is too small for the shape: copies would overlap more than {MAX_REPEAT_OVERLAP} neighbours"
                )));
            }
            let rep = Repeat {
                spacing: *spacing,
                count: count.map(|n| n as i32),
                mid: Vec3::from_array(count.map(|n| (n as f32 - 1.0) * 0.5)),
                child: node(child, Pending::IDENTITY, d)?,
                child_box: cb.relative_to(DVec3::ZERO),
                reach,
            };
            leaf(move |q| rep.eval(q), &p)
        }
        Node::Material(_, c) => node(c, p, depth)?,
    })
}

impl Repeat {
    fn centre(&self, i: usize, k: i32) -> f32 {
        (k as f32 - self.mid[i]) * self.spacing[i]
    }

    /// Distance along axis `i` from `x` to the child box of copy `k` (infinite if there is no such copy).
    fn gap(&self, i: usize, k: i32, x: f32) -> f32 {
        if k < 0 || k >= self.count[i] {
            return f32::INFINITY;
        }
        let x = x - self.centre(i, k);
        (self.child_box.lo[i] - x)
            .max(x - self.child_box.hi[i])
            .max(0.0)
    }

    /// A bound for the union of all copies: the own cell's copy exactly (`max(child, signed box
    /// distance)`), and so is every other copy whose box contains the point (overlapping copies);
    /// the remaining copies within reach are bounded by the distance to their boxes, and copies beyond
    /// by the distance to their slabs. That is never more than the true distance, is exact wherever the
    /// nearest copy's box contains the point (where rays hit), and costs one child evaluation when the
    /// copies fit their cells.
    fn eval(&self, p: Vec3) -> f32 {
        let own: [i32; 3] = std::array::from_fn(|i| {
            ((p[i] / self.spacing[i] + self.mid[i]).round() as i32).clamp(0, self.count[i] - 1)
        });
        let value = |o: [i32; 3]| {
            let q = Vec3::new(
                p.x - self.centre(0, own[0] + o[0]),
                p.y - self.centre(1, own[1] + o[1]),
                p.z - self.centre(2, own[2] + o[2]),
            );
            (self.child)(q.x, q.y, q.z).max(self.child_box.signed_distance(q))
        };
        let mut best = value([0, 0, 0]);
        // Squared per-axis gaps to the copies at offsets -w..=w (w = reach + 1).
        const MAX_W: usize = MAX_REPEAT_OVERLAP as usize + 1;
        let mut g2 = [[f32::INFINITY; 2 * MAX_W + 1]; 3];
        let w: [i32; 3] = std::array::from_fn(|i| self.reach[i] + 1);
        for i in 0..3 {
            for o in -w[i]..=w[i] {
                let g = self.gap(i, own[i] + o, p[i]);
                g2[i][(o + MAX_W as i32) as usize] = g * g;
            }
        }
        let idx = |o: i32| (o + MAX_W as i32) as usize;
        for ox in -w[0]..=w[0] {
            let gx = g2[0][idx(ox)];
            if !gx.is_finite() {
                continue;
            }
            for oy in -w[1]..=w[1] {
                let gxy = gx + g2[1][idx(oy)];
                if !gxy.is_finite() {
                    continue;
                }
                for oz in -w[2]..=w[2] {
                    let d2 = gxy + g2[2][idx(oz)];
                    if !d2.is_finite() || (ox == 0 && oy == 0 && oz == 0) {
                        continue;
                    }
                    if d2 == 0.0 {
                        // This copy's box contains the point: only its exact value will do.
                        best = best.min(value([ox, oy, oz]));
                    } else if d2 < best * best && best > 0.0 {
                        best = best.min(d2.sqrt());
                    }
                }
            }
        }
        // Copies beyond the window along some axis: their boxes do not reach the point.
        for i in 0..3 {
            for o in [-w[i] - 1, w[i] + 1] {
                let g = self.gap(i, own[i] + o, p[i]);
                if g < best {
                    best = best.min(g);
                }
            }
        }
        best
    }
}
