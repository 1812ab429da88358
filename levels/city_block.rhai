// City block: a 4 x 4 grid of lots, 16 m square, separated by 8 m streets (centred on x, y = -24, 0, 24).
// Each lot has a raised sidewalk and four buildings of varied heights with lit windows; one lot is a
// park with trees and a fountain. Lamp posts line the streets. Z is up, units are metres.

// A repeatable pseudo-random number in 0..1 for an integer seed.
fn rnd(seed) {
    let x = sin(seed.to_float() * 12.9898 + 78.233) * 43758.5453;
    x - floor(x)
}

// Lit windows on the two faces of a building perpendicular to `axis_y` (true: the ±y faces).
// hw: half-width of the face, half_d: distance of the face from the centre, rows: window rows.
fn windows(hw, half_d, rows, axis_y) {
    let per_row = floor(hw / 0.9).to_int();
    let z_mid = 2.3 + 1.5 * (rows - 1);
    if axis_y {
        box(0.45, 0.05, 0.7).repeat(1.8, 1, 3, per_row, 1, rows).at(0, half_d + 0.03, z_mid).mirror(false, true, false)
    } else {
        box(0.05, 0.45, 0.7).repeat(1, 1.8, 3, 1, per_row, rows).at(half_d + 0.03, 0, z_mid).mirror(true, false, false)
    }
}

// A building with its base at z = 0.3 (on the sidewalk), footprint hw x hd, height h.
fn building(hw, hd, h, seed) {
    // A grey picked in display terms, squared to linear (about what the sRGB curve does).
    let grey = 0.45 + 0.35 * rnd(seed + 100);
    let tint = grey * grey;
    let body = box(hw, hd, h / 2.0).at(0, 0, 0.3 + h / 2.0);
    // Rooftop details blended into the roof: a plant room and, on some, a water tank.
    let top = 0.3 + h;
    let plant = round_box(hw * 0.4, hd * 0.3, 0.6, 0.2).at(hw * 0.2, 0, top + 0.4);
    let roof = smooth_union(body, plant, 0.4);
    if rnd(seed + 200) > 0.5 {
        let tank = cylinder(0.7, 0.8).at(-hw * 0.5, hd * 0.4, top + 1.2);
        roof = smooth_union(roof, tank, 0.3);
    }
    let rows = floor((h - 2.5) / 3.0).to_int();
    let lit = windows(hw, hd, rows, true) | windows(hd, hw, rows, false);
    roof.color(tint, tint * 0.95, tint * 0.9) | lit.glow(1, 0.748, 0.263)
}

// ---- ground, streets and markings ----------------------------------------------------------------
add(box(60, 60, 0.1).at(0, 0, -0.1).color(0.033, 0.033, 0.04));
let dash = box(1.0, 0.12, 0.02).at(0, 0, 0.02);
add(dash.repeat(4, 24, 1, 28, 3, 1).color(0.787, 0.692, 0.073));
add(dash.repeat(4, 24, 1, 28, 3, 1).rotate_z(90).color(0.787, 0.692, 0.073));

// ---- lots ----------------------------------------------------------------------------------------
for ix in 0..4 {
    for iy in 0..4 {
        let cx = (ix - 1.5) * 24.0;
        let cy = (iy - 1.5) * 24.0;
        add(round_box(8, 8, 0.15, 0.1).at(cx, cy, 0.15).color(0.263, 0.263, 0.233));
        if ix == 1 && iy == 2 {
            continue; // the park, built below
        }
        for bx in 0..2 {
            for by in 0..2 {
                let seed = ix * 16 + iy * 4 + bx * 2 + by;
                let h = 6.0 + 24.0 * rnd(seed);
                let hw = 2.6 + 0.6 * rnd(seed + 300);
                let b = building(hw, 3.0, h, seed);
                add(b.at(cx + (bx - 0.5) * 7.5, cy + (by - 0.5) * 7.5, 0));
            }
        }
    }
}

// ---- the park: a lawn, trees in a grid and a fountain --------------------------------------------
let park = [-12.0, 12.0];
add(round_box(7.5, 7.5, 0.1, 0.05).at(park[0], park[1], 0.35).color(0.051, 0.214, 0.033));
let trunks = cylinder(0.25, 1.6).at(0, 0, 2.0).repeat(5, 5, 1, 3, 3, 1);
let crowns = smooth_union(sphere(1.5).at(0, 0, 4.2), sphere(1.1).at(0.6, 0.3, 5.1), 0.6).repeat(5, 5, 1, 3, 3, 1);
let centre_free = box(1.8, 1.8, 10).at(0, 0, 5);
add((trunks - centre_free).at(park[0], park[1], 0).color(0.133, 0.064, 0.022));
add((crowns - centre_free).at(park[0], park[1], 0).color(0.033, 0.171, 0.027));
let basin = smooth_union(torus(1.2, 0.2).at(0, 0, 0.65), cylinder(0.2, 0.6).at(0, 0, 1.0), 0.25);
add(basin.at(park[0], park[1], 0).color(0.523, 0.523, 0.57));

// ---- lamp posts along the lot edges facing the streets -------------------------------------------
let post = smooth_union(capsule(0, 0, 0.3, 0, 0, 4.5, 0.08), capsule(0, 0, 4.5, 0.8, 0, 4.7, 0.06), 0.15);
add(post.repeat(8, 24, 1, 12, 4, 1).at(0, -7.5, 0).color(0.02, 0.02, 0.025));
add(sphere(0.2).at(0.8, 0, 4.5).repeat(8, 24, 1, 12, 4, 1).at(0, -7.5, 0).glow(1, 0.89, 0.448));

// ---- light, camera and the flyover ---------------------------------------------------------------
sun(-0.6, -1, 1.4);
ambient(0.15);
diffuse(0.9);
background(0.263, 0.38, 0.604);
fog(0.263, 0.38, 0.604, 0.004);
quality(#{ max_distance: 400 });
camera(#{ pos: [-75, -75, 40], look_at: [0, 0, 5], fov: 60 });

// "flyover": a high arc over the block, a descent outside it, a low pass down the street at y = 0
// (clear between y = -4 and 4), and a climb out.
path("flyover", [
    #{ pos: [-75, -75, 45], look_at: [0, 0, 5] },
    #{ pos: [0, -80, 55], look_at: [0, 0, 5] },
    #{ pos: [75, -60, 50], look_at: [0, 0, 5] },
    #{ pos: [80, 20, 45], look_at: [0, 0, 5] },
    #{ pos: [40, 75, 40], look_at: [0, 0, 5] },
    #{ pos: [-40, 80, 35], look_at: [-60, 0, 5] },
    #{ pos: [-80, 30, 20], look_at: [-60, 0, 5] },
    #{ pos: [-75, 0, 7], look_at: [0, 0, 6] },
    #{ pos: [-30, 0, 6], look_at: [0, 0, 6] },
    #{ pos: [30, 0, 6], look_at: [60, 0, 8] },
    #{ pos: [75, 0, 15], look_at: [100, 0, 30] },
]);

// ---- gameplay: start at the west end of the main street; pickups along the streets and in the park
spawn_at(-50, 0, 0, -90);
pickup(-30, 0, 1);
pickup(0, 0, 1);
pickup(24, 0, 1);
pickup(0, 24, 1);
pickup(24, -24, 1);
pickup(-12, 14.5, 1.4);
