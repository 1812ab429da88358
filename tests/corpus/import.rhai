import "other" as other;
add(sphere(1));
