world:
  control_period_s: 0.1  # s, [0.005, 1]
  sensor_noise: true
  reality:
    robot_seed: 1  # >= 0
    robot:
      kinematic_errors: true
      joint_offset_sigma_rad: 0.0005  # rad, [0, 0.02]
      link_offset_sigma_m: 0.0002  # m, [0, 0.01]
      reading_errors: true
      encoder_resolution_rad: 1e-05  # rad, 0 = exact, [0, 0.01]
      reading_noise_sigma_rad: 1e-05  # rad, [0, 0.01]
      controller_dynamics: true
      command_dead_time_s: 0.04  # s, [0, 1]
      lag_time_constant_s: 0.008  # s, [0, 1]
    timing:
      frame_age: true
      global_frame_age_s: 0.1  # s, [0, 1]
      wrist_frame_age_s: 0.07  # s, [0, 1]
      motion_blur: true
      exposure_s: 0.0085  # s, [0, 0.1]
    cameras:
      intrinsics_error: true
      focal_error_sigma: 0.01  # relative, [0, 0.2]
      principal_point_sigma_px: 3  # px, [0, 100]
      exposure_variation: true
      exposure_gain_range: 0.15  # relative, [0, 0.9]
      white_balance_range: 0.05  # relative, [0, 0.9]
    hands:
      grasp_play: true
      grasp_play_m: 0.001  # m, ± uniform, [0, 0.01]
      grasp_play_rad: 0.017453292519943295  # rad, ± uniform, [0, 0.5]
      arm_collisions: true
  wrist_calibration_error:
    translation_m: 0.003  # m, [0, 0.5)
    rotation_rad: 0.017453292519943295  # rad, [0, 1.5707963267948966)
  global_calibration_error:
    translation_m: 0.01  # m, [0, 0.5)
    rotation_rad: 0.03490658503988659  # rad, [0, 1.5707963267948966)
  render:
    shadows: false
    reflections: false
    skybox: true
    msaa_samples: 0  # [0, 16]
    offscreen_width: 0  # px, [0, 8192]
    offscreen_height: 0  # px, [0, 8192]
    max_scene_geoms: 2000  # [1, 100000]
  mjcf:
    timestep_s: 0.002  # s, [0.0001, 0.01]
    kp_proximal: 2000  # N m/rad, > 0
    kd_proximal: 60  # N m s/rad, >= 0
    kp_distal: 600  # N m/rad, > 0
    kd_distal: 16  # N m s/rad, >= 0
    armature: 0.1  # kg m^2, >= 0
    nconmax: 0  # contacts, 0 = sized for the scene, [0, 1000000]
    njmax: 0  # constraint rows, 0 = sized for the scene, [0, 6000000]
  cameras:
    d415:
      width: 1280  # px, [16, 8192]
      height: 720  # px, [16, 8192]
      fovy_deg: 42.5  # deg, vertical field of view, (1, 179)
      depth_noise:
        enabled: true
        baseline_m: 0.055  # m, (0, 1]
        subpixel_sigma_px: 0.08  # px, 0 = no disparity noise, [0, 5]
        correlated_fraction: 0.5  # share of the disparity variance, [0, 1]
        correlation_length_px: 4  # px, [0.5, 64]
        min_range_m: 0.45  # m, [0, 100]
        max_range_m: 10  # m, above min_range_m, (0, 100]
        quantization_m: 0.001  # m, 0 = none, [0, 0.1]
        occlusion_shadow: true
        left_invalid_band: true
        edge_jump_px: 1  # px of disparity, (0, 1000]
        edge_width_px: 1  # px, [0, 32]
        edge_dropout_prob: 0.5  # probability, 0 = none, [0, 1]
        hole_density_per_mpx: 20  # holes per megapixel, 0 = none, [0, 100000]
        hole_max_radius_px: 3  # px, [1, 100]
      rgb_noise:
        enabled: true
        read_sigma: 1.5  # 8-bit grey levels, 0 = none, [0, 255]
        shot_gain: 0.07  # 8-bit grey levels (variance per level), 0 = none, [0, 255]
    d405:
      width: 848  # px, [16, 8192]
      height: 480  # px, [16, 8192]
      fovy_deg: 58  # deg, vertical field of view, (1, 179)
      depth_noise:
        enabled: true
        baseline_m: 0.018  # m, (0, 1]
        subpixel_sigma_px: 0.08  # px, 0 = no disparity noise, [0, 5]
        correlated_fraction: 0.5  # share of the disparity variance, [0, 1]
        correlation_length_px: 4  # px, [0.5, 64]
        min_range_m: 0.07  # m, [0, 100]
        max_range_m: 1  # m, above min_range_m, (0, 100]
        quantization_m: 0.0001  # m, 0 = none, [0, 0.1]
        occlusion_shadow: true
        left_invalid_band: true
        edge_jump_px: 1  # px of disparity, (0, 1000]
        edge_width_px: 1  # px, [0, 32]
        edge_dropout_prob: 0.5  # probability, 0 = none, [0, 1]
        hole_density_per_mpx: 20  # holes per megapixel, 0 = none, [0, 100000]
        hole_max_radius_px: 3  # px, [1, 100]
      rgb_noise:
        enabled: true
        read_sigma: 1.5  # 8-bit grey levels, 0 = none, [0, 255]
        shot_gain: 0.07  # 8-bit grey levels (variance per level), 0 = none, [0, 255]
