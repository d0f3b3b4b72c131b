# The paper's scene 2 ("diffuse only"): a closed box of diffuse walls lit by a D65 ceiling light.
# White-ish walls, ceiling and floor; a yellow and a red panel on the back wall; a green and a
# yellow sphere. Every reflectance is a measured ColorChecker patch (N. Ohta's spectra, cmf/
# colorchecker_ohta.csv). The camera sits inside the box, just in front of the front wall.
format: 1

camera:
  location: [0, 1, -2.85]
  look_at: [0, 0.9, 1]
  angle: 56
  resolution: [640, 480]

spectra:
  white:  {file: colorchecker_ohta.csv, column: white_9_5}
  yellow: {file: colorchecker_ohta.csv, column: yellow}
  red:    {file: colorchecker_ohta.csv, column: red}
  green:  {file: colorchecker_ohta.csv, column: green}

materials:
  wall:         {type: diffuse, reflectance: white}
  yellow_paint: {type: diffuse, reflectance: yellow}
  red_paint:    {type: diffuse, reflectance: red}
  green_ball:   {type: diffuse, reflectance: green}
  yellow_ball:  {type: diffuse, reflectance: yellow}

objects:
  # The room: x in [-1, 1], y in [0, 2], z in [-3, 1]; seen from inside (surfaces are two-sided).
  - {type: box, min: [-1, 0, -3], max: [1, 2, 1], material: wall}
  # Two panels just in front of the back wall. Coordinates are right-handed with y up and the
  # camera looks along +z, so +x is on the left of the image.
  - {type: quad, corner: [0.05, 0.55, 0.995], u: [0.8, 0, 0], v: [0, 1.1, 0], material: yellow_paint}
  - {type: quad, corner: [-0.85, 0.55, 0.995], u: [0.8, 0, 0], v: [0, 1.1, 0], material: red_paint}
  - {type: sphere, center: [0.45, 0.32, 0.3], radius: 0.32, material: green_ball}
  - {type: sphere, center: [-0.4, 0.26, -0.3], radius: 0.26, material: yellow_ball}

lights:
  # Faces down: u x v = -y. `scale` is the light's luminance (built-in D65 has Y = 1).
  - {type: quad, corner: [-0.3, 1.995, -0.1], u: [0.6, 0, 0], v: [0, 0, 0.6], emission: D65, scale: 8}

render:
  integrator: pt
  wavelengths: tristimulus:1
  spp: 64
  max_depth: 16
  seed: 1
