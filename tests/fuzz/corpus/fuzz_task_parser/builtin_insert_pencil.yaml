# insert_pencil (Stabilize-Act): the left arm holds the sharpener still, the right arm, already
# holding a pencil, inserts it into the sharpener's hole. Format: docs/tasks.md.
name: insert_pencil
description: >
  A sharpener lies on the table. The left gripper takes its block and holds it; the right
  gripper, which holds a 7 mm square pencil pointing down, lowers the pencil's tip into the
  sharpener's 11 mm square hole.
paradigm: stabilize-act
servo_arm: right
tolerance: >
  Clearance: the hole is 11 mm square and the pencil 7 mm, 2 mm per side; the pencil's 4 mm tip
  enters with up to 3.5 mm of error but the body then stops on the rim, above the depth the
  predicate requires, so the insertion needs the pencil within about 2 mm of the hole's axis.
  The left grasp has 10 mm of play per pad across the 26 mm block. Coordination: the left arm
  lifts the sharpener 6 cm and holds it while the right arm inserts.
scene:
  base: default
  objects:
    - {name: sharpener, file: objects/sharpener.yaml, pose: {xyz: [0.42, 0.03, 0.0]}, task_object: true}
    - {name: pencil, file: objects/pencil.yaml, pose: {xyz: [0.2, -0.4, 0.05]}}   # replaced by the initial grasp
task_object: sharpener
# Right TCP beside the sharpener, not above it: 5 cm to its -x side and level with the hole's
# end of it (y = -0.05), 15 cm up. The pencil (tip 6 cm up) hangs 3.3 cm clear of the block's
# side, so the left arm can lift the sharpener 6 cm beside it; and the wrist camera, 7.5 cm to
# the TCP's side (+x of O here; X_tcp_camera in assets/robot/yumi.yaml), sits over the
# sharpener 18 cm above its top. Above the hole at
# 22 cm (the first version) the sharpener filled ~180 x 50 px and stage 3 averaged 30 matches
# (25 inliers) against 43 (41) here on seed 1, and the adapted left grasp collided with the right
# gripper in the collision model (left/link5 / right/gripper_base).
bottleneck: {pose: {xyz: [-0.05, -0.05, 0.15], rpy_deg: [180, 0, -90]}}
initial_grasps:
  # Pencil along the approach axis, its top 2 cm above the TCP, tip 9 cm below it.
  - {arm: right, object: pencil, pose: {xyz: [0, 0, 0.03], rpy_deg: [180, 0, 0]}, opening: 0.007, force: 15}
# Targets in frame `object` are relative to the sharpener as it lay at the bottleneck;
# `object_now` to where it is now: the teacher aims the pencil at the hole as the left arm
# holds it up (6 cm above the table, with whatever sag the grasp gives). The left gripper comes
# down tilted 30° about the sharpener's x (the pads still close across the block's 26 mm), its
# wrist leaning to +y, away from the right arm; the pregrasp is 7 cm back along that approach.
# Measured (odil run, seeds 1-6): with the vertical approach seed 6's straight-line grasp left the
# IK branch (a 0.21 rad step); with the tilt all six succeed.
script:
  - name: left_pregrasp
    left:  {primitive: stabilize, move: {object: sharpener, pose: {xyz: [0.0, 0.065, 0.091], rpy_deg: [-150, 0, 180]}, speed: 0.1, linear: false},
            gripper: {opening: 0.046, force: 15}}
    right: {primitive: act}
  - name: left_grasp
    left:  {move: {object: sharpener, pose: {xyz: [0.0, 0.03, 0.03], rpy_deg: [-150, 0, 180]}, speed: 0.03}}
  - name: left_close
    settle_s: 0.5
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: left_lift
    settle_s: 0.3
    left:  {move: {frame: relative, pose: {xyz: [0, 0, 0.06]}, speed: 0.03}}
  # Up 7 cm first (the tip to 13 cm, 4 cm above the lifted sharpener's top), then over the hole.
  - name: right_raise
    right: {move: {frame: relative, pose: {xyz: [0, 0, 0.07]}, speed: 0.05}}
  - name: right_preinsert
    right: {move: {frame: object_now, object: sharpener, pose: {xyz: [0.0, -0.025, 0.135], rpy_deg: [180, 0, -90]}, speed: 0.05}}
  - name: right_insert
    settle_s: 0.5
    right: {move: {frame: object_now, object: sharpener, pose: {xyz: [0.0, -0.025, 0.099], rpy_deg: [180, 0, -90]}, speed: 0.01}}
randomization:
  objects: [sharpener]
  yaw_deg: 60
  offset: [0.06, 0.06]
success:
  hold_s: 0.5
  all:
    # The tip's end (6 cm below the pencil's centre) inside the hole, at least 18 mm below the
    # rim (z = 0.03): the pencil's body 8 mm deep in the hole, not jammed on the rim.
    - {inside: {object: pencil, point: [0, 0, -0.06], region: {object: sharpener, min: [-0.0055, -0.0305, 0.0], max: [0.0055, -0.0195, 0.012]}}}
    # Held up by the stabilizing arm (it lay at z = 0).
    - {above: {object: sharpener, height: 0.04}}
