servo:
  gain_translation_per_s: 0.8  # 1/s, > 0
  gain_rotation_per_s: 0.8  # 1/s, > 0
  max_speed_m_s: 0.12  # m/s, > 0
  max_angular_rad_s: 0.6  # rad/s, > 0
  max_global_failures: 5  # >= 1
  max_stage1_reruns: 3  # >= 0
  prior_reached_m: 0.01  # m, > 0
  prior_reached_rad: 0.05  # rad, > 0
  stage1_settle_steps: 10  # steps, >= 0
  stage1_stall_s: 4  # s, >= 0
  stage1_progress_m: 0.01  # m, > 0
  rejected_prior_radius_m: 0.02  # m, >= 0
  rejected_prior_rad: 0.17  # rad, >= 0
  tentative_after_refusals: 2  # frames, >= 0
  tentative_min_fitness: 0.25  # [0, 1]
  tentative_min_color_ncc: 0  # [-1, 1]
  tentative_color_weight: 2  # >= 0
  stage2_min_inliers: 15  # >= 3
  stability_window: 4  # steps, >= 2
  stage2_max_spread_m: 0.006  # m, > 0
  stage2_max_spread_rad: 0.035  # rad, > 0
  ukf:
    alpha: 1  # (0, 10]
    beta: 2  # >= 0
    kappa: 0
    max_sigma_point_rotation_rad: 2.5  # rad, (0, 3.141592653589793)
    mean_max_iterations: 20  # >= 1
    mean_tolerance_rad: 1e-12  # rad, (0, 0.001)
    process_noise_std: [0.001, 0.001, 0.001, 0.0035, 0.0035, 0.0035]  # [m m m rad rad rad] per sqrt(s), >= 0
    default_measurement_std: [0.01, 0.01, 0.01, 0.035, 0.035, 0.035]  # [m m m rad rad rad], > 0
    measurement_covariance_scale: 1  # > 0
    gating_enabled: true
    gate_probability: 0.999  # (0, 1)
    noise_adaptation: none  # none, sage_husa
    adaptation_forgetting_factor: 0.95  # (0, 1)
    adaptation_min_scale: 0.25  # (0, 1]
    adaptation_max_scale: 16  # >= 1
    symmetry_tolerance: 1e-09  # [0, 0.001)
  prior_std: [0.02, 0.02, 0.02, 0.07, 0.07, 0.07]  # [m m m rad rad rad], > 0
  wrist_covariance_scale: 4  # > 0
  wrist_min_std_m: 0.002  # m, > 0
  wrist_min_std_rad: 0.005  # rad, > 0
  stage3_entry:
    max_translation_m: 0.01  # m, > 0
    max_rotation_rad: 0.0524  # rad, > 0
    max_translation_std_m: 0.005  # m, > 0
    max_rotation_std_rad: 0.0262  # rad, > 0
    max_innovation_translation_m: 0.04  # m, > 0
    max_innovation_rotation_rad: 0.14  # rad, > 0
  stage3_window: 3  # steps, >= 1
  max_consecutive_rejections: 5  # >= 1
  law:
    gain_per_s: 1  # 1/s, > 0
    max_linear_speed_m_s: 0.05  # m/s, > 0
    max_angular_speed_rad_s: 0.3  # rad/s, > 0
    converged_translation: 0.004  # normalized (|dp| / Z*), > 0
    converged_rotation_rad: 0.006  # rad, > 0
  converge_window: 10  # frames, >= 1
  stage3_min_inlier_ratio: 0.5  # [0, 1]
  stage3_max_rotation_jump_rad: 0.06  # rad, > 0
  stage3_tilt_from_depth: true
  stage3_max_failures: 15  # steps, >= 1
  max_wrist_failures: 30  # steps, >= 1
  global_recheck_period_s: 2  # s, 0 = never, >= 0
  global_latency_s: 0.4  # s of loop time from hand-over to use, 0 = in the loop, [0, 10]
  global_when_ready: false
  fuse_global_rechecks: false
  object_moved_m: 0.03  # m, > 0
  object_moved_rad: 0.17  # rad, > 0
  timeout_s: 60  # s, > 0
  ik:
    rotation_weight_m: 0.1  # m/rad, (0, 10)
    manipulability_ratio: 0.02  # [0, 1)
    max_damping_m: 0.05  # m, [0, 1)
    velocity_limit_fraction: 1  # (0, 1]
    joint_limit_margin_rad: 0.15  # rad, [0, 1)
    joint_limit_gain: 2  # 1/s, [0, 1000)
  segmenter:
    stride_px: 4  # px, >= 1
    min_depth_m: 0.3  # m, >= 0
    max_depth_m: 2.5  # m, > 0
    plane_distance_m: 0.008  # m, > 0
    plane_ransac_iterations: 200  # >= 1
    plane_fit_max_points: 8000  # >= 3
    min_plane_inlier_fraction: 0.2  # [0, 1]
    min_height_m: 0.008  # m, >= 0
    max_height_m: 0.4  # m, > 0
    cluster_eps_m: 0.015  # m, > 0
    cluster_window_cells: 2  # lift cells, >= 1
    min_cluster_points: 60  # >= 3
    max_clusters: 64  # >= 1
    hue_bins: 16  # >= 1
    saturation_bins: 4  # >= 1
    value_bins: 4  # >= 1
    achromatic_saturation: 0.15  # [0, 1)
    shape_voxel_m: 0.008  # m, > 0
    normal_radius_m: 0.016  # m, > 0
    fpfh_radius_m: 0.04  # m, > 0
    weight_color: 0.5  # >= 0
    weight_size: 0.3  # >= 0
    weight_shape: 0.2  # >= 0
    size_sigma: 0.25  # > 0
    max_size_ratio: 2  # > 1
    min_score: 0.5  # [0, 1]
    min_score_margin: 0  # [0, 1]
    mask_depth_tolerance_m: 0.015  # m, > 0
    mask_min_height_m: 0.004  # m, >= 0
    close_kernel_px: 7  # px, 0, 1 or odd, >= 0
    split_supports: true
    max_support_planes: 3  # >= 0
    support_max_tilt_rad: 0.785  # rad, [0, 1.5707963267948966)
    min_support_points: 60  # >= 3
    split_min_size_ratio: 1.25  # >= 1
    split_by_color: true
    color_split_min_weight: 0.5  # (0, 1]
    max_alternatives: 3  # >= 0
    color_rescue_min_similarity: 0.8  # [0, 1]
    max_color_rescues: 2  # >= 0
  registration:
    stride_px: 2  # px, >= 1
    min_depth_m: 0.3  # m, >= 0
    max_depth_m: 2.5  # m, > 0
    voxel_m: 0.005  # m, > 0
    coarse_voxel_m: 0.008  # m, > 0
    outlier_neighbors: 16  # >= 0
    outlier_std_ratio: 2  # > 0
    min_points: 60  # >= 3
    normal_radius_m: 0.0125  # m, > 0
    fpfh_radius_m: 0.03  # m, > 0
    fpfh_max_neighbors: 40  # >= 3
    use_fgr: true
    fgr_max_correspondence_m: 0.004  # m, > 0
    fgr_iterations: 64  # >= 1
    use_ransac: true
    ransac_max_correspondence_m: 0.012  # m, > 0
    ransac_max_iterations: 1500  # >= 1
    ransac_confidence: 0.999  # (0, 1]
    ransac_edge_similarity: 0.9  # (0, 1)
    yaw_hypotheses: 2  # >= 1
    table_yaw_hypotheses: 8  # >= 0
    icp_coarse_correspondence_m: 0.015  # m, > 0
    icp_coarse_max_iterations: 15  # >= 1
    duplicate_translation_m: 0.005  # m, > 0
    duplicate_rotation_rad: 0.035  # rad, > 0
    icp_fine_correspondence_m: 0.0075  # m, > 0
    icp_refine_max_iterations: 15  # >= 1
    refine_score_window: 0.3  # >= 0
    max_refined_hypotheses: 4  # >= 1
    colored_icp: true
    colored_icp_lambda_geometric: 0.968  # [0, 1]
    icp_max_iterations: 30  # >= 1
    icp_relative_tolerance: 1e-05  # > 0
    icp_runaway_fitness_drop: 0.02  # [0, 1]
    select_by_color: true
    color_weight: 0.5  # >= 0
    candidate_color_weight: 1.5  # >= 0
    score_tie: 0.01  # >= 0
    min_fitness: 0.5  # [0, 1]
    max_inlier_rmse_m: 0.006  # m, > 0
    min_color_ncc: 0.3  # [-1, 1]
    occlusion_aware_fitness: true
    depth_agreement_m: 0.01  # m, > 0
    min_depth_agreement: 0.9  # [0, 1]
    min_visible_fraction: 0.3  # [0, 1]
    min_fitness_occluded: 0.2  # [0, 1]
    distinct_rotation_rad: 0.5  # rad, (0, 3.141592653589793]
    support_yaw_hypotheses: 8  # >= 0
    slide_hypotheses: true
    slide_min_m: 0.01  # m, >= 0
    support_ring_px: 20  # px, >= 1
    support_planes: 2  # >= 0
    support_min_points: 40  # >= 3
    support_min_tilt_rad: 0.05  # rad, [0, 1.5707963267948966)
    support_max_tilt_rad: 0.785  # rad, [0, 1.5707963267948966)
  wrist:
    features:
      type: sift  # sift, orb, akaze, xfeat
      weights_dir: ""  # folder of xfeat_backbone_640x640.onnx (type xfeat)
      max_features: 500  # >= 1
      downscale: 0.5  # (0, 1]
      context_margin_px: 16  # px, >= 0
      sift_octave_layers: 3  # >= 1
      sift_contrast_threshold: 0.04  # > 0
      sift_edge_threshold: 10  # > 0
      sift_sigma: 1.6  # px, > 0
      orb_scale_factor: 1.2  # > 1
      orb_levels: 8  # >= 1
      orb_fast_threshold: 20  # grey levels, >= 1
      akaze_threshold: 0.001  # > 0
      akaze_octaves: 4  # >= 1
      akaze_octave_layers: 4  # >= 1
      xfeat_input_scale: 0.75  # (0, 4]
      xfeat_detection_threshold: 0.05  # [0, 1)
    matcher:
      type: mnn_ratio  # mnn_ratio, xfeat_mnn, lighterglue
      weights_dir: ""  # folder of lighterglue_L3.onnx (type lighterglue)
      lighterglue_min_score: 0.1  # [0, 1)
      xfeat_mnn_min_cossim: 0.82  # [-1, 1)
      ratio: 0.8  # (0, 1]
      mutual: true
      brute_force_max_pairs: 4000000  # >= 0
      flann_trees: 4  # >= 1
      flann_checks: 64  # >= 1
      lsh_tables: 6  # >= 1
      lsh_key_size: 12  # bits, [1, 32]
      lsh_multi_probe_level: 1  # >= 0
    use_ransac: true
    use_weights: true
    ransac:
      inlier_threshold_m: 0.005  # m, > 0
      confidence: 0.999  # (0, 1)
      max_iterations: 2000  # >= 1
      min_iterations: 20  # >= 0
      max_refinements: 10  # >= 0
      min_inliers: 10  # >= 3
      use_weights: true
      seed: 0  # >= 0
    min_matches: 10  # >= 3
    min_depth_m: 0.07  # m, > 0
    max_depth_m: 1  # m, > 0
    max_depth_jump_m: 0.01  # m, >= 0
    max_depth_jump_fraction: 0.03  # >= 0
    bottleneck_roi_margin_px: 32  # px, >= 0
    live_mask_margin_px: 32  # px, >= 0
    live_roi_margin_px: 48  # px, >= 0
    retry_full_frame_on_failure: true
    full_frame_max_features: 2000  # >= 0
    covariance_min_sigma_m: 0.001  # m, >= 0
  homography:
    features:
      type: sift  # sift, orb, akaze, xfeat
      weights_dir: ""  # folder of xfeat_backbone_640x640.onnx (type xfeat)
      max_features: 500  # >= 1
      downscale: 0.5  # (0, 1]
      context_margin_px: 16  # px, >= 0
      sift_octave_layers: 3  # >= 1
      sift_contrast_threshold: 0.04  # > 0
      sift_edge_threshold: 10  # > 0
      sift_sigma: 1.6  # px, > 0
      orb_scale_factor: 1.2  # > 1
      orb_levels: 8  # >= 1
      orb_fast_threshold: 20  # grey levels, >= 1
      akaze_threshold: 0.001  # > 0
      akaze_octaves: 4  # >= 1
      akaze_octave_layers: 4  # >= 1
      xfeat_input_scale: 0.75  # (0, 4]
      xfeat_detection_threshold: 0.05  # [0, 1)
    matcher:
      type: mnn_ratio  # mnn_ratio, xfeat_mnn, lighterglue
      weights_dir: ""  # folder of lighterglue_L3.onnx (type lighterglue)
      lighterglue_min_score: 0.1  # [0, 1)
      xfeat_mnn_min_cossim: 0.82  # [-1, 1)
      ratio: 0.8  # (0, 1]
      mutual: true
      brute_force_max_pairs: 4000000  # >= 0
      flann_trees: 4  # >= 1
      flann_checks: 64  # >= 1
      lsh_tables: 6  # >= 1
      lsh_key_size: 12  # bits, [1, 32]
      lsh_multi_probe_level: 1  # >= 0
    min_matches: 15  # >= 4
    min_inliers: 12  # >= 4
    reprojection_threshold_px: 2  # px, > 0
    confidence: 0.999  # (0, 1)
    max_iterations: 2000  # >= 1
    refine_on_inliers: true
    min_depth_m: 0.07  # m, > 0
    max_depth_m: 1  # m, > 0
    max_depth_jump_m: 0.01  # m, >= 0
    max_depth_jump_fraction: 0.03  # >= 0
    bottleneck_roi_margin_px: 32  # px, >= 0
    live_mask_margin_px: 32  # px, >= 0
    live_search_margin_px: 32  # px, < 0 = whole frame
    bidirectional_mask_dilation_px: 12  # px, >= 0
    bidirectional_max_translation_error: 0.01  # normalized, >= 0
    bidirectional_max_rotation_rad: 0.035  # rad, >= 0
    rho_from_depth: false
    depth_rotation_min_pairs: 8  # >= 3
    depth_rotation_max_residual_m: 0.004  # m, > 0
    min_translation_ratio_for_normal: 0.005  # >= 0
