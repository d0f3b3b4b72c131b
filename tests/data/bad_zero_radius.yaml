camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  white: {type: diffuse, reflectance: 0.8}
lights:
  - {type: sphere, center: [0, 3, 0], radius: 0, emission: D65}
