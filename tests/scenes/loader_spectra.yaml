# Loader test: every spectrum form, named aliases in any order, every material kind, and YAML
# anchors/aliases (shared nodes).
camera:
  location: [0, 1, -3]
  look_at: &target [0, 1, 0]
  resolution: [64, 48]
spectra:
  paper: white                     # alias defined before its target
  white: {constant: 0.8}
  half: 0.5                        # a plain number is a constant
  sun: D65                         # alias of a built-in
  daylight: sun                    # alias of an alias
  green: {file: data/loader_green.csv}                 # relative to the scene file
  ohta_red: {file: colorchecker_ohta.csv, column: red}  # found in the data directory
  low: {file: data/loader_two.csv, column: low}
  bumpy: {samples: [[400, 0.05], [500, 0.45], [700, 0.06]]}
  bk7: {sellmeier: {B: [1.03961212, 0.231792344, 1.01046945],
                    C: [0.00600069867, 0.0200179144, 103.560653]}}
  one_term: {sellmeier: {B: [1.2], C: [0.01]}}
  glass_c: {cauchy: {A: 1.5046, B: 0.00420}}
materials:
  wall: {type: diffuse, reflectance: paper}
  red: {type: diffuse, reflectance: ohta_red}
  green: {type: diffuse, reflectance: green}
  low: {type: diffuse, reflectance: low}
  bumpy: {type: diffuse, reflectance: bumpy}
  half: {type: diffuse, reflectance: half}
  inline: {type: diffuse, reflectance: {samples: [[550, 0.3]]}}
  number: {type: diffuse, reflectance: 0.25}
  glass: {type: dielectric, ior: bk7}
  flint: {type: dielectric, ior: glass_c}
  simple: {type: dielectric, ior: one_term}
  mirror: {type: conductor, eta: {constant: 0.2}, k: {constant: 3.5}}
  coated: {type: thin_film, film_ior: 1.38, thickness: 300, substrate_eta: bk7}
  coated_metal: {type: thin_film, film_ior: glass_c, thickness: 0, substrate_eta: 0.2,
                 substrate_k: 3}
objects:
  - &ball {type: sphere, center: *target, radius: 0.5, material: wall}
  - *ball
  - {type: sphere, center: [1, 0, 0], radius: 0.1, material: red}
  - {type: sphere, center: [2, 0, 0], radius: 0.1, material: green}
  - {type: sphere, center: [3, 0, 0], radius: 0.1, material: low}
  - {type: sphere, center: [4, 0, 0], radius: 0.1, material: bumpy}
  - {type: sphere, center: [5, 0, 0], radius: 0.1, material: half}
  - {type: sphere, center: [6, 0, 0], radius: 0.1, material: inline}
  - {type: sphere, center: [7, 0, 0], radius: 0.1, material: number}
  - {type: sphere, center: [8, 0, 0], radius: 0.1, material: glass}
  - {type: sphere, center: [9, 0, 0], radius: 0.1, material: flint}
  - {type: sphere, center: [10, 0, 0], radius: 0.1, material: simple}
  - {type: sphere, center: [11, 0, 0], radius: 0.1, material: mirror}
  - {type: sphere, center: [12, 0, 0], radius: 0.1, material: coated}
  - {type: sphere, center: [13, 0, 0], radius: 0.1, material: coated_metal}
lights:
  - {type: sphere, center: [0, 3, 0], radius: 0.1, emission: daylight, scale: 100}
  - {type: sphere, center: [0, 4, 0], radius: 0.1, emission: D65}
  - {type: sphere, center: [0, 5, 0], radius: 0.1, emission: sun, scale: 0}
