# Loader test: the smallest valid scene (only the required camera keys; everything else defaults).
camera:
  location: [0, 1, -3.5]
  look_at: [0, 1, 0]
