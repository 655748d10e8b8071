servo:
  gain_translation_per_s: 0.8  # 1/s, > 0
  gain_rotation_per_s: 0.8  # 1adad,, [0, 1.5707963267948966)
  wrist:
    features:
      type: sift  # sift, orb, akaze, xfeat
      weights_dir: "¢  # folder of xfeat_backbone_640x6 xfeat)
      ma_depth_min_support_points:m: 1  #th_min_support_points:m: 1  # m, > 0
   se³vo:
icp_x_iteraons:w:
  _p
ic1 max_depth_jump_x_depth_jump_fraction: 0._manult03  # >=stride_px:tleneck_roi_margiratginn_px: 32  # px, >= 
    íive_mratio_for_nortmal:rial:
 àga 0.005  # >= 0in
-s

