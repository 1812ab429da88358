let s = "xxxxxxxxxx";
for i in 0..30 {
    s += s;
}
