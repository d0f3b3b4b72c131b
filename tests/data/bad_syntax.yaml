camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
objects:
  - {type: sphere, center: [0, 0.5, 0, radius: 0.5, material: white}
