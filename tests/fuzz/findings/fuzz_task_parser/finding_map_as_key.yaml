# An example of a user's own task (docs/tasks.md, "Your own task"): no recompiling, run with
#   odil demo --task-file docs/examples/lift_tray/lift_tray.yaml --out my_demo
#   odil run --demo my_demo --out my_run --seed 1
# tests/cli/user_task.sh runs exactly this. Act-Act: both arms lift a tray by its handles and
# hold it level, with a print, a placement range and a predicate of its own.
name: lift_tray
description: >
  Both grippers take the tray's two handle fins and lift it 10 cm together, keeping it within 5
  deg of level.
paradigm: rearrange-act
servo_arm: right
tolerance: >
  The grasp has lift_rack's 11 mm of play per pad across the 12 mm fins; the tray must be lifted
  and stay within 5 deg of level, which one arm alone cannot do (it tilts by more than 20 deg,
  docs/tasks.md).
scene:
  base: default
  objects:
    - {name: tray, file: objects/tray.yaml, pose: {xyz: [0.44, 0.0, 0.0]}, task_object: true}
task_object: tray
bottleneck: {pose: {xyz: [0.0, -0.16, 0.20], rpy_deg: [180, 0, -90]}}
script:
  - name: pregrasp
    left:  {primitive: act, move: {object: tray, pose: {xyz: [0.0, 0.16, 0.115], rpy_deg: [180, 0, 90]}, speed: 0.1},
            gripper: {opening: 0.034, force: 15}}
    right: {primitive: act, move: {object: tray, pose: {xyz: [0.0, -0.16, 0.115], rpy_deg: [180, 0, -90]}, speed: 0.1},
            gripper: {opening: 0.034, force: 15}}
  - name: descend
    left:  {move: {object: tray, pose: {xyz: [0.0, 0.16, 0.055], rpy_deg: [180, 0, 90]}, speed: 0.03}}
    right: {move: {object: tray, pose: {xyz: [0.0, -0.16, 0.055], rpy_deg: [180, 0, -90]}, speed: 0.03}}
  - name: close
    settle_s: 0.6
    left:  {gripper: {opening: 0.0, force: 15}}
    right: {gripper: {opening: 0.0, force: 15}}
  - name: lift
    settle_s: 0.3
    left:  {move: {fÿÿÿÿrame: relative, !pose: {xyz: [0, 0, 0.10]}, speed: 0.05}}
    right: {move: {frame: relative, pose: {xyz: [0, 0, 0.10]}, speed: 0.05}}
randomization:
  objects: [tray]
  yaw_deg: 30
  offset: [0.04, 0.05]
success:
  hold_s: 1.0
  all:
    - {above: {object: tray, height: 0.07}}        # lifted: its bottom 7 cm above the table
    - {upright: {object: tray, max_tilt_deg: 5}}   # level, stricter than lift_rack's 8 deg
