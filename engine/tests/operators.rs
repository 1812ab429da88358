//! The designers' operators (n-ary blends, polar repetition, offsets, shells, elongation, swept
//! profiles, twist, noise): per node, a 1-Lipschitz bound on sampled pairs, exact where
//! `levels/README.md` says exact (against `f64` references), SIMD lanes equal to `f32` bit for
//! bit, gradients against central differences; and the script side (the over-deep error, the
//! 400-sphere cave, 10,000 operands in one blend).

use engine::primitive::{f32x16, f32x4, f32x8, V3};
use engine::shape::{Profile, Sweep};
use engine::tape::{compile, Tape};
use engine::Shape;
use glam::{DVec3, Vec2, Vec3};
use proptest::prelude::*;

fn sphere(r: f32, at: Vec3) -> Shape {
    Shape::sphere(r).unwrap().translate(at.as_dvec3()).unwrap()
}

fn cuboid(h: Vec3, at: Vec3) -> Shape {
    Shape::cuboid(h).unwrap().translate(at.as_dvec3()).unwrap()
}

/// Every new node, by name, as a designer would build it.
fn nodes() -> Vec<(&'static str, Shape)> {
    let blobs: Vec<Shape> = (0..6)
        .map(|i| {
            let a = i as f32;
            sphere(
                0.6 + 0.1 * a,
                Vec3::new(a.cos() * 1.5, a.sin() * 1.2, 0.3 * a - 0.5),
            )
        })
        .chain([cuboid(Vec3::new(0.8, 0.3, 0.5), Vec3::new(0.2, 0.4, 0.0))])
        .collect();
    let polygon = Profile::Polygon(vec![
        Vec2::new(-1.0, -1.0),
        Vec2::new(1.5, -1.0),
        Vec2::new(1.5, 0.2),
        Vec2::new(0.0, 0.2),
        Vec2::new(0.0, 1.5),
        Vec2::new(-1.0, 1.5),
    ]);
    vec![
        (
            "smooth_union_all",
            Shape::smooth_union_all(blobs.clone(), 0.7).unwrap(),
        ),
        (
            "intersect_all",
            Shape::intersect_all(blobs[..3].to_vec()).unwrap(),
        ),
        (
            "repeat_polar fitted",
            cuboid(Vec3::new(0.5, 0.4, 1.0), Vec3::new(3.0, 0.0, 0.0))
                .repeat_polar(8)
                .unwrap(),
        ),
        (
            "repeat_polar unfitted",
            cuboid(Vec3::new(1.0, 0.4, 0.5), Vec3::new(0.5, 0.0, 0.0))
                .repeat_polar(5)
                .unwrap(),
        ),
        (
            "offset",
            cuboid(Vec3::new(1.0, 0.5, 0.7), Vec3::ZERO)
                .offset(0.3)
                .unwrap(),
        ),
        (
            "offset shrink",
            Shape::union_all(blobs[..2].to_vec())
                .unwrap()
                .offset(-0.2)
                .unwrap(),
        ),
        ("shell", Shape::sphere(1.5).unwrap().shell(0.2).unwrap()),
        (
            "elongate",
            Shape::sphere(0.7)
                .unwrap()
                .elongate(Vec3::new(1.0, 0.5, 0.0))
                .unwrap(),
        ),
        (
            "extrude polygon",
            Shape::sweep(polygon.clone(), Sweep::Extrude(0.8)).unwrap(),
        ),
        (
            "revolve polygon",
            Shape::sweep(polygon, Sweep::Revolve(1.0)).unwrap(),
        ),
        (
            "revolve arc",
            Shape::sweep(
                Profile::Arc {
                    radius: 1.0,
                    thickness: 0.15,
                    aperture: 2.0,
                },
                Sweep::Revolve(0.5),
            )
            .unwrap(),
        ),
        (
            "extrude round rect",
            Shape::sweep(
                Profile::Rect {
                    half: Vec2::new(1.0, 0.6),
                    r: 0.3,
                },
                Sweep::Extrude(0.4),
            )
            .unwrap(),
        ),
        (
            "twist",
            cuboid(Vec3::new(1.0, 0.4, 2.0), Vec3::ZERO)
                .twist(40.0)
                .unwrap(),
        ),
        (
            "bend",
            cuboid(Vec3::new(2.0, 0.3, 0.25), Vec3::new(0.5, 0.0, 0.2))
                .bend(25.0)
                .unwrap(),
        ),
        (
            "displace_noise",
            Shape::sphere(1.6)
                .unwrap()
                .displace_noise(0.15, 0.8, 7)
                .unwrap(),
        ),
        (
            "heightfield",
            Shape::heightfield(std::sync::Arc::new(
                engine::heightfield::Heightfield::noise(33, Vec2::new(3.0, 2.5), 1.5, 2.0, 4, 0.5)
                    .unwrap(),
            )),
        ),
    ]
}

fn tape(s: &Shape) -> Tape {
    compile(s, DVec3::ZERO).unwrap()
}

