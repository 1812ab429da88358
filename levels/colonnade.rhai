// Colonnade: a long roofed hall along X with two rows of columns (y = ±6), arches between them under
// the beams, coffered ceiling, pierced side walls, hanging lamps and a fountain in the middle.
// Z is up, the floor is at z = 0; units are metres.

// ---- floor ---------------------------------------------------------------------------------------
add(box(30, 10, 0.25).at(0, 0, -0.25).color(0.507, 0.448, 0.342));
// A darker runner down the aisle, and square inlays repeated along it.
add(box(28, 1.2, 0.02).color(0.147, 0.027, 0.017));
add(box(0.5, 0.5, 0.03).rotate_z(45).repeat(4, 1, 1, 14, 1, 1).color(0.692, 0.604, 0.319));

// ---- columns, beams and arches (one blended stone structure) -------------------------------------
// A column of height h standing on z = 0: shaft with a base and a capital blended in.
fn column(h) {
    let shaft = cylinder(0.45, h / 2.0).at(0, 0, h / 2.0);
    let base = round_box(0.7, 0.7, 0.2, 0.05).at(0, 0, 0.2);
    let capital = round_box(0.75, 0.75, 0.2, 0.05).at(0, 0, h - 0.2);
    smooth_union(smooth_union(shaft, base, 0.15), capital, 0.15)
}

// An arch spanning one bay: a panel with a round opening, below the beam at z = 6.
let arch = box(2.0, 0.35, 0.8).at(0, 0, 5.2) - cylinder_y(1.55).at(0, 0, 4.25);

// The +y row: 14 columns 4 m apart, the arches between them and the beam above, one `repeat`
// node each for columns and arches, blended into one stone structure and mirrored onto the -y row.
// (Mirrored as a whole, each row is an object with a box of its own, so rays down the aisle skip
// both; a blend spanning both rows would be evaluated everywhere between them.)
let columns = column(6.0).repeat(4, 1, 1, 14, 1, 1).at(0, 6, 0);
let arches = arch.repeat(4, 1, 1, 13, 1, 1).at(0, 6, 0);
let beam = box(27, 0.8, 0.35).at(0, 6, 6.35);
let row = smooth_union(smooth_union(columns, beam, 0.3), arches, 0.2);
add(row.mirror(false, true, false).color(0.711, 0.638, 0.507));

// ---- benches in every other bay, facing the aisle (one object each, so they cull separately) -----
fn bench() {
    let seat = round_box(1.2, 0.3, 0.06, 0.03).at(0, 0, 0.45);
    let legs = box(0.08, 0.25, 0.2).at(1.0, 0, 0.2).mirror(true, false, false);
    smooth_union(seat, legs, 0.05)
}
for i in 0..6 {
    let x = -20.0 + 8.0 * i;
    for side in [-1, 1] {
        add(bench().at(x, side * 4.6, 0).color(0.171, 0.073, 0.033));
    }
}

// ---- roof with coffers ---------------------------------------------------------------------------
let roof = box(28, 10, 0.3).at(0, 0, 7.0);
let coffers = round_box(1.5, 1.5, 0.2, 0.1).at(0, 0, 6.7).repeat(4, 4, 1, 13, 3, 1);
add(smooth_subtract(roof, coffers, 0.1).color(0.57, 0.507, 0.393));

// ---- side walls with round-topped windows --------------------------------------------------------
let window = smooth_union(box(0.9, 0.6, 1.2).at(0, 0, 2.8), cylinder_y(0.9).at(0, 0, 4.0) & box(0.9, 0.6, 0.9).at(0, 0, 4.0), 0.05);
let windows = window.repeat(4, 1, 1, 13, 1, 1).at(0, 9.5, 0);
let wall = box(28, 0.3, 3.5).at(0, 9.5, 3.5);
add(subtract(wall, windows).mirror(false, true, false).color(0.448, 0.342, 0.233));

// ---- lamps hanging from the ceiling along the aisle ---------------------------------------------
let chain = capsule(0, 0, 5.7, 0, 0, 6.7, 0.03);
add(chain.repeat(8, 1, 1, 7, 1, 1).color(0.033, 0.033, 0.033));
add(sphere(0.3).at(0, 0, 5.5).repeat(8, 1, 1, 7, 1, 1).glow(1, 0.692, 0.214));

// ---- fountain in the middle (the walk goes around it) --------------------------------------------
let basin = smooth_union(torus(1.6, 0.3).at(0, 0, 0.3), cylinder(1.6, 0.08).at(0, 0, 0.08), 0.2);
let spout = smooth_union(cylinder(0.25, 0.5).at(0, 0, 0.5), sphere(0.4).at(0, 0, 1.1), 0.3);
add(basin.color(0.604, 0.57, 0.477));
add(spout.color(0.073, 0.214, 0.448));

// ---- light and camera ----------------------------------------------------------------------------
// A low sun from the -y side: shafts of light through the windows and arches across the floor.
sun(-0.35, -1, 0.5);
ambient(0.3);
diffuse(0.8);
background(0.013, 0.01, 0.009);
fog(0.013, 0.01, 0.009, 0.01);
quality(#{ max_distance: 150 });
camera(#{ pos: [-29, -2.5, 2.2], look_at: [0, 0, 3], fov: 70 });

// "walk": down the aisle at eye height, around the fountain, and a look back at the end.
let eye = 1.7;
path("walk", [
    #{ pos: [-27, 0, eye], look_at: [0, 0, 2.5] },
    #{ pos: [-18, 0, eye], look_at: [-8, 1, 2.2] },
    #{ pos: [-8, 0.5, eye], look_at: [0, 3, 2.0] },
    #{ pos: [-3, 3.2, eye], look_at: [3, 3.2, 1.8] },
    #{ pos: [3, 3.2, eye], look_at: [10, 0, 2.0] },
    #{ pos: [9, 0.5, eye], look_at: [20, 0, 2.2] },
    #{ pos: [18, 0, eye], look_at: [28, -2, 3.0] },
    #{ pos: [24, -1, eye], look_at: [0, 0, 3.0] },
]);

// ---- gameplay: where the player starts and what they collect --------------------------------------
spawn_at(-27, 0, 0, -90);
pickup(-14, 0, 1);
pickup(-8, 7.8, 1);
pickup(0, -3.2, 1);
pickup(4, 4.6, 1.5);
pickup(12, -7.8, 1);
pickup(24, 0, 1);
