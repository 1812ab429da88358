add(union_all([]));
