trial:
  seed: -3
