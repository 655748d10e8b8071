adapt:
  sample_period_s: 0.02  # s, (0, 1]
  ik:
    max_iterations: 5000  # Newton iterations + SLSQP evaluations, >= 1
    position_tolerance_m: 1e-07  # m, (0, 0.1)
    rotation_tolerance_rad: 1e-07  # rad, (0, 1)
    max_restarts: 5  # >= 0
    seed: 0  # >= 0
    mode: 6dof  # 6dof, 4dof
    rotation_weight_m: 0.1  # m/rad, (0, 10)
    newton_max_iterations: 12  # >= 1
    seed_newton_max_iterations: 30  # >= 1
    sqp_max_evaluations: 150  # 0 = no SQP, >= 0
    sqp_handoff_error_m: 0.01  # m, >= 0
    polish_iterations: 10  # >= 0
  continuation_tolerance_m: 0.0005  # m, (0, 0.01)
  continuation_tolerance_rad: 0.0087  # rad, (0, 0.1)
  branch_step_ratio: 3  # >= 1
  max_joint_step_rad: 0.1  # rad, > 0
  redundancy_pull: 0.2  # [0, 1]
  redundancy_pull_max_rad: 0.05  # rad, >= 0
  max_step_subdivision: 8  # [1, 64]
  first_waypoint_branches: 8  # [0, 1000]
  max_unreachable_approach_s: 3  # s, >= 0
  plan_refused_first_line: true
  linear_step_m: 0.005  # m, > 0
  linear_step_rad: 0.05  # rad, > 0
  act_velocity_scale: 1  # (0, 1]
  at_pose_tolerance_m: 0.005  # m, >= 0
  at_pose_tolerance_rad: 0.05  # rad, >= 0
  arm_clearance_m: 0.02  # m, 0: no avoidance, [0, 0.2]
  check_arm_collisions: true
  planner:
    max_iterations: 2000  # RRTConnect iterations, [1, 1000000]
    check_resolution_rad: 0.01  # rad, (0, 0.1]
    ik_attempts: 8  # [1, 100]
    ik:
      max_iterations: 5000  # Newton iterations + SLSQP evaluations, >= 1
      position_tolerance_m: 1e-05  # m, (0, 0.1)
      rotation_tolerance_rad: 0.0001  # rad, (0, 1)
      max_restarts: 200  # >= 0
      seed: 0  # >= 0
      mode: 6dof  # 6dof, 4dof
      rotation_weight_m: 0.1  # m/rad, (0, 10)
      newton_max_iterations: 12  # >= 1
      seed_newton_max_iterations: 30  # >= 1
      sqp_max_evaluations: 150  # 0 = no SQP, >= 0
      sqp_handoff_error_m: 0.01  # m, >= 0
      polish_iterations: 10  # >= 0
    totg:
      max_deviation: 0.01  # rad, >= 0
      time_step: 0.001  # s, > 0
      sample_period: 0.01  # s, > 0
      waypoint_tolerance: 1e-09  # rad, >= 0
      min_blend_radius: 1e-06  # rad, > 0
      arc_step: 0.01  # (0, 1]
      acceleration_tolerance: 0.001  # [0, 0.1]
      bound_change: 0.01  # > 0
    velocity_scale: 0.5  # (0, 1]
    acceleration_scale: 0.5  # (0, 1]
    seed: 0  # >= 0
