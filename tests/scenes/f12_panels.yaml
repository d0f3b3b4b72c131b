# A test scene for the wavelength modes: three ColorChecker patches on a wall above a white
# floor, lit by the spiky F12 fluorescent illuminant (a quad light above the camera).
camera: {location: [0, 0.6, -2], look_at: [0, 0.5, 0], angle: 50, resolution: [32, 16]}
spectra:
  red:   {file: colorchecker_ohta.csv, column: red}
  green: {file: colorchecker_ohta.csv, column: green}
  sky:   {file: colorchecker_ohta.csv, column: blue_sky}
  white: {file: colorchecker_ohta.csv, column: white_9_5}
materials:
  red:   {type: diffuse, reflectance: red}
  green: {type: diffuse, reflectance: green}
  sky:   {type: diffuse, reflectance: sky}
  white: {type: diffuse, reflectance: white}
objects:
  - {type: quad, corner: [-2, 0, -3], u: [0, 0, 4], v: [4, 0, 0], material: white}
  - {type: quad, corner: [1.5, 0, 0.5], u: [-1, 0, 0], v: [0, 1.2, 0], material: red}
  - {type: quad, corner: [0.5, 0, 0.5], u: [-1, 0, 0], v: [0, 1.2, 0], material: green}
  - {type: quad, corner: [-0.5, 0, 0.5], u: [-1, 0, 0], v: [0, 1.2, 0], material: sky}
lights:
  - {type: quad, corner: [-1, 2, -1.5], u: [2, 0, 0], v: [0, 0, 1.5], emission: F12, scale: 4}
render: {max_depth: 4}
