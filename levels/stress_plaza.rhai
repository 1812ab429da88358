// Stress plaza: a wide paved square with `count` spheres and boxes scattered over it, seen from a
// person's height. It measures how frame time grows with the number of objects: every object is
// its own top-level object, so the cull, the per-quad object lists and the per-sample scans are
// what it stresses (scripts/plaza_growth.sh renders it with other counts).
// Z is up, the ground is at z = 0; units are metres.

let count = 20000;
// The square's half-side grows with the count so the crowd's density stays about the same
// (about one object per 6 square metres).
let half = (count.to_float() * 6.0).sqrt() / 2.0 + 5.0;

add(box(half + 5.0, half + 5.0, 0.5).at(0, 0, -0.5).color(0.263, 0.243, 0.214));

// A small linear congruential generator (the ZX81's, which fits 32-bit integers): the same plaza
// every time.
let seed = 12345;
fn next(s) {
    (s * 75 + 74) % 65537
}
fn unit(s) {
    s.to_float() / 65537.0
}

for i in 0..count {
    seed = next(seed);
    let x = (unit(seed) * 2.0 - 1.0) * half;
    seed = next(seed);
    let y = (unit(seed) * 2.0 - 1.0) * half;
    seed = next(seed);
    let r = 0.2 + 0.5 * unit(seed);
    // Keep the middle of the square clear where the camera stands.
    if x * x + y * y < 9.0 {
        continue;
    }
    seed = next(seed);
    let tint = unit(seed);
    if i % 2 == 0 {
        add(sphere(r).at(x, y, r).color(0.8, 0.3 + 0.4 * tint, 0.2));
    } else {
        add(box(r, r, r * 1.5).rotate_z(tint * 90.0).at(x, y, r * 1.5).color(0.2, 0.4 + 0.3 * tint, 0.8));
    }
}

sun(-0.5, -0.8, 1.2);
ambient(0.2);
diffuse(0.8);
background(0.319, 0.448, 0.692);
fog(0.319, 0.448, 0.692, 0.01);
quality(#{ max_distance: 300 });
camera(#{ pos: [0, 0, 1.7], look_at: [30, 12, 1.2], fov: 70 });
spawn_at(0, 0, 0, -68);

// "stroll": a slow turn on the spot at eye height, then a walk out into the crowd's edge.
path("stroll", [
    #{ pos: [0, 0, 1.7], look_at: [30, 12, 1.2] },
    #{ pos: [0, 0, 1.7], look_at: [-12, 30, 1.2] },
    #{ pos: [0, 0, 1.7], look_at: [-30, -12, 1.2] },
    #{ pos: [0, 0, 1.7], look_at: [12, -30, 1.2] },
    #{ pos: [0, 0, 1.7], look_at: [30, 12, 1.2] },
]);
