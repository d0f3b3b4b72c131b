# Loader test: every object type, every light type, background, regions and every render key.
format: 1
camera:
  location: [0, 1, -3.5]
  look_at: [0, 1, 0]
  sky: [1, 1, 0]
  angle: 55
  resolution: [320, 240]
background: {emission: E, scale: 0.25}
materials:
  white: {type: diffuse, reflectance: 0.8}
  grey: {type: diffuse, reflectance: {constant: 0.5}}
objects:
  - {type: sphere, center: [0, 0.5, 0], radius: 0.5, material: white}
  - {type: quad, corner: [-1, 0, -1], u: [2, 0, 0], v: [0, 0, 2], material: grey}
  - {type: box, min: [-1, 0, -1], max: [1, 2, 1], material: white}
  - {type: mesh, file: models/loader_tetra.ply, material: white,
     scale: 2, rotate: [0, 90, 0], translate: [1, 2, 3]}
  - {type: mesh, file: models/loader_tetra.ply, material: grey,
     scale: [1, 2, 3], rotate: [90, 0, 90]}
  - {type: mesh, file: models/loader_tetra.ply, material: grey}
lights:
  - {type: quad, corner: [-0.25, 1.99, -0.25], u: [0.5, 0, 0], v: [0, 0, 0.5], emission: D65,
     scale: 10}
  - {type: sphere, center: [0, 3, 0], radius: 0.05, emission: A}
regions:
  full: [0, 0, 320, 240]
  patch: [10, 20, 30, 40]
render:
  integrator: ppm
  wavelengths: tristimulus:1
  range: [400, 700]
  spp: 64
  passes: 100
  time: 60
  max_depth: 16
  seed: 18446744073709551615
  photons: 200000
  alpha: 0.7
  radius: 0.05
