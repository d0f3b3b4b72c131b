# A test scene for --wavelengths auto: a closed box of spectrally flat grey walls (reflectance
# 0.6) with a grey sphere, lit by a D65 ceiling light. Every spectrum but the light's is
# constant, so the wavelength error comes from D65 alone.
camera: {location: [0, 1, -2.85], look_at: [0, 0.9, 1], angle: 56, resolution: [32, 24]}
materials:
  grey: {type: diffuse, reflectance: 0.6}
objects:
  - {type: box, min: [-1, 0, -3], max: [1, 2, 1], material: grey}
  - {type: sphere, center: [0.3, 0.4, 0.2], radius: 0.4, material: grey}
lights:
  - {type: quad, corner: [-0.3, 1.995, -0.1], u: [0.6, 0, 0], v: [0, 0, 0.6], emission: D65, scale: 8}
render: {max_depth: 8}
