eval("add(sphere(1))");
