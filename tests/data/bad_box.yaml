camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  white: {type: diffuse, reflectance: 0.8}
objects:
  - {type: box, min: [-1, 1, -1], max: [1, 0, 1], material: white}
