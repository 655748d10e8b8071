# hang_pan (Rearrange-Act): the right arm brings a pan to the demonstrated pose; the left arm
# takes it by the handle and hangs it on a hook by the hole in the handle. Format: docs/tasks.md.
name: hang_pan
description: >
  A pan lies on the table at the right. The right gripper takes its handle near the disc,
  carries it to the demonstrated pose in front of the robot, sets it down and withdraws; the
  left gripper then takes the handle near its end, lifts the pan, threads the handle's hole
  4 cm onto a hook's horizontal peg and lets go, so that the pan swings down and hangs.
paradigm: rearrange-act
servo_arm: right
tolerance: >
  Clearance: the handle's hole is 14 mm square and the peg 8 mm round, 3 mm of play per side
  across the peg (the hole threads onto it along its axis, so a hole more than about 3 mm off
  in height or along the handle meets the peg's tip with the plate). The left gripper closes
  across the 12 mm plate (opening 42 mm) at a point 3 cm from the hole; the pan lies free on the
  table, so a pad that arrives first pushes it round (measured with an earlier [180, 0, 180] left grasp, left's targets offset in R:
  ±2 mm across the plate succeed, ±3 mm turn the pan 10-16° and the plate escapes the pads;
  along the handle −2 to +4 mm succeed, −3 and +5 mm fail; ±4 mm in height succeed). Coordination: the left
  arm's grasp, lift and threading are replayed in joint space, so the hole only meets the peg
  if the right arm's rearrange set the pan down where the demo did, within the play; the right
  must have let go and withdrawn first. Success: the hole's centre within 4.5 mm of the peg's
  axis (only possible with the peg through the hole) anywhere from 1 cm off the post to the tip,
  and the pan's origin at least 8 cm above the table (hanging, not on the table), held 1 s with
  both grippers open and withdrawn (the script's last commands).
scene:
  base: default
  objects:
    - {name: pan, file: objects/pan.yaml, pose: {xyz: [0.42, -0.20, 0.0]}, task_object: true}
    - {name: hook, file: objects/hook.yaml, pose: {xyz: [0.55, 0.20, 0.0]}}
task_object: pan
# Right TCP 16 cm above the handle's root; the wrist camera, 7.5 cm towards the disc and 6 cm
# higher, sees the printed disc.
bottleneck: {pose: {xyz: [0.0, 0.03, 0.16], rpy_deg: [180, 0, 180]}}
script:
  - name: right_pregrasp
    right: {primitive: rearrange, move: {object: pan, pose: {xyz: [0.0, 0.085, 0.10], rpy_deg: [180, 0, 180]}, speed: 0.05},
            gripper: {opening: 0.042, force: 15}}
  - name: right_grasp
    # Pad tips 4 mm above the table, across the handle plate 2.5 cm from the disc's edge.
    right: {move: {object: pan, pose: {xyz: [0.0, 0.085, 0.029], rpy_deg: [180, 0, 180]}, speed: 0.03}}
  - name: right_close
    settle_s: 0.5
    right: {gripper: {opening: 0.0, force: 15}}
  - name: right_lift
    right: {move: {frame: relative, pose: {xyz: [0, 0, 0.08]}, speed: 0.05}}
  - name: right_carry
    # The demonstrated pose, in R: the pan's origin at (0.40, -0.08), handle along +y.
    right: {move: {frame: robot, pose: {xyz: [0.40, 0.005, 0.109], rpy_deg: [180, 0, 180]}, speed: 0.05}}
  - name: right_set_down
    settle_s: 0.3
    right: {move: {frame: robot, pose: {xyz: [0.40, 0.005, 0.029], rpy_deg: [180, 0, 180]}, speed: 0.02}}
  - name: right_release
    settle_s: 1.0
    right: {gripper: {opening: 0.042, force: 15}}
  - name: right_up
    right: {move: {frame: robot, pose: {xyz: [0.40, 0.005, 0.12], rpy_deg: [180, 0, 180]}, speed: 0.05}}
  - name: right_away
    right: {move: {frame: robot, pose: {xyz: [0.32, -0.20, 0.18], rpy_deg: [180, 0, 180]}, speed: 0.08}}
  - name: left_clear
    # The left's home TCP (0.40, 0.25, 0.30) has its fingers beside the peg's tip (x = 0.40,
    # y = 0.20, z = 0.28): a straight line to the pan would sweep a finger into the peg. Back off
    # along -x first.
    right: {primitive: none}
    left:  {primitive: act, move: {frame: robot, pose: {xyz: [0.34, 0.25, 0.30], rpy_deg: [180, 0, 90]}, speed: 0.1},
            gripper: {opening: 0.042, force: 15}}
  - name: left_pregrasp
    # Gripper x along +x (rpy [180, 0, 0]): with [180, 0, 180] the left's IK wound q1 onto its
    # limit (2.9409 rad) during the grasp and the trial refused the replay (joint_limit).
    left:  {move: {frame: object_now, object: pan, pose: {xyz: [0.0, 0.125, 0.10], rpy_deg: [180, 0, 0]}, speed: 0.1}}
  - name: left_grasp
    left:  {move: {frame: object_now, object: pan, pose: {xyz: [0.0, 0.125, 0.029], rpy_deg: [180, 0, 0]}, speed: 0.03}}
  - name: left_close
    settle_s: 0.5
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: left_lift
    left:  {move: {frame: relative, pose: {xyz: [0, 0, 0.10]}, speed: 0.05}}
  - name: left_to_hook
    # The hole 3 cm in front of the peg's tip (x = 0.40), on its axis (y = 0.20, z = 0.28): the
    # TCP is 3 cm from the hole along the handle and 1 cm above its centre, 2.5 mm lower still
    # because the pan sags about 5 deg in the pads (its weight is 11 cm from the grasp), which
    # raises the hole by 2.5-3 mm (measured: 2.9 mm above the axis aiming at z = 0.29).
    left:  {move: {frame: robot, pose: {xyz: [0.37, 0.17, 0.2875], rpy_deg: [180, 0, 0]}, speed: 0.05}}
  - name: left_thread
    settle_s: 0.3
    left:  {move: {frame: relative, pose: {xyz: [0.07, 0, 0]}, speed: 0.02}}
  - name: left_release
    settle_s: 1.0
    left:  {gripper: {opening: 0.042, force: 15}}
  - name: left_retreat
    settle_s: 0.5
    left:  {move: {frame: relative, pose: {xyz: [0, 0, 0.06]}, speed: 0.05}}
randomization:
  objects: [pan]
  yaw_deg: 60
  offset: [0.06, 0.06]
  # 6dof+: the support carries the disc (12 cm, a 2 cm rim) and leaves the handle in the air (the
  # pan's weight is 74 % disc; its centre of mass is 3 cm from the disc's centre, inside its
  # feet); a support under the whole pan reached the place where the right arm sets it down,
  # 12 cm away. That place (the disc's, with a 2.5 cm margin) stays free: a support that would
  # reach into it is moved away with the pan.
  support_top: {center: [0, 0], size: [0.16, 0.16]}
  support_keep_clear:
    - {xy: [0.40, -0.08], radius: 0.085}
success:
  hold_s: 1.0
  all:
    # The hole's centre on the peg's axis (hook frame: z = 0.28, along -x from the post).
    - {inside: {object: pan, point: [0, 0.155, 0.019],
                region: {object: hook, min: [-0.15, -0.0045, 0.2755], max: [-0.02, 0.0045, 0.2845]}}}
    - {above: {object: pan, height: 0.08}}
