let a = 1;
let b = ;
add(sphere(1));
