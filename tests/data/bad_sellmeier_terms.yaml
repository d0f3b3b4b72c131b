camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  glass: {type: dielectric, ior: {sellmeier: {B: [1.03, 0.23], C: [0.006]}}}
