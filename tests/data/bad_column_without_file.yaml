camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  white: {type: diffuse, reflectance: {constant: 0.5, column: red}}
