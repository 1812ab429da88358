// A wall of 48 balls in one smooth blend (each cell of its grid needs only a few of them) with a
// cut, on a slab: the kind of object pruned cells are for (used by the query and render tests).
let wall = sphere(0.6);
for i in 1..48 {
    let b = sphere(0.5 + 0.1 * (i % 3)).at(1.2 * (i % 12), 0, 1.1 * (i / 12));
    wall = smooth_union(wall, b, 0.3);
}
add((wall - sphere(1.5).at(6, -0.5, 2)).at(-6, 0, 0.6));
add(box(12, 4, 0.25).at(0, 0, -0.25));
camera(#{ pos: [-4, -9, 3], look_at: [0, 0, 2], fov: 70 });
