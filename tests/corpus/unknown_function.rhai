// a typo in a constructor
add(spheer(1));
