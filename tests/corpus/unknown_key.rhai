add(sphere(1));
camera(#{ pos: [0, -5, 0], target: [0, 0, 0] });
