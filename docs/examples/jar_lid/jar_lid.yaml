# A user's own task with a plain object (issue 21; docs/tasks.md, "Your own task"): no
# recompiling, run with
#   odil demo --task-file docs/examples/jar_lid/jar_lid.yaml --out my_demo
#   odil run --demo my_demo --out my_run --seed 1
# tests/cli/user_task.sh runs it. Stabilize-Act: one arm holds a plain blue jar up by its
# handle, the other puts a lid over its neck with 2 mm of play. The jar has one colour and no
# print, so the wrist camera finds a handful of features on it: the servo runs on its shape
# (docs/stage2.md, "Geometric measurement").
name: jar_lid
description: >
  A plain jar stands on the table. The left gripper takes its handle and lifts it 4 cm; the
  right gripper, which holds the lid by its knob, lowers the lid over the jar's neck.
paradigm: stabilize-act
servo_arm: right
tolerance: >
  The lid's skirt is an octagon with its flats 17 mm from the axis over a 15 mm neck: 2 mm of
  play, so the lid must come down within about 2 mm of the neck's axis or its skirt lands on the
  neck's rim. The left grasp has 11 mm of play per pad across the 12 mm handle. Coordination: the
  left arm lifts the jar and holds it while the right arm puts the lid on.
scene:
  base: default
  objects:
    - {name: jar, file: objects/jar.yaml, pose: {xyz: [0.42, 0.0, 0.0]}, task_object: true}
    - {name: lid, file: objects/lid.yaml, pose: {xyz: [0.2, -0.4, 0.05]}}   # replaced by the initial grasp
task_object: jar
# The right TCP 4.5 cm to the jar's -x side, 20 cm up; the wrist camera (7.5 cm to the TCP's
# side, +x of the jar here, and 6 cm above it) looks down on the neck and the handle, and the lid in
# the hand stays out of its view of the jar.
bottleneck: {pose: {xyz: [-0.045, 0.0, 0.20], rpy_deg: [180, 0, -90]}}
initial_grasps:
  # The knob between the pads, the TCP 33 mm above the plate's underside (the lid's frame).
  - {arm: right, object: lid, pose: {xyz: [0, 0, 0.033], rpy_deg: [180, 0, 0]}, opening: 0.010, force: 15}
script:
  - name: left_pregrasp
    left:  {primitive: stabilize, move: {object: jar, pose: {xyz: [0.0, 0.085, 0.12], rpy_deg: [180, 0, 90]}, speed: 0.1, linear: false},
            gripper: {opening: 0.034, force: 15}}
    right: {primitive: act}
  - name: left_grasp
    left:  {move: {object: jar, pose: {xyz: [0.0, 0.085, 0.05], rpy_deg: [180, 0, 90]}, speed: 0.03}}
  - name: left_close
    settle_s: 0.5
    left:  {gripper: {opening: 0.0, force: 15}}
  - name: left_lift
    settle_s: 0.3
    left:  {move: {frame: relative, pose: {xyz: [0, 0, 0.04]}, speed: 0.03}}
  # Over the neck of the jar as it is now (held up, with whatever sag the grasp gives), the
  # skirt 2 cm above the neck's top; then down until the plate is 1 mm above it.
  - name: right_preplace
    right: {move: {frame: object_now, object: jar, pose: {xyz: [0.0, 0.0, 0.150], rpy_deg: [180, 0, -90]}, speed: 0.05}}
  - name: right_place
    settle_s: 0.5
    right: {move: {frame: object_now, object: jar, pose: {xyz: [0.0, 0.0, 0.119], rpy_deg: [180, 0, -90]}, speed: 0.01}}
randomization:
  objects: [jar]
  yaw_deg: 30
  offset: [0.05, 0.05]
success:
  hold_s: 0.5
  all:
    # The lid seated on the neck: its frame (the plate's underside) within 4 mm of the neck's
    # axis and at most 5 mm above its top (z = 0.085). A skirt on the rim leaves it 12 mm up.
    - {inside: {object: lid, point: [0, 0, 0], region: {object: jar, min: [-0.004, -0.004, 0.080], max: [0.004, 0.004, 0.090]}}}
    # Held up by the stabilizing arm (it stood at z = 0).
    - {above: {object: jar, height: 0.02}}
