let s = sphere(1);
for i in 0..600 {
    s = smooth_union(s, sphere(1).at(i, 0, 0), 0.1);
}
add(s);
