//! The shape half of the script language: primitives, CSG operators and functions, and the chainable
//! transform/material methods, all wrapping the validated constructors of [`crate::shape::Shape`].
//!
//! Script values are [`ScriptShape`]s: a shape plus its node count and depth, kept up to date on every
//! construction so that size limits are checked in constant time (a shape that reuses itself, such as
//! `s = s | s` in a loop, doubles its node count each time without using more memory, and the limit must
//! still stop it).

use super::args::{self, fail, finite, flag, num, RResult};
use super::MAX_SHAPE_DEPTH;
use crate::shape::{Axis, Material, Node, Shape, ShapeError};
use crate::tape;
use glam::Vec3;
use rhai::{Dynamic, Engine};

/// A shape as a script value (registered under the type name `Shape`).
#[derive(Clone, Debug)]
pub struct ScriptShape {
    pub shape: Shape,
    /// Nodes in the tree, shared subtrees counted each time they are used (saturating).
    pub nodes: usize,
    /// Longest root-to-leaf chain of nodes.
    pub depth: usize,
    /// Most operators on a root-to-leaf path, counted as the evaluator nests them (chains of
    /// unions, intersections and differences are one level, transforms none): at most
    /// [`tape::MAX_DEPTH`].
    pub levels: usize,
}

/// What to write instead of the chain that made `node` too deep: the n-ary form of its
/// operator (one level and two nodes deep however many shapes it holds).
fn too_deep_hint(node: &Node) -> &'static str {
    match node {
        Node::Subtract(..) | Node::SmoothSubtract(..) => {
            "to cut many shapes away, subtract them all at once: s - union_all(cuts) (or smooth_subtract(s, union_all(cuts), k)), one level however many they are"
        }
        Node::Intersect(..) | Node::SmoothIntersect(..) => {
            "to intersect many shapes use intersect_all, one level however many they are"
        }
        Node::Translate(..)
        | Node::Rotate(..)
        | Node::Scale(..)
        | Node::ScaleXyz(..)
        | Node::Mirror(..)
        | Node::Material(..) => {
            "each transform is a node: apply one transform in place of a chain of them"
        }
        _ => {
            "to combine many shapes use union_all, smooth_union_all or intersect_all, one level however many they hold (and cut many away at once with s - union_all(cuts))"
        }
    }
}

/// Builds [`ScriptShape`]s, enforcing the size limits.
#[derive(Clone, Copy, Debug)]
pub struct Rules {
    pub max_nodes: usize,
}

impl Rules {
    pub(super) fn check(
        &self,
        func: &str,
        built: Result<Shape, ShapeError>,
        nodes: usize,
        depth: usize,
        levels: usize,
    ) -> RResult<ScriptShape> {
        // Shape errors already name what is wrong ("box half-size.y must be positive, got -2").
        let shape = built.or_else(|e| fail(e.to_string()))?;
        if nodes > self.max_nodes {
            return fail(format!(
                "{func}: shape has too many nodes ({nodes}; at most {} allowed)",
                self.max_nodes
            ));
        }
        if depth > MAX_SHAPE_DEPTH {
            return fail(format!(
                "{func}: shape is nested too deeply ({depth} nodes from its root to a leaf; at most {MAX_SHAPE_DEPTH}); {}",
                too_deep_hint(shape.node())
            ));
        }
        if levels > tape::MAX_DEPTH {
            return fail(format!(
                "{func}: shape is nested too deeply ({levels} levels of operators; the evaluator takes at most {}); {}",
                tape::MAX_DEPTH,
                too_deep_hint(shape.node())
            ));
        }
        Ok(ScriptShape {
            shape,
            nodes,
            depth,
            levels,
        })
    }

    /// A primitive.
    pub(super) fn leaf(
        &self,
        func: &str,
        built: Result<Shape, ShapeError>,
    ) -> RResult<ScriptShape> {
        self.check(func, built, 1, 1, 0)
    }

