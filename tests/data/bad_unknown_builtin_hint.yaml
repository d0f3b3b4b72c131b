camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
lights:
  - {type: sphere, center: [0, 3, 0], radius: 0.1, emission: d65}
