# White furnace: a diffuse sphere of constant reflectance 0.5 inside a uniform background of
# radiance 1 (equal-energy spectrum, luminance Y = 1). A convex sphere sees only the
# background, so every sphere pixel has Y = 0.5 exactly and every background pixel Y = 1, for
# every wavelength mode: a quick check of the estimator and of energy conservation.
format: 1

camera:
  location: [0, 0, -4]
  look_at: [0, 0, 0]
  angle: 40
  resolution: [160, 120]

background: {emission: E, scale: 1}

materials:
  half_grey: {type: diffuse, reflectance: {constant: 0.5}}

objects:
  - {type: sphere, center: [0, 0, 0], radius: 1, material: half_grey}

render:
  spp: 64