    /// An operator over one child: one node and one level above it.
    fn unary(
        &self,
        func: &str,
        child: &ScriptShape,
        built: Result<Shape, ShapeError>,
    ) -> RResult<ScriptShape> {
        // (Operators that change nothing return the child itself.)
        let same = built
            .as_ref()
            .is_ok_and(|b| std::sync::Arc::ptr_eq(&b.0, &child.shape.0));
        if same {
            return Ok(child.clone());
        }
        self.check(
            func,
            built,
            child.nodes.saturating_add(1),
            child.depth + 1,
            child.levels + 1,
        )
    }

    /// One node over `items` (`own` nodes of its own, `extra_depth` of them on the way to the
    /// deepest item: 1 for an n-ary node, a balanced tree's height for one of binary nodes), one
    /// level above the deepest item.
    fn nary(
        &self,
        func: &str,
        items: &[ScriptShape],
        own: usize,
        extra_depth: usize,
        built: impl FnOnce() -> Result<Shape, ShapeError>,
    ) -> RResult<ScriptShape> {
        let (mut nodes, mut depth, mut levels) = (own, 0usize, 0usize);
        for s in items {
            nodes = nodes.saturating_add(s.nodes);
            depth = depth.max(s.depth);
            levels = levels.max(s.levels);
            if nodes > self.max_nodes {
                // Fail before building a huge child list.
                return fail(format!(
                    "{func}: shape has too many nodes (more than {}; at most {} allowed)",
                    self.max_nodes, self.max_nodes
                ));
            }
        }
        if items.len() == 1 {
            return Ok(items[0].clone());
        }
        self.check(func, built(), nodes, depth + extra_depth, levels + 1)
    }

    /// One node above `child` (a translation of a translation folds into one node).
    fn wrap(
        &self,
        func: &str,
        child: &ScriptShape,
        built: Result<Shape, ShapeError>,
    ) -> RResult<ScriptShape> {
        let folded = matches!(child.shape.node(), Node::Translate(..))
            && matches!(built.as_ref().map(Shape::node), Ok(Node::Translate(..)));
        let extra = usize::from(!folded);
        self.check(
            func,
            built,
            child.nodes.saturating_add(extra),
            child.depth + extra,
            child.levels,
        )
    }

    /// One node above `a` and `b`.
    fn pair(
        &self,
        func: &str,
        a: &ScriptShape,
        b: &ScriptShape,
        built: Result<Shape, ShapeError>,
    ) -> RResult<ScriptShape> {
        let nodes = a.nodes.saturating_add(b.nodes).saturating_add(1);
        // The evaluator flattens chains: `a − b` whose `a` is a difference (and whose `b` is a
        // union) and `a ∩ b` whose operands are intersections are one level.
        let flat = |x: &ScriptShape, chain: bool| x.levels - usize::from(chain);
        let levels = match built.as_ref().map(Shape::node) {
            Ok(Node::Subtract(..)) => flat(a, matches!(a.shape.node(), Node::Subtract(..)))
                .max(flat(b, matches!(b.shape.node(), Node::Union(_)))),
            Ok(Node::Intersect(..)) => flat(a, matches!(a.shape.node(), Node::Intersect(..)))
                .max(flat(b, matches!(b.shape.node(), Node::Intersect(..)))),
            _ => a.levels.max(b.levels),
        } + 1;
        self.check(func, built, nodes, a.depth.max(b.depth) + 1, levels)
    }

    /// The union of `items`, flattening nested unions as [`Shape::union_all`] does.
    fn union(&self, func: &str, items: &[ScriptShape]) -> RResult<ScriptShape> {
        let (mut nodes, mut depth, mut levels) = (0usize, 0usize, 0usize);
        for s in items {
            let is_union = usize::from(matches!(s.shape.node(), Node::Union(_)));
            nodes = nodes.saturating_add(s.nodes - is_union);
            depth = depth.max(s.depth - is_union);
            levels = levels.max(s.levels - is_union);
            if nodes > self.max_nodes {
                break; // fail before building a huge child list
            }
        }
        let built = if nodes > self.max_nodes {
            Ok(items[0].shape.clone()) // rejected by `check` on the count
        } else {
            Shape::union_all(items.iter().map(|s| s.shape.clone()).collect())
        };
        let single = items.len() == 1;
        let (nodes, depth, levels) = if single {
            (items[0].nodes, items[0].depth, items[0].levels)
        } else {
            (nodes.saturating_add(1), depth + 1, levels + 1)
        };
        self.check(func, built, nodes, depth, levels)
    }
}

