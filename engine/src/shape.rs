//! The scene description language: an immutable tree of SDF primitives, CSG operators and transforms.
//!
//! A [`Shape`] is cheap to clone (it is an `Arc` to a [`Node`]) and is what level scripts build. Every
//! constructor validates its numbers (finite, sizes positive) and returns a [`ShapeError`] otherwise, so a
//! NaN never reaches the evaluator. Nothing here evaluates distances: [`crate::tape`] compiles shapes into a
//! flat program, [`crate::primitive`] holds the distance formulas, and [`crate::bounds`] the bounding boxes.
//!
//! World convention: +Z is up; positions are `f64` so that scenes far from the origin keep their precision
//! (evaluation happens in `f32` relative to the camera, see [`crate::tape::compile`]).
//!
//! Exactness of each distance, as documented for designers (every one is a Lipschitz-1 bound, which is what
//! the renderer needs; "exact" means it is the true Euclidean distance):
//!
//! | node | distance |
//! |---|---|
//! | sphere, box, round box, plane, capsule, capped cylinder, infinite cylinder, torus, capped cone | exact |
//! | union, translate, rotate, uniform scale | exact (union: exact outside, bound inside) |
//! | intersection, difference, smooth union/intersection/difference | bound |
//! | non-uniform scale | bound (scaled by the smallest factor) |
//! | mirror | exact for children on the kept side of the mirror planes, bound otherwise |
//! | finite repetition | bound (own copy exact, the other copies bounded by their boxes) |
//! | the operators of `levels/README.md` (n-ary blends, polar repetition, offset, shell, elongation, swept profiles, twist, noise, heightfield) | as that table says |

use glam::{DQuat, DVec3, Vec3};
use std::fmt;
use std::sync::Arc;

/// A flat-colour material. `emissive` adds the colour regardless of lighting (glowing pickups).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// Linear RGB in `0..=1`.
    pub color: Vec3,
    /// 0 = lit normally, 1 = fully self-lit.
    pub emissive: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            color: Vec3::splat(0.8),
            emissive: 0.0,
        }
    }
}

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    X = 0,
    Y = 1,
    Z = 2,
}

