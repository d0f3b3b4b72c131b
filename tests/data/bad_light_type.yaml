camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
lights:
  - {type: box, min: [0, 0, 0], max: [1, 1, 1], emission: D65}
