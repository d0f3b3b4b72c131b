# The paper's scene 3 ("interference"): silicon objects coated with a thin film of SiO2, lit by
# CIE F12, a narrow-band tri-phosphor fluorescent lamp (three spikes, near 435, 545 and 610 nm).
# Interference in the film colours each object according to its thickness and the viewing angle.
# With spiky light and a spiky reflectance, one wavelength per component is not enough: the paper
# finds Proposed(1) worse than Spectral and Proposed(5) (tristimulus:5) about as good.
#
# Three objects stand on a grey floor, left to right in the image: the Stanford bunny (standing
# in for the paper's dragon), a sphere and a ring (models/torus.ply from scripts/make_meshes.py:
# major radius 1, minor radius 0.3, scaled by 0.65 and stood on its edge facing the camera).
# Each one has a different film thickness, so each shows different colours. Under F12 at normal
# incidence, as sRGB without white balance: 530 nm is a second-order green, 280 nm magenta,
# 200 nm orange-gold (bare silicon looks orange too, under this 3000 K lamp). Towards grazing
# angles each colour moves to that of a thinner film.
#
# The films are smooth, so the objects mirror what surrounds them. Two F12 lights: a panel over
# the objects that lights the floor and shows in the tops of the objects, and a wide panel
# behind the camera that shows in their fronts, giving each object a large area of interference
# colour; a dim F12 sky (the background) fills the rest of every reflection. The camera sees
# neither light directly.
#
# To use another mesh (e.g. the Stanford dragon, as in the paper), change `file:` on the bunny's
# line below and adjust its scale/translate so it stands on the floor (y = 0) at x = 1.55.
# The bunny is /usr/share/glmark2/models/bunny.obj (installed by the project's deps step):
# x in [-1, 1], y in [-0.991, 0.991], z in [-0.775, 0.775], y up, facing -x; rotate y -45 turns
# it towards the camera and the centre; scaled by 0.8 its feet are at y = -0.793, hence
# translate y = 0.793.
format: 1

camera:
  location: [0, 2.9, -5.2]
  look_at: [0, 0.72, 0.2]
  angle: 45
  resolution: [640, 480]

background: {emission: F12, scale: 0.35}

materials:
  # film_ior and substrate_eta/k are the built-in tables for SiO2 and crystalline silicon.
  film_530: {type: thin_film, film_ior: SiO2, thickness: 530, substrate_eta: Si_n, substrate_k: Si_k}
  film_280: {type: thin_film, film_ior: SiO2, thickness: 280, substrate_eta: Si_n, substrate_k: Si_k}
  film_200: {type: thin_film, film_ior: SiO2, thickness: 200, substrate_eta: Si_n, substrate_k: Si_k}
  grey:     {type: diffuse, reflectance: 0.4}

objects:
  - {type: mesh, file: /usr/share/glmark2/models/bunny.obj, material: film_530, scale: 0.8, rotate: [0, -45, 0], translate: [1.55, 0.793, 0.1]}
  - {type: sphere, center: [0, 0.7, 0.35], radius: 0.7, material: film_280}
  - {type: mesh, file: models/torus.ply, material: film_200, scale: 0.65, rotate: [90, 25, 0], translate: [-1.55, 0.845, 0]}
  # The floor: 60 x 60 in y = 0, facing up (u x v = +y); it reaches the top of the frame.
  - {type: quad, corner: [-30, 0, -30], u: [0, 0, 60], v: [60, 0, 0], material: grey}

lights:
  # Over the objects, facing down (u x v = -y). `scale` is the luminance (F12 has Y = 1).
  - {type: quad, corner: [-2, 4.5, -1], u: [4, 0, 0], v: [0, 0, 2], emission: F12, scale: 4}
  # Behind the camera, facing the objects (u x v = +z).
  - {type: quad, corner: [-3.5, 0.8, -7], u: [7, 0, 0], v: [0, 3.5, 0], emission: F12, scale: 1.5}

render:
  integrator: pt
  wavelengths: tristimulus:1
  spp: 64
  max_depth: 16
  seed: 1