impl Axis {
    /// The axis' index into a vector.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One node of a shape tree. Build them with the [`Shape`] constructors, which validate.
#[derive(Clone, Debug)]
pub enum Node {
    /// Sphere of radius `r` at the origin.
    Sphere { r: f32 },
    /// Axis-aligned box with half-extents `half`.
    Box { half: Vec3 },
    /// Box with half-extents `half` whose edges are rounded by `r` (the outer size stays `half`).
    RoundBox { half: Vec3, r: f32 },
    /// Half-space `normal · p <= offset` (solid below the plane); `normal` is unit length.
    Plane { normal: Vec3, offset: f64 },
    /// Segment `a`–`b` thickened by `r`.
    Capsule { a: Vec3, b: Vec3, r: f32 },
    /// Capped cylinder along Z: radius `r`, half-height `half_h`.
    Cylinder { r: f32, half_h: f32 },
    /// Cylinder of radius `r` along `axis`, infinite in both directions.
    InfiniteCylinder { axis: Axis, r: f32 },
    /// Torus in the XY plane: ring radius `major`, tube radius `minor`.
    Torus { major: f32, minor: f32 },
    /// Capped cone along Z from radius `r_bottom` at `-half_h` to `r_top` at `+half_h`.
    Cone {
        half_h: f32,
        r_bottom: f32,
        r_top: f32,
    },
    /// Union of any number of shapes.
    Union(Vec<Shape>),
    /// Intersection of two shapes.
    Intersect(Shape, Shape),
    /// `a` minus `b`.
    Subtract(Shape, Shape),
    /// Smooth union with blend radius `k`.
    SmoothUnion(Shape, Shape, f32),
    /// Smooth intersection with blend radius `k`.
    SmoothIntersect(Shape, Shape, f32),
    /// Smooth difference with blend radius `k`.
    SmoothSubtract(Shape, Shape, f32),
    /// Child moved by `offset`.
    Translate(DVec3, Shape),
    /// Child rotated by a unit quaternion.
    Rotate(DQuat, Shape),
    /// Child scaled uniformly by `s > 0`.
    Scale(f32, Shape),
    /// Child scaled per axis (distance corrected by the smallest factor so it stays a bound).
    ScaleXyz(Vec3, Shape),
    /// `count[i]` copies along axis `i`, `spacing[i]` apart, centred on the origin.
    Repeat {
        spacing: Vec3,
        count: [u32; 3],
        child: Shape,
    },
    /// Child mirrored across the planes through the origin perpendicular to the flagged axes
    /// (the child's positive side is copied to the negative side).
    Mirror([bool; 3], Shape),
    /// Child with a material (the innermost material wins; the default is grey).
    Material(Material, Shape),
    /// Smooth union of any number of shapes with blend radius `k`, as one node: the two nearest
    /// operands at each point blended by the polynomial smooth minimum (so two operands give
    /// exactly [`Node::SmoothUnion`], and an operand farther than the second nearest, or `k`
    /// beyond the nearest, changes nothing).
    SmoothUnionAll(Vec<Shape>, f32),
    /// A child under a one-operand operator that maps the point or the distance.
    Warp(Warp, Shape),
    /// A 2D profile swept into a solid (a primitive: no shape children).
    Sweep(Sweep, Arc<Profile>),
    /// A terrain of interpolated heights (a primitive).
    Heightfield(Arc<crate::heightfield::Heightfield>),
}

/// What a [`Node::Warp`] does to its child (see `levels/README.md` for each one's exactness).
#[derive(Clone, Debug, PartialEq)]
pub enum Warp {
    /// The child's distance less `r`: grown by `r > 0`, shrunk by `r < 0`.
    Offset(f32),
    /// `|d| − t`: a wall of thickness `2t` around the child's surface.
    Shell(f32),
    /// The child pulled apart by `2·h` along each axis (its middle stretched).
    Elongate(Vec3),
    /// `n` copies of the child around the Z axis, copy 0 where the child is.
    RepeatPolar(u32),
    /// The child twisted about the Z axis by `rate` radians per unit of height.
    Twist(f32),
    /// The child's X axis curled towards +Z by `rate` radians per unit along it.
    Bend(f32),
    /// Gradient noise of amplitude `amplitude` and feature size `scale` added to the distance.
    Noise {
        amplitude: f32,
        scale: f32,
        seed: u32,
    },
}

/// A 2D shape in the XY plane of its own frame, swept by a [`Sweep`].
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    /// Disc of radius `r`.
    Circle(f32),
    /// Rectangle of half-extents `half`, corners rounded by `r` (`r = 0`: sharp).
    Rect { half: glam::Vec2, r: f32 },
    /// Polygon through the points (either winding; at least three, not self-intersecting).
    Polygon(Vec<glam::Vec2>),
    /// Ring of radius `radius` and half-thickness `thickness`, cut to `aperture` radians either
    /// side of +Y.
    Arc {
        radius: f32,
        thickness: f32,
        aperture: f32,
    },
}

/// How a [`Profile`] becomes a solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sweep {
    /// Along Z, from `−h` to `h`.
    Extrude(f32),
    /// About the Z axis: the profile's x is the distance from the axis less `offset`, its y the
    /// height.
    Revolve(f32),
}

/// A shared, immutable shape tree.
#[derive(Clone, Debug)]
pub struct Shape(pub Arc<Node>);

/// Why a shape could not be built: a message for the designer.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeError(pub String);

impl fmt::Display for ShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ShapeError {}

/// Largest size or coordinate a shape may use; beyond it `f32` evaluation loses all precision.
pub const MAX_EXTENT: f64 = 1.0e7;

/// Most copies of a polar repetition.
pub const MAX_POLAR: u32 = 1024;

/// Most copies of a polar repetition whose shape does not fit its sector.
pub const MAX_POLAR_UNFITTED: u32 = 64;

/// Most points of a polygon profile.
pub const MAX_POLYGON: usize = 4096;

