// Seed demo: the reference scene of the renderer.
// A red box of half-extent 40 with three perpendicular round tunnels of radius 25 drilled through it,
// seen from 200 units down the -Y axis. It must match the reference image exactly: do not change the
// numbers without regenerating that image.

let tunnels = cylinder_x(25) | cylinder_y(25) | cylinder_z(25);
let solid = box(40, 40, 40) - tunnels;
add(solid.color(1.0, 0.0, 0.0));

camera(#{ pos: [0, -200, 0], look_at: [0, 0, 0], fov: 60 });
sun(-1, -1.3, 1);
ambient(0.2);
diffuse(1.0);
background(25.0 / 255.0, 25.0 / 255.0, 25.0 / 255.0);
// The reference look: no shadows or occlusion, linear brightness written as it is.
lighting(#{ shadows: false, ao: false, srgb: false });
quality(#{ eps_scale: 1.0, eps_min: 0.001, max_steps: 100, max_distance: 400.0 });

// "orbit": eight keyframes on a horizontal circle of radius 200 around the object, starting at the
// main camera (angle -90 degrees) and closing the loop where it began.
let keys = [];
for i in 0..=8 {
    let a = (i * 45 - 90).to_float().to_radians();
    keys.push(#{ pos: [200.0 * a.cos(), 200.0 * a.sin(), 0.0], look_at: [0, 0, 0] });
}
path("orbit", keys);
