add(box("wide", 1, 2));
