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
# Right TCP 22 cm above the hole (the pencil's tip 13 cm above it, clear of the sharpener when
# the left arm lifts it); the wrist camera sees the whole sharpener and the pencil.
bottleneck: {pose: {xyz: [0.0, -0.025, 0.22], rpy_deg: [180, 0, -90]}}
initial_grasps:
  # Pencil along the approach axis, its top 2 cm above the TCP, tip 9 cm below it.
  - {arm: right, object: pencil, pose: {xyz: [0, 0, 0.03], rpy_deg: [180, 0, 0]}, opening: 0.007, force: 15}
# Targets in frame `object` are relative to the sharpener as it lay at the bottleneck;
# `object_now` to where it is now: the teacher aims the pencil at the hole as the left arm
# holds it up (6 cm above the table, with whatever sag the grasp gives).
script:
  - name: left_pregrasp
    left:  {primitive: stabilize, move: {object: sharpener, pose: {xyz: [0.0, 0.03, 0.10], rpy_deg: [180, 0, 180]}, speed: 0.1, linear: false},
            gripper: {opening: 0.046, force: 15}}
    right: {primitive: act}
  - name: left_grasp
    left:  {move: {object: sharpener, pose: {xyz: [0.0, 0.03, 0.03], rpy_deg: [180, 0, 180]}, speed: 0.03}}
  - name: left_close
    settle_s: 0.5
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: left_lift
    settle_s: 0.3
    left:  {move: {frame: relative, pose: {xyz: [0, 0, 0.06]}, speed: 0.03}}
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