impl Profile {
    /// The profile with every number checked: sizes finite and positive, a polygon's points
    /// finite, at least three, spanning an area.
    pub fn validated(self) -> Result<Profile, ShapeError> {
        match &self {
            Profile::Circle(r) => {
                positive("circle radius", *r)?;
            }
            Profile::Rect { half, r } => {
                positive("rectangle half-width", half.x)?;
                positive("rectangle half-height", half.y)?;
                non_negative("rectangle corner radius", *r)?;
                if *r > half.min_element() {
                    return Err(ShapeError(format!(
                        "rectangle corner radius {r} is larger than its smallest half-size {}",
                        half.min_element()
                    )));
                }
            }
            Profile::Polygon(pts) => {
                if pts.len() < 3 || pts.len() > MAX_POLYGON {
                    return Err(ShapeError(format!(
                        "a polygon needs between 3 and {MAX_POLYGON} points, got {}",
                        pts.len()
                    )));
                }
                for (i, p) in pts.iter().enumerate() {
                    if !p.is_finite() || p.abs().max_element() as f64 > MAX_EXTENT {
                        return Err(ShapeError(format!(
                            "polygon point {i} must be finite, got {p}"
                        )));
                    }
                }
                let area: f32 = (0..pts.len())
                    .map(|i| pts[i].perp_dot(pts[(i + 1) % pts.len()]))
                    .sum();
                if area.abs() < 1e-9 {
                    return Err(ShapeError("a polygon's points must span an area".into()));
                }
            }
            Profile::Arc {
                radius,
                thickness,
                aperture,
            } => {
                positive("arc radius", *radius)?;
                positive("arc thickness", *thickness)?;
                if !(aperture.is_finite() && *aperture > 0.0 && *aperture <= std::f32::consts::PI) {
                    return Err(ShapeError(format!(
                        "arc aperture must be between 0 and 180 degrees either side, got {}",
                        aperture.to_degrees()
                    )));
                }
            }
        }
        Ok(self)
    }

    /// The profile's 2D box: `(lo, hi)`.
    pub fn bounds(&self) -> (glam::Vec2, glam::Vec2) {
        use glam::Vec2;
        match self {
            Profile::Circle(r) => (Vec2::splat(-r), Vec2::splat(*r)),
            Profile::Rect { half, .. } => (-*half, *half),
            Profile::Polygon(pts) => pts.iter().fold(
                (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            ),
            Profile::Arc {
                radius, thickness, ..
            } => (
                Vec2::splat(-(radius + thickness)),
                Vec2::splat(radius + thickness),
            ),
        }
    }
}

type R = Result<Shape, ShapeError>;

fn positive(what: &str, v: f32) -> Result<f32, ShapeError> {
    if !v.is_finite() {
        Err(ShapeError(format!(
            "{what} must be a finite number, got {v}"
        )))
    } else if v <= 0.0 {
        Err(ShapeError(format!("{what} must be positive, got {v}")))
    } else if v as f64 > MAX_EXTENT {
        Err(ShapeError(format!(
            "{what} is too large ({v} > {MAX_EXTENT:e})"
        )))
    } else {
        Ok(v)
    }
}

fn non_negative(what: &str, v: f32) -> Result<f32, ShapeError> {
    if v == 0.0 {
        Ok(0.0)
    } else {
        positive(what, v)
    }
}

fn finite_vec(what: &str, v: Vec3) -> Result<Vec3, ShapeError> {
    if !v.is_finite() {
        return Err(ShapeError(format!("{what} must be finite, got {v}")));
    }
    if v.abs().max_element() as f64 > MAX_EXTENT {
        return Err(ShapeError(format!("{what} is too large ({v})")));
    }
    Ok(v)
}

fn positive_vec(what: &str, v: Vec3) -> Result<Vec3, ShapeError> {
    for (i, c) in v.to_array().into_iter().enumerate() {
        positive(&format!("{what}.{}", ["x", "y", "z"][i]), c)?;
    }
    Ok(v)
}

impl Node {
    /// Is this a primitive (a node without children: an exact distance)?
    pub fn is_primitive(&self) -> bool {
        match self {
            Node::Sphere { .. }
            | Node::Box { .. }
            | Node::RoundBox { .. }
            | Node::Plane { .. }
            | Node::Capsule { .. }
            | Node::Cylinder { .. }
            | Node::InfiniteCylinder { .. }
            | Node::Torus { .. }
            | Node::Cone { .. }
            | Node::Sweep(..)
            | Node::Heightfield(_) => true,
            // (Spelt out, so a new kind of node has to say whether it is one.)
            Node::Union(_)
            | Node::Intersect(..)
            | Node::Subtract(..)
            | Node::SmoothUnion(..)
            | Node::SmoothIntersect(..)
            | Node::SmoothSubtract(..)
            | Node::Translate(..)
            | Node::Rotate(..)
            | Node::Scale(..)
            | Node::ScaleXyz(..)
            | Node::Repeat { .. }
            | Node::Mirror(..)
            | Node::Material(..)
            | Node::SmoothUnionAll(..)
            | Node::Warp(..) => false,
        }
    }
}

impl Shape {
    fn new(n: Node) -> Shape {
        Shape(Arc::new(n))
    }

