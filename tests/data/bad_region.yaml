camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
  resolution: [64, 48]
regions:
  ok: [0, 0, 64, 48]
  wide: [32, 0, 65, 48]
