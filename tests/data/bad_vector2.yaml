camera:
  location: [0, 1]
  look_at: [0, 1, 0]