fn v(p: [f32; 3]) -> Vec3 {
    Vec3::from_array(p)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(384))]

    /// `|f(a) − f(b)| ≤ |a − b|` for pairs near and far apart, for every node.
    #[test]
    fn every_node_is_1_lipschitz(
        a in prop::array::uniform3(-4.0f32..4.0),
        d in prop::array::uniform3(-1.0f32..1.0),
        far in prop::bool::ANY,
    ) {
        let (a, d) = (v(a), v(d) * if far { 3.0 } else { 0.05 });
        let b = a + d;
        for (name, s) in nodes() {
            let t = tape(&s);
            let (fa, fb) = (t.eval(a) as f64, t.eval(b) as f64);
            let dist = (b.as_dvec3() - a.as_dvec3()).length();
            prop_assert!(
                (fa - fb).abs() <= dist * (1.0 + 1e-4) + 2e-6,
                "{name}: |{fa} − {fb}| > {dist} between {a} and {b}"
            );
        }
    }

    /// Sixteen, eight and four lanes give each lane's `f32` value bit for bit, and the gradient
    /// trees on four and eight lanes each lane's `f32` value and gradient.
    #[test]
    fn lanes_equal_scalars_bit_for_bit(
        pts in prop::collection::vec(prop::array::uniform3(-4.0f32..4.0), 16),
    ) {
        let xs: [f32; 16] = std::array::from_fn(|i| pts[i][0]);
        let ys: [f32; 16] = std::array::from_fn(|i| pts[i][1]);
        let zs: [f32; 16] = std::array::from_fn(|i| pts[i][2]);
        for (name, s) in nodes() {
            let t = tape(&s);
            let want: Vec<u32> = (0..16).map(|i| t.eval(v(pts[i])).to_bits()).collect();
            let got16 = t.eval16(f32x16::new(xs), f32x16::new(ys), f32x16::new(zs)).to_array();
            let got4 = t.eval4(
                f32x4::new(xs[..4].try_into().unwrap()),
                f32x4::new(ys[..4].try_into().unwrap()),
                f32x4::new(zs[..4].try_into().unwrap()),
            ).to_array();
            for i in 0..16 {
                prop_assert_eq!(got16[i].to_bits(), want[i], "{} lane {} of 16", name, i);
            }
            for i in 0..4 {
                prop_assert_eq!(got4[i].to_bits(), want[i], "{} lane {} of 4", name, i);
            }
            let got8 = t.eval_lanes(V3::new(
                f32x8::new(xs[..8].try_into().unwrap()),
                f32x8::new(ys[..8].try_into().unwrap()),
                f32x8::new(zs[..8].try_into().unwrap()),
            )).to_array();
            for i in 0..8 {
                prop_assert_eq!(got8[i].to_bits(), want[i], "{} lane {} of 8", name, i);
            }
            let p8 = V3::new(
                f32x8::new(xs[..8].try_into().unwrap()),
                f32x8::new(ys[..8].try_into().unwrap()),
                f32x8::new(zs[..8].try_into().unwrap()),
            );
            let g8 = t.gradient_lanes(p8);
            for i in 0..8 {
                let g1 = t.gradient_lanes(V3::new(xs[i], ys[i], zs[i]));
                prop_assert_eq!(g1.v.to_bits(), want[i], "{} gradient value", name);
                prop_assert_eq!(g8.v.to_array()[i].to_bits(), want[i], "{} 8-lane gradient value", name);
                let g8i = [g8.g.x.to_array()[i], g8.g.y.to_array()[i], g8.g.z.to_array()[i]];
                let g1a = [g1.g.x, g1.g.y, g1.g.z];
                prop_assert_eq!(g8i.map(f32::to_bits), g1a.map(f32::to_bits), "{} gradient lane {}", name, i);
            }
        }
    }

    /// The gradient trees' gradients match central differences of the value, wherever the
    /// differences are stable (two step sizes agree, and both one-sided ones: not at a kink).
    #[test]
    fn gradients_match_central_differences(p in prop::array::uniform3(-4.0f32..4.0)) {
        let p = v(p);
        for (name, s) in nodes() {
            let t = tape(&s);
            let fd = |h: f32| {
                let c = |e: Vec3| (t.eval(p + e * h) - t.eval(p - e * h)) / (2.0 * h);
                Vec3::new(c(Vec3::X), c(Vec3::Y), c(Vec3::Z))
            };
            let (a, b) = (fd(2e-3), fd(1e-3));
            // One-sided differences disagree at a kink the central ones straddle evenly (the
            // axis of a polar repetition, where every copy is as near).
            let h = 1e-3;
            let one_sided = |e: Vec3| {
                let f0 = t.eval(p);
                ((t.eval(p + e * h) - f0) / h - (f0 - t.eval(p - e * h)) / h).abs()
            };
            // (A kink within a step of the point moves the central difference by up to half the
            // one-sided jump, so kinks are taken from a jump of 1.5e-2: an unnoticed one moves it
            // by under the 1e-2 the gradient is held to.)
            let bent = [Vec3::X, Vec3::Y, Vec3::Z].iter().any(|&e| one_sided(e) > 1.5e-2);
            if (a - b).length() > 2e-3 || bent {
                continue; // a kink between the probes
            }
            let g = t.gradient_lanes(V3::new(p.x, p.y, p.z)).g;
            let g = Vec3::new(g.x, g.y, g.z);
            prop_assert!((g - b).length() < 1e-2, "{name} at {p}: gradient {g}, differences {b}");
        }
    }

    /// Exact where the table says exact: an offset box outside it, a shell of a sphere, an
    /// elongated sphere outside it, an extruded rectangle, a revolved circle, a fitted polar
    /// repetition near its copies; against `f64` formulas and brute force.
    #[test]
    fn exact_nodes_are_exact(p in prop::array::uniform3(-4.0f32..4.0)) {
        let q = v(p).as_dvec3();
        let boxd = |q: DVec3, h: DVec3| {
            let d = q.abs() - h;
            d.max(DVec3::ZERO).length() + d.max_element().min(0.0)
        };
        let close = |got: f32, want: f64, what: &str| -> Result<(), TestCaseError> {
            prop_assert!((got as f64 - want).abs() < 2e-5 * (1.0 + want.abs()), "{what} at {q}: {got} vs {want}");
            Ok(())
        };
        let h = DVec3::new(1.0, 0.5, 0.7);
        let offset = tape(&cuboid(h.as_vec3(), Vec3::ZERO).offset(0.3).unwrap());
        if boxd(q, h) > 0.0 {
            close(offset.eval(q.as_vec3()), boxd(q, h) - 0.3, "offset")?;
        }
        let shell = tape(&Shape::sphere(1.5).unwrap().shell(0.2).unwrap());
        close(shell.eval(q.as_vec3()), (q.length() - 1.5).abs() - 0.1, "shell")?;
        let el = tape(&Shape::sphere(0.7).unwrap().elongate(Vec3::new(1.0, 0.0, 0.0)).unwrap());
        let cap = (q - DVec3::new(q.x.clamp(-1.0, 1.0), 0.0, 0.0)).length() - 0.7;
        if cap > 0.0 {
            close(el.eval(q.as_vec3()), cap, "elongate")?;
        }
        let ex = tape(&Shape::sweep(Profile::Rect { half: Vec2::new(1.0, 0.5), r: 0.0 }, Sweep::Extrude(0.7)).unwrap());
        close(ex.eval(q.as_vec3()), boxd(q, h), "extrude")?;
        let rev = tape(&Shape::sweep(Profile::Circle(0.4), Sweep::Revolve(2.0)).unwrap());
        let torus = (DVec3::new(q.x, q.y, 0.0).length() - 2.0).hypot(q.z) - 0.4;
        close(rev.eval(q.as_vec3()), torus, "revolve")?;
        // Eight boxes around Z: the nearest copy by brute force, where it is within 1 (the
        // sectors beyond the neighbours are farther than that from points 2 or more from the axis).
        let polar = tape(&cuboid(Vec3::new(0.5, 0.4, 1.0), Vec3::new(3.0, 0.0, 0.0)).repeat_polar(8).unwrap());
        let brute = (0..8)
            .map(|i| {
                let a = -(i as f64) * std::f64::consts::TAU / 8.0;
                let r = DVec3::new(a.cos() * q.x - a.sin() * q.y, a.sin() * q.x + a.cos() * q.y, q.z);
                boxd(r - DVec3::new(3.0, 0.0, 0.0), DVec3::new(0.5, 0.4, 1.0))
            })
            .fold(f64::INFINITY, f64::min);
        let got = polar.eval(q.as_vec3()) as f64;
        prop_assert!(got <= brute + 1e-4, "polar bound {got} above {brute}");
        // On and near the axis, where every sector meets, the copies' ring keeps the bound
        // from collapsing (rays through the middle of a ring of columns).
        if q.truncate().length() < 0.5 && q.z.abs() < 1.0 {
            prop_assert!(got >= 2.0, "polar bound {got} near the axis, copies {brute} away");
        }
        if brute < 1.0 && q.truncate().length() >= 2.0 {
            close(got as f32, brute, "repeat_polar")?;
        }
    }

    /// Exact where the table says exact, the other profiles and sweeps: an extruded rounded
    /// rectangle (against its `f64` formula), an extruded polygon and a revolved arc (against
    /// brute force over their outlines), a polar repetition whose shape reaches out of its sector
    /// (every copy, outside them), and flat ground.
    #[test]
    fn exact_profiles_polar_and_flat_ground_are_exact(p in prop::array::uniform3(-4.0f32..4.0)) {
        let q = v(p).as_dvec3();
        let close = |got: f32, want: f64, what: &str| -> Result<(), TestCaseError> {
            prop_assert!((got as f64 - want).abs() < 2e-5 * (1.0 + want.abs()), "{what} at {q}: {got} vs {want}");
            Ok(())
        };
        let extrude = |d2: f64, h: f64| {
            let w = (d2, q.z.abs() - h);
            w.0.max(w.1).min(0.0) + w.0.max(0.0).hypot(w.1.max(0.0))
        };
        // Rounded rectangle 1 x 0.6, corners 0.3, 0.4 either side of z = 0.
        let (hx, hy, r) = (1.0f64, 0.6f64, 0.3f64);
        let (dx, dy) = (q.x.abs() - (hx - r), q.y.abs() - (hy - r));
        let rr = dx.max(0.0).hypot(dy.max(0.0)) + dx.max(dy).min(0.0) - r;
        let t = tape(&Shape::sweep(Profile::Rect { half: Vec2::new(1.0, 0.6), r: 0.3 }, Sweep::Extrude(0.4)).unwrap());
        close(t.eval(q.as_vec3()), extrude(rr, 0.4), "extruded round rect")?;
        // An L-shaped polygon: the nearest edge by brute force, inside by crossings.
        let pts = [(-1.0, -1.0), (1.5, -1.0), (1.5, 0.2), (0.0, 0.2), (0.0, 1.5), (-1.0, 1.5)];
        let mut best = f64::INFINITY;
        let mut inside = false;
        for i in 0..pts.len() {
            let (a, b) = (glam::DVec2::from(pts[i]), glam::DVec2::from(pts[(i + 1) % pts.len()]));
            let e = b - a;
            let u = ((q.truncate() - a).dot(e) / e.dot(e)).clamp(0.0, 1.0);
            best = best.min((q.truncate() - (a + e * u)).length());
            if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) / (b.y - a.y) * e.x {
                inside = !inside;
            }
        }
        let poly = if inside { -best } else { best };
        let t = tape(&Shape::sweep(Profile::Polygon(pts.iter().map(|&(x, y)| Vec2::new(x as f32, y as f32)).collect()), Sweep::Extrude(0.8)).unwrap());
        close(t.eval(q.as_vec3()), extrude(poly, 0.8), "extruded polygon")?;
        // An arc of radius 1, 0.3 thick, 115 degrees either side of +Y, revolved at offsets that
        // keep it off the axis (2: exact) and that take part of it across (0.5: a bound, below
        // the distance to the circles its centre line sweeps, those on the solid's side).
        let arc = Profile::Arc { radius: 1.0, thickness: 0.15, aperture: 2.0 };
        let rho = q.truncate().length();
        for (o, exact) in [(2.0f64, true), (0.5, false)] {
            // Samples of the centre line 1e-3 apart, then 5e-7 apart around the nearest: within
            // about 1e-7 of the distance (the coarse samples alone are up to 5e-4 off for a point
            // on the line).
            let at = |a: f64| {
                let (x, y) = (a.sin(), a.cos());
                if x + o >= 0.0 { (rho - (x + o)).hypot(q.z - y) } else { f64::INFINITY }
            };
            let coarse = (0..=4000).map(|i| 2.0 * (2.0 * i as f64 / 4000.0 - 1.0));
            let (mut want, mut near) = (f64::INFINITY, 0.0);
            for a in coarse {
                if at(a) < want {
                    (want, near) = (at(a), a);
                }
            }
            for i in 0..=4000 {
                let a = (near + 1e-3 * (2.0 * i as f64 / 4000.0 - 1.0)).clamp(-2.0, 2.0);
                want = want.min(at(a));
            }
            want -= 0.15;
            let got = tape(&Shape::sweep(arc.clone(), Sweep::Revolve(o as f32)).unwrap()).eval(q.as_vec3()) as f64;
            if exact {
                prop_assert!((got - want).abs() < 1e-4, "revolved arc at {q}: {got} vs {want}");
            } else {
                prop_assert!(got <= want + 1e-4, "revolved arc across the axis at {q}: {got} above {want}");
            }
        }
        // Five boxes that overlap near the axis (not within their 72-degree sectors): outside
        // every copy, the least copy's exact distance.
        let boxd = |q: DVec3, h: DVec3| {
            let d = q.abs() - h;
            d.max(DVec3::ZERO).length() + d.max_element().min(0.0)
        };
        let polar = tape(&cuboid(Vec3::new(1.0, 0.4, 0.5), Vec3::new(0.5, 0.0, 0.0)).repeat_polar(5).unwrap());
        let brute = (0..5)
            .map(|i| {
                let a = -(i as f64) * std::f64::consts::TAU / 5.0;
                let r = DVec3::new(a.cos() * q.x - a.sin() * q.y, a.sin() * q.x + a.cos() * q.y, q.z);
                boxd(r - DVec3::new(0.5, 0.0, 0.0), DVec3::new(1.0, 0.4, 0.5))
            })
            .fold(f64::INFINITY, f64::min);
        if brute > 0.0 {
            close(polar.eval(q.as_vec3()), brute, "unfitted repeat_polar")?;
        }
        // Flat ground: 3 x 2 at height 0.5 on a base 1 below it, the exact distance to its box.
        let flat = engine::heightfield::Heightfield::new(2, 2, vec![0.5; 4], Vec2::new(3.0, 2.0), 1.0).unwrap();
        let t = tape(&Shape::heightfield(std::sync::Arc::new(flat)));
        close(t.eval(q.as_vec3()), boxd(q - DVec3::new(0.0, 0.0, 0.0), DVec3::new(3.0, 2.0, 0.5)), "flat heightfield")?;
    }

    /// Every node's reach tree gives the value tree's value bit for bit (one lane and eight),
    /// and what each reach certifies holds: along the ray, the field stays above the threshold
    /// for the whole reach. (Reaches on lanes may differ from one lane's in their last bits: a
    /// reach is a bound, not a value.)
    #[test]
    fn reaches_hold_along_their_rays(
        a in prop::array::uniform3(-4.0f32..4.0),
        dir in prop::array::uniform3(-1.0f32..1.0),
        c0 in 0.0f32..0.2,
        c1 in 0.0f32..0.05,
    ) {
        let (p, u) = (v(a), v(dir));
        prop_assume!(u.length() > 0.1);
        let u = u.normalize();
        let ray = engine::reach::Ray::new(V3::new(u.x, u.y, u.z), c0, c1);
        let ray8 = ray.map(f32x8::splat);
        for (name, s) in nodes() {
            let t = tape(&s);
            let (value, reach) = t.reach(p, &ray);
            prop_assert_eq!(value.to_bits(), t.eval(p).to_bits(), "{} reach value", name);
            let (v8, r8) = t.reach_lanes(V3::new(f32x8::splat(p.x), f32x8::splat(p.y), f32x8::splat(p.z)), &ray8);
            prop_assert_eq!(v8.to_array()[3].to_bits(), value.to_bits(), "{} 8-lane reach value", name);
            for (lanes, reach) in [("1", reach), ("8", r8.to_array()[5])] {
                if reach <= 0.0 {
                    continue;
                }
                prop_assert!(value > c0, "{name} ({lanes} lanes): reach {reach} from {value} below {c0}");
                for i in 0..64 {
                    let s = reach.min(20.0) * i as f32 / 64.0;
                    let f = t.eval(p + u * s);
                    prop_assert!(
                        f > c0 + c1 * s - 1e-5 * (1.0 + f.abs()),
                        "{name} ({lanes} lanes): {f} at {s} of reach {reach} from {p} along {u}, below {}", c0 + c1 * s
                    );
                }
            }
        }
    }

    /// Pruning for a ball keeps the field there bit for bit, and the range it reports holds the
    /// field's values in the ball, with each node among operands a ball may drop (in a union,
    /// in an n-ary blend, and under the offset, shell and elongation the pruner looks into).
    #[test]
    fn pruning_keeps_every_node_exact_in_its_ball(
        c in prop::array::uniform3(-3.5f32..3.5),
        r in 0.05f64..1.5,
        probes in prop::collection::vec(prop::array::uniform3(-1.0f32..1.0), 12),
    ) {
        let c = v(c).as_dvec3();
        let near = sphere(0.4, Vec3::new(2.6, 0.3, 0.0));
        let far = sphere(0.5, Vec3::new(-3.0, -2.5, 1.0));
        for (name, n) in nodes() {
            let group = Shape::union_all(vec![n.clone(), near.clone(), far.clone()]).unwrap();
            let cases = [
                ("union", group.clone()),
                ("blend", Shape::smooth_union_all(vec![n.clone(), near.clone(), far.clone()], 0.4).unwrap()),
                ("offset", group.offset(0.15).unwrap()),
                ("shell", group.shell(0.2).unwrap()),
                ("elongate", group.elongate(Vec3::new(0.3, 0.0, 0.2)).unwrap()),
            ];
            for (how, s) in cases {
                let pruned = engine::prune::prune(&s, c, r);
                let (full, part) = (tape(&s), tape(&pruned.shape));
                for d in &probes {
                    let d = v(*d).as_dvec3();
                    let q = (c + d.clamp_length_max(1.0) * r).as_vec3();
                    let (f, g) = (full.eval(q), part.eval(q));
                    prop_assert_eq!(f.to_bits(), g.to_bits(), "{} in a {}: {} pruned to {} at {}", name, how, f, g, q);
                    let (lo, hi) = pruned.range;
                    prop_assert!(lo <= f as f64 + 1e-4 && f as f64 <= hi + 1e-4, "{} in a {}: {} outside {:?} at {}", name, how, f, pruned.range, q);
                }
            }
        }
    }

    /// The n-ary blend of two shapes is the binary smooth union, bit for bit.
    #[test]
    fn two_operand_blend_is_the_smooth_union(p in prop::array::uniform3(-3.0f32..3.0), k in 0.05f32..2.0) {
        let (a, b) = (sphere(1.0, Vec3::new(-0.7, 0.0, 0.0)), cuboid(Vec3::splat(0.6), Vec3::new(0.8, 0.2, 0.0)));
        let n = tape(&Shape::smooth_union_all(vec![a.clone(), b.clone()], k).unwrap());
        let two = tape(&a.smooth_union(&b, k).unwrap());
        prop_assert_eq!(n.eval(v(p)).to_bits(), two.eval(v(p)).to_bits());
    }
}

