# The paper's scene 1 ("dispersion"): a glass polyhedron directly below a small D65 light. Most
# of the light that enters the glass passes through it and disperses, painting rainbow patches on
# a white floor. RGB and XYZ rendering cannot show this; the errors are also measured in the two
# rectangles under `regions:` (the paper's fig. 4).
#
# The polyhedron is models/polyhedron.ply from scripts/make_meshes.py: a 57-facet round brilliant,
# 1 unit across, table up, girdle at y = 0, culet at y = -0.312, table at y = +0.151. Its
# pavilion is cut at 32 deg (shallower than a jeweller's 40.75 deg, which would send ~93 % of the
# light back up by total internal reflection): about 85 % of what enters goes down and leaves the
# pavilion close to grazing, strongly dispersed. The glass is SF11, a dense flint (n = 1.85 at
# 400 nm down to 1.77 at 700 nm).
#
# The gem floats with its girdle 1.5 above the floor (culet at 1.19): the throw spreads the
# colours. Light through the table makes an 8-pointed star of coloured patches under the gem, one
# point per pavilion main facet; light through the crown facets throws rainbow streaks further
# out. The light is small (0.1 x 0.1, about 1.3 deg seen from the gem), so the patches stay sharp
# and the colours do not blur into each other (blue and red leave the pavilion ~2.6 deg apart).
# A larger light converges faster with path tracing but smears the caustic.
#
# The camera looks down at 40 deg from the -z side; +x is on the left of the image. The light is
# out of frame. There is no background: everything seen is lit by the one light.
format: 1

camera:
  location: [0, 4.25, -4.2]
  look_at: [0, 0.7, 0]
  angle: 40
  resolution: [640, 480]

materials:
  glass: {type: dielectric, ior: SF11}
  # Spectrally flat white, so every colour on the floor comes from the dispersion.
  white: {type: diffuse, reflectance: 0.8}

objects:
  - {type: mesh, file: models/polyhedron.ply, material: glass, translate: [0, 1.5, 0]}
  # The floor: 16 x 16 in y = 0, facing up (u x v = +y).
  - {type: quad, corner: [-8, 0, -8], u: [0, 0, 16], v: [16, 0, 0], material: white}

lights:
  # 4.35 above the table, facing down (u x v = -y). `scale` is its luminance (D65 has Y = 1):
  # the floor away from the gem gets radiance of about 0.8 * 2500 * 0.01 / 36 / pi = 0.18.
  - {type: quad, corner: [-0.05, 6, -0.05], u: [0.1, 0, 0], v: [0, 0, 0.1], emission: D65, scale: 2500}

regions:
  # The gem's bounding rectangle: its 41 vertices projected by this camera span
  # x 231.8-408.2, y 83.6-184.9; one pixel of margin.
  polyhedron: [230, 82, 410, 186]
  # The caustic star on the floor under the gem: the rectangle holds ~87 % of the light that the
  # gem sends to the floor within the frame (a ray-traced estimate with SF11), and stays clear
  # of the gem's rectangle.
  floor: [200, 220, 440, 420]

render:
  integrator: pt
  wavelengths: tristimulus:1
  spp: 64
  max_depth: 16
  seed: 1
