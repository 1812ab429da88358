//! Evaluator benchmark on the seed demo's shape (a box minus three cylinders), at points around it:
//! four scalar `Tape::eval` calls against one `Tape::eval4`, four `eval4` against one `Tape::eval16`,
//! the same formula written out by hand on `f32x16` (no closure tree: the floor the tape's calls
//! are measured against; it must give the same values), one gradient evaluation on eight lanes
//! (a normal) against the three value evaluations of forward differences it replaced, and the
//! cost of compiling it; and the colonnade's repeated columns, sixteen lanes and one point at a
//! time.
//!
//! `cargo bench -p engine --bench eval`.

use criterion::{criterion_group, criterion_main, Criterion};
use engine::primitive::{f32x16, f32x4, f32x8, V3};
use engine::shape::{Axis, Shape};
use engine::tape::compile;
use glam::{DVec3, Vec3};

fn bench(c: &mut Criterion) {
    let tunnels = Shape::infinite_cylinder(Axis::X, 25.0)
        .unwrap()
        .union(&Shape::infinite_cylinder(Axis::Y, 25.0).unwrap())
        .union(&Shape::infinite_cylinder(Axis::Z, 25.0).unwrap());
    let seed = Shape::cuboid(Vec3::splat(40.0)).unwrap().subtract(&tunnels);
    let origin = DVec3::new(0.0, -200.0, 0.0);
    let tape = compile(&seed, origin).unwrap();
    // Packets of four nearby points (as a 2x2 pixel packet samples), within 60 units of the shape.
    let mut state = 1u32;
    let mut next = move || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
    };
    let packets: Vec<[Vec3; 4]> = (0..1024)
        .map(|_| {
            let c = Vec3::new(0.0, 200.0, 0.0) + Vec3::new(next(), next(), next()) * 60.0;
            [0; 4].map(|_| c + Vec3::new(next(), next(), next()) * 0.5)
        })
        .collect();
    let lanes: Vec<[f32x4; 3]> = packets
        .iter()
        .map(|ps| [0, 1, 2].map(|a| f32x4::new(ps.map(|p| p[a]))))
        .collect();
    let mut group = c.benchmark_group("seed_shape_1024_packets");
    group.bench_function("4x eval", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in packets.iter().flatten() {
                acc += tape.eval(std::hint::black_box(*p));
            }
            acc
        })
    });
    group.bench_function("eval4", |b| {
        b.iter(|| {
            let mut acc = f32x4::splat(0.0);
            for [x, y, z] in &lanes {
                acc += tape.eval4(std::hint::black_box(*x), *y, *z);
            }
            acc.reduce_add()
        })
    });
    // The same points as 256 packets of sixteen.
    let lanes16: Vec<[f32x16; 3]> = packets
        .chunks(4)
        .map(|ps| {
            let ps: Vec<Vec3> = ps.iter().flatten().copied().collect();
            [0, 1, 2].map(|a| f32x16::new(std::array::from_fn(|k| ps[k][a])))
        })
        .collect();
    group.bench_function("eval16 (256 packets)", |b| {
        b.iter(|| {
            let mut acc = f32x16::splat(0.0);
            for [x, y, z] in &lanes16 {
                acc += tape.eval16(std::hint::black_box(*x), *y, *z);
            }
            acc.reduce_add()
        })
    });
    // The seed shape by hand, on whole sixteen-lane registers, relative to the same origin.
    let seed16 = |x: f32x16, y: f32x16, z: f32x16| {
        let (y, k) = (y - f32x16::splat(200.0), f32x16::splat);
        let (qx, qy, qz) = (x.abs() - k(40.0), y.abs() - k(40.0), z.abs() - k(40.0));
        let zero = k(0.0);
        let (ox, oy, oz) = (qx.max(zero), qy.max(zero), qz.max(zero));
        let cuboid = (ox * ox + oy * oy + oz * oz).sqrt() + qx.max(qy).max(qz).min(zero);
        let cylinder = |a: f32x16, b: f32x16| (a * a + b * b).sqrt() - k(25.0);
        let tunnels = cylinder(y, z).min(cylinder(x, z)).min(cylinder(x, y));
        cuboid.max(-tunnels)
    };
    for [x, y, z] in &lanes16 {
        let (tape16, hand) = (tape.eval16(*x, *y, *z), seed16(*x, *y, *z));
        let err = (tape16 - hand)
            .abs()
            .to_array()
            .into_iter()
            .fold(0.0, f32::max);
        assert!(
            err <= 1e-3,
            "the hand-written formula is the seed shape (off by {err})"
        );
    }
    group.bench_function("by hand, f32x16 (256 packets)", |b| {
        b.iter(|| {
            let mut acc = f32x16::splat(0.0);
            for [x, y, z] in &lanes16 {
                acc += seed16(std::hint::black_box(*x), *y, *z);
            }
            acc.reduce_add()
        })
    });
    // The same points as 512 packets of eight: a normal's gradient, against three evaluations
    // (the forward differences' probes, each a point moved along one axis).
    let lanes8: Vec<V3<f32x8>> = packets
        .chunks(2)
        .map(|ps| {
            let ps: Vec<Vec3> = ps.iter().flatten().copied().collect();
            let c = |a: usize| f32x8::new(std::array::from_fn(|k| ps[k][a]));
            V3::new(c(0), c(1), c(2))
        })
        .collect();
    group.bench_function("gradient, f32x8 (512 packets)", |b| {
        b.iter(|| {
            let mut acc = f32x8::splat(0.0);
            for p in &lanes8 {
                let d = tape.gradient_lanes(std::hint::black_box(*p));
                acc += d.g.x + d.g.y + d.g.z;
            }
            acc.reduce_add()
        })
    });
    group.bench_function("3x eval, f32x8 (512 packets)", |b| {
        let h = f32x8::splat(0.01);
        b.iter(|| {
            let mut acc = f32x8::splat(0.0);
            for p in &lanes8 {
                let p = std::hint::black_box(*p);
                acc += tape.eval_lanes(V3::new(p.x + h, p.y, p.z))
                    + tape.eval_lanes(V3::new(p.x, p.y + h, p.z))
                    + tape.eval_lanes(V3::new(p.x, p.y, p.z + h));
            }
            acc.reduce_add()
        })
    });
    group.bench_function("compile (every lane type)", |b| {
        b.iter(|| compile(&seed, origin).unwrap())
    });
    group.finish();

    // The colonnade's columns: a smooth-blended column repeated in a 14 x 2 grid (a repetition's
    // cell search and neighbour bounds around one child), at points in the hall between them.
    let shaft = Shape::cylinder(0.45, 3.0)
        .unwrap()
        .translate(DVec3::new(0.0, 0.0, 3.0))
        .unwrap();
    let base = Shape::round_box(Vec3::new(0.7, 0.7, 0.2), 0.05)
        .unwrap()
        .translate(DVec3::new(0.0, 0.0, 0.2))
        .unwrap();
    let capital = Shape::round_box(Vec3::new(0.75, 0.75, 0.2), 0.05)
        .unwrap()
        .translate(DVec3::new(0.0, 0.0, 5.8))
        .unwrap();
    let column = shaft
        .smooth_union(&base, 0.15)
        .unwrap()
        .smooth_union(&capital, 0.15)
        .unwrap();
    let columns = column
        .repeat(Vec3::new(4.0, 12.0, 1.0), [14, 2, 1])
        .unwrap();
    let origin = DVec3::new(-20.0, -2.0, 1.7);
    let tape = compile(&columns, origin).unwrap();
    let hall: Vec<[f32x16; 3]> = (0..256)
        .map(|_| {
            let c = Vec3::new(next() * 25.0 + 20.0, next() * 7.0 + 2.0, next() * 3.0 + 1.5);
            let ps: [Vec3; 16] =
                std::array::from_fn(|_| c + Vec3::new(next(), next(), next()) * 0.3);
            [0, 1, 2].map(|a| f32x16::new(ps.map(|p| p[a])))
        })
        .collect();
    let mut group = c.benchmark_group("colonnade_columns_256_packets");
    group.bench_function("eval16", |b| {
        b.iter(|| {
            let mut acc = f32x16::splat(0.0);
            for [x, y, z] in &hall {
                acc += tape.eval16(std::hint::black_box(*x), *y, *z);
            }
            acc.reduce_add()
        })
    });
    group.bench_function("eval, per lane", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for [x, y, z] in &hall {
                let (x, y, z) = (x.to_array(), y.to_array(), z.to_array());
                for k in 0..16 {
                    acc += tape.eval(std::hint::black_box(Vec3::new(x[k], y[k], z[k])));
                }
            }
            acc
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