/// The twist's bound depends on its stated constant: with the constant 1 (no correction) the
/// sampled slope of a twisted slab exceeds 1, with the stated one (the compiled node's) it never
/// does.
#[test]
fn a_wrong_twist_constant_breaks_the_bound() {
    use engine::warp::{twist_lipschitz, Twist};
    let child = |q: V3<f32>| {
        let d = Vec3::new(q.x.abs() - 1.5, q.y.abs() - 0.2, q.z.abs() - 3.0);
        d.max(Vec3::ZERO).length() + d.max_element().min(0.0)
    };
    let radius = Vec3::new(1.5, 0.2, 0.0).length();
    let rate = 60f32.to_radians();
    let wrong = Twist {
        rate,
        radius,
        z: (-3.0, 3.0),
        inv_lipschitz: 1.0,
        scale: 1.0,
    };
    let right = Twist {
        inv_lipschitz: (1.0 / twist_lipschitz(rate, radius as f64)) as f32,
        ..wrong.clone()
    };
    let node = tape(
        &cuboid(Vec3::new(1.5, 0.2, 3.0), Vec3::ZERO)
            .twist(60.0)
            .unwrap(),
    );
    let slope =
        |f: &dyn Fn(Vec3) -> f64, a: Vec3, b: Vec3| (f(a) - f(b)).abs() / a.distance(b) as f64;
    let (mut good, mut bad, mut compiled) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..40 {
        for j in 0..40 {
            let a = Vec3::new(-2.0 + 0.1 * i as f32, 0.3, -2.5 + 0.125 * j as f32);
            for d in [Vec3::X, Vec3::Y, Vec3::Z] {
                let b = a + d * 0.01;
                let w = |p: Vec3| wrong.eval(V3::new(p.x, p.y, p.z), child) as f64;
                let r = |p: Vec3| right.eval(V3::new(p.x, p.y, p.z), child) as f64;
                let c = |p: Vec3| node.eval(p) as f64;
                bad = bad.max(std::hint::black_box(slope(&w, a, b)));
                good = good.max(slope(&r, a, b));
                compiled = compiled.max(slope(&c, a, b));
            }
        }
    }
    assert!(good <= 1.0 + 1e-3, "stated constant: slope {good}");
    assert!(compiled <= 1.0 + 1e-3, "compiled twist: slope {compiled}");
    assert!(bad > 1.2, "no correction: slope only {bad}");
}

