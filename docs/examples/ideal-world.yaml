# The ideal world: every effect of real hardware off (docs/reality-gap.md). The ablation
# baseline; `odil bench tasks --world ideal` uses the same settings.
world:
  reality:
    robot:
      kinematic_errors: false
      reading_errors: false
      controller_dynamics: false
    timing:
      frame_age: false
      motion_blur: false
    cameras:
      intrinsics_error: false
      exposure_variation: false
    hands:
      grasp_play: false
      arm_collisions: false
    lighting:
      light_colour: false
