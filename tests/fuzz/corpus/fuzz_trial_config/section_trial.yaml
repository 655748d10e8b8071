trial:
  method: odil  # odil, fgr_icp, dinobot, robotap
  condition: 4dof  # 4dof, 4dof+, 6dof+
  seed: 1  # >= 0
  baseline_start_height_m: 0.1  # m, >= 0
  baseline_start_xy_m: 0.02  # m, ± uniform, [0, 0.2]
  baseline_start_tilt_rad: 0.05235987755982988  # rad, [0, 0.7853981633974483]
  baseline_start_yaw_rad: 0.20943951023931953  # rad, ± uniform, [0, 1.5707963267948966]
