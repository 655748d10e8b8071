# An example of the fourth paradigm, Rearrange-Rearrange (docs/tasks.md, "Your own task"): both
# arms put an object away on a mat that stays where it is. Run with
#   odil demo --task-file docs/examples/tidy_blocks/tidy_blocks.yaml --out my_demo
#   odil run --demo my_demo --task-file docs/examples/tidy_blocks/tidy_blocks.yaml --out my_run
# tests/cli/user_task.sh runs exactly this. Each arm's pick is adapted to where the test put the
# objects (key poses in the object's frame); each place is in R, so the objects end where the demo
# put them, whatever the placement (docs/coordination.md, "rearrange"). The two rearranges
# overlap in the demo and are replayed one after the other. Then the left arm's act, the
# interaction the rearranges set up (it takes the cube again and lifts it), is replayed in joint
# space as demonstrated.
name: tidy_blocks
description: >
  An L piece and a 30 mm cube lie side by side; the right gripper puts the piece on the mat's right half
  and the left gripper puts the cube on its left half, then takes the cube again and lifts it.
paradigm: rearrange-rearrange
servo_arm: right
tolerance: >
  The grasps have 10 mm of play per pad across 30 mm; each object must end inside a
  6 x 6 cm square on the mat, so the place (in R) tolerates a few centimetres and the pick a
  centimetre of servo error.
scene:
  base: default
  objects:
    - {name: piece, file: objects/piece.yaml, pose: {xyz: [0.46, -0.07, 0.0]}, task_object: true}
    - {name: cube, file: objects/cube.yaml, pose: {xyz: [0.46, 0.07, 0.0]}}
    - {name: mat, file: objects/mat.yaml, pose: {xyz: [0.32, 0.0, 0.0]}}
task_object: piece
# The right TCP 17 cm above piece; the wrist camera, 7.5 cm towards +x of R and 6 cm higher,
# looks down on it (odil robot frames --task-file ... shows where).
bottleneck: {pose: {xyz: [0.0, 0.0, 0.17], rpy_deg: [180, 0, -90]}}
script:
  - name: pregrasp
    right: {primitive: rearrange, move: {object: piece, pose: {xyz: [0, 0, 0.10], rpy_deg: [180, 0, -90]}, speed: 0.08},
            gripper: {opening: 0.05, force: 15}}
    left:  {primitive: rearrange, move: {object: cube, pose: {xyz: [0, 0, 0.10], rpy_deg: [180, 0, 90]}, speed: 0.08},
            gripper: {opening: 0.05, force: 15}}
  - name: descend
    # Pad tips 4 mm above the table.
    right: {move: {object: piece, pose: {xyz: [0, 0, 0.029], rpy_deg: [180, 0, -90]}, speed: 0.03}}
    left:  {move: {object: cube, pose: {xyz: [0, 0, 0.029], rpy_deg: [180, 0, 90]}, speed: 0.03}}
  - name: close
    settle_s: 0.5
    right: {gripper: {opening: 0.0, force: 15}}
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: lift
    right: {move: {frame: relative, pose: {xyz: [0, 0, 0.08]}, speed: 0.05}}
    left:  {move: {frame: relative, pose: {xyz: [0, 0, 0.08]}, speed: 0.05}}
  - name: carry
    right: {move: {frame: robot, pose: {xyz: [0.32, -0.05, 0.12], rpy_deg: [180, 0, -90]}, speed: 0.05}}
    left:  {move: {frame: robot, pose: {xyz: [0.32, 0.05, 0.12], rpy_deg: [180, 0, 90]}, speed: 0.05}}
  - name: lower
    # Each object's bottom 2 mm above the mat's top (3 mm).
    right: {move: {frame: robot, pose: {xyz: [0.32, -0.05, 0.034], rpy_deg: [180, 0, -90]}, speed: 0.03}}
    left:  {move: {frame: robot, pose: {xyz: [0.32, 0.05, 0.034], rpy_deg: [180, 0, 90]}, speed: 0.03}}
  - name: release
    settle_s: 0.3
    right: {gripper: {opening: 0.05, force: 15}}
    left:  {gripper: {opening: 0.05, force: 15}}
  - name: retract
    # Straight up, in R: above where the objects now lie, whatever the placement (a relative
    # move after a release would be a pick-side key pose, moved by dX_RO, and could leave the
    # right arm where the left one's replayed act then runs into it).
    right: {move: {frame: robot, pose: {xyz: [0.32, -0.05, 0.114], rpy_deg: [180, 0, -90]}, speed: 0.05}}
    left:  {move: {frame: robot, pose: {xyz: [0.32, 0.05, 0.114], rpy_deg: [180, 0, 90]}, speed: 0.05}}
  # The interaction the rearranges set up: the left gripper takes the cube again where it put
  # it and lifts it. An act after a rearrange is replayed in joint space, as demonstrated: it
  # finds the cube only because the place (in R) put it back where the demo had it.
  - name: regrasp
    left:  {primitive: act, move: {frame: robot, pose: {xyz: [0.32, 0.05, 0.034], rpy_deg: [180, 0, 90]}, speed: 0.03}}
  - name: close_again
    settle_s: 0.5
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: raise
    left:  {move: {frame: relative, pose: {xyz: [0, 0, 0.06]}, speed: 0.05}}
randomization:
  objects: [piece, cube]
  yaw_deg: 20
  offset: [0.04, 0.04]
success:
  hold_s: 0.5
  all:
    - {inside: {object: piece, region: {object: mat, min: [-0.03, -0.08, 0.0], max: [0.03, -0.02, 0.01]}}}
    # The cube held 4-12 cm above the mat's left half.
    - {inside: {object: cube, region: {object: mat, min: [-0.03, 0.02, 0.04], max: [0.03, 0.08, 0.12]}}}
    - {upright: {object: piece, max_tilt_deg: 10}}
    - {upright: {object: cube, max_tilt_deg: 10}}
