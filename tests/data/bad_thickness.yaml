camera:
  location: [0, 1, -3]
  look_at: [0, 1, 0]
materials:
  coat: {type: thin_film, film_ior: 1.38, thickness: -5, substrate_eta: 1.5}