    /// The node at the root of this tree.
    pub fn node(&self) -> &Node {
        &self.0
    }

    /// Sphere of radius `r`.
    pub fn sphere(r: f32) -> R {
        Ok(Self::new(Node::Sphere {
            r: positive("sphere radius", r)?,
        }))
    }

    /// Box with half-extents `half`.
    pub fn cuboid(half: Vec3) -> R {
        Ok(Self::new(Node::Box {
            half: positive_vec("box half-size", half)?,
        }))
    }

    /// Box with half-extents `half` and rounded edges of radius `r` (`r` at most the smallest half-extent).
    pub fn round_box(half: Vec3, r: f32) -> R {
        let half = positive_vec("round box half-size", half)?;
        let r = non_negative("round box radius", r)?;
        if r > half.min_element() {
            return Err(ShapeError(format!(
                "round box radius {r} is larger than its smallest half-size {}",
                half.min_element()
            )));
        }
        Ok(Self::new(Node::RoundBox { half, r }))
    }

    /// Solid half-space below the plane `normal · p = offset`.
    pub fn plane(normal: Vec3, offset: f64) -> R {
        let n = finite_vec("plane normal", normal)?;
        if n.length() < 1e-6 {
            return Err(ShapeError("plane normal must not be zero".into()));
        }
        if !offset.is_finite() || offset.abs() > MAX_EXTENT {
            return Err(ShapeError(format!(
                "plane offset must be finite, got {offset}"
            )));
        }
        Ok(Self::new(Node::Plane {
            normal: n.normalize(),
            offset,
        }))
    }

    /// Capsule around the segment `a`–`b` with radius `r`.
    pub fn capsule(a: Vec3, b: Vec3, r: f32) -> R {
        Ok(Self::new(Node::Capsule {
            a: finite_vec("capsule end", a)?,
            b: finite_vec("capsule end", b)?,
            r: positive("capsule radius", r)?,
        }))
    }

    /// Capped cylinder along Z.
    pub fn cylinder(r: f32, half_h: f32) -> R {
        Ok(Self::new(Node::Cylinder {
            r: positive("cylinder radius", r)?,
            half_h: positive("cylinder half-height", half_h)?,
        }))
    }

    /// Infinite cylinder along `axis`.
    pub fn infinite_cylinder(axis: Axis, r: f32) -> R {
        Ok(Self::new(Node::InfiniteCylinder {
            axis,
            r: positive("cylinder radius", r)?,
        }))
    }

    /// Torus in the XY plane.
    pub fn torus(major: f32, minor: f32) -> R {
        Ok(Self::new(Node::Torus {
            major: positive("torus major radius", major)?,
            minor: positive("torus minor radius", minor)?,
        }))
    }

    /// Capped cone along Z (`r_top = 0` gives a pointed cone).
    pub fn cone(half_h: f32, r_bottom: f32, r_top: f32) -> R {
        let half_h = positive("cone half-height", half_h)?;
        let r_bottom = non_negative("cone bottom radius", r_bottom)?;
        let r_top = non_negative("cone top radius", r_top)?;
        if r_bottom == 0.0 && r_top == 0.0 {
            return Err(ShapeError("a cone needs a non-zero radius".into()));
        }
        Ok(Self::new(Node::Cone {
            half_h,
            r_bottom,
            r_top,
        }))
    }

    /// Union of several shapes (nested unions are flattened).
    pub fn union_all(shapes: Vec<Shape>) -> R {
        let mut flat = Vec::with_capacity(shapes.len());
        for s in shapes {
            match s.node() {
                Node::Union(children) => flat.extend(children.iter().cloned()),
                _ => flat.push(s),
            }
        }
        match flat.len() {
            0 => Err(ShapeError("union of nothing".into())),
            1 => Ok(flat.pop().unwrap()),
            _ => Ok(Self::new(Node::Union(flat))),
        }
    }

