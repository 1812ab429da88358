add(sphere(1).repeat(1, 1, 1, 1000, 1000, 1000));
