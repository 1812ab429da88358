for i in 0..1000000 {
    add(sphere(1).at(i, 0, 0));
}
