camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  ramp: {type: diffuse, reflectance: {samples: [[400, 0.1], [500, 0.5], [500, 0.6]]}}
objects:
  - {type: sphere, center: [0, 0.5, 0], radius: 0.5, material: ramp}
