// Grotto: a domed chamber carved out of rock by noise, reached along a tunnel from the east. A ring
// of ten lathe-turned columns holds the dome, four twisted pillars carry lamps around a fountain in
// the middle, and a spiral stair in a shaft to the west climbs to a ledge under the rock.
// Z is up, the floor is at z = 0; units are metres.

// ---- the rock and the space carved out of it -----------------------------------------------------
// The carved space: the dome (a ball sunk 2 m below the floor, 9 m high in the middle), the tunnel
// to the east, the stair shaft to the west and a light well through the top, blended into one and
// roughened by noise.
let space = smooth_union_all([
    sphere(11).at(0, 0, -2),
    capsule(9, 0, 1.6, 24, 0, 1.6, 2.6),
    cylinder(3.6, 5).at(-11, 0, 4),
    cylinder(1.6, 4).at(0, 0, 11),
], 1.5).displace_noise(0.25, 2.0, 11);
add((box(26, 16, 8).at(6, 0, 5) - space).color(0.58, 0.5, 0.42));
add(box(26, 16, 0.5).at(6, 0, -0.5).color(0.56, 0.5, 0.42));

// ---- a ring of columns under the dome --------------------------------------------------------------
// One column turned on a lathe: base, shaft with entasis, capital (radius, height).
let column = polygon([
    [0, 0], [0.8, 0], [0.8, 0.25], [0.6, 0.4], [0.48, 0.55], [0.44, 3.0], [0.4, 5.0],
    [0.55, 5.15], [0.8, 5.45], [0.8, 5.9], [0, 5.9],
]).revolve(0);
// Ten around the fountain, turned by half a bay so that two flank the tunnel and two the stair.
add(column.at(8, 0, 0).repeat_polar(10).rotate_z(18).color(0.86, 0.81, 0.72));

// ---- four twisted pillars with lamps ----------------------------------------------------------------
let pillar = round_box(0.32, 0.32, 1.6, 0.06).twist(55).at(0, 0, 1.6);
let plinth = box(0.5, 0.5, 0.15).at(0, 0, 0.15);
add((pillar | plinth).at(4.2, 0, 0).repeat_polar(4).rotate_z(45).color(0.33, 0.52, 0.5));
add(sphere(0.28).at(4.2, 0, 3.5).repeat_polar(4).rotate_z(45).glow(1.0, 0.8, 0.45));

// ---- the fountain: a lathe-turned basin and bowl ------------------------------------------------------
let basin = polygon([[0, 0], [2.3, 0], [2.45, 0.5], [2.25, 0.62], [2.05, 0.3], [0, 0.3]]).revolve(0);
let bowl = polygon([
    [0, 0], [0.4, 0], [0.26, 0.35], [0.2, 1.1], [0.85, 1.4], [1.05, 1.55], [0.95, 1.62],
    [0.25, 1.38], [0.14, 1.9], [0, 1.95],
]).revolve(0);
add(basin.color(0.8, 0.77, 0.7));
add(bowl.color(0.8, 0.77, 0.7));
add(cylinder(2.06, 0.04).at(0, 0, 0.36).color(0.18, 0.4, 0.62));
add(cylinder(0.8, 0.03).at(0, 0, 1.45).color(0.18, 0.4, 0.62));
add(sphere(0.18).at(0, 0, 2.05).glow(0.6, 0.85, 1.0));

// ---- the spiral stair in the west shaft -----------------------------------------------------------------
// Twenty treads 0.25 m apart around a post, the last one beside the ledge on the west wall.
let sx = -11.0;
let treads = [];
for i in 0..20 {
    let a = 112.5 + 22.5 * i;
    let tread = round_box(1.25, 0.42, 0.08, 0.03).at(1.5, 0, 0).rotate_z(a);
    treads.push(tread.at(sx, 0, 0.25 * (i + 1) - 0.08));
}
add(union_all(treads).color(0.55, 0.42, 0.3));
add(cylinder(0.32, 2.6).at(sx, 0, 2.6).color(0.5, 0.38, 0.28));
add(box(0.95, 2.2, 0.15).at(sx - 2.45, 0, 4.85).color(0.55, 0.42, 0.3));

// ---- a stone arch where the tunnel meets the chamber ------------------------------------------------------
// Half a ring (90 degrees either side of its +Y, stood up so that +Y is up) lining the tunnel, on two
// jambs down to the floor.
let ring = arc(2.4, 0.4, 90).extrude(0.35).rotate_x(90).rotate_z(90);
let jambs = box(0.35, 0.2, 0.8).at(0, 2.4, 0.8).mirror(false, true, false);
add((ring.at(0, 0, 1.6) | jambs).at(11, 0, 0).color(0.8, 0.74, 0.62));

// ---- light and camera ----------------------------------------------------------------------------------
sun(0.25, 0.35, 1);
ambient(0.42);
diffuse(0.85);
background(0.55, 0.68, 0.85);
fog(0.16, 0.13, 0.11, 0.008);
quality(#{ max_distance: 120 });
camera(#{ pos: [21, 0, 1.7], look_at: [0, 0, 3], fov: 70 });

// "tour": in along the tunnel, around the fountain between the pillars and the columns, past the
// stair and back.
let eye = 1.7;
path("tour", [
    #{ pos: [21, 0, eye], look_at: [0, 0, 3] },
    #{ pos: [12, 0, eye], look_at: [0, 0, 4] },
    #{ pos: [6.3, -0.9, eye], look_at: [0, -3, 2.5] },
    #{ pos: [4.5, -4.3, eye], look_at: [0, 0, 2.5] },
    #{ pos: [-2, -6.3, eye], look_at: [-11, 0, 3] },
    #{ pos: [-6.3, -1.5, 2.2], look_at: [-11, 0, 4.5] },
    #{ pos: [-4.5, 4.5, eye], look_at: [4, 2, 3] },
    #{ pos: [2, 6.3, eye], look_at: [10, 0, 2.5] },
    #{ pos: [6.3, 1.5, eye], look_at: [0, 0, 5] },
]);

// ---- gameplay: start in the tunnel; one pickup in it, three in the chamber, one on the ledge ------------
spawn_at(21, 0, 0, 90);
pickup(15, 0, 1);
pickup(0, -6, 1);
pickup(-6, 0, 1);
pickup(0, 6, 1);
pickup(sx - 2.5, 0, 6);
