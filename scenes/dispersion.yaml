# The paper's scene 1 ("dispersion"): a glass polyhedron directly below a small D65 light. Most
# of the light that enters the glass passes through it and disperses, painting rainbows on a
# white floor. RGB and XYZ rendering cannot show this; the errors are also measured in the two
# rectangles under `regions:` (the paper's fig. 4).
#
# The polyhedron is models/polyhedron.ply from scripts/make_meshes.py, scaled 1.5: a 57-facet
# round brilliant, 1.5 units across, table up, girdle at y = 4 (culet at 3.53, table at 4.23).
# Its pavilion is cut at 32 deg (shallower than a jeweller's 40.75 deg, which would send ~93 % of
# the light back up by total internal reflection): the light that enters the table meets the
# pavilion mains just inside the critical angle and leaves them close to grazing, strongly
# dispersed. The glass is SF11, a dense flint (n = 1.85 at 400 nm down to 1.77 at 700 nm): red
# leaves a main at ~38 deg from the vertical, blue at ~46 deg.
#
# A rainbow needs two things a plain lamp over a white floor does not give (issue 12 measured
# the earlier version of this scene: under 1 % of its bright floor was colourful):
#   - Narrow beams. Each pavilion main throws its own spectrum, red inside, blue outside; the
#     colours separate only where the spread (about 0.28 x the throw) is wider than the beam.
#     The light is a spotlight: a 0.008 x 0.008 emitter at the top of a black square tube
#     (0.03 wide, 0.3 long), so only a spot ~0.1 across in the middle of the table is lit, and
#     the gem hangs 4 above the floor: the eight beams land 3-4 from the axis as eight rainbows.
#   - A dark floor around them. Without the tube the lamp lights the whole floor directly and
#     the caustic, spread over the long throw, is weaker than that white light. Here the floor
#     sees only a dim uniform sky (D65 at 0.003) besides the rainbows; the sky also lets the
#     path tracer see the room (without it a few samples per pixel are black).
# scripts/rainbow_check.py measures it (README, "Scenes"). Only ~1 % of the photons leave the
# tube; the rest are absorbed by its walls, as a real snoot absorbs them.
#
# The camera looks down at 42 deg from the -z side; +x is on the left of the image.
format: 1

camera:
  location: [0, 9.5, -8.5]
  look_at: [0, 1.8, 0]
  angle: 48
  resolution: [640, 480]

background: {emission: D65, scale: 0.003}

materials:
  glass: {type: dielectric, ior: SF11}
  # Spectrally flat white, so every colour on the floor comes from the dispersion.
  white: {type: diffuse, reflectance: 0.8}
  # The spotlight's tube absorbs everything.
  black: {type: diffuse, reflectance: 0}

objects:
  - {type: mesh, file: models/polyhedron.ply, material: glass, scale: 1.5,
     translate: [0, 4, 0], shading: flat}   # a cut gem: every facet flat
  # The floor: 24 x 24 in y = 0, facing up (u x v = +y).
  - {type: quad, corner: [-12, 0, -12], u: [0, 0, 24], v: [24, 0, 0], material: white}
  # The spotlight's tube: four walls from y = 4.8 to 5.11 around the emitter at y = 5.1.
  - {type: quad, corner: [-0.015, 4.8, -0.015], u: [0, 0, 0.03], v: [0, 0.31, 0], material: black}
  - {type: quad, corner: [0.015, 4.8, -0.015], u: [0, 0, 0.03], v: [0, 0.31, 0], material: black}
  - {type: quad, corner: [-0.015, 4.8, -0.015], u: [0.03, 0, 0], v: [0, 0.31, 0], material: black}
  - {type: quad, corner: [-0.015, 4.8, 0.015], u: [0.03, 0, 0], v: [0, 0.31, 0], material: black}

lights:
  # 0.87 above the table, facing down (u x v = -y). `scale` is its luminance (D65 has Y = 1).
  - {type: quad, corner: [-0.004, 5.1, -0.004], u: [0.008, 0, 0], v: [0, 0, 0.008], emission: D65, scale: 700000}

regions:
  # The gem's bounding rectangle: its 41 vertices projected by this camera span
  # x 266.1-373.9, y 92.7-154.2; one pixel of margin.
  polyhedron: [265, 91, 375, 156]
  # The eight rainbows on the floor: every pixel of the caustic above 5 % of its peak lies in
  # x 152-486, y 208-480 (a ppm render); clear of the gem's rectangle.
  floor: [140, 196, 500, 480]

render:
  # ppm: the caustic rainbow is the image, and the path tracer reaches the floor's caustic only
  # by hitting the small light through the gem. Measured at 48x36 on one thread against a
  # 2048-pass ppm reference (scripts/auto_acceptance.py): ppm's RMSE is 0.0010 after 0.7 s
  # (hero:15, 64 passes of 20000 photons), pt's 0.0052 after 0.4 s and still 0.0052 after
  # 1.5 s (hero:3, 256 and 1024 spp): pt does not converge toward it in any affordable time.
  integrator: ppm
  photons: 200000
  passes: 100
  wavelengths: tristimulus:1
  spp: 64
  max_depth: 16
  seed: 1