/// The twist's constant is its largest stretch, not less: a child whose gradient is the most
/// stretched direction at the rim of the twist's cylinder (a plane tilted out of the tangent
/// towards the axis by `½·atan(2/kR)`, the top singular vector of the twist's shear) has, twisted,
/// a slope of 1 there with the stated constant, and more than 1 with a constant a little too
/// small: `√(1 + (kR)²)`, the stretch of the rim's helix, which a slab's face cannot tell apart
/// from the right one.
#[test]
fn the_twist_constant_is_reached_at_the_rim() {
    use engine::warp::{twist_lipschitz, Twist};
    let (radius, rate) = (1.5f32, 60f32.to_radians());
    let kr = (rate * radius) as f64;
    let phi = 0.5 * (2.0 / kr).atan();
    let n = Vec3::new(0.0, phi.cos() as f32, phi.sin() as f32);
    let child = move |q: V3<f32>| n.dot(Vec3::new(q.x, q.y, q.z)) - 0.1;
    let twist = |lipschitz: f64| Twist {
        rate,
        radius,
        z: (-3.0, 3.0),
        inv_lipschitz: (1.0 / lipschitz) as f32,
        scale: 1.0,
    };
    // The steepest slope over points just inside the rim, all around it and at a few heights,
    // from central differences in f64 of the f32 field.
    let steepest = |t: &Twist| {
        let f = |p: DVec3| t.eval(V3::new(p.x as f32, p.y as f32, p.z as f32), child) as f64;
        let h = 1e-3;
        let mut worst = 0f64;
        for i in 0..720 {
            let a = i as f64 * std::f64::consts::TAU / 720.0;
            for z in [-2.0, -0.5, 0.0, 1.3] {
                let p = DVec3::new(a.cos(), a.sin(), 0.0) * (radius as f64 - 0.01) + DVec3::Z * z;
                let g = [DVec3::X, DVec3::Y, DVec3::Z]
                    .map(|e| (f(p + e * h) - f(p - e * h)) / (2.0 * h));
                worst = worst.max(DVec3::from_array(g).length());
            }
        }
        worst
    };
    let stated = steepest(&twist(twist_lipschitz(rate, radius as f64)));
    assert!(stated <= 1.0 + 2e-3, "stated constant: slope {stated}");
    assert!(
        stated > 0.98,
        "stated constant: slope only {stated}, not its largest stretch"
    );
    let helix = steepest(&twist((1.0 + kr * kr).sqrt()));
    assert!(helix > 1.05, "√(1 + (kR)²): slope only {helix}");
}

