let x = 2147483647;
let y = x + 1;
