camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  white: {type: diffuse, reflectance: 0.8}
objects:
  - {type: quad, corner: [-1, 0, -1], u: [2, 0, 0], v: [4, 0, 0], material: white}