/// Near one of two balls far apart, the other is dropped from a union under an offset, a shell
/// and an elongation (the pruner looks into them) and from an n-ary blend; under the warps it
/// keeps whole (twist, polar repetition) nothing is dropped.
#[test]
fn the_pruner_drops_inside_offsets_shells_elongations_and_blends() {
    let (a, b) = (
        sphere(1.0, Vec3::ZERO),
        sphere(1.0, Vec3::new(8.0, 0.0, 0.0)),
    );
    let pair = Shape::union_all(vec![a.clone(), b.clone()]).unwrap();
    let c = DVec3::new(0.5, 0.3, 0.0);
    for (name, s, dropped) in [
        ("offset", pair.offset(0.2).unwrap(), 1),
        ("shell", pair.shell(0.1).unwrap(), 1),
        (
            "elongate",
            pair.elongate(Vec3::new(0.5, 0.2, 0.0)).unwrap(),
            1,
        ),
        (
            "smooth_union_all",
            Shape::smooth_union_all(vec![a, b], 0.5).unwrap(),
            1,
        ),
        ("twist", pair.twist(10.0).unwrap(), 0),
        (
            "repeat_polar",
            pair.translate(DVec3::new(20.0, 0.0, 0.0))
                .unwrap()
                .repeat_polar(3)
                .unwrap(),
            0,
        ),
    ] {
        assert_eq!(engine::prune::prune(&s, c, 0.5).dropped, dropped, "{name}");
    }
}