    /// `self ∪ other`.
    pub fn union(&self, other: &Shape) -> Shape {
        Self::union_all(vec![self.clone(), other.clone()]).expect("two shapes")
    }

    /// `self ∩ other`.
    pub fn intersect(&self, other: &Shape) -> Shape {
        Self::new(Node::Intersect(self.clone(), other.clone()))
    }

    /// `self − other`.
    pub fn subtract(&self, other: &Shape) -> Shape {
        Self::new(Node::Subtract(self.clone(), other.clone()))
    }

    /// Smooth union with blend radius `k` (`k = 0` is the sharp union).
    pub fn smooth_union(&self, other: &Shape, k: f32) -> R {
        let k = non_negative("blend radius", k)?;
        Ok(if k == 0.0 {
            self.union(other)
        } else {
            Self::new(Node::SmoothUnion(self.clone(), other.clone(), k))
        })
    }

    /// Smooth intersection with blend radius `k`.
    pub fn smooth_intersect(&self, other: &Shape, k: f32) -> R {
        let k = non_negative("blend radius", k)?;
        Ok(if k == 0.0 {
            self.intersect(other)
        } else {
            Self::new(Node::SmoothIntersect(self.clone(), other.clone(), k))
        })
    }

    /// Smooth difference with blend radius `k`.
    pub fn smooth_subtract(&self, other: &Shape, k: f32) -> R {
        let k = non_negative("blend radius", k)?;
        Ok(if k == 0.0 {
            self.subtract(other)
        } else {
            Self::new(Node::SmoothSubtract(self.clone(), other.clone(), k))
        })
    }

    /// Moved by `offset`.
    pub fn translate(&self, offset: DVec3) -> R {
        if !offset.is_finite() || offset.abs().max_element() > MAX_EXTENT {
            return Err(ShapeError(format!(
                "translation must be finite and within {MAX_EXTENT:e}, got {offset}"
            )));
        }
        Ok(match self.node() {
            Node::Translate(o, c) => Self::new(Node::Translate(*o + offset, c.clone())),
            _ => Self::new(Node::Translate(offset, self.clone())),
        })
    }

    /// Rotated by `angle_deg` degrees around `axis` (right-handed).
    pub fn rotate(&self, axis: Vec3, angle_deg: f32) -> R {
        let axis = finite_vec("rotation axis", axis)?;
        if axis.length() < 1e-6 || !angle_deg.is_finite() {
            return Err(ShapeError(
                "rotation needs a non-zero axis and a finite angle".into(),
            ));
        }
        let q =
            DQuat::from_axis_angle(axis.as_dvec3().normalize(), (angle_deg as f64).to_radians());
        Ok(Self::new(Node::Rotate(q, self.clone())))
    }

    /// Scaled uniformly by `s`.
    pub fn scale(&self, s: f32) -> R {
        Ok(Self::new(Node::Scale(positive("scale", s)?, self.clone())))
    }

    /// Scaled by `s` per axis.
    pub fn scale_xyz(&self, s: Vec3) -> R {
        let s = positive_vec("scale", s)?;
        Ok(if s.x == s.y && s.y == s.z {
            Self::new(Node::Scale(s.x, self.clone()))
        } else {
            Self::new(Node::ScaleXyz(s, self.clone()))
        })
    }

    /// `count` copies per axis, `spacing` apart, centred on the origin.
    pub fn repeat(&self, spacing: Vec3, count: [u32; 3]) -> R {
        let spacing = positive_vec("repeat spacing", spacing)?;
        if count.contains(&0) {
            return Err(ShapeError(
                "repeat count must be at least 1 per axis".into(),
            ));
        }
        let total = count.iter().map(|&c| c as u64).product::<u64>();
        if total > 1_000_000 {
            return Err(ShapeError(format!(
                "repeat makes {total} copies; at most 1000000 are allowed"
            )));
        }
        Ok(Self::new(Node::Repeat {
            spacing,
            count,
            child: self.clone(),
        }))
    }

    /// Mirrored across the planes `x = 0`, `y = 0`, `z = 0` where flagged.
    pub fn mirror(&self, axes: [bool; 3]) -> Shape {
        Self::new(Node::Mirror(axes, self.clone()))
    }

