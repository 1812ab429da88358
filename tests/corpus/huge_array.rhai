let a = [0];
for i in 0..30 {
    a += a;
}
