camera: {location: [0, 1, -3], look_at: [0, 1, 0]}
materials:
  # C1 = 0.25 um^2 puts a pole at 500 nm, inside the 380-780 nm range.
  glass: {type: dielectric, ior: {sellmeier: {B: [1.0, 0.2, 1.0], C: [0.25, 0.02, 100.0]}}}
objects:
  - {type: sphere, center: [0, 1, 0], radius: 0.5, material: glass}