fn load(src: &str) -> Result<engine::Scene, engine::script::ScriptError> {
    engine::script::load_str(src, "test.rhai")
}

/// Pairwise blends nested beyond the evaluator's limit are refused at the call, with the limit
/// that applies and the n-ary form to use instead.
#[test]
fn over_deep_blends_name_the_limit_and_the_nary_form() {
    let e = load(
        "let s = sphere(1);\nfor i in 0..400 {\n    s = smooth_union(s, sphere(1).at(i, 0, 0), 0.8);\n}\nadd(s);",
    )
    .unwrap_err();
    assert_eq!(e.line, 3, "{e}");
    assert!(e.message.contains("at most 200"), "{e}");
    assert!(e.message.contains("smooth_union_all"), "{e}");
    assert_eq!(engine::tape::MAX_DEPTH, 200);
    // Chains of differences and intersections are one level each but a node deeper per link:
    // they stop at the tree's depth limit, whose error names it and the form to write.
    for (src, limit, form) in [
        ("let s = box(100, 1, 1);\nfor i in 0..600 {\n    s = s - sphere(0.3).at(i * 0.3 - 90.0, 0, 0);\n}\nadd(s);", "at most 500", "s - union_all(cuts)"),
        ("let s = box(100, 1, 1);\nfor i in 0..600 {\n    s = s & sphere(200).at(i * 0.01, 0, 0);\n}\nadd(s);", "at most 500", "intersect_all"),
        ("let s = sphere(1);\nfor i in 0..600 {\n    s = s.rotate_z(1);\n}\nadd(s);", "at most 500", "one transform"),
    ] {
        let e = load(src).unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(e.message.contains(limit) && e.message.contains(form), "{e}");
    }
    assert_eq!(engine::script::MAX_SHAPE_DEPTH, 500);
    // The forms the errors suggest load.
    load("let cuts = [];\nfor i in 0..600 { cuts.push(sphere(0.3).at(i * 0.3 - 90.0, 0, 0)); }\nadd(box(100, 1, 1) - union_all(cuts));").unwrap();
    load("let s = [box(100, 1, 1)];\nfor i in 0..600 { s.push(sphere(200).at(i * 0.01, 0, 0)); }\nadd(intersect_all(s));").unwrap();
}

