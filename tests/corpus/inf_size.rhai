let big = 1e30 * 1e30;
add(box(big, 1, 1));
