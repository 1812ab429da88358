// A cave of 400 rock balls blended into one: 20 rings of 20 balls around a winding tunnel.
let rocks = [];
for i in 0..400 {
    let ring = (i / 20).to_float();
    let a = (i % 20).to_float() * 2.0 * PI() / 20.0 + ring * 0.4;
    let cx = ring * 2.0;
    let cy = sin(ring * 0.5) * 2.0;
    let r = 1.3 + 0.3 * sin(i.to_float() * 1.7);
    rocks.push(sphere(r).at(cx, cy + cos(a) * 3.2, 1.5 + sin(a) * 3.2));
}
add(smooth_union_all(rocks, 0.8).color(0.55, 0.5, 0.45));
camera(#{ pos: [-1, 0, 1.5], look_at: [10, 1, 1.5], fov: 75 });