/// The cave of 400 balls blended in a loop with `smooth_union_all` loads, is one object that
/// gets a grid of pruned cells, prunes to a few balls per cell, and renders.
#[test]
fn four_hundred_ball_cave_loads_prunes_and_renders() {
    let src = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cave.rhai"),
    )
    .unwrap();
    let scene = load(&src).unwrap();
    assert_eq!(scene.objects().len(), 1);
    let o = &scene.objects()[0];
    let mut s = o.shape.clone();
    while let engine::shape::Node::Material(_, c) | engine::shape::Node::Translate(_, c) = s.node()
    {
        s = c.clone();
    }
    assert!(
        matches!(s.node(), engine::shape::Node::SmoothUnionAll(cs, _) if cs.len() == 400),
        "not one blend of 400"
    );
    // A ball of 1 m (about a grid cell's) in the middle of the tunnel keeps under a quarter of
    // the 400 balls (measured: 72).
    let pruned = engine::prune::prune(&o.shape, DVec3::new(20.0, 2.0 * 5f64.sin(), 1.5), 1.0);
    let (kept, all) = (pruned.shape.node_count(), o.shape.node_count());
    assert!(kept * 4 < all, "{kept} nodes kept of {all}");
    let cam = scene.env.camera;
    let mut frame = engine::Frame::new(160, 90);
    let settings = engine::RenderSettings::default();
    engine::render(&scene, &cam, &settings, &mut frame).unwrap();
    let hits = frame.depth.iter().filter(|d| d.is_finite()).count();
    assert!(
        hits > frame.depth.len() / 2,
        "only {hits} pixels hit the cave"
    );
    assert!(scene.pruning_stats().built > 0, "no pruned cell was used");
}

/// 10,000 operands in one `smooth_union_all` load within the default script limits.
#[test]
fn ten_thousand_operands_load_within_the_limits() {
    let src = "let balls = [];\nfor i in 0..10000 {\n    let a = i.to_float() * 0.37;\n    balls.push(sphere(0.3).at(a.cos() * (i % 97).to_float(), a.sin() * (i % 89).to_float(), (i % 7).to_float()));\n}\nadd(smooth_union_all(balls, 0.5));";
    let scene = load(src).unwrap();
    assert_eq!(scene.objects().len(), 1);
    assert!(scene.objects()[0].shape.node_count() > 10_000);
}

/// Bad arguments are errors at the call that name the function and the argument.
#[test]
fn bad_arguments_are_clear_errors() {
    let cases = [
        ("add(sphere(1).shell(-1));", "shell thickness"),
        (
            "add(sphere(1).offset(\"a\"));",
            "offset: radius must be a number",
        ),
        ("add(sphere(1).round(-0.5));", "round"),
        ("add(sphere(1).elongate(1, -1, 0));", "elongation"),
        (
            "add(sphere(1).at(3, 0, 0).repeat_polar(0));",
            "repeat_polar",
        ),
        ("add(sphere(1).repeat_polar(200));", "sector"),
        ("add(plane(0, 0, 1, 0).twist(10));", "infinite"),
        ("add(plane(0, 0, 1, 0).bend(10));", "infinite"),
        (
            "add(box(1, 1, 1).bend(\"x\"));",
            "bend: degrees per unit must be a number",
        ),
        ("add(sphere(1).displace_noise(2, 1, 3));", "amplitude"),
        ("add(sphere(1).displace_noise(0.1, 1, -3));", "seed"),
        (
            "add(polygon([[0, 0], [1, 0]]).extrude(1));",
            "polygon needs",
        ),
        (
            "add(polygon([[0, 0], [1, 0], [2, 0]]).extrude(1));",
            "span an area",
        ),
        ("add(polygon([[0, 0], [1, 0], [1]]).extrude(1));", "point 2"),
        ("add(circle(-1).extrude(1));", "circle radius"),
        ("add(circle(1).extrude(0));", "extrusion half-height"),
        ("add(round_rect(1, 1, 2).revolve(1));", "corner radius"),
        ("add(arc(1, 0.1, 270).revolve(0));", "aperture"),
        ("add(smooth_union_all([], 1));", "empty"),
        ("add(smooth_union_all([sphere(1), 3], 1));", "item 1"),
        ("add(circle(1));", "Profile"),
        ("add(sphere(1).extrude(1));", "Profile"),
    ];
    for (src, want) in cases {
        let e = load(src).unwrap_err();
        assert!(e.line == 1 && e.col > 0, "{src}: {e}");
        assert!(e.message.contains(want), "{src}: {e}");
    }
}