/// Register the type, primitives, operators, combinators and methods.
pub fn register(engine: &mut Engine, rules: Rules) {
    engine.register_type_with_name::<ScriptShape>("Shape");
    register_primitives(engine, rules);
    register_operators(engine, rules);
    register_combinators(engine, rules);
    register_transforms(engine, rules);
    register_warps(engine, rules);
    super::profiles::register(engine, rules);
    register_materials(engine, rules);
}

fn register_primitives(engine: &mut Engine, rules: Rules) {
    engine.register_fn("sphere", move |r: Dynamic| {
        rules.leaf("sphere", Shape::sphere(num(&r, "sphere", "radius")?))
    });
    engine.register_fn("box", move |x: Dynamic, y: Dynamic, z: Dynamic| {
        rules.leaf(
            "box",
            Shape::cuboid(args::vec3(&x, &y, &z, "box", "half-size")?),
        )
    });
    engine.register_fn(
        "round_box",
        move |x: Dynamic, y: Dynamic, z: Dynamic, r: Dynamic| {
            let half = args::vec3(&x, &y, &z, "round_box", "half-size")?;
            rules.leaf(
                "round_box",
                Shape::round_box(half, num(&r, "round_box", "radius")?),
            )
        },
    );
    engine.register_fn(
        "plane",
        move |x: Dynamic, y: Dynamic, z: Dynamic, d: Dynamic| {
            let n = args::vec3(&x, &y, &z, "plane", "normal")?;
            rules.leaf("plane", Shape::plane(n, num(&d, "plane", "offset")? as f64))
        },
    );
    engine.register_fn(
        "capsule",
        move |ax: Dynamic,
              ay: Dynamic,
              az: Dynamic,
              bx: Dynamic,
              by: Dynamic,
              bz: Dynamic,
              r: Dynamic| {
            let a = args::vec3(&ax, &ay, &az, "capsule", "start")?;
            let b = args::vec3(&bx, &by, &bz, "capsule", "end")?;
            rules.leaf(
                "capsule",
                Shape::capsule(a, b, num(&r, "capsule", "radius")?),
            )
        },
    );
    engine.register_fn("cylinder", move |r: Dynamic, h: Dynamic| {
        let (r, h) = (
            num(&r, "cylinder", "radius")?,
            num(&h, "cylinder", "half-height")?,
        );
        rules.leaf("cylinder", Shape::cylinder(r, h))
    });
    for (name, axis) in [
        ("cylinder_x", Axis::X),
        ("cylinder_y", Axis::Y),
        ("cylinder_z", Axis::Z),
    ] {
        engine.register_fn(name, move |r: Dynamic| {
            rules.leaf(
                name,
                Shape::infinite_cylinder(axis, num(&r, name, "radius")?),
            )
        });
    }
    engine.register_fn("torus", move |major: Dynamic, minor: Dynamic| {
        let major = num(&major, "torus", "major radius")?;
        rules.leaf(
            "torus",
            Shape::torus(major, num(&minor, "torus", "minor radius")?),
        )
    });
    engine.register_fn("cone", move |h: Dynamic, rb: Dynamic, rt: Dynamic| {
        let h = num(&h, "cone", "half-height")?;
        let (rb, rt) = (
            num(&rb, "cone", "bottom radius")?,
            num(&rt, "cone", "top radius")?,
        );
        rules.leaf("cone", Shape::cone(h, rb, rt))
    });
}

fn register_operators(engine: &mut Engine, rules: Rules) {
    engine.register_fn("|", move |a: ScriptShape, b: ScriptShape| {
        rules.union("operator |", &[a, b])
    });
    engine.register_fn("&", move |a: ScriptShape, b: ScriptShape| {
        rules.pair("operator &", &a, &b, Ok(a.shape.intersect(&b.shape)))
    });
    engine.register_fn("-", move |a: ScriptShape, b: ScriptShape| {
        rules.pair("operator -", &a, &b, Ok(a.shape.subtract(&b.shape)))
    });
}

