camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
  resolution: [100000, 480]
