let s = sphere(1);
for i in 0..40 {
    s = s | s.at(1, 0, 0);
}
add(s);