/// Two shape arguments of `func`.
fn two(a: &Dynamic, b: &Dynamic, func: &str) -> RResult<(ScriptShape, ScriptShape)> {
    Ok((
        args::shape(a, func, "first argument")?,
        args::shape(b, func, "second argument")?,
    ))
}

fn register_combinators(engine: &mut Engine, rules: Rules) {
    engine.register_fn("union", move |a: Dynamic, b: Dynamic| {
        let (a, b) = two(&a, &b, "union")?;
        rules.union("union", &[a, b])
    });
    engine.register_fn("intersect", move |a: Dynamic, b: Dynamic| {
        let (a, b) = two(&a, &b, "intersect")?;
        rules.pair("intersect", &a, &b, Ok(a.shape.intersect(&b.shape)))
    });
    engine.register_fn("subtract", move |a: Dynamic, b: Dynamic| {
        let (a, b) = two(&a, &b, "subtract")?;
        rules.pair("subtract", &a, &b, Ok(a.shape.subtract(&b.shape)))
    });
    engine.register_fn("smooth_union", move |a: Dynamic, b: Dynamic, k: Dynamic| {
        let (a, b) = two(&a, &b, "smooth_union")?;
        let k = num(&k, "smooth_union", "blend radius")?;
        if k == 0.0 {
            return rules.union("smooth_union", &[a, b]);
        }
        rules.pair("smooth_union", &a, &b, a.shape.smooth_union(&b.shape, k))
    });
    engine.register_fn(
        "smooth_intersect",
        move |a: Dynamic, b: Dynamic, k: Dynamic| {
            let (a, b) = two(&a, &b, "smooth_intersect")?;
            let k = num(&k, "smooth_intersect", "blend radius")?;
            rules.pair(
                "smooth_intersect",
                &a,
                &b,
                a.shape.smooth_intersect(&b.shape, k),
            )
        },
    );
    engine.register_fn(
        "smooth_subtract",
        move |a: Dynamic, b: Dynamic, k: Dynamic| {
            let (a, b) = two(&a, &b, "smooth_subtract")?;
            let k = num(&k, "smooth_subtract", "blend radius")?;
            rules.pair(
                "smooth_subtract",
                &a,
                &b,
                a.shape.smooth_subtract(&b.shape, k),
            )
        },
    );
    engine.register_fn("smooth_union_all", move |list: Dynamic, k: Dynamic| {
        let shapes = shape_list(&list, "smooth_union_all")?;
        let k = num(&k, "smooth_union_all", "blend radius")?;
        if k == 0.0 {
            return rules.union("smooth_union_all", &shapes);
        }
        rules.nary("smooth_union_all", &shapes, 1, 1, || {
            Shape::smooth_union_all(shapes.iter().map(|s| s.shape.clone()).collect(), k)
        })
    });
    engine.register_fn("intersect_all", move |list: Dynamic| {
        let shapes = shape_list(&list, "intersect_all")?;
        // A balanced tree of intersections: one level for the evaluator, which flattens it.
        let height = (usize::BITS - (shapes.len() - 1).leading_zeros()) as usize;
        rules.nary("intersect_all", &shapes, shapes.len() - 1, height, || {
            Shape::intersect_all(shapes.iter().map(|s| s.shape.clone()).collect())
        })
    });
    engine.register_fn("union_all", move |list: Dynamic| {
        let items = args::array(&list, "union_all", "argument")?;
        if items.is_empty() {
            return fail("union_all: the array is empty");
        }
        let shapes = items
            .iter()
            .enumerate()
            .map(|(i, v)| args::shape(v, "union_all", &format!("item {i}")))
            .collect::<RResult<Vec<_>>>()?;
        rules.union("union_all", &shapes)
    });
}

/// The non-empty array of shapes `func` takes.
fn shape_list(list: &Dynamic, func: &str) -> RResult<Vec<ScriptShape>> {
    let items = args::array(list, func, "argument")?;
    if items.is_empty() {
        return fail(format!("{func}: the array is empty"));
    }
    items
        .iter()
        .enumerate()
        .map(|(i, v)| args::shape(v, func, &format!("item {i}")))
        .collect()
}

