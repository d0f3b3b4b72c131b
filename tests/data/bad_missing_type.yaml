camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  white: {tpye: diffuse, reflectance: 0.8}
