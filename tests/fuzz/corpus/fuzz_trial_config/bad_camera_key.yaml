world:
  cameras:
    d405:
      depth_noise:
        sigma: 1
