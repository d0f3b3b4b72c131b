# A scene for the cost of conductor lanes (bench section 6) and for --wavelengths auto on
# metals: three smooth crystalline-silicon spheres (a conductor: complex index Si_n + i Si_k,
# whose Fresnel each lane evaluates at every bounce) on a grey floor under a D65 panel and a dim
# D65 sky. The spheres mirror each other, so many of a path's vertices are conductor ones.
format: 1
camera: {location: [0, 1.6, -4.5], look_at: [0, 0.5, 0], angle: 45, resolution: [160, 120]}
background: {emission: D65, scale: 0.3}
materials:
  silicon: {type: conductor, eta: Si_n, k: Si_k}
  grey: {type: diffuse, reflectance: 0.5}
objects:
  - {type: sphere, center: [-1.2, 0.5, 0], radius: 0.5, material: silicon}
  - {type: sphere, center: [0, 0.5, 0.3], radius: 0.5, material: silicon}
  - {type: sphere, center: [1.2, 0.5, 0], radius: 0.5, material: silicon}
  - {type: quad, corner: [-20, 0, -20], u: [0, 0, 40], v: [40, 0, 0], material: grey}
lights:
  - {type: quad, corner: [-1.5, 3.5, -1], u: [3, 0, 0], v: [0, 0, 2], emission: D65, scale: 4}
render: {integrator: pt, wavelengths: tristimulus:1, spp: 16, max_depth: 8}