/// The one-operand operators: offsets, shells, elongation, polar repetition, twist, bend, noise.
fn register_warps(engine: &mut Engine, rules: Rules) {
    for name in ["offset", "round"] {
        engine.register_fn(name, move |s: Dynamic, r: Dynamic| {
            let s = args::shape(&s, name, "the receiver")?;
            let r = finite(&r, name, "radius")?;
            if name == "round" && r < 0.0 {
                return fail(format!(
                    "round: radius must not be negative, got {r} (use offset to shrink)"
                ));
            }
            rules.unary(name, &s, s.shape.offset(r))
        });
    }
    engine.register_fn("shell", move |s: Dynamic, t: Dynamic| {
        let s = args::shape(&s, "shell", "the receiver")?;
        let t = num(&t, "shell", "thickness")?;
        rules.unary("shell", &s, s.shape.shell(t))
    });
    engine.register_fn(
        "elongate",
        move |s: Dynamic, x: Dynamic, y: Dynamic, z: Dynamic| {
            let s = args::shape(&s, "elongate", "the receiver")?;
            let h = args::vec3(&x, &y, &z, "elongate", "half-length")?;
            rules.unary("elongate", &s, s.shape.elongate(h))
        },
    );
    engine.register_fn("repeat_polar", move |s: Dynamic, n: Dynamic| {
        let s = args::shape(&s, "repeat_polar", "the receiver")?;
        let n = args::count(&n, "repeat_polar", "count")?;
        rules.unary("repeat_polar", &s, s.shape.repeat_polar(n))
    });
    engine.register_fn("twist", move |s: Dynamic, rate: Dynamic| {
        let s = args::shape(&s, "twist", "the receiver")?;
        let rate = finite(&rate, "twist", "degrees per unit")?;
        rules.unary("twist", &s, s.shape.twist(rate))
    });
    engine.register_fn("bend", move |s: Dynamic, rate: Dynamic| {
        let s = args::shape(&s, "bend", "the receiver")?;
        let rate = finite(&rate, "bend", "degrees per unit")?;
        rules.unary("bend", &s, s.shape.bend(rate))
    });
    engine.register_fn(
        "displace_noise",
        move |s: Dynamic, a: Dynamic, scale: Dynamic, seed: Dynamic| {
            let s = args::shape(&s, "displace_noise", "the receiver")?;
            let a = num(&a, "displace_noise", "amplitude")?;
            let scale = num(&scale, "displace_noise", "scale")?;
            let seed = args::seed(&seed, "displace_noise")?;
            rules.unary("displace_noise", &s, s.shape.displace_noise(a, scale, seed))
        },
    );
}

