camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  white: {type: diffuse, reflectance: 0.8}
objects:
  - {type: sphere, center: [0, 0.5, 0], radius: abc, material: white}
