let s = "never closed;
add(sphere(1));
