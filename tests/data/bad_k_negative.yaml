camera: {location: [0, 1, -3], look_at: [0, 1, 0]}
materials:
  mirror: {type: conductor, eta: {constant: 0.2}, k: {constant: -0.5}}
objects:
  - {type: sphere, center: [0, 1, 0], radius: 0.5, material: mirror}
