world:
  sensor_noise: maybe