fn register_transforms(engine: &mut Engine, rules: Rules) {
    for name in ["at", "translate"] {
        engine.register_fn(
            name,
            move |s: Dynamic, x: Dynamic, y: Dynamic, z: Dynamic| {
                let s = args::shape(&s, name, "the receiver")?;
                let v = args::vec3(&x, &y, &z, name, "offset")?.as_dvec3();
                rules.wrap(name, &s, s.shape.translate(v))
            },
        );
    }
    engine.register_fn(
        "rotate",
        move |s: Dynamic, x: Dynamic, y: Dynamic, z: Dynamic, deg: Dynamic| {
            let s = args::shape(&s, "rotate", "the receiver")?;
            let axis = args::vec3(&x, &y, &z, "rotate", "axis")?;
            let deg = num(&deg, "rotate", "angle")?;
            rules.wrap("rotate", &s, s.shape.rotate(axis, deg))
        },
    );
    for (name, axis) in [
        ("rotate_x", Vec3::X),
        ("rotate_y", Vec3::Y),
        ("rotate_z", Vec3::Z),
    ] {
        engine.register_fn(name, move |s: Dynamic, deg: Dynamic| {
            let s = args::shape(&s, name, "the receiver")?;
            let deg = num(&deg, name, "angle")?;
            rules.wrap(name, &s, s.shape.rotate(axis, deg))
        });
    }
    engine.register_fn("scale", move |s: Dynamic, k: Dynamic| {
        let s = args::shape(&s, "scale", "the receiver")?;
        let k = num(&k, "scale", "factor")?;
        rules.wrap("scale", &s, s.shape.scale(k))
    });
    engine.register_fn(
        "scale_xyz",
        move |s: Dynamic, x: Dynamic, y: Dynamic, z: Dynamic| {
            let s = args::shape(&s, "scale_xyz", "the receiver")?;
            let k = args::vec3(&x, &y, &z, "scale_xyz", "factor")?;
            rules.wrap("scale_xyz", &s, s.shape.scale_xyz(k))
        },
    );
    engine.register_fn(
        "repeat",
        move |s: Dynamic,
              sx: Dynamic,
              sy: Dynamic,
              sz: Dynamic,
              nx: Dynamic,
              ny: Dynamic,
              nz: Dynamic| {
            let s = args::shape(&s, "repeat", "the receiver")?;
            let spacing = args::vec3(&sx, &sy, &sz, "repeat", "spacing")?;
            let c = |v: &Dynamic, axis: &str| args::count(v, "repeat", &format!("count {axis}"));
            let counts = [c(&nx, "x")?, c(&ny, "y")?, c(&nz, "z")?];
            rules.unary("repeat", &s, s.shape.repeat(spacing, counts))
        },
    );
    engine.register_fn(
        "mirror",
        move |s: Dynamic, x: Dynamic, y: Dynamic, z: Dynamic| {
            let s = args::shape(&s, "mirror", "the receiver")?;
            let f = |v: &Dynamic, axis: &str| flag(v, "mirror", &format!("{axis} flag"));
            let axes = [f(&x, "x")?, f(&y, "y")?, f(&z, "z")?];
            rules.unary("mirror", &s, Ok(s.shape.mirror(axes)))
        },
    );
}

/// An RGB colour with every channel finite and in `0..=1`.
pub fn rgb(r: &Dynamic, g: &Dynamic, b: &Dynamic, func: &str) -> RResult<Vec3> {
    let c = |v: &Dynamic, ch: &str| -> RResult<f32> {
        let x = finite(v, func, ch)?;
        if !(0.0..=1.0).contains(&x) {
            return fail(format!(
                "{func}: {ch} must be between 0 and 1, got {x} (use color_hex for 0..255 values)"
            ));
        }
        Ok(x)
    };
    Ok(Vec3::new(c(r, "red")?, c(g, "green")?, c(b, "blue")?))
}

/// `#rrggbb` (the `#` optional) as an RGB colour in `0..=1`.
fn parse_hex(text: &str) -> Option<Vec3> {
    let hex = text.strip_prefix('#').unwrap_or(text);
    if hex.len() != 6 || !hex.is_ascii() {
        return None;
    }
    let ch = |i: usize| {
        u8::from_str_radix(&hex[i..i + 2], 16)
            .ok()
            .map(|v| v as f32 / 255.0)
    };
    Some(Vec3::new(ch(0)?, ch(2)?, ch(4)?))
}

fn painted(
    rules: Rules,
    func: &str,
    s: &Dynamic,
    color: Vec3,
    emissive: f32,
) -> RResult<ScriptShape> {
    let s = args::shape(s, func, "the receiver")?;
    rules.wrap(
        func,
        &s,
        s.shape.with_material(Material { color, emissive }),
    )
}

fn register_materials(engine: &mut Engine, rules: Rules) {
    engine.register_fn(
        "color",
        move |s: Dynamic, r: Dynamic, g: Dynamic, b: Dynamic| {
            painted(rules, "color", &s, rgb(&r, &g, &b, "color")?, 0.0)
        },
    );
    engine.register_fn(
        "glow",
        move |s: Dynamic, r: Dynamic, g: Dynamic, b: Dynamic| {
            painted(rules, "glow", &s, rgb(&r, &g, &b, "glow")?, 1.0)
        },
    );
    engine.register_fn("color_hex", move |s: Dynamic, hex: Dynamic| {
        let text = args::string(&hex, "color_hex", "colour")?;
        match parse_hex(&text) {
            Some(c) => painted(rules, "color_hex", &s, c, 0.0),
            None => fail(format!("color_hex: expected \"#rrggbb\", got \"{text}\"")),
        }
    });
}
