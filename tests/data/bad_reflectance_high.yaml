camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  red:
    type: diffuse
    reflectance: {samples: [[400, 0.1], [600, 1.2], [700, 0.9]]}
objects:
  - {type: sphere, center: [0, 0.5, 0], radius: 0.5, material: red}
