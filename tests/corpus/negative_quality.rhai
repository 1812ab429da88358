add(sphere(1));
quality(#{ max_steps: -5 });
