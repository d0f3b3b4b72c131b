camera:
  location: [0, 5, 0]
  look_at: [0, 0, 0]
