camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  red: {type: diffuse, reflectance: {file: ../scenes/data/loader_two.csv}}
objects:
  - {type: sphere, center: [0, 0.5, 0], radius: 0.5, material: red}
