camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
spectra:
  a: b
  b: c
  c: a
materials:
  white: {type: diffuse, reflectance: a}
