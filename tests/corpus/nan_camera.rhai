add(sphere(1));
camera(#{ pos: [0.0 / 0.0, 0, 0], look_at: [0, 0, 0] });