    /// Intersection of several shapes (one operator level however many: chains of
    /// intersections are flattened when compiled, and this one is built balanced).
    pub fn intersect_all(mut shapes: Vec<Shape>) -> R {
        if shapes.is_empty() {
            return Err(ShapeError("intersection of nothing".into()));
        }
        while shapes.len() > 1 {
            let mut next = Vec::with_capacity(shapes.len().div_ceil(2));
            let mut it = shapes.into_iter();
            while let Some(a) = it.next() {
                next.push(match it.next() {
                    Some(b) => a.intersect(&b),
                    None => a,
                });
            }
            shapes = next;
        }
        Ok(shapes.pop().expect("one left"))
    }

    /// Smooth union of several shapes with blend radius `k`, as one node (see
    /// [`Node::SmoothUnionAll`]); `k = 0` is the sharp union.
    pub fn smooth_union_all(shapes: Vec<Shape>, k: f32) -> R {
        let k = non_negative("blend radius", k)?;
        if shapes.is_empty() {
            return Err(ShapeError("smooth union of nothing".into()));
        }
        if k == 0.0 || shapes.len() == 1 {
            return Self::union_all(shapes);
        }
        Ok(Self::new(Node::SmoothUnionAll(shapes, k)))
    }

    /// Grown by `r` (shrunk for `r < 0`): the distance less `r`. Growing rounds convex edges.
    pub fn offset(&self, r: f32) -> R {
        if !r.is_finite() || r.abs() as f64 > MAX_EXTENT {
            return Err(ShapeError(format!(
                "offset must be a finite number within {MAX_EXTENT:e}, got {r}"
            )));
        }
        Ok(if r == 0.0 {
            self.clone()
        } else {
            Self::new(Node::Warp(Warp::Offset(r), self.clone()))
        })
    }

    /// A hollow wall of total thickness `thickness` centred on the surface.
    pub fn shell(&self, thickness: f32) -> R {
        let t = positive("shell thickness", thickness)?;
        Ok(Self::new(Node::Warp(Warp::Shell(t * 0.5), self.clone())))
    }

    /// Pulled apart by `2·h` along each axis, the middle stretched (`h` non-negative).
    pub fn elongate(&self, h: Vec3) -> R {
        let h = finite_vec("elongation", h)?;
        if h.min_element() < 0.0 {
            return Err(ShapeError(format!(
                "elongation must not be negative, got {h}"
            )));
        }
        Ok(if h == Vec3::ZERO {
            self.clone()
        } else {
            Self::new(Node::Warp(Warp::Elongate(h), self.clone()))
        })
    }

    /// `n` copies around the Z axis, `360/n` degrees apart (copy 0 is the shape as it is).
    pub fn repeat_polar(&self, n: u32) -> R {
        if n == 0 || n > MAX_POLAR {
            return Err(ShapeError(format!(
                "repeat_polar count must be between 1 and {MAX_POLAR}, got {n}"
            )));
        }
        if n == 1 {
            return Ok(self.clone());
        }
        let b = crate::bounds::shape_bounds(self);
        if !b.is_finite() {
            return Err(ShapeError(
                "cannot repeat an infinite shape (a plane or infinite cylinder)".into(),
            ));
        }
        // A shape outside its sector makes every copy be evaluated at every point.
        let fits = crate::warp::sector_fits(b.lo.truncate(), b.hi.truncate(), n);
        if !fits && n > MAX_POLAR_UNFITTED {
            return Err(ShapeError(format!(
                "repeat_polar: the shape reaches outside its {:.3}° sector around +X, so all copies are evaluated everywhere: at most {MAX_POLAR_UNFITTED} copies then (move it out along +X or make it narrower)",
                360.0 / n as f64
            )));
        }
        Ok(Self::new(Node::Warp(Warp::RepeatPolar(n), self.clone())))
    }

