add(box(1, -2, 1));
