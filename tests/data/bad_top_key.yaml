camrea:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
