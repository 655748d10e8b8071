# lift_rack (Act-Act): both grippers take the rack's two handle fins and lift it level.
# Format: docs/tasks.md. Poses in an object's frame are {xyz (m), rpy_deg}; the TCP frame E has
# z along the approach (down for a top grasp) and x along the closing direction.
name: lift_rack
description: >
  A 0.4 kg tray rack lies on the table; each arm grasps one of its handle fins from above and
  both lift it together by 12 cm, keeping it level.
paradigm: act-act
servo_arm: right
tolerance: >
  Grasp: the fins are 12 mm thick and the grippers open to 34 mm, so each pad has 11 mm of play
  across the fin; a TCP further off than that lands a pad on the fin's top edge. Along the fin
  (70 mm) the 20 mm pads tolerate +-25 mm, and in height the pads clear the bridge below by
  15 mm. Coordination: the rack is 33 cm long; lifting one end 12 cm before the other tilts it
  by over 20 deg, beyond the 8 deg the predicate allows, so both arms must move together.
scene:
  base: default          # table, lights and global camera; its objects are dropped
  objects:
    - {name: rack, file: objects/rack.yaml, pose: {xyz: [0.42, 0.0, 0.0]}, task_object: true}
task_object: rack
# The right TCP 14.5 cm above its grasp: the wrist camera sees the handle and the tray.
bottleneck: {pose: {xyz: [0.0, -0.16, 0.20], rpy_deg: [180, 0, -90]}}
script:
  - name: pregrasp
    left:  {primitive: act, move: {object: rack, pose: {xyz: [0.0, 0.16, 0.115], rpy_deg: [180, 0, 90]}, speed: 0.1},
            gripper: {opening: 0.034, force: 15}}
    right: {primitive: act, move: {object: rack, pose: {xyz: [0.0, -0.16, 0.115], rpy_deg: [180, 0, -90]}, speed: 0.1},
            gripper: {opening: 0.034, force: 15}}
  - name: descend
    left:  {move: {object: rack, pose: {xyz: [0.0, 0.16, 0.055], rpy_deg: [180, 0, 90]}, speed: 0.03}}
    right: {move: {object: rack, pose: {xyz: [0.0, -0.16, 0.055], rpy_deg: [180, 0, -90]}, speed: 0.03}}
  - name: close
    settle_s: 0.6
    left:  {gripper: {opening: 0.0, force: 15}}
    right: {gripper: {opening: 0.0, force: 15}}
  - name: lift
    settle_s: 0.5
    left:  {move: {frame: relative, pose: {xyz: [0, 0, 0.12]}, speed: 0.05}}
    right: {move: {frame: relative, pose: {xyz: [0, 0, 0.12]}, speed: 0.05}}
randomization:
  objects: [rack]
  yaw_deg: 60
  offset: [0.06, 0.08]
# Measured from where the rack lay when the trial began (relative_to: start). In the demo and
# under 4-DoF that is the table, so the two read as "8 cm above the table, within 8 deg of
# level". Under 6-DoF+ the rack starts on a support, raised and tilted by up to 30 deg; the
# adapted lift (Eq. 1) moves it along its own tilted up, so it ends as tilted as it lay. What the
# predicate then asks is what the coordination decides: both handles raised together (one end
# lifted 12 cm before the other turns the rack by over 20 deg) and the rack lifted, not left on
# the support it started on.
success:
  hold_s: 1.0
  all:
    - {above: {object: rack, height: 0.08, relative_to: start}}       # lifted 8 cm
    - {upright: {object: rack, max_tilt_deg: 8, relative_to: start}}  # kept as level as it lay
