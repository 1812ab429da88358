let r = 0.0 / 0.0;
add(sphere(r));
