camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
spectra:
  bk7: {sellmeier: {B: [1.03961212, 0.231792344, 1.01046945],
                    C: [0.00600069867, 0.0200179144, 103.560653]}}
materials:
  glass: {type: dielectric, ior: bk8}
objects:
  - {type: sphere, center: [0, 0.5, 0], radius: 0.5, material: glass}