/// A heightfield from a grayscale PNG next to the level loads; an image elsewhere, a missing one
/// and a path out of the folder are errors at the call.
#[test]
fn heightfield_images_come_from_the_level_folder_only() {
    let dir = std::env::temp_dir().join(format!("heightfield-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let img = image::GrayImage::from_fn(16, 12, |x, y| image::Luma([(x * 10 + y * 5) as u8]));
    img.save(dir.join("hills.png")).unwrap();
    let level = |src: &str| {
        let path = dir.join("level.rhai");
        std::fs::write(&path, src).unwrap();
        engine::script::load_file(&path)
    };
    let scene =
        level("add(heightfield(#{ half: [8, 6], height: 3, image: \"hills.png\" }));").unwrap();
    let o = &scene.objects()[0];
    let t = tape(&o.shape);
    // The black corner at (-8, +6) (row 0 is the +y edge) is height 0: a point 1 above it is at
    // most 1 away.
    let low = t.eval(Vec3::new(-7.9, 5.9, 1.0));
    assert!(low > 0.3 && low <= 1.0, "{low}");
    let b = engine::bounds::shape_bounds(&o.shape);
    assert!(b.hi.z > 1.0 && b.hi.z <= 3.0 && b.lo.z < 0.0, "{b:?}");
    for (src, want) in [
        (
            "add(heightfield(#{ half: [8, 6], height: 3, image: \"../hills.png\" }));",
            "next to the level",
        ),
        (
            "add(heightfield(#{ half: [8, 6], height: 3, image: \"none.png\" }));",
            "cannot read image",
        ),
        (
            "add(heightfield(#{ half: [8, 6], height: 3 }));",
            "give image",
        ),
        (
            "add(heightfield(#{ half: [8, 6], height: -3, seed: 1 }));",
            "height must be positive",
        ),
        (
            "add(heightfield(#{ half: [8], height: 3, seed: 1 }));",
            "half must be",
        ),
        (
            "add(heightfield(#{ half: [8, 6], height: 3, seed: 1, samples: 5000 }));",
            "samples",
        ),
        (
            "add(heightfield(#{ half: [8, 6], hieght: 3, seed: 1 }));",
            "unknown key",
        ),
        (
            "add(heightfield(#{ half: [8, 6], height: 3, image: \"hills.png\", samples: 9 }));",
            "samples is for noise",
        ),
        (
            "add(heightfield(#{ half: [8, 6], height: 3, image: \"hills.png\", scale: 2 }));",
            "scale is for noise",
        ),
    ] {
        let e = level(src).unwrap_err();
        assert!(e.line == 1 && e.message.contains(want), "{src}: {e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A ring of copies at the top of an object is split into one object per copy, whose union is
/// the copies' exact union; a ring past the split limit stays one object.
#[test]
fn top_level_rings_become_one_object_per_copy() {
    let ring = load("add(sphere(0.5).at(3, 0, 1).repeat_polar(8).rotate_z(10).color(1, 0, 0));")
        .expect("the ring loads");
    assert_eq!(ring.objects().len(), 8, "one object per copy");
    let collider = engine::query::Collider::new(&ring);
    let step = std::f32::consts::TAU / 8.0;
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 40) as f32 / (1u64 << 24) as f32 * 10.0 - 5.0
    };
    for _ in 0..500 {
        let p = Vec3::new(next(), next(), next() * 0.4 + 1.0);
        let exact = (0..8)
            .map(|i| {
                let a = (10.0f32).to_radians() + step * i as f32;
                (p - Vec3::new(3.0 * a.cos(), 3.0 * a.sin(), 1.0)).length() - 0.5
            })
            .fold(f32::INFINITY, f32::min);
        let d = collider.distance(p);
        if exact < engine::query::SEARCH_RADIUS * 0.9 {
            assert!((d - exact).abs() < 1e-4, "at {p}: {d} against {exact}");
        }
    }
    // Every copy keeps the ring's material, and a ring too large to split stays one node.
    assert!(ring
        .objects()
        .iter()
        .all(|o| o.material == ring.objects()[0].material));
    let big = load("add(sphere(0.01).at(3, 0, 0).repeat_polar(65));").expect("loads");
    assert_eq!(big.objects().len(), 1);
    // Inside another operator it is one node too.
    let cut = load("add(box(4, 4, 1) - sphere(0.5).at(3, 0, 1).repeat_polar(8));").expect("loads");
    assert_eq!(cut.objects().len(), 1);
}
