camera:
  location: &loc [0, 1, *loc]
  look_at: [0, 1, 0]