    /// Twisted about the Z axis by `deg_per_unit` degrees per unit of height.
    pub fn twist(&self, deg_per_unit: f32) -> R {
        if !deg_per_unit.is_finite() || deg_per_unit.abs() > 36_000.0 {
            return Err(ShapeError(format!(
                "twist must be a finite number of degrees per unit within 36000, got {deg_per_unit}"
            )));
        }
        if deg_per_unit == 0.0 {
            return Ok(self.clone());
        }
        let b = crate::bounds::shape_bounds(self);
        if !b.is_finite() {
            return Err(ShapeError(
                "cannot twist an infinite shape (a plane or infinite cylinder)".into(),
            ));
        }
        Ok(Self::new(Node::Warp(
            Warp::Twist(deg_per_unit.to_radians()),
            self.clone(),
        )))
    }

    /// Bent: its X axis curled towards +Z by `deg_per_unit` degrees per unit along it.
    pub fn bend(&self, deg_per_unit: f32) -> R {
        if !deg_per_unit.is_finite() || deg_per_unit.abs() > 36_000.0 {
            return Err(ShapeError(format!(
                "bend must be a finite number of degrees per unit within 36000, got {deg_per_unit}"
            )));
        }
        if deg_per_unit == 0.0 {
            return Ok(self.clone());
        }
        if !crate::bounds::shape_bounds(self).is_finite() {
            return Err(ShapeError(
                "cannot bend an infinite shape (a plane or infinite cylinder)".into(),
            ));
        }
        Ok(Self::new(Node::Warp(
            Warp::Bend(deg_per_unit.to_radians()),
            self.clone(),
        )))
    }

    /// Gradient noise of amplitude `amplitude` and feature size `scale` added to the surface
    /// (rock, terrain); the same `seed` gives the same noise.
    pub fn displace_noise(&self, amplitude: f32, scale: f32, seed: u32) -> R {
        let amplitude = positive("noise amplitude", amplitude)?;
        let scale = positive("noise scale", scale)?;
        if amplitude > scale {
            return Err(ShapeError(format!(
                "noise amplitude {amplitude} must not exceed its scale {scale} (the surface would fold)"
            )));
        }
        Ok(Self::new(Node::Warp(
            Warp::Noise {
                amplitude,
                scale,
                seed,
            },
            self.clone(),
        )))
    }

    /// A heightfield terrain (validated when made: see [`crate::heightfield::Heightfield::new`]).
    pub fn heightfield(h: Arc<crate::heightfield::Heightfield>) -> Shape {
        Self::new(Node::Heightfield(h))
    }

    /// The 2D `profile` swept by `sweep` into a solid.
    pub fn sweep(profile: Profile, sweep: Sweep) -> R {
        let profile = profile.validated()?;
        match sweep {
            Sweep::Extrude(h) => {
                positive("extrusion half-height", h)?;
            }
            Sweep::Revolve(o) => {
                if !o.is_finite() || o.abs() as f64 > MAX_EXTENT {
                    return Err(ShapeError(format!(
                        "revolve offset must be finite, got {o}"
                    )));
                }
            }
        }
        Ok(Self::new(Node::Sweep(sweep, Arc::new(profile))))
    }

    /// With material `m`.
    pub fn with_material(&self, m: Material) -> R {
        if !m.color.is_finite() || !m.emissive.is_finite() {
            return Err(ShapeError("material values must be finite".into()));
        }
        let m = Material {
            color: m.color.clamp(Vec3::ZERO, Vec3::ONE),
            emissive: m.emissive.clamp(0.0, 1.0),
        };
        Ok(Self::new(Node::Material(m, self.clone())))
    }

    /// Number of nodes in the tree (shared subtrees counted each time they are used).
    pub fn node_count(&self) -> usize {
        1 + match self.node() {
            Node::Union(c) => c.iter().map(Shape::node_count).sum(),
            Node::Intersect(a, b)
            | Node::Subtract(a, b)
            | Node::SmoothUnion(a, b, _)
            | Node::SmoothIntersect(a, b, _)
            | Node::SmoothSubtract(a, b, _) => a.node_count() + b.node_count(),
            Node::Translate(_, c)
            | Node::Rotate(_, c)
            | Node::Scale(_, c)
            | Node::ScaleXyz(_, c)
            | Node::Mirror(_, c)
            | Node::Material(_, c)
            | Node::Warp(_, c) => c.node_count(),
            Node::SmoothUnionAll(c, _) => c.iter().map(Shape::node_count).sum(),
            Node::Repeat { child, .. } => child.node_count(),
            _ => 0,
        }
    }
}
