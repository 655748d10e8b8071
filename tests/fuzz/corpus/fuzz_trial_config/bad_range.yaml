servo:
  law:
    gain_per_s: -1
